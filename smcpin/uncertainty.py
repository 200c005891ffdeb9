"""True vs. nominal: payloads on the true arm, relative mass and length errors on the nominal.

The URDF describes the true arm. :func:`true_model` adds the payloads a controller does not
know about; :func:`nominal_model` derives what a controller believes, with relative errors
on each body's mass and length and without the payloads.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from smcpin._validate import check_seed, finite_float, floats, vector
from smcpin._value import ByValue
from smcpin.errors import InputError, ShapeError
from smcpin.robots import attach_inertia, link_joints, triangle_excess

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Payload(ByValue):
    """A rigid payload attached to a frame of the true arm.

    Attributes:
        mass: [kg], > 0.
        frame: name of the frame it is attached to (None: the robot's end effector).
        offset: [m] position of the payload's centre of mass in that frame.
        inertia: [kg m^2] 3x3 rotational inertia about its centre of mass, in the frame's
            axes: symmetric, positive semi-definite, with principal moments that a rigid body
            has (``I1 + I2 >= I3``); None (the default) is a point mass.
    """

    mass: float
    frame: str | None = None
    offset: Any = (0.0, 0.0, 0.0)
    inertia: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", finite_float("payload mass", self.mass, positive=True))
        if self.frame is not None and (not isinstance(self.frame, str) or not self.frame):
            raise InputError(f"payload frame must be a frame's name (or None: the end effector), got {self.frame!r}")
        object.__setattr__(self, "offset", vector("payload offset", self.offset, 3, broadcast=False))
        if self.inertia is not None:
            inertia = np.asarray(self.inertia, dtype=float)
            if inertia.shape != (3, 3):
                raise ShapeError("payload inertia", "(3, 3)", inertia.shape)
            if not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T):
                raise InputError("payload inertia must be a finite symmetric 3x3 matrix")
            if np.linalg.eigvalsh(inertia).min() < 0:
                raise InputError("payload inertia must be positive semi-definite")
            moments, excess = triangle_excess(inertia)
            if excess > 1e-9:  # (beyond rounding: a flat disk's I1 + I2 = I3 is a body)
                raise InputError(
                    f"payload inertia has principal moments {', '.join(f'{m:.4g}' for m in moments)}, which no "
                    f"rigid body has: expected I1 + I2 >= I3, got {moments[0] + moments[1]:.4g} < {moments[2]:.4g}"
                )
            object.__setattr__(self, "inertia", inertia)

    def spatial_inertia(self) -> pin.Inertia:
        """The payload's spatial inertia expressed in its frame."""
        rot = np.zeros((3, 3)) if self.inertia is None else self.inertia
        return pin.Inertia(self.mass, self.offset, rot)

    def to_dict(self) -> dict[str, Any]:
        """The payload as a run's settings record it (under ``uncertainty``)."""
        return {
            "mass": self.mass,
            "frame": self.frame,
            "offset": self.offset.tolist(),
            "inertia": None if self.inertia is None else np.asarray(self.inertia).tolist(),
        }


@dataclass(frozen=True, eq=False)
class ModelError(ByValue):
    """Relative errors of the nominal model: ``nominal = (1 - error) * true``.

    A positive error means the controller underestimates (Lee 1991's 10 % case with the
    default sign: nominal masses and lengths are 0.9 times the true ones). Each error is a
    scalar for every link or one value per link, in the order of
    :func:`smcpin.robots.link_joints` (the joints that carry a link, a finger that mimics
    another included; rotors modelled as mimic joints, :func:`smcpin.robots.rotor_joints`,
    are motor data, known from a datasheet, and are not scaled).
    ``ModelError.random`` draws seeded errors.

    Attributes:
        mass: relative mass error per link (also scales the rotational inertia).
        length: relative length error per link: scales the placements of the joints and
            frames carried by the link and its centre of mass (and its rotational
            inertia by the square).
    """

    mass: Any = 0.0
    length: Any = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "length"):
            value = floats(f"{name} error", getattr(self, name))
            if not np.all(np.isfinite(value)):
                raise InputError(f"{name} error must be finite, got {value.tolist()}")
            if np.any(value >= 1.0):
                raise InputError(f"{name} error must be below 1 (nominal = (1 - error) * true), got {value.tolist()}")
            if value.ndim > 1:
                raise ShapeError(f"{name} error", "a scalar or one value per body", value.shape)
            object.__setattr__(self, name, value)

    @classmethod
    def random(cls, bound: float, n_links: int, seed: int = 0, *, mass: bool = True, length: bool = True) -> ModelError:
        """Errors drawn uniformly in ``[-bound, bound]`` per link, with a seeded generator."""
        b = finite_float("error bound", bound, nonnegative=True)
        if b >= 1.0:
            raise InputError(f"error bound must be below 1, got {b}")
        rng = np.random.default_rng(check_seed(seed))
        m = rng.uniform(-b, b, n_links) if mass else np.zeros(n_links)
        ell = rng.uniform(-b, b, n_links) if length else np.zeros(n_links)
        return cls(mass=m, length=ell)

    def scales(self, model: pin.Model) -> tuple[FloatArray, FloatArray]:
        """Multipliers ``(1 - mass_error, 1 - length_error)`` per joint id (0 for the universe;
        1 for mimic rotors, :func:`smcpin.robots.rotor_joints`, which are not scaled)."""
        links = link_joints(model)
        out = []
        for name in ("mass", "length"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim == 0:
                value = np.full(len(links), float(value))
            if value.shape != (len(links),):
                names = ", ".join(model.names[j] for j in links)
                raise ShapeError(f"{name} error", f"a scalar or ({len(links)},) for the links of {names}", value.shape)
            scale = np.ones(model.njoints)
            scale[links] = 1.0 - value
            out.append(scale)
        return out[0], out[1]

    @property
    def is_zero(self) -> bool:
        """Whether every mass and length error is zero (the nominal model keeps the true
        masses and lengths)."""
        return bool(np.all(np.asarray(self.mass) == 0) and np.all(np.asarray(self.length) == 0))

    def to_dict(self) -> dict[str, Any]:
        """The errors as a run's settings record them (under ``uncertainty``)."""
        return {"mass": np.asarray(self.mass).tolist(), "length": np.asarray(self.length).tolist()}


@dataclass(frozen=True, eq=False)
class Uncertainty(ByValue):
    """What separates the true plant from the controller's nominal model."""

    payloads: tuple[Payload, ...] = ()
    model_error: ModelError = field(default_factory=ModelError)

    def __post_init__(self) -> None:
        payloads = (self.payloads,) if isinstance(self.payloads, Payload) else tuple(self.payloads)
        for p in payloads:
            if not isinstance(p, Payload):
                raise InputError(f"payloads must be Payload objects, got {p!r}")
        object.__setattr__(self, "payloads", payloads)

    def resolved(self, end_effector: str) -> Uncertainty:
        """The same, with payloads that name no frame attached to ``end_effector``."""
        payloads = tuple(p if p.frame else replace(p, frame=end_effector) for p in self.payloads)
        return Uncertainty(payloads=payloads, model_error=self.model_error)

    def to_dict(self) -> dict[str, Any]:
        """The uncertainty as a run's settings record it (under ``uncertainty``)."""
        return {"payloads": [p.to_dict() for p in self.payloads], "model_error": self.model_error.to_dict()}


def true_model(model: pin.Model, payloads: Sequence[Payload] = (), end_effector: str | None = None) -> pin.Model:
    """A copy of ``model`` with each payload's inertia added to the body that carries it.

    The payload's inertia, given in its frame, is moved to the frame's parent joint with
    the frame placement (``placement.act``) and summed with the body inertia, which keeps
    the composite mass, centre of mass and rotational inertia exact.
    """
    if not isinstance(model, pin.Model):
        raise InputError(f"true_model takes a pinocchio.Model (a Robot's .model), got {type(model).__name__}")
    out = model.copy()
    for payload in payloads:
        name = payload.frame or end_effector
        if name is None:
            raise InputError("payload frame not given and the robot has no end effector")
        attach_inertia(out, name, payload.spatial_inertia())
    return out


def nominal_model(model: pin.Model, error: ModelError | None = None) -> pin.Model:
    """A copy of ``model`` with the relative errors of ``error`` applied (payloads excluded).

    For link ``i`` with mass scale ``a = 1 - mass_error[i]`` and length scale
    ``b = 1 - length_error[i]``: its mass becomes ``a m``, its centre of mass ``b c``, its
    rotational inertia about the centre of mass ``a b^2 I``; every joint and frame placed on
    it moves to ``b`` times its offset. The base (universe) and mimic rotors
    (:func:`smcpin.robots.rotor_joints`) keep their own inertia (a rotor carried by a link
    still moves with that link's length); a finger that mimics another is a link, scaled.
    """
    if not isinstance(model, pin.Model):
        raise InputError(f"nominal_model takes a pinocchio.Model (a Robot's .model), got {type(model).__name__}")
    out = model.copy()
    if error is None or error.is_zero:
        return out
    mass_scale, length_scale = error.scales(model)
    for j in range(1, out.njoints):
        a, b = float(mass_scale[j]), float(length_scale[j])
        if a <= 0 or b <= 0:
            raise InputError("nominal masses and lengths must stay positive")
        inertia = out.inertias[j]
        out.inertias[j] = pin.Inertia(a * inertia.mass, b * inertia.lever, a * b * b * inertia.inertia)
    for j in range(1, out.njoints):
        parent = out.parents[j]
        if parent > 0:
            placement = out.jointPlacements[j]
            out.jointPlacements[j] = pin.SE3(placement.rotation, float(length_scale[parent]) * placement.translation)
    for frame in out.frames:
        if frame.parentJoint > 0 and frame.type != pin.FrameType.JOINT:
            b = float(length_scale[frame.parentJoint])
            frame.placement = pin.SE3(frame.placement.rotation, b * frame.placement.translation)
    return out


def parse_payload(text: str) -> Payload:
    """``KG`` or ``KG@FRAME`` (the command line form)."""
    mass, _, frame = text.partition("@")
    try:
        value = float(mass)
    except ValueError as err:
        raise InputError(f"payload {text!r} is not of the form KG[@FRAME]") from err
    return Payload(mass=value, frame=frame or None)


def total_mass_and_com(model: pin.Model, q: ArrayLike) -> tuple[float, FloatArray]:
    """Total mass [kg] and world centre of mass [m] at configuration ``q`` (Pinocchio)."""
    data = model.createData()
    com = pin.centerOfMass(model, data, np.asarray(q, dtype=float))
    return float(data.mass[0]), np.array(com)
