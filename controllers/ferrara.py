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

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smcpin._validate import check_gain, floats, gain_matrix, nonnegative_gain, positive_gain, vector
from smcpin.columns import dot, matvec
from smcpin.controllers.base import Controller, ControllerParams
from smcpin.controllers.design import (
    ConfigurationInertia,
    certify,
    design_inertia,
    designed_pole,
    effort_check,
    gain_range,
    per_model_inertia,
    reference_states,
    true_arms,
)
from smcpin.errors import DesignError, GainError, InputError, ShapeError
from smcpin.nominal import NominalModel
from smcpin.outputs import Output, parse_output
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]

#: the paper's gains for its two outputs (a gain given as ``"paper"``); other output counts
#: take the first entry per channel
PAPER_GAINS = {"Kv": (7.0, 10.0), "Kp": (35.0, 70.0), "Ki": (20.0, 45.0), "Gamma_s": (5.0, 10.0)}
#: the paper's known part M of eq. (13) for its two-joint arm [N m] (``reproduce
#: ferrara2007`` passes it; on any other arm these constants mean nothing)
PAPER_M = (100.0, 100.0)
#: the paper's gains as a named set (``gains="paper"``) for each law; the B0 of its
#: experiment is the nominal M at a configuration of its arm, here the start's; V_M and
#: alpha* of the second order law, which the paper leaves open, are the reproduction's
_PAPER_PID = {"Kp": "paper", "Kv": "paper", "Ki": "paper", "B0": "start"}
_PAPER_SURFACE = {**_PAPER_PID, "T1": 1.0, "T2": 1.0, "T3": 1.0}
PAPER_SETS: dict[str, dict[str, Any]] = {
    "inverse-dynamics": {"Kp": "paper", "Kv": "paper", "B0": "start"},
    "fosmc": {**_PAPER_SURFACE, "Gamma_s": "paper", "rho": 10.0},
    "fosmc-smooth": {**_PAPER_SURFACE, "Gamma_s": "paper", "rho": 10.0, "alpha": 0.03, "beta": 0.05},
    "sosmc": {**_PAPER_SURFACE, "V_M": 400.0, "alpha_star": 0.5, "M": "none"},
}
#: a designed linear gain on S times the period, at most: the sampled ``dS/dt = -g S``
#: then moves S by half of itself per sample
LOOP_GAIN_X_DT = 1.0
#: the designed sub-optimal law's sampling ball ``V_M dt^2`` is at most this fraction of
#: the surface's tolerance
SAMPLING_BALL = 0.01
#: margin of the designed V_M over the sub-optimal law's condition
V_M_MARGIN = 2.0


def _paper_gain(name: str, value: Any, r: int) -> FloatArray:
    """The diagonal of a gain for r outputs as an (r, 1) column: the given value (scalar or
    per channel), or with ``"paper"`` the paper's (its first entry for every channel when r != 2)."""
    if _is_paper(name, value):
        paper = PAPER_GAINS[name]
        value = paper if r == 2 else paper[0]
    if np.ndim(value) > 1:
        raise GainError(f"gain {name} must be a scalar or one value per output (diagonal), got shape {np.shape(value)}")
    return np.diag(gain_matrix(name, value, r)).reshape(r, 1).copy()


def _is_paper(name: str, value: Any) -> bool:
    """A gain given as ``"paper"`` (the paper's); any other string is an error."""
    if not isinstance(value, str):
        return False
    if value != "paper":
        raise GainError(f"gain {name} must be a number, one per output, 'paper' or None (designed), got {value!r}")
    return True


def _check_gain_or_paper(name: str, value: Any) -> None:
    if not _is_paper(name, value):
        check_gain(name, value)


def _transpose(A: FloatArray) -> FloatArray:
    """The transpose of a matrix or of each matrix of a stack."""
    return np.swapaxes(A, -1, -2)


def surface_error_gain(T1: float, T2: float, T3: float) -> float:
    """How much output error a bounded S allows on one channel: ``sup |e| <= c sup |S|``
    with ``c`` the L1 norm of the impulse response of ``e = s / (T3 s^2 + T2 s + T1) S``
    (the surface (15) with ``S`` as input). For the designed ``S = (d/dt + lambda)^2 int(e)``
    it is ``2 / (e lambda)``."""
    from scipy.signal import impulse

    poles = np.roots([T3, T2, T1])
    if np.any(poles.real >= 0):
        return math.inf
    horizon = 40.0 / float(-poles.real.max())
    t = np.linspace(0.0, horizon, 20001)
    _, h = impulse(([1.0, 0.0], [T3, T2, T1]), T=t)
    return float(np.trapezoid(np.abs(h), t))


def _free_response(T1: float, T2: float, T3: float, int_e0: float, e0: float) -> float:
    """``sup_t |e(t)|`` of the surface's free response, ``T3 ed = -T1 int(e) - T2 e`` (15)
    with ``S = 0``, from ``(int e, e) = (int_e0, e0)``: what a start off the reference adds to
    the error a bounded ``S`` allows."""
    from scipy.linalg import expm

    if int_e0 == 0.0 and e0 == 0.0:
        return 0.0
    A = np.array([[0.0, 1.0], [-T1 / T3, -T2 / T3]])
    slowest = float(-np.linalg.eigvals(A).real.max())
    if slowest <= 0:
        return math.inf
    fastest = float(np.abs(np.linalg.eigvals(A)).max())
    # samples fine enough for the fastest mode's oscillation, over 40 time constants of the slowest
    t = np.linspace(0.0, 40.0 / slowest, int(min(200001, max(801, 800.0 * fastest / slowest))))
    E = expm(t[:, None, None] * A)  # (k, 2, 2)
    e = E[:, 1, :] @ np.array([int_e0, e0])
    return float(np.abs(e).max())


def _disturbance(
    law: Any, nominal: NominalModel, model: Any, data: Any, B0: Any, states: Any
) -> tuple[float, float, float]:
    """What the declared set of true arms about one nominal ``model`` leaves of the
    disturbance ``L1 B0^-1 dM`` of (12)-(14) along the reference's ``states``, with
    ``dM = (B0 - B) qdd - C qd - g - M`` (13) and ``M`` the law's known part:
    ``(max ||dM||, max ||T3 L1 B0^-1 dM||, max |d/dt T3 L1 B0^-1 dM|_inf)`` over the states and
    the corners of the set (the friction is taken as the nominal model's)."""
    import pinocchio as pin

    from smcpin.columns import symmetric

    p = law.params
    zero = np.zeros(nominal.nv)
    T3 = np.asarray(vector("T3", p.T3 if p.T3 is not None else 1.0, law.r), dtype=float)
    if isinstance(B0, ConfigurationInertia):  # B0(q) = c M_hat(q) at each state
        B0s = B0.matrices(model, states.q)
    else:
        B0s = np.array([B0] * len(states.q))
    B0_invs = np.linalg.inv(B0s)
    L1 = [law.output.jacobian(model, data, q) for q in states.q]
    constant = _known_vector(p.M, law.n)

    def known_part(q: FloatArray, v: FloatArray) -> FloatArray:
        if constant is not None:
            return constant[:, 0]
        return zero if p.M == "none" else -pin.rnea(model, data, q, v, zero)

    known = [known_part(q, v) for q, v in zip(states.q, states.v, strict=True)]
    dM_bar = a_bar = F_bar = 0.0
    for true_model, k in true_arms(nominal, model):
        d = true_model.createData()
        dist = []
        for j, (q, v, acc) in enumerate(zip(states.q, states.v, states.a, strict=True)):
            B = k * symmetric(pin.crba(true_model, d, q))
            h = k * pin.rnea(true_model, d, q, v, zero)
            dM = (B0s[j] - B) @ acc - h - known[j]
            dM_bar = max(dM_bar, float(np.linalg.norm(dM)))
            dist.append(T3 * (L1[j] @ (B0_invs[j] @ dM)))
        D = np.array(dist)
        a_bar = max(a_bar, float(np.linalg.norm(D, axis=1).max()))
        if len(D) > 1 and states.joint:
            F_bar = max(F_bar, float(np.abs(np.gradient(D, states.time, axis=0)).max()))
    return dM_bar, a_bar, F_bar


def _warn(message: str) -> None:
    import warnings

    from smcpin.errors import DesignWarning, user_stacklevel

    warnings.warn(message, DesignWarning, stacklevel=user_stacklevel())


def design_gains(
    law: CompensatedInverseDynamics, nominal: NominalModel, reference: ReferenceSamples, q0: FloatArray, v0: FloatArray
) -> dict[str, Any]:
    """Ferrara & Magnani's gains for this arm, reference, period and the declared bounds,
    where the parameters leave them open (None); what is given is kept. Records the design
    in ``law.design``.

    - the PID of (10) with a triple pole at ``lambda = POLE_X_DT / dt`` (``Kv = 3 lambda``,
      ``Kp = 3 lambda^2``, ``Ki = lambda^3``), and the surface (15) with the PID's own
      poles, ``S = (d/dt + lambda)^2 int(e)`` (``T = [lambda^2, 2 lambda, 1]``); then
      ``T A x = -lambda S`` (the discontinuous term of (16) keeps one sign off the surface),
      and a bounded ``S`` bounds the error: ``sup |e_i| <= 2 / (e lambda) sup |S_i|``
      (:func:`surface_error_gain`), so the tolerance asks for ``||S|| <= S_tol``;
    - the disturbance the declared bounds leave, ``a = max ||T3 L1 B0^-1 dM||`` along the
      reference (:func:`_disturbance`);
    - first order (16): the reaching condition ``S^T dS/dt <= -gamma ||S||`` of (17) outside
      ``||S|| <= S_tol``, with ``gamma = lambda S_tol``: for an aligned surface
      ``((1 + rho) k + Gamma_s) S_tol >= a + gamma`` (``T A x = -k S``), met by
      ``Gamma_s = lambda`` and the least ``rho >= 1``; for any other surface ``S^T T A x``
      vanishes off ``S = 0``, so ``Gamma_s`` alone must carry it
      (``Gamma_s >= (a + gamma) / S_tol``) and ``rho = 2``. The reaching time is at most
      ``||S(0)|| / gamma`` (recorded);
    - second order (18)-(21): ``F_bar`` bounds ``|F_i|`` of (21) by the rate of the
      disturbance (at least ``lambda^2 S_tol``), ``alpha* = 0.6`` (where
      ``max(1 / alpha*, 4 / (3 - alpha*))`` is least) and ``V_M`` ``V_M_MARGIN`` times
      ``max(F_bar / alpha*, 4 F_bar / (3 - alpha*))``.

    Raises:
        DesignError: no gains meet the condition within the control period's limits (a
            linear gain ``g`` on S with ``g dt > LOOP_GAIN_X_DT``, or a sub-optimal
            sampling ball ``V_M dt^2`` above ``SAMPLING_BALL S_tol``), or a given
            ``Gamma_s`` leaves no finite ``rho`` satisfying (17).
    """
    p, r, dt = law.params, law.r, law.dt
    lam = designed_pole(dt)
    designed: list[str] = []

    def gain(name: str, value: float) -> FloatArray:
        given = getattr(p, name)
        if given is None:
            designed.append(name)
            return np.full((r, 1), float(value))
        return _paper_gain(name, given, r)

    out: dict[str, Any] = {"Kv": gain("Kv", 3 * lam), "Kp": gain("Kp", 3 * lam**2), "Ki": gain("Ki", lam**3)}
    if isinstance(p, SurfaceParams):
        T = []
        for name, value in (("T1", lam**2), ("T2", 2 * lam), ("T3", 1.0)):
            if getattr(p, name) is None:
                designed.append(name)
                T.append(np.full((r, 1), value))
            else:
                T.append(vector(name, getattr(p, name), r).reshape(r, 1))
        out["T"] = tuple(T)
    fo, so = isinstance(p, FOSMCParams), isinstance(p, SOSMCParams)
    open_ = [k for k in ("Gamma_s", "rho") if fo and getattr(p, k) is None]
    open_ += [k for k in ("V_M", "alpha_star") if so and getattr(p, k) is None]
    if fo:
        out["Gamma_s"] = None if p.Gamma_s is None else _paper_gain("Gamma_s", p.Gamma_s, r)
        out["rho"] = p.rho
    if so:
        out["V_M"], out["alpha_star"] = p.V_M, p.alpha_star
    records: list[dict[str, Any]] = []
    if (fo or so) and (open_ or designed):
        T1, T2, T3 = (t[:, 0] for t in out["T"])
        Kp, Kv, Ki = (out[k][:, 0] for k in ("Kp", "Kv", "Ki"))
        channels = {(float(a), float(b), float(c)) for a, b, c in zip(T1, T2, T3, strict=True)}
        c_T = max(surface_error_gain(*channel) for channel in channels)  # once per distinct surface
        S_tol = p.tolerance / c_T
        gamma = lam * S_tol
        # the surface is aligned with the PID when T A x = -k S: (-T3 Ki, T1 - T3 Kp, T2 - T3 Kv) = -k (T1, T2, T3)
        k = Kv - T2 / T3
        aligned = bool(
            np.all(k > 0)
            and np.allclose(T3 * Ki, k * T1, rtol=1e-9)
            and np.allclose(T1 - T3 * Kp, -k * T2, rtol=1e-9, atol=1e-12)
        )
        Z, L1, _ = nominal.output_terms(law.output, q0, v0)
        e0, ed0 = Z - reference.position[0][:, None], matvec(L1, v0) - reference.velocity[0][:, None]
        S0 = np.linalg.norm(T2[:, None] * e0 + T3[:, None] * ed0, axis=0)  # ||S(0)|| per rollout
        states = reference_states(nominal, reference, joint=law.output.kind == "joints")
        B0s = iter(per_model_inertia(law.B0 if law._following is None else law._following, nominal))
        groups = iter(nominal.groups)
        shared = dict(lam=lam, c_T=c_T, S_tol=S_tol, gamma=gamma, k=k, aligned=aligned, fo=fo, so=so)

        def one(model: Any, data: Any) -> tuple[dict[str, Any], dict[str, Any]]:
            B0, group = next(B0s), next(groups)
            dM_bar, a, F = _disturbance(law, nominal, model, data, B0, states)
            G = gain_range(nominal, model, data, B0, states.q)
            values, record = _design_sliding(p, out, dt, shared, dM_bar, a, F, G, float(S0[group].max()))
            record["joint_reference"] = states.joint
            if not states.joint:  # the disturbance at the start at rest only: no bound follows
                record["error_bound"] = None
                record["note"] = (
                    "the reference is not in joint coordinates: the design saw the start configuration at rest"
                )
            return values, record

        per_rollout = nominal.per_model(one)
        for key in ("Gamma_s", "rho", "V_M", "alpha_star"):
            values = [v[0][key] for v in per_rollout if key in v[0]]
            if values:
                out[key] = _per_rollout(values, r if key == "Gamma_s" else 1)
        records = [v[1] for v in per_rollout]
    gain_record = {
        k: (np.asarray(v).tolist() if not isinstance(v, tuple) else [np.ravel(t).tolist() for t in v])
        for k, v in out.items()
        if v is not None
    }
    if designed or open_:
        records = records or [{"pole": lam}] * nominal.size
        effort = effort_check(nominal, reference, law.name, joint=law.output.kind == "joints")
        records = [{**rec, **effort, "gains": gain_record} for rec in records]
        law.add_design(records)
        if fo or so:
            for rec in law.design.get("rollouts", [law.design]):
                _certify(rec, so)
    return out


def _certify(record: dict[str, Any], so: bool) -> None:
    """The a-priori part of the run's certificate (:func:`~smcpin.controllers.design.certify`):
    the sliding condition met on the declared set, and the plant's answer to the command
    through ``B0`` (the eigenvalues ``G`` of ``M^-1 B0``) within ``(0, 2)``, on top of the
    premises every design shares; the run checks its surface (``run_premises``)."""
    G_m, G_M = record["G"]
    premises = []
    if "contraction" not in record:  # a B0 given, not designed: its spread over the declared set
        record["contraction"] = max(1.0 - G_m, G_M - 1.0)
    if so:
        premises.append(
            (
                "the sub-optimal law's condition holds on the declared set",
                bool(record.get("condition_met")),
                f"V_M needed {record.get('V_M_needed', math.inf):.4g}",
            )
        )
    certify(
        record,
        record.get("error_bound"),
        premises,
        "Ferrara & Magnani (2007): "
        + (
            "the sub-optimal law (18)-(21) holds S within its sampling ball"
            if so
            else "condition (17) holds S in its ball"
        )
        + f"; sup |e_i| <= {record['surface_error_gain']:.4g} sup |S_i| from a start on the reference",
    )


def _per_rollout(values: list[Any], rows: int) -> Any:
    """One design value per rollout: the value where every rollout's is the same, else the
    rollouts' values side by side, ``(rows, B)``."""
    arrays = [np.asarray(v, dtype=float).reshape(-1, 1) for v in values]
    if all(np.array_equal(x, arrays[0]) for x in arrays):
        return values[0]
    return np.hstack([np.broadcast_to(x, (rows, 1)) for x in arrays])


def _design_sliding(
    p: Any,
    out: dict[str, Any],
    dt: float,
    shared: dict[str, Any],
    dM_bar: float,
    a: float,
    F: float,
    G: tuple[float, float],
    S0: float,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The sliding part of :func:`design_gains` for one nominal model: its disturbance
    figures ``dM_bar, a, F``, the range ``G`` of M^-1 B0 and ``||S(0)||``."""
    lam, c_T, S_tol, gamma, k, aligned = (shared[x] for x in ("lam", "c_T", "S_tol", "gamma", "k", "aligned"))
    r = len(k)
    G_m, G_M = G
    values: dict[str, Any] = {}
    record: dict[str, Any] = {
        "pole": lam,
        "dM_bar": dM_bar,
        "disturbance": a,
        "surface_error_gain": c_T,
        "S_tolerance": S_tol,
        "reaching_rate": gamma,
        "G": [G_m, G_M],
    }
    if shared["fo"]:
        limit = LOOP_GAIN_X_DT / dt
        Gamma = out["Gamma_s"]
        if aligned:
            k_min, k_max = float(k.min()), float(k.max())
            if Gamma is None:
                Gamma = np.full((r, 1), lam)
            need = 1.0 + (a + gamma - float(Gamma.min()) * S_tol) / (k_min * S_tol)
            rho = max(1.0, need) if p.rho is None else p.rho
            loop = (1.0 + rho) * k_max + float(Gamma.max())
            if p.rho is None and loop > limit:  # the period's limit: the largest rho it allows
                rho = max(1.0, (limit - float(Gamma.max())) / k_max - 1.0)
                loop = (1.0 + rho) * k_max + float(Gamma.max())
            # the ball (17) holds S in: ((1 + rho) k + Gamma_s) S_b >= a + lambda S_b
            reach = (1.0 + rho) * k_min + float(Gamma.min()) - lam
        else:
            need_gamma = (a + gamma) / S_tol
            if Gamma is None:
                Gamma = np.full((r, 1), min(need_gamma, limit))
            elif float(Gamma.min()) < need_gamma and p.rho is None:
                raise DesignError(
                    f"no finite rho satisfies Ferrara & Magnani's condition (17): on this surface S^T T A x vanishes "
                    f"off S = 0, where Gamma_s alone must hold ||S|| <= {S_tol:.3g} against the declared bounds' "
                    f"disturbance {a:.3g} (||T3 L1 B0^-1 dM||): Gamma_s >= {need_gamma:.3g} 1/s, given "
                    f"{float(Gamma.min()):.3g}"
                )
            need, rho = 1.0, 2.0 if p.rho is None else p.rho
            loop = float(Gamma.max())
            reach = float(Gamma.min()) - lam
        ball = a / reach if reach > 0 else (0.0 if a == 0 else math.inf)
        bound = max(p.tolerance, c_T * ball)  # inf: no ball, no bound (recorded as None)
        values.update(Gamma_s=Gamma, rho=float(rho))
        record.update(
            {
                "condition": "reaching condition S^T dS/dt <= -gamma ||S|| of (17) for ||S|| >= S_ball",
                "rho_needed": need,
                "aligned": aligned,
                "reaching_gain": loop,
                "S_ball": ball if math.isfinite(ball) else None,
                "reaching_time": S0 / gamma,
                "error_bound": bound if math.isfinite(bound) else None,
            }
        )
        if bound > p.tolerance:
            _warn(
                f"Ferrara & Magnani's condition (17): the declared bounds leave a disturbance {a:.3g} "
                f"(||T3 L1 B0^-1 dM||, dM up to {dM_bar:.3g} N m) that needs a reaching gain beyond the "
                f"{dt:g} s period's limit {limit:.3g} 1/s; at that gain the design holds the error within "
                f"{bound:.3g}, not the tolerance {p.tolerance:g}"
            )
    if shared["so"]:
        # (21) with the plant's answer to nu2: d2S/dt2 = F + G eta, G between the least and the
        # largest eigenvalue of M^-1 B0 (the paper's condition is G = 1); the sub-optimal law
        # converges for alpha* < 3 G_m / G_M and V_M > max(F / (alpha* G_m), 4 F / (3 G_m - alpha* G_M))
        alpha = 3.0 * G_m / (4.0 * G_m + G_M) if p.alpha_star is None else p.alpha_star
        alpha = min(alpha, 1.0)
        F_bar = max(F, lam * lam * S_tol)
        spread = 3.0 * G_m - alpha * G_M
        need_V = max(F_bar / (alpha * G_m), 4.0 * F_bar / spread) if spread > 0 else math.inf
        limit_V = SAMPLING_BALL * S_tol / (dt * dt)  # the sampled algorithm holds S within about V_M dt^2
        V_M = min(V_M_MARGIN * need_V, limit_V) if p.V_M is None else p.V_M
        met = V_M > need_V
        bound = c_T * max(S_tol, V_M * dt * dt / SAMPLING_BALL) if met else None
        values.update(V_M=float(V_M), alpha_star=float(alpha))
        record.update(
            {
                "condition": "alpha* < 3 G_m/G_M, V_M > max(F_bar/(alpha* G_m), 4 F_bar/(3 G_m - alpha* G_M)) "
                "of the sub-optimal law (18)-(21), G in [G_m, G_M] the eigenvalues of M^-1 B0",
                "F_bar": F_bar,
                "V_M_needed": need_V,
                "condition_met": bool(met),
                "error_bound": bound,  # None: the condition fails, no bound follows
            }
        )
        if not met:
            _warn(
                f"the sub-optimal law's condition cannot be met at the {dt:g} s period: the declared bounds give "
                f"F up to {F_bar:.3g} and the plant answers nu2 by {G_m:.3g} to {G_M:.3g} times, so V_M must exceed "
                f"{need_V:.3g}; the period allows {limit_V:.3g} (a sampling ball V_M dt^2 within {SAMPLING_BALL:g} "
                f"x the surface's tolerance {S_tol:.3g}); no error bound follows"
            )
    return values, record


@dataclass(frozen=True, eq=False)
class FerraraParams(ControllerParams):
    """Parameters shared by Ferrara & Magnani's laws. A gain left None is designed for the
    arm, the reference, the control period and the declared bounds (:func:`design_gains`);
    ``"paper"`` gives the paper's (section 5); ``gains="paper"`` gives the paper's set.

    ``B0`` is the constant nominal inertia: a matrix, the nominal M at ``B0_configuration``
    (the paper's B0 is M at theta2 = pi/2), ``"start"`` (M at the robot's start
    configuration), or None: designed like Lee's J_N (:func:`~smcpin.controllers.design.design_inertia`).
    ``output`` is ``"joints"``, ``"frame:NAME[:AXES]"`` or an :class:`~smcpin.outputs.Output`.
    """

    Kp: Any = None  # [1/s^2] PID on the output error, eq. (10); paper diag(35, 70)
    Kv: Any = None  # [1/s]   paper diag(7, 10)
    Ki: Any = None  # [1/s^3] paper diag(20, 45)
    B0: Any = None  # [kg m^2] constant nominal inertia (n x n), "start" or None (designed)
    B0_configuration: Any = None  # q at which B0 = nominal M(q)
    output: Any = "joints"
    null_damping: float = 10.0  # [1/s]   null-space damping of G when r < n
    null_stiffness: float = 25.0  # [1/s^2] null-space pull to the start posture when r < n

    def __post_init__(self) -> None:
        for name in ("Kp", "Kv", "Ki"):
            if getattr(self, name) is not None:
                _check_gain_or_paper(name, getattr(self, name))
        if isinstance(self.B0, str):
            if self.B0 != "start":
                raise GainError(f"B0 must be a matrix, 'start' or None (designed), got {self.B0!r}")
        elif self.B0 is not None:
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
        self._check_regular_start(nominal, q0)
        if p.B0 is not None and not isinstance(p.B0, str):
            B0 = np.asarray(p.B0, dtype=float)
            if B0.shape != (n, n):
                raise ShapeError("B0", f"({n}, {n})", B0.shape)
        elif p.B0 == "start" or p.B0_configuration is not None:
            q_B0 = (
                nominal.q_start
                if p.B0_configuration is None
                else vector("B0_configuration", p.B0_configuration, nominal.nq, broadcast=False)
            )
            B0 = nominal.constant_inertia(q_B0)
        else:
            B0, record = design_inertia(
                nominal, reference, "B0", configuration=True, joint=self.output.kind == "joints"
            )
            self.design = record
        #: where no constant B0 contracts, one that follows the configuration (B0(q) = c M_hat(q),
        #: ours), set each sample; else None
        self._following = B0 if isinstance(B0, ConfigurationInertia) else None
        if self._following is not None:
            B0 = self._following.at(nominal, q0)
        #: the nominal inertia: (n, n), or (B, n, n) with one nominal model per rollout (with a
        #: configuration-dependent one, its value at the last sample)
        self.B0 = B0
        self._B0_inv = np.linalg.inv(B0)
        #: the gains this run uses: the given ones, the rest designed (design_gains)
        self.gains = design_gains(self, nominal, reference, q0, v0)
        self._Kv, self._Kp, self._Ki = (self.gains[k] for k in ("Kv", "Kp", "Ki"))
        self._data = nominal.model.createData()
        self._constant_map = self.output.kind in ("joints", "linear")  # L1 constant: G^+ once
        self._wrap = nominal.coordinate_error if self.output.kind == "joints" and nominal.nq != nominal.nv else None
        self._q_posture = np.array(q0, dtype=float)
        self._int_e = np.zeros((r, self.size))
        self._e_prev: FloatArray | None = None
        self._known: FloatArray | None = None  # the known part M a law cancelled this sample
        #: a constant known part M of eq. (13) as an (n, 1) column, None for the nominal model's
        self._M: FloatArray | None = _known_vector(getattr(p, "M", None), n)
        self._rate_coefficients: tuple[Any, ...] | None = None
        self._S = self.add_signal("S", r, self.output.unit + " (S = T x)")
        self._nu2 = self.add_signal("nu2", r, f"{self.output.unit}/s^2")
        self._fast: str | None = None  # a constant map on plain joint coordinates: no output calls per step
        if self._constant_map:
            L1 = self.output.jacobian(nominal.model, self._data, q0[:, 0])  # the same at every q
            self._L1_map = L1
            self._G_pinv, self._null = self._pseudo_inverse(L1)
            if nominal.nq == nominal.nv:
                self._L1_const, self._no_drift = L1, np.zeros((r, 1))
                self._fast = "identity" if self.output.kind == "joints" else "linear"
        self.setup_law(nominal, q0, v0, reference)

    @classmethod
    def run_premises(cls, design: dict[str, Any], result: Any) -> list[tuple[str, bool, str]]:
        """What the run shows of its certificate's premises: each ``|S_i|`` within the level
        the bound is computed from (``error_bound / c``, ``c`` the surface's error gain) over
        the whole run, and the start: the free response of ``(int e, e)`` from the run's first
        sample plus ``c sup |S_i|`` within the bound on every channel."""
        S = result.signals.get("S")
        gains = design.get("gains") or {}
        if S is None or not len(S) or "T" not in gains:
            return [("the run logged its surface S", False, "no S in the run")]
        bound, c = float(design.get("error_bound") or 0.0), float(design["surface_error_gain"])
        level = bound / c
        peak = np.abs(S).max(axis=0)
        out = [
            (
                "the surface stays within the level of the bound, |S_i| <= error_bound / c, over the run",
                bool(np.all(peak <= level)),
                f"max |S_i| = {peak.max():.4g}, level {level:.4g}",
            )
        ]
        T1, T2, T3 = (np.broadcast_to(np.asarray(t, dtype=float), (S.shape[1],)) for t in gains["T"])
        e0 = -result.error[0]  # Ferrara's e = Z - Z_r
        ed0 = result.v[0] - result.reference_velocity[0]  # a joint output: Zd = v
        int_e0 = (S[0] - T2 * e0 - T3 * ed0) / T1
        free = np.array([_free_response(T1[i], T2[i], T3[i], int_e0[i], e0[i]) for i in range(S.shape[1])])
        worst = float((free + c * peak).max())
        out.append(
            (
                "the run starts on the reference: the free response plus c max |S_i| within the bound",
                worst <= bound,
                f"free response up to {free.max():.3g}, in all {worst:.3g}, bound {bound:.3g}",
            )
        )
        return out

    #: the law needs ``G G^T`` invertible (eq. 9): a start where ``L1`` loses rank is refused
    #: (the inverse dynamics of eq. (5) takes a least-squares ``L1^+`` there and warns)
    needs_full_rank: ClassVar[bool] = True

    def _check_regular_start(self, nominal: NominalModel, q0: FloatArray) -> None:
        """A start where the output map's Jacobian ``L1`` loses rank (a stretched arm on a
        task-space output, a planar arm asked for three coordinates): eq. (9)'s ``G^+`` does
        not exist there, and near it eq. (5)'s ``L1^+`` grows without bound; refused for the
        sliding mode laws, one warning for the inverse dynamics."""
        if self.output.kind in ("joints", "linear"):  # constant L1 of full row rank, checked by the map
            return
        data = nominal.model.createData()
        for b in range(q0.shape[1]):
            L1 = self.output.jacobian(nominal.model, data, q0[:, b])
            sv = np.linalg.svd(L1, compute_uv=False)
            if sv[-1] <= 1e-9 * max(float(sv[0]), 1e-300):
                rank = int(np.sum(sv > 1e-9 * sv[0]))
                problem = self._singular(L1, rank, "at the start") + (f" (rollout {b})" if q0.shape[1] > 1 else "")
                if self.needs_full_rank:
                    raise InputError(f"{problem}: start the arm away from the singularity, or track fewer axes")
                _warn(
                    f"{self.name}: {problem}: the least-squares L1^+ of eq. (5) leaves {self.r - rank} output "
                    "direction(s) uncontrolled, and its commands grow without bound near the singularity"
                )
                return

    def _singular(self, L1: FloatArray, rank: int, where: str) -> str:
        """What a singular output map is, in the words of both checks of it."""
        return f"the output map is singular {where} (L1 = {np.round(L1, 4).tolist()} has rank {rank} < {self.r})"

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        """Validate the law's own parameters and build its state."""

    def known_part(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """``M`` of eq. (13): the part of ``(B0 - B) qdd - C qd - Fv qd - g`` the sliding mode
        laws cancel: the given constant, else the nominal model's ``-h_hat(q, qd)``."""
        if self._M is not None:
            return self._M
        return -self.nominal.nonlinear_effects(q, v)  # type: ignore[union-attr]

    def _pseudo_inverse(self, L1: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """``G^+ = G^T (G G^T)^-1`` with ``G = L1 B0^-1`` (9), and the null-space projector;
        for one ``L1`` (r, n) or a stack (B, r, n), with ``B0`` shared or per rollout."""
        G = L1 @ self._B0_inv
        Gt = _transpose(G)
        try:
            G_pinv = Gt @ np.linalg.inv(G @ Gt)
        except np.linalg.LinAlgError:
            first = L1 if L1.ndim == 2 else L1[0]
            problem = self._singular(first, int(np.linalg.matrix_rank(first)), "here")
            raise InputError(f"{problem}: start the arm away from the singularity") from None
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
        if self._following is not None:  # B0(q) = c M_hat(q) at this sample, and G^+ of (9) with it
            self.B0 = self._following.at(self.nominal, q)  # type: ignore[arg-type]
            self._B0_inv = np.linalg.inv(self.B0)
            if self._constant_map:
                self._G_pinv, self._null = self._pseudo_inverse(self._L1_map)
        fast = self._fast
        if fast is not None:  # Z = L q: L1 = L constant, L2 qd = 0 (eqs. 6-7)
            L1, L2qd = self._L1_const, self._no_drift
            Z, Zd = (q, v) if fast == "identity" else (matvec(L1, q), matvec(L1, v))
        else:  # the output map on each rollout's nominal model
            Z, L1, L2qd = self.nominal.output_terms(self.output, q, v)  # type: ignore[union-attr]
            Zd = matvec(L1, v)
        # Ferrara & Magnani (2007) eq. (10): e = Z - Z_r (actual minus reference); on continuous
        # joints wrapped to (-pi, pi] (the angle Z and an unwrapped reference may differ by 2 pi)
        e = Z - r if self._wrap is None else -self._wrap(r, q)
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
    needs_full_rank = False
    description = "Ferrara & Magnani (2007) classical inverse dynamics on the nominal model, eqs. (3)-(5)"
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": PAPER_SETS["inverse-dynamics"]}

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
        return np.zeros(x[1].shape)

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


@dataclass(frozen=True, eq=False)
class SurfaceParams(FerraraParams):
    """The sliding manifold ``S = T x = T1 int(e) + T2 e + T3 ed`` (15) (the paper's
    ``T = [I I I]``; None: designed, ``S = (d/dt + lambda)^2 int(e)`` at the PID's pole), each
    ``Ti`` a positive scalar or one value per output; the known part ``M`` of eq. (13) the
    law cancels; the output error the design aims at.
    """

    T1: Any = None  # [1/s^2]
    T2: Any = None  # [1/s]
    T3: Any = None  # [1]
    # [N m] the known part of eq. (13): "nominal" (the default): the nominal model's
    # non-inertial torques -h_hat(q, qd) each sample; a constant vector (the paper's
    # (100, 100) N m for its arm: PAPER_M); or "none" (the paper's second order law)
    M: Any = "nominal"
    tolerance: float = 1e-2  # [output unit] the output error the design holds S for (after reaching)

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("T1", "T2", "T3"):
            if getattr(self, name) is None:
                continue
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise GainError(f"gain {name} must be finite and positive, got {value.tolist()}")
        if isinstance(self.M, str) and self.M not in ("nominal", "none"):
            raise GainError(f"M must be a vector of torques, 'nominal' or 'none', got {self.M!r}")
        if not isinstance(self.M, str) and not np.all(np.isfinite(floats("M", self.M))):
            raise GainError(f"M must be finite torques, got {np.asarray(self.M).tolist()}")
        object.__setattr__(self, "tolerance", positive_gain("tolerance", self.tolerance))


@dataclass(frozen=True, eq=False)
class FOSMCParams(SurfaceParams):
    """First order sliding mode, eq. (16) (gains: None = designed, condition (17))."""

    rho: Any = None  # [1] gain of the discontinuous term, condition (17); the paper's 10
    Gamma_s: Any = None  # [1/s] linear feedback of S; paper diag(5, 10)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.rho is not None:
            object.__setattr__(self, "rho", positive_gain("rho", self.rho))
        if self.Gamma_s is not None:
            _check_gain_or_paper("Gamma_s", self.Gamma_s)


class FirstOrderSMC(CompensatedInverseDynamics):
    """Ferrara & Magnani eq. (16): first order sliding mode on ``S = T x`` (it chatters)."""

    robust = True

    name = "fosmc"
    description = "Ferrara & Magnani (2007) first-order sliding mode, eq. (16)"
    Params = FOSMCParams
    params: FOSMCParams
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": PAPER_SETS["fosmc"]}

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        p, g = self.params, self.gains
        self._T = g["T"]
        self._Gamma = g["Gamma_s"]
        if isinstance(p.M, str) and p.M == "none":
            self._M = np.zeros((self.n, 1))
        T3 = self._T[2]
        self._rho_T3, self._Gamma_T3 = g["rho"] / T3, self._Gamma / T3
        # a constant M on a constant map: its cancellation -L1 B0^-1 M of (16) once
        constant = self._M is not None and self._fast and type(self).known_part is CompensatedInverseDynamics.known_part
        constant = constant and self._following is None  # B0^-1 M changes with q where B0 follows it
        self._cancel = (
            -matvec(self._L1_const, matvec(self._B0_inv, self._M)) if constant and self._M is not None else None
        )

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


@dataclass(frozen=True, eq=False)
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
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": PAPER_SETS["fosmc-smooth"]}

    def switch(self, t: float, y: Any) -> Any:
        return y / (np.abs(y) + self.params.alpha * float(np.exp(-self.params.beta * t)))


@dataclass(frozen=True, eq=False)
class SOSMCParams(SurfaceParams):
    """The sub-optimal second order algorithm, eqs. (18)-(21).

    Convergence needs ``V_M > max(F_bar / alpha*, 4 F_bar / (3 - alpha*))`` with ``F_bar`` a
    bound of ``|F_i|`` in (21) (the part of ``d^2 S / dt^2`` that the law does not set).
    None: designed (:func:`design_gains`, ``F_bar`` from the declared bounds). The paper
    leaves both open; its set (``gains="paper"``) takes the reproduction's ``alpha* = 0.5``
    and ``V_M = 400``, which satisfy it for ``F_bar <= 200`` (then
    ``max(2 F_bar, 1.6 F_bar) = 400``), above what the paper's experiment needs: the load's
    gravity and inertia seen through ``L1 B0^-1`` vary at a few tens of rad/s^3.
    """

    V_M: Any = None  # [rad/s^3] amplitude of eta = d(nu2)/dt
    alpha_star: Any = None  # in (0, 1]: the reduced gain while y1 moves away from y1M / 2

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.V_M is not None:
            object.__setattr__(self, "V_M", positive_gain("V_M", self.V_M))
        if self.alpha_star is not None:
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
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": PAPER_SETS["sosmc"]}

    def setup_law(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        p, g, r = self.params, self.gains, self.r
        self._T = g["T"]
        self._integrator = SubOptimal((r, self.size), g["V_M"], g["alpha_star"])
        self._cancels = not (isinstance(p.M, str) and p.M == "none")  # the paper's law cancels none

    def nu2(
        self, t: float, x: tuple[FloatArray, FloatArray, FloatArray], L1: FloatArray, L2qd: FloatArray
    ) -> FloatArray:
        S = self.surface(x, self._T)
        nu = self._integrator.step(S, self.dt)
        if not self._cancels:  # eqs. (19)-(21): nu2 = int(eta) alone
            return nu
        # the known part cancelled as in (16), so that F of (21) carries only the unknown dM
        M = self._known = self.known_part(self._q, self._v)
        return nu - matvec(L1, matvec(self._B0_inv, M)) - L2qd  # type: ignore[no-any-return]


def _known_vector(M: Any, n: int) -> FloatArray | None:
    """A constant known part as an (n, 1) column, or None for the nominal model's (or none)."""
    if M is None or isinstance(M, str):
        return None
    return vector("M", M, n).reshape(n, 1)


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
        """Advance one sample of ``dt`` [s] with the new ``y1``: update the extrema, then
        integrate ``eta``; returns ``nu`` after the step."""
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
