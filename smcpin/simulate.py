"""The simulator: owns time (control period, integration step, hold, delay) and logging.

One closed loop for every run: :func:`simulate_many` steps ``B`` rollouts together on
rollout columns (:mod:`smcpin.columns`), the same control law, plant and bookkeeping for
each, and :func:`simulate` is the case of one rollout. One control sample ``k`` at
``t_k = k * control_dt``: measure the true state, compute the command from the tabulated
reference, log it, and advance the plant over one period under the command computed
``delay`` earlier (zero-order hold). The reference is tabulated before the loop and every
log is preallocated, so a step costs the control law and the plant, little else.

The path reads top-down: :func:`_build` makes the run (models, plant, nominal model,
reference, logs), :func:`_settle` holds the start, :func:`_loop` steps it, and
:func:`_results` cuts one :class:`~smcpin.result.Result` per rollout.
"""

from __future__ import annotations

import math
import sys
import time as _time
import warnings
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from smcpin import __version__
from smcpin._console import Bar
from smcpin._validate import finite_float, multiple, vector
from smcpin.actuators import Actuator, DCMotors, make_actuator
from smcpin.bounds import Bounds, default_bounds
from smcpin.columns import broadcast, on_columns
from smcpin.errors import (
    InputError,
    ReferenceWarning,
    ShapeError,
    SignalWarning,
    SimulationDiverged,
    SimulationError,
    failure,
    user_stacklevel,
)
from smcpin.loads import LoadTorque
from smcpin.loads import describe as describe_load
from smcpin.metrics import reserved_signal
from smcpin.nominal import NominalModel
from smcpin.outputs import JointOutput, Output, joint_units, unit_of
from smcpin.plant import Disturbance, MixedIntegrators, Plant, PlantOptions
from smcpin.references import Reference, ReferenceSamples
from smcpin.result import Result
from smcpin.robots import Robot, configuration, dof_names, initial_configuration, load_robot, user_urdf
from smcpin.uncertainty import Uncertainty, nominal_model, true_model

if TYPE_CHECKING:
    from smcpin.controllers.base import Controller

FloatArray = NDArray[np.float64]

#: the duration of a run [s] when neither it nor its reference's motion says otherwise
DEFAULT_DURATION = 2.0
#: the divergence check runs on the logs every this many samples (and at the end)
CHECK_EVERY = 256


def simulate(
    robot: Robot | str | Any,
    controller: Controller | str,
    reference: Reference | None = None,
    *,
    uncertainty: Uncertainty | None = None,
    plant: PlantOptions | None = None,
    **options: Any,
) -> Result:
    """Simulate ``controller`` tracking ``reference`` on the true ``robot``: one rollout of
    :func:`simulate_many` (every keyword of it but ``uncertainties``).

    Args:
        robot: a :class:`~smcpin.robots.Robot` or a name for :func:`~smcpin.load_robot`.
        controller: a controller instance, its class, a registered name or ``module:Class`` (default
            gains).
        reference: in the controller's output space; None: the robot's default.
        uncertainty: payloads on the true arm, errors of the nominal model.
        plant: integrator, integration step, friction, saturation, noise.
        **options: ``duration``, ``control_dt``, ``delay``, ``q0``, ``v0``,
            ``disturbance``, ``settle``, ``progress``, ``actuator``, ``motors``, ``load``:
            see :func:`simulate_many`.

    Returns:
        The :class:`~smcpin.result.Result`.

    Raises:
        SimulationDiverged: the state left its bound or became non-finite; ``.result``
            holds the samples before that.
        SimulationError: the law or the plant failed; ``.result`` holds the samples before.
        InputError: inconsistent arguments (shapes, steps that do not divide, ...).
    """
    if "uncertainties" in options:
        raise InputError("simulate takes one uncertainty=...; for several rollouts use simulate_many")
    (result,) = simulate_many(robot, controller, reference, uncertainties=[uncertainty], plant=plant, **options)
    if result.status == "diverged":
        d = result.divergence or {}
        raise SimulationDiverged(d["time"], d["joint"], d["quantity"], d["value"], d["bound"], result)
    return result


def simulate_many(
    robot: Robot | str | Any,
    controller: Controller | str,
    reference: Reference | None = None,
    *,
    uncertainties: Sequence[Uncertainty | None] = (None,),
    duration: float | None = None,
    control_dt: float | None = None,
    plant: PlantOptions | Sequence[PlantOptions] | None = None,
    delay: float = 0.0,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    disturbance: Disturbance | None = None,
    settle: float = 0.0,
    progress: bool = False,
    actuator: str | Actuator | None = None,
    motors: Any = None,
    load: LoadTorque | None = None,
    threads: int = 1,
    bounds: Bounds | None = None,
) -> list[Result]:
    """Simulate ``controller`` on the true ``robot`` once per uncertainty, all rollouts
    stepped together: the columns of one closed loop.

    Rollouts whose true (or nominal) models are equal share Pinocchio's ``ModelPool``; a
    rollout that diverges is frozen and reported (``status == "diverged"``, its time, joint
    and quantity in ``Result.divergence``, its samples before that kept) while the others
    go on.

    Args:
        robot: a :class:`~smcpin.robots.Robot` or a name for :func:`~smcpin.load_robot`.
        controller: a controller instance, its class, a registered name or ``module:Class`` (default
            gains). One instance steps every rollout (its state has a column per rollout).
        reference: in the controller's output space; None: the robot's default.
        uncertainties: one per rollout: payloads on the true arm, errors of the nominal model.
        duration: [s], a multiple of ``control_dt``. None: ``DEFAULT_DURATION`` (2 s), or the
            reference's whole motion (:attr:`~smcpin.references.Reference.stops_at`, up to
            the next control period) when it lasts longer. A duration that ends the run
            before the motion warns (:class:`~smcpin.errors.ReferenceWarning`).
        control_dt: control period [s]; the command is held over it. None: the law's
            ``default_control_dt`` (1 ms; Jezernik's voltage laws 0.5 ms, the paper's).
        plant: integrator, integration step, friction, saturation, noise: one for every
            rollout, or one per rollout (extra friction, noise seeds and bounds may differ).
        delay: input delay [s], a multiple of ``control_dt`` (e.g. a model computation
            time). Before the first delayed command arrives the plant receives the first
            command, as if the controller had been holding the arm before ``t = 0``.
        q0: initial configuration of every rollout (``nq`` values, or ``nv`` joint angles on
            an arm whose continuous joints take ``(cos, sin)``); default: the reference at ``t = 0``
            (joint outputs), so the run starts on the reference, else the robot's
            ``q_start``. Pass ``q0=robot.q_start`` for a paper's initial configuration
            (Ferrara & Magnani start at (pi/4, -pi/2)).
        v0: initial velocity of every rollout; default: the reference's at ``t = 0`` when
            the run starts on a joint reference, else zero.
        disturbance: external joint torques ``tau_ext(t, q, v)`` on the true arm (see
            :data:`smcpin.plant.Disturbance`).
        settle: [s] before ``t = 0``, let the controller hold the start (reference frozen at
            its ``t = 0`` position, zero velocity and acceleration) for this long, a multiple
            of ``control_dt``; not logged. A controller that learns its disturbance from its
            own past commands (Lee's observer) then starts converged, as the papers assume;
            the delayed commands of the first samples come from this phase too. The arm
            is at rest at ``t = 0``: a reference that moves then warns
            (:class:`~smcpin.errors.ReferenceWarning`), its velocity being the run's first
            velocity error.
        progress: show a progress bar on stderr.
        actuator: ``"torque"`` (default: the command is the joint torque), ``"dc-motor"``
            (the command is the armature voltage of a DC motor per joint, see
            :mod:`smcpin.actuators`) or an actuator object. A law's ``command_kind``
            must match it.
        motors: with ``"dc-motor"``: a list of :class:`~smcpin.actuators.DCMotor`, a JSON
            table, or None (the robot's bundled table, else sized from the URDF limits).
        load: external load torque ``tau_L(t, q, v)`` opposing the joints (see
            :mod:`smcpin.loads`), logged as the signal ``load``.
        bounds: the uncertainty the designer declares (:class:`smcpin.Bounds`: a payload bound
            at a frame, mass and length error bounds), from which a law's design rule chooses
            the gains it is not given (Lee's ``J_N``); default (None): the default set of
            :func:`smcpin.bounds.default_bounds` (a payload of 20 % of the arm's mass, 10 %
            mass and 5 % length errors), recorded in the settings with ``declared`` false;
            ``Bounds()`` declares an exact model.
        threads: the threads Pinocchio splits each batched call's columns over (rollouts
            that share a model); the results do not depend on it. Keep ``threads`` times
            the processes running at once (a sweep's workers) within the machine's cores.

    With DC motors the plant also logs ``current`` [A] and the true joint
    ``acceleration``, and ``torque`` is the motors' joint torque at each sample.

    Returns:
        One :class:`~smcpin.result.Result` per uncertainty, in order.

    Raises:
        SimulationError: the law or the plant failed; ``.results`` holds every rollout's
            samples before that (``.result`` the first one's).
        InputError: inconsistent arguments (shapes, steps that do not divide, ...).
    """
    uncertainties, plants = _rollouts(uncertainties, plant)
    options = dict(
        duration=duration, control_dt=control_dt, delay=delay, q0=q0, v0=v0, disturbance=disturbance,
        settle=settle, progress=progress, actuator=actuator, motors=motors, load=load, threads=threads,
        bounds=bounds,
    )  # fmt: skip
    try:
        run = _build(robot, controller, reference, uncertainties, plants, **options)
    except MixedIntegrators as mixed:  # stiff and non-stiff rollouts: each kind stepped apart
        apart: list[Result | None] = [None] * len(uncertainties)
        for kind in dict.fromkeys(mixed.choices):
            group = [b for b, k in enumerate(mixed.choices) if k == kind]
            again = _subset(group, robot, controller, reference, uncertainties, plants, options)
            for b, result in zip(group, again, strict=True):
                apart[b] = result
        return [r for r in apart if r is not None]
    outcome = _loop(run, _settle(run), progress)
    results = _results(run, outcome)
    if outcome.failure is None or "failed" not in outcome.status:
        return results
    if "diverged" in outcome.status:
        # a diverged rollout's non-finite state broke a call for the whole batch (a solve, an
        # SVD): the others run again without it (they never depended on it)
        redo = [b for b, status in enumerate(outcome.status) if status == "failed"]
        again = _subset(redo, run.robot, run.controller, reference, uncertainties, plants, options)
        for b, result in zip(redo, again, strict=True):
            results[b] = result
        return results
    raise _failure(outcome, results)


def _subset(
    group: list[int],
    robot: Robot | str | Any,
    controller: Controller | str,
    reference: Reference | None,
    uncertainties: list[Uncertainty | None],
    plants: list[PlantOptions],
    options: dict[str, Any],
) -> list[Result]:
    """The rollouts ``group`` as a run of their own (the law is reset for it: its state gets
    a column per rollout), their results in the group's order. The run's reference was
    already checked against its duration: that warning is not said again."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReferenceWarning)
        return simulate_many(
            robot,
            controller,
            reference,
            uncertainties=[uncertainties[b] for b in group],
            plant=[plants[b] for b in group],
            **options,
        )


def _rollouts(
    uncertainties: Sequence[Uncertainty | None] | None, plant: PlantOptions | Sequence[PlantOptions] | None
) -> tuple[list[Uncertainty | None], list[PlantOptions]]:
    """One uncertainty and one set of plant options per rollout (either list may be given
    alone; a single value applies to every rollout)."""
    if uncertainties is None:
        uncertainties = [None]
    listed = _listed(uncertainties, Uncertainty)
    if not listed:
        raise InputError("uncertainties must be a non-empty list, one Uncertainty (or None) per rollout")
    plants = [plant or PlantOptions()] if plant is None or isinstance(plant, PlantOptions) else _listed(plant)
    if not plants:
        what = type(plant).__name__
        raise InputError(f"plant must be smcpin.PlantOptions or a non-empty list of them, one per rollout, got {what}")
    us, ps = broadcast(uncertainties=listed, plant_options=plants)
    for u in us:
        if u is not None and not isinstance(u, Uncertainty):
            raise InputError(f"an uncertainty must be an smcpin.Uncertainty or None, got {type(u).__name__}")
    return us, ps  # the plant checks its options


def _listed(values: Any, single: type | None = None) -> list[Any]:
    """``values`` as a list when it is a list, tuple or other iterable of items ([] for
    anything else: one item, a mapping, a string, ``single``'s instance)."""
    if isinstance(values, str | bytes | dict) or (single is not None and isinstance(values, single)):
        return []
    try:
        return list(values)
    except TypeError:
        return []


# -- build -------------------------------------------------------------------------------
@dataclass
class _Run:
    """Everything a run needs, made once before the loop."""

    robot: Robot
    controller: Controller
    reference: Reference
    samples: ReferenceSamples
    plant: Plant
    nominal: NominalModel
    n_steps: int
    n_delay: int
    n_settle: int
    control_dt: float
    q: FloatArray  # (nq, B) at t = 0 (before settling)
    v: FloatArray
    load: Callable[[float, FloatArray, FloatArray], FloatArray] | None
    settings: list[dict[str, Any]]
    names: list[str]
    early: list[FloatArray] = field(default_factory=list)  # commands still in flight at t = 0

    @property
    def B(self) -> int:
        return self.plant.B


def _build(
    robot: Robot | str | Any,
    controller: Controller | str,
    reference: Reference | None,
    uncertainties: list[Uncertainty | None],
    plants: list[PlantOptions],
    *,
    duration: float | None,
    control_dt: float | None,
    delay: float,
    q0: ArrayLike | None,
    v0: ArrayLike | None,
    disturbance: Disturbance | None,
    settle: float,
    actuator: str | Actuator | None,
    motors: Any,
    load: LoadTorque | None,
    progress: bool = False,
    threads: int = 1,
    bounds: Bounds | None = None,
) -> _Run:
    """Validate the arguments and make the plant, the nominal model, the tabulated
    reference and the initial state of every rollout."""
    robot = load_robot(robot)  # a name, a path, a Pinocchio model or wrapper (a Robot as it is)
    controller = _law(controller)
    resolved = [(u or Uncertainty()).resolved(robot.end_effector) for u in uncertainties]
    B = len(resolved)
    if control_dt is None:
        control_dt = controller.default_control_dt
    control_dt = finite_float("control_dt", control_dt, positive=True)
    duration = default_duration(reference, control_dt) if duration is None else duration
    duration = finite_float("duration", duration, positive=True)
    n_steps = multiple("duration", duration, control_dt)
    n_delay = multiple("delay", finite_float("delay", delay, nonnegative=True), control_dt) if delay else 0
    n_settle = multiple("settle", finite_float("settle", settle, nonnegative=True), control_dt) if settle else 0
    from smcpin.limits import check

    what = f"control samples of {duration:g} s (+ {n_settle * control_dt:g} s settling) every {control_dt:g} s"
    check("steps", n_steps + n_settle, what)
    if n_delay >= n_steps:
        raise InputError(f"delay = {delay:g} s must be shorter than the run ({duration:g} s)")
    size = {"N": n_steps + 1, "B": B, "nq": robot.nq, "nv": robot.nv, "m": controller.output.dim(robot.model)}
    _check_memory({**size, "nu": robot.nv, "channels": 0}, duration, control_dt)  # before the reference is tabulated
    given = reference is not None
    if reference is None:
        reference = _default_reference(robot, controller.output, duration, q0)
    if not isinstance(reference, Reference):
        raise InputError(f"reference must be a smcpin.Reference (or None), got {type(reference).__name__}")
    if reference.dim != size["m"]:
        name = getattr(reference, "source", "")
        source = f" ({name})" if name else ""
        message = (
            f"the reference{source} has {reference.dim} channel(s); controller {controller.name!r} tracks "
            f"{size['m']} ({controller.output.kind} of {robot.name})"
        )
        raise ShapeError("reference", f"{size['m']} channels", reference.dim, message)
    if given or robot.own_reference:  # (a default reference built for the run fits it)
        _warn_if_cut(reference, duration, "" if given else f"{robot.name}'s default reference")
    samples = tabulate(reference, n_steps, control_dt)
    if n_settle:  # (said here, before the plant: rollouts run in groups say nothing more)
        _warn_if_moving_at_start(robot, controller.output, samples.velocity[0])
    if actuator is None and controller.command_kind == "voltage":
        actuator = "dc-motor"  # a voltage law drives motors
    if actuator == "dc-motor" and motors is None:
        motors = robot.motors  # the robot's table if it ships one, else sized from its limits
    the_actuator = make_actuator(actuator, robot.model, motors)
    _check_command_kind(controller, the_actuator)
    trues, nominals = _models(robot, resolved, the_actuator)
    pushes = _external_torque(disturbance, load, robot.q_start, np.zeros(robot.nv))
    the_plant = Plant(trues, control_dt, plants, pushes, the_actuator, threads)
    _check_substeps(the_plant, n_steps + n_settle)
    nominal = NominalModel(nominals, q_start=robot.q_start, end_effector=robot.end_effector, threads=threads)
    if isinstance(the_actuator, DCMotors):
        nominal.motors = list(the_actuator.motors)  # the catalogue data the designer has
    if bounds is not None and not isinstance(bounds, Bounds):
        raise InputError(f"bounds must be smcpin.Bounds, got {type(bounds).__name__}")
    nominal.bounds = default_bounds(robot.model) if bounds is None else bounds
    if not the_plant.saturates:  # the actuators give any torque asked (--no-saturation)
        nominal.effort_limit = np.full((robot.nv, 1), np.inf)
    qi, vi = _initial_state(robot, controller.output, reference, samples, q0, v0)
    q, v = np.repeat(qi[:, None], B, axis=1), np.repeat(vi[:, None], B, axis=1)
    _reset(controller, nominal, control_dt, *the_plant.measure(q.copy(), v.copy()), samples)
    # the law's signals are known now: the whole run's estimate, before its logs are made
    channels = sum(int(buf.shape[0]) for buf in controller.signals.values())
    channels += robot.nv * (2 * isinstance(the_actuator, DCMotors) + (load is not None))
    _check_memory({**size, "nu": controller.command_dim, "channels": channels}, duration, control_dt)
    base = _settings(robot, controller, reference, duration, control_dt, the_plant, delay, qi, vi)
    base.update(settle=n_settle * control_dt, actuator=the_actuator.to_dict(), load=describe_load(load))
    # what the designs assumed, and whether the user declared it or it is the default set
    base.update(bounds={**nominal.bounds.to_dict(), "declared": bounds is not None})
    design = controller.design  # one record, or one per rollout (a nominal model each)
    designs = design["rollouts"] if "rollouts" in design else [design] * B
    settings = [
        {**base, "uncertainty": u.to_dict(), "plant": o.to_dict(), "design": dict(d)}
        for u, o, d in zip(resolved, the_plant.rollout_options, designs, strict=True)
    ]
    load_columns = None if load is None else on_columns(load, robot.nv, "load torque")  # validated above
    return _Run(
        robot,
        controller,
        reference,
        samples,
        the_plant,
        nominal,
        n_steps,
        n_delay,
        n_settle,
        control_dt,
        q,
        v,
        load_columns,
        settings,
        dof_names(trues[0]),
    )


def _reset(controller: Controller, nominal: NominalModel, dt: float, q: Any, v: Any, samples: Any) -> None:
    """The law's reset, its own errors in one line (ours pass through as they are)."""
    from smcpin.errors import SmcpinError

    try:
        controller.reset(nominal, dt, q, v, samples)
    except SmcpinError:
        raise
    except (Exception, SystemExit) as err:  # (a law may not end the program)
        raise InputError(f"controller {controller.name!r}: its setup failed: {failure(err)}") from err


def _models(robot: Robot, uncertainties: list[Uncertainty], actuator: Actuator) -> tuple[list[Any], list[Any]]:
    """The true and nominal model of each rollout; rollouts with the same payloads (or the
    same model errors) share one model object, so that they share Pinocchio's pool."""
    cache: dict[tuple[str, Any], Any] = {}  # the records compare and hash by value

    def once(key: tuple[str, Any], make: Callable[[], Any]) -> Any:
        if key not in cache:
            model = make()
            cache[key] = actuator.with_rotors(model) if isinstance(actuator, DCMotors) else model
        return cache[key]

    trues, nominals = [], []
    for u in uncertainties:
        # the rotors' reflected inertia (armature) on both: catalogue data, the designer has it
        payloads, error = u.payloads, u.model_error
        trues.append(once(("true", payloads), partial(true_model, robot.model, payloads)))
        nominals.append(once(("nominal", error), partial(nominal_model, robot.model, error)))
    return trues, nominals


def memory_estimate(N: int, B: int, *, nq: int, nv: int, m: int, nu: int, channels: int) -> int:
    """Bytes a run of ``N`` samples and ``B`` rollouts holds at its peak: the tabulated
    reference (time, position, velocity, acceleration, jerk: ``1 + 4 m`` per sample), the logs
    (per rollout ``q``, ``v``, command, torque and ``channels`` signal channels) and each
    rollout's result, which copies its logs, the time and the reference, evaluates its
    output (``2 m``: the output and a temporary) and the signals a law computes after the
    run (:meth:`~smcpin.controllers.Controller.evaluation_signals`, counted as one more
    copy of the signals), plus a tenth for temporaries. The fixed costs (the models,
    Pinocchio's data, the interpreter) are not counted. A test measures a run's growth per
    sample against it."""
    logs = nq + 2 * nv + nu + channels
    result = logs + 1 + 5 * m + channels
    return int(1.1 * 8 * N * (1 + 4 * m + B * (logs + result)))


def _check_memory(run_size: dict[str, int], duration: float, control_dt: float) -> None:
    """Refuse a run whose memory estimate (:func:`memory_estimate`) is above the limit."""
    from smcpin.limits import LIMITS, limit

    need, top = memory_estimate(**run_size), limit("log_gib")
    if need > top * 2**30:
        raise InputError(
            f"{run_size['B']} rollout(s) of {run_size['N']:.3g} samples (duration {duration:g} s at control_dt "
            f"{control_dt:g} s) would hold about {need / 2**30:.3g} GiB in memory, above the limit of {top} GiB: "
            f"shorten the run, lengthen the control period, use fewer rollouts or set {LIMITS['log_gib'][0]}"
        )


def _default_reference(robot: Robot, output: Output, duration: float, q0: ArrayLike | None) -> Reference:
    if isinstance(output, JointOutput):
        return robot.default_reference(duration)
    q_first = robot.q_start if q0 is None else initial_configuration(robot.model, q0)
    return task_reference(output, robot, q_first)


# -- the loop ------------------------------------------------------------------------------
@dataclass
class _Logs:
    """Preallocated logs, one column per rollout: ``Q[k]`` is ``(nq, B)``."""

    Q: FloatArray
    V: FloatArray
    U: FloatArray
    TAU: FloatArray
    signals: dict[str, FloatArray]
    units: dict[str, str]


@dataclass
class _Outcome:
    logs: _Logs
    steps: list[int]  # samples kept per rollout
    status: list[str]
    divergence: list[dict[str, Any] | None]
    loop_s: float
    failure: BaseException | None = None
    failed_at: float = 0.0


def _advance(run: _Run) -> Callable[[float, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
    """One control period of the plant under a command: a torque, or motor voltages."""
    plant = run.plant
    if plant.motors is not None:  # the command is the motors' voltage
        return plant.step
    step, torque_of = plant.step, plant.joint_torque
    return lambda t, q, v, u: step(t, q, v, torque_of(u))


def _sensor(run: _Run) -> Callable[[], None]:
    """A call that hands the measured motor current to a law that reads it."""
    plant, buf = run.plant, run.controller.current
    if plant.motors is None or buf is None:
        return lambda: None

    def sense() -> None:
        buf[:] = plant.current

    return sense


@dataclass
class _State:
    q: FloatArray
    v: FloatArray
    dead: NDArray[np.bool_]
    divergence: list[dict[str, Any] | None]
    failure: BaseException | None = None
    failed_at: float = 0.0


def _settle(run: _Run) -> _State:
    """Run the loop for ``n_settle`` samples before ``t = 0`` holding the reference's start
    (not logged); keep the ``n_delay`` last commands (in flight at ``t = 0``). A rollout
    whose state leaves its bounds here is frozen and reported as diverged before the run."""
    controller, plant = run.controller, run.plant
    q, v = run.q.copy(), run.v.copy()  # run.q stays the initial state (a frozen rollout's)
    state = _State(q, v, np.zeros(run.B, dtype=bool), [None] * run.B)
    sense, advance = _sensor(run), _advance(run)
    sense()
    if run.n_settle == 0:
        return state
    r0 = run.samples.position[0][:, None].copy()
    zero = np.zeros_like(r0)
    r0.setflags(write=False)
    zero.setflags(write=False)
    # the commands in flight: the first (standing in for those before the settling began)
    # and the n_delay + 1 latest; the settling may be long, its commands are not all kept
    first: FloatArray | None = None
    recent: deque[FloatArray] = deque(maxlen=run.n_delay + 1)
    shape = (controller.command_dim, run.B)
    with np.errstate(all="ignore"):
        for k in range(run.n_settle):
            t = (k - run.n_settle) * run.control_dt
            try:
                u = np.array(controller.compute(t, *plant.measure(q.copy(), v.copy()), r0, zero, zero))
                if u.shape != shape:
                    _bad_command(controller, u, shape)
            except (Exception, SystemExit) as err:  # reported by the loop, with what diverged before it
                state.failure, state.failed_at = err, t
                break
            recent.append(u)
            first = u if first is None else first
            applied = recent[0] if k >= run.n_delay else first
            if state.dead.any():
                applied = np.where(state.dead, 0.0, applied)
            q, v = advance(t, q, v, applied)
            sense()
            good = np.isfinite(q).all(axis=0) & np.isfinite(v).all(axis=0)
            good &= (np.abs(q) <= plant.max_position).all(axis=0) & (np.abs(v) <= plant.max_velocity).all(axis=0)
            for b in (int(i) for i in np.flatnonzero(~good & ~state.dead)):
                state.dead[b] = True
                # the bad state is the one at the end of this period
                state.divergence[b] = _divergence_while_settling(run, b, t + run.control_dt, q[:, b], v[:, b])
            if state.dead.any():
                q, v = _freeze(run, q, v, state.dead)
    state.q, state.v = q, v
    if run.n_delay and first is not None:
        # in flight at t = 0: the last n_delay commands, the first one standing in for those
        # before the settling began
        kept = list(recent)[-run.n_delay :]
        run.early = [first] * (run.n_delay - len(kept)) + kept
    return state


def _divergence_while_settling(run: _Run, b: int, t: float, q: FloatArray, v: FloatArray) -> dict[str, Any]:
    for label, x, bound in (("q", q, run.plant.max_position[b]), ("v", v, run.plant.max_velocity[b])):
        bad = ~(np.isfinite(x) & (np.abs(x) <= bound))
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            channel = run.names[j] if len(x) == len(run.names) else f"{label}[{j}]"
            return {
                "time": float(t),
                "joint": channel,
                "quantity": label,
                "value": float(x[j]),
                "bound": float(bound),
                "while": "settling",
            }
    return {"time": float(t), "joint": "", "quantity": "q", "value": math.nan, "bound": math.inf}


def _freeze(run: _Run, q: FloatArray, v: FloatArray, dead: NDArray[np.bool_]) -> tuple[FloatArray, FloatArray]:
    """Hold the diverged rollouts at their initial state, at rest and without current (after
    every step from then on), so that the batch goes on harmlessly; their logs are cut
    before the divergence."""
    q, v = q.copy(), v.copy()
    q[:, dead], v[:, dead] = run.q[:, dead], 0.0
    if run.plant.motors is not None:
        run.plant.current[:, dead] = 0.0
    return q, v


def _make_logs(run: _Run) -> _Logs:
    N, B, plant, controller = run.n_steps + 1, run.B, run.plant, run.controller
    nu = controller.command_dim
    signals = {name: np.empty((N, *buf.shape)) for name, buf in controller.signals.items()}
    units = dict(controller.signal_units)
    plant_logs = (["current", "acceleration"] if plant.motors is not None else []) + (["load"] if run.load else [])
    taken = sorted(set(plant_logs) & set(signals))
    if taken:
        raise InputError(f"controller {controller.name!r} logs {taken}, a name the plant logs: rename its signal")
    for name, unit in (("current", "A"), ("acceleration", "rad/s^2"), ("load", "N m")):
        if name in plant_logs:
            signals[name] = np.empty((N, plant.nv, B))
            units[name] = unit
    return _Logs(
        np.empty((N, plant.nq, B)),
        np.empty((N, plant.nv, B)),
        np.empty((N, nu, B)),
        np.empty((N, plant.nv, B)),
        signals,
        units,
    )


def _loop(run: _Run, state: _State, progress: bool) -> _Outcome:
    """Step every rollout from ``t = 0`` to the end; a rollout found diverged is frozen."""
    controller, plant, logs = run.controller, run.plant, _make_logs(run)
    Q, V, U, TAU = logs.Q, logs.V, logs.U, logs.TAU
    # the reference's rows as (m, 1) columns: views made one step at a time by the loop's
    # iteration (a list of them made up front would hold three view objects per sample)
    P, PD, PDD = (x[:, :, None] for x in (run.samples.position, run.samples.velocity, run.samples.acceleration))
    law_signals = controller.signals
    pairs = [(name, logs.signals[name], buf, buf.shape) for name, buf in law_signals.items()]
    compute, measure, advance, sense = controller.compute, plant.measure, _advance(run), _sensor(run)
    step, torque_of = plant.step, plant.joint_torque
    motor, load, noisy, dt = plant.motors is not None, run.load, plant.noisy, run.control_dt
    CURRENT, ACC, LOAD = (logs.signals.get(name) for name in ("current", "acceleration", "load"))
    n_steps, n_delay, early = run.n_steps, run.n_delay, run.early
    out = _Outcome(logs, [n_steps + 1] * run.B, ["completed"] * run.B, list(state.divergence), 0.0)
    for b in (int(i) for i in np.flatnonzero(state.dead)):
        out.steps[b], out.status[b] = 0, "diverged"
    if state.failure is not None:  # the law failed while settling: nothing was logged
        out.failure, out.failed_at = state.failure, state.failed_at
        out.steps = [0] * run.B
        out.status = ["diverged" if d else "failed" for d in state.dead]
        return out
    shape = (controller.command_dim, run.B)
    dead = state.dead
    frozen = bool(dead.any())  # a Python flag: an array's .any() per step would cost a microsecond
    q, v = state.q, state.v
    bar = Bar(n_steps + 1, "step", "simulate") if progress else None
    k: int = 0
    checked: int = 0
    done = n_steps + 1  # samples completed, should the law or the plant fail
    start = _time.perf_counter()
    with np.errstate(all="ignore"):  # a diverging rollout overflows on its way to being caught
        try:
            for k, r, rd, rdd in zip(range(n_steps + 1), P, PD, PDD, strict=True):
                Q[k] = q
                V[k] = v
                t = k * dt
                u = compute(t, *measure(q, v), r, rd, rdd) if noisy else compute(t, q, v, r, rd, rdd)
                q, v = Q[k], V[k]  # the state as logged before the law ran: a law writing into its q moves no arm
                if getattr(u, "shape", None) != shape:  # at every sample: a column short reads past it
                    _bad_command(controller, u, shape)
                U[k] = u
                for name, log, buf, size in pairs:
                    value = law_signals.get(name)  # the buffer, or an array the law put in its place
                    if value is not buf and getattr(value, "shape", None) != size:
                        _bad_signal(controller, name, value, size)
                    log[k] = value
                if controller.signals is not law_signals or len(law_signals) != len(pairs):
                    _undeclared_signal(controller, [name for name, _, _, _ in pairs])  # at the sample, not later
                if n_delay:
                    applied = U[k - n_delay] if k >= n_delay else (early[k] if early else U[0])
                else:
                    applied = u
                if load is not None:
                    LOAD[k] = load(t, q, v)  # type: ignore[index]
                if motor:
                    TAU[k] = plant.motor_torque()
                    CURRENT[k] = plant.current  # type: ignore[index]
                    if k < n_steps:
                        q, v = advance(t, q, v, np.where(dead, 0.0, applied) if frozen else applied)
                        if frozen:
                            q, v = _freeze(run, q, v, dead)
                        ACC[k] = plant.sample_acceleration  # type: ignore[index]
                        sense()
                    else:
                        ACC[k] = plant.acceleration(t, q, v, TAU[k])  # type: ignore[index]
                else:
                    tau = TAU[k] = torque_of(applied)
                    if k < n_steps:
                        q, v = step(t, q, v, np.where(dead, 0.0, tau) if frozen else tau)
                        if frozen:
                            q, v = _freeze(run, q, v, dead)
                if k - checked >= CHECK_EVERY:
                    if controller.signals is not law_signals or len(law_signals) != len(pairs):
                        _undeclared_signal(controller, [name for name, _, _, _ in pairs])
                    if _check(run, out, dead, checked, k) and not dead.all():
                        q, v = _freeze(run, q, v, dead)
                        frozen = True
                    if bar is not None:
                        bar.done(k, n_steps + 1)
                    checked = k
                    if dead.all():
                        break
        except (Exception, SystemExit) as err:  # (a law may not end the program)
            out.failure, out.failed_at = err, k * dt
            U[k] = 0.0  # its state is logged, its command is not: the check reads the state
            done = k
        out.loop_s = _time.perf_counter() - start
        if out.failure is None and (controller.signals is not law_signals or len(law_signals) != len(pairs)):
            try:
                _undeclared_signal(controller, [name for name, _, _, _ in pairs])
            except InputError as err:
                out.failure, out.failed_at = err, k * dt
        if bar is not None:
            bar.done(k + 1, n_steps + 1)
            bar.close()
        _check(run, out, dead, checked, k)
    if out.failure is not None:
        for b in range(run.B):
            if out.status[b] == "completed":  # the samples before the failing one are complete
                out.status[b], out.steps[b] = "failed", done
    return out


def _bad_signal(controller: Controller, name: str, value: Any, shape: tuple[int, ...]) -> None:
    if value is None:
        got = "nothing (it removed the signal)"
    else:
        got = f"shape {value.shape}" if hasattr(value, "shape") else f"a {type(value).__name__}"
    raise InputError(
        f"controller {controller.name!r} set its signal {name!r} to {got}; expected shape {shape} (channels, "
        f"rollouts) as declared with add_signal: write into the buffer (buf[:] = x) or assign an array of that shape"
    )


def _bad_command(controller: Controller, u: Any, shape: tuple[int, int]) -> None:
    got = f"shape {u.shape}" if hasattr(u, "shape") else f"a {type(u).__name__}"
    raise InputError(
        f"controller {controller.name!r} returned a command of {got}; expected {shape} (one column per rollout)"
    )


def _undeclared_signal(controller: Controller, declared: list[str]) -> None:
    extra = sorted(set(controller.signals) - set(declared))
    if not extra:
        raise InputError(
            f"controller {controller.name!r} replaced its signals dictionary while running; write into the "
            "buffers add_signal returned, or assign arrays of their shape to self.signals[name]"
        )
    raise InputError(
        f"controller {controller.name!r} added the signal(s) {', '.join(extra)} while running; declare every "
        "signal in setup() with add_signal, so that it is logged from the first sample"
    )


def _check(run: _Run, out: _Outcome, dead: NDArray[np.bool_], k0: int, k1: int) -> bool:
    """The divergence rule on samples ``k0..k1``: the first sample whose state or command is
    non-finite or out of its bound, per rollout; a rollout found bad is marked dead and its
    logs cut there. Returns whether any rollout was newly found bad."""
    if k1 < k0:
        return False
    logs, plant = out.logs, run.plant
    blocks = (
        ("q", logs.Q[k0 : k1 + 1], plant.max_position),
        ("v", logs.V[k0 : k1 + 1], plant.max_velocity),
        ("command", logs.U[k0 : k1 + 1], np.full(run.B, math.inf)),
    )
    suspects = np.zeros(run.B, dtype=bool)
    for _, block, bound in blocks:  # one pass over the block; the search below only if needed
        suspects |= (~(np.isfinite(block) & (np.abs(block) <= bound))).any(axis=(0, 1))
    found = False
    for b in (int(i) for i in np.flatnonzero(suspects & ~dead)):
        worst: dict[str, Any] | None = None
        for label, block, bound in blocks:
            bad = ~(np.isfinite(block[:, :, b]) & (np.abs(block[:, :, b]) <= bound[b]))
            if bad.any():
                row, channel = (int(i) for i in np.argwhere(bad)[0])
                if worst is None or k0 + row < worst["sample"]:
                    name = run.names[channel] if block.shape[1] == len(run.names) else f"{label}[{channel}]"
                    worst = {
                        "sample": k0 + row,
                        "time": float(run.samples.time[k0 + row]),
                        "joint": name,
                        "quantity": label,
                        "value": float(block[row, channel, b]),
                        "bound": float(bound[b]),
                    }
        if worst is not None:
            dead[b] = found = True
            out.steps[b], out.status[b] = worst.pop("sample"), "diverged"
            out.divergence[b] = worst
    return found


# -- results -------------------------------------------------------------------------------
def _results(run: _Run, out: _Outcome) -> list[Result]:
    """One result per rollout, cut at its divergence or failure, with the law's evaluation
    signals. A law whose evaluation fails fails the run, its results kept without them."""
    results = [_result(run, out, b) for b in range(run.B)]
    _warn_non_finite_signals(run, out)
    try:
        for b, result in enumerate(results):
            _evaluate(run.controller, result, b)
    except InputError as err:
        for result in results:
            result.signals = {k: v for k, v in result.signals.items() if k in out.logs.signals}
            result.signal_units = {k: v for k, v in result.signal_units.items() if k in out.logs.signals}
        if out.failure is not None:  # the run's own failure is the one to report
            return results
        error = SimulationError(f"simulation stopped after the run: {err}")
        error.results, error.result = results, results[0]
        raise error from err
    return results


def _warn_non_finite_signals(run: _Run, out: _Outcome) -> None:
    """One :class:`~smcpin.errors.SignalWarning` per law signal that is not finite in a
    completed rollout: where it first is, and whether the law ever wrote it (its buffer
    starts as NaN, so a buffer the law stopped writing into is seen, not logged as zeros)."""
    controller = run.controller
    done = [b for b in range(run.B) if out.status[b] == "completed"]
    for name in controller.signals:
        if name not in out.logs.signals:  # a signal added while running (refused)
            continue
        log = out.logs.signals[name]
        for b in done:
            bad = ~np.isfinite(log[: out.steps[b], :, b])
            if not bad.any():
                continue
            k, channel = (int(i) for i in np.argwhere(bad)[0])
            where = f"rollout {b}, " if run.B > 1 else ""
            if bad.all():
                what = (
                    "was never written: write into the buffer add_signal returned (buf[:] = x) "
                    f"or assign an array of its shape to self.signals[{name!r}]"
                )
            else:
                what = f"is {log[k, channel, b]} from t = {k * run.control_dt:.6g} s ({where}channel {channel})"
            warnings.warn(
                f"controller {controller.name!r}: its signal {name!r} {what}",
                SignalWarning,
                stacklevel=user_stacklevel(),
            )
            break


def _evaluate(controller: Controller, result: Result, b: int) -> None:
    """Add the law's evaluation signals of rollout ``b`` to its ``result``, checked: each a
    ``(N, k)`` array of the run's N samples and a unit, under a name of its own."""
    try:
        extra = controller.evaluation_signals(result, b)
    except (Exception, SystemExit) as err:
        raise InputError(f"controller {controller.name!r}: its evaluation_signals failed: {failure(err)}") from err
    if not isinstance(extra, dict):
        raise InputError(
            f"controller {controller.name!r}: evaluation_signals returned a {type(extra).__name__}; "
            "expected a dict of name -> (values (N, k), unit)"
        )
    n = len(result.time)
    for name, item in extra.items():
        taken = reserved_signal(name) or ("the law's logged signal of that name" if name in result.signals else "")
        if taken:
            raise InputError(
                f"controller {controller.name!r}: evaluation signal {name!r} is taken by {taken}; choose another"
            )
        values = item[0] if isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str) else None
        try:
            values = None if values is None else np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            values = None
        if values is None or values.ndim != 2 or values.shape[0] != n:
            got = f"values of shape {values.shape}" if values is not None else f"{type(item).__name__} {item!r:.60}"
            raise InputError(
                f"controller {controller.name!r}: evaluation signal {name!r} is {got}; expected (values ({n}, k), "
                "unit): one row per sample of the run"
            )
        result.signals[name] = values
        result.signal_units[name] = item[1]


def _failure(out: _Outcome, results: list[Result]) -> SimulationError:
    """The error of a failed run, carrying every rollout's partial result."""
    err = out.failure
    assert err is not None
    if isinstance(err, InputError):  # the law broke the interface: our message says how
        error = SimulationError(f"simulation stopped at t = {out.failed_at:.6g} s: {err}")
    else:
        error = SimulationError(f"simulation failed at t = {out.failed_at:.6g} s: {failure(err)}")
    error.results, error.result = results, results[0]
    error.__cause__ = err
    return error


def _fingerprint(robot: Robot) -> str | None:
    """The sha256 of the user's URDF file as the robot was loaded from it (None for other
    robots): what the run ran on, even if the file was edited since the robot was loaded."""
    return (robot.urdf_sha256 or None) if user_urdf(robot) is not None else None


def _result(run: _Run, out: _Outcome, b: int) -> Result:
    n, logs, samples, controller = out.steps[b], out.logs, run.samples, run.controller
    q = logs.Q[:n, :, b].copy()
    result = Result(
        time=samples.time[:n].copy(),
        q=q,
        v=logs.V[:n, :, b].copy(),
        reference=samples.position[:n].copy(),
        reference_velocity=samples.velocity[:n].copy(),
        reference_acceleration=samples.acceleration[:n].copy(),
        output=controller.output.evaluate(run.robot.model, q),
        command=logs.U[:n, :, b].copy(),
        torque=logs.TAU[:n, :, b].copy(),
        signals={name: log[:n, :, b].copy() for name, log in logs.signals.items()},
        signal_units=dict(logs.units),
        settings=run.settings[b],
        timing={"steps": n, "loop_s": out.loop_s, "rollouts": run.B},
        status=out.status[b],
        divergence=out.divergence[b],
        law=type(controller),
    )
    return result


def reference_from_text(text: str, robot: Robot, output: Output, duration: float) -> Reference:
    """A reference from its text form (:func:`smcpin.references.parse_reference`) in the
    output space of a law: a missing start or offset is where the run starts (the default
    reference's first sample for joint outputs, the start configuration's output otherwise)."""
    from smcpin.references import parse_reference

    start = output.value(robot.model, robot.model.createData(), robot.q_start)
    if output.kind == "joints":
        start = robot.default_reference(duration).evaluate(0.0).position[0]
    return parse_reference(text, defaults={"start": start, "offset": start})


def task_reference(
    output: Output, robot: Robot, q: FloatArray | None = None, radius: float = 0.05, frequency: float = 0.5
) -> Reference:
    """The default reference of an output map other than the joints: a circle of ``radius``
    [output units] in its first two channels at ``frequency`` [Hz], starting at the output
    of ``q`` (default the robot's start) with its centre towards the base, so it stays
    inside the workspace of an arm that starts stretched; further channels are held."""
    from smcpin.references import Sinusoid

    z0 = output.value(robot.model, robot.model.createData(), robot.q_start if q is None else q)
    r = len(z0)
    amplitude = np.zeros(r)
    phase = np.zeros(r)
    offset = z0.copy()
    if r == 1:
        amplitude[0] = radius
        return Sinusoid(amplitude=amplitude, frequency=frequency, phase=phase, offset=offset)
    planar = z0[:2]
    norm = float(np.linalg.norm(planar))
    inward = -planar / norm if norm > 1e-9 else np.array([1.0, 0.0])
    centre = planar + radius * inward
    start_angle = float(np.arctan2(-inward[1], -inward[0]))  # where z0 sits on the circle
    amplitude[:2] = radius
    # z_0 = c_0 + R cos(w t + a) = c_0 + R sin(w t + a + pi/2); z_1 = c_1 + R sin(w t + a)
    phase[0], phase[1] = start_angle + np.pi / 2, start_angle
    offset[:2] = centre
    return Sinusoid(amplitude=amplitude, frequency=frequency, phase=phase, offset=offset)


def _check_command_kind(controller: Controller, actuator: Actuator) -> None:
    wanted = "voltage" if isinstance(actuator, DCMotors) else "torque"
    if controller.command_kind != wanted:
        if controller.command_kind == "voltage":
            raise InputError(
                f"controller {controller.name!r} commands armature voltages: simulate it with "
                "actuator='dc-motor' (command line: --actuator dc-motor)"
            )
        raise InputError(
            f"controller {controller.name!r} commands joint torques, but the actuator is {actuator.kind!r} "
            "(armature voltages): use actuator='torque' or a voltage law such as vsc-pi"
        )


def _external_torque(
    disturbance: Disturbance | None, load: LoadTorque | None, q: FloatArray, v: FloatArray
) -> Disturbance | None:
    """The plant's external joint torque on columns: the disturbance minus the load torque
    (each validated on the start state, per rollout or on columns as it declares)."""
    if load is not None and not callable(load):
        raise InputError(f"load must be a function tau_L(t, q, v) or a profile from smcpin.loads, got {load!r}")
    if disturbance is not None and not callable(disturbance):
        raise InputError(f"disturbance must be a function tau_ext(t, q, v), got {disturbance!r}")
    nv = v.shape[0]
    parts = []
    for what, fn, sign in (("disturbance", disturbance, 1.0), ("load torque", load, -1.0)):
        if fn is None:
            continue
        columns = on_columns(fn, nv, what)
        try:
            first = np.asarray(columns(0.0, q[:, None], v[:, None]), dtype=float)
        except ShapeError:
            raise
        except Exception as err:
            raise InputError(f"the {what} function failed at t = 0: {type(err).__name__}: {err}") from None
        if first.shape not in ((nv, 1), (nv,), (1,), ()):
            raise ShapeError(
                what,
                f"({nv},), one per joint, or a scalar" + (" per column" if getattr(fn, "columns", False) else ""),
                first.shape,
            )
        if not np.all(np.isfinite(first)):
            raise InputError(f"the {what} at t = 0 is not finite: {first.ravel().tolist()}")
        parts.append((columns, sign))
    if not parts:
        return None
    if len(parts) == 1 and parts[0][1] > 0:
        return parts[0][0]

    def total(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        out = np.zeros(v.shape)  # zeros_like costs ten times more on a column
        for fn, sign in parts:
            out = out + sign * np.asarray(fn(t, q, v), dtype=float)
        return out

    total.columns = True  # type: ignore[attr-defined]
    return total


def default_duration(reference: Reference | None, control_dt: float) -> float:
    """The duration of a run that does not give one [s]: ``DEFAULT_DURATION``, or the
    reference's whole motion (:attr:`~smcpin.references.Reference.stops_at`, up to the next
    control period) when it lasts longer."""
    stops_at = reference.stops_at if isinstance(reference, Reference) else None
    if stops_at is None or stops_at <= DEFAULT_DURATION or not control_dt > 0:  # a bad period is refused later
        return DEFAULT_DURATION
    return math.ceil(stops_at / control_dt - 1e-9) * control_dt


def _law(controller: Any) -> Controller:
    """The law of a run: a controller instance as it is, a registered name or
    ``module:Class`` (default gains), or a law's class (its default gains)."""
    from smcpin.controllers import Controller, make_controller

    if isinstance(controller, str):
        return make_controller(controller)
    if isinstance(controller, type) and issubclass(controller, Controller):
        return controller()
    if not isinstance(controller, Controller):
        raise InputError(
            "controller must be a smcpin.controllers.Controller, its class, a registered name or "
            f"'module:Class', got {type(controller).__name__}"
        )
    return controller


def _warn_if_cut(reference: Reference, duration: float, which: str = "") -> None:
    """Warn when ``duration`` ends the run before the reference's motion does (``which``
    names a reference the user did not give: the robot's default one)."""
    stops_at = reference.stops_at
    if stops_at is not None and duration < stops_at - 1e-9 * stops_at:
        warnings.warn(
            f"{which or 'the reference'} moves until {stops_at:g} s but the run lasts {duration:g} s: the last "
            f"{stops_at - duration:g} s of its motion are not simulated",
            ReferenceWarning,
            stacklevel=user_stacklevel(),
        )


def tabulate(reference: Reference, n_steps: int, control_dt: float) -> Any:
    """The reference's samples on a run's grid (``n_steps + 1`` samples ``control_dt``
    apart), read-only (the law reads them, never rewrites the run's reference), refused in
    one line where they are not finite (values or durations at the ends of the floats:
    ``cycloidal end=1e308,0``, ``quintic duration=1e-300``), naming the first time and
    quantity: a law fed them would only diverge at t = 0."""
    with np.errstate(all="ignore"):  # (what overflows is refused below, without numpy's warnings)
        samples = reference.evaluate(np.arange(n_steps + 1) * control_dt)
    for name in ("time", "position", "velocity", "acceleration", "jerk"):
        getattr(samples, name).setflags(write=False)
    for name in ("position", "velocity", "acceleration", "jerk"):
        values = getattr(samples, name)
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            (k, channel), source = bad[0], getattr(reference, "source", "") or getattr(reference, "kind", "")
            raise InputError(
                f"the reference{f' ({source})' if source else ''} is not finite: its {name} of channel "
                f"{channel + 1} at t = {samples.time[k]:g} s is {values[k, channel]} (values or durations beyond "
                "what floats hold)"
            )
    return samples


def _check_substeps(plant: Plant, samples: int) -> None:
    """Refuse, before the run, one whose integration steps (``samples`` control periods of
    ``plant.substeps`` each) are above ``SMCPIN_MAX_SIM_STEPS``: a tiny ``sim_dt``, or motors
    whose inductance makes ``L/R`` tiny, would otherwise run for hours."""
    from smcpin.limits import check

    check(
        "sim_steps",
        samples * plant.substeps,
        f"integration steps of the run ({samples} control periods x {plant.substeps:.4g} steps of "
        f"{plant.dt:.3g} s; {plant.step_reason()})",
    )


def _warn_if_moving_at_start(robot: Robot, output: Output, velocity: FloatArray) -> None:
    """One ``ReferenceWarning`` where a settled run's reference moves at ``t = 0``: the
    settling holds the arm at rest at the reference's start, so the run begins with the
    reference's velocity as its velocity error (a kick the law must absorb)."""
    speed = np.abs(velocity)
    if not speed.size or speed.max() <= 1e-6:
        return
    k = int(np.argmax(speed))
    name, unit = output.names(robot.model)[k], output.units(robot.model)[k]
    warnings.warn(
        f"the reference moves at t = 0 ({name} at {velocity[k]:.3g} {unit}/s) but settle holds the arm at rest "
        "before it: the run starts with that velocity error (give a reference that starts at rest, or no settle)",
        ReferenceWarning,
        stacklevel=user_stacklevel(),
    )


def _initial_state(
    robot: Robot, output: Output, reference: Reference, samples: Any, q0: ArrayLike | None, v0: ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    model = robot.model
    joint_reference = isinstance(output, JointOutput) and reference.dim == model.nv
    if q0 is None:
        q = configuration(model, samples.position[0]) if joint_reference else robot.q_start.copy()
    else:
        q = initial_configuration(model, q0)
    if v0 is None:
        v = samples.velocity[0].copy() if joint_reference and q0 is None else np.zeros(model.nv)
    else:
        v = vector("v0", v0, model.nv, broadcast=False)
    return np.asarray(q, dtype=float), np.asarray(v, dtype=float)


def _settings(
    robot: Robot,
    controller: Controller,
    reference: Reference,
    duration: float,
    control_dt: float,
    plant: Plant,
    delay: float,
    q0: FloatArray,
    v0: FloatArray,
) -> dict[str, Any]:
    return {
        "robot": {
            "name": robot.name,
            "spec": robot.spec,
            "nq": robot.nq,
            "nv": robot.nv,
            "joints": robot.joint_names,
            "units": joint_units(robot.model),
            "sha256": _fingerprint(robot),  # of a URDF file of the user's: did it change since the run?
            "end_effector": robot.end_effector,
        },
        "controller": {
            "name": controller.name,
            "params": controller.params.to_dict(),
            "command_unit": controller.command_unit,
            "class": f"{type(controller).__module__}:{type(controller).__qualname__}",
        },
        "reference": reference.to_dict(),
        "output": {
            **controller.output.to_dict(),
            "names": controller.output.names(robot.model),
            "unit": unit_of(units := controller.output.units(robot.model)),
            "units": units,
            "continuous": controller.output.continuous(robot.model).tolist(),
        },
        "duration": duration,
        "control_dt": control_dt,
        "sim_dt": plant.dt,
        "integrator": plant.integrator,  # the one in use (the plant options may say auto)
        "delay": delay,
        "q0": q0.tolist(),
        "v0": v0.tolist(),
        "versions": {"smcpin": __version__, "pinocchio": pin.__version__, "python": sys.version.split()[0]},
    }
