"""``smcpin bench``: what a closed-loop step costs, against a minimal hand-written loop.

Everything is timed in one process, interleaved over several rounds (a 2-core machine is
noisy: compare ratios within one run, not absolute times across runs), and reported as
median and min-max over the rounds:

- microseconds per closed-loop step (reference + control law + plant advance, 1 kHz, the
  default RK4 plant) of :func:`smcpin.simulate` for every registered controller on
  ``lee1991`` and on the Panda (the voltage laws drive their DC motors, whose current is
  integrated too);
- beside it, in the same rounds, a minimal hand-written Pinocchio loop doing the same
  computed-torque math (one ``rnea`` for the law, ``aba`` + RK4, the URDF's damping and
  effort limits applied as the plant does), and the plant's RK4 step alone;
- each law's ``compute`` alone, replayed over the states of a run, so that a step's cost
  splits into law, plant and bookkeeping;
- 64 rollouts stepped together by :func:`smcpin.simulate_many` on the Panda, per law (the
  out-of-tree example law of ``examples/custom_law.py`` included) and per way the rollouts
  share their models (:data:`BATCH_CASES`, one with Pinocchio's pool on two threads),
  against the same law's single run, beside the pooled Pinocchio calls' own cost;
- the raw cost of the Pinocchio calls a step makes;
- ``smcpin reproduce lee1991 --no-figures`` end to end, in a fresh interpreter;
- with ``peers``, in the same rounds, MuJoCo's computed-torque loop driven from Python on the
  same URDF (:mod:`smcpin.peers`), with its RK4 and its semi-implicit Euler, beside ``ctm``
  with the same two integrators: every law's ratio to MuJoCo's RK4 loop, single and batched
  (MuJoCo steps one rollout at a time from Python). Before any timing, it checks that both
  engines simulate the same model and end with the same tracking error; a robot that fails
  is reported and not timed against MuJoCo.
"""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from smcpin.peers import AGREEMENT, agrees
from smcpin.robots import Robot, effort_limits, load_robot

ROBOTS = ("lee1991", "panda")
HAND = "hand-written"
#: the peer loops of ``--peers``: MuJoCo's closed loop with its RK4 and its Euler, and smcpin's
#: ``ctm`` with the semi-implicit Euler (``ctm`` itself is the RK4 one)
MUJOCO_RK4, MUJOCO_EULER, CTM_EULER = "MuJoCo RK4", "MuJoCo Euler", "ctm, Euler"
#: the plant's RK4 step alone (no law, no logging): what a step's law and loop come on top of
PLANT = "plant step alone"
PEER_INTEGRATOR = {MUJOCO_RK4: "rk4", MUJOCO_EULER: "euler"}


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def hand_written_ctm(robot: Robot, duration: float, dt: float = 1e-3, Kp: float = 400.0, Kv: float = 40.0) -> Any:
    """The minimal loop: the computed-torque law as one ``rnea`` on the (exact) model, the
    plant as ``aba`` + classical RK4 (``q + dq`` where the configuration is a vector,
    ``pin.integrate`` elsewhere) with the URDF's viscous damping and the effort limits, the
    reference tabulated beforehand, ``q`` logged. Returns (loop seconds, steps, final q,
    final v)."""
    model = robot.model
    data, law_data = model.createData(), model.createData()
    n = int(duration / dt + 0.5)
    samples = robot.default_reference(duration).evaluate(np.arange(n + 1) * dt)
    P, V, A = samples.position, samples.velocity, samples.acceleration
    q = np.array(P[0], dtype=float) if model.nq == model.nv else robot.q_start.copy()
    v = np.array(V[0], dtype=float)
    damping = np.array(model.damping, dtype=float)
    limit = effort_limits(model)
    lower = -limit
    Q = np.empty((n + 1, model.nq))
    rnea, aba, integrate = pin.rnea, pin.aba, pin.integrate
    h, s = 0.5 * dt, dt / 6.0
    viscous, clip = bool(damping.any()), bool(np.isfinite(limit).any())
    vector = model.nq == model.nv  # q (+) dq is q + dq (what pin.integrate computes there)
    # the plant's forward dynamics: damping only where the URDF has it (as smcpin's plant)
    if viscous:

        def f(q: Any, v: Any, tau: Any) -> Any:
            return aba(model, data, q, v, tau - damping * v)
    else:

        def f(q: Any, v: Any, tau: Any) -> Any:
            return aba(model, data, q, v, tau)

    start = time.perf_counter()
    for k in range(n + 1):
        Q[k] = q
        a = A[k] + Kv * (V[k] - v) + Kp * (P[k] - q)
        tau = rnea(model, law_data, q, v, a)
        if viscous:
            tau = tau + damping * v
        if clip:
            tau = np.minimum(np.maximum(tau, lower), limit)
        if k == n:
            break
        a1 = f(q, v, tau)
        v2 = v + h * a1
        a2 = f(q + v * h if vector else integrate(model, q, v * h), v2, tau)
        v3 = v + h * a2
        a3 = f(q + v2 * h if vector else integrate(model, q, v2 * h), v3, tau)
        v4 = v + dt * a3
        a4 = f(q + v3 * dt if vector else integrate(model, q, v3 * dt), v4, tau)
        dq = s * (v + 2.0 * (v2 + v3) + v4)
        q, v = (q + dq if vector else integrate(model, q, dq)), v + s * (a1 + 2.0 * (a2 + a3) + a4)
    elapsed = time.perf_counter() - start
    return elapsed, n + 1, q, v


def _simulate_loop(robot: Robot, name: str, duration: float, integrator: str = "auto") -> tuple[float, int, Any]:
    from smcpin.controllers import make_controller
    from smcpin.plant import PlantOptions
    from smcpin.simulate import simulate

    # a voltage law drives the robot's DC motors (simulate picks the actuator from the law)
    plant = PlantOptions(integrator=integrator)
    result = simulate(robot, make_controller(name), duration=duration, control_dt=1e-3, plant=plant)
    return float(result.timing["loop_s"]), int(result.timing["steps"]), result


def law_cost(robot: Robot, name: str, result: Any, repeat: int = 1) -> tuple[float, Any]:
    """Microseconds per ``compute`` of a fresh law replayed over the states of ``result``
    (best of ``repeat``), and the commands of the replay (those of the run)."""
    from smcpin.actuators import dc_motors
    from smcpin.controllers import make_controller
    from smcpin.nominal import NominalModel

    law = make_controller(name)
    model, table = robot.model, None
    if law.command_kind == "voltage":  # the motors simulate() drove: the robot's table, else sized
        motors = dc_motors(robot.model, robot.motors)
        model, table = motors.with_rotors(robot.model), list(motors.motors)
    nominal = NominalModel(model, q_start=robot.q_start, end_effector=robot.end_effector)
    nominal.motors = table
    samples = robot.default_reference(result.duration).evaluate(result.time)
    if not law.output.kind == "joints":
        return float("nan"), None
    # the run's states and reference as (n, 1) columns, views made before the clock starts
    T, Q, V = result.time, list(result.q[:, :, None]), list(result.v[:, :, None])
    R, RD, RDD = (list(x[:, :, None]) for x in (samples.position, samples.velocity, samples.acceleration))
    current = None if "current" not in result.signals else list(result.signals["current"][:, :, None])
    best = float("inf")
    U = np.empty((*result.command.shape, 1))
    for _ in range(repeat):
        law.reset(nominal, 1e-3, Q[0], V[0], samples)
        compute = law.compute
        start = time.perf_counter()
        if current is not None and law.current is not None:
            buf = law.current
            for k in range(len(T)):
                buf[:] = current[k]
                U[k] = compute(T[k], Q[k], V[k], R[k], RD[k], RDD[k])
        else:
            for k in range(len(T)):
                U[k] = compute(T[k], Q[k], V[k], R[k], RD[k], RDD[k])
        best = min(best, (time.perf_counter() - start) / len(T))
    return best * 1e6, U[:, :, 0]


def pinocchio_calls(robot: Robot, calls: int = 2000) -> dict[str, float]:
    """Microseconds per call (best of 3 batches) of the Pinocchio functions a step uses."""
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(model) if np.all(np.isfinite(model.upperPositionLimit)) else pin.neutral(model)
    v, a, tau = (rng.normal(size=model.nv) for _ in range(3))
    frame = model.getFrameId(robot.end_effector) if robot.end_effector else model.nframes - 1
    dq = v * 1e-3
    table: dict[str, Callable[[], Any]] = {
        "aba": lambda: pin.aba(model, data, q, v, tau),
        "rnea": lambda: pin.rnea(model, data, q, v, a),
        "crba": lambda: pin.crba(model, data, q),
        "nonLinearEffects": lambda: pin.nonLinearEffects(model, data, q, v),
        "integrate": lambda: pin.integrate(model, q, dq),
        "computeFrameJacobian": lambda: pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED),
        "numpy a + b * c (n)": lambda: v + a * tau,
    }
    # the floor of a batched RK4 step: 4 pooled aba and 1 pooled rnea per rollout
    B = BATCH_ROLLOUTS
    pool, Q, V, T, out_ = (
        pin.ModelPool(model, 1),
        np.tile(q[:, None], B),
        np.tile(v[:, None], B),
        np.tile(tau[:, None], B),
        np.empty((model.nv, B)),
    )
    table[f"abaInParallel per column ({B})"] = lambda: pin.abaInParallel(1, pool, Q, V, T, out_)
    table[f"rneaInParallel per column ({B})"] = lambda: pin.rneaInParallel(1, pool, Q, V, T, out_)
    out = {}
    for name, fn in table.items():
        best = float("inf")
        for _ in range(3):
            start = time.perf_counter()
            for _ in range(calls):
                fn()
            best = min(best, (time.perf_counter() - start) / calls)
        out[name] = best * 1e6 / (B if "per column" in name else 1)
    return out


def reproduce_lee1991_seconds() -> float:
    """Wall time of ``smcpin reproduce lee1991 --no-figures`` in a fresh interpreter."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "smcpin.cli", "reproduce", "lee1991", "--no-figures", "--out", tmp],
            capture_output=True,
            text=True,
            cwd=tmp,
            timeout=600,
        )
        elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"reproduce lee1991 failed: {proc.stderr.strip().splitlines()[-1:]}")
    return elapsed


BATCH_ROLLOUTS = 64
BATCH_ROBOT = "panda"
#: the rollouts' uncertainty: what they share decides how much of Pinocchio's pool serves them
BATCH_CASES = {
    "shared models (friction draws)": "one true and one nominal model (1 kg, 10 % mass error), 64 friction draws",
    "shared models, 2 threads": "the same 64 rollouts, Pinocchio's pooled calls on 2 threads (threads=2)",
    "nominal per rollout": "one true model (1 kg), 64 mass-error draws: a nominal model each",
    "8 payloads x 8": "8 payloads (0.25-2 kg) of 8 rollouts each: rollouts of equal true models pooled",
    "payload per rollout": "64 payloads: a true model each",
}
#: the out-of-tree example law of examples/custom_law.py, batched like the built-in laws
EXAMPLE_LAW = "custom_law:SuperTwisting"


def batch_rollouts(robot: Robot, case: str) -> tuple[list[Any], list[Any]]:
    """The 64 uncertainties and plant options of a batch case (see :data:`BATCH_CASES`)."""
    from smcpin.plant import PlantOptions
    from smcpin.robots import link_joints
    from smcpin.uncertainty import ModelError, Payload, Uncertainty

    links, B = len(link_joints(robot.model)), BATCH_ROLLOUTS
    rng = np.random.default_rng(0)
    options = [PlantOptions()] * B
    if case.startswith("shared models"):
        uncs = [Uncertainty(payloads=(Payload(1.0),), model_error=ModelError(0.1, 0.0))] * B
        options = [PlantOptions(damping=rng.uniform(0.0, 0.5, robot.nv)) for _ in range(B)]
    elif case == "nominal per rollout":
        error = [ModelError.random(0.1, links, seed=i, length=False) for i in range(B)]
        uncs = [Uncertainty(payloads=(Payload(1.0),), model_error=e) for e in error]
    elif case == "8 payloads x 8":
        uncs = [
            Uncertainty(payloads=(Payload(0.25 * (1 + i // 8)),), model_error=ModelError(0.1, 0.0)) for i in range(B)
        ]
    else:
        uncs = [Uncertainty(payloads=(Payload(0.05 + 0.03 * i),), model_error=ModelError(0.1, 0.0)) for i in range(B)]
    return uncs, options


def batch_step_us(robot: Robot, name: str, case: str, duration: float) -> float:
    """Microseconds per rollout-step of :func:`smcpin.simulate_many` for the 64 rollouts of
    ``case``, law ``name`` (a registered name or ``module:Class``)."""
    from smcpin.controllers import make_controller
    from smcpin.simulate import simulate_many

    uncs, options = batch_rollouts(robot, case)
    threads = 2 if "2 threads" in case else 1
    results = simulate_many(
        robot, make_controller(name), uncertainties=uncs, plant=options, duration=duration, threads=threads
    )
    return float(results[0].timing["loop_s"]) / (len(results[0].time) * BATCH_ROLLOUTS) * 1e6


def _example_law() -> str | None:
    """The example law's import path, with examples/ put on the path (that of a source
    checkout, or of the working directory); None where the examples are not there."""
    from pathlib import Path

    for folder in (Path(__file__).resolve().parents[1] / "examples", Path.cwd() / "examples"):
        if (folder / "custom_law.py").is_file():
            break
    else:
        return None
    if str(folder) not in sys.path:
        sys.path.append(str(folder))
    return EXAMPLE_LAW


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def run(quick: bool = False, progress: Callable[[str], None] | None = None, peers: bool = False) -> dict[str, Any]:
    """Every measurement; ``quick``: fewer rounds and shorter runs (a smoke run: 1 round,
    0.3 s loops, 0.05 s batches); ``peers``:
    MuJoCo's loops beside ours (where MuJoCo is not installed the report says how to get
    it, under ``peers``, and the rest runs). The designs' warnings (a short run's default
    reference asks more of the Panda than its effort limits give) are not shown: the bench
    measures time, not tracking."""
    from smcpin.errors import DesignWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DesignWarning)
        return _run(quick, progress, peers)


def _peers(robots: dict[str, Robot], duration: float) -> tuple[dict[tuple[str, str], Any], dict[str, Any]]:
    """Before any timing: MuJoCo's model of every robot for each peer loop, and the report's
    ``peers`` entry. Per robot, the model check (:func:`smcpin.peers.model_agreement`) and
    the tracking error of MuJoCo's loop beside ``ctm``'s with each integrator; a robot
    MuJoCo cannot take, or whose checks fail, is reported (``failed``) and not timed
    against MuJoCo. Without MuJoCo the entry says how to install it."""
    from smcpin import peers

    try:
        mujoco = peers.import_mujoco()
    except peers.PeerUnavailable as err:
        return {}, {"mujoco": {"missing": str(err)}}
    models: dict[tuple[str, str], Any] = {}
    checked: dict[str, Any] = {}
    for rname, robot in robots.items():
        try:
            mine = {loop: peers.mujoco_model(robot, integrator) for loop, integrator in PEER_INTEGRATOR.items()}
        except peers.PeerUnavailable as err:
            checked[rname] = {"failed": str(err)}
            continue
        entry: dict[str, Any] = {"agreement": peers.model_agreement(robot, mine[MUJOCO_RK4])}
        for loop, mj in mine.items():
            integrator = PEER_INTEGRATOR[loop]
            _, _, Q = peers.mujoco_ctm(robot, mj, duration)
            result = _simulate_loop(robot, "ctm", duration, integrator)[2]
            position = robot.default_reference(duration).evaluate(result.time).position
            theirs, ours = peers.tracking_error(position, Q), peers.tracking_error(position, result.q)
            same = all(peers.same_to_digits(theirs[k], ours[k], floor=peers.ERROR_FLOOR) for k in ("peak", "end"))
            entry[integrator] = {"mujoco": theirs, "smcpin": ours, "same_to_3_digits": same}
        problems = [] if peers.agrees(entry["agreement"]) else ["the models differ"]
        problems += [
            f"the {i} tracking errors differ" for i in PEER_INTEGRATOR.values() if not entry[i]["same_to_3_digits"]
        ]
        if problems:
            entry["failed"] = f"{rname}: {' and '.join(problems)}, so MuJoCo is not timed beside it"
        else:
            models.update({(rname, loop): mj for loop, mj in mine.items()})
        checked[rname] = entry
    return models, {"mujoco": {"version": mujoco.__version__, "robots": checked}}


def peer_failures(report: dict[str, Any]) -> list[str]:
    """What kept MuJoCo from being compared in a report of :func:`run` with peers, one line
    each: a robot it cannot take or whose checks failed (empty when all passed, or when
    MuJoCo is missing: that is said under ``missing``)."""
    robots = report.get("peers", {}).get("mujoco", {}).get("robots", {})
    return [str(e["failed"]) for e in robots.values() if "failed" in e]


def plant_step(robot: Robot, duration: float) -> tuple[float, int]:
    """The plant alone: seconds of :meth:`smcpin.plant.Plant.step` (RK4) over ``duration``
    at 1 kHz under a constant torque, from the start configuration (the state handed back
    as the simulator does), and the steps."""
    from smcpin.plant import Plant, PlantOptions

    plant = Plant(robot.model, 1e-3, PlantOptions(integrator="rk4"))
    q, v = robot.q_start[:, None].copy(), np.zeros((robot.nv, 1))
    tau = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.q_start)[:, None]
    n, step = int(duration / 1e-3 + 0.5), plant.step
    start = time.perf_counter()
    for k in range(n):
        q, v = step(k * 1e-3, q, v, tau)
    return time.perf_counter() - start, n


def _run(quick: bool, progress: Callable[[str], None] | None, peers: bool = False) -> dict[str, Any]:
    from smcpin.controllers import REGISTRY
    from smcpin.peers import mujoco_ctm

    rounds, duration = (1, 0.3) if quick else (5, 2.0)
    batch_duration = 0.05 if quick else duration  # a quick batch's time is its 64 rollouts' setup
    example = _example_law()
    names = [HAND, PLANT, *REGISTRY, *([example] if example else [])]
    robots = {name: load_robot(name) for name in ROBOTS}
    if peers and progress is not None:
        progress("MuJoCo: the same model, the same tracking")
    peer_models, peer_report = _peers(robots, duration) if peers else ({}, {})
    timed = {
        rname: [*names, *([MUJOCO_RK4, MUJOCO_EULER, CTM_EULER] if (rname, MUJOCO_RK4) in peer_models else [])]
        for rname in robots
    }
    steps: dict[tuple[str, str], list[float]] = {(r, n): [] for r in robots for n in timed[r]}
    batch_names = [n for n in names if n not in (HAND, PLANT)]
    batched: dict[tuple[str, str, str], list[float]] = {
        (BATCH_ROBOT, n, c): [] for n in batch_names for c in BATCH_CASES
    }
    last: dict[tuple[str, str], Any] = {}
    for k in range(rounds):
        if progress is not None:
            progress(f"round {k + 1}/{rounds}")
        for rname, robot in robots.items():
            for name in timed[rname]:  # interleaved: every loop in every round
                if name == HAND:
                    elapsed, n, _, _ = hand_written_ctm(robot, duration)
                elif name == PLANT:
                    elapsed, n = plant_step(robot, duration)
                elif name in PEER_INTEGRATOR:
                    elapsed, n, _ = mujoco_ctm(robot, peer_models[rname, name], duration)
                elif name == CTM_EULER:
                    elapsed, n, _ = _simulate_loop(robot, "ctm", duration, "euler")
                else:
                    elapsed, n, last[rname, name] = _simulate_loop(robot, name, duration)
                steps[rname, name].append(elapsed / n * 1e6)
            for key in batched:
                if key[0] == rname:
                    batched[key].append(batch_step_us(robot, key[1], key[2], batch_duration))
    loops: dict[str, dict[str, Any]] = {}
    # the yardstick of the ratios, per robot that MuJoCo was timed on
    mujoco_rk4 = {r: statistics.median(steps[r, MUJOCO_RK4]) for r in robots if (r, MUJOCO_RK4) in steps}
    for rname, robot in robots.items():
        hand = statistics.median(steps[rname, HAND])
        loops[rname] = {}
        mujoco = mujoco_rk4.get(rname)
        for name in timed[rname]:
            entry: dict[str, Any] = {"us_per_step": _stats(steps[rname, name])}
            entry["ratio_to_hand"] = statistics.median(steps[rname, name]) / hand
            if mujoco is not None:
                entry["ratio_to_mujoco_rk4"] = statistics.median(steps[rname, name]) / mujoco
            # what the loop's plant is: its actuator and its integrator
            if name in PEER_INTEGRATOR:
                entry["actuator"], entry["integrator"] = "torque", PEER_INTEGRATOR[name]
            elif name == CTM_EULER:
                entry["actuator"], entry["integrator"] = "torque", "euler"
            elif name in (PLANT, HAND):
                entry["actuator"], entry["integrator"] = "torque", "rk4"
            else:
                entry["law_us"] = law_cost(robot, name, last[rname, name], repeat=1 if quick else 3)[0]
                settings = last[rname, name].settings
                entry["actuator"], entry["integrator"] = str(settings["actuator"]["kind"]), str(settings["integrator"])
            loops[rname][name] = entry
    batch_report: dict[str, list[dict[str, Any]]] = {}
    for (rname, name, case), values in batched.items():
        single = statistics.median(steps[rname, name])
        entry = {
            "controller": name,
            "case": case,
            "rollouts": BATCH_ROLLOUTS,
            "us_per_rollout_step": _stats(values),
            "ratio_to_single": statistics.median(values) / single,
        }
        if rname in mujoco_rk4:
            entry["ratio_to_mujoco_rk4"] = statistics.median(values) / mujoco_rk4[rname]
        batch_report.setdefault(rname, []).append(entry)
    for entries in batch_report.values():  # what pooling equal true models gains over a model each
        per_rollout = {e["controller"]: e for e in entries if e["case"] == "payload per rollout"}
        for e in entries:
            if e["case"] == "8 payloads x 8":
                own = per_rollout[e["controller"]]["us_per_rollout_step"]["median"]
                e["gain_over_payload_per_rollout"] = own / e["us_per_rollout_step"]["median"]
    if progress is not None:
        progress("pinocchio calls")
    raw = {rname: pinocchio_calls(robot, 500 if quick else 2000) for rname, robot in robots.items()}
    if progress is not None:
        progress("reproduce lee1991")
    return {
        "machine": machine(),
        "rounds": rounds,
        "duration": duration,
        "batch_duration": batch_duration,
        "control_dt": 1e-3,
        "loops": loops,
        "batch": batch_report,
        "pinocchio_us": raw,
        "reproduce_lee1991_s": reproduce_lee1991_seconds(),
        **({"peers": peer_report} if peers else {}),
    }


def table(report: dict[str, Any]) -> str:
    """The text ``smcpin bench`` prints for a ``report`` of :func:`run`: the machine; per robot
    and loop the median microseconds per step, their range, the ratio to the hand loop (and
    to MuJoCo's RK4 loop, with peers) and the law's own time; the rollouts stepped together;
    the raw Pinocchio calls; with peers, the model and tracking checks."""
    m = report["machine"]
    mujoco = report.get("peers", {}).get("mujoco", {})
    peers = any("ratio_to_mujoco_rk4" in e for loops in report["loops"].values() for e in loops.values())
    lines = [
        f"smcpin bench on {m['cpu']} ({m['cores']} cores), Python {m['python']}, Pinocchio {m['pinocchio']}, "
        f"NumPy {m['numpy']}" + (f", MuJoCo {mujoco['version']}" if "version" in mujoco else "") + f"; "
        f"{report['rounds']} rounds of {report['duration']:g} s at 1 kHz, RK4 unless said; us per closed-loop "
        "step: median [min - max]",
        "",
        f"{'robot':<9}{'loop':<26}{'plant':<14}{'us/step':>8}{'  [min - max]':<18}{'x hand':>8}"
        + (f"{'x MuJoCo':>10}" if peers else "")
        + f"{'law us':>9}",
    ]
    for rname, loops in report["loops"].items():
        for name, e in loops.items():
            s = e["us_per_step"]
            law = f"{e['law_us']:>9.1f}" if "law_us" in e and np.isfinite(e["law_us"]) else f"{'':>9}"
            label = f"{e.get('actuator', '')} {e.get('integrator', '')}".strip()
            lines.append(
                f"{rname:<9}{name:<26}{label:<14}{s['median']:>8.1f}  [{s['min']:.1f} - {s['max']:.1f}]".ljust(75)
                + f"{e['ratio_to_hand']:>8.2f}"
                + (f"{e['ratio_to_mujoco_rk4']:>10.2f}" if "ratio_to_mujoco_rk4" in e else (" " * 10 if peers else ""))
                + law
            )
        lines.append("")
    lines.append(
        f"rollouts stepped together (smcpin.simulate_many, {BATCH_ROLLOUTS} rollouts over "
        f"{report.get('batch_duration', report['duration']):g} s, one thread unless "
        "said): us per rollout-step, and the ratio to the same law's single run above"
        + (" and to MuJoCo's RK4 loop (one rollout at a time)" if peers else "")
    )
    calls = report["pinocchio_us"].get(BATCH_ROBOT, {})
    aba, rnea = (calls.get(f"{k}InParallel per column ({BATCH_ROLLOUTS})") for k in ("aba", "rnea"))
    if aba and rnea:
        lines.append(
            f"  (pooled Pinocchio calls alone, 4 aba + 1 rnea per rollout-step, one thread: {4 * aba + rnea:.2f} us)"
        )
    for rname, entries in report["batch"].items():
        for e in entries:
            s = e["us_per_rollout_step"]
            gain = e.get("gain_over_payload_per_rollout")
            lines.append(
                f"  {rname:<6} {e['controller']:<26} {e['case']:<31}{s['median']:>7.2f}  "
                f"[{s['min']:.2f} - {s['max']:.2f}]{e['ratio_to_single']:>7.2f}"
                + (f"{e['ratio_to_mujoco_rk4']:>7.2f}" if "ratio_to_mujoco_rk4" in e else "")
                + (f"  ({gain:.2f}x faster than a true model each)" if gain else "")
            )
    lines.append("")
    lines.append("Pinocchio calls, us per call:")
    for rname, calls in report["pinocchio_us"].items():
        lines.append(f"  {rname:<8} " + ", ".join(f"{k} {v:.2f}" for k, v in calls.items()))
    seconds = report["reproduce_lee1991_s"]
    lines.append(f"smcpin reproduce lee1991 --no-figures, end to end (fresh interpreter): {seconds:.2f} s")
    if "missing" in mujoco:
        lines.append(f"MuJoCo not compared: {mujoco['missing']}")
    if "robots" in mujoco:
        lines.append("")
        lines.append(
            "MuJoCo's loop from Python, on the robot's URDF read by MuJoCo: mj_fwdPosition, mj_fwdVelocity, "
            "mj_fullM, the law, the rest of the forward pass, mj_RungeKutta (RK4); mj_step1, the law, mj_step2 (Euler)"
        )
        for rname, e in mujoco["robots"].items():
            if "agreement" not in e:
                lines.append(f"  {rname:<8} not compared: {e['failed']}")
                continue
            a = e["agreement"]
            lines.append(
                f"  {rname:<8} same model: M(q) {a['mass_matrix']:.1e}, bias {a['bias']:.1e}, forward dynamics "
                f"{a['forward_dynamics']:.1e}, damping {a['damping']:.1e} (largest relative differences at random "
                f"states; {'all within' if agrees(a) else 'NOT all within'} {AGREEMENT:g})"
            )
            for integrator in PEER_INTEGRATOR.values():
                t = e[integrator]
                lines.append(
                    f"  {'':<8} ctm tracking error, {integrator}: MuJoCo peak {t['mujoco']['peak']:.4g}, end "
                    f"{t['mujoco']['end']:.4g}; smcpin peak {t['smcpin']['peak']:.4g}, end {t['smcpin']['end']:.4g} "
                    + ("(the same to 3 digits)" if t["same_to_3_digits"] else "(DIFFERENT)")
                )
            if "failed" in e:
                lines.append(f"  {'':<8} not timed: {e['failed']}")
    return "\n".join(lines)
