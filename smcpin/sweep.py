"""Robustness sweeps: many simulations over payloads, model errors and friction.

A sweep is a grid of payloads (at the end effector of the true arm) crossed with
``samples`` draws of the uncertainty, for every controller: with ``samples == 1`` the
nominal model's mass and length errors are exactly ``mass_error`` and ``length_error`` and
the extra viscous friction is ``friction``; with more samples each draw takes per-link
errors uniformly in ``[-mass_error, mass_error]`` (and length) and per-joint friction in
``[0, friction]``. Draw ``(payload i, sample j)`` is seeded by ``(seed, i, j)`` alone, so
every controller meets exactly the same plants (common random numbers).

Every controller, built-in or a user's (``module:Class``), runs through the one closed loop
(:func:`smcpin.simulate_many`) with its gains, the reference and the control period the
spec names. The sweep is cut into fixed tasks of :data:`CHUNK` samples of one controller,
stepped together as the columns of one run (samples of one payload share the true model,
hence Pinocchio's pool); a task's samples are appended to
``samples.jsonl`` in the sweep's folder, one JSON line each, flushed and synced when the task
ends (a line a kill cut short is ignored on reading). Running the same sweep again skips
what is on disk and runs the unfinished tasks whole, so an interrupted sweep resumes to the
same numbers, bit for bit, as one run in one go; so do processes and Dask. The folder's
``sweep.json`` records the spec and a fingerprint (sha256) of every file of the user's the
sweep reads (:func:`fingerprints`): a spec names a file, only its contents tell whether the
rows on disk were computed from the file as it is now, so a resume after an edit is refused
rather than mixing old rows with new ones. A sample that
diverges is recorded with its time and joint; one that fails otherwise is recorded as failed
with the message: neither stops the sweep.

Execution: in this process (``workers=1``), on ``workers`` processes, or on a Dask cluster
(``scheduler``: an address, or ``"local"`` for a cluster on this machine's loopback), in
chunks of many samples per task.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smcpin._io import (
    make_folder,
    nan_for_null,
    parse_json,
    read_json,
    sha256_of,
    shown_file,
    shown_reference,
    strict_json,
    write_text_atomic,
)
from smcpin._validate import check_seed, finite_float, is_number, multiple
from smcpin.columns import check_threads
from smcpin.errors import InputError, SimulationError, SmcpinError, failure, user_stacklevel

JOURNAL = "samples.jsonl"
SPEC_FILE = "sweep.json"
#: the figure a sweep draws in its folder
FIGURE = "error_vs_payload.png"
#: samples per task; fixed, so that in process, on processes and on Dask the same samples are
#: stepped together and give the same numbers to the last bit
CHUNK = 32
#: samples per task with ``batch=False`` (each sample a run of its own)
SINGLE_CHUNK = 4
#: [s] how long to wait for a Dask scheduler to answer
DASK_TIMEOUT = 10.0


def parse_range(text: str) -> tuple[float, ...]:
    """``"A:B:N"``: N values from A to B (linspace); ``"A"`` alone: one value; or a
    comma-separated list."""
    text = text.strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1 or b < a or (n == 1 and a != b):
                raise ValueError
            from smcpin.limits import check

            check("sweep_runs", n, f"range {text!r} asks for {n} values")
            return tuple(float(x) for x in np.linspace(a, b, n))
        return tuple(float(x) for x in text.split(","))
    except InputError:
        raise
    except ValueError:
        raise InputError(
            f"range {text!r}: expected A:B:N (N >= 2 values from A up to B), a value or V1,V2,..."
        ) from None


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs (see the module's docstring).

    ``controllers`` are registered names, entry point names or ``module:Class`` paths;
    ``gains`` maps a controller to its keyword gains (``{"ctm": {"Kp": 100}}``), the others
    run with their defaults; ``reference`` is a reference in the text form of
    :func:`smcpin.references.parse_reference` (None: the robot's default), in the output
    space of every controller of the sweep.
    """

    robot: str
    controllers: tuple[str, ...]
    payloads: tuple[float, ...] = (0.0,)  # [kg] at the end effector; 0: none
    mass_error: float = 0.0  # relative; the bound of the draws when samples > 1
    length_error: float = 0.0
    friction: float = 0.0  # [N m s/rad] extra viscous friction on the true joints
    samples: int = 1
    seed: int = 0
    duration: float = 2.0  # [s]
    control_dt: float | None = None  # [s]; None: each law's default period
    batch: bool = True  # step a task's samples together (False: one run per sample)
    gains: dict[str, dict[str, Any]] = field(default_factory=dict)
    reference: str | None = None

    def __post_init__(self) -> None:
        from smcpin.controllers import find

        if not self.controllers:
            raise InputError("a sweep needs at least one controller")
        object.__setattr__(self, "controllers", tuple(self.controllers))
        if len(set(self.controllers)) != len(self.controllers):
            raise InputError(f"controller given twice: {', '.join(self.controllers)}")
        classes = {name: find(name) for name in self.controllers}
        self._check_gains(classes)
        if self.reference is not None and (not isinstance(self.reference, str) or not self.reference.strip()):
            raise InputError(f"reference must be a reference's text, e.g. 'quintic duration=1', got {self.reference!r}")
        payloads = tuple(finite_float("payload", p, nonnegative=True) for p in self.payloads)
        if not payloads:
            raise InputError("a sweep needs at least one payload value (0 for none)")
        object.__setattr__(self, "payloads", payloads)
        for name in ("mass_error", "length_error"):
            value = finite_float(name, getattr(self, name))
            if not -1.0 < value < 1.0:
                raise InputError(f"{name} must be in (-1, 1), got {value}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "friction", finite_float("friction", self.friction, nonnegative=True))
        if not isinstance(self.samples, int) or isinstance(self.samples, bool) or self.samples < 1:
            raise InputError(f"samples must be a positive integer, got {self.samples!r}")
        from smcpin.limits import check

        runs = len(self.payloads) * self.samples * len(self.controllers)
        check(
            "sweep_runs",
            runs,
            f"a sweep of {len(self.payloads)} payload(s) x {self.samples} draw(s) x "
            f"{len(self.controllers)} controller(s)",
        )
        object.__setattr__(self, "seed", check_seed(self.seed))
        object.__setattr__(self, "duration", finite_float("duration", self.duration, positive=True))
        if self.control_dt is not None:
            object.__setattr__(self, "control_dt", finite_float("control_dt", self.control_dt, positive=True))
        for name, cls in classes.items():
            period = self.control_dt or cls.default_control_dt
            multiple("duration", self.duration, period, of=f"{name}'s control period")

    def _check_gains(self, classes: dict[str, Any]) -> None:
        if not isinstance(self.gains, dict):
            raise InputError(f"gains must map a controller to its gains, got {self.gains!r}")
        from smcpin.controllers.base import _typed_gains

        typed = {}
        for name, gains in self.gains.items():
            if name not in classes:
                raise InputError(f"gains for {name!r}, which is not a controller of the sweep ({', '.join(classes)})")
            if not isinstance(gains, dict):
                raise InputError(f"gains of {name!r} must be a mapping of gain names to values, got {gains!r}")
            classes[name](**gains)  # a gain the law does not have, or a bad value, fails here, in one line
            # a true/false gain as the law reads it (off, no, 0 and false are one sweep, one folder)
            typed[name] = _typed_gains(name, classes[name].Params, gains)
        object.__setattr__(self, "gains", typed)

    def law(self, name: str) -> Any:
        """A fresh instance of controller ``name`` with the spec's gains."""
        from smcpin.controllers import make_controller

        return make_controller(name, **self.gains.get(name, {}))

    def to_dict(self) -> dict[str, Any]:
        """The spec as plain JSON values: what ``sweep.json`` holds and workers receive."""
        d = asdict(self)
        d["controllers"], d["payloads"] = list(self.controllers), list(self.payloads)
        d["gains"] = json.loads(json.dumps(self.gains, default=_plain))
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SweepSpec:
        """The spec :meth:`to_dict` wrote (or :func:`describe`: its ``inputs`` are the files'
        fingerprints, not part of the spec)."""
        d = {k: v for k, v in d.items() if k != "inputs"}
        return cls(**{**d, "controllers": tuple(d["controllers"]), "payloads": tuple(d["payloads"])})

    def jobs(self) -> list[Job]:
        """Every sample, controller by controller, payload by payload, draw by draw."""
        return [
            Job(name, i, j, p)
            for name in self.controllers
            for i, p in enumerate(self.payloads)
            for j in range(self.samples)
        ]


@dataclass(frozen=True)
class Job:
    """One sample of a sweep: a controller on draw ``sample`` of payload ``payload_index``
    (``payload`` [kg])."""

    controller: str
    payload_index: int
    sample: int
    payload: float

    @property
    def id(self) -> str:
        """``controller/pI/sJ``: the sample's key in the journal and the results."""
        return f"{self.controller}/p{self.payload_index}/s{self.sample}"


def draw(spec: SweepSpec, robot: Any, payload_index: int, sample: int) -> dict[str, Any]:
    """The uncertainty of draw ``(payload_index, sample)``: seeded by ``(seed, i, j)`` only."""
    from smcpin.robots import link_joints

    n_links, nv = len(link_joints(robot.model)), robot.nv
    if spec.samples == 1:
        return {
            "mass_error": [spec.mass_error] * n_links,
            "length_error": [spec.length_error] * n_links,
            "friction": [spec.friction] * nv,
        }
    rng = np.random.default_rng([spec.seed, payload_index, sample])
    return {
        "mass_error": rng.uniform(-abs(spec.mass_error), abs(spec.mass_error), n_links).tolist(),
        "length_error": rng.uniform(-abs(spec.length_error), abs(spec.length_error), n_links).tolist(),
        "friction": rng.uniform(0.0, spec.friction, nv).tolist(),
    }


_ROBOTS: dict[str, Any] = {}


def _uncertainty(job: Job, drawn: dict[str, Any]) -> Any:
    """The sample's uncertainty: its payload at the end effector, its drawn model errors."""
    from smcpin.uncertainty import ModelError, Payload, Uncertainty

    return Uncertainty(
        payloads=(Payload(job.payload),) if job.payload > 0 else (),
        model_error=ModelError(mass=drawn["mass_error"], length=drawn["length_error"]),
    )


def _reduce(row: dict[str, Any], metrics: dict[str, list[float]]) -> None:
    """A row's figures: every metric of the run (the standard ones and the law's own, such
    as ``s_max`` or ``nu2_tv``) on its worst channel; NaN where a metric has no value."""
    for key in ("error_rms", "error_max", "control_tv"):
        row[key] = math.nan
    for key, values in metrics.items():
        finite = [v for v in values if v == v]
        row[key] = float(max(finite)) if finite else math.nan


def cached_robot(name: str, sha256: str | None = None) -> Any:
    """The robot ``name``, loaded once per process (every sample of a sweep uses it).
    ``sha256``: the fingerprint of its URDF file that the sweep recorded: a robot this
    process loaded from another version of the file (edited between two sweeps of one
    session, or under a Dask worker that outlives its sweep) is loaded again, and refused if
    the file is not that version either (edited while the sweep runs)."""
    from smcpin.robots import load_robot

    robot = _ROBOTS.get(name)
    if robot is None or (sha256 is not None and robot.urdf_sha256 != sha256):
        robot = _ROBOTS[name] = load_robot(name)
        if sha256 is not None and robot.urdf_sha256 != sha256:
            raise InputError(
                f"robot file {name} changed while the sweep ran: its rows would mix two models; run the sweep again"
            )
    return robot


def _law_file(cls: type) -> Path | None:
    """The source file of a law's module, unless the law is smcpin's own (it comes with the
    installed package) or has no file (defined in an interactive session)."""
    module = cls.__module__
    if module == "smcpin" or module.startswith("smcpin."):
        return None
    file = getattr(sys.modules.get(module), "__file__", None)
    if not isinstance(file, str) or not Path(file).is_file():
        return None
    return Path(file).resolve()


def fingerprints(spec: SweepSpec) -> dict[str, dict[str, str]]:
    """Every file of the user's that ``spec``'s sweep reads, by its role (``"robot"``: a
    URDF given by path, ``"reference"``: a CSV or npz file, ``"controller NAME"``: the
    source file of a user's law's module) as ``{"path": ..., "sha256": ...}``, the path as the
    sweep names it (the robot's and the reference's as given, a law's module by its file
    name: no folder of the user's that the arguments do not name). Computed once per sweep;
    this process's robot is loaded again if its file changed since it was loaded, so that
    the rows are computed from the file fingerprinted."""
    from smcpin.controllers import find
    from smcpin.references import reference_file
    from smcpin.robots import user_urdf

    found: dict[str, dict[str, str]] = {}
    path = user_urdf(cached_robot(spec.robot))
    if path is not None:
        found["robot"] = {"path": spec.robot, "sha256": sha256_of(path)}
        cached_robot(spec.robot, found["robot"]["sha256"])
    reference = None if spec.reference is None else reference_file(spec.reference)
    if reference is not None and reference.is_file():  # (one that does not exist: check_references)
        found["reference"] = {"path": str(reference), "sha256": sha256_of(reference)}
    for name in spec.controllers:
        source = _law_file(find(name))
        if source is not None:
            found[f"controller {name}"] = {"path": source.name, "sha256": sha256_of(source)}
    return found


def describe(spec: SweepSpec, inputs: dict[str, dict[str, str]]) -> dict[str, Any]:
    """What ``sweep.json`` holds: the spec and, if the sweep reads files of the user's, their
    fingerprints (``inputs``); a sweep that reads none is described as before fingerprints
    were recorded, so that its folder resumes under either version."""
    return {**spec.to_dict(), "inputs": inputs} if inputs else spec.to_dict()


def digest(spec: SweepSpec, inputs: dict[str, dict[str, str]] | None = None) -> str:
    """Eight hex digits naming the sweep's default folder: of the spec and of its input files'
    contents (not their paths), so that a sweep run again after an edit of a file lands in a
    folder of its own; ``inputs``: :func:`fingerprints`, computed if not given."""
    found = fingerprints(spec) if inputs is None else inputs
    named = {**spec.to_dict(), "inputs": {role: f["sha256"] for role, f in found.items()}} if found else spec.to_dict()
    return hashlib.sha256(json.dumps(named, sort_keys=True).encode()).hexdigest()[:8]


def _reference(spec: SweepSpec, robot: Any, law: Any) -> Any:
    from smcpin.simulate import reference_from_text

    return None if spec.reference is None else reference_from_text(spec.reference, robot, law.output, spec.duration)


def run_rollouts(spec: SweepSpec, controller: str, jobs: list[Job], threads: int = 1) -> list[dict[str, Any]]:
    """Samples of one controller stepped together as the columns of one run
    (:func:`smcpin.simulate_many`, its pooled calls on ``threads`` threads), reduced to
    rows; a failing run fails its rows, never the sweep."""
    from smcpin.plant import PlantOptions
    from smcpin.simulate import simulate_many

    robot = cached_robot(spec.robot)
    draws = [draw(spec, robot, j.payload_index, j.sample) for j in jobs]
    rows = [{"id": j.id, **asdict(j), **d} for j, d in zip(jobs, draws, strict=True)]
    try:
        law = spec.law(controller)
        results = simulate_many(
            robot,
            law,
            _reference(spec, robot, law),
            uncertainties=[_uncertainty(j, d) for j, d in zip(jobs, draws, strict=True)],
            plant=[PlantOptions(damping=d["friction"]) for d in draws],
            duration=spec.duration,
            control_dt=spec.control_dt,
            threads=threads,
            bounds=declared(spec),
        )
    except (Exception, SystemExit) as err:  # a failing task fails its rows, never the sweep (a law may not end it)
        message = failure(err)
        partial = getattr(err, "results", None) or [None] * len(rows)
        for row, result in zip(rows, partial, strict=True):
            row.update(status="failed", message=message)
            if result is not None and result.status == "diverged" and result.divergence is not None:
                d = result.divergence
                row.update(status="diverged", t_diverged=d["time"], where=f"{d['quantity']} of {d['joint']}")
        return rows
    for row, result in zip(rows, results, strict=True):
        row["status"] = result.status
        if result.divergence is not None:
            row.update(
                t_diverged=result.divergence["time"],
                where=f"{result.divergence['quantity']} of {result.divergence['joint']}",
            )
        try:
            _reduce(row, result.metrics() if len(result.time) > 1 else {})
        except SmcpinError as err:  # the law's own metrics failed (derived_metrics): its row fails
            row.update(status="failed", message=failure(err))
        row.update(
            steps=int(result.timing["steps"]), loop_s=float(result.timing["loop_s"]) / len(jobs), rollouts=len(jobs)
        )
    return rows


def declared(spec: SweepSpec) -> Any:
    """The bounds a sweep declares to the laws' design rules: its largest payload and its
    error bounds (every draw falls within them)."""
    from smcpin.bounds import Bounds

    return Bounds(payload=max(spec.payloads), mass_error=spec.mass_error, length_error=spec.length_error)


def check_references(spec: SweepSpec) -> None:
    """Each controller's reference (the spec's, or the robot's default) parses and is in its
    output space: a bad reference is refused before the sweep runs or writes anything."""
    if spec.reference is None:
        return
    from smcpin.simulate import tabulate

    robot = cached_robot(spec.robot)
    for name in spec.controllers:
        law = spec.law(name)
        reference = _reference(spec, robot, law)
        dim = law.output.dim(robot.model)
        if reference.dim != dim:
            raise InputError(
                f"reference {spec.reference!r} has {reference.dim} channels; controller {name!r} tracks {dim} "
                f"({law.output.kind})"
            )
        period = spec.control_dt or law.default_control_dt
        tabulate(reference, round(spec.duration / period), period)  # refused as a run would, before any runs


def law_paths(spec: SweepSpec, elsewhere: bool) -> dict[str, str]:
    """Each controller's import path, by which another process finds a law registered in
    this one; ``elsewhere``: the sweep runs on other processes, so a law defined in
    ``__main__`` (which they cannot import) is refused."""
    from smcpin.controllers import find, import_path

    paths = {name: import_path(find(name)) for name in spec.controllers}
    for name, path in paths.items():
        if elsewhere and path.startswith("__main__:"):
            raise InputError(
                f"controller {name!r} is defined in the script being run ({path}): worker processes cannot "
                "import it; move it into a module on the path, or run with one worker"
            )
    return paths


def run_chunk(
    spec_dict: dict[str, Any], jobs: list[dict[str, Any]], paths: dict[str, str] | None = None, threads: int = 1
) -> tuple[list[dict[str, Any]], list[tuple[str, str]]]:
    """A task: samples of one controller in one process (the unit of work for processes and
    Dask), stepped together (or one by one with ``batch=False``). ``spec_dict``: the spec as
    :func:`describe` gives it (a worker's robot must be of the URDF fingerprinted in it, as
    a Dask worker may have loaded an older one for an earlier sweep); ``paths``: the import path
    of each controller, for a worker process where a law registered by name in the parent
    is not known; ``threads``: Pinocchio threads of each batch's pooled calls. Returns the
    rows and the distinct warnings of the task (its category's import path and its text),
    which the sweep says once, in its own process, in its own format."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rows = _run_task(spec_dict, jobs, paths, threads)
    said = ((f"{w.category.__module__}:{w.category.__qualname__}", str(w.message)) for w in caught)
    return rows, list(dict.fromkeys(said))


def _say_once(said: list[tuple[str, str]], seen: set[tuple[str, str]]) -> None:
    """Warn, in this process, each warning of a task not said before in this sweep, in its
    own category where it can be imported (else as a UserWarning)."""
    import importlib

    for path, message in said:
        if (path, message) in seen:
            continue
        seen.add((path, message))
        module, _, name = path.partition(":")
        try:
            category = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):
            category = UserWarning
        if not (isinstance(category, type) and issubclass(category, Warning)):
            category = UserWarning
        warnings.warn(message, category, stacklevel=user_stacklevel())


def _run_task(
    spec_dict: dict[str, Any], jobs: list[dict[str, Any]], paths: dict[str, str] | None, threads: int
) -> list[dict[str, Any]]:
    if paths:
        from smcpin.controllers import REGISTRY, available, find, register

        known = available()
        for name, path in paths.items():
            if ":" not in name and name not in known and name not in REGISTRY:  # registered in the parent only
                register(find(path), name)
    spec = SweepSpec.from_dict(spec_dict)
    robot = (spec_dict.get("inputs") or {}).get("robot")
    if robot:  # a worker's robot is the one of the file the sweep fingerprinted
        cached_robot(spec.robot, robot["sha256"])
    todo = [Job(**j) for j in jobs]
    rows: list[dict[str, Any]] = []
    for name in dict.fromkeys(j.controller for j in todo):
        group = [j for j in todo if j.controller == name]
        for part in [group] if spec.batch else [[j] for j in group]:
            rows.extend(run_rollouts(spec, name, part, threads))
    order = {j.id: k for k, j in enumerate(todo)}
    return sorted(rows, key=lambda r: order[r["id"]])


def _plain(x: Any) -> Any:
    if isinstance(x, np.ndarray | np.generic):
        return np.asarray(x).tolist()
    raise TypeError(f"cannot store a gain of type {type(x).__name__} in a sweep description")


@dataclass
class Sweep:
    """A sweep's rows (one per sample) and where they are kept."""

    spec: SweepSpec
    rows: list[dict[str, Any]] = field(default_factory=list)
    folder: Path | None = None
    skipped: int = 0  # samples found on disk and not run again
    inputs: dict[str, dict[str, str]] = field(default_factory=dict)  # the files read (:func:`fingerprints`)

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per controller: counts, and quantiles of error_rms / error_max / control_tv over the
        completed samples."""
        out: dict[str, dict[str, Any]] = {}
        for name in self.spec.controllers:
            rows = [r for r in self.rows if r["controller"] == name]
            done = [r for r in rows if r["status"] == "completed"]
            entry: dict[str, Any] = {
                "samples": len(rows),
                "completed": len(done),
                "diverged": sum(r["status"] == "diverged" for r in rows),
                "failed": sum(r["status"] == "failed" for r in rows),
            }
            for key in ("error_rms", "error_max", "control_tv"):
                values = np.array([r[key] for r in done], dtype=float)
                entry[key] = (
                    {
                        "median": float(np.median(values)),
                        "p10": float(np.quantile(values, 0.1)),
                        "p90": float(np.quantile(values, 0.9)),
                        "max": float(values.max()),
                    }
                    if len(values)
                    else None
                )
            out[name] = entry
        return out

    def by_payload(self, key: str = "error_rms") -> dict[str, list[tuple[float, float, float, float]]]:
        """Per controller: (payload, median, p10, p90) of ``key`` over the completed draws."""
        out: dict[str, list[tuple[float, float, float, float]]] = {}
        for name in self.spec.controllers:
            line = []
            for i, p in enumerate(self.spec.payloads):
                values = [
                    r[key]
                    for r in self.rows
                    if r["controller"] == name and r["payload_index"] == i and r["status"] == "completed"
                ]
                if values:
                    v = np.array(values, dtype=float)
                    line.append((p, float(np.median(v)), float(np.quantile(v, 0.1)), float(np.quantile(v, 0.9))))
            out[name] = line
        return out

    def table(self) -> str:
        """The text ``smcpin sweep`` prints: per controller the counts of completed, diverged
        and failed samples and the median [p10 - p90] of ``error_rms``, ``error_max`` and
        ``control_tv`` (worst joint) over the completed ones."""
        s = self.spec
        width = max(18, *(len(name) + 2 for name in s.controllers))
        lines = [
            f"sweep on {s.robot}: payloads {s.payloads[0]:g}..{s.payloads[-1]:g} kg ({len(s.payloads)}), "
            f"{s.samples} draw(s) of mass error {s.mass_error:g}, length error {s.length_error:g}, "
            f"friction {s.friction:g}; {s.duration:g} s, seed {s.seed}. Over the completed samples: median [p10 - p90]",
        ]
        from smcpin.controllers import find

        rows = []
        for name, e in self.summary().items():
            cells = []
            for key in ("error_rms", "error_max", "control_tv"):
                q = e[key]
                cells.append(f"{q['median']:.3g} [{q['p10']:.3g} - {q['p90']:.3g}]" if q else "-")
            unit = self._error_unit(name)
            cells[0] += f" {unit}" if e["error_rms"] else ""
            cells[1] += f" {unit}" if e["error_max"] else ""
            cells[2] += f" {find(name).command_unit}/s" if e["control_tv"] else ""
            rows.append((f"{name:<{width}}{e['completed']:>6}{e['diverged']:>6}{e['failed']:>6}", cells))
        # each column as wide as its header and its widest cell, two spaces apart at least
        widths = [max(w, *(len(c[k]) + 2 for _, c in rows)) for k, w in enumerate((38, 38, 40))]
        headers = ("error_rms [output]", "error_max [output]", "control_tv [command/s]")
        lines.append(
            f"{'controller':<{width}}{'done':>6}{'div.':>6}{'fail':>6}"
            + "".join(f"{h:>{w}}" for h, w in zip(headers, widths, strict=True))
        )
        for counts, cells in rows:
            lines.append(counts + "".join(f"{c:>{w}}" for c, w in zip(cells, widths, strict=True)))
        failed = [r for r in self.rows if r["status"] == "failed"]
        if failed:  # why, in the words of the first failure (the rows hold every message)
            message = " ".join(str(failed[0].get("message") or "no message").split())
            message = message if len(message) <= 200 else message[:197] + "..."
            lines.append(f"first failure ({len(failed)} failed): {failed[0]['id']}: {message}")
        return "\n".join(lines)

    def _error_unit(self, controller: str) -> str:
        """The unit of a controller's error in this sweep: its output's (a frame's m), or the
        robot's joints' (rad, m for a prismatic joint, "rad or m" on a mix)."""
        from smcpin.outputs import Output, joint_units, parse_output, unit_of

        output = self.spec.gains.get(controller, {}).get("output")
        if isinstance(output, str):
            output = parse_output(output)
        if isinstance(output, Output) and output.kind != "joints":
            return output.unit
        return unit_of(joint_units(cached_robot(self.spec.robot).model))

    def figure(self, path: Path) -> Path:
        """Error (median, p10-p90 band) against payload, one line per controller."""
        from smcpin.plotting import _pyplot, save_figure

        plt = _pyplot()
        fig, ax = plt.subplots(figsize=(7, 4))
        for name, line in self.by_payload().items():
            if not line:
                continue
            p, med, lo, hi = (np.array(x) for x in zip(*line, strict=True))
            ax.plot(p, med, marker="o", markersize=3, label=name)
            if self.spec.samples > 1:
                ax.fill_between(p, lo, hi, alpha=0.2)
        ax.set(
            xlabel="payload [kg]",
            ylabel="error_rms [rad] (worst joint)",
            yscale="log",
            title=f"sweep on {shown_file(self.spec.robot)}: {self.spec.samples} draw(s) per payload",
        )
        if ax.get_lines():  # no legend (and no matplotlib warning) where no law completed a sample
            ax.legend(fontsize="small")
        return save_figure(fig, path)

    def to_json(self) -> dict[str, Any]:
        """What ``--json`` writes: the spec, the fingerprints of the files it read, the
        :meth:`summary` and every sample's row."""
        spec = self.spec.to_dict()  # a report: the user's files by their names (sweep.json keeps the paths)
        spec.update(robot=shown_file(spec["robot"]), reference=shown_reference(spec["reference"]))
        inputs = {role: {**f, "path": shown_file(f["path"])} for role, f in self.inputs.items()}
        return {"spec": spec, "inputs": inputs, "summary": self.summary(), "rows": self.rows}


def _lock(folder: Path) -> Any:
    """An exclusive lock on the sweep's folder for as long as the returned file is open."""
    try:
        import fcntl
    except ImportError:  # not a POSIX system
        raise InputError(
            "a sweep folder (--out) needs POSIX file locks (fcntl), which this platform lacks: run without --out"
        ) from None

    _own_files(folder)
    fh = open(folder / ".lock", "a")
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise InputError(f"another sweep is writing to {folder}: wait for it, or use another --out folder") from None
    return fh


def _a_sweeps_folder(folder: Path) -> None:
    """Refuse an existing folder that holds files and is not a sweep's (no ``sweep.json``):
    the sweep would replace a file of the user's (its figure, :data:`FIGURE`) and
    add its own among them. A new or empty folder is made a sweep's; a sweep's resumes."""
    if not folder.is_dir() or (folder / SPEC_FILE).exists() or (folder / JOURNAL).exists():
        return  # (a journal without its description is refused when it is read)
    try:
        found = sorted(p.name for p in folder.iterdir() if p.name != ".lock")
    except OSError as err:
        raise InputError(f"cannot read the folder {folder}: {err.strerror or err}") from None
    if found:
        shown = ", ".join(found[:3]) + (", ..." if len(found) > 3 else "")
        raise InputError(
            f"--out {folder} is a folder of other files ({shown}), not a sweep's (it has no {SPEC_FILE}): "
            "give a new or empty folder, or the folder of this sweep to resume it"
        )


def _own_files(folder: Path) -> None:
    """Refuse a sweep folder whose journal, description or lock is a symlink: appending to
    it would write wherever it points."""
    for name in (JOURNAL, SPEC_FILE, ".lock"):
        path = folder / name
        if path.is_symlink() or (path.exists() and not path.is_file()):
            kind = "a symlink" if path.is_symlink() else "not a regular file"
            raise InputError(f"{path} is {kind}: a sweep writes only files of its own; remove it or use another --out")


class JournalWarning(UserWarning):
    """A sweep folder's journal held damaged rows (cut short, not UTF-8, not JSON, or not
    a row of this sweep as :func:`run_rollouts` writes it): they were ignored, and their
    samples run again."""


def _same_sweep(stored: dict[str, Any], spec: SweepSpec) -> bool:
    """Whether a folder's ``sweep.json`` describes ``spec``: as written, or once read as a
    spec (a folder written before a gain's true/false was held as the law reads it, with
    ``gravity: "off"``, is the sweep of ``gravity: false``)."""
    described = {k: v for k, v in stored.items() if k != "inputs"}
    if described == spec.to_dict():
        return True
    try:
        return SweepSpec.from_dict(described).to_dict() == spec.to_dict()
    except (InputError, TypeError, KeyError, ValueError):  # a description of no sweep of ours
        return False


def _read_journal(folder: Path, spec: SweepSpec, inputs: dict[str, dict[str, str]]) -> list[dict[str, Any]]:
    """The rows of ``folder``'s journal that belong to ``spec``'s sweep on the files
    ``inputs`` fingerprints (:func:`check_inputs`), each checked against what
    :func:`run_rollouts` writes (:func:`check_row`); the others are counted, said in one
    warning, and run again."""
    spec_path = folder / SPEC_FILE
    if not spec_path.exists() and (folder / JOURNAL).exists():
        raise InputError(
            f"{folder / JOURNAL} has no {SPEC_FILE} beside it: its sweep is unknown; use another --out folder"
        )
    if spec_path.exists():
        stored = read_json(spec_path, "sweep description")
        if not isinstance(stored, dict) or not _same_sweep(stored, spec):
            raise InputError(
                f"{folder} holds a different sweep ({spec_path}); use another --out folder or the same arguments"
            )
        check_inputs(folder, stored.get("inputs"), inputs)
    journal = folder / JOURNAL
    if not journal.exists():
        return []
    try:
        data = journal.read_bytes()
    except OSError as err:
        raise InputError(f"cannot read the sweep journal {journal}: {err.strerror or err}") from None
    jobs = {j.id: j for j in spec.jobs()}
    rows, damaged = [], 0
    lines = data.split(b"\n")
    for k, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            row = parse_json(line, "a journal row", strict=True)  # as run_rollouts writes it
            if isinstance(row, dict):  # a figure that was not finite was written as null
                row = nan_for_null(row)
            check_row(row, jobs)
        except InputError:
            # the last line may have been cut short by a kill: that sample runs again, silently
            damaged += k < len(lines) - 1
            continue
        rows.append(row)
    if damaged:
        warnings.warn(
            f"{journal}: {damaged} damaged row(s) ignored (not rows of this sweep); their samples run again",
            JournalWarning,
            stacklevel=3,
        )
    return rows


def check_inputs(folder: Path, recorded: Any, inputs: dict[str, dict[str, str]]) -> None:
    """Refuse to resume the sweep in ``folder`` unless the files it read (``recorded`` in its
    ``sweep.json``) are, by their contents, the ones this run reads (``inputs``): its rows
    and the new ones would otherwise come from two versions of a file. A description written
    before fingerprints were recorded (``recorded`` None) resumes if this sweep reads no
    file of the user's (then nothing could have changed), and is refused if it does (whether
    a file changed cannot be told)."""
    spec_path = folder / SPEC_FILE
    fix = f"remove {folder} to run the sweep again, or give another --out"
    if recorded is None:
        if inputs:
            path = next(iter(inputs.values()))["path"]
            raise InputError(
                f"{spec_path} was written by an earlier smcpin and records no fingerprint of {path}: "
                f"whether it changed since cannot be told; {fix}"
            )
        return
    if not isinstance(recorded, dict):
        raise InputError(f"{spec_path}: its inputs are not a mapping of files to fingerprints; {fix}")
    for role in sorted(set(recorded) | set(inputs)):
        old, new = recorded.get(role), inputs.get(role)
        if new is None:
            raise InputError(f"the sweep in {folder} read a file ({role[:60]!r}) that this one does not; {fix}")
        if not isinstance(old, dict) or old.get("sha256") != new["sha256"]:
            what = {"robot": "robot file", "reference": "reference file"}.get(role, f"{role}'s module")
            raise InputError(
                f"{what} {new['path']} changed since the sweep in {folder} began: its rows would mix the "
                f"file's old and new contents; {fix}"
            )


#: a journal row's fields: name -> the types it may have (float metrics may be NaN)
_ROW = {
    "id": (str,),
    "controller": (str,),
    "payload_index": (int,),
    "sample": (int,),
    "payload": (int, float),
    "status": (str,),
    "mass_error": (list,),
    "length_error": (list,),
    "friction": (list,),
}
_DONE = {"error_rms": (int, float), "error_max": (int, float), "control_tv": (int, float), "steps": (int,)}


def check_row(row: Any, jobs: dict[str, Job]) -> None:
    """Refuse (:class:`InputError`) a journal row that :func:`run_rollouts` would not
    have written for one of ``jobs``: its keys, their types, its job's fields."""
    if not isinstance(row, dict):
        raise InputError(f"a journal row is {type(row).__name__}, expected an object")
    fields = {**_ROW, **(_DONE if row.get("status") == "completed" else {})}
    for key, kinds in fields.items():
        value = row.get(key)
        if isinstance(value, bool) or not isinstance(value, kinds):
            raise InputError(f"journal row field {key!r} is {type(value).__name__}")
    job = jobs.get(row["id"])
    if job is None or (row["controller"], row["payload_index"], row["sample"], row["payload"]) != (
        job.controller,
        job.payload_index,
        job.sample,
        job.payload,
    ):
        raise InputError(f"journal row {row['id'][:40]!r} is not a sample of this sweep")
    if row["status"] not in ("completed", "diverged", "failed"):
        raise InputError(f"journal row status {row['status'][:20]!r}")
    for key, value in row.items():
        if isinstance(value, int | float) and not isinstance(value, bool) and not is_number(value):
            raise InputError(f"journal row field {key[:40]!r} is beyond the floats")
        if isinstance(value, list) and not all(is_number(x) for x in value):
            raise InputError(f"journal row field {key[:40]!r} is not a list of numbers")


def _tasks(spec: SweepSpec, chunk: int | None = None) -> list[list[Job]]:
    """The sweep cut into fixed tasks, controller by controller: CHUNK samples stepped together
    (SINGLE_CHUNK with ``batch=False``, so that the samples reach the journal often)."""
    out: list[list[Job]] = []
    for name in spec.controllers:
        jobs = [j for j in spec.jobs() if j.controller == name]
        out.extend(_chunks(jobs, chunk or (CHUNK if spec.batch else SINGLE_CHUNK)))
    return out


def _chunks(items: Sequence[Any], size: int) -> Iterable[list[Any]]:
    for k in range(0, len(items), size):
        yield list(items[k : k + size])


def run(
    spec: SweepSpec,
    *,
    folder: str | os.PathLike[str] | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    chunk: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    threads: int = 1,
) -> Sweep:
    """Run (or resume, when ``folder`` holds part of it) the sweep ``spec``: on ``workers``
    processes (or Dask workers), each batch's pooled Pinocchio calls on ``threads`` threads
    (keep ``workers * threads`` within the cores; the rows do not depend on either)."""
    if not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    threads = check_threads(threads)
    inputs = fingerprints(spec)  # once per sweep: what its rows are computed from
    check_references(spec)  # before anything is written or run
    out = Sweep(spec, inputs=inputs)
    described = describe(spec, inputs)  # sweep.json, and what the workers receive
    journal = lock = None
    done: dict[str, dict[str, Any]] = {}
    ids = {j.id for j in spec.jobs()}
    if folder is not None:
        _a_sweeps_folder(Path(folder))
        out.folder = make_folder(Path(folder))
        lock = _lock(out.folder)
        try:  # a folder that cannot be taken up releases its lock at once
            for row in _read_journal(out.folder, spec, inputs):  # rows of this sweep's grid and files only
                done[row["id"]] = row
            write_text_atomic(out.folder / SPEC_FILE, json.dumps(described, sort_keys=True))
            path = out.folder / JOURNAL
            torn = path.exists() and path.stat().st_size > 0 and not path.read_bytes().endswith(b"\n")
            journal = open(path, "a", encoding="utf-8")  # closed in the finally below
            if torn:  # end the line a kill cut short, so that the next row starts on its own line
                journal.write("\n")
        except BaseException:
            lock.close()
            raise
    out.skipped = len(done)
    finished: dict[str, dict[str, Any]] = dict(done)
    total = len(ids)

    seen: set[tuple[str, str]] = set()

    def record(task: tuple[list[dict[str, Any]], list[tuple[str, str]]]) -> None:
        rows, said = task
        rows = [r for r in rows if r["id"] not in finished]  # a task re-run for its missing samples
        for row in rows:
            finished[row["id"]] = row
            if journal is not None:
                journal.write(strict_json(row) + "\n")  # one call per line; flushed below
        if journal is not None:
            journal.flush()
            os.fsync(journal.fileno())
        if progress is not None:
            progress(len(finished), total)
        _say_once(said, seen)  # after the rows are kept: a warning turned into an error loses none

    try:
        # the tasks are fixed slices of the whole sweep: a task with a sample missing runs
        # again whole, so its samples are stepped with the same companions as in one go
        tasks = [[asdict(j) for j in c] for c in _tasks(spec, chunk) if any(j.id not in done for j in c)]
        if tasks:
            paths = law_paths(spec, elsewhere=scheduler is not None or workers > 1)
            if scheduler is not None:
                _run_dask(described, tasks, paths, scheduler, workers, record, threads)
            elif workers == 1:
                for task in tasks:
                    record(run_chunk(described, task, None, threads))
            else:
                _run_processes(described, tasks, paths, workers, record, threads)
    except WorkerDied as err:  # named with the folder that keeps the finished samples
        died = WorkerDied(err.unfinished, out.folder)
        died.sweep = out  # its rows, the finished samples, are set below
        raise died from None
    finally:
        if journal is not None:
            journal.close()
        if lock is not None:
            lock.close()  # releases the folder's lock
        order = {j.id: k for k, j in enumerate(spec.jobs())}
        out.rows = sorted(finished.values(), key=lambda r: order.get(r["id"], len(order)))
    return out


def _run_processes(
    described: dict[str, Any],
    tasks: list[list[dict[str, Any]]],
    paths: dict[str, str],
    workers: int,
    record: Any,
    threads: int,
) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp
    import signal
    import threading
    from concurrent.futures.process import BrokenProcessPool

    from smcpin._process import die_with_parent

    context = mp.get_context("spawn")  # a clean interpreter per worker (Pinocchio, OpenMP)
    # workers end with the sweep: a killed sweep takes them with it (Linux), and a SIGTERM
    # is turned into the interruption below, which stops them before the sweep exits
    pool = cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=die_with_parent, initargs=(os.getpid(),)
    )
    previous = None
    if threading.current_thread() is threading.main_thread():

        def interrupted(signum: int, frame: Any) -> None:
            raise KeyboardInterrupt(f"signal {signum}")

        previous = signal.signal(signal.SIGTERM, interrupted)
    try:
        futures = {pool.submit(run_chunk, described, task, paths, threads): task for task in tasks}
        # a worker died: every unfinished task is lost with it (the pool breaks)
        _gather(futures, cf.as_completed(futures), BrokenProcessPool, record)
    except BaseException:
        # stop now: the finished tasks are on disk, the running ones are lost with their workers
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    pool.shutdown()


def _gather(
    futures: dict[Any, list[dict[str, Any]]], completed: Any, lost_by: type[BaseException], record: Any
) -> None:
    """Record each task's rows as its future completes (``completed``, in any order); a
    future that raises ``lost_by`` (its worker died) loses its task: one :class:`WorkerDied`
    names those samples once every other task has been recorded."""
    lost: list[list[dict[str, Any]]] = []
    for future in completed:
        try:
            done = future.result()
        except lost_by:
            lost.append(futures[future])
            continue
        record(done)
    if lost:
        raise WorkerDied(_ids(lost))


def _ids(tasks: list[list[dict[str, Any]]]) -> list[str]:
    """The ids of the samples of ``tasks`` (as a sweep's rows name them), sorted."""
    return sorted(Job(**job).id for task in tasks for job in task)


class WorkerDied(SimulationError):
    """A worker process of a sweep died (ended by a signal, or by ``os._exit`` in a law),
    which takes every task that had not finished with it: the finished ones are kept.

    Attributes:
        unfinished: the ids of the samples that did not finish.
        sweep: the sweep as far as it went: its ``rows`` are the finished samples.
    """

    sweep: Any = None

    def __init__(self, unfinished: list[str], folder: Path | None = None) -> None:
        self.unfinished = unfinished
        shown = ", ".join(unfinished[:3]) + (f", ... ({len(unfinished)} in all)" if len(unfinished) > 3 else "")
        kept = (
            f"the finished samples are kept in {folder / JOURNAL}: the same command runs the rest"
            if folder is not None
            else "the finished samples are the rows of this error's .sweep (a sweep given a folder keeps them)"
        )
        super().__init__(
            f"a worker process died (killed, or ended by os._exit or a crash in a law) before these samples "
            f"finished: {shown}; {kept}"
        )


def local_cluster(workers: int) -> Any:
    """A Dask cluster of ``workers`` single-threaded processes on this machine, listening on
    127.0.0.1 only (scheduler and workers). No dashboard: Dask's scheduler always starts an
    HTTP server, so it gets no routes at all and a free port of 127.0.0.1 (not 8787)."""
    import logging

    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.http.routes": []}):
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            scheduler_kwargs={"dashboard": False},
            processes=True,
            silence_logs=logging.ERROR,
        )


def _run_dask(
    described: dict[str, Any],
    tasks: list[list[dict[str, Any]]],
    paths: dict[str, str],
    scheduler: str,
    workers: int,
    record: Any,
    threads: int,
) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("--scheduler needs Dask: pip install 'smcpin[dask]'") from None
    import dask

    cluster = None
    if scheduler == "local":
        cluster = local_cluster(workers)
        client = Client(cluster)
    else:
        if not re.fullmatch(r"(tcp|tls)://[^\s:/]+:\d{1,5}", scheduler):
            raise InputError(f"--scheduler {scheduler!r}: expected a Dask scheduler address tcp://HOST:PORT")
        try:
            # a service that is not a Dask scheduler must fail in seconds, not hang
            wait = f"{DASK_TIMEOUT:g}s"
            with dask.config.set({"distributed.comm.timeouts.connect": wait, "distributed.comm.timeouts.tcp": wait}):
                client = Client(scheduler, timeout=DASK_TIMEOUT)
        except Exception as err:
            raise InputError(f"cannot use the Dask scheduler at {scheduler}: {type(err).__name__}: {err}") from None
    from distributed import KilledWorker

    try:
        futures = {client.submit(run_chunk, described, task, paths, threads, pure=False): task for task in tasks}
        # a task whose worker died (as often as Dask allows) is lost
        _gather(futures, as_completed(futures), KilledWorker, record)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
