"""Robots: bundled URDFs, example-robot-data arms, generated chains and URDF files.

Everything goes through one path, :func:`load_urdf`: the URDF is checked with yourdfpy
(so a malformed file gets a clear message), then Pinocchio builds the model and the
visual and collision geometry.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import numbers
import os
import re
import sys
import tempfile
import uuid
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from smcpin import chain as _chain
from smcpin._io import sha256_of
from smcpin._validate import finite_float, floats, vector
from smcpin.errors import (
    GeometryWarning,
    InputError,
    ModelWarning,
    ShapeError,
    UnknownNameError,
    URDFError,
    user_stacklevel,
)
from smcpin.references import CosineRiseHold, CriticallyDampedExponential, Cycloidal, Quintic, Reference

FloatArray = NDArray[np.float64]


def robots_dir() -> Path:
    """Folder holding the bundled URDFs (installed package data, or the source tree)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "robots_data", here.parent / "robots"):
        if (candidate / "lee1991.urdf").is_file():
            return candidate
    raise URDFError(f"the bundled robots are missing (looked in {here / 'robots_data'})")


@dataclass(frozen=True)
class BundledRobot:
    """A robot shipped in ``robots/`` with what its URDF cannot say."""

    name: str
    urdf: str  # file name in robots/
    description: str
    gravity: float  # [m/s^2] along -z
    mimic: bool = False
    end_effector: str = "tip"
    q_start: tuple[float, ...] | None = None  # default initial configuration [rad]
    source: str = ""
    motors: str | None = None  # DC motor table (JSON) in robots/, for actuator="dc-motor"


BUNDLED: dict[str, BundledRobot] = {
    "lee1991": BundledRobot(
        "lee1991",
        "lee1991.urdf",
        "Lee (1991): 2 links, point masses, vertical plane",
        gravity=9.8,
        q_start=(0.0, 0.0),
        source="Lee (1991) section 5, eq. (46)",
    ),
    "lee1991-midmass": BundledRobot(
        "lee1991-midmass",
        "lee1991_midmass.urdf",
        "Lee (1991)'s arm with the point masses at mid-link (the layout that matches its Table 1 torques)",
        gravity=9.8,
        q_start=(0.0, 0.0),
        source="Lee (1991) section 5, Table 1 (see the URDF's header)",
    ),
    "ferrara2007": BundledRobot(
        "ferrara2007",
        "ferrara2007.urdf",
        "Ferrara & Magnani (2007): 2 links with geared motors (mimic rotors), vertical plane",
        gravity=9.81,
        mimic=True,
        q_start=(math.pi / 4, -math.pi / 2),
        source="Ferrara & Magnani (2007) section 5, Table 1",
    ),
    "jezernik1994": BundledRobot(
        "jezernik1994",
        "jezernik1994.urdf",
        "Jezernik, Curk & Harnik (1994): 2-DOF horizontal SCARA with a DC motor per joint",
        gravity=9.81,
        q_start=(0.75, 2.5),
        source="Jezernik, Curk & Harnik (1994) section 5; link and motor data estimated (URDF comment)",
        motors="jezernik1994.motors.json",
    ),
}

#: example-robot-data arms known to have a fixed base, with the joints locked by default.
ERD_ARMS: dict[str, dict[str, Any]] = {
    "panda": {"lock": ("panda_finger_joint1", "panda_finger_joint2"), "end_effector": "panda_hand"},
    "ur3": {"end_effector": "tool0"},
    "ur5": {"end_effector": "tool0"},
    "ur10": {"end_effector": "tool0"},
    "ur3_limited": {"end_effector": "tool0"},
    "ur5_limited": {"end_effector": "tool0"},
    "ur10_limited": {"end_effector": "tool0"},
    "kinova": {"end_effector": "j2s6s200_end_effector"},
    "z1": {"lock": ("jointGripper",)},
    "xarm7": {},
    "double_pendulum": {},
    "double_pendulum_simple": {},
    "asr_twodof": {},
}

#: the bundled robots whose default reference is their paper's motion, the same whatever a
#: run's duration (every other robot's is built to fit the run: Robot.default_reference)
OWN_REFERENCES = ("lee1991", "lee1991-midmass", "jezernik1994", "ferrara2007")
#: [s] the move of a generic arm's default reference that is taken in full: a shorter move
#: (a run shorter than twice this) is smaller, keeping the full move's peak acceleration
GENTLE_MOVE = 0.5


@dataclass
class Robot:
    """A loaded robot: the Pinocchio model of the true arm and its geometry.

    Attributes:
        name: the name it was loaded by (bundled name, example-robot-data name, chain name
            or file path).
        model: the Pinocchio model built from the URDF (gravity set).
        visual_model, collision_model: the Pinocchio geometry models.
        urdf_path: the file the model came from.
        package_dirs: folders searched for ``package://`` meshes.
        q_start: default initial configuration (SRDF reference posture, or the paper's).
        end_effector: name of the frame traced and loaded by default.
        spec: how to load it again (for saved results).
    """

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    urdf_path: Path
    package_dirs: tuple[str, ...] = ()
    q_start: FloatArray = field(default_factory=lambda: np.zeros(0))
    end_effector: str = ""
    spec: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    geometry_error: str = ""
    motors: Path | None = None  # the robot's DC motor table, if it ships one
    #: the sha256 of the URDF file as it was read (a run records it for a file of the
    #: user's: showing the run later can tell the file changed); "" for a Pinocchio model
    urdf_sha256: str = ""

    @property
    def nq(self) -> int:
        """The size of a configuration of the loaded model (the locked joints removed)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """The number of degrees of freedom of the loaded model (its velocity's size)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the joints that own velocity coordinates, in ``v`` order."""
        return dof_names(self.model)

    def frame_id(self, name: str) -> int:
        """Index of a frame, or :class:`UnknownNameError` listing the frames."""
        return frame_id(self.model, name)

    @property
    def own_reference(self) -> bool:
        """Whether :meth:`default_reference` is the robot's own motion (a paper's), the same
        whatever the run's duration, rather than one built to fit the run (as it is for a
        bundled arm with joints locked: the paper's motion is of every joint)."""
        return self.spec.get("kind") == "bundled" and self.name in OWN_REFERENCES and not self.spec.get("lock_joints")

    def default_reference(self, duration: float = 2.0) -> Reference:
        """The reference a run uses when none is given.

        ``lee1991``: eq. (47), 0 -> (60, -60) deg in 2 s. ``ferrara2007``: eq. (22) in joint
        coordinates (theta1 = Z1, theta2 = Z2 - Z1). Other arms: a quintic from the start
        configuration over the first half of ``duration``, then a hold: each joint moves 0.3
        (rad or m), up and down on alternate joints, or the other way where that leaves its
        limits; a joint whose range is narrower moves 0.4 of the way to its farther limit, so
        the motion stays inside the limits. A joint that starts outside its limits (a
        posture given in another turn of a revolute joint's range; loading warns of one no
        turn brings inside) starts there still, and moves towards its range: 0.3, or as far
        as the range's middle where that is nearer, so it never crosses the range and leaves
        it on the other side. A run shorter than 1 s moves less, by (duration / 1 s)^2, so
        that its peak acceleration is that of a 1-s run's (a 0.3 move in 0.5 s, 6.9 rad/s^2
        at most): a short trial run is as gentle as a full one, not a jolt.
        """
        if self.own_reference and self.name in ("lee1991", "lee1991-midmass"):
            return Cycloidal(start=[0.0, 0.0], end=[math.radians(60), math.radians(-60)], duration=2.0)
        if self.own_reference and self.name == "jezernik1994":
            return CosineRiseHold(delta=[-1.5, -1.5], omega=math.pi / 1.2, offset=list(self.q_start))
        if self.own_reference and self.name == "ferrara2007":
            return CriticallyDampedExponential(amplitude=[1.6, 1.6], rate=8.0, offset=[0.0, 0.0])
        lo, hi = joint_coordinates_limits(self.model)
        start = joint_coordinates(self.model, self.q_start)
        signs = np.where(np.arange(self.nv) % 2 == 0, 1.0, -1.0)
        first, other = start + 0.3 * signs, start - 0.3 * signs
        farther = np.where(hi - start >= start - lo, hi, lo)  # finite where neither move fits
        with np.errstate(invalid="ignore"):
            end = np.where(
                (first >= lo) & (first <= hi),
                first,
                np.where((other >= lo) & (other <= hi), other, start + 0.4 * (farther - start)),
            )
        outside = (start < lo) | (start > hi)  # (an SRDF posture in another turn of a joint's limits)
        with np.errstate(invalid="ignore"):  # (no limit on either side: not outside)
            step = np.minimum(0.3, np.abs(0.5 * (lo + hi) - start))  # at most to the middle of the range
        end = np.where(outside, start + step * np.where(start < lo, 1.0, -1.0), end)  # towards the range
        move = finite_float("duration", duration, positive=True) / 2
        gentle = min(1.0, (move / GENTLE_MOVE) ** 2)  # a quintic's peak acceleration goes as amplitude / time^2
        return Quintic(start=start, end=start + gentle * (end - start), duration=move)


def effort_limits(model: pin.Model) -> FloatArray:
    """Each joint's effort limit [N m] from the URDF, ``(nv,)``; inf where it gives none
    (zero, negative or not finite)."""
    limits = np.array(model.effortLimit, dtype=float)
    return np.where((limits > 0) & np.isfinite(limits), limits, np.inf)  # type: ignore[no-any-return]


def dof_names(model: pin.Model) -> list[str]:
    """Names of the joints that own velocity coordinates, one entry per velocity coordinate."""
    names: list[str] = []
    for j in range(1, model.njoints):
        names.extend(
            [model.names[j]]
            if model.joints[j].nv == 1
            else [f"{model.names[j]}[{k}]" for k in range(model.joints[j].nv)]
        )
    return names


def frame_id(model: pin.Model, name: str) -> int:
    """The frame named ``name``; where a link and the fixed joint leading to it share the
    name, the link's (body) frame."""
    if not model.existFrame(name):
        raise UnknownNameError("frame", name, [f.name for f in model.frames])
    matches = [k for k, f in enumerate(model.frames) if f.name == name]
    if len(matches) > 1:
        bodies = [k for k in matches if model.frames[k].type == pin.FrameType.BODY]
        return bodies[0] if bodies else matches[-1]
    return matches[0]


def joint_coordinates(model: pin.Model, q: FloatArray) -> FloatArray:
    """Joint coordinates (one per velocity coordinate) of the configuration ``q``.

    Equal to ``q`` when ``nq == nv``; otherwise ``difference(neutral, q)`` (the angle of a
    continuous joint in (-pi, pi]).
    """
    if model.nq == model.nv:
        return np.array(q, dtype=float)
    return np.asarray(pin.difference(model, pin.neutral(model), np.asarray(q, dtype=float)))


def attach_inertia(model: pin.Model, frame: str, inertia: pin.Inertia) -> pin.Model:
    """Add a rigid body's spatial ``inertia`` (expressed in ``frame``) to the body that
    carries the frame, in place: the inertia moves to the frame's parent joint with the
    frame placement (``placement.act``), which keeps the composite mass, centre of mass and
    rotational inertia exact. Returns ``model``."""
    f = model.frames[frame_id(model, frame)]
    if f.parentJoint == 0:
        raise InputError(f"payload frame {frame!r} is fixed to the world: it would carry nothing")
    model.inertias[f.parentJoint] = model.inertias[f.parentJoint] + f.placement.act(inertia)
    return model


def link_joints(model: pin.Model) -> list[int]:
    """Ids of the joints that carry a link: every joint but the universe and the motor
    rotors modelled as mimic joints (:func:`rotor_joints`); a finger that mimics another
    finger carries a link. The nominal model's per-link errors are indexed in this order."""
    rotors = set(rotor_joints(model))
    return [j for j in range(1, model.njoints) if j not in rotors]


#: [m] how far from its axis a rotor's centre of mass may be (a rotor is balanced; a link
#: that a mimic joint turns has its centre away from the axis)
ROTOR_BALANCE = 1e-3


def rotor_joints(model: pin.Model) -> list[int]:
    """Ids of the mimic joints that model a motor's rotor (as ``ferrara2007``'s do): a mimic
    joint that turns (revolute or continuous, not a slider), faster than the joint it
    follows (through its gear: a multiplier above 1 in size), about its own centre of mass
    (a rotor is balanced: the centre within :data:`ROTOR_BALANCE` of the axis), carries no
    joint (a rotor ends its branch), and is not a gripper's: neither it, nor the joint it
    follows, nor a joint above either of them has a word of :data:`GRIPPER_WORDS` in its
    name. Any other mimic joint (a finger of a gripper whose fingers move together, a link
    coupled to another) carries a link."""
    mimics = [j for j in range(1, model.njoints) if model.joints[j].shortname() == "JointModelMimic"]
    if not mimics:
        return []
    carries = {int(model.parents[j]) for j in range(1, model.njoints)}
    leaders = [k for k in range(1, model.njoints) if k not in mimics and model.joints[k].nv > 0]
    q = pin.neutral(model)

    def on_gripper(j: int) -> bool:
        return any(_words(str(model.names[k])) & GRIPPER_WORDS for k in model.supports[j] if k > 0)

    rotors = []
    for j in mimics:
        joint = model.joints[j]
        data = joint.createData()
        joint.calc(data, q)
        motion = np.asarray(data.S, dtype=float).reshape(6, -1)  # (linear, angular) per coordinate
        spin = np.linalg.norm(motion[3:])
        turns = spin > 0 and np.linalg.norm(motion[:3]) <= 1e-12 * spin
        leader = next((k for k in leaders if model.joints[k].idx_v == joint.idx_v), None)
        gripper = on_gripper(j) or (leader is not None and on_gripper(leader))
        if not turns or j in carries or gripper or abs(float(joint.extract().scaling)) <= 1.0:
            continue
        axis = motion[3:, 0] / spin
        centre = np.asarray(model.inertias[j].lever, dtype=float)
        if np.linalg.norm(centre - axis * (centre @ axis)) <= ROTOR_BALANCE:
            rotors.append(j)
    return rotors


def continuous_mask(model: pin.Model) -> NDArray[np.bool_]:
    """True for each velocity coordinate that belongs to an unbounded (continuous) joint."""
    mask = np.zeros(model.nv, dtype=bool)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nq == 2 and jm.nv == 1:  # (cos, sin) parametrisation of a continuous joint
            mask[jm.idx_v] = True
    return mask


def configuration(model: pin.Model, x: FloatArray) -> FloatArray:
    """Inverse of :func:`joint_coordinates`: the configuration with joint coordinates ``x``."""
    if model.nq == model.nv:
        return np.array(x, dtype=float)
    return np.asarray(pin.integrate(model, pin.neutral(model), np.asarray(x, dtype=float)))


def user_urdf(robot: Any) -> Path | None:
    """The URDF file of the user's a robot was loaded from (None for smcpin's robots, which
    come with the package, generated chains, example-robot-data arms and Pinocchio models):
    what a sweep fingerprints and a run records the fingerprint of (its meshes are not read
    by the dynamics)."""
    spec = getattr(robot, "spec", None)
    if isinstance(spec, dict) and spec.get("kind") == "urdf" and isinstance(spec.get("path"), str):
        return Path(spec["path"])
    return None


def initial_configuration(model: pin.Model, q0: ArrayLike, name: str = "q0") -> FloatArray:
    """A configuration given by the user: ``nq`` values, or where continuous joints make
    ``nq != nv`` also ``nv`` joint angles (each continuous joint's angle turned into its
    ``(cos, sin)``). A continuous joint's pair must lie near the unit circle (a norm within
    1 % of 1; it is then normalised): ``(1, 0)`` is no rotation, and ``(0, 0)``, which is no
    angle, is refused as any pair off the circle. Anything else is one :class:`InputError`."""
    arr = floats(name, q0)
    if model.nq != model.nv and arr.shape == (model.nv,):
        return configuration(model, vector(name, arr, model.nv, broadcast=False))
    if arr.shape != (model.nq,):
        expected = f"({model.nq},)" if model.nq == model.nv else f"({model.nq},), with (cos, sin) per continuous joint,"
        also = "" if model.nq == model.nv else f" or ({model.nv},) joint angles"
        raise ShapeError(name, f"{expected}{also}", arr.shape)
    q = vector(name, arr, model.nq, broadcast=False)
    if model.nq == model.nv:
        return q
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 2 and joint.nv == 1:  # a continuous joint: (cos, sin)
            norm = float(np.hypot(*q[joint.idx_q : joint.idx_q + 2]))
            if not 0.99 < norm < 1.01:
                raise InputError(
                    f"{name}: the continuous joint {model.names[j]!r} takes (cos, sin) of its angle, got "
                    f"{q[joint.idx_q : joint.idx_q + 2].tolist()} (norm {norm:.3g}), a pair on the unit circle "
                    f"((1, 0) is no rotation); or give {model.nv} joint angles"
                )
    return np.asarray(pin.normalize(model, q))


def joint_coordinates_limits(model: pin.Model) -> FloatArray:
    """``(2, nv)`` lower and upper joint-coordinate limits (infinite where there are none: no
    limit, a placeholder beyond 1e6, or a range of no width)."""
    if model.nq == model.nv:
        lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    else:
        lo, hi = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
        for j in range(1, model.njoints):
            jm = model.joints[j]
            if jm.nq == jm.nv and jm.nv > 0:
                lo[jm.idx_v : jm.idx_v + jm.nv] = model.lowerPositionLimit[jm.idx_q : jm.idx_q + jm.nq]
                hi[jm.idx_v : jm.idx_v + jm.nv] = model.upperPositionLimit[jm.idx_q : jm.idx_q + jm.nq]
    none = lo >= hi  # a range of no width (lower = upper = 0): the URDF gives no limit
    lo[none | (np.abs(lo) > 1e6)] = -np.inf
    hi[none | (np.abs(hi) > 1e6)] = np.inf
    return np.vstack([lo, hi])


def _warn_outside_limits(model: pin.Model, q: FloatArray, label: str) -> None:
    """One :class:`~smcpin.errors.ModelWarning` naming the joints whose start ``q`` lies
    outside their limits, where no whole turn of a revolute joint's angle brings it inside
    (a posture given in another turn, as example-robot-data's Kinova's, is the same
    posture: it says nothing)."""
    from smcpin.outputs import joint_units

    lo, hi = joint_coordinates_limits(model)
    x = joint_coordinates(model, q)
    said = []
    for k, (name, unit) in enumerate(zip(dof_names(model), joint_units(model), strict=True)):
        if lo[k] <= x[k] <= hi[k]:
            continue
        if unit == "rad" and np.isfinite(lo[k]) and np.isfinite(hi[k]):
            turns = math.ceil((lo[k] - x[k]) / (2 * math.pi))  # the fewest turns up to the lower limit
            if x[k] + 2 * math.pi * turns <= hi[k]:
                continue
        said.append(f"joint {name} starts at {x[k]:.4g} outside its limits [{lo[k]:.4g}, {hi[k]:.4g}]")
    if said:
        shown = "; ".join(said[:3]) + ("; ..." if len(said) > 3 else "")
        warnings.warn(
            f"{label}: {shown} (a run starts there; the default reference moves it towards its limits)",
            ModelWarning,
            stacklevel=user_stacklevel(),
        )


def list_robots() -> dict[str, str]:
    """Bundled robots and every example-robot-data robot, name -> one-line description
    (with the DOF it loads with, or why it cannot be used)."""
    out = {name: info.description for name, info in BUNDLED.items()}
    out["chain-N"] = "generated planar N-link chain (e.g. chain-5); chain-N-spatial for 3-D axes"
    out["random-SEED"] = "a random spatial arm of 2 to 12 joints drawn from the seed (e.g. random-7), smcpin.random_arm"
    for name in erd_names():
        try:
            model, loader, _, _ = _erd_model(name)
            locked = _erd_locks(name, model)
            kind = _erd_kind(name, loader)
            nv = model.nv - sum(model.joints[model.getJointId(j)].nv for j in locked)
            note = f", {len(locked)} gripper/finger joints locked" if locked else ""
            out[name] = f"example-robot-data {kind}: {nv} DOF{note}"
        except (URDFError, UnknownNameError) as err:
            out[name] = f"example-robot-data, cannot be used: {err}"
    return out


def erd_names() -> list[str]:
    """Every robot example-robot-data knows."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover - a dependency
        return list(ERD_ARMS)
    return sorted(ROBOTS)


#: joint names of grippers and fingers, locked by default on an example-robot-data robot
#: where the rest of the robot moves (its names are known: a part of a name may match)
GRIPPER_JOINT = re.compile(r"finger|gripper|thumb|knuckle|jaw|pinky|index|middle|ring|little|hand", re.I)
#: the words of a joint name (split at non-letters and camelCase) that make it a gripper's
#: in a URDF file of the user's, where a part of a word ("middle", "bearing") says nothing
GRIPPER_WORDS = frozenset({"finger", "fingers", "gripper", "thumb", "knuckle", "jaw", "pinky", "claw"})
#: the words of a fixed joint that holds a finger (a fixed "hand" or "gripper" joint often
#: holds the tool)
FINGER_WORDS = frozenset({"finger", "fingers", "thumb", "knuckle", "jaw", "pinky", "claw"})


def _words(name: str) -> set[str]:
    return {w.lower() for w in re.findall(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])", name)}


def gripper_joints(model: pin.Model) -> list[str]:
    """The moving joints of a gripper in ``model``, by their names' words
    (:data:`GRIPPER_WORDS`: ``left_finger_joint``, ``jointGripper``) and by where they are:
    every moving joint below one is a gripper's too (a gripper ends a branch; a joint named
    so with an arm below it is not one). None where they are all its moving joints (a hand)."""
    moving = [j for j in range(1, model.njoints) if model.joints[j].nv > 0]
    named = {j for j in moving if _words(model.names[j]) & GRIPPER_WORDS}
    below: dict[int, set[int]] = {j: set() for j in range(model.njoints)}
    for j in range(model.njoints - 1, 0, -1):  # a joint's parent comes before it
        below[model.parents[j]] |= below[j] | {j}
    grippers = [model.names[j] for j in sorted(named) if all(k in named for k in below[j] if k in moving)]
    return grippers if len(grippers) < len(moving) else []


def default_locks(model: pin.Model, file_name: str) -> tuple[str, ...]:
    """The joints a URDF file of the user's locks by default: its :func:`gripper_joints`,
    said in one :class:`~smcpin.errors.ModelWarning` (the model is not all the file says).
    Their mimic joints are locked with them (:func:`load_urdf`)."""
    locks = tuple(gripper_joints(model))
    if locks:
        warnings.warn(
            f"{file_name}: its gripper joints {', '.join(locks)} are locked at the start "
            "configuration (lock_joints=[], --lock-joints none, keeps them)",
            ModelWarning,
            stacklevel=user_stacklevel(),
        )
    return locks


def _erd_kind(name: str, loader: Any) -> str:
    if loader.free_flyer:
        return "robot, base welded to the world"
    return "hand" if name.endswith("_hand") else "arm"


def _erd_locks(name: str, model: pin.Model) -> tuple[str, ...]:
    """The joints an example-robot-data robot locks by default: a known arm's list, else its
    gripper and finger joints, by name, unless they are all it has (a hand)."""
    if name in ERD_ARMS:
        return tuple(ERD_ARMS[name].get("lock", ()))
    moving = [model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0]
    grippers = tuple(j for j in moving if GRIPPER_JOINT.search(j))
    return grippers if len(grippers) < len(moving) else ()


def load_urdf(
    path: str | os.PathLike[str],
    *,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    mimic: bool = False,
    gravity: float = 9.81,
    lock_joints: Sequence[str] | None = (),
    q_start: FloatArray | None = None,
    end_effector: str | None = None,
    name: str | None = None,
    spec: dict[str, Any] | None = None,
    description: str = "",
) -> Robot:
    """Load any fixed-base URDF arm.

    Args:
        path: the ``.urdf`` file.
        package_dirs: folders searched for ``package://`` mesh paths.
        mimic: keep ``<mimic>`` joints as mimic joints (needed for rotor models).
        gravity: magnitude [m/s^2] of gravity along ``-z`` (finite; else one
            :class:`InputError`).
        lock_joints: joint names fixed at ``q_start`` (e.g. grippers); None: the file's
            gripper joints (:func:`default_locks`). A locked joint's ``<mimic>`` joints are
            locked with it, where the file's relation puts them (multiplier * q + offset).
        q_start: default configuration (full, before locking); neutral if None.
        end_effector: frame to trace; if None, the frame farthest down the arm, passing over
            frames past a gripper or finger joint (a tool frame past the last link wins).

    Raises:
        URDFError: the file is missing or malformed, or the model has a floating or planar
            joint (a moving base, or such a joint in the arm).
        UnknownNameError: a joint to lock or the end-effector frame does not exist.
    """
    gravity = finite_float("gravity", gravity)  # [m/s^2]: a non-finite one would show as a divergence
    p = Path(path)
    if not p.is_file():
        raise URDFError(f"URDF file not found: {p}" if not p.exists() else f"URDF {p} is not a regular file")
    dirs = [str(d) for d in package_dirs]
    for d in dirs:
        if not Path(d).is_dir():
            raise InputError(f"package directory not found: {d}")
    for given in (str(p), *dirs):  # Pinocchio and the XML parser take names as UTF-8 text
        try:
            given.encode("utf-8")
        except UnicodeEncodeError:
            shown = os.fsencode(given).decode("utf-8", "backslashreplace")
            raise URDFError(f"{shown}: the path is not UTF-8 text, which Pinocchio needs: rename it") from None
    mimics = _check_urdf_syntax(p)
    digest = sha256_of(p)  # the file as read now (an edit later shows as another fingerprint)
    try:
        with _captured_stderr() as said:
            model = pin.buildModelFromUrdf(str(p), mimic=mimic)
    except (RuntimeError, ValueError, OSError) as err:
        detail = " ".join(" ".join(said).split())
        raise URDFError(f"Pinocchio cannot load {p}: {err}" + (f" ({detail})" if detail else "")) from err
    from smcpin.limits import check

    check("dof", model.nv, f"{p.name} has {model.nv} joints")
    visual, collision, geometry_error = _load_geometry(model, p, dirs)
    if model.nv == 0:
        raise URDFError(f"{p} has no movable joint")
    unsupported = _moving_base(model)
    if unsupported:
        raise URDFError(
            f"{p}: {unsupported}; smcpin simulates fixed-base arms of revolute, continuous and prismatic joints"
        )
    model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
    q0 = pin.neutral(model) if q_start is None else np.asarray(q_start, dtype=float)
    if q0.shape != (model.nq,):
        raise InputError(f"q_start has shape {q0.shape}, expected ({model.nq},) for {p.name}")
    mimics = {f: m for f, m in mimics.items() if model.existJointName(f)}  # the model's own
    if lock_joints is None:
        lock_joints = default_locks(model, p.name)
    if lock_joints:  # a locked joint's followers are locked with it
        if mimic:
            _check_mimic_locks(lock_joints, mimics)
        led = {j for j in lock_joints if j in mimics and mimics[j].leader in lock_joints}
        followers = _followers(mimics, set(lock_joints) - led)  # each after its leader, listed or not
        lock_joints = [*lock_joints, *(f for f in followers if f not in lock_joints)]
        if not mimic:  # independent joints here: each put where its leader puts it
            q0 = _follow(model, q0, mimics, followers)
        model, visual, collision, q0 = _lock(model, visual, collision, q0, lock_joints, p)
    _check_mass_matrix(model, q0, p)
    _warn_outside_limits(model, q0, p.name)
    free = {f: m.leader for f, m in mimics.items() if f not in lock_joints}
    if free and not mimic:
        pairs = ", ".join(f"{f} follows {leader}" for f, leader in list(free.items())[:3])
        warnings.warn(
            f"{p.name}: {len(free)} mimic joint(s) ({pairs}{', ...' if len(free) > 3 else ''}) move on their own "
            "here; locking them, or the URDF file loaded with mimic=True (simulate --mimic), keeps them coupled",
            ModelWarning,
            stacklevel=user_stacklevel(),
        )
    ee = end_effector or _tool_frame(model, lock_joints)
    frame_id(model, ee)
    return Robot(
        name=name or p.name,
        model=model,
        visual_model=visual,
        collision_model=collision,
        urdf_path=p.resolve(),
        package_dirs=tuple(dirs),
        q_start=q0,
        end_effector=ee,
        spec=spec
        or {
            "kind": "urdf",
            "path": str(p.resolve()),
            "package_dirs": dirs,
            "mimic": mimic,
            "gravity": gravity,
            "lock_joints": list(lock_joints),
        },
        description=description,
        geometry_error=geometry_error,
        urdf_sha256=digest,
    )


def _moving_base(model: pin.Model) -> str:
    """What the first floating (free-flyer) or planar joint of ``model`` is, in words: a
    floating base (from the world), a planar base, or such a joint between two links; ""
    where there is none."""
    kinds = {
        "JointModelFreeFlyer": ("a floating joint", "6 degrees of freedom"),
        "JointModelPlanar": ("a planar joint", "3 degrees of freedom in a plane"),
    }
    for j in range(1, model.njoints):
        kind = kinds.get(model.joints[j].shortname())
        if kind is not None:
            where = "a moving base" if model.parents[j] == 0 else f"after joint {model.names[model.parents[j]]!r}"
            return f"joint {model.names[j]!r} is {kind[0]} ({kind[1]}, {where})"
    return ""


def _load_geometry(model: pin.Model, path: Path, dirs: list[str]) -> tuple[pin.GeometryModel, pin.GeometryModel, str]:
    """Visual and collision geometry; simulation does not need them, so a missing mesh is a
    warning here (and an error only where geometry is used: the viewer)."""
    try:
        with _captured_stderr() as said:
            visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
            collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError, OSError) as err:
        # Pinocchio's message names the first mesh it missed; what urdfdom printed besides
        # (a line per mesh) is cut to one short line
        detail = " ".join(" ".join(said).split())
        detail = detail if len(detail) <= 120 else detail[:117] + "..."
        reason = " ".join(str(err).split()).rstrip(".")
        message = f"cannot load the geometry of {path}: {reason}" + (f" ({detail})" if detail else "")
        warnings.warn(
            f"{message}; it simulates, but cannot be shown: give the mesh folders with package_dirs / --package-dir",
            GeometryWarning,
            stacklevel=3,
        )
        return pin.GeometryModel(), pin.GeometryModel(), message
    return visual, collision, ""


def _lock(
    model: pin.Model,
    visual: pin.GeometryModel,
    collision: pin.GeometryModel,
    q0: FloatArray,
    names: Sequence[str],
    path: Path,
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel, FloatArray]:
    """Fix the joints ``names`` at ``q0`` (Pinocchio's reduced model; a mimic joint of the
    model is locked with the joint it follows, :func:`_check_mimic_locks`)."""
    ids = []
    for jname in names:
        if not model.existJointName(jname):
            raise UnknownNameError("joint", jname, list(model.names)[1:])
        ids.append(model.getJointId(jname))
    keep = list(range(model.nq))
    for jid in ids:
        jm = model.joints[jid]
        keep = [i for i in keep if not (jm.idx_q <= i < jm.idx_q + jm.nq)]
    if not keep:
        raise InputError(f"locking {', '.join(names)} leaves {path.name} without a movable joint")
    model = pin.Model(model)
    # a joint's frame named like a link's confuses the reduction's frame lookup: the joint's
    # frame takes a suffix (the link keeps its name, and frame_id finds the link anyway)
    bodies = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for k, f in enumerate(model.frames):
        if f.name in bodies and f.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
            frame = model.frames[k]
            frame.name = f"{f.name}<joint>"
            model.frames[k] = frame
    for jid in ids:  # a locked joint goes away: its name may follow its frame's
        if model.names[jid] in bodies:
            model.names[jid] = f"{model.names[jid]}<joint>"
    try:
        reduced, (visual, collision) = pin.buildReducedModel(model, [visual, collision], ids, q0)
    except (RuntimeError, ValueError) as err:
        raise URDFError(f"cannot lock {', '.join(names)} on {path.name}: {err}") from err
    reduced.gravity = model.gravity
    return reduced, visual, collision, q0[keep]


def _check_mass_matrix(model: pin.Model, q: FloatArray, path: Path) -> None:
    """A moving body without mass or inertia makes M(q) singular: say so at load time."""
    M = pin.crba(model, model.createData(), q)
    try:
        np.linalg.cholesky(0.5 * (M + M.T))
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(0.5 * (M + M.T))
        raise URDFError(
            f"{path.name}: the mass matrix is singular at the start configuration (smallest eigenvalue "
            f"{eig.min():.3g}): a moving link without mass or inertia?"
        ) from None


def load_robot(
    spec: str | os.PathLike[str] | pin.Model | Any,
    *,
    lock_joints: Sequence[str] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    mimic: bool | None = None,
    gravity: float | None = None,
    chain: tuple[str, str] | None = None,
    end_effector: str | None = None,
) -> Robot:
    """Load a robot by bundled name, example-robot-data name, chain name or URDF path, or
    take one Pinocchio already holds (:func:`robot_from_model`).

    Args:
        spec: ``"lee1991"``, ``"ferrara2007"``, ``"chain-7"`` / ``"chain-7-spatial"``, an
            example-robot-data arm (``"panda"``, ``"ur5"``, ``"kinova"``, ...), a path to a
            ``.urdf`` file, a ``pinocchio.Model``, or a ``pinocchio.RobotWrapper`` (what
            ``example_robot_data.load()`` returns). A :class:`Robot` is returned as it is
            (another ``end_effector`` on a copy; the loading options are refused for it).
        end_effector: the frame traced and loaded by default (default: the robot's own, else
            the frame farthest down the arm, not on a finger: see :func:`load_urdf`).
        lock_joints: joints to fix; None uses the robot's default (grippers and fingers,
            e.g. the Panda's, unless the robot is a hand).
        chain: ``(base_frame, tip_frame)``: keep only the joints between the two frames (the
            others locked, ``tip_frame`` the end effector; ``tip_frame`` below ``base_frame``,
            not on another branch), e.g. the arm of a mobile manipulator (example-robot-data
            robots and URDF files); also written into the
            name: ``"tiago@torso_lift_link:arm_tool_link"`` (wherever a robot is named).
        package_dirs: extra folders for ``package://`` meshes.
        mimic: override the robot's mimic setting (bundled robots know theirs).
        gravity: override gravity magnitude [m/s^2] (finite).

    Raises:
        UnknownNameError: ``spec`` is neither a known name nor an existing file.
        URDFError: the URDF is malformed or unsupported.
    """
    if isinstance(spec, Robot) or isinstance(spec, pin.Model) or _is_robot_wrapper(spec):
        given = {"lock_joints": lock_joints, "chain": chain, "mimic": mimic, "package_dirs": package_dirs or None}
        extra = [name for name, value in {**given, "gravity": gravity}.items() if value is not None]
        if extra and isinstance(spec, Robot):
            raise InputError(
                f"{', '.join(extra)}: apply when a robot is loaded from its name or file "
                f"(load_robot({spec.name!r}, {extra[0]}=...)); a smcpin.Robot is taken as it is"
            )
        if extra:
            raise InputError(
                f"{', '.join(extra)}: apply to robots loaded from a file; a Pinocchio "
                "model is taken as it is (reduce it with pinocchio.buildReducedModel first)"
            )
        if isinstance(spec, Robot):  # another end effector on a copy: the caller's robot is left as it is
            return spec if not end_effector else _with_end_effector(replace(spec), end_effector)
        return robot_from_model(spec, end_effector=end_effector)
    if not isinstance(spec, str | os.PathLike):
        raise InputError(
            "robot must be a name, a URDF path, a pinocchio.Model, a pinocchio.RobotWrapper (as "
            f"example_robot_data.load() returns) or a smcpin.Robot, got {type(spec).__name__}"
        )
    robot = _load_by_name(os.fspath(spec), lock_joints, package_dirs, mimic, gravity, chain)
    return _with_end_effector(robot, end_effector)


def _with_end_effector(robot: Robot, end_effector: str | None) -> Robot:
    """``robot`` with the end effector asked for (checked, and kept in its spec so that a
    saved run rebuilds it with the same one)."""
    if end_effector and end_effector != robot.end_effector:
        robot.frame_id(end_effector)
        robot.end_effector = end_effector
        robot.spec = {**robot.spec, "end_effector": end_effector}
    return robot


def _load_by_name(
    text: str,
    lock_joints: Sequence[str] | None,
    package_dirs: Sequence[str | os.PathLike[str]],
    mimic: bool | None,
    gravity: float | None,
    chain: tuple[str, str] | None,
) -> Robot:
    spec = text
    locks = tuple(lock_joints) if lock_joints is not None else None
    if "@" in text and not Path(text).exists():  # NAME@BASE:TIP: a sub-chain, by name alone
        text, _, frames = text.partition("@")
        base, _, tip = frames.partition(":")
        if not base or not tip:
            raise InputError(f"robot {os.fspath(spec)!r}: expected NAME@BASE:TIP, two frame names after the @")
        if chain is not None and tuple(chain) != (base, tip):
            raise InputError(f"robot {os.fspath(spec)!r} names a sub-chain, and chain= another")
        chain = (base, tip)
    if chain is not None:
        if not (isinstance(chain, tuple | list) and len(chain) == 2 and all(isinstance(f, str) and f for f in chain)):
            raise InputError(f"chain must be two frame names (base, tip), got {chain!r}")
        chain = (str(chain[0]), str(chain[1]))
        if text in BUNDLED or _chain.spec_from_name(text) is not None:
            raise InputError("chain= keeps a sub-chain of an example-robot-data robot or a URDF file, not of " + text)
    if text in BUNDLED:
        info = BUNDLED[text]
        q0 = None if info.q_start is None else np.array(info.q_start)
        robot = load_urdf(
            robots_dir() / info.urdf,
            package_dirs=package_dirs,
            mimic=info.mimic if mimic is None else mimic,
            gravity=info.gravity if gravity is None else gravity,
            lock_joints=locks or (),
            q_start=q0,
            end_effector=info.end_effector,
            name=text,
            spec={"kind": "bundled", "name": text, "lock_joints": list(locks or ())},
            description=info.description,
        )
        if info.motors is not None and not locks:
            robot.motors = robots_dir() / info.motors
        return robot
    chain_spec = _chain.spec_from_name(text)
    if chain_spec is not None:
        return make_chain(chain_spec, name=text)
    drawn = RANDOM_NAME.match(text)
    if drawn is not None and chain is None:
        from smcpin.random_arms import random_arm  # it builds on this module

        return random_arm(int(drawn.group(1)))
    if text in erd_names():
        if mimic:
            raise InputError(
                f"mimic=True (--mimic) keeps the <mimic> joints of a URDF file; example-robot-data robot {text!r} is "
                "loaded with them as joints of their own: load its URDF file by path to keep them coupled"
            )
        return _load_erd(text, locks, package_dirs, gravity, chain)
    if text.endswith(".urdf") or os.sep in text or Path(text).exists():
        ee = None
        if chain is not None:  # the joints off the chain follow from the model's
            kinematic = None
            with contextlib.suppress(RuntimeError, ValueError, OSError), _captured_stderr():
                kinematic = pin.buildModelFromUrdf(text, mimic=bool(mimic)) if Path(text).is_file() else None
            if kinematic is not None:  # (a file Pinocchio cannot read is refused below, in one line)
                if locks is None:
                    locks = default_locks(kinematic, Path(text).name)
                locks = tuple(sorted(set(locks) | set(off_chain_joints(kinematic, *chain))))
                ee = chain[1]
        return load_urdf(
            text,
            package_dirs=package_dirs,
            mimic=bool(mimic),
            gravity=9.81 if gravity is None else gravity,
            lock_joints=locks,  # None: the file's gripper joints, found on the model load_urdf builds
            end_effector=ee,
        )
    choices = [*BUNDLED, "chain-N", "chain-N-spatial", "random-SEED", *ERD_ARMS, "<path>.urdf"]
    raise UnknownNameError("robot", text, choices)


#: the name of a random arm (:func:`smcpin.random_arms.random_arm`): ``random-SEED``
RANDOM_NAME = re.compile(r"^random-(\d+)$")

#: robots built from Pinocchio models in this process, by their spec's id (the latest
#: IN_MEMORY_KEPT): a result of one can be shown in the same session, the model is not in
#: the result file
_IN_MEMORY: collections.OrderedDict[str, Robot] = collections.OrderedDict()
IN_MEMORY_KEPT = 64


def _is_robot_wrapper(x: Any) -> bool:
    return isinstance(getattr(x, "model", None), pin.Model) and hasattr(x, "visual_model")


def robot_from_model(
    model: pin.Model | Any,
    *,
    visual_model: pin.GeometryModel | None = None,
    collision_model: pin.GeometryModel | None = None,
    end_effector: str | None = None,
    q_start: ArrayLike | None = None,
    name: str | None = None,
) -> Robot:
    """A :class:`Robot` from a ``pinocchio.Model`` (or a ``pinocchio.RobotWrapper``, whose
    geometry and ``q0`` it takes), checked as a URDF is: a fixed base, at least one joint,
    within the joint limit, a mass matrix that is positive definite at ``q_start`` (default:
    the wrapper's ``q0``, else the neutral configuration). The model is copied (gravity as
    it has it); the end effector is the frame farthest down the arm unless given (as
    :func:`load_urdf` chooses it). A model without geometry
    simulates but cannot be shown. Its runs can be shown in this session; a result file of
    one records the model's name only, and cannot rebuild it."""
    wrapper = None
    if _is_robot_wrapper(model):
        wrapper, model = model, model.model
    if not isinstance(model, pin.Model):
        raise InputError(f"expected a pinocchio.Model or RobotWrapper, got {type(model).__name__}")
    label = name or model.name or "model"
    from smcpin.limits import check

    check("dof", model.nv, f"model {label!r} has {model.nv} joints")
    if model.nv == 0:
        raise URDFError(f"model {label!r} has no movable joint")
    unsupported = _moving_base(model)
    if unsupported:
        raise URDFError(
            f"model {label!r}: {unsupported}; smcpin simulates fixed-base arms, without floating or planar joints"
        )
    model = model.copy()
    if wrapper is not None:
        visual_model = visual_model or wrapper.visual_model
        collision_model = collision_model or wrapper.collision_model
        if q_start is None and getattr(wrapper, "q0", None) is not None and np.shape(wrapper.q0) == (model.nq,):
            q_start = wrapper.q0
    q0 = pin.neutral(model) if q_start is None else vector("q_start", q_start, model.nq, broadcast=False)
    _check_mass_matrix(model, q0, Path(label))
    _warn_outside_limits(model, q0, f"model {label!r}")
    ee = end_effector or _tool_frame(model)
    frame_id(model, ee)
    geometry = visual_model is not None
    robot = Robot(
        name=label,
        model=model,
        visual_model=visual_model.copy() if visual_model is not None else pin.GeometryModel(),
        collision_model=collision_model.copy() if collision_model is not None else pin.GeometryModel(),
        urdf_path=Path(label),
        q_start=q0,
        end_effector=ee,
        description=f"Pinocchio model {label}",
        geometry_error="" if geometry else f"the Pinocchio model {label!r} was given without its geometry",
    )
    robot.spec = {"kind": "model", "name": label, "id": uuid.uuid4().hex}
    _IN_MEMORY[robot.spec["id"]] = robot
    while len(_IN_MEMORY) > IN_MEMORY_KEPT:
        _IN_MEMORY.popitem(last=False)
    return robot


def make_chain(spec: _chain.ChainSpec | int, *, name: str | None = None, **params: Any) -> Robot:
    """Generate an n-link chain (see :class:`smcpin.chain.ChainSpec`), write it and load it."""
    if not isinstance(spec, _chain.ChainSpec | numbers.Integral) or isinstance(spec, bool):
        raise InputError(f"make_chain takes a number of links or a ChainSpec, got {type(spec).__name__} {spec!r:.40}")
    chain_spec = spec if isinstance(spec, _chain.ChainSpec) else _chain.ChainSpec(n=int(spec), **params)
    path = _chain.write_chain(chain_spec)
    robot = load_urdf(
        path,
        gravity=9.81,
        end_effector="tip",
        name=name or f"chain-{chain_spec.n}{'' if chain_spec.planar else '-spatial'}",
        spec={"kind": "chain", "chain": _chain.spec_to_dict(chain_spec)},
        description=f"generated {'planar' if chain_spec.planar else 'spatial'} {chain_spec.n}-link chain",
    )
    # start bent a little so the chain is not at a singular, stretched configuration
    robot.q_start = (
        np.where(np.arange(robot.nq) % 2 == 0, 0.3, -0.4)
        if chain_spec.planar
        else np.where(np.arange(robot.nq) % 3 == 0, 0.0, 0.4)
    )
    return robot


def robot_from_spec(spec: dict[str, Any]) -> Robot:
    """Reload a robot from its :attr:`Robot.spec` (as stored in saved results), with the
    end effector it was loaded with; a spec that is not one :attr:`Robot.spec` writes is one
    :class:`InputError`."""
    robot = _robot_from_spec(spec)
    ee = spec.get("end_effector")
    if ee is not None and not isinstance(ee, str):
        raise InputError(f"cannot rebuild a robot from the spec {str(spec)[:80]}: its end effector is not a name")
    return _with_end_effector(robot, ee)


def _robot_from_spec(spec: dict[str, Any]) -> Robot:
    kind = spec.get("kind") if isinstance(spec, dict) else None
    if kind == "model":  # a Pinocchio model of this session, if it is still alive
        robot = _IN_MEMORY.get(str(spec.get("id")))
        if robot is None:
            raise InputError(
                f"the run was made on the Pinocchio model {str(spec.get('name'))[:40]!r}, which a result file does not "
                "hold: show it in the session that made it, or load the robot from its URDF"
            )
        return robot
    required = {"bundled": ("name", str), "erd": ("name", str), "chain": ("chain", dict), "urdf": ("path", str)}
    if kind not in required or not isinstance(spec.get(required[kind][0]), required[kind][1]):
        raise InputError(f"cannot rebuild a robot from the spec {str(spec)[:80]}: not a spec smcpin writes")
    if (kind == "bundled" and spec["name"] not in BUNDLED) or (kind == "erd" and spec["name"] not in erd_names()):
        raise InputError(f"cannot rebuild a robot from the spec {str(spec)[:80]}: no {kind} robot of that name")
    names = [spec.get("lock_joints"), spec.get("package_dirs"), spec.get("chain") if kind == "erd" else None]
    if not all(x is None or (isinstance(x, list | tuple) and all(isinstance(y, str) for y in x)) for x in names):
        raise InputError(f"cannot rebuild a robot from the spec {str(spec)[:80]}: a list of names holds other things")
    if kind == "bundled":
        return load_robot(spec["name"], lock_joints=spec.get("lock_joints") or None)
    if kind == "erd":
        chain = spec.get("chain")
        return load_robot(spec["name"], lock_joints=spec.get("lock_joints"), chain=tuple(chain) if chain else None)
    if kind == "chain" and isinstance(spec.get("random"), dict):  # a random arm: drawn again from its seed
        from smcpin.random_arms import random_arm

        drawn = spec["random"]
        try:
            joints = drawn["joints"]
            return random_arm(
                drawn["seed"], joints=tuple(joints) if isinstance(joints, list) else joints, margin=drawn["margin"]
            )
        except (KeyError, TypeError):
            raise InputError(f"cannot rebuild a random arm from {str(drawn)[:80]}: not a random arm's spec") from None
    if kind == "chain":
        try:
            chain_spec = _chain.ChainSpec(**spec["chain"])
        except TypeError:
            raise InputError(f"cannot rebuild a chain from {str(spec['chain'])[:80]}: not a chain spec") from None
        return make_chain(chain_spec)
    if kind == "urdf":
        return load_urdf(
            spec["path"],
            package_dirs=spec.get("package_dirs", ()),
            mimic=spec.get("mimic", False),
            gravity=spec.get("gravity", 9.81),
            lock_joints=spec.get("lock_joints", ()),
        )
    raise InputError(f"cannot rebuild a robot from {spec!r}")


def _erd_model(name: str) -> tuple[pin.Model, Any, str, str]:
    """The example-robot-data robot's kinematic model (no geometry), its loader, its URDF
    file and the loader's model folder."""
    try:
        from example_robot_data.robots_loader import ROBOTS, getModelPath
    except ImportError as err:  # pragma: no cover - a dependency
        raise URDFError("example-robot-data is not installed: pip install example-robot-data-loaders") from err
    loader = ROBOTS[name]
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    try:
        model_path = getModelPath(sub)
    except (RuntimeError, ValueError, OSError) as err:
        raise URDFError(f"its URDF {sub} is not in the installed example-robot-data ({err})") from None
    urdf = os.path.join(model_path, sub)
    if not os.path.isfile(urdf):
        raise URDFError(f"its URDF {sub} is not a file in the installed example-robot-data")
    _check_urdf_syntax(Path(urdf), warn=False)  # (loading it checks it again, and warns)
    try:
        with _captured_stderr():
            model = pin.buildModelFromUrdf(urdf)
    except (RuntimeError, ValueError, OSError) as err:
        raise URDFError(f"Pinocchio cannot load its URDF: {str(err).splitlines()[0]}") from None
    if model.nv == 0:
        raise URDFError("it has no movable joint")
    return model, loader, urdf, model_path


def _load_erd(
    name: str,
    locks: tuple[str, ...] | None,
    package_dirs: Sequence[str | os.PathLike[str]],
    gravity: float | None,
    chain: tuple[str, str] | None = None,
) -> Robot:
    from example_robot_data.robots_loader import readParamsFromSrdf

    try:
        full, loader, urdf, model_path = _erd_model(name)
    except URDFError as err:
        raise URDFError(f"example-robot-data robot {name!r} cannot be used: {err}") from None
    dirs = [os.path.join(model_path, "../.."), *map(str, package_dirs)]
    info = ERD_ARMS.get(name, {})
    # the SRDF reference posture, when there is one, is a sensible start configuration
    q0 = pin.neutral(full)
    if loader.srdf_filename:
        srdf = os.path.join(model_path, loader.path, loader.srdf_subpath, loader.srdf_filename)
        try:
            with _captured_stderr():
                q0 = np.asarray(readParamsFromSrdf(full, srdf, False, loader.has_rotor_parameters, loader.ref_posture))
        except (RuntimeError, ValueError, OSError, KeyError) as err:
            warnings.warn(f"{name}: no reference posture in {srdf} ({err}); starting from neutral", stacklevel=3)
            q0 = pin.neutral(full)
    end_effector = info.get("end_effector")
    lock = _erd_locks(name, full) if locks is None else locks
    if chain is not None:
        lock = tuple(sorted(set(lock) | set(off_chain_joints(full, *chain))))
        end_effector = chain[1]
    kind = _erd_kind(name, loader)
    return load_urdf(
        urdf,
        package_dirs=dirs,
        gravity=9.81 if gravity is None else gravity,
        lock_joints=lock,
        q_start=q0,
        end_effector=end_effector,
        name=f"{name}@{chain[0]}:{chain[1]}" if chain else name,
        spec={"kind": "erd", "name": name, "lock_joints": list(lock), "chain": list(chain) if chain else None},
        description=f"example-robot-data {kind}",
    )


class _Mimic(NamedTuple):
    """A URDF ``<mimic>`` element: the joint followed, and q = multiplier * q_leader + offset."""

    leader: str
    multiplier: float
    offset: float


def _followers(mimics: dict[str, _Mimic], leaders: set[str]) -> list[str]:
    """The joints that mimic one of ``leaders``, directly or through another follower, each
    after the joint it follows (``mimics``: follower -> its :class:`_Mimic`)."""
    found: list[str] = []
    grew = True
    while grew:
        grew = False
        for follower, m in mimics.items():
            if follower not in leaders and follower not in found and (m.leader in leaders or m.leader in found):
                found.append(follower)
                grew = True
    return found


def _check_mimic_locks(names: Sequence[str], mimics: dict[str, _Mimic]) -> None:
    """A model that keeps mimic joints locks a follower only with the joint it follows."""
    for name in names:
        if name in mimics and mimics[name].leader not in names:
            raise InputError(
                f"cannot lock {name!r} alone: it is a mimic joint, it moves with {mimics[name].leader!r} "
                "(lock that joint, and its mimic joints are locked with it)"
            )


def _follow(model: pin.Model, q: FloatArray, mimics: dict[str, _Mimic], followers: list[str]) -> FloatArray:
    """``q`` with each of ``followers`` (independent joints of ``model``) where the file's
    relation puts it: angle = multiplier * leader's angle + offset, for 1-coordinate and
    continuous (cos, sin) joints alike."""
    q = np.array(q, dtype=float)

    def angle(j: int) -> float:
        i = model.joints[j].idx_q
        return float(math.atan2(q[i + 1], q[i])) if model.joints[j].nq == 2 else float(q[i])

    for name in followers:
        f, m = model.getJointId(name), mimics[name]
        if not model.existJointName(m.leader) or model.joints[f].nq not in (1, 2):
            continue
        value = m.multiplier * angle(model.getJointId(m.leader)) + m.offset
        i = model.joints[f].idx_q
        q[i : i + model.joints[f].nq] = [math.cos(value), math.sin(value)] if model.joints[f].nq == 2 else [value]
    return q


def off_chain_joints(model: pin.Model, base: str, tip: str) -> list[str]:
    """The moving joints not on the kinematic path from frame ``base`` down to frame ``tip``
    (lock them to keep only that sub-chain, e.g. a mobile manipulator's arm). ``tip`` must
    be below ``base``: a frame of another branch of a tree is one :class:`InputError`."""
    b, t = (model.frames[frame_id(model, f)].parentJoint for f in (base, tip))
    path = set(model.supports[t]) - set(model.supports[b])
    if not path:
        raise InputError(f"frame {tip!r} is not below frame {base!r}: no joint between them")
    if b not in model.supports[t]:  # base's joint does not carry tip: another branch
        raise InputError(
            f"frame {tip!r} is not below frame {base!r}: they are on different branches "
            "(a chain runs from a frame down to a frame it carries)"
        )
    return [model.names[j] for j in range(1, model.njoints) if j not in path and model.joints[j].nv > 0]


#: how far (relative to the trace) the largest principal moment of a URDF link's inertia
#: may exceed the sum of the other two before loading warns (a CAD export's rounding)
INERTIA_RTOL = 1e-6
#: [kg m^2] an excess below this is numerical noise, whatever the trace (a link's inertia
#: written as 1e-20-sized values is a zero inertia)
INERTIA_ATOL = 1e-12


def triangle_excess(inertia: ArrayLike) -> tuple[FloatArray, float]:
    """The principal moments (ascending) of a 3x3 rotational inertia, and how far the
    largest exceeds the sum of the other two, ``I3 - I1 - I2`` [kg m^2], relative to the sum
    of the moments' sizes (0 for a zero inertia): a rigid body's moments satisfy
    ``I1 + I2 >= I3``, an excess <= 0."""
    matrix = np.asarray(inertia, dtype=float)
    moments = np.linalg.eigvalsh(0.5 * (matrix + matrix.T))
    size = float(np.sum(np.abs(moments)))
    gap = float(moments[2] - moments[0] - moments[1])
    return moments, (gap / size if gap > INERTIA_ATOL else 0.0)


def _check_urdf_syntax(path: Path, *, warn: bool = True) -> dict[str, _Mimic]:
    """Check the file before Pinocchio sees it, so a broken file gets a message that names
    the broken element (the C++ parser only says the model is invalid). With ``warn``, one
    :class:`~smcpin.errors.ModelWarning` names the moving links whose inertia no rigid body
    has (principal moments breaking ``I1 + I2 >= I3`` by more than :data:`INERTIA_RTOL` of
    their sum and :data:`INERTIA_ATOL`); an inertia about one axis only (the two other
    moments 0, a rotor of a planar model such as ``ferrara2007``'s) is taken as the model of
    that rotation alone."""
    import yourdfpy
    from lxml import etree

    try:
        root = etree.parse(str(path), parser=etree.XMLParser(remove_blank_text=True)).getroot()
    except (etree.XMLSyntaxError, OSError) as err:
        raise URDFError(f"malformed URDF {path}: not well-formed XML: {err}") from err
    if root.tag != "robot":
        raise URDFError(f"malformed URDF {path}: the root element is <{root.tag}>, expected <robot>")
    logger = logging.getLogger("yourdfpy")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as err:
        raise URDFError(f"malformed URDF {path}: {type(err).__name__}: {err}") from err
    finally:
        logger.setLevel(level)
    robot = urdf.robot
    links = {link.name for link in robot.links}
    joints = {joint.name for joint in robot.joints}
    parent_joint: dict[str, Any] = {}  # link -> the joint it hangs from
    for joint in robot.joints:
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise URDFError(
                    f"malformed URDF {path}: joint {joint.name!r} has {role} link {link!r}, which is not defined"
                )
        if joint.parent == joint.child:
            raise URDFError(
                f"malformed URDF {path}: joint {joint.name!r} has link {joint.child!r} as both parent and child"
            )
        if joint.child in parent_joint:
            raise URDFError(
                f"malformed URDF {path}: link {joint.child!r} is the child of two joints, "
                f"{parent_joint[joint.child].name!r} and {joint.name!r} (a closed loop; smcpin simulates trees)"
            )
        parent_joint[joint.child] = joint
        if joint.mimic is not None and joint.mimic.joint not in joints:
            raise URDFError(
                f"malformed URDF {path}: joint {joint.name!r} mimics the undefined joint {joint.mimic.joint!r}"
            )
    roots = sorted(links - set(parent_joint))
    if len(roots) != 1:
        raise URDFError(f"malformed URDF {path}: expected one root link, found {roots or 'none'}")
    for link in robot.links:  # up from every link to the root: a cycle of joints never gets there
        above: list[str] = []
        at = link.name
        while at in parent_joint and at not in above:
            above.append(at)
            at = parent_joint[at].parent
        if at in above:
            loop = ", ".join(repr(parent_joint[k].name) for k in reversed(above[above.index(at) :]))
            raise URDFError(
                f"malformed URDF {path}: joints {loop} form a cycle "
                f"(link {at!r} hangs below itself, not from the root {roots[0]!r}; smcpin simulates trees)"
            )
    # links welded to the root (fixed joints all the way up) never move: their inertia is moot
    welded = set(roots)
    for link in links:
        chain: list[str] = []
        at = link
        while at in parent_joint and parent_joint[at].type == "fixed" and len(chain) <= len(links):
            chain.append(at)
            at = parent_joint[at].parent
        if at in welded:
            welded.update(chain)
    impossible: list[str] = []
    for link in robot.links:
        inertial = link.inertial
        if inertial is None or link.name in welded:
            continue
        if inertial.mass is not None and not inertial.mass >= 0:
            raise URDFError(f"malformed URDF {path}: link {link.name!r} has mass {inertial.mass}, expected >= 0")
        if inertial.inertia is not None:
            inertia = np.asarray(inertial.inertia, dtype=float)
            if not np.all(np.isfinite(inertia)) or np.linalg.eigvalsh(0.5 * (inertia + inertia.T)).min() < -1e-12:
                raise URDFError(
                    f"malformed URDF {path}: link {link.name!r} has an inertia that is not positive "
                    f"semi-definite: {inertia.tolist()}"
                )
            moments, excess = triangle_excess(inertia)
            one_axis = moments[1] <= 1e-12 * moments[2]  # about one axis only: a planar model's rotor
            if excess > INERTIA_RTOL and not one_axis:
                impossible.append(f"{link.name!r} ({', '.join(f'{m:.4g}' for m in moments)})")
    if impossible and warn:
        shown = ", ".join(impossible[:3]) + (f" and {len(impossible) - 3} more" if len(impossible) > 3 else "")
        one = len(impossible) == 1
        warnings.warn(
            f"{path.name}: {'link' if one else 'links'} {shown} {'has' if one else 'have'} principal moments of "
            "inertia that no rigid body has (I1 + I2 < I3); it simulates as the file says",
            ModelWarning,
            stacklevel=user_stacklevel(),
        )
    for joint in robot.joints:
        if joint.type in ("revolute", "continuous", "prismatic") and joint.axis is not None:
            if not np.linalg.norm(np.asarray(joint.axis, dtype=float)) > 1e-12:
                raise URDFError(f"malformed URDF {path}: joint {joint.name!r} has a zero axis")
    return {
        joint.name: _Mimic(
            joint.mimic.joint,
            1.0 if joint.mimic.multiplier is None else float(joint.mimic.multiplier),
            0.0 if joint.mimic.offset is None else float(joint.mimic.offset),
        )
        for joint in robot.joints
        if joint.mimic is not None
    }


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom prints its errors there)."""
    out: list[str] = []
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (e.g. captured by a test runner)
        yield out
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield out
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read().decode(errors="replace").strip())


def default_end_effector(model: pin.Model) -> str:
    """The frame a robot loaded from ``model`` takes as its end effector (the one farthest
    down the arm, not on a finger)."""
    return _tool_frame(model)


def _tool_frame(model: pin.Model, locked: Sequence[str] = ()) -> str:
    """The default end effector: the frame farthest down the arm, and not on a finger.

    Frames fixed to the world are passed over where a joint moves one; frames past a
    gripper or finger joint (a moving one of :func:`gripper_joints`, a locked one whose name
    has a word of :data:`GRIPPER_WORDS`, or a fixed one whose name has a word of
    :data:`FINGER_WORDS`) too, unless nothing else is left (a hand). Among
    the rest wins the deepest by joints, then by frames (a tool frame fixed past the last
    link beats the link), the last on ties."""
    frames = model.frames
    fingers = {str(n) for n in locked if _words(str(n)) & GRIPPER_WORDS} | set(gripper_joints(model))
    joint_depth, on_finger_joint = [0] * model.njoints, [False] * model.njoints
    for j in range(1, model.njoints):
        parent = model.parents[j]
        joint_depth[j] = joint_depth[parent] + 1
        on_finger_joint[j] = on_finger_joint[parent] or model.names[j] in fingers
    depth: dict[int, tuple[int, bool]] = {0: (0, False)}  # frame -> (frames from the root, past a finger)
    for f in range(len(frames)):
        path = []
        while f not in depth and f not in path:  # up to a known frame (a loop ends at the root)
            path.append(f)
            f = frames[f].parentFrame
        d, past = depth.get(f, (0, False))
        for g in reversed(path):
            is_joint = frames[g].type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT)
            name = frames[g].name
            d, past = d + 1, past or (is_joint and (name in fingers or bool(_words(name) & FINGER_WORDS)))
            depth[g] = (d, past)

    def key(f: int) -> tuple[int, int, int]:
        return joint_depth[frames[f].parentJoint], depth[f][0], f

    # a frame fixed to the world moves with no joint: never the end effector where one moves
    # (a one-finger robot, whose every link lies past a fixed "finger" joint, keeps its tip)
    moving = [f for f in range(1, len(frames)) if frames[f].parentJoint != 0]
    arm = [f for f in moving if not (on_finger_joint[frames[f].parentJoint] or depth[f][1])]
    return str(frames[max(arm or moving or range(len(frames)), key=key)].name)
