"""What the papers' design rules share: the reference's states, the declared set of true
arms, a constant inertia for a time-delay or compensated-inverse-dynamics law, and the
disturbance a constant inertia leaves along the reference.

Design rules see the nominal model, the reference and the declared bounds
(:class:`smcpin.Bounds`, ``nominal.bounds``), never the true plant: a payload bound at a
frame becomes a copy of the nominal model carrying that mass (a heavier arm), mass and
length error bounds scale the rigid-body terms by :meth:`~smcpin.Bounds.inertia_range`.
Each law's own rule (its paper's condition) lives next to the law.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smcpin.certificate import unmet
from smcpin.errors import DesignWarning
from smcpin.nominal import NominalModel
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]

#: reference samples a design looks at (evenly spaced over the run)
DESIGN_SAMPLES = 51
#: the designed closed-loop pole [rad/s] times the control period: 20 rad/s at 1 ms (Lee's
#: double pole at -20 at its 1 ms period), a fiftieth of the sampling rate
POLE_X_DT = 0.02
#: the largest eigenvalue of M^-1 J the inertia design allows: above 1 a time-delay
#: estimate's error alternates sign each sample, by at most half its size at 1.5
EIGENVALUE_CAP = 1.5
#: a designed inertia whose worst contraction exceeds this warns (DesignWarning): the
#: disturbance estimate then takes tens of samples to settle after a change
SLOW_CONTRACTION = 0.95


def designed_pole(dt: float) -> float:
    """The closed-loop pole a design places [rad/s]: ``POLE_X_DT / dt``."""
    return POLE_X_DT / float(dt)


@dataclass(frozen=True)
class States:
    """The reference's states a design looks at, in joint coordinates.

    ``joint`` is False where the reference is not in joint coordinates (a task-space
    output): then the start configuration at rest is the only state.
    """

    q: list[FloatArray]
    v: FloatArray  # (k, nv)
    a: FloatArray  # (k, nv)
    jerk: FloatArray  # (k, nv)
    time: FloatArray  # (k,)
    joint: bool
    #: (k, nv): near each state, the largest change of the reference's acceleration from one
    #: reference sample to the next (the first from rest: a run starts from a held arm)
    step: FloatArray


def reference_states(
    nominal: NominalModel, reference: ReferenceSamples, samples: int = DESIGN_SAMPLES, *, joint: bool = True
) -> States:
    """``samples`` states evenly spaced along a joint-space reference (continuous joints
    converted), or the start configuration at rest for any other output (``joint`` false: a
    law tracking a task-space output, whose reference may have as many channels as joints)."""
    position = reference.position
    if joint and position.ndim == 2 and position.shape[1] == nominal.nv and len(position):
        index = np.unique(np.linspace(0, len(position) - 1, min(samples, len(position))).round().astype(int))
        acc = np.asarray(reference.acceleration, dtype=float)
        steps = np.diff(acc, axis=0, prepend=np.zeros((1, acc.shape[1])))
        size = np.linalg.norm(steps, axis=1)
        edges = np.concatenate([[0], (index[:-1] + index[1:]) // 2 + 1, [len(acc)]])
        step = np.array([steps[lo + int(size[lo:hi].argmax())] for lo, hi in itertools.pairwise(edges)])
        return States(
            q=[nominal.configuration(position[k]) for k in index],
            v=np.asarray(reference.velocity[index], dtype=float),
            a=acc[index],
            jerk=np.asarray(reference.jerk[index], dtype=float),
            time=np.asarray(reference.time[index], dtype=float),
            joint=True,
            step=step,
        )
    zero = np.zeros((1, nominal.nv))
    return States(q=[nominal.q_start], v=zero, a=zero, jerk=zero, time=np.zeros(1), joint=False, step=zero)


def declared_bounds(nominal: NominalModel) -> Any:
    """The bounds a design assumes: those declared (``nominal.bounds``), else the default
    set of :func:`smcpin.bounds.default_bounds` (nothing declared is not an exact model:
    ``Bounds()`` declares one)."""
    from dataclasses import replace

    from smcpin.bounds import default_bounds
    from smcpin.robots import default_end_effector

    if nominal.bounds is not None:
        return nominal.bounds
    bounds = default_bounds(nominal.model)
    # a nominal model made without an end effector: the payload at the frame farthest down the arm
    return bounds if nominal.end_effector else replace(bounds, frame=default_end_effector(nominal.model))


#: per-link corners of the declared set a design draws beside the uniform ones (ours): the
#: length errors move the links' centres of mass and the joints they carry, so a true arm
#: whose links err each its own way can lie outside the uniformly scaled ones
CORNER_DRAWS = 6


def true_arms(nominal: NominalModel, model: Any) -> list[tuple[Any, float]]:
    """The corners of the declared set of true arms for one nominal model: ``(model, k)``
    pairs whose rigid-body terms times ``k`` are true arms of the set: the nominal model
    scaled by the least and the most of :meth:`Bounds.inertia_range` (exact for mass errors),
    and ``CORNER_DRAWS`` arms whose links each take a corner of their mass and length bounds
    (``true = nominal / (1 - error)`` per link, signs drawn with a fixed seed); each also
    carrying the payload bound where one is declared."""
    from smcpin.robots import link_joints

    bounds = declared_bounds(nominal)
    shrink, grow = bounds.inertia_range()
    models = [(model, k) for k in sorted({shrink, grow})]
    if bounds.mass_error > 0 or bounds.length_error > 0:
        links = len(link_joints(model))
        rng = np.random.default_rng(0)
        for _ in range(CORNER_DRAWS):
            e_m = bounds.mass_error * rng.choice((-1.0, 1.0), links)
            e_l = bounds.length_error * rng.choice((-1.0, 1.0), links)
            # nominal_model gives (1 - x) times its model: x = 1 - 1 / (1 - e) undoes nominal = (1 - e) true
            models.append((nominal.with_link_errors(model, 1.0 - 1.0 / (1.0 - e_m), 1.0 - 1.0 / (1.0 - e_l)), 1.0))
    if bounds.payload > 0:
        models += [(nominal.with_payload(m, bounds.payload, bounds.frame), k) for m, k in models]
    return models


def _inertias(
    nominal: NominalModel, model: Any, data: Any, configurations: list[FloatArray]
) -> tuple[list[Any], list[list[Any]]]:
    """The nominal M at each configuration, and the true M there on each corner of the
    declared set (:func:`true_arms`)."""
    import pinocchio as pin

    from smcpin.columns import symmetric

    Ms = [symmetric(pin.crba(model, data, q)) for q in configurations]
    corners = []
    for true_model, k in true_arms(nominal, model):
        if true_model is model:
            corners.append([k * M for M in Ms])
            continue
        d = true_model.createData()
        corners.append([k * symmetric(pin.crba(true_model, d, q)) for q in configurations])
    return Ms, corners


def _pencil(J: Any, corners: list[list[Any]]) -> tuple[float, float]:
    """The least and the largest eigenvalue of ``M_true^-1 J`` over the configurations and
    the corners of the declared set (``corners``: the true M at each configuration, per
    corner). ``J``: one constant ``(n, n)``, or one per configuration ``(k, n, n)`` (a
    configuration-dependent inertia)."""
    from scipy.linalg import eigh

    lo, hi = math.inf, -math.inf
    for Ms in corners:
        Js = J if np.ndim(J) == 3 else [J] * len(Ms)
        for Jk, M in zip(Js, Ms, strict=True):
            w = eigh(Jk, M, eigvals_only=True)
            lo, hi = min(lo, float(w[0])), max(hi, float(w[-1]))
    return lo, hi


def gain_range(
    nominal: NominalModel, model: Any, data: Any, J: Any, configurations: list[FloatArray]
) -> tuple[float, float]:
    """The range ``[lo, hi]`` of the eigenvalues of ``M^-1 J`` over ``configurations`` and the
    declared set of true arms about one nominal ``model``, for a constant inertia ``J`` (or a
    :class:`ConfigurationInertia`): how much of an acceleration a law commands through ``J``
    the plant gives, at least and at most."""

    _, corners = _inertias(nominal, model, data, configurations)
    if isinstance(J, ConfigurationInertia):
        J = J.matrices(model, configurations)
    return _pencil(J, corners)


@dataclass(frozen=True, eq=False)
class ConfigurationInertia:
    """An inertia that follows the configuration: ``J(q) = c M_hat(q)``, the nominal model's
    mass matrix at the measured ``q`` times a designed scale ``c`` (one per distinct nominal
    model, in the order :meth:`NominalModel.per_model` visits them). A time-delay estimate
    through it contracts by ``||I - c M^-1 M_hat||``, which the declared mass and length
    bounds and the payload bound bound on any arm, however its inertia varies along the
    motion (where no constant one can)."""

    scales: tuple[float, ...]
    models: tuple[Any, ...]  # the nominal models, by which the design's helpers find theirs
    #: the scale of each rollout, ``(B, 1, 1)``, where the nominal models' scales differ (else None)
    per_rollout: FloatArray | None = None

    @classmethod
    def of(cls, nominal: NominalModel, scales: tuple[float, ...]) -> ConfigurationInertia:
        """The inertia of ``scales``, one per distinct nominal model of ``nominal``."""
        per_rollout = None
        if len(scales) > 1:
            per_rollout = np.empty((nominal.size, 1, 1))
            for c, group in zip(scales, nominal.groups, strict=True):
                per_rollout[group] = c
        return cls(scales, tuple(nominal.models[g[0]] for g in nominal.groups), per_rollout)

    def matrices(self, model: Any, configurations: list[FloatArray]) -> FloatArray:
        """``J(q)`` at each of ``configurations`` for one of the nominal models: ``(k, n, n)``."""
        import pinocchio as pin

        from smcpin.columns import symmetric

        c = self.scales[next(i for i, m in enumerate(self.models) if m is model)]
        data = model.createData()
        return np.array([c * symmetric(pin.crba(model, data, q)) for q in configurations])

    def at(self, nominal: NominalModel, q: FloatArray) -> FloatArray:
        """``J(q)`` of each column of ``q`` ``(nq, B)``: ``(B, nv, nv)``."""
        M = nominal.mass_matrix(q)
        return (self.scales[0] if self.per_rollout is None else self.per_rollout) * M  # type: ignore[no-any-return]


def design_inertia(
    nominal: NominalModel,
    reference: ReferenceSamples,
    what: str = "J_N",
    *,
    configuration: bool = False,
    joint: bool = True,
) -> tuple[Any, dict[str, Any]]:
    """A constant inertia ``J`` for a law that divides the plant's answer by it (Lee's
    time-delay estimate (19), Ferrara & Magnani's ``B0``), designed for the arm, its
    reference and the declared bounds (``nominal.bounds``).

    A law that commands an acceleration through a constant ``J`` gets ``M(q)^-1 J`` times
    it from the plant; a time-delay estimate's error is multiplied each sample by
    ``I - M(q)^-1 J``, so it converges where that map's spectral radius, the contraction,
    is below 1: where every eigenvalue ``lambda`` of ``M^-1 J`` (those of the pencil
    ``(J, M)``, real and positive) lies in ``(0, 2)``; below 1 the error decays without
    changing sign, above it it alternates sign each sample. For a candidate ``J`` (the
    nominal M at the start configuration, or averaged along the reference) the
    eigenvalues of ``(J, M)`` over the reference's configurations and the declared set of
    true arms lie in ``[lo, hi]``: a payload up to the bound at its frame makes M larger
    (``lo`` from that model), the mass and length error bounds scale M by
    :meth:`Bounds.inertia_range`. Then ``J = c J_candidate`` with
    ``c = min(2 / (lo + hi), EIGENVALUE_CAP / hi)``: the eigenvalues centred on 1 where
    their spread allows, else capped at 1.5, with the worst contraction
    ``rho = max(1 - c lo, c hi - 1)`` (< 1 for any positive definite candidate); the
    candidate with the smaller ``rho`` is kept, and a ``rho`` above ``SLOW_CONTRACTION``
    warns. The cap is measured: with eigenvalues up to 2 the command chattered on the UR10
    and four arms of ``smcpin matrix`` failed; capped at 1 (the monotone rule) Kinova's
    estimate converged too slowly (contraction 0.95, 1.2e-2 rad of error); at 1.5 both
    pass. The bounds are exact for mass errors and payloads (each link's inertia scales, so
    the true M lies between the scaled nominal ones); the length errors' shift of the
    centres of mass makes their part an approximation.

    With ``configuration`` (a law that can take it), where neither constant candidate
    contracts within ``SLOW_CONTRACTION`` (an arm whose inertia varies along the motion
    more than one constant can follow), the inertia follows the configuration,
    ``J(q) = c M_hat(q)`` (:class:`ConfigurationInertia`, ours): its pencil with the true M
    is bounded by the declared set alone, ``[1 / grow, 1 / shrink]`` and the payload's share,
    on any arm; it is kept where its contraction is the smaller.

    Returns ``J`` (``(n, n)``, ``(B, n, n)`` with a nominal model per rollout, or a
    :class:`ConfigurationInertia`) and the design's record: the candidate, the scale, the
    contraction and ``[lo, hi] * c``.
    """
    import pinocchio as pin

    from smcpin.columns import symmetric

    configurations = reference_states(nominal, reference, joint=joint).q

    said = {
        "start": "at the start",
        "mean": "averaged along the reference",
        "configuration": "at the measured configuration, each sample (ours: no constant one contracts "
        f"within {SLOW_CONTRACTION} here)",
    }

    seen: dict[int, tuple[list[Any], list[list[Any]]]] = {}  # each model's inertias, for both passes

    def design(model: Any, data: Any, bases: tuple[str, ...]) -> tuple[Any, dict[str, Any]]:
        if id(model) not in seen:
            seen[id(model)] = _inertias(nominal, model, data, configurations)
        Ms, corners = seen[id(model)]
        candidates = {
            "start": lambda: symmetric(pin.crba(model, data, nominal.q_start)),
            "mean": lambda: np.mean(Ms, axis=0),
            "configuration": lambda: np.array(Ms),  # J(q_k) = M_hat(q_k) where the pencil is taken
        }
        best: tuple[float, str, float, float, float, Any] | None = None
        for base in bases:
            J = candidates[base]()
            lo, hi = _pencil(J, corners)
            c = min(2.0 / (lo + hi), EIGENVALUE_CAP / hi)
            rho = max(1.0 - c * lo, c * hi - 1.0)
            if best is None or rho < best[0]:
                best = (rho, base, c, lo, hi, J)
        assert best is not None
        rho, base, c, lo, hi, J = best
        record = {
            what: f"{c:.4g} x the nominal M {said[base]}",
            "base": base,
            "scale": c,
            "contraction": rho,
            "eigenvalues": [lo * c, hi * c],
            "configurations": len(configurations),
            "condition": f"eigenvalues of M^-1 {what} in (0, {EIGENVALUE_CAP:g}] along the reference and the bounds",
        }
        return (None if base == "configuration" else c * J), record

    per_rollout = nominal.per_model(lambda m, d: design(m, d, ("start", "mean")))
    worst = max(rec["contraction"] for _, rec in per_rollout)
    inertia: Any = None
    if configuration and worst > SLOW_CONTRACTION:  # no constant one contracts well: J(q) = c M_hat(q)
        following = nominal.per_model(lambda m, d: design(m, d, ("configuration",)))
        if max(rec["contraction"] for _, rec in following) < worst:
            per_rollout = following
            inertia = ConfigurationInertia.of(
                nominal, tuple(float(per_rollout[g[0]][1]["scale"]) for g in nominal.groups)
            )
            worst = max(rec["contraction"] for _, rec in per_rollout)
    if worst > SLOW_CONTRACTION:
        warnings.warn(
            f"the {what} design: the worst contraction of I - M^-1 {what} is {worst:.3f} over the reference and "
            f"the declared bounds (it must stay below 1, and converges slowly above {SLOW_CONTRACTION}): "
            + (
                f"the declared bounds are too wide even for a {what} that follows the nominal M(q)"
                if inertia is not None
                else f"the inertia varies too much along this motion for one constant {what}"
            ),
            DesignWarning,
            stacklevel=3,
        )
    records = [rec for _, rec in per_rollout]
    if inertia is None:
        inertia = per_rollout[0][0] if nominal.shared else np.array([J for J, _ in per_rollout])
    return inertia, (records[0] if nominal.shared else {"rollouts": records})


def per_model_inertia(J: Any, nominal: NominalModel) -> list[Any]:
    """A constant inertia ``(n, n)`` or ``(B, n, n)`` as one matrix per distinct nominal
    model, in the order :meth:`NominalModel.per_model` visits them (a
    :class:`ConfigurationInertia` as itself for each)."""
    if isinstance(J, ConfigurationInertia):
        return [J] * len(nominal.groups)
    J = np.asarray(J, dtype=float)
    if J.ndim == 2:
        return [J] * len(nominal.groups)
    return [J[g[0]] for g in nominal.groups]


#: one state of a reference on one corner of the declared set: (qd, tau_rigid, tau_friction)
Need = tuple[FloatArray, FloatArray, FloatArray]


def needed_torques(nominal: NominalModel, reference: ReferenceSamples, *, joint: bool = True) -> list[Need]:
    """The torques a joint-space reference needs on every arm the declared bounds allow: for
    each state of the reference and each corner of the declared set (the payload bound, the
    mass and length error bounds), ``(qd, tau_rigid, tau_friction)``: the inverse dynamics and
    the nominal friction at that speed. Empty for a reference not in joint coordinates."""
    import pinocchio as pin

    states = reference_states(nominal, reference, joint=joint)
    if not states.joint:
        return []
    out: list[Need] = []
    friction = [nominal.friction_torque(v[:, None])[:, 0] for v in states.v]

    def one(model: Any, data: Any) -> None:
        for true_model, k in true_arms(nominal, model):
            d = true_model.createData()
            for q, v, a, f in zip(states.q, states.v, states.a, friction, strict=True):
                out.append((v, k * pin.rnea(true_model, d, q, v, a), f))

    nominal.per_model(one)
    return out


def effort_check(
    nominal: NominalModel,
    reference: ReferenceSamples,
    law: str = "",
    needed: list[Need] | None = None,
    *,
    joint: bool = True,
) -> dict[str, Any]:
    """Whether the URDF's effort limits can drive the reference on every arm the declared
    bounds allow (:func:`needed_torques`, friction included) against each joint's limit. No
    gain can track where the torque it needs is not there. Returns the record (the smallest
    margin, limit over need, per joint; nothing for a reference not in joint coordinates) and
    warns (DesignWarning) where a margin is below 1, naming the joint."""
    needed = needed_torques(nominal, reference, joint=joint) if needed is None else needed
    if not needed:
        return {}
    limit = nominal.effort_limit[:, 0]  # the URDF's, or none where the plant does not saturate
    margins = np.full(nominal.nv, np.inf)
    needs = np.zeros(nominal.nv)
    for _, tau, friction in needed:
        need = np.abs(tau + friction)
        ratio = np.where(need > 0, limit / np.maximum(need, 1e-300), np.inf)
        worse = ratio < margins
        margins[worse], needs[worse] = ratio[worse], need[worse]
    j = int(np.argmin(margins))
    if margins[j] < 1.0:
        warnings.warn(
            f"{law or 'the law'}: {nominal.joint_names[j]} cannot drive this reference within the declared bounds: "
            f"the motion needs {needs[j]:.3g} N m there, its effort limit is {limit[j]:.3g} N m (no gain tracks "
            "without the torque): a slower reference or smaller bounds",
            DesignWarning,
            stacklevel=4,
        )
    return {
        "effort_margin": [float(x) if np.isfinite(x) else None for x in margins],
        "effort_limit": [float(x) if np.isfinite(x) else None for x in limit],
    }


# -- certificates ------------------------------------------------------------------------
#: a premise of a design's error bound: (what it says, whether it holds, the figures)
Premise = tuple[str, bool, str]


def design_premises(record: dict[str, Any]) -> list[Premise]:
    """The premises every designed error bound rests on, checked on the declared set before
    the run, from a rollout's design ``record``: the reference is in joint coordinates (the
    design saw its states), each joint's effort limit can drive it on every sampled corner of the
    declared set (:func:`effort_check`'s margins), and a constant inertia's time-delay
    estimate contracts (:func:`design_inertia`'s contraction below 1)."""
    out: list[Premise] = []
    joint = record.get("joint_reference", False)  # a design that does not say saw no joint reference
    out.append(("the reference is in joint coordinates", bool(joint), "" if joint else "a task-space reference"))
    margins = record.get("effort_margin")
    if margins is not None:
        finite = [m for m in margins if m is not None]
        worst = min(finite) if finite else math.inf
        out.append(
            (
                "the effort limits drive the reference on the declared set's corners (2 uniform, 6 drawn per link)",
                worst >= 1.0,
                f"the smallest margin (limit over need) is {worst:.3g}",
            )
        )
    rho = record.get("contraction")
    if rho is not None:
        out.append(
            (
                "the disturbance estimate contracts (spectral radius of I - M^-1 J below 1) over the reference "
                "and the declared set's corners",
                float(rho) < 1.0,
                f"contraction {float(rho):.3g}",
            )
        )
    return out


def certify(record: dict[str, Any], bound: float | None, premises: list[Premise], rests_on: str) -> None:
    """Record a design's error bound in ``record`` only where every premise holds:
    ``record["error_bound"]`` is the bound or None, and ``record["certificate"]`` says
    ``certified`` (with the bound and what it rests on) or ``void`` (naming the first premise
    that fails). A bound that is not finite is void ("no ball follows")."""
    premises = [*design_premises(record), *premises]
    if bound is None or not math.isfinite(bound):
        premises.append(("the condition leaves a finite ball", False, "no finite bound follows"))
    broken = [p for p in premises if not p[1]]
    status = "void" if broken else "certified"
    record["error_bound"] = float(bound) if status == "certified" and bound is not None else None
    record["certificate"] = {
        "status": status,
        "error_bound": record["error_bound"],
        "rests_on": rests_on,
        "premises": [{"premise": p, "held": held, "figures": fig} for p, held, fig in premises],
        "why": None if not broken else unmet(*broken[0]),
    }
