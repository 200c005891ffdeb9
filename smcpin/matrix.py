"""``smcpin matrix``: every law on every arm under one standard scenario, pass or fail.

A cell is one law on one arm: a few rollouts of the scenario (:data:`SCENARIOS`), scaled
to the arm, stepped together by :func:`smcpin.simulate_many` with the law's default gains
(designed by its rule from the bounds the scenario declares, :func:`declared`, or, with
``declare`` false, from the default set; or a named set such as ``paper``) on the robot's
default reference. The arms: :data:`DEFAULT_ROBOTS` and :data:`DEFAULT_RANDOM` random arms
(:func:`random_robots`, each drawn again from its name ``random-SEED``). A cell passes when
every rollout completes, tracks within ``ERROR_LIMIT`` (the largest joint error over the
run, in the output's unit: rad for joint outputs, m for a prismatic joint) and commands
torques within the URDF effort limits; its chattering is reported as the total variation of
the command (``control_tv``), beside the peak. Each cell reports its certificate
(:mod:`smcpin.certificate`: ``certified`` where every rollout's is, ``void`` with the
premise that broke, ``none``), the bound it certifies (``error_bound``) and whether every
rollout stayed within its own (``within_bound``: False is a defect of ours); a law whose
design checks a measured figure (Lee's N against (28)/(39)) reports ``condition_held``; a
design that could not meet its condition says so (``design_warning``).

The scenario, for rollout ``b`` of a cell (seeded by the scenario's seed and ``b`` alone,
so every law meets the same draws on an arm):

- a payload of ``payload_fraction`` of the arm's mass at its end-effector frame;
- a nominal model with per-link mass and length errors drawn uniformly in
  ``[-mass_error, mass_error]`` and ``[-length_error, length_error]``;
- extra viscous friction per joint drawn in ``[0, friction_rate * M_jj(q_start)]``
  [N m s/rad]: a decay rate of up to ``friction_rate`` [1/s] on each joint, whatever the
  arm's size.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smcpin._io import shown_file, strict_json, write_text_atomic
from smcpin.bounds import DEFAULT_LENGTH_ERROR, DEFAULT_MASS_ERROR, DEFAULT_PAYLOAD_FRACTION
from smcpin.errors import InputError, failure

#: [rad] (output unit) the largest tracking error a passing cell may have
ERROR_LIMIT = 1e-2
#: the arms of the matrix when none are named: the papers' arms, the example-robot-data
#: arms of up to 12 joints (one of each family: the ``_limited``, ``_gripper`` and
#: ``_collision`` variants of an arm share its links) and generated chains;
#: :data:`DEFAULT_RANDOM` random arms join them
DEFAULT_ROBOTS = (
    "lee1991",
    "ferrara2007",
    "jezernik1994",
    "panda",
    "ur3",
    "ur5",
    "ur10",
    "kinova",
    "z1",
    "xarm7",
    "talos_arm",
    "bravo7_no_ee",
    "finger_edu",
    "tiago",
    "double_pendulum",
    "double_pendulum_simple",
    "double_pendulum_continuous",
    "asr_twodof",
    "chain-5",
    "chain-7-spatial",
    "chain-12-spatial",
)


#: random arms (:func:`smcpin.random_arm`) the matrix adds when no arms are named
DEFAULT_RANDOM = 20


def random_robots(count: int, seed: int = 0) -> list[str]:
    """The names of ``count`` random arms, ``random-SEED`` for the seeds ``seed`` to
    ``seed + count - 1`` (each is drawn again from its name: ``smcpin simulate --robot
    random-SEED`` replays its cells)."""
    from smcpin._validate import check_seed

    count, seed = check_seed(count, "--random"), check_seed(seed, "--seed")
    return [f"random-{seed + i}" for i in range(count)]


def write_arms(robots: Sequence[str], folder: str | os.PathLike[str]) -> list[Path]:
    """Write the URDF of every random arm among ``robots`` into ``folder``
    (``random-SEED.urdf``), so that its cells can be replayed from the file."""
    from smcpin.random_arms import write_random_arm
    from smcpin.robots import RANDOM_NAME

    seeds = [int(m.group(1)) for m in map(RANDOM_NAME.match, robots) if m is not None]
    return [write_random_arm(seed, folder) for seed in seeds]


@dataclass(frozen=True)
class Scenario:
    """A standard robustness scenario, scaled to each arm (see the module's docstring)."""

    name: str
    description: str
    payload_fraction: float = DEFAULT_PAYLOAD_FRACTION
    mass_error: float = DEFAULT_MASS_ERROR
    length_error: float = DEFAULT_LENGTH_ERROR
    friction_rate: float = 1.0  # [1/s]
    rollouts: int = 3
    duration: float = 1.0  # [s] of the default reference
    settle: float = 0.5  # [s] holding the start before t = 0
    seed: int = 0
    #: whether the designs are told the scenario's bounds; False: nothing is declared, and
    #: they assume the default set (:func:`smcpin.bounds.default_bounds`)
    declare: bool = True


SCENARIOS = {
    "standard": Scenario(
        "standard",
        "payload 20 % of the arm's mass at the end effector, mass errors within 10 % and length errors "
        "within 5 % per link, extra friction up to 1/s x M_jj per joint; 3 draws, 1 s after 0.5 s settling",
    ),
    "nominal": Scenario(
        "nominal",
        "the exact model, no payload, no extra friction: what a law does when nothing is unknown",
        payload_fraction=0.0,
        mass_error=0.0,
        length_error=0.0,
        friction_rate=0.0,
        rollouts=1,
    ),
    "cold": Scenario(
        "cold",
        "the standard scenario started cold: no settling before t = 0 (the laws' estimates and integrals start "
        "from zero with the reference's first sample)",
        settle=0.0,
    ),
    "heavy": Scenario(
        "heavy",
        "payload 50 % of the arm's mass, mass errors within 20 % and length errors within 5 %, extra "
        "friction up to 1/s x M_jj; 3 draws, 1 s after 0.5 s settling",
        payload_fraction=0.5,
        mass_error=0.2,
    ),
}


def scenario(name: str) -> Scenario:
    """The scenario named ``name`` (``standard``, ``nominal``, ``cold`` or ``heavy``); an
    unknown name is an :class:`InputError` listing them."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise InputError(f"unknown scenario {name!r}; expected one of {', '.join(SCENARIOS)}") from None


def rollouts(robot: Any, sc: Scenario) -> tuple[list[Any], list[Any]]:
    """The uncertainty and plant options of each rollout of ``sc`` on ``robot``."""
    import pinocchio as pin

    from smcpin.plant import PlantOptions
    from smcpin.robots import link_joints
    from smcpin.uncertainty import ModelError, Payload, Uncertainty

    links = len(link_joints(robot.model))
    inertia = np.diag(pin.crba(robot.model, robot.model.createData(), robot.q_start)).copy()
    bound = declared(robot, sc).payload  # the draws' payload is the bound the scenario declares
    payloads = (Payload(bound),) if bound > 0 else ()
    uncertainties, plants = [], []
    for b in range(sc.rollouts):
        rng = np.random.default_rng([sc.seed, b])
        error = ModelError(
            mass=rng.uniform(-sc.mass_error, sc.mass_error, links),
            length=rng.uniform(-sc.length_error, sc.length_error, links),
        )
        uncertainties.append(Uncertainty(payloads=payloads, model_error=error))
        plants.append(PlantOptions(damping=rng.uniform(0.0, 1.0, robot.nv) * sc.friction_rate * inertia))
    return uncertainties, plants


def run_cell(robot_name: str, controller: str, sc: Scenario, gains: dict[str, Any] | None = None) -> dict[str, Any]:
    """One law on one arm, with ``gains`` over the law's defaults: the cell's row (a failing
    run fails its cell, never the matrix)."""
    from smcpin.controllers import make_controller
    from smcpin.sweep import cached_robot

    start = time.perf_counter()
    cell: dict[str, Any] = {"robot": robot_name, "controller": controller, "robust": False}
    try:
        robot = cached_robot(robot_name)
        law = make_controller(controller, **(gains or {}))
        cell["robust"] = bool(law.robust)
        uncertainties, plants = rollouts(robot, sc)
        warned: list[str] = []
        failed: list[str] = []
        bounds = declared(robot, sc) if sc.declare else None
        results = _simulate(robot, law, uncertainties, plants, sc, bounds, warned, failed)
        if warned:  # the law's design could not meet its condition here: what it said, once
            cell["design_warning"] = warned[0]
        reduced = _reduce(robot, law, results)  # (the law's own metrics too: they may fail)
    except (Exception, SystemExit) as err:  # a law's own bug fails its cell (it may not end the program)
        cell.update(status="failed", message=failure(err))
    else:
        cell.update(reduced)
        if failed and not cell.get("message"):  # what the law raised, as simulate and sweep say it
            cell["message"] = failed[0].splitlines()[0] if failed[0] else "the run failed"
    cell["pass"] = bool(
        cell.get("status") == "completed" and cell["error_max"] < ERROR_LIMIT and cell["torque_use"] <= 1.0
    )
    cell["seconds"] = time.perf_counter() - start
    return {key: cell.get(key) for key in CELL_KEYS} | cell  # every key, in every cell


#: the keys of every cell (None where a figure does not apply or a failed run did not give it)
CELL_KEYS = (
    "robot",
    "controller",
    "pass",
    "robust",
    "status",
    "error_max",
    "error_tail_max",
    "certificate",
    "certificate_why",
    "error_bound",
    "within_bound",
    "condition_held",
    "design_warning",
    "torque_use",
    "control_tv",
    "integrator",
    "seconds",
    "message",
)


def declared(robot: Any, sc: Scenario) -> Any:
    """The bounds a designer declares for the scenario: its payload and error bounds (the
    draws fall within them); the laws' design rules choose their gains from these."""
    import pinocchio as pin

    from smcpin.bounds import Bounds

    mass = float(pin.computeTotalMass(robot.model))
    return Bounds(payload=sc.payload_fraction * mass, mass_error=sc.mass_error, length_error=sc.length_error)


def _simulate(
    robot: Any,
    law: Any,
    uncertainties: list[Any],
    plants: list[Any],
    sc: Scenario,
    bounds: Any = None,
    design_warnings: list[str] | None = None,
    failures: list[str] | None = None,
) -> list[Any]:
    """The cell's rollouts; the law's design warnings (its condition met only barely or not)
    are collected in ``design_warnings``, not shown, and the message of a run that failed
    part way (the law's exception, where it was raised) in ``failures``."""
    import warnings

    from smcpin.errors import DesignWarning, SimulationError, StiffnessWarning
    from smcpin.simulate import simulate_many

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("ignore", StiffnessWarning)  # a cell that cannot cope shows it in its numbers
        warnings.simplefilter("always", DesignWarning)
        try:
            return simulate_many(
                robot,
                law,
                uncertainties=uncertainties,
                plant=plants,
                duration=sc.duration,
                settle=sc.settle,
                bounds=bounds,
            )
        except SimulationError as err:  # the law failed: what it ran before counts as diverged
            if not err.results:
                raise
            if failures is not None:
                failures.append(str(getattr(err, "where", None) or err))
            return list(err.results)
        finally:
            if design_warnings is not None:
                design_warnings.extend(str(w.message) for w in caught if issubclass(w.category, DesignWarning))


def _reduce(robot: Any, law: Any, results: list[Any]) -> dict[str, Any]:
    """The cell's figures over its rollouts: the worst of each."""
    status = "completed"
    if any(r.status != "completed" for r in results):
        status = next(r.status for r in results if r.status != "completed")
    from smcpin.robots import effort_limits

    limit = effort_limits(robot.model)
    error, tail, use, tv, bounds, held, certificates = [], [], [], [], [], [], []
    within: list[bool] = []  # each certified rollout against its own bound
    for r in results:
        certificate = r.certificate()
        certificates.append(certificate)
        if len(r.time) < 2:
            continue
        m = r.metrics()
        design = r.settings.get("design") or {}
        if certificate["status"] == "certified":
            bounds.append(float(certificate["error_bound"]))
            within.append(max(m["error_max"]) <= bounds[-1])
        verdict = law.check_design(design, m)
        if verdict is not None:
            held.append(verdict)
        error.append(max(m["error_max"]))
        tail.append(max(m["error_tail_max"]))
        tv.append(max(m["control_tv"]))
        # what the law asks of the joints: the command where it is a torque, else the motors' torque
        tau = r.command if law.command_kind == "torque" else r.torque
        use.append(float(np.max(np.abs(tau[:, : limit.size]).max(axis=0) / limit)))
    out: dict[str, Any] = {
        "status": status,
        "error_max": max(error) if error else math.inf,
        "error_tail_max": max(tail) if tail else math.inf,
        "torque_use": max(use) if use else math.inf,
        "control_tv": max(tv) if tv else math.inf,
        "integrator": results[0].settings.get("integrator", ""),
        # the error the law's design guarantees (its certificate: every premise held on every
        # rollout), whether the run stayed within it (False: a defect), and the design's condition
        "certificate": _certificate(certificates),
        "certificate_why": next((c["why"] for c in certificates if c["status"] == "void"), None),
        "error_bound": max(bounds) if bounds and len(bounds) == len(results) else None,
        "within_bound": all(within) if bounds and len(bounds) == len(results) else None,
        "condition_held": all(held) if held else None,
    }
    diverged = [r.divergence for r in results if r.divergence is not None]
    if diverged:
        d = diverged[0]
        out["message"] = f"diverged at t = {d['time']:.3f} s: {d['quantity']} of {d['joint']}"
    return out


def _certificate(certificates: list[dict[str, Any]]) -> str:
    """A cell's certificate: ``certified`` where every rollout's is, ``void`` where one
    rollout's is, else ``none`` (its law's design gives no bound)."""
    statuses = {c["status"] for c in certificates}
    if "void" in statuses:
        return "void"
    return "certified" if statuses == {"certified"} else "none"


def _cell_task(args: tuple[str, str, dict[str, Any], dict[str, Any]]) -> dict[str, Any]:
    robot_name, controller, sc, gains = args
    return run_cell(robot_name, controller, Scenario(**sc), gains)


def run(
    robots: Sequence[str] = DEFAULT_ROBOTS,
    controllers: Sequence[str] | None = None,
    sc: Scenario | str = "standard",
    *,
    gains: dict[str, dict[str, Any]] | None = None,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Every law on every arm: ``{"scenario", "robots", "controllers", "gains", "cells",
    "seconds"}`` with one cell per (robot, controller), robots outer; ``gains``: per
    controller, the gains that replace its defaults."""
    from smcpin.controllers import REGISTRY, find, import_path, make_controller

    sc = scenario(sc) if isinstance(sc, str) else sc
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    names = list(controllers) if controllers else list(REGISTRY)
    gains = {name: dict(g) for name, g in (gains or {}).items()}
    for name in gains:
        if name not in names:
            raise InputError(f"gains for {name!r}, which is not a controller of the matrix ({', '.join(names)})")
    for name in names:
        make_controller(name, **gains.get(name, {}))  # a bad law or gain fails here, before anything runs
    # a law by its import path, so that worker processes find it too
    paths = {name: import_path(find(name)) for name in names}
    if workers > 1:
        for name, path in paths.items():
            if path.startswith("__main__:"):
                raise InputError(f"controller {name!r} is defined in the script being run: use one worker")
    from smcpin.sweep import cached_robot

    for name in robots:
        cached_robot(name)  # a bad robot name fails here, before anything runs
    tasks = [(r, paths[c], asdict(sc), gains.get(c, {})) for r in robots for c in names]
    start = time.perf_counter()
    cells: list[dict[str, Any]] = []
    if workers == 1:
        for task in tasks:
            cells.append(_cell_task(task))
            if progress is not None:
                progress(len(cells), len(tasks))
    else:
        import concurrent.futures as cf
        import multiprocessing as mp

        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            for cell in pool.map(_cell_task, tasks, chunksize=1):
                cells.append(cell)
                if progress is not None:
                    progress(len(cells), len(tasks))
    for cell, name in zip(cells, [c for _ in robots for c in names], strict=True):
        cell["controller"] = name  # as the user named it (workers found it by its import path)
    return {
        "scenario": asdict(sc),
        "error_limit": ERROR_LIMIT,
        "robots": list(robots),
        "controllers": names,
        "gains": gains,
        "cells": cells,
        "seconds": time.perf_counter() - start,
        "workers": workers,
    }


def table(report: dict[str, Any]) -> str:
    """The pass/fail table: one row per cell, then the robust laws' tally."""
    cells = report["cells"]
    width = max([len(c["controller"]) for c in cells] + [10])
    rwidth = max([len(c["robot"]) for c in cells] + [15]) + 2
    declare = report["scenario"].get("declare", True)
    lines = [
        f"scenario {report['scenario']['name']}: {report['scenario']['description']}",
        "bounds: "
        + (
            "the scenario's, declared to the designs"
            if declare
            else f"none declared: the designs assume the default set ({100 * DEFAULT_PAYLOAD_FRACTION:g} % payload, "
            f"{100 * DEFAULT_MASS_ERROR:g} % mass, {100 * DEFAULT_LENGTH_ERROR:g} % length errors)"
        ),
        f"pass: every rollout completes, error_max < {report['error_limit']:g} (rad for joint outputs, m for a "
        "prismatic joint), commanded torque within the URDF effort limits",
        *(
            [f"gains over the defaults: {json.dumps(report['gains'], sort_keys=True)}"]
            if any(report.get("gains", {}).values())
            else []
        ),
        "",
        f"{'robot':<{rwidth}}{'controller':<{width + 2}}{'':<6}{'error_max':>11}{'tail_max':>11}{'bound':>11}"
        f"{'torque/limit':>14}{'control_tv':>12}  note",
    ]
    for c in cells:
        verdict = "pass" if c["pass"] else "FAIL"
        notes = [
            c.get("message") or "",
            "implicit plant" if c.get("integrator") == "rosenbrock" else "",
            "design warned" if c.get("design_warning") else "",
            "ABOVE ITS CERTIFIED BOUND" if c.get("within_bound") is False else "",
            "certificate void" if c.get("certificate") == "void" else "",
            "design condition not met by the measured run" if c.get("condition_held") is False else "",
        ]
        note = "; ".join(n for n in notes if n)
        lines.append(
            f"{c['robot']:<{rwidth}}{c['controller']:<{width + 2}}{verdict:<6}{_num(c.get('error_max')):>11}"
            f"{_num(c.get('error_tail_max')):>11}{_num(c.get('error_bound')):>11}{_num(c.get('torque_use'), '.2f'):>14}"
            f"{_num(c.get('control_tv'), '.3g'):>12}  {note}"
        )
    robust = [c for c in cells if c["robust"]]
    passed = sum(c["pass"] for c in robust)
    per_law = {name: [c for c in cells if c["controller"] == name] for name in report["controllers"]}
    lines += ["", "per law: " + ", ".join(f"{n} {sum(c['pass'] for c in cs)}/{len(cs)}" for n, cs in per_law.items())]
    certified = [c for c in cells if c.get("certificate") == "certified"]
    void = [c for c in cells if c.get("certificate") == "void"]
    if certified or void:
        lines.append(
            f"certificates: {len(certified)} cells certified (every premise of the design's error bound held on "
            f"every rollout), {len(void)} void (a premise broke: see certificate_why); "
            f"{sum(c.get('within_bound') is False for c in certified)} certified cells above their bound"
        )
    lines += [
        "",
        f"robust law x arm cells passing: {passed} of {len(robust)}; all cells: {sum(c['pass'] for c in cells)} "
        f"of {len(cells)}; {report['seconds']:.0f} s on {report['workers']} worker(s)",
    ]
    return "\n".join(lines)


def _num(x: Any, fmt: str = ".2e") -> str:
    if x is None:
        return "-"
    return "inf" if not math.isfinite(x) else format(x, fmt)


def write_json(report: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """The report as JSON, atomically (figures that are not finite as null; a message that
    says "NaN" keeps its words), a URDF of the user's named by its file name."""
    write_text_atomic(path, strict_json(_shown(report), indent=1, sort_keys=True) + "\n")
    return Path(path)


def _shown(report: dict[str, Any]) -> dict[str, Any]:
    """``report`` as an output gives it: each user's URDF by its file name, not the folders
    it lies in (by the path as given where two share a name)."""
    cells = report.get("cells", [])
    robots = list(report.get("robots", [])) or list(dict.fromkeys(c["robot"] for c in cells if "robot" in c))
    label = {r: shown_file(r) for r in robots}
    for depth in range(2, 64):  # two files of one name: as many of their last folders as tell them apart
        clash = [r for r in robots if list(label.values()).count(label[r]) > 1]
        if not clash:
            break
        for r in clash:
            label[r] = "/".join(Path(r).parts[-depth:])
    shown = {**report, "cells": [{**c, "robot": label[c["robot"]]} if "robot" in c else c for c in cells]}
    if "robots" in report:
        shown["robots"] = [label[r] for r in robots]
    return shown


def heat_map(report: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """A heat map of log10(error_max) per cell, failing cells marked, as PNG (atomically)."""
    from matplotlib.figure import Figure

    from smcpin.plotting import save_figure

    report = _shown(report)
    robots, names = report["robots"], report["controllers"]
    grid = np.full((len(robots), len(names)), np.nan)
    passed = np.zeros_like(grid, dtype=bool)
    for c in report["cells"]:
        i, j = robots.index(c["robot"]), names.index(c["controller"])
        e = c.get("error_max", math.inf)
        grid[i, j] = math.log10(e) if e is not None and math.isfinite(e) and e > 0 else 2.0
        passed[i, j] = c["pass"]
    # room for the robots' names, the controllers' and the two-line title, however few cells
    longest = max([len(r) for r in robots] + [1])
    width = max(5.5, 2.0 + 0.8 * len(names) + 0.075 * longest)
    fig = Figure(figsize=(width, max(3.0, 1.6 + 0.45 * len(robots))), layout="constrained")
    ax = fig.add_subplot()
    image = ax.imshow(np.clip(grid, -6, 2), cmap="viridis", vmin=-6, vmax=2, aspect="auto")
    for i in range(len(robots)):
        for j in range(len(names)):
            ax.text(j, i, "" if passed[i, j] else "x", ha="center", va="center", color="red", fontsize=12)
    ax.set_xticks(range(len(names)), names, rotation=45, ha="right")
    ax.set_yticks(range(len(robots)), robots)
    ax.set_title(f"log10 error_max [rad]\nscenario {report['scenario']['name']} (x: fails)")
    fig.colorbar(image, ax=ax)
    return save_figure(fig, path)
