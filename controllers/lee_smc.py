"""Lee (1991): sliding mode control with a time-delay disturbance observer.

The controller knows only a constant nominal inertia ``J_N``. Everything else (Coriolis,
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
from smcpin.errors import GainError, InputError, ShapeError
from smcpin.nominal import NominalModel
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]

INERTIA_CHOICES = ("designed", "start", "diagonal", "mean")
#: reference configurations the J_N design looks at (evenly spaced over the run)
DESIGN_SAMPLES = 51
#: the largest eigenvalue of M^-1 J_N the J_N design allows: above 1 the estimate's error
#: alternates sign each sample, by at most half its size at 1.5 (see design_inertia)
EIGENVALUE_CAP = 1.5
#: a designed J_N whose worst contraction exceeds this warns (DesignWarning): the
#: disturbance estimate then takes tens of samples to settle after a change
SLOW_CONTRACTION = 0.95


@dataclass(frozen=True)
class LeeSMCParams(ControllerParams):
    """Gains of Lee's sliding mode controllers; the defaults are the paper's (section 5).

    ``J_N`` is the constant nominal inertia: with ``inertia="designed"`` (default) the rule
    of :func:`design_inertia` (the nominal M at the start or averaged along the reference,
    scaled so that the time-delay estimate of eq. (19) contracts over the reference and the
    declared bounds); ``"start"`` the nominal M at the start configuration (the paper's
    choice), ``"diagonal"`` its diagonal, ``"mean"`` M averaged along the reference; or an
    explicit ``J_N`` matrix (n x n, positive definite).
    """

    Kp: Any = 400.0  # [1/s^2] sliding surface (6): integral-of-error gain
    Kv: Any = 40.0  # [1/s]   sliding surface (6): error gain (double pole at -20 rad/s)
    kx1: float = 50.0  # [1/s] linear feedback of s, eq. (22)
    kx2: float = 10.0  # [rad/s^2] gain of the continuous switching term, eq. (22) / (34)
    delta: float = 0.05  # [rad/s] boundary of the switching function, eq. (22) / (35)
    inertia: str = "designed"  # how J_N is chosen: "designed", "start", "diagonal" or "mean"
    J_N: Any = None  # [kg m^2] explicit constant nominal inertia (overrides `inertia`)

    def __post_init__(self) -> None:
        check_gain("Kp", self.Kp)
        check_gain("Kv", self.Kv)
        object.__setattr__(self, "kx1", nonnegative_gain("kx1", self.kx1))
        object.__setattr__(self, "kx2", nonnegative_gain("kx2", self.kx2))
        object.__setattr__(self, "delta", positive_gain("delta", self.delta))
        if self.inertia not in INERTIA_CHOICES:
            raise GainError(f"inertia must be one of {', '.join(INERTIA_CHOICES)}, got {self.inertia!r}")
        if self.J_N is not None:
            J = np.asarray(self.J_N, dtype=float)
            if J.ndim != 2 or J.shape[0] != J.shape[1]:
                raise GainError(f"J_N must be a square matrix, got shape {J.shape}")
            gain_matrix("J_N", J, J.shape[0])

    def to_dict(self) -> dict[str, Any]:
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

    def setup(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        n = nominal.nv
        p = self.params
        Kp, Kv = gain_matrix("Kp", p.Kp, n), gain_matrix("Kv", p.Kv, n)
        self._diagonal = not (
            np.count_nonzero(Kp - np.diag(np.diag(Kp))) or np.count_nonzero(Kv - np.diag(np.diag(Kv)))
        )
        # diagonal gains as (n, 1) columns that broadcast over the rollouts, else matrices
        self._Kp, self._Kv = (
            (np.diag(Kp).reshape(n, 1).copy(), np.diag(Kv).reshape(n, 1).copy()) if self._diagonal else (Kp, Kv)
        )
        #: the constant nominal inertia: (n, n), or (B, n, n) with one nominal model per rollout
        self.J_N = self.nominal_inertia(nominal, reference)
        self._kx1, self._kx2, self._delta = p.kx1, p.kx2, p.delta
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
        self._s = self.add_signal("s", n, "rad/s")
        self._tau_D = self.add_signal("tau_D", n, "N m")
        # the residual n of (24) is recovered after the run from the logged s (see
        # evaluation_signals); what it needs from before t = 0 (a settling phase) is kept here
        self._before_start: tuple[FloatArray, FloatArray] | None = None

    def nominal_inertia(self, nominal: NominalModel, reference: ReferenceSamples) -> FloatArray:
        """The constant ``J_N`` chosen by the parameters (validated against the model):
        ``(n, n)``, or ``(B, n, n)`` when each rollout has its own nominal model."""
        p, n = self.params, nominal.nv
        if p.J_N is not None:
            J = np.asarray(p.J_N, dtype=float)
            if J.shape != (n, n):
                raise ShapeError("J_N", f"({n}, {n})", J.shape)
            return J.copy()
        if p.inertia == "designed":
            J_N, self.design = design_inertia(nominal, reference)
            return J_N
        if p.inertia == "mean":
            return nominal.mean_inertia_along(reference)
        return nominal.constant_inertia(diagonal=p.inertia == "diagonal")

    def switching(self, s: FloatArray) -> FloatArray:
        """``phi(s)`` of eq. (22) or (34), per column."""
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
        J_qdd = matvec(self.J_N, (v - self._v_prev) * self._inv_h)
        tau_D = self._tau_prev - J_qdd
        # eqs. (18)-(22): tau = tau_D + J_N (qdd_r + Kv ed + Kp e + kx1 s + kx2 phi)
        tau = tau_D + matvec(self.J_N, rdd + feedback + self._kx1 * s + self._kx2 * phi)
        self._tau_D[:] = tau_D
        if t == 0.0 and self._s_prev is not None:  # the run's first sample after a settling phase
            self._before_start = (self._s_prev, self._phi_prev)
        self._s[:] = s
        self._s_prev, self._phi_prev = s, phi
        self._v_prev = v
        self._tau_prev = tau
        return tau

    def evaluation_signals(self, result: Any, rollout: int = 0) -> dict[str, tuple[FloatArray, str]]:
        """The residual ``n`` of (24), ``ds/dt = n - kx1 s - kx2 phi(s)``, from consecutive
        samples of the logged ``s``: ``n_k = (s_k - s_{k-1}) / h + kx1 s_{k-1} + kx2 phi(s_{k-1})``
        (``n_0`` from the last settling sample, zero without settling)."""
        s = result.signals.get("s")
        if s is None:
            return {}
        n = np.zeros_like(s)
        if len(s) > 1:
            phi = self.switching(np.ascontiguousarray(s[:-1].T)).T  # the samples as columns
            n[1:] = (s[1:] - s[:-1]) * self._inv_h + self._kx1 * s[:-1] + self._kx2 * phi
        if self._before_start is not None and len(s):
            s_prev, phi_prev = (x[:, rollout] for x in self._before_start)
            n[0] = (s[0] - s_prev) * self._inv_h + self._kx1 * s_prev + self._kx2 * phi_prev
        return {"n": (n, "rad/s^2")}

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

    def switching(self, s: FloatArray) -> FloatArray:
        return s / (norm(s) + self._delta)  # type: ignore[no-any-return]  # ||s|| per column


class LeeSMCTheorem2(LeeSMC):
    """Lee (1991) Theorem 2: ``phi_i = s_i / (|s_i| + delta)``, eqs. (34)-(35)."""

    name = "smc-thm2"
    description = "Lee (1991) SMC + time-delay disturbance observer, Theorem 2 (element-wise switching)"
    theorem = 2

    def switching(self, s: FloatArray) -> FloatArray:
        return s / (np.abs(s) + self._delta)  # type: ignore[no-any-return]


# -- design helpers -------------------------------------------------------------------------
def design_inertia(nominal: NominalModel, reference: ReferenceSamples) -> tuple[FloatArray, dict[str, Any]]:
    """Lee (1991) eq. (19)'s constant ``J_N``, designed for the arm, its reference and the
    declared bounds (``nominal.bounds``).

    The time-delay estimate ``tau_D(t) = tau(t - h) - J_N qdd_hat(t)`` is exact but for the
    change over one sample; at a frozen configuration its error is multiplied each sample by
    ``I - M(q)^-1 J_N`` (the estimate of ``qdd`` enters through ``J_N``, the plant answers
    through ``M``), so it converges where that map's spectral radius, the contraction, is
    below 1: where every eigenvalue ``lambda`` of ``M^-1 J_N`` (those of the pencil
    ``(J_N, M)``, real and positive) lies in ``(0, 2)``; below 1 the error decays without
    changing sign (``J_N`` smaller than the inertia, the usual rule of time-delay control),
    above it it alternates sign each sample. For a candidate ``J`` (the nominal M at the
    start configuration, or averaged along the reference) the eigenvalues of ``(J, M)``
    over the reference's configurations and the declared set of true arms lie in
    ``[lo, hi]``: a payload up to the bound at its frame makes M larger (``lo`` from that
    model), the mass and length error bounds scale M by :meth:`Bounds.inertia_range`. Then
    ``J_N = c J`` with ``c = min(2 / (lo + hi), EIGENVALUE_CAP / hi)``: the eigenvalues
    centred on 1 where their spread allows, else capped at 1.5, with the worst contraction
    ``rho = max(1 - c lo, c hi - 1)`` (< 1 for any positive definite ``J``); the candidate
    with the smaller ``rho`` is kept, and a ``rho`` above ``SLOW_CONTRACTION`` warns. The
    cap is measured: with eigenvalues up to 2 (``c = 2 / (lo + hi)`` alone) the command
    chattered on the UR10 and four arms of ``smcpin matrix`` failed; capped at 1 (the
    monotone rule) Kinova's estimate converged too slowly (contraction 0.95, 1.2e-2 rad of
    error); at 1.5 both pass. The bounds are exact for mass errors and payloads (each
    link's inertia scales, so the true M lies between the scaled nominal ones); the length
    errors' shift of the centres of mass makes their part an approximation.

    Returns ``J_N`` (``(n, n)``, or ``(B, n, n)`` with a nominal model per rollout) and the
    design's record: the candidate, the scale, the contraction and ``[lo, hi] * c``.
    """
    import warnings

    import pinocchio as pin
    from scipy.linalg import eigh

    from smcpin.bounds import Bounds
    from smcpin.columns import symmetric
    from smcpin.errors import DesignWarning

    bounds = nominal.bounds or Bounds()
    shrink, grow = bounds.inertia_range()  # the least and the most a true inertia may be, over the nominal
    position = reference.position
    if position.ndim == 2 and position.shape[1] == nominal.nv and len(position):
        index = np.unique(np.linspace(0, len(position) - 1, min(DESIGN_SAMPLES, len(position))).round().astype(int))
        configurations = [nominal.configuration(position[k]) for k in index]
    else:  # an output not in joint coordinates: the start configuration alone
        configurations = [nominal.q_start]

    def design(model: Any, data: Any) -> tuple[FloatArray, dict[str, Any]]:
        Ms = [symmetric(pin.crba(model, data, q)) for q in configurations]
        heavy = Ms
        if bounds.payload > 0:
            loaded = nominal.with_payload(model, bounds.payload, bounds.frame)
            loaded_data = loaded.createData()
            heavy = [symmetric(pin.crba(loaded, loaded_data, q)) for q in configurations]
        start = symmetric(pin.crba(model, data, nominal.q_start))
        best: tuple[float, str, float, float, float, FloatArray] | None = None
        for base, J in (("start", start), ("mean", np.mean(Ms, axis=0))):
            # lambda(J, M_true) = lambda(J, M_nominal) / (M_true / M_nominal)
            hi = max(float(eigh(J, M, eigvals_only=True)[-1]) for M in Ms) / shrink
            lo = min(float(eigh(J, M, eigvals_only=True)[0]) for M in heavy) / grow
            c = min(2.0 / (lo + hi), EIGENVALUE_CAP / hi)
            rho = max(1.0 - c * lo, c * hi - 1.0)
            if best is None or rho < best[0]:
                best = (rho, base, c, lo, hi, J)
        assert best is not None
        rho, base, c, lo, hi, J = best
        record = {
            "J_N": f"{c:.4g} x the nominal M {'at the start' if base == 'start' else 'averaged along the reference'}",
            "base": base,
            "scale": c,
            "contraction": rho,
            "eigenvalues": [lo * c, hi * c],
            "configurations": len(configurations),
            "condition": f"eigenvalues of M^-1 J_N in (0, {EIGENVALUE_CAP:g}] along the reference, within the bounds",
        }
        return c * J, record

    per_rollout = nominal.per_model(design)
    worst = max(rec["contraction"] for _, rec in per_rollout)
    if worst > SLOW_CONTRACTION:
        warnings.warn(
            f"Lee's J_N design: the time-delay estimate's worst contraction is {worst:.3f} over the reference and "
            f"the declared bounds (it must stay below 1, and converges slowly above {SLOW_CONTRACTION}): the "
            "inertia varies too much along this motion for one constant J_N",
            DesignWarning,
            stacklevel=2,
        )
    if nominal.shared:
        return per_rollout[0][0], per_rollout[0][1]
    return np.array([J for J, _ in per_rollout]), {"rollouts": [rec for _, rec in per_rollout]}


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
        return gamma * self.eps1_per_gamma

    def eps2(self, gamma: float) -> float:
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
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Kp_m, -Kv_m]])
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
