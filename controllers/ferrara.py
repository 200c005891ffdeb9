"""Ferrara & Magnani (2007): compensated inverse dynamics with first and second order
sliding modes, for joint or task-space outputs.

The laws see a constant nominal inertia ``B0`` (no on-line inertia), an output map
``Z = Gamma(q)`` evaluated on the nominal model (``L1`` and ``L2 qd``), the measured
``q, qd`` and their own state:

.. math::
    G &= L_1 B_0^{-1}, \\qquad u = G^+ (\\nu_1 + \\nu_2), \\quad G^+ = G^T (G G^T)^{-1}   && (8), (9) \\\\
    \\nu_1 &= \\ddot Z_r - K_v \\dot e - K_p e - K_i \\textstyle\\int e\\,dt,\\quad e = Z - Z_r    && (10)

so that ``edd + Kv ed + Kp e + Ki int(e) = nu2 + disturbance`` (12). With the state
``x = [int(e); e; ed]`` (14) and the manifold ``S = T x`` (15), ``nu2`` is:

- ``fosmc`` (16): ``-L1 B0^-1 M - L2 qd - rho T3^-1 (T A x) sign(S^T T A x) - T3^-1 Gamma_s S``;
- ``fosmc-smooth`` (23): the same with ``sign(y)`` replaced by ``y / (|y| + alpha e^(-beta t))``;
- ``sosmc`` (18)-(21): the sub-optimal second order algorithm of Bartolini, Ferrara and
  Usai on ``y1 = S``: ``d(nu2)/dt = eta``, ``eta_i = -alpha_i V_M sign(y1_i - y1M_i / 2)``,
  so that ``nu2`` (the integral of ``eta``) and the command are continuous.

``inverse-dynamics`` is the classical law of eqs. (3)-(5) on the nominal model, the
paper's Fig. 2 baseline. With fewer outputs than joints (r < n) a damping and posture
term acts in the null space of ``G`` (``null_damping``, ``null_stiffness``; 0 disables).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smcpin._validate import check_gain, gain_matrix, nonnegative_gain, positive_gain, vector
from smcpin.columns import dot, matvec
from smcpin.controllers.base import Controller, ControllerParams
from smcpin.errors import GainError, InputError, ShapeError
from smcpin.nominal import NominalModel
from smcpin.outputs import Output, parse_output
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]

#: the paper's gains for its two outputs; other output counts take the first entry per channel
PAPER_GAINS = {"Kv": (7.0, 10.0), "Kp": (35.0, 70.0), "Ki": (20.0, 45.0), "Gamma_s": (5.0, 10.0)}
#: the paper's known part M of eq. (13) for its two-joint arm [N m] (``reproduce
#: ferrara2007`` passes it; on any other arm these constants mean nothing)
PAPER_M = (100.0, 100.0)


def _paper_gain(name: str, value: Any, r: int) -> FloatArray:
    """The diagonal of a gain for r outputs as an (r, 1) column: the given value (scalar or
    per channel), or the paper's (its first entry for every channel when r != 2)."""
    if value is None:
        paper = PAPER_GAINS[name]
        value = paper if r == 2 else paper[0]
    if np.ndim(value) > 1:
        raise GainError(f"gain {name} must be a scalar or one value per output (diagonal), got shape {np.shape(value)}")
    return np.diag(gain_matrix(name, value, r)).reshape(r, 1).copy()


def _transpose(A: FloatArray) -> FloatArray:
    """The transpose of a matrix or of each matrix of a stack."""
    return np.swapaxes(A, -1, -2)


@dataclass(frozen=True)
class FerraraParams(ControllerParams):
    """Parameters shared by Ferrara & Magnani's laws (gains: None = the paper's, section 5).

    ``B0`` is the constant nominal inertia: given, or the nominal M at ``B0_configuration``
    (default the robot's start configuration; the paper's B0 is M at theta2 = pi/2).
    ``output`` is ``"joints"``, ``"frame:NAME[:AXES]"`` or an :class:`~smcpin.outputs.Output`.
    """

    Kp: Any = None  # [1/s^2] PID on the output error, eq. (10); paper diag(35, 70)
    Kv: Any = None  # [1/s]   paper diag(7, 10)
    Ki: Any = None  # [1/s^3] paper diag(20, 45)
    B0: Any = None  # [kg m^2] constant nominal inertia (n x n)
    B0_configuration: Any = None  # q at which B0 = nominal M(q)
    output: Any = "joints"
    null_damping: float = 10.0  # [1/s]   null-space damping of G when r < n
    null_stiffness: float = 25.0  # [1/s^2] null-space pull to the start posture when r < n

    def __post_init__(self) -> None:
        for name in ("Kp", "Kv", "Ki"):
            if getattr(self, name) is not None:
                check_gain(name, getattr(self, name))
        if self.B0 is not None:
            B0 = np.asarray(self.B0, dtype=float)
            if B0.ndim != 2 or B0.shape[0] != B0.shape[1]:
                raise GainError(f"B0 must be a square matrix, got shape {B0.shape}")
            gain_matrix("B0", B0, B0.shape[0])
        if isinstance(self.output, str):
            object.__setattr__(self, "output", parse_output(self.output))
        elif not isinstance(self.output, Output):
            raise InputError(f"output must be 'joints', 'frame:NAME' or an Output, got {self.output!r}")
        object.__setattr__(self, "null_damping", nonnegative_gain("null_damping", self.null_damping))
        object.__setattr__(self, "null_stiffness", nonnegative_gain("null_stiffness", self.null_stiffness))

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out["output"] = self.output.to_dict()
        return out


class CompensatedInverseDynamics(Controller):
    """Base of Ferrara & Magnani's laws: ``u = G^+ (nu1 + nu2)``; subclasses give ``nu2``."""

    Params: ClassVar[type[ControllerParams]] = FerraraParams
    params: FerraraParams

    @property
    def output(self) -> Output:
        return self.params.output  # type: ignore[no-any-return]

    def setup(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        p = self.params
        n = nominal.nv
        r = self.output.dim(nominal.model)
        if r > n:
            raise InputError(f"{r} outputs for {n} joints: compensated inverse dynamics needs r <= n")
        self.r, self.n = r, n
        self._Kv, self._Kp, self._Ki = (_paper_gain(k, getattr(p, k), r) for k in ("Kv", "Kp", "Ki"))
        if p.B0 is not None:
            B0 = np.asarray(p.B0, dtype=float)
            if B0.shape != (n, n):
                raise ShapeError("B0", f"({n}, {n})", B0.shape)
        else:
            q_B0 = (
                nominal.q_start
                if p.B0_configuration is None
                else vector("B0_configuration", p.B0_configuration, nominal.nq, broadcast=False)
            )
            B0 = nominal.constant_inertia(q_B0)
        #: the constant nominal inertia: (n, n), or (B, n, n) with one nominal model per rollout
        self.B0 = B0
        self._B0_inv = np.linalg.inv(B0)
        self._data = nominal.model.createData()
        self._constant_map = self.output.kind in ("joints", "linear")  # L1 constant: G^+ once
        self._q_posture = np.array(q0, dtype=float)
        self._int_e = np.zeros((r, self.size))
        self._e_prev: FloatArray | None = None
        self._known: FloatArray | None = None  # the known part M a law cancelled this sample
        self._rate_coefficients: tuple[Any, ...] | None = None
        self._S = self.add_signal("S", r, self.output.unit + " (S = T x)")
        self._nu2 = self.add_signal("nu2", r, f"{self.output.unit}/s^2")
        self._fast: str | None = None  # a constant map on plain joint coordinates: no output calls per step
        if self._constant_map:
            L1 = self.output.jacobian(nominal.model, self._data, q0[:, 0])  # the same at every q
            self._G_pinv, self._null = self._pseudo_inverse(L1)
            if nominal.nq == nominal.nv:
                self._L1_const, self._no_drift = L1, np.zeros((r, 1))
                self._fast = "identity" if self.output.kind == "joints" else "linear"
        self.setup_law(nominal, q0, v0, reference)

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        """Validate the law's own parameters and build its state."""

    def _pseudo_inverse(self, L1: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """``G^+ = G^T (G G^T)^-1`` with ``G = L1 B0^-1`` (9), and the null-space projector;
        for one ``L1`` (r, n) or a stack (B, r, n), with ``B0`` shared or per rollout."""
        G = L1 @ self._B0_inv
        Gt = _transpose(G)
        try:
            G_pinv = Gt @ np.linalg.inv(G @ Gt)
        except np.linalg.LinAlgError:
            first = L1 if L1.ndim == 2 else L1[0]
            raise InputError(
                f"the output map is singular here (L1 = {np.round(first, 4).tolist()} has rank "
                f"{np.linalg.matrix_rank(first)} < {self.r}): start the arm away from the singularity"
            ) from None
        null = np.eye(self.n) - G_pinv @ G if self.r < self.n else None
        return G_pinv, null

    def nu2(
        self, t: float, x: tuple[FloatArray, FloatArray, FloatArray], L1: FloatArray, L2qd: FloatArray
    ) -> FloatArray:
        """The sliding mode term ``(r, B)``; ``x = (int e, e, ed)``, each ``(r, B)``; ``L1`` is
        one (r, n) map or a (B, r, n) stack, ``L2qd`` ``(r, B)``."""
        raise NotImplementedError

    def compute(
        self, t: float, q: FloatArray, v: FloatArray, r: FloatArray, rd: FloatArray, rdd: FloatArray
    ) -> FloatArray:
        self._q, self._v = q, v  # for the laws' known-part compensation
        fast = self._fast
        if fast is not None:  # Z = L q: L1 = L constant, L2 qd = 0 (eqs. 6-7)
            L1, L2qd = self._L1_const, self._no_drift
            Z, Zd = (q, v) if fast == "identity" else (matvec(L1, q), matvec(L1, v))
        else:  # the output map on each rollout's nominal model
            Z, L1, L2qd = self.nominal.output_terms(self.output, q, v)  # type: ignore[union-attr]
            Zd = matvec(L1, v)
        # Ferrara & Magnani (2007) eq. (10): e = Z - Z_r (actual minus reference)
        e = Z - r
        ed = Zd - rd
        if self._e_prev is not None:
            self._int_e += (0.5 * self.dt) * (e + self._e_prev)
        self._e_prev = e
        nu1 = rdd - self._Kv * ed - self._Kp * e - self._Ki * self._int_e
        nu2 = self.nu2(t, (self._int_e, e, ed), L1, L2qd)
        self._nu2[:] = nu2
        return self.command(q, v, L1, L2qd, nu1 + nu2)

    def command(self, q: FloatArray, v: FloatArray, L1: FloatArray, L2qd: FloatArray, nu: FloatArray) -> FloatArray:
        """Eq. (9): ``u = G^+ nu``, plus the null-space term when r < n."""
        G_pinv, null = (self._G_pinv, self._null) if self._constant_map else self._pseudo_inverse(L1)
        u = matvec(G_pinv, nu)
        known = self._known
        if null is not None and known is not None:
            # r < n: G^+ cancels the known part only where it moves the outputs; cancel the
            # rest in the null space too, so that u cancels all of M
            u = u - matvec(null, known)
        if null is not None and (self.params.null_damping or self.params.null_stiffness):
            posture = (
                self.params.null_damping * v + self.params.null_stiffness * (q - self._q_posture)
                if q.shape == v.shape
                else self.params.null_damping * v
            )
            u = u - matvec(null, matvec(self.B0, posture))
        return u

    def surface(
        self, x: tuple[FloatArray, FloatArray, FloatArray], T: tuple[FloatArray, FloatArray, FloatArray]
    ) -> FloatArray:
        """``S = T x = T1 int(e) + T2 e + T3 ed`` (15), logged."""
        S = T[0] * x[0] + T[1] * x[1] + T[2] * x[2]
        self._S[:] = S
        return S  # type: ignore[no-any-return]

    def surface_rate(
        self, x: tuple[FloatArray, FloatArray, FloatArray], T: tuple[FloatArray, FloatArray, FloatArray]
    ) -> FloatArray:
        """``T A x`` of eq. (16) with ``A`` of eq. (14): ``T1 e + T2 ed + T3 (-Ki int e - Kp e - Kv ed)``,
        i.e. ``-T3 Ki int(e) + (T1 - T3 Kp) e + (T2 - T3 Kv) ed`` (coefficients formed once)."""
        rate = self._rate_coefficients
        if rate is None or rate[0] is not T:
            rate = self._rate_coefficients = (T, -T[2] * self._Ki, T[0] - T[2] * self._Kp, T[1] - T[2] * self._Kv)
        return rate[1] * x[0] + rate[2] * x[1] + rate[3] * x[2]  # type: ignore[no-any-return]


class InverseDynamics(CompensatedInverseDynamics):
    """Classical inverse dynamics on the nominal model, Ferrara & Magnani eqs. (3)-(5):
    ``u = B_hat(q) y + n_hat(q, qd)`` with ``L1 y = Zdd_r - Kv ed - Kp e - L2 qd`` (one RNEA
    pass). A PD law, as in eq. (5): ``Ki`` is not used (no integral action)."""

    name = "inverse-dynamics"
    description = "Ferrara & Magnani (2007) classical inverse dynamics on the nominal model, eqs. (3)-(5)"

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        ones = np.ones((self.r, 1))
        self._T = (ones, ones, ones)
        self._Ki = np.zeros((self.r, 1))  # eq. (5) is PD
        self._L1_pinv: FloatArray | None = None
        if self._fast is not None:  # a constant L1: its pseudo-inverse and null projector once
            pinv = np.asarray(np.linalg.pinv(self._L1_const), dtype=float)
            self._L1_pinv, self._L1_null = pinv, np.eye(self.n) - pinv @ self._L1_const

    def nu2(
        self, t: float, x: tuple[FloatArray, FloatArray, FloatArray], L1: FloatArray, L2qd: FloatArray
    ) -> FloatArray:
        self.surface(x, self._T)  # logged for comparison with the sliding mode laws
        return np.zeros_like(x[1])

    def command(self, q: FloatArray, v: FloatArray, L1: FloatArray, L2qd: FloatArray, nu: FloatArray) -> FloatArray:
        if self._L1_pinv is not None:
            L1_pinv, null = self._L1_pinv, self._L1_null
        else:  # one pseudo-inverse per rollout
            L1_pinv = np.asarray(np.linalg.pinv(L1), dtype=float)
            null = np.eye(self.n) - L1_pinv @ L1
        a = matvec(L1_pinv, nu - L2qd)  # (5): the joint acceleration that gives the output acceleration nu
        if self.r < self.n and (self.params.null_damping or self.params.null_stiffness):
            posture = self.params.null_damping * v
            if q.shape == v.shape:
                posture = posture + self.params.null_stiffness * (q - self._q_posture)
            a = a - matvec(null, posture)
        return self.nominal.inverse_dynamics(q, v, a)  # type: ignore[union-attr]


@dataclass(frozen=True)
class SurfaceParams(FerraraParams):
    """The sliding manifold ``S = T x = T1 int(e) + T2 e + T3 ed`` (15); the paper's
    ``T = [I I I]``. Each ``Ti`` is a positive scalar or one value per output."""

    T1: Any = 1.0  # [1/s^2]
    T2: Any = 1.0  # [1/s]
    T3: Any = 1.0  # [1]

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("T1", "T2", "T3"):
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise GainError(f"gain {name} must be finite and positive, got {value.tolist()}")

    def surface_gains(self, r: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``T1, T2, T3`` as (r, 1) columns."""
        return tuple(vector(name, getattr(self, name), r).reshape(r, 1) for name in ("T1", "T2", "T3"))  # type: ignore[return-value]


@dataclass(frozen=True)
class FOSMCParams(SurfaceParams):
    """First order sliding mode, eq. (16) (gains: None = the paper's)."""

    rho: float = 10.0  # [1] gain of the discontinuous term, condition (17)
    Gamma_s: Any = None  # [1/s] linear feedback of S; paper diag(5, 10)
    # [N m] the known part of eq. (13): a constant vector (the paper's (100, 100) for its
    # arm: PAPER_M), or "nominal" (the default): the nominal model's non-inertial torques
    # -h_hat(q, qd) each sample
    M: Any = "nominal"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "rho", positive_gain("rho", self.rho))


class FirstOrderSMC(CompensatedInverseDynamics):
    """Ferrara & Magnani eq. (16): first order sliding mode on ``S = T x`` (it chatters)."""

    robust = True

    name = "fosmc"
    description = "Ferrara & Magnani (2007) first-order sliding mode, eq. (16)"
    Params = FOSMCParams
    params: FOSMCParams

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        p, r = self.params, self.r
        self._T = p.surface_gains(r)
        self._Gamma = _paper_gain("Gamma_s", p.Gamma_s, r)
        M = "nominal" if p.M is None else p.M
        if isinstance(M, str):
            if M != "nominal":
                raise GainError(f"M must be a vector of {self.n} torques or 'nominal', got {M!r}")
            self._M: FloatArray | None = None
        else:
            self._M = vector("M", M, self.n).reshape(self.n, 1)
        T3 = self._T[2]
        self._rho_T3, self._Gamma_T3 = p.rho / T3, self._Gamma / T3
        # a constant M on a constant map: its cancellation -L1 B0^-1 M of (16) once
        constant = self._M is not None and self._fast and type(self).known_part is FirstOrderSMC.known_part
        self._cancel = (
            -matvec(self._L1_const, matvec(self._B0_inv, self._M)) if constant and self._M is not None else None
        )

    def known_part(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """``M`` of eq. (13): the part of ``(B0 - B) qdd - C qd - Fv qd - g`` the law cancels."""
        if self._M is not None:
            return self._M
        return -self.nominal.nonlinear_effects(q, v)  # type: ignore[union-attr]

    def switch(self, t: float, y: Any) -> Any:
        """``sign(S^T T A x)`` of eq. (16), one value per rollout ``(B,)`` (a float for one)."""
        return np.sign(y)

    def nu2(
        self, t: float, x: tuple[FloatArray, FloatArray, FloatArray], L1: FloatArray, L2qd: FloatArray
    ) -> FloatArray:
        S = self.surface(x, self._T)
        TAx = self.surface_rate(x, self._T)
        # eq. (16): cancel the known part, then the discontinuous and the linear reaching terms
        y = dot(S, TAx)  # S^T T A x per rollout (a float for one rollout)
        reaching = self._rho_T3 * TAx * self.switch(t, y) + self._Gamma_T3 * S
        if self._cancel is not None:  # constant M, constant map (L2 qd = 0)
            self._known = self._M
            return self._cancel - reaching  # type: ignore[no-any-return]
        M = self._known = self.known_part(self._q, self._v)
        return -matvec(L1, matvec(self._B0_inv, M)) - L2qd - reaching  # type: ignore[no-any-return]


@dataclass(frozen=True)
class SmoothFOSMCParams(FOSMCParams):
    """Eq. (23): ``sign(y)`` replaced by ``y / (|y| + alpha exp(-beta t))``."""

    alpha: float = 0.03  # boundary layer at t = 0 (units of y = S^T T A x)
    beta: float = 0.05  # [1/s] its decay rate

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "alpha", positive_gain("alpha", self.alpha))
        object.__setattr__(self, "beta", nonnegative_gain("beta", self.beta))


class SmoothFirstOrderSMC(FirstOrderSMC):
    """Ferrara & Magnani eq. (23): the first order law with a vanishing boundary layer."""

    name = "fosmc-smooth"
    description = "Ferrara & Magnani (2007) first-order sliding mode smoothed, eq. (23)"
    Params = SmoothFOSMCParams
    params: SmoothFOSMCParams

    def switch(self, t: float, y: Any) -> Any:
        return y / (np.abs(y) + self.params.alpha * float(np.exp(-self.params.beta * t)))


@dataclass(frozen=True)
class SOSMCParams(SurfaceParams):
    """The sub-optimal second order algorithm, eqs. (18)-(21).

    Convergence needs ``V_M > max(F_bar / alpha*, 4 F_bar / (3 - alpha*))`` with ``F_bar`` a
    bound of ``|F_i|`` in (21) (the part of ``d^2 S / dt^2`` that the law does not set).
    The defaults, ``alpha* = 0.5`` and ``V_M = 400``, satisfy it for ``F_bar <= 200``
    (then ``max(2 F_bar, 1.6 F_bar) = 400``), above what the paper's experiment needs: the
    load's gravity and inertia seen through ``L1 B0^-1`` vary at a few tens of rad/s^3.
    """

    V_M: float = 400.0  # [rad/s^3] amplitude of eta = d(nu2)/dt
    alpha_star: float = 0.5  # in (0, 1]: the reduced gain while y1 moves away from y1M / 2

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "V_M", positive_gain("V_M", self.V_M))
        a = positive_gain("alpha_star", self.alpha_star)
        if a > 1.0:
            raise GainError(f"gain alpha_star must be in (0, 1], got {a}")
        object.__setattr__(self, "alpha_star", a)


class SubOptimalSOSMC(CompensatedInverseDynamics):
    """Ferrara & Magnani eqs. (18)-(21): Bartolini-Ferrara-Usai sub-optimal second order
    sliding mode on ``y1 = S``; ``nu2 = int(eta)`` is continuous."""

    robust = True

    name = "sosmc"
    description = "Ferrara & Magnani (2007) sub-optimal second-order sliding mode, eqs. (18)-(21)"
    Params = SOSMCParams
    params: SOSMCParams

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        p, r = self.params, self.r
        self._T = p.surface_gains(r)
        self._integrator = SubOptimal((r, self.size), p.V_M, p.alpha_star)

    def nu2(
        self, t: float, x: tuple[FloatArray, FloatArray, FloatArray], L1: FloatArray, L2qd: FloatArray
    ) -> FloatArray:
        S = self.surface(x, self._T)
        return self._integrator.step(S, self.dt)


class SubOptimal:
    """The sub-optimal second order algorithm on its own, per channel:
    ``d(nu)/dt = eta``, ``eta_i = -alpha_i V_M sign(y1_i - y1M_i / 2)`` with ``y1M_i`` the last
    extremal value of ``y1_i`` (a change of sign of its sample-to-sample difference; at first
    ``y1_i(0)``), and ``alpha_i = alpha*`` when ``(y1_i - y1M_i / 2)(y1M_i - y1_i) > 0``, else 1.
    ``step`` returns ``nu`` (the integral of ``eta``, held over the sample). ``shape`` is the
    channels' shape: ``r``, or ``(r, B)`` for rollout columns (every entry independent)."""

    def __init__(self, shape: int | tuple[int, ...], V_M: float, alpha_star: float) -> None:
        self.V_M, self.alpha_star = V_M, alpha_star
        self.nu = np.zeros(shape)
        self.y1M: FloatArray | None = None
        self._y_prev: FloatArray | None = None
        self._dy_prev = np.zeros(shape)

    def step(self, y1: FloatArray, dt: float) -> FloatArray:
        if self.y1M is None:
            self.y1M = np.array(y1, dtype=float)
        elif self._y_prev is not None:
            dy = y1 - self._y_prev
            extremum = (dy * self._dy_prev) < 0  # the difference changed sign: y1_prev was an extremum
            self.y1M = np.where(extremum, self._y_prev, self.y1M)
            self._dy_prev = np.where(dy != 0, dy, self._dy_prev)
        self._y_prev = np.array(y1, dtype=float)
        half = y1 - 0.5 * self.y1M
        alpha = np.where(half * (self.y1M - y1) > 0, self.alpha_star, 1.0)
        eta = -alpha * self.V_M * np.sign(half)
        self.nu = self.nu + dt * eta
        return self.nu
