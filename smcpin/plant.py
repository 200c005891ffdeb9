"""The true plant: the arm as it really is, advanced under a held command.

The plant owns the true Pinocchio model (URDF plus payloads) of every rollout a run steps
together and their integration, on rollout columns (:mod:`smcpin.columns`): ``q`` is
``(nq, B)``, ``v`` and torques ``(nv, B)``; a single run is ``B = 1``. It applies what
Pinocchio's ``aba`` leaves out: the URDF's ``<dynamics damping friction>``, extra friction,
external disturbance torques and torque saturation at the URDF effort limits. Controllers
never see this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from smcpin._validate import check_seed, finite_float, vector
from smcpin._value import ByValue
from smcpin.actuators import Actuator, DCMotors, IdealTorque
from smcpin.columns import ModelColumns, broadcast, integrator, matvec, on_columns, per_rollout
from smcpin.errors import InputError
from smcpin.friction import friction_torque
from smcpin.robots import effort_limits

FloatArray = NDArray[np.float64]
#: one step of the plant: ``(t, q, v, u) -> (q, v)``
_Step = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]

#: ``tau_ext(t, q, v) -> (nv,)`` [N m]: external torques acting on the joints, called with
#: one rollout's ``q (nq,)``, ``v (nv,)``; a function with the attribute ``columns = True``
#: is called once with the columns ``(nq, B)``, ``(nv, B)`` and returns ``(nv, B)`` or
#: ``(nv, 1)``.
Disturbance = Callable[[float, FloatArray, FloatArray], FloatArray]

INTEGRATORS = ("auto", "rk4", "rosenbrock", "euler")
#: explicit RK4 is stable for ``dt * lambda < 2.78`` along the negative real axis; ``auto``
#: takes the implicit method where the fastest friction mode ``lambda`` (at the neutral
#: configuration) has ``dt * lambda`` above this, leaving room for the configurations
#: where the arm's inertia is smaller
STIFF_STEP = 2.0
#: [s] the implicit plant's integration step when no sim_dt is given: it resolves the
#: stick-slip of the smoothed Coulomb friction (on z1 and xarm7 under payloads, halving it
#: moves error_max by < 0.5 %; a 1 ms step is stable but off by up to 35 %)
STIFF_SIM_DT = 1e-4
#: gamma of the ROS2 Rosenbrock method (Verwer et al. 1999): L-stable, order 2 for any
#: approximation of the Jacobian
ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
#: with DC motors and no sim_dt, the integration step resolves the fastest electrical
#: time constant L/R with at least this many steps (halving it then moves a run < 1e-5 of
#: its range: tests/test_motors.py)
MOTOR_STEPS_PER_TAU = 8


class MixedIntegrators(InputError):
    """``auto`` resolves to different integrators for the rollouts of one plant (some of
    their joint friction is too stiff for RK4): :func:`smcpin.simulate_many` then steps
    each kind apart, so that a rollout's result never depends on its companions."""

    def __init__(self, choices: list[str]) -> None:
        self.choices = choices
        kinds = "; ".join(
            f"{c} for rollouts {[b for b, x in enumerate(choices) if x == c]}" for c in dict.fromkeys(choices)
        )
        super().__init__(f"integrator auto resolves to {kinds}: one plant steps rollouts of one integrator")


@dataclass(frozen=True, eq=False)
class PlantOptions(ByValue):
    """How the true plant is simulated.

    Attributes:
        integrator: ``"auto"`` (the default: ``"rk4"`` unless the arm's joint friction is
            too stiff for it at the step, then ``"rosenbrock"``), ``"rk4"`` (classical
            Runge-Kutta on the configuration manifold: converged at 1 ms for the papers'
            arms), ``"rosenbrock"`` (the linearly implicit ROS2 method, second order and
            L-stable, the joint friction taken implicitly: for light joints with strong URDF
            damping or Coulomb friction, whose time constants are far below the step) or
            ``"euler"`` (semi-implicit Euler: ``v += dt a``, then ``q = integrate(q, v dt)``).
        sim_dt: integration step [s]; must divide the control period. None: one step per
            control period (the implicit method: steps of at most ``STIFF_SIM_DT``, 0.1 ms).
        saturate: clip the joint torque at the URDF effort limits (joints without a
            positive finite limit are not clipped).
        damping: extra viscous friction [N m s/rad] beyond the URDF's (scalar or per joint).
        coulomb: extra Coulomb friction [N m] beyond the URDF's.
        noise_q, noise_v: standard deviation of Gaussian measurement noise on q [rad] and
            v [rad/s] (seeded by ``seed``).
        seed: seed of the measurement noise.
        max_position, max_velocity: bounds on |q| and |v|; a run that leaves them stops.
    """

    integrator: str = "auto"
    sim_dt: float | None = None
    saturate: bool = True
    damping: Any = 0.0
    coulomb: Any = 0.0
    noise_q: float = 0.0
    noise_v: float = 0.0
    seed: int = 0
    max_position: float = 1e3
    max_velocity: float = 1e3

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise InputError(f"unknown integrator {self.integrator!r}; expected one of {', '.join(INTEGRATORS)}")
        if self.sim_dt is not None:
            object.__setattr__(self, "sim_dt", finite_float("sim_dt", self.sim_dt, positive=True))
        object.__setattr__(self, "seed", check_seed(self.seed))
        for name in ("noise_q", "noise_v"):
            object.__setattr__(self, name, finite_float(name, getattr(self, name), nonnegative=True))
        for name in ("max_position", "max_velocity"):
            object.__setattr__(self, name, finite_float(name, getattr(self, name), positive=True))
        for name in ("damping", "coulomb"):
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(value)) or np.any(value < 0):
                raise InputError(f"extra {name} must be finite and >= 0, got {value.tolist()}")

    def to_dict(self) -> dict[str, Any]:
        """The options as a run's settings record them (under ``plant``)."""
        return {
            "integrator": self.integrator,
            "sim_dt": self.sim_dt,
            "saturate": self.saturate,
            "damping": np.asarray(self.damping).tolist(),
            "coulomb": np.asarray(self.coulomb).tolist(),
            "noise_q": self.noise_q,
            "noise_v": self.noise_v,
            "seed": self.seed,
            "max_position": self.max_position,
            "max_velocity": self.max_velocity,
        }


class Plant:
    """The true arm of ``B`` rollouts, advanced one control period at a time under a
    zero-order hold, on rollout columns.

    Args:
        model: the true Pinocchio model (use :func:`smcpin.uncertainty.true_model`), or one
            per rollout (rollouts with the same or equal models are evaluated together).
        control_dt: control period [s].
        options: integrator, friction, saturation, noise; one for every rollout or one per
            rollout (the integrator, ``sim_dt`` and ``saturate`` must then agree).
        disturbance: external joint torques ``tau_ext(t, q, v)`` (see :data:`Disturbance`).
        actuator: ideal torque (default) or DC motors (their current is then state).
        threads: Pinocchio threads of the rollouts' pooled calls (see :class:`~smcpin.columns.ModelColumns`).
    """

    def __init__(
        self,
        model: pin.Model | Sequence[pin.Model],
        control_dt: float,
        options: PlantOptions | Sequence[PlantOptions] | None = None,
        disturbance: Disturbance | None = None,
        actuator: Actuator | None = None,
        threads: int = 1,
    ) -> None:
        models = [model] if isinstance(model, pin.Model) else list(model)
        rollout_options = [options or PlantOptions()] if isinstance(options, PlantOptions | None) else list(options)
        if not models or not rollout_options:
            raise InputError("a plant needs a true model and plant options (one, or one per rollout)")
        models, rollout_options = broadcast(true_models=models, plant_options=rollout_options)
        B = len(models)
        first = rollout_options[0]
        for o in rollout_options:
            if not isinstance(o, PlantOptions):
                raise InputError(f"plant options must be smcpin.PlantOptions, got {type(o).__name__}")
            if (o.integrator, o.sim_dt, o.saturate) != (first.integrator, first.sim_dt, first.saturate):
                raise InputError("the rollouts of one run share the integrator, sim_dt and saturate options")
        self.options = first
        self.rollout_options = rollout_options
        self.B = B
        self.columns = ModelColumns(models, threads)
        self.model = models[0]
        self.models = models
        self.data = self.model.createData()
        self.nq, self.nv = int(self.model.nq), int(self.model.nv)
        self.control_dt = finite_float("control_dt", control_dt, positive=True)
        self.actuator: Actuator = actuator or IdealTorque()
        self.motors = self.actuator if isinstance(self.actuator, DCMotors) else None
        self.substeps = self._substeps()
        self.dt = self.control_dt / self.substeps
        nv = self.nv
        self.damping = per_rollout(
            [
                np.array(m.damping) + vector("extra damping", o.damping, nv)
                for m, o in zip(models, rollout_options, strict=True)
            ]
        )
        self.coulomb = per_rollout(
            [
                np.array(m.friction) + vector("extra coulomb", o.coulomb, nv)
                for m, o in zip(models, rollout_options, strict=True)
            ]
        )
        self.effort_limit = effort_limits(self.model)[:, None]
        self._saturate = bool(first.saturate and np.isfinite(self.effort_limit).any())
        self._lower = -self.effort_limit
        self.disturbance = disturbance
        self.max_position = np.array([o.max_position for o in rollout_options])
        self.max_velocity = np.array([o.max_velocity for o in rollout_options])
        self._integrate = integrator(self.model, B)
        self._vector_space = self.nq == self.nv
        self._flat = self._flat_dynamics()
        self._acceleration = self._make_acceleration()
        self._rngs = [np.random.default_rng(o.seed) for o in rollout_options]
        self._noise_q = np.array([o.noise_q for o in rollout_options])
        self._noise_v = np.array([o.noise_v for o in rollout_options])
        self.noisy = bool(self._noise_q.any() or self._noise_v.any())
        #: per rollout, the fastest friction mode at rest [1/s] (see :meth:`friction_rates`):
        #: what ``auto`` and the stiffness warning decide by
        self.rest_friction_rates = self.friction_rates()
        #: the integrator in use (``auto`` resolved)
        self.integrator = self._resolve(first.integrator)
        if self.integrator == "rosenbrock" and first.sim_dt is None and self.dt > STIFF_SIM_DT:
            self.substeps = math.ceil(self.control_dt / STIFF_SIM_DT - 1e-9)
            self.dt = self.control_dt / self.substeps
        #: ``step(t, q, v, u) -> (q, v)``: one control period from ``(q, v)`` at time ``t``
        #: under the command ``u`` held: the joint torque, or with DC motors their voltage
        #: (the current is then integrated with the arm); built once for the integrator and
        #: its substeps
        self.step: _Step = self._make_step(self.integrator)
        self.check_stiffness()
        # DC motors: the armature current is state; the plant measures it
        self.current = np.zeros((nv, B))
        self.sample_acceleration = np.zeros((nv, B))  # the true qdd at the last sample

    def _substeps(self) -> int:
        from smcpin.limits import check

        if self.motors is not None:
            self.motors.check(self.nv)
        resolving = self.motors is not None and self.options.sim_dt is None
        sim_dt = self.options.sim_dt or self.control_dt
        # with motors and no sim_dt: the fastest electrical time constant L/R resolved with at
        # least MOTOR_STEPS_PER_TAU steps (a count beyond the floats is refused by the check)
        with np.errstate(all="ignore"):
            if resolving:
                wanted = self.control_dt * MOTOR_STEPS_PER_TAU / self._fastest_motor()
            else:
                wanted = self.control_dt / sim_dt
        check("sim_steps", wanted, f"integration steps of one control period ({self.step_reason()})")
        if resolving:
            return max(1, math.ceil(wanted))
        substeps = round(wanted)
        if substeps < 1 or abs(substeps * sim_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise InputError(
                f"the integration step sim_dt = {sim_dt:g} s must divide the control period "
                f"{self.control_dt:g} s (e.g. {self.control_dt:g}/2 = {self.control_dt / 2:g} s)"
            )
        return int(substeps)

    def _fastest_motor(self) -> float:
        assert self.motors is not None
        return float(self.motors.time_constants.min())

    def step_reason(self) -> str:
        """What sets the plant's step (for a message on how many a run takes): the motors'
        fastest L/R, a given ``sim_dt``, or the implicit integrator's own step."""
        if self.motors is not None and self.options.sim_dt is None:
            return f"the motors' fastest L/R of {self._fastest_motor():.3g} s, {MOTOR_STEPS_PER_TAU} steps each"
        if self.options.sim_dt is None and getattr(self, "integrator", "") == "rosenbrock":
            return f"the implicit integrator's step of at most {STIFF_SIM_DT:g} s"
        return f"sim_dt = {self.options.sim_dt or self.control_dt:.3g} s"

    # -- dynamics -------------------------------------------------------------------------
    @property
    def saturates(self) -> bool:
        """The joint torque is clipped at the effort limits (some joint has one, and the
        options ask for it)."""
        return self._saturate

    def joint_torque(self, command: FloatArray) -> FloatArray:
        """The torque the joints receive for a command ``(nv, B)``: saturated at the effort limits."""
        if self._saturate:
            # two ufuncs cost a third of one np.clip call on small arrays
            return np.minimum(np.maximum(command, self._lower), self.effort_limit)  # type: ignore[no-any-return]
        return command

    def acceleration(self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """Forward dynamics of the true arms with friction and disturbances, per column."""
        return self._acceleration(t, q, v, tau)

    def _make_acceleration(self) -> Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray]:
        """Build the forward dynamics once, without per-call branches (it runs 4x a step in RK4)."""
        dynamics = self.columns.aba
        damping, coulomb = self.damping, self.coulomb
        viscous, dry = bool(damping.any()), bool(coulomb.any())
        disturbance = None if self.disturbance is None else on_columns(self.disturbance, self.nv)

        flat = self._flat
        if flat is not None:  # one rollout: Pinocchio's aba on the column's vector
            return lambda t, q, v, tau: flat(t, q[:, 0], v[:, 0], tau[:, 0])[:, None]  # type: ignore[no-any-return]
        if not (viscous or dry or disturbance is not None):
            return lambda t, q, v, tau: dynamics(q, v, tau)
        if viscous and not dry and disturbance is None:
            return lambda t, q, v, tau: dynamics(q, v, tau - damping * v)

        def full(t: float, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
            tau = tau - friction_torque(v, damping, coulomb)
            if disturbance is not None:
                tau = tau + disturbance(t, q, v)
            return dynamics(q, v, tau)

        return full

    def _flat_dynamics(self) -> Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray] | None:
        """The forward dynamics of a lone rollout on plain vectors ``(nv,)``, Pinocchio's
        ``aba`` with no layer around it (the hot path of a single run), where nothing but the
        URDF's viscous damping is added: None with several rollouts, mimic joints, Coulomb
        friction or disturbances."""
        if self.B != 1 or self.columns.mimic or self.coulomb.any() or self.disturbance is not None:
            return None
        aba, model, data = pin.aba, self.model, self.columns.datas[0]
        damping = self.damping[:, 0].copy()
        if not damping.any():
            return lambda t, q, v, tau: aba(model, data, q, v, tau)  # type: ignore[no-any-return]
        return lambda t, q, v, tau: aba(model, data, q, v, tau - damping * v)  # type: ignore[no-any-return]

    def energy(self, q: FloatArray, v: FloatArray, rollout: int = 0) -> float:
        """Kinetic plus potential energy [J] of one rollout's arm (Pinocchio), at ``q (nq,)``,
        ``v (nv,)`` or at its column of ``(nq, B)``, ``(nv, B)``."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if q.ndim == 2:
            q, v = q[:, rollout], v[:, rollout]
        model = self.models[rollout]
        data = model.createData()
        return float(pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q))

    # -- integration ----------------------------------------------------------------------
    def _make_step(self, integrator: str) -> _Step:
        """One control period under the held command: ``substeps`` steps of the integrator.
        With DC motors the command is the armature voltage (clipped at the motors' limit),
        the current is integrated with ``(q, v)`` and :attr:`sample_acceleration` is the
        true acceleration at the period's start."""
        dt, substeps, motors = self.dt, self.substeps, self.motors
        build = {"rk4": self._make_rk4, "rosenbrock": self._make_rosenbrock}.get(integrator, self._make_euler)
        one, first_stage = build(dt)  # the step, and where it leaves the acceleration at its start
        if motors is None and substeps == 1:
            return one
        voltage = (lambda u: u) if motors is None else motors.voltage
        first = first_stage if motors is not None else None

        def repeated(t: float, q: FloatArray, v: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
            u = voltage(u)
            q, v = one(t, q, v, u)
            if first is not None:
                self.sample_acceleration = first.copy()
            for i in range(1, substeps):
                q, v = one(t + i * dt, q, v, u)
            return q, v

        return repeated

    def _make_euler(self, dt: float) -> tuple[_Step, FloatArray | None]:
        """Semi-implicit (symplectic) Euler: velocity first, then position with the new
        velocity; the motors' current (where there are motors) by explicit Euler."""
        f, integrate, motors = self._acceleration, self._integrate, self.motors
        first = np.zeros((self.nv, self.B))

        def euler(t: float, q: FloatArray, v: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
            if motors is None:
                a = f(t, q, v, u)
            else:
                i = self.current
                a = first[...] = f(t, q, v, motors.torque(i))
                self.current = i + dt * motors.current_rate(i, u, v)
            v = v + dt * a
            return integrate(q, v * dt), v

        return euler, first

    def _make_rk4(self, dt: float) -> tuple[_Step, FloatArray | None]:
        """One step ``dt`` of classical RK4 in the tangent space at q (it is the hot path),
        for the arm alone (the command a held torque) or the arm with DC motors (the command
        their voltage, their current ``i`` state too).

        The four stages live in one preallocated table, a row each: ``[q_i, v_i, a_i, di_i,
        i_i]`` per rollout column (``i`` only with motors). Where the configuration is a
        vector a stage's state is then one multiply-add of the previous row's derivative
        ``[v_i, a_i]``, and the step's increment ``dt/6 (k1 + 2 k2 + 2 k3 + k4)`` one
        weighted sum over the table's rows; elsewhere the stage configuration is ``q (+) c
        v_i`` (``pin.integrate``). Each stage writes into its row, so a step makes a handful
        of NumPy calls besides the four dynamics evaluations instead of two dozen
        temporaries."""
        f, integrate, vector, motors = self._acceleration, self._integrate, self._vector_space, self.motors
        nq, nv, B = self.nq, self.nv, self.B
        nx = 0 if motors is None else nv  # the motors' currents
        width = nq + 2 * nv + 2 * nx
        table = np.zeros((4, width * B))
        rows = table.reshape(4, width, B)
        Q = [rows[i, :nq] for i in range(4)]
        V = [rows[i, nq : nq + nv] for i in range(4)]
        A = [rows[i, nq + nv : nq + 2 * nv] for i in range(4)]
        XD = [rows[i, nq + 2 * nv : nq + 2 * nv + nx] for i in range(4)]
        X = [rows[i, nq + 2 * nv + nx :] for i in range(4)]
        Y = [rows[i, : nq + nv] for i in range(4)]  # a stage's state (q_i, v_i); for vectors
        K = [rows[i, nq : nq + 2 * nv] for i in range(4)]  # a stage's derivative (v_i, a_i)
        # (4, (2 nv + nx) B), flat: every stage's derivative (v_i, a_i) and, with motors, di_i
        derivatives = table[:, nq * B : (nq + 2 * nv + nx) * B]
        weights = (np.array([1.0, 2.0, 2.0, 1.0]) * (dt / 6.0))[:, None]
        weighted = np.empty_like(derivatives)
        increment = np.empty((2 * nv + nx) * B)
        dq, dv = increment[: nv * B].reshape(nv, B), increment[nv * B : 2 * nv * B].reshape(nv, B)
        di = increment[2 * nv * B :].reshape(nx, B)
        h = 0.5 * dt
        # the weighted sum row by row, each column alone (a BLAS product would round a column
        # by where it falls in the table: a rollout would depend on its companions)
        multiply, add, total = np.multiply, np.add, np.add.reduce
        q1, v1, y1, x1 = Q[0], V[0], Y[0], X[0]
        flat = self._flat
        g = f if flat is None else flat
        lone = flat is not None  # one rollout: aba (and the motors) on its rows as plain vectors
        (p1, p2, p3, p4), (u1, u2, u3, u4), (b1, b2, b3, b4) = ([x[:, 0] for x in Z] if lone else Z for Z in (Q, V, A))
        if motors is None:
            g1 = g2 = g3 = g4 = g
        else:  # a stage's current rate beside its acceleration, under the torque of its current
            on = motors.on_vectors() if lone else motors
            torque, rate = on.torque, on.current_rate

            def motor_stage(i: int) -> Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray]:
                x, xd = (X[i][:, 0], XD[i][:, 0]) if lone else (X[i], XD[i])

                def stage(t: float, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
                    xd[...] = rate(x, u, v)
                    return g(t, q, v, torque(x))  # type: ignore[no-any-return]

                return stage

            g1, g2, g3, g4 = (motor_stage(i) for i in range(4))

        def next_state(i: int, c: float) -> Callable[[], object]:
            """Stage ``i + 1``'s state from stage ``i``'s derivative: ``y1 + c k_i``, one
            multiply-add on the table's rows, where the configuration is a vector; else
            ``q1 (+) c v_i`` and ``v1 + c a_i``; with motors also the current ``i_1 + c di_i``."""
            k, y, v, a, q_next, v_next = K[i], Y[i + 1], V[i], A[i], Q[i + 1], V[i + 1]

            def on_vector() -> None:
                add(multiply(k, c, out=y), y1, out=y)

            def on_manifold() -> None:
                q_next[...] = integrate(q1, v * c)
                add(multiply(a, c, out=v_next), v1, out=v_next)

            form = on_vector if vector else on_manifold
            if motors is None:
                return form
            xd, x_next = XD[i], X[i + 1]

            def with_current() -> None:
                form()
                add(multiply(xd, c, out=x_next), x1, out=x_next)

            return with_current

        state2, state3, state4 = next_state(0, h), next_state(1, h), next_state(2, dt)

        def rk4(t: float, q: FloatArray, v: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
            q1[...] = q
            v1[...] = v
            if motors is not None:
                x1[...] = self.current
            held = u[:, 0] if lone else u
            b1[...] = g1(t, p1, u1, held)
            state2()
            b2[...] = g2(t + h, p2, u2, held)
            state3()
            b3[...] = g3(t + h, p3, u3, held)
            state4()
            b4[...] = g4(t + dt, p4, u4, held)
            total(multiply(derivatives, weights, out=weighted), axis=0, out=increment)
            if motors is not None:
                self.current = x1 + di
            return (q + dq if vector else integrate(q, dq)), v + dv

        return rk4, A[0]

    def _make_rosenbrock(self, dt: float) -> tuple[_Step, FloatArray | None]:
        """One step ``dt`` of ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999), a Rosenbrock-W
        method on ``y = (q, v)``, ``y' = (v, a(q, v))``:

        ``W k1 = f(y)``, ``W k2 = f(y + dt k1) - 2 k1``, ``y+ = y + dt (3/2 k1 + 1/2 k2)``,
        ``W = I - gamma dt J``, with ``J = [[0, I], [0, -M^-1 D]]``: the stiff part of the
        dynamics, ``D`` the friction's slope ``d F / dv`` at ``v``. Second order for any
        ``J`` (the rest of ``d a / d(q, v)`` is left out) and L-stable, so friction modes
        far faster than the step decay instead of blowing up. The v-rows of ``W k = r``
        are ``(M + gamma dt D) k_v = M r_v``; then ``k_q = r_q + gamma dt k_v``. One
        ``crba`` and one solve per column and step, two dynamics evaluations."""
        from smcpin.friction import friction_slope

        f, integrate, vector, columns = self._acceleration, self._integrate, self._vector_space, self.columns
        g = ROS2_GAMMA * dt
        damping, coulomb = self.damping, self.coulomb
        diagonal = np.arange(self.nv)

        def ros2(t: float, q: FloatArray, v: FloatArray, tau: FloatArray) -> tuple[FloatArray, FloatArray]:
            M = columns.mass_matrix(q)
            W = M.copy()
            W[:, diagonal, diagonal] += g * np.broadcast_to(friction_slope(v, damping, coulomb), v.shape).T
            A: FloatArray = np.linalg.solve(W, M)  # type: ignore[assignment]  # (M + g D)^-1 M per column, one solve a step
            a1 = f(t, q, v, tau)
            k1v = matvec(A, a1)
            k1q = v + g * k1v
            q2, v2 = (q + dt * k1q if vector else integrate(q, dt * k1q)), v + dt * k1v
            a2 = f(t + dt, q2, v2, tau)
            k2v = matvec(A, a2 - 2.0 * k1v)
            k2q = (v2 - 2.0 * k1q) + g * k2v
            dq = dt * (1.5 * k1q + 0.5 * k2q)
            return (q + dq if vector else integrate(q, dq)), v + dt * (1.5 * k1v + 0.5 * k2v)

        return ros2, None

    def _resolve(self, integrator: str) -> str:
        """``auto``: RK4 unless the fastest friction mode is too fast for it at the step."""
        if self.motors is not None:  # RK4 with the current as state, its step resolving the electrical time constants
            if integrator == "rosenbrock":
                raise InputError("the rosenbrock integrator does not drive DC motors: use rk4 or euler with them")
            return "euler" if integrator == "euler" else "rk4"
        if integrator != "auto":
            return integrator
        choices = ["rosenbrock" if self.dt * rate > STIFF_STEP else "rk4" for rate in self.rest_friction_rates]
        if len(set(choices)) > 1:
            raise MixedIntegrators(choices)
        return choices[0]

    def friction_rates(self, q: FloatArray | None = None) -> FloatArray:
        """Per rollout, the largest eigenvalue of ``M(q)^-1 D`` [1/s], ``D`` the friction's
        slope at rest (viscous plus smoothed Coulomb), ``q`` default neutral: the fastest
        decay its joint friction imposes (0 without friction), ``(B,)``."""
        from scipy.linalg import eigh

        from smcpin.friction import friction_slope

        if not (self.damping.any() or self.coulomb.any()):
            return np.zeros(self.B)
        q = pin.neutral(self.model) if q is None else np.asarray(q, dtype=float)
        M = self.columns.mass_matrix(np.repeat(q.reshape(-1, 1), self.B, axis=1))
        slope = np.broadcast_to(friction_slope(np.zeros((self.nv, 1)), self.damping, self.coulomb), (self.nv, self.B))
        return np.array([float(eigh(np.diag(slope[:, b]), M[b], eigvals_only=True)[-1]) for b in range(self.B)])

    def friction_time_constants(self, q: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Per joint, at ``q`` (default neutral), for the first rollout: the viscous time
        constant ``M_jj / d_j`` and that of the smoothed Coulomb friction, ``M_jj v_s / c_j``
        (``v_s`` its smoothing speed) [s]; inf where there is none. An explicit step much
        longer than either is unstable."""
        from smcpin.friction import COULOMB_SMOOTHING

        M = pin.crba(self.model, self.model.createData(), pin.neutral(self.model) if q is None else q)
        inertia = np.diag(M).copy()
        damping, coulomb = self.damping.max(axis=1), self.coulomb.max(axis=1)
        with np.errstate(divide="ignore"):
            viscous = np.where(damping > 0, inertia / damping, np.inf)
            dry = np.where(coulomb > 0, inertia * COULOMB_SMOOTHING / coulomb, np.inf)
        return viscous, dry

    def check_stiffness(self) -> None:
        """Warn (:class:`~smcpin.errors.StiffnessWarning`) when an explicit integrator's step
        is too long for the fastest friction mode (``dt * lambda > STIFF_STEP``, the rule
        ``auto`` uses): explicit RK4 and Euler lose stability there (the Rosenbrock method
        does not). The warning names the joint of the shortest friction time constant."""
        explicit = self.integrator != "rosenbrock" or self.motors is not None
        if explicit and self.dt * float(self.rest_friction_rates.max()) > STIFF_STEP:
            import warnings

            from smcpin.errors import StiffnessWarning
            from smcpin.robots import dof_names

            viscous, dry = self.friction_time_constants()
            tau = np.minimum(viscous, dry)
            j = int(np.argmin(tau))
            kind = "viscous" if viscous[j] <= dry[j] else "Coulomb (smoothed)"
            warnings.warn(
                f"the integration step {self.dt:g} s is longer than the {kind} friction time constant "
                f"{tau[j]:.2g} s of joint {dof_names(self.model)[j]} (light joint, strong URDF friction): the "
                f"explicit plant may diverge or be inaccurate; pass a sim_dt below {tau[j]:.1g} s "
                "(--sim-dt) or remove that friction",
                StiffnessWarning,
                stacklevel=4,
            )

    # -- DC motors: (q, v, i) integrated together -----------------------------------------
    def step_motor(self, t: float, q: FloatArray, v: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Advance one control period under the armature voltage ``u`` (held, clipped at the
        motors' limit), updating :attr:`current`; :attr:`sample_acceleration` gets the true
        acceleration at ``t``. It is :attr:`step` of a plant with DC motors."""
        if self.motors is None:
            raise InputError("step_motor drives DC motors; this plant's actuator is the ideal torque (use step)")
        return self.step(t, q, v, u)

    def motor_torque(self) -> FloatArray:
        """Joint torque the motors give at the present current [N m]."""
        return self.motors.torque(self.current)  # type: ignore[union-attr]

    # -- sensing --------------------------------------------------------------------------
    def measure(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """What the sensors report: the state, plus seeded Gaussian noise if configured (each
        rollout its own generator, seeded by its options)."""
        if not self.noisy:
            return q, v
        qm, vm = q, v
        # each rollout's generator draws its q noise, then its v noise, as that rollout alone would
        if self._noise_q.any():
            qm = self._integrate(q, self._draw(self._noise_q))
        if self._noise_v.any():
            vm = v + self._draw(self._noise_v)
        return qm, vm

    def _draw(self, std: FloatArray) -> FloatArray:
        zero = np.zeros(self.nv)
        return np.stack(
            [s * g.standard_normal(self.nv) if s else zero for s, g in zip(std, self._rngs, strict=True)], 1
        )
