"""Random spatial arms: seeded serial chains nobody tuned a law for.

:func:`random_arm` draws a serial chain of revolute joints from a seed, writes it as URDF
(through :mod:`smcpin.chain`, so it is a chain like any other) and loads it. The same seed
gives the same URDF text byte for byte, so an arm a law failed on can be named by its seed.

What is drawn, per arm (``numpy.random.default_rng``, the number of joints from the seed,
everything else from ``(seed, n)``, so the ``n``-joint arm of a seed is one arm whatever
range ``n`` was drawn from):

- the number of joints ``n``, uniformly in :data:`JOINTS` (or given);
- each joint's axis, uniformly among ``+-x``, ``+-y``, ``+-z`` of its frame (the links lie
  along ``x`` at ``q = 0``: an ``x`` axis rolls the link, ``y`` pitches it, ``z`` yaws it),
  all drawn again until at least one axis is vertical (``+-z``, a yaw) and one a
  horizontal pitch (``+-y``), so the arm moves in three dimensions and gravity loads it (a
  yaw and a roll alone would sweep a horizontal plane, unloaded), and no two ``x`` axes
  follow each other (two roll joints in a row turn about one line: one joint twice). A
  first axis about which gravity gives no torque (``+-z``) is kept: that joint's limit
  comes from the inertia it moves, and the floor;
- each link's mass log-uniformly over :data:`MASS_RANGE` and its length over
  :data:`LENGTH_RANGE` (a decade each), rounded to 4 significant digits.

The effort limits (``<limit effort=...>``) follow from the arm: each joint's is
:data:`MARGIN` (``margin``) times the largest ``|torque|`` the robot's default reference
(:meth:`smcpin.Robot.default_reference`) asks of it with a point payload of
:data:`PAYLOAD_FRACTION` of the arm's mass at the tip (``pinocchio.rnea`` every
:data:`SAMPLE_DT` along the references of :data:`REFERENCE_DURATIONS`, plus the URDF's
friction), at least :data:`EFFORT_FLOOR_FRACTION` of the arm's largest limit and
:data:`EFFORT_FLOOR`, rounded up to 3 significant digits.

The arm is a :class:`smcpin.chain.ChainSpec` and its :attr:`~smcpin.Robot.spec` a chain's:
a saved run rebuilds it, name and all, by drawing it again from the seed its spec records.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import numbers
import os
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from smcpin import chain as _chain
from smcpin._io import make_folder, write_text_atomic
from smcpin._validate import check_seed, finite_float
from smcpin.bounds import DEFAULT_PAYLOAD_FRACTION
from smcpin.errors import InputError, URDFError
from smcpin.friction import friction_torque
from smcpin.robots import GENTLE_MOVE, Robot, load_urdf
from smcpin.simulate import DEFAULT_DURATION
from smcpin.uncertainty import Payload, true_model

FloatArray = NDArray[np.float64]

#: the range of the number of joints drawn (both ends included): two joints is the fewest
#: that hold a vertical and a horizontal axis; twelve is past any industrial arm's seven
JOINTS = (2, 12)
#: effort limit over the largest torque the default reference needs: a motor sized at twice
#: its load's peak leaves a law room to correct errors (the usual factor for servo sizing)
MARGIN = 2.0
#: the payload at the tip the limits are sized for, as a fraction of the arm's mass: the
#: default set's (:data:`smcpin.bounds.DEFAULT_PAYLOAD_FRACTION`, 20 %: a light arm's rated
#: payload, a cobot's is some 20-30 % of its own mass)
PAYLOAD_FRACTION = DEFAULT_PAYLOAD_FRACTION
#: [kg] a link's mass is drawn log-uniformly over this decade
MASS_RANGE = (0.2, 2.0)
#: [m] a link's length is drawn log-uniformly over this decade
LENGTH_RANGE = (0.05, 0.5)
#: [m] the links' cylinder radius (:class:`smcpin.chain.ChainSpec`'s default)
RADIUS = 0.02
#: [m/s^2] gravity along -z, as :func:`smcpin.make_chain` loads a chain
GRAVITY = 9.81
#: [s] the run durations whose default reference the limits cover: 1 s (2 x GENTLE_MOVE), the
#: shortest run whose move is taken in full (:data:`smcpin.robots.GENTLE_MOVE`), asks the most (a shorter
#: run keeps its peak acceleration over a smaller move, a longer one is slower); 2 s is the
#: default run (:data:`smcpin.simulate.DEFAULT_DURATION`), 0.5 s a shortened one
REFERENCE_DURATIONS = (GENTLE_MOVE, 2 * GENTLE_MOVE, DEFAULT_DURATION)
#: [s] the reference is sampled this often (the laws' default control period)
SAMPLE_DT = 1e-3
#: the least effort limit, as a fraction of the arm's largest: a joint the reference hardly
#: loads (a yaw base, a roll joint) keeps a motor a law can still act with
EFFORT_FLOOR_FRACTION = 0.05
#: [N m] the least effort limit of any joint, however small the arm
EFFORT_FLOOR = 0.01

#: the six joint axes drawn from, in each joint's frame (the links lie along x)
AXES = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])


def random_arm(
    seed: int,
    *,
    joints: tuple[int, int] | int = JOINTS,
    margin: float = MARGIN,
    folder: str | os.PathLike[str] | None = None,
) -> Robot:
    """The random arm of ``seed``, written as URDF and loaded.

    Args:
        seed: a non-negative integer; the same seed (and ``joints``, ``margin``) gives the
            same arm and the same URDF bytes.
        joints: the number of revolute joints, or a range ``(low, high)`` (both included)
            it is drawn from uniformly; at least 2.
        margin: each joint's effort limit over the largest torque the default reference
            needs with a payload of :data:`PAYLOAD_FRACTION` of the arm's mass at the tip
            (>= 1; default :data:`MARGIN`).
        folder: where ``random-<seed>.urdf`` is written; None: a per-user cache, as
            :func:`smcpin.chain.write_chain` writes chains.

    Returns:
        A :class:`~smcpin.Robot` named ``random-<seed>``, its end effector the ``tip``
        frame, its start configuration that of :func:`smcpin.make_chain`'s spatial chains.

    Raises:
        InputError: a seed, ``joints``, ``margin`` or ``folder`` that cannot be used.
    """
    spec, info = _draw(seed, joints, margin)
    path = _write(info["seed"], _urdf(spec, info), folder)
    robot = load_urdf(
        path,
        gravity=GRAVITY,
        end_effector="tip",
        q_start=start_configuration(spec.n),
        name=f"random-{info['seed']}",
        spec={"kind": "chain", "chain": _chain.spec_to_dict(spec), "random": info},
        description=(
            f"random {spec.n}-joint spatial arm (seed {info['seed']}), effort limits {info['margin']:g}x the default "
            f"reference's torques with a {PAYLOAD_FRACTION:.0%} payload"
        ),
    )
    return robot


def random_arm_spec(seed: int, *, joints: tuple[int, int] | int = JOINTS, margin: float = MARGIN) -> _chain.ChainSpec:
    """The :class:`~smcpin.chain.ChainSpec` of the random arm of ``seed`` (arguments as
    :func:`random_arm`'s): axes, masses and lengths drawn, effort limits sized."""
    return _draw(seed, joints, margin)[0]


def random_arm_urdf(seed: int, *, joints: tuple[int, int] | int = JOINTS, margin: float = MARGIN) -> str:
    """The URDF text of the random arm of ``seed`` (arguments as :func:`random_arm`'s): the
    chain's, named ``random-<seed>``, with a comment saying how it was drawn."""
    return _urdf(*_draw(seed, joints, margin))


def write_random_arm(
    seed: int,
    folder: str | os.PathLike[str] | None = None,
    *,
    joints: tuple[int, int] | int = JOINTS,
    margin: float = MARGIN,
) -> Path:
    """Write the random arm's URDF (atomically) and return its path: ``random-<seed>.urdf``
    in ``folder`` (created, not its parents; a file of that name with other text is
    replaced), else ``random-<seed>_<digest>.urdf`` in the per-user chain cache."""
    spec, info = _draw(seed, joints, margin)
    return _write(info["seed"], _urdf(spec, info), folder)


def start_configuration(n: int) -> FloatArray:
    """The start of an ``n``-joint random arm [rad]: :func:`smcpin.make_chain`'s for a
    spatial chain (0 on every third joint from the first, 0.4 on the others), so a saved run
    rebuilt from the chain spec starts where it did."""
    return np.where(np.arange(n) % 3 == 0, 0.0, 0.4)


def needed_torque(model: pin.Model, q_start: FloatArray) -> FloatArray:
    """The largest ``|torque|`` [N m] per joint the default reference from ``q_start`` needs
    on ``model`` (a chain's, carrying its payload already; its configuration is its joint
    angles): inverse dynamics (``pinocchio.rnea``) plus
    the URDF friction every :data:`SAMPLE_DT` along the reference of each of
    :data:`REFERENCE_DURATIONS`, and gravity plus Coulomb friction held at each of those
    positions (what an ever slower run needs)."""
    robot = Robot("random arm", model, pin.GeometryModel(), pin.GeometryModel(), Path("random arm"), q_start=q_start)
    data = model.createData()
    damping, coulomb = np.array(model.damping, dtype=float), np.array(model.friction, dtype=float)
    need = np.zeros(model.nv)
    for duration in REFERENCE_DURATIONS:
        samples = robot.default_reference(duration).evaluate(np.arange(round(duration / SAMPLE_DT) + 1) * SAMPLE_DT)
        for q, v, a in zip(samples.position, samples.velocity, samples.acceleration, strict=True):
            tau = pin.rnea(model, data, q, v, a) + friction_torque(v, damping, coulomb)
            held = np.abs(pin.computeGeneralizedGravity(model, data, q)) + coulomb
            need = np.maximum(need, np.maximum(np.abs(tau), held))
    return need


def _draw(seed: Any, joints: Any, margin: Any) -> tuple[_chain.ChainSpec, dict[str, Any]]:
    """The validated arguments, the arm drawn and its limits sized."""
    seed = check_seed(seed)
    low, high = _joint_range(joints)
    margin = finite_float("margin", margin)
    if margin < 1:
        raise InputError(f"margin must be at least 1 (an effort limit over the torque needed), got {margin:g}")
    n = low if low == high else int(np.random.default_rng(seed).integers(low, high + 1))
    rng = np.random.default_rng((seed, n))
    while True:  # a yaw and a pitch axis, no two roll axes in a row (one line)
        axes = AXES[rng.integers(0, len(AXES), size=n)]
        yaw, pitch, roll = (np.abs(axes[:, k]) == 1.0 for k in (2, 1, 0))
        if yaw.any() and pitch.any() and not (roll[1:] & roll[:-1]).any():
            break
    masses = [_significant(x, 4) for x in _log_uniform(rng, MASS_RANGE, n)]
    lengths = [_significant(x, 4) for x in _log_uniform(rng, LENGTH_RANGE, n)]
    spec = _chain.ChainSpec(n=n, planar=False, masses=masses, lengths=lengths, radius=RADIUS, axes=axes.tolist())
    model = pin.buildModelFromXML(_chain.chain_urdf(spec))
    model.gravity.linear = np.array([0.0, 0.0, -GRAVITY])
    loaded = true_model(model, [Payload(PAYLOAD_FRACTION * sum(masses), frame="tip")])
    sized = margin * needed_torque(loaded, start_configuration(n))
    floor = max(EFFORT_FLOOR_FRACTION * float(sized.max()), EFFORT_FLOOR)
    effort = [_round_up(max(float(x), floor), 3) for x in sized]
    info = {"seed": seed, "joints": [low, high], "margin": margin}
    return dataclasses.replace(spec, effort=effort), info


def _joint_range(joints: Any) -> tuple[int, int]:
    """``joints`` as a range ``(low, high)`` of joint counts, checked."""
    from smcpin.limits import check

    def count(x: Any) -> bool:
        return isinstance(x, numbers.Integral) and not isinstance(x, bool)

    if count(joints):
        low = high = int(joints)
    elif isinstance(joints, tuple | list) and len(joints) == 2 and all(count(x) for x in joints):
        low, high = int(joints[0]), int(joints[1])
    else:
        raise InputError(
            f"joints must be a number of joints or a range (low, high) of two integers, got {str(joints)[:60]}"
        )
    if low < 2:
        raise InputError(f"a random arm needs at least 2 joints (a vertical axis and a horizontal one), got {low}")
    if low > high:
        raise InputError(f"joints range ({low}, {high}) is empty: expected low <= high")
    check("dof", high, f"random arm of up to {high} joints")
    return low, high


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float], n: int) -> FloatArray:
    return np.exp(rng.uniform(math.log(bounds[0]), math.log(bounds[1]), size=n))  # type: ignore[no-any-return]


def _significant(x: float, digits: int) -> float:
    """``x`` rounded to ``digits`` significant digits."""
    return float(f"{x:.{digits}g}")


def _round_up(x: float, digits: int) -> float:
    """The least number of ``digits`` significant digits that is at least ``x`` (> 0)."""
    step = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    value = _significant(math.ceil(x / step - 1e-9) * step, digits)
    return value if value >= x else _significant(value + step, digits)


def _urdf(spec: _chain.ChainSpec, info: dict[str, Any]) -> str:
    """The chain's URDF text, named ``random-<seed>``, a comment after the declaration."""
    text = _chain.chain_urdf(spec)
    old = f'<robot name="chain{spec.n}_spatial">'
    if old not in text:  # pragma: no cover - smcpin.chain names its robots so
        raise URDFError(f"the generated chain's URDF has no {old}")
    low, high = info["joints"]
    drawn = f"{spec.n} joints" if low == high else f"{spec.n} joints drawn from {low}-{high}"
    comment = (
        f"<!-- smcpin.random_arms: seed {info['seed']}, {drawn}; effort limits {info['margin']:g}x the default "
        f"reference's torques with a {PAYLOAD_FRACTION:.0%} payload at the tip -->\n"
    )
    head, sep, body = text.partition("?>\n")
    return head + sep + comment + body.replace(old, f'<robot name="random-{info["seed"]}">', 1)


def _write(seed: int, text: str, folder: str | os.PathLike[str] | None) -> Path:
    """Write ``text`` (when the file does not hold it already) and return its path."""
    if folder is None:
        path = _chain.cache_folder() / f"random-{seed}_{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    else:
        if not isinstance(folder, str | os.PathLike):
            raise InputError(f"folder must be a path (or None: the cache), got {type(folder).__name__}")
        path = make_folder(folder) / f"random-{seed}.urdf"
    data = text.encode("utf-8")
    if not (path.is_file() and path.read_bytes() == data):
        write_text_atomic(path, text)
    return path
