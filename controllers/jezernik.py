"""Jezernik, Curk & Harnik (1994): decentralized sliding mode control with a DC-motor
voltage input and a disturbance observer per joint.

Each joint ``i`` is a subsystem ``J_i qdd_i + h_i = tau_i`` (5), ``J_i`` a constant nominal
inertia and ``h_i`` everything else (coupling, friction, load) treated as a disturbance
torque. The law for joint ``i`` reads only that joint's measured ``q_i``, ``qd_i`` and motor
current ``i_i`` (``tau_i = N_i K_m,i i_i`` with the nominal motor constants), the reference
and its own state; the arrays below hold the ``n`` independent laws side by side (every
gain is diagonal, nothing couples the joints):

.. math::
    \\hat{\\ddot q}_i &= (\\tau_i - \\hat h_i) / J_i                                          && (10) \\\\
    \\sigma^*_i &= (\\ddot q_{r,i} - \\hat{\\ddot q}_i) + K_{v,i} \\dot e_i + K_{p,i} e_i,
        \\quad e_i = q_{r,i} - q_i                                                            && (15) \\\\
    u_i &= +U_i \\text{ if } \\sigma^*_i > 0, \\; -U_i \\text{ if } \\sigma^*_i < 0            && (14)

held over the control period (the paper's 0.5 ms). The bang-bang armature voltage is what
a power converter gives; the motor inductance keeps the current, hence the torque,
continuous. Disturbance observers:

- ``vsc-pi`` (11)-(13), (32)-(33), read as the PI speed-error estimator the paper's text
  and its Fig. 1 describe (the scan of these equations is unreadable): integrate the model
  ``hat(qd)_i = int(hat(qdd)_i)`` and correct from the speed mismatch,
  ``h_hat_i = J_i [l_P (hat(qd)_i - qd_i) + l_I int(hat(qd)_i - qd_i)]``. With exact J_i
  ``h_hat / h = (l_P s + l_I) / (s^2 + l_P s + l_I)``: zero steady-state error for a
  constant and for a ramping load. Defaults ``l_P = 2 l``, ``l_I = l^2`` (a double pole at
  ``-l``, ``l = 500``).
- ``vsc-linear`` (34)-(37): the reduced-order linear observer
  ``dz/dt = -l z + l (tau + l J qd)``, ``h_hat = z - l J qd``, i.e. ``h_hat = l / (s + l)
  (tau - J s qd)``: a first-order lag of the true disturbance (a ramp leaves ``slope / l``).
  Sampled exactly for a torque held and a speed linear over the period:
  ``h_hat[k+1] = d h_hat[k] + (1 - d)(tau[k] - J (qd[k+1] - qd[k]) / dt)``, ``d = e^(-l dt)``,
  stable for any ``l``. The PI estimator is sampled with an explicit integration of the
  model speed; its error dynamics are stable only while ``l dt`` stays below about 0.83 for
  the default ``l_P, l_I`` (checked at reset, for any ``l_P, l_I``).

Sliding-mode poles (the paper's, :data:`PAPER_GAINS`): ``-l = -500`` for the observer,
``-25, -25`` for the switching surface (``Kv = 50``, ``Kp = 625``). By default the gains are
designed from the control period (:func:`design_poles`): the observer's pole at
``0.25 / dt`` (the paper's 500 at its 0.5 ms) and the surface's double pole a decade below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smcpin._validate import check_gain, positive_gain
from smcpin.columns import column
from smcpin.controllers.base import Controller, ControllerParams
from smcpin.errors import GainError, InputError
from smcpin.nominal import NominalModel
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]

#: the paper's gains (section 5): observer pole -500, sliding poles -25, -25
PAPER_GAINS = {"observer_pole": 500.0, "Kv": 50.0, "Kp": 625.0}
#: the designed observer pole times the control period: the paper's 500 x 0.5 ms
OBSERVER_POLE_X_DT = 0.25
#: how much slower than the observer the switching surface's double pole is designed: the
#: usual decade of time-scale separation (the paper's poles are 20x apart)
POLE_SEPARATION = 10.0


def design_poles(dt: float) -> dict[str, float]:
    """Jezernik, Curk & Harnik's poles from the control period ``dt`` [s]: the observer
    pole ``l = OBSERVER_POLE_X_DT / dt`` (the observer tracks within a few samples, and the
    sampled PI estimator stays stable, ``l dt < 0.83``), the sliding surface's double pole
    ``p = l / POLE_SEPARATION`` (``Kv = 2 p``, ``Kp = p^2``), so that the disturbance
    estimate the surface relies on (10) settles before the surface moves. At the paper's
    0.5 ms: ``l = 500``, ``p = 50`` (the paper's 25 are measured too slow on other arms:
    with them the voltage laws passed 2 and 4 of the 13 arms of ``smcpin matrix``, with
    ``p = l / 10`` 11 each)."""
    l = OBSERVER_POLE_X_DT / dt
    p = l / POLE_SEPARATION
    return {"observer_pole": l, "Kv": 2.0 * p, "Kp": p * p}


def motor_check(
    nominal: NominalModel, reference: ReferenceSamples, motors: Any, law: str = "", needed: list[Any] | None = None
) -> dict[str, Any]:
    """Whether the motors can drive the reference on every arm the declared bounds allow:
    the law switches the full voltage ``U`` (14), so a joint follows only while the torque
    it needs stays below what its motor gives at that speed, ``N K_m (U - K_e N |qd|) / R``
    (the stall torque less the back EMF's share). The torque needed is the inverse dynamics
    of the reference's states on each corner of the declared set, the rotors' inertia
    included (:func:`~smcpin.controllers.design.needed_torques`), plus the friction's size.
    Returns the record (the smallest margin, available over needed, per joint) and warns
    (DesignWarning) where a margin is below 1, naming the joint."""
    import warnings

    from smcpin.controllers.design import needed_torques
    from smcpin.errors import DesignWarning

    stall = np.array([m.stall_torque for m in motors])
    free = np.array([m.no_load_speed for m in motors])
    margins = np.full(nominal.nv, np.inf)
    worst: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)] * nominal.nv
    for v, tau, friction in needed_torques(nominal, reference) if needed is None else needed:
        need = np.abs(tau) + np.abs(friction)
        give = stall * np.clip(1.0 - np.abs(v) / free, 0.0, None)
        ratio = np.where(need > 0, give / np.maximum(need, 1e-300), np.inf)
        for i in np.flatnonzero(ratio < margins):
            margins[i] = ratio[i]
            worst[i] = (float(need[i]), float(abs(v[i])), float(give[i]))
    j = int(np.argmin(margins))
    record = {
        "motor_margin": [float(x) if np.isfinite(x) else None for x in margins],
        "motor_condition": "N K_m (U - K_e N |qd|) / R above the torque the reference needs, within the bounds",
    }
    if margins[j] < 1.0:
        need, speed, give = worst[j]
        warnings.warn(
            f"{law or 'the voltage law'}: the motor of {nominal.joint_names[j]} cannot drive this reference within "
            f"the declared bounds: it needs {need:.3g} N m at {speed:.3g} rad/s, where the motor gives {give:.3g} N m "
            f"(stall {stall[j]:.3g} N m): a slower reference, a stronger motor or smaller bounds",
            DesignWarning,
            stacklevel=4,
        )
    return record


@dataclass(frozen=True, eq=False)
class VSCParams(ControllerParams):
    """Gains of the decentralized law (scalars or one value per joint).

    ``J``: the constant nominal inertia per joint: None = the diagonal of the nominal M at
    the start configuration (the paper's "nominal value", from which d11 grows to three
    times along its motion), ``"mean"`` = the diagonal of M averaged along the reference,
    or the values [kg m^2]. ``torque_constant`` (``N K_m`` at the joint [N m/A]) and
    ``voltage`` (``U`` [V]) default to the nominal motor table the plant's motors were
    bought from (:attr:`NominalModel.motors`).
    """

    Kv: Any = None  # [1/s]   None: designed (design_poles); the paper's 50 (poles -25, -25)
    Kp: Any = None  # [1/s^2] None: designed; the paper's 625
    observer_pole: Any = None  # l [1/s]: None: designed from the period; the paper's 500
    J: Any = None  # [kg m^2]
    torque_constant: Any = None  # [N m/A] N K_m per joint
    voltage: Any = None  # [V] U per joint

    def __post_init__(self) -> None:
        for name in ("Kv", "Kp"):
            if getattr(self, name) is not None:
                check_gain(name, getattr(self, name))
        if self.observer_pole is not None:
            object.__setattr__(self, "observer_pole", positive_gain("observer_pole", self.observer_pole))
        if isinstance(self.J, str) and self.J != "mean":
            raise GainError(f"J must be 'mean', None or one positive inertia per joint, got {self.J!r}")
        if self.J is not None and not isinstance(self.J, str):
            check_gain("J", self.J)
        for name in ("torque_constant", "voltage"):
            if getattr(self, name) is not None:
                check_gain(name, getattr(self, name))


@dataclass(frozen=True, eq=False)
class PIParams(VSCParams):
    """The PI disturbance estimator; None: ``l_P = 2 l``, ``l_I = l^2``."""

    l_P: Any = None  # [1/s]
    l_I: Any = None  # [1/s^2]

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("l_P", "l_I"):
            if getattr(self, name) is not None:
                check_gain(name, getattr(self, name))


class DecentralizedVSC(Controller):
    """Base of Jezernik, Curk & Harnik's laws; subclasses give the observer."""

    robust = True

    command_kind: ClassVar[str] = "voltage"
    command_unit: ClassVar[str] = "V"
    measures_current: ClassVar[bool] = True
    default_control_dt: ClassVar[float] = 5e-4  # the paper's 0.5 ms
    Params: ClassVar[type[ControllerParams]] = VSCParams
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": PAPER_GAINS}
    params: VSCParams

    def setup(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        p, n = self.params, nominal.nv
        self._error = nominal.coordinate_error  # r - q, wrapped on continuous joints
        # every gain an (n, 1) column that broadcasts over the rollouts
        designed = design_poles(self.dt)
        if p.Kv is None or p.Kp is None or p.observer_pole is None:
            self.design = {
                "rule": f"observer pole {OBSERVER_POLE_X_DT:g} / dt, sliding double pole {POLE_SEPARATION:g}x slower",
                **{k: v for k, v in designed.items() if getattr(p, k) is None},
            }
        gains = {k: designed[k] if getattr(p, k) is None else getattr(p, k) for k in designed}
        self._Kv, self._Kp = column("Kv", gains["Kv"], n), column("Kp", gains["Kp"], n)
        motors = nominal.motors
        if (p.torque_constant is None or p.voltage is None) and motors is None:
            raise InputError(
                f"controller {self.name!r} needs the motors' torque constants and voltage: simulate with "
                "actuator='dc-motor' or give torque_constant= and voltage="
            )
        self._Kt = column(
            "torque_constant",
            p.torque_constant if p.torque_constant is not None else [m.gear * m.torque_constant for m in motors],  # type: ignore[union-attr]
            n,
        )
        self._U = column("voltage", p.voltage if p.voltage is not None else [m.voltage_limit for m in motors], n)  # type: ignore[union-attr]
        if motors is not None and p.voltage is None and p.torque_constant is None:
            from smcpin.controllers.design import effort_check, needed_torques

            needed = needed_torques(nominal, reference)  # once, for both checks
            checks = {**motor_check(nominal, reference, motors, self.name, needed)}
            checks.update(effort_check(nominal, reference, self.name, needed))
            self.add_design([checks] * nominal.size)
        if p.J is None:  # the diagonal of each rollout's nominal M at its start, (n, B)
            J = np.ascontiguousarray(np.einsum("bii->ib", nominal.mass_matrix(q0)))
        elif isinstance(p.J, str):
            mean = nominal.mean_inertia_along(reference)
            J = (
                np.diag(mean).reshape(n, 1).copy()
                if mean.ndim == 2
                else np.ascontiguousarray(np.einsum("bii->ib", mean))
            )
        else:
            J = column("J", p.J, n)
        if not np.all(J > 0):
            raise GainError(f"the nominal inertia J must be positive, got {J[:, 0].tolist()}")
        #: the constant nominal inertia per joint: (n, 1), or (n, B) with one per rollout
        self.J = J
        self._l = float(gains["observer_pole"])
        self._qdd_hat = np.zeros((n, self.size))  # the last estimated acceleration (10)
        self._sigma = self.add_signal("sigma", n, "rad/s^2 (sigma*)")
        self._h_hat = self.add_signal("h_hat", n, "N m")
        self.setup_observer(q0, v0)

    def setup_observer(self, q0: FloatArray, v0: FloatArray) -> None:
        """Build the observer's state from the first measurement (``q0``, ``v0`` columns), its
        estimate starting at zero (the PI estimator also checks here that it is stable at the
        control period)."""
        raise NotImplementedError

    def estimate(self, tau: FloatArray, v: FloatArray) -> FloatArray:
        """This sample's disturbance estimate ``h_hat`` (and the observer's update)."""
        raise NotImplementedError

    def compute(
        self, t: float, q: FloatArray, v: FloatArray, r: FloatArray, rd: FloatArray, rdd: FloatArray
    ) -> FloatArray:
        tau = self._Kt * self.current  # type: ignore[operator]  # from the measured current
        h_hat = self.estimate(tau, v)
        self._h_hat[:] = h_hat
        qdd_hat = self._qdd_hat = (tau - h_hat) / self.J  # (10), kept: the PI estimator integrates it
        sigma = (rdd - qdd_hat) + self._Kv * (rd - v) + self._Kp * self._error(r, q)  # (15)
        self._sigma[:] = sigma
        return self._U * np.sign(sigma)  # type: ignore[no-any-return]  # (14)

    def evaluation_signals(self, result: Any, rollout: int = 0) -> dict[str, tuple[FloatArray, str]]:
        """The true disturbance of (5) with this law's J, ``h = tau - J qdd`` (the motors'
        torque and the true acceleration the plant logged), and the estimate's error."""
        acceleration = result.signals.get("acceleration")
        h_hat = result.signals.get("h_hat")
        if acceleration is None or h_hat is None:
            return {}
        J = self.J[:, rollout] if self.J.shape[1] > 1 else self.J[:, 0]
        h_true = result.torque - J * acceleration
        return {"h_true": (h_true, "N m"), "h_error": (h_hat - h_true, "N m")}


class PIObserverVSC(DecentralizedVSC):
    """Jezernik, Curk & Harnik (1994) VSC with the PI disturbance estimator, eqs. (11)-(13), (32)-(33)."""

    name = "vsc-pi"
    description = "Jezernik, Curk & Harnik (1994) decentralized VSC, PI disturbance estimator, eqs. (10)-(15)"
    Params = PIParams
    params: PIParams

    def setup_observer(self, q0: FloatArray, v0: FloatArray) -> None:
        n, l = self.nominal.nv, self._l  # type: ignore[union-attr]
        p = self.params
        self._lP = column("l_P", p.l_P if p.l_P is not None else 2.0 * l, n)
        self._lI = column("l_I", p.l_I if p.l_I is not None else l * l, n)
        radius = sampled_pi_radius(self._lP.ravel(), self._lI.ravel(), self.dt)
        if radius >= 1.0:
            raise GainError(
                f"the PI estimator sampled at {self.dt:g} s is unstable with l_P = {self._lP.max():g}, "
                f"l_I = {self._lI.max():g} (spectral radius {radius:.3g} >= 1; with the defaults l dt must stay "
                f"below 0.83, here observer_pole x control_dt = {l * self.dt:.3g}): lower observer_pole or the period"
            )
        self._v_hat = np.array(v0, dtype=float)
        self._int = np.zeros((n, self.size))

    def estimate(self, tau: FloatArray, v: FloatArray) -> FloatArray:
        # the model speed integrated with the last estimated acceleration (13), which compute keeps
        self._v_hat = self._v_hat + self.dt * self._qdd_hat
        mismatch = self._v_hat - v
        self._int = self._int + self.dt * mismatch
        return self.J * (self._lP * mismatch + self._lI * self._int)  # type: ignore[no-any-return]


class LinearObserverVSC(DecentralizedVSC):
    """Jezernik, Curk & Harnik (1994) VSC with the reduced-order linear observer, eqs. (34)-(37)."""

    name = "vsc-linear"
    description = "Jezernik, Curk & Harnik (1994) decentralized VSC, linear disturbance observer, eqs. (34)-(37)"

    def setup_observer(self, q0: FloatArray, v0: FloatArray) -> None:
        # h_hat = l/(s + l) (tau - J s qd) sampled exactly for tau held and qd linear over the
        # period: with z = h_hat + c J qd, c = (1 - d)/dt, z[k+1] = d z[k] + (1 - d)(tau[k] + c J qd[k])
        self._decay = math.exp(-self._l * self.dt)
        self._cJ = (1.0 - self._decay) / self.dt * self.J
        self._z = self._cJ * np.array(v0, dtype=float)  # h_hat(0) = 0

    def estimate(self, tau: FloatArray, v: FloatArray) -> FloatArray:
        cJv = self._cJ * v
        h_hat = self._z - cJv
        self._z = self._decay * self._z + (1.0 - self._decay) * (tau + cJv)
        return h_hat  # type: ignore[no-any-return]


def sampled_pi_radius(l_P: FloatArray, l_I: FloatArray, dt: float) -> float:
    """Spectral radius of the sampled PI estimator's error dynamics (exact J, the worst
    joint): for the speed mismatch m and its integral I (scaled by 1/dt),
    ``m' = (1 - p) m - q I``, ``I' = (1 - p) m + (1 - q) I`` with ``p = l_P dt``, ``q = l_I dt^2``."""
    worst = 0.0
    for p, q in zip(np.atleast_1d(l_P) * dt, np.atleast_1d(l_I) * dt * dt, strict=True):
        A = np.array([[1.0 - p, -q], [1.0 - p, 1.0 - q]])
        worst = max(worst, float(np.abs(np.linalg.eigvals(A)).max()))
    return worst
