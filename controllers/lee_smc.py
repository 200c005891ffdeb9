"""Lee (1991): sliding mode control with a time-delay disturbance observer.

The controller knows only a constant nominal inertia ``J_N`` (or, where the design finds
that no constant one contracts along the motion, ``c M_hat(q)`` of the nominal model: ours). Everything else (Coriolis,
gravity, friction, the inertia error, the payload) is lumped into a disturbance and
estimated every sample from its own last torque and the Euler-differenced velocity:

.. math::
    \\tau(t) &= \\tau_D(t) + \\tau_{eq}(t) + \\tau_x(t)                         && (18), (20) \\\\
    \\tau_D(t) &= \\tau(t - h) - J_N \\hat{\\ddot q}(t),\\quad
        \\hat{\\ddot q}(t) = (\\dot q(t) - \\dot q(t - h)) / h                   && (19) \\\\
    \\tau_{eq}(t) &= J_N (\\ddot q_r + K_v \\dot e + K_p e)                      && (21) \\\\
    \\tau_x(t) &= J_N (k_{x1} s + k_{x2}\\, \\phi(s))                            && (22), (34)

with ``e = q_r - q`` (4) and the integral sliding surface ``s = ed + Kv e + Kp int(e)``
(6). Theorem 1 uses ``phi(s) = s / (||s|| + delta)`` (eq. 22, Euclidean norm); Theorem 2
``phi_i = s_i / (|s_i| + delta)`` (eqs. 34-35, element-wise). Both are continuous, so the
command does not chatter.

The closed loop obeys ``ds/dt = n - kx1 s - kx2 phi(s)`` (24) with ``n`` the residual
(25) left by the acceleration estimate and the one-sample delay; ``n`` is recovered
after the run from consecutive samples of the logged ``s`` (the loop does not pay for it),
so ``N = max ||n||`` (26) and ``N_inf = max ||n||_inf`` (37) can be checked against
conditions (28) and (39).

This module also holds the design helpers of Lemma 1 (:func:`lemma1`) and the gain
conditions of Theorems 1 and 2 (:func:`check_switching_gain`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smcpin._validate import check_gain, gain_matrix, nonnegative_gain, positive_gain
from smcpin.columns import matvec, norm
from smcpin.controllers.base import Controller, ControllerParams
from smcpin.controllers.design import ConfigurationInertia, certify, design_inertia, designed_pole, effort_check
from smcpin.errors import GainError, InputError, ShapeError
from smcpin.nominal import NominalModel
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]

INERTIA_CHOICES = ("designed", "start", "diagonal", "mean")
#: the paper's gains (section 5) and its J_N, the nominal M at the start: ``gains="paper"``
PAPER_GAINS: dict[str, Any] = {"Kp": 400.0, "Kv": 40.0, "kx1": 50.0, "kx2": 10.0, "delta": 0.05, "inertia": "start"}


@dataclass(frozen=True, eq=False)
class LeeSMCParams(ControllerParams):
    """Gains of Lee's sliding mode controllers: None (the default) is designed for the arm,
    the reference, the control period and the declared bounds (:func:`design_gains`);
    ``gains="paper"`` gives the paper's (section 5, :data:`PAPER_GAINS`).

    ``J_N`` is the constant nominal inertia: with ``inertia="designed"`` (default) the rule
    of :func:`design_inertia` (the nominal M at the start or averaged along the reference,
    scaled so that the time-delay estimate of eq. (19) contracts over the reference and the
    declared bounds); ``"start"`` the nominal M at the start configuration (the paper's
    choice), ``"diagonal"`` its diagonal, ``"mean"`` M averaged along the reference; or an
    explicit ``J_N`` matrix (n x n, positive definite).
    """

    Kp: Any = None  # [1/s^2] sliding surface (6): integral-of-error gain; the paper's 400
    Kv: Any = None  # [1/s]   sliding surface (6): error gain; the paper's 40 (double pole at -20 rad/s)
    kx1: Any = None  # [1/s] linear feedback of s, eq. (22); the paper's 50
    kx2: Any = None  # [rad/s^2] gain of the continuous switching term, eq. (22) / (34); the paper's 10
    delta: Any = None  # [rad/s] boundary of the switching function, eq. (22) / (35); the paper's 0.05
    inertia: str = "designed"  # how J_N is chosen: "designed", "start", "diagonal" or "mean"
    J_N: Any = None  # [kg m^2] explicit constant nominal inertia (overrides `inertia`)
    friction: str = "nominal"  # "nominal": the URDF's friction at the current speed in (19); "none": the paper's

    def __post_init__(self) -> None:
        for name in ("Kp", "Kv"):
            if getattr(self, name) is not None:
                check_gain(name, getattr(self, name))
        for name in ("kx1", "kx2"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, nonnegative_gain(name, getattr(self, name)))
        if self.delta is not None:
            object.__setattr__(self, "delta", positive_gain("delta", self.delta))
        if self.friction not in ("nominal", "none"):
            raise GainError(f"friction must be 'nominal' or 'none', got {self.friction!r}")
        if self.inertia not in INERTIA_CHOICES:
            raise GainError(f"inertia must be one of {', '.join(INERTIA_CHOICES)}, got {self.inertia!r}")
        if self.J_N is not None:
            J = np.asarray(self.J_N, dtype=float)
            if J.ndim != 2 or J.shape[0] != J.shape[1]:
                raise GainError(f"J_N must be a square matrix, got shape {J.shape}")
            gain_matrix("J_N", J, J.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """The gains as plain JSON values, the ``inertia`` choice as its name."""
        out = super().to_dict()
        out["inertia"] = self.inertia
        return out


class LeeSMC(Controller):
    """Lee (1991) SMC with the time-delay disturbance estimate; see the module docstring.

    Subclasses choose the switching function (Theorem 1 or 2).
    """

    robust = True

    Params = LeeSMCParams
    params: LeeSMCParams
    theorem: ClassVar[int] = 0
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": PAPER_GAINS}

    def setup(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        n = nominal.nv
        p = self.params
        #: the nominal inertia: a constant (n, n), (B, n, n) with one nominal model per rollout,
        #: or a ConfigurationInertia (J(q) = c M_hat(q), where no constant one contracts)
        self.J_N = self.nominal_inertia(nominal, reference)
        self._following = self.J_N if isinstance(self.J_N, ConfigurationInertia) else None
        gains = {k: getattr(p, k) for k in ("Kp", "Kv", "kx1", "kx2", "delta")}
        if any(v is None for v in gains.values()):
            gains, records = design_gains(nominal, reference, self.dt, self.J_N, self.theorem, p)
            effort = effort_check(nominal, reference, self.name)
            self.add_design([{**rec, **effort} for rec in records])
            for rec in self.design.get("rollouts", [self.design]):
                self._certify(rec)
        Kp, Kv = gain_matrix("Kp", gains["Kp"], n), gain_matrix("Kv", gains["Kv"], n)
        self._diagonal = not (
            np.count_nonzero(Kp - np.diag(np.diag(Kp))) or np.count_nonzero(Kv - np.diag(np.diag(Kv)))
        )
        # diagonal gains as (n, 1) columns that broadcast over the rollouts, else matrices
        self._Kp, self._Kv = (
            (np.diag(Kp).reshape(n, 1).copy(), np.diag(Kv).reshape(n, 1).copy()) if self._diagonal else (Kp, Kv)
        )
        # scalars, or (1, B) rows where each rollout's nominal model has its own design
        self._kx1, self._kx2, self._delta = (_row(gains[k]) for k in ("kx1", "kx2", "delta"))
        self._joint_space = nominal.nq == nominal.nv
        self._error = nominal.coordinate_error
        h = self.dt
        self._h, self._inv_h = h, 1.0 / h
        # internal state, one column per rollout: the integral of e, the last e, s, v and command
        B = self.size
        self._int_e = np.zeros((n, B))
        self._e_prev: FloatArray | None = None
        self._s_prev: FloatArray | None = None
        self._phi_prev = np.zeros((n, B))
        self._v_prev = np.array(v0, dtype=float)  # so that qdd_hat(0) = 0
        self._tau_prev = np.zeros((n, B))  # tau(-h): nothing was applied before the start
        # tau(t - h) of (19) is the last command as the arm receives it: clipped at the
        # actuators' effort limits (the designer's data), or the estimate would wind up
        # while the command saturates (an input delay, which the law does not know, is not
        # modelled here)
        limit = nominal.effort_limit
        self._limit = (-limit, limit) if np.isfinite(limit).any() else None
        # the nominal friction enters the estimate (19) at the current speed: its change since
        # the last sample is added (damping * dv where it is viscous only)
        self._friction = nominal.friction_torque if p.friction == "nominal" and nominal.has_friction else None
        self._viscous = nominal.damping if self._friction is not None and not np.any(nominal.coulomb) else None
        if self._friction is not None and self._viscous is None:  # the friction at the last speed
            self._F_prev = nominal.friction_torque(self._v_prev)
        self._s = self.add_signal("s", n, "rad/s")
        self._tau_D = self.add_signal("tau_D", n, "N m")
        # the residual n of (24) is recovered after the run from the logged s (see
        # evaluation_signals); what it needs from before t = 0 (a settling phase) is kept here
        self._before_start: tuple[FloatArray, FloatArray] | None = None

    def _certify(self, record: dict[str, Any]) -> None:
        """The a-priori part of the run's certificate (:func:`~smcpin.controllers.design.certify`):
        condition (28) or (39) at ``CERTIFIED_N`` times the estimated residual, on top of the
        premises every design shares; the run checks the rest (:meth:`run_premises`)."""
        g = record["gains"]
        name, eq = ("N", "(28)") if self.theorem == 1 else ("N_inf", "(39)")
        N_cert = record["N_certified"]
        margin = g["kx2"] + g["kx1"] * g["delta"] - N_cert
        held = margin > 0 if self.theorem == 1 else margin >= 0
        premise = (
            f"condition {eq} holds for {name} up to {CERTIFIED_N:g} x its a-priori estimate (an estimate, "
            "not a bound: the run checks its measured residual)",
            bool(held),
            f"kx2 + kx1 delta = {g['kx2'] + g['kx1'] * g['delta']:.4g}, {name} allowed {N_cert:.4g}",
        )
        certify(
            record,
            record.get("error_bound"),
            [premise],
            f"Lee (1991) Theorem {self.theorem} and Lemma 1 (10c): with {name} <= {N_cert:.4g} along the run, "
            f"(24) keeps ||s|| <= gamma = {record['gamma']:.4g}, so ||e|| <= K gamma / lambda from a start on "
            "the reference",
        )

    @classmethod
    def run_premises(cls, design: dict[str, Any], result: Any) -> list[tuple[str, bool, str]]:
        """What the run itself shows of the certificate's premises: the measured residual
        within the one the bound allows, the surface within its ball over the whole run, and
        a start on the reference (Lemma 1's ``K ||x(0)|| + K max||s|| / lambda`` within the
        bound, so the bound follows from Lemma 1 on this run)."""
        s = result.signals.get("s")
        gains = design.get("gains") or {}
        if s is None or not len(s) or "gamma" not in design:
            return [("the run logged its surface s", False, "no s in the run")]
        name = "N" if cls.theorem == 1 else "N_inf"
        metrics = result.metrics()
        out: list[tuple[str, bool, str]] = []
        if name in metrics:
            measured = max(metrics[name])
            allowed = float(design["N_certified"])
            out.append(
                (
                    f"the measured {name} is within the {name} the bound allows",
                    measured <= allowed,
                    f"measured {measured:.4g}, allowed {allowed:.4g}",
                )
            )
        size = float(np.linalg.norm(s, axis=1).max())
        gamma = float(design["gamma"])
        out.append(
            (
                "the surface stays in its ball, ||s|| <= gamma, over the run",
                size <= gamma,
                f"max ||s|| = {size:.4g}, gamma = {gamma:.4g}",
            )
        )
        # x(0) = (int e(0), e(0)), with int e(0) from s(0) = ed(0) + Kv e(0) + Kp int e(0) (6)
        n = s.shape[1]
        Kp, Kv = gain_matrix("Kp", gains["Kp"], n), gain_matrix("Kv", gains["Kv"], n)
        e0 = result.error[0]
        ed0 = result.reference_velocity[0] - result.v[0]  # a joint-space law: the output speed is v
        int_e0 = np.linalg.solve(Kp, s[0] - ed0 - Kv @ e0)
        K = float(design["lemma1_K"])
        start = K * float(np.linalg.norm(np.concatenate([int_e0, e0])))
        reached = start + K * size / float(design["lemma1_lambda"])
        bound = float(design.get("error_bound") or 0.0)
        out.append(
            (
                "the run starts on the reference: Lemma 1's K ||x(0)|| + K max||s|| / lambda within the bound",
                reached <= bound,
                f"K ||x(0)|| = {start:.3g}, in all {reached:.3g}, bound {bound:.3g}",
            )
        )
        return out

    def nominal_inertia(self, nominal: NominalModel, reference: ReferenceSamples) -> Any:
        """The ``J_N`` chosen by the parameters (validated against the model): a constant
        ``(n, n)``, ``(B, n, n)`` when each rollout has its own nominal model, or (designed,
        where no constant one contracts) a
        :class:`~smcpin.controllers.design.ConfigurationInertia`."""
        p, n = self.params, nominal.nv
        if p.J_N is not None:
            J = np.asarray(p.J_N, dtype=float)
            if J.shape != (n, n):
                raise ShapeError("J_N", f"({n}, {n})", J.shape)
            return J.copy()
        if p.inertia == "designed":
            J_N, record = design_inertia(nominal, reference, configuration=True)
            self.design = record
            return J_N
        if p.inertia == "mean":
            return nominal.mean_inertia_along(reference)
        return nominal.constant_inertia(diagonal=p.inertia == "diagonal")

    def switching(self, s: FloatArray, delta: Any = None) -> FloatArray:
        """``phi(s)`` of eq. (22) or (34), per column (``delta``: the law's unless given)."""
        raise NotImplementedError

    def compute(
        self, t: float, q: FloatArray, v: FloatArray, r: FloatArray, rd: FloatArray, rdd: FloatArray
    ) -> FloatArray:
        # Lee (1991) eq. (4): errors are reference minus actual
        e = r - q if self._joint_space else self._error(r, q)
        ed = rd - v
        # integral of e (trapezoidal rule at the sample period h) for the surface (6)
        if self._e_prev is not None:
            self._int_e += (0.5 * self._h) * (e + self._e_prev)
        self._e_prev = e
        if self._diagonal:
            feedback = self._Kv * ed + self._Kp * e  # K_v X2 + K_p X1 of eq. (21)
            s = ed + self._Kv * e + self._Kp * self._int_e  # eq. (6)
        else:
            feedback = matvec(self._Kv, ed) + matvec(self._Kp, e)
            s = ed + matvec(self._Kv, e) + matvec(self._Kp, self._int_e)
        phi = self.switching(s)
        # eq. (19): the acceleration estimate by Euler, from the measured speed, and the
        # disturbance estimate tau_D = tau(t - h) - J_N qdd_hat (logged)
        dv = v - self._v_prev
        J = self.J_N if self._following is None else self._following.at(self.nominal, q)  # type: ignore[arg-type]
        tau_D = self._tau_prev - matvec(J, dv * self._inv_h)
        if self._viscous is not None:  # the nominal friction's change since the last sample, viscous
            tau_D = tau_D + self._viscous * dv
        elif self._friction is not None:  # ... with Coulomb friction
            F = self._friction(v)
            tau_D = tau_D + (F - self._F_prev)
            self._F_prev = F
        # eqs. (18)-(22): tau = tau_D + J_N (qdd_r + Kv ed + Kp e + kx1 s + kx2 phi)
        tau = tau_D + matvec(J, rdd + feedback + self._kx1 * s + self._kx2 * phi)
        self._tau_D[:] = tau_D
        if t == 0.0 and self._s_prev is not None:  # the run's first sample after a settling phase
            self._before_start = (self._s_prev, self._phi_prev)
        self._s[:] = s
        self._s_prev, self._phi_prev = s, phi
        self._v_prev = v
        limit = self._limit
        self._tau_prev = tau if limit is None else np.minimum(np.maximum(tau, limit[0]), limit[1])
        return tau

    def evaluation_signals(self, result: Any, rollout: int = 0) -> dict[str, tuple[FloatArray, str]]:
        """The residual ``n`` of (24), ``ds/dt = n - kx1 s - kx2 phi(s)``, from consecutive
        samples of the logged ``s``: ``n_k = (s_k - s_{k-1}) / h + kx1 s_{k-1} + kx2 phi(s_{k-1})``
        (``n_0`` from the last settling sample, zero without settling)."""
        s = result.signals.get("s")
        if s is None:
            return {}
        n = np.zeros_like(s)
        kx1, kx2, delta = (float(np.ravel(x)[rollout % np.size(x)]) for x in (self._kx1, self._kx2, self._delta))
        if len(s) > 1:
            phi = self.switching(np.ascontiguousarray(s[:-1].T), delta).T  # the samples as columns
            n[1:] = (s[1:] - s[:-1]) * self._inv_h + kx1 * s[:-1] + kx2 * phi
        if self._before_start is not None and len(s):
            s_prev, phi_prev = (x[:, rollout] for x in self._before_start)
            n[0] = (s[0] - s_prev) * self._inv_h + kx1 * s_prev + kx2 * phi_prev
        return {"n": (n, "rad/s^2")}

    @classmethod
    def check_design(cls, design: dict[str, Any], metrics: dict[str, list[float]]) -> bool | None:
        """Condition (28) or (39) with the measured ``N`` / ``N_inf`` of the run and the gains
        the design chose (None where the gains were given, not designed)."""
        gains = design.get("gains")
        name = "N" if cls.theorem == 1 else "N_inf"
        if not gains or name not in metrics:
            return None
        measured = max(metrics[name])
        verdict = check_switching_gain(gains["kx1"], gains["kx2"], gains["delta"], **{name: measured})
        return bool(verdict["thm1" if cls.theorem == 1 else "thm2"]["satisfied"])

    metric_units: ClassVar[dict[str, str]] = {"N": "signal:n", "N_inf": "signal:n"}

    @classmethod
    def derived_metrics(cls, signals: dict[str, FloatArray]) -> dict[str, list[float]]:
        """``N = max ||n||`` (26) and ``N_inf = max ||n||_inf`` (37) from the residual."""
        n = signals.get("n")
        if n is None or len(n) == 0:
            return {}
        return {"N": [float(np.linalg.norm(n, axis=1).max())], "N_inf": [float(np.abs(n).max())]}


class LeeSMCTheorem1(LeeSMC):
    """Lee (1991) Theorem 1: ``tau_x = J_N (kx1 s + kx2 s / (||s|| + delta))``, eq. (22)."""

    name = "smc-thm1"
    description = "Lee (1991) SMC + time-delay disturbance observer, Theorem 1 (norm switching)"
    theorem = 1

    def switching(self, s: FloatArray, delta: Any = None) -> FloatArray:
        return s / (norm(s) + (self._delta if delta is None else delta))  # type: ignore[no-any-return]  # ||s|| per column


class LeeSMCTheorem2(LeeSMC):
    """Lee (1991) Theorem 2: ``phi_i = s_i / (|s_i| + delta)``, eqs. (34)-(35)."""

    name = "smc-thm2"
    description = "Lee (1991) SMC + time-delay disturbance observer, Theorem 2 (element-wise switching)"
    theorem = 2

    def switching(self, s: FloatArray, delta: Any = None) -> FloatArray:
        return s / (np.abs(s) + (self._delta if delta is None else delta))  # type: ignore[no-any-return]


# -- design ------------------------------------------------------------------------------
#: the switching term's slope at s = 0, ``kx1 + kx2 / delta``, times the period: the
#: paper's (50 + 10 / 0.05) 1/s at 1 ms; the sampled loop ``ds/dt = -(kx1 + kx2/delta) s``
#: then moves s by a quarter of itself per sample
SWITCH_GAIN_X_DT = 0.25
#: ``(kx2 / delta) / kx1``: the paper's 200 / 50
SLOPE_RATIO = 4.0
#: how far the designed kx2 exceeds what conditions (28) / (39) need for the estimated N
N_MARGIN = 2.0
#: Lemma 1's decay rate lambda as a fraction of the sliding surface's slowest pole (the
#: paper's 10 for its double pole at -20)
LEMMA_LAMBDA = 0.5
#: the residual a certificate's bound allows, as a multiple of the design's estimate of N
#: (ours): the ball gamma and the error bound are computed at this N, which the designed
#: gains dominate (they meet (28) / (39) up to ``N_MARGIN`` times the estimate), and the run
#: checks its measured N and its surface against it
CERTIFIED_N = 1.5


def estimate_residual(
    nominal: NominalModel, model: Any, data: Any, J_N: Any, states: Any, dt: float
) -> tuple[float, float]:
    """An a-priori estimate of the residual ``n`` of (24)-(25), whose maxima ``N`` (26) and
    ``N_inf`` (37) conditions (28) and (39) need, along the reference's ``states``
    (:func:`~smcpin.controllers.design.reference_states`) and over the declared set of true
    arms about one nominal ``model`` with its constant ``J_N``.

    ``n`` is the acceleration the law asks for minus the one the plant gives,
    ``n = u - qdd`` (``u = qdd_r + Kv ed + Kp e + kx1 s + kx2 phi``). The estimate (19) carries
    the last sample's torque, so with the true ``M`` and ``D`` changing by ``dD`` and the
    asked acceleration by ``du`` over one sample, ``n_k = (I - M^-1 J_N)(n_{k-1} + du) +
    M^-1 (dD + dM qdd)``: while the motion changes smoothly its value is the fixed point
    ``n = (J_N^-1 M - I) du + J_N^-1 (dD + dM qdd)``, with ``du = h dddq_r`` (the reference's
    jerk, at small error), ``dD = h dD/dt`` and ``dM = h dM/dt`` along the reference (``J_N``
    is the present sample's in both the estimate and the command, so a configuration-dependent
    one adds no term of its own); where the reference's
    acceleration steps (at the start from rest, or where a reference joins pieces) a single
    step ``du`` gives ``n = (I - M^-1 J_N) du`` (the largest step near each state). Evaluated at the reference's
    states on each corner of the declared set (:func:`~smcpin.controllers.design.true_arms`).
    It neglects the feedback's own change, a cold start (run with a settling phase) and
    friction beyond the nominal model's (the declared bounds say nothing of it), which the
    design's margin ``N_MARGIN`` covers only in part; the measured ``N`` of a run
    (``result.metrics()``, checked by ``smcpin matrix``) is the check.

    Returns ``(N, N_inf)``.
    """
    import pinocchio as pin

    from smcpin.columns import symmetric
    from smcpin.controllers.design import ConfigurationInertia, true_arms

    if isinstance(J_N, ConfigurationInertia):  # J(q) = c M_hat(q) at each state, and its change
        Js = J_N.matrices(model, states.q)
    else:
        Js = np.array([J_N] * len(states.q))
    J_invs = np.linalg.inv(Js)
    eye = np.eye(nominal.nv)
    N2 = Ninf = 0.0
    du = states.jerk * dt
    for true_model, k in true_arms(nominal, model):
        d = true_model.createData()
        D = np.array(
            [k * pin.rnea(true_model, d, q, v, np.zeros(nominal.nv)) for q, v in zip(states.q, states.v, strict=True)]
        )
        Ms = np.array([k * symmetric(pin.crba(true_model, d, q)) for q in states.q])
        dD = np.gradient(D, states.time, axis=0) * dt if len(D) > 1 else np.zeros_like(D)
        dM = np.gradient(Ms, states.time, axis=0) * dt if len(Ms) > 1 else np.zeros_like(Ms)
        for j in range(len(states.q)):
            M, J_inv = Ms[j], J_invs[j]
            smooth = (J_inv @ M - eye) @ du[j] + J_inv @ (dD[j] + dM[j] @ states.a[j])
            step = states.step[j] - np.linalg.solve(M, Js[j] @ states.step[j])
            for n in (smooth, step):
                N2, Ninf = max(N2, float(np.linalg.norm(n))), max(Ninf, float(np.abs(n).max()))
    return N2, Ninf


def ultimate_bound(kx1: float, kx2: float, delta: float, N: float) -> float:
    """The ball ``||s|| <= gamma`` that (24) drives s into and keeps it in when ``||n|| <= N``:
    the root of ``kx1 gamma + kx2 gamma / (gamma + delta) = N`` (infinite where no gain
    outweighs N: ``kx1 = 0`` and ``kx2 <= N``). For Theorem 2 apply it per element with ``N_inf``."""
    if N <= 0:
        return 0.0
    if kx1 <= 0:
        return N * delta / (kx2 - N) if kx2 > N else math.inf
    b = kx1 * delta + kx2 - N
    return (-b + math.sqrt(b * b + 4.0 * kx1 * N * delta)) / (2.0 * kx1)


def design_gains(
    nominal: NominalModel,
    reference: ReferenceSamples,
    dt: float,
    J_N: Any,
    theorem: int,
    given: LeeSMCParams,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Lee (1991)'s gains for this arm, reference, period and the declared bounds, where the
    parameters leave them open (None); what is given is kept.

    - ``Kp = p^2``, ``Kv = 2 p``: the sliding surface's double pole (7) at
      ``p = POLE_X_DT / h`` (:func:`~smcpin.controllers.design.designed_pole`, the paper's -20 at its 1 ms);
    - ``kx1`` and ``kx2 / delta = SLOPE_RATIO kx1`` so that the switching term's slope at
      ``s = 0`` is ``SWITCH_GAIN_X_DT / h`` (the paper's shape and size at 1 ms);
    - ``kx2`` from condition (28) ``kx2 > N - kx1 delta`` (Theorem 1) or (39)
      ``kx2 >= N_inf - delta kx1`` (Theorem 2), ``N_MARGIN`` times over, for the estimate of
      :func:`estimate_residual`;
    - the bound: (24) keeps ``||s|| <= gamma`` (:func:`ultimate_bound`; for Theorem 2 each
      ``|s_i|``, so ``||s|| <= sqrt(n) gamma``), and Lemma 1 (:func:`lemma1`, lambda =
      ``LEMMA_LAMBDA`` times the surface's slowest pole) turns it into
      ``||e|| <= eps1 = gamma K / lambda`` (10c): recorded as ``error_bound`` [rad] beside
      the estimated N, for ``smcpin matrix`` to compare with the measured error.

    Each nominal model gets its own design (a batch's rollouts with their own nominal
    models get their own kx2 and delta, as each would alone). Returns the gains (kx2 and
    delta as ``(1, B)`` rows where the rollouts' designs differ) and one record per rollout.
    """
    from smcpin.controllers.design import gain_range, per_model_inertia, reference_states

    n, h = nominal.nv, float(dt)
    p = designed_pole(h)
    Kp = p * p if given.Kp is None else given.Kp
    Kv = 2.0 * p if given.Kv is None else given.Kv
    kx1 = (SWITCH_GAIN_X_DT / h) / (1.0 + SLOPE_RATIO) if given.kx1 is None else float(given.kx1)
    # scalar gains (K I) give the 2 x 2 system's K and norms on every joint: Lemma 1 on it
    m = 1 if np.ndim(Kp) == 0 and np.ndim(Kv) == 0 else n
    lemma = lemma1(Kp, Kv, LEMMA_LAMBDA * slowest_pole(Kp, Kv, m), m)
    condition = "kx2 > N - kx1 delta (28)" if theorem == 1 else "kx2 >= N_inf - delta kx1 (39)"
    states = reference_states(nominal, reference)
    J_list = iter(per_model_inertia(J_N, nominal))

    # a designed J_N's record has its contraction (design_inertia); a chosen one's is taken here
    chosen = given.J_N is not None or given.inertia != "designed"

    def one(model: Any, data: Any) -> tuple[float, float, dict[str, Any]]:
        J = next(J_list)
        N, N_inf = estimate_residual(nominal, model, data, J, states, h)
        need = N if theorem == 1 else N_inf
        if given.kx2 is not None:
            kx2 = float(given.kx2)
        elif given.delta is not None:
            kx2 = max(N_MARGIN * need - kx1 * given.delta, 0.0)
        elif kx1 > 0:  # kx2 (1 + 1 / SLOPE_RATIO) = N_MARGIN need, delta = kx2 / (SLOPE_RATIO kx1)
            kx2 = N_MARGIN * need * SLOPE_RATIO / (1.0 + SLOPE_RATIO)
        else:
            kx2 = N_MARGIN * need
        if given.delta is not None:
            delta = float(given.delta)
        elif kx1 > 0 and kx2 > 0:
            delta = kx2 / (SLOPE_RATIO * kx1)
        elif kx2 > 0:  # no kx1: kx2 / delta takes the whole slope
            delta = kx2 * h / SWITCH_GAIN_X_DT
        else:  # no switching term: delta plays no part
            delta = float(PAPER_GAINS["delta"])
        delta = max(delta, 1e-12)
        # the certificate's ball: (24) with ||n|| (or each |n_i|) up to CERTIFIED_N x the estimate
        N_cert = CERTIFIED_N * need
        element = ultimate_bound(kx1, kx2, delta, N_cert)
        gamma = element * (math.sqrt(n) if theorem == 2 else 1.0)
        record = {
            "N_estimate": N,
            "N_inf_estimate": N_inf,
            "N_certified": N_cert,
            "samples": len(states.q),
            "joint_reference": states.joint,
            "pole": p,
            "condition": condition,
            "condition_bound": need - kx1 * delta,
            "gamma": gamma,
            "gamma_element": element,
            "lemma1_K": lemma.K,
            "lemma1_lambda": lemma.lam,
            "error_bound": lemma.eps1(gamma),
            "gains": {
                "Kp": np.asarray(Kp).tolist(),
                "Kv": np.asarray(Kv).tolist(),
                "kx1": kx1,
                "kx2": kx2,
                "delta": delta,
            },
        }
        if chosen:
            lo, hi = gain_range(nominal, model, data, J, states.q)
            record["contraction"] = max(1.0 - lo, hi - 1.0)
        return kx2, delta, record

    per_rollout = nominal.per_model(one)
    kx2s = np.array([v[0] for v in per_rollout])
    deltas = np.array([v[1] for v in per_rollout])
    same = bool(np.all(kx2s == kx2s[0]) and np.all(deltas == deltas[0]))
    gains = {
        "Kp": Kp,
        "Kv": Kv,
        "kx1": kx1,
        "kx2": float(kx2s[0]) if same else kx2s.reshape(1, -1),
        "delta": float(deltas[0]) if same else deltas.reshape(1, -1),
    }
    return gains, [v[2] for v in per_rollout]


def _row(x: Any) -> Any:
    """A gain that is one float for every rollout, or a (1, B) row of them."""
    arr = np.asarray(x, dtype=float)
    return float(arr) if arr.ndim == 0 or arr.size == 1 else arr.reshape(1, -1)


def _surface_matrix(Kp: FloatArray, Kv: FloatArray) -> FloatArray:
    """``A = [[0, I], [-Kp, -Kv]]`` of the sliding dynamics (7), for ``x = (int e, e)``."""
    n = len(Kp)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Kp, -Kv]])


def slowest_pole(Kp: Any, Kv: Any, n: int) -> float:
    """The slowest decay rate [1/s] of the sliding dynamics (7) with gains Kp, Kv."""
    A = _surface_matrix(gain_matrix("Kp", Kp, n), gain_matrix("Kv", Kv, n))
    return float(-np.max(np.linalg.eigvals(A).real))


@dataclass(frozen=True)
class Lemma1:
    """Lemma 1 of Lee (1991) for a sliding surface with gains Kp, Kv and decay rate lambda.

    Attributes:
        K: ``sup_t ||exp(A t)|| exp(lambda t)`` of eq. (9) (induced 2-norm), with
            ``A = [[0, I], [-Kp, -Kv]]``.
        lam: the decay rate lambda [1/s] (below the slowest pole of A).
        eps1_per_gamma: ``K / lambda``: ``||e|| <= eps1 = gamma K / lambda`` (10a), (10c).
        eps2_per_gamma: ``1 + ||[Kp Kv]|| K / lambda``: ``||ed|| <= eps2`` (10b), (10c).
        t_sup: the time at which the supremum is reached [s].
    """

    K: float
    lam: float
    eps1_per_gamma: float
    eps2_per_gamma: float
    t_sup: float

    def eps1(self, gamma: float) -> float:
        """The bound on ``||e||`` [rad] that ``||s|| <= gamma`` guarantees, (10a)."""
        return gamma * self.eps1_per_gamma

    def eps2(self, gamma: float) -> float:
        """The bound on ``||ed||`` [rad/s] that ``||s|| <= gamma`` guarantees, (10b)."""
        return gamma * self.eps2_per_gamma

    def gamma_for(self, error_bound: float) -> float:
        """The bound gamma on ``||s||`` that guarantees ``||e|| <= error_bound``."""
        return float(error_bound) / self.eps1_per_gamma


def lemma1(Kp: Any = 400.0, Kv: Any = 40.0, lam: float = 10.0, n: int = 1) -> Lemma1:
    """Evaluate Lemma 1: the constant K of eq. (9) and the bounds of eq. (10c).

    The paper (Kp = 400, Kv = 40, lambda = 10): K = 14.7, eps1 = 1.47 gamma,
    eps2 = 592 gamma.

    Raises:
        InputError: lambda is not below the slowest pole of ``A`` (K would be infinite).
    """
    from scipy.linalg import expm
    from scipy.optimize import minimize_scalar

    Kp_m, Kv_m = gain_matrix("Kp", Kp, n), gain_matrix("Kv", Kv, n)
    lam = positive_gain("lambda", lam)
    A = _surface_matrix(Kp_m, Kv_m)
    slowest = float(-np.max(np.linalg.eigvals(A).real))
    if not lam < slowest:
        raise InputError(
            f"lambda = {lam:g} must be below the slowest pole rate {slowest:g} 1/s of the sliding dynamics"
        )

    def weighted(t: float) -> float:
        return float(np.linalg.norm(expm(A * t), 2) * math.exp(lam * t))

    # the weighted norm rises from 1 and decays like exp(-(slowest - lam) t): scan, then refine
    horizon = 12.0 / (slowest - lam)
    grid = np.linspace(0.0, horizon, 600)
    values = np.array([weighted(t) for t in grid])
    i = int(values.argmax())
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    best = minimize_scalar(lambda t: -weighted(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    t_sup, K = (float(best.x), -float(best.fun)) if -best.fun >= values[i] else (float(grid[i]), float(values[i]))
    norm_gains = float(np.linalg.norm(np.hstack([Kp_m, Kv_m]), 2))
    return Lemma1(K=K, lam=lam, eps1_per_gamma=K / lam, eps2_per_gamma=1.0 + norm_gains * K / lam, t_sup=t_sup)


def check_switching_gain(
    kx1: float, kx2: float, delta: float, N: float | None = None, N_inf: float | None = None
) -> dict[str, Any]:
    """Conditions of Theorem 1 (28) ``kx2 > N - kx1 delta`` and Theorem 2 (39)
    ``kx2 >= N_inf - delta kx1``, given a measured ``N`` / ``N_inf``.

    Returns ``{"thm1": {...}, "thm2": {...}}`` with the bound, the margin and whether it holds.
    """
    out: dict[str, Any] = {}
    if N is not None:
        bound = float(N) - kx1 * delta
        out["thm1"] = {
            "condition": "kx2 > N - kx1 delta (28)",
            "bound": bound,
            "margin": kx2 - bound,
            "satisfied": bool(kx2 > bound),
        }
    if N_inf is not None:
        bound = float(N_inf) - delta * kx1
        out["thm2"] = {
            "condition": "kx2 >= N_inf - delta kx1 (39)",
            "bound": bound,
            "margin": kx2 - bound,
            "satisfied": bool(kx2 >= bound),
        }
    return out
