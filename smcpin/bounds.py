"""Declared uncertainty: the bounds a designer states about the truth, for design rules."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from smcpin._validate import finite_float
from smcpin.errors import InputError

#: the uncertainty the designs assume where the user declares none (ours: the standard
#: scenario of ``smcpin matrix``): an unknown payload of this share of the arm's mass at its
#: end effector, and per-link relative mass and length errors up to these
DEFAULT_PAYLOAD_FRACTION = 0.2
DEFAULT_MASS_ERROR = 0.1
DEFAULT_LENGTH_ERROR = 0.05


@dataclass(frozen=True)
class Bounds:
    """What the designer declares about the truth: bounds, not the truth itself. A law's
    design rule may use them to choose its gains (as the papers' conditions do), never to
    correct its model.

    Attributes:
        payload: [kg] the heaviest unknown payload, at ``frame``.
        frame: where it may sit (None: the robot's end effector).
        mass_error, length_error: bounds of the relative per-link errors of the nominal
            model (``nominal = (1 - error) * true``, the error in ``[-bound, bound]``).
    """

    payload: float = 0.0
    frame: str | None = None
    mass_error: float = 0.0
    length_error: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "payload", finite_float("payload bound", self.payload, nonnegative=True))
        for name in ("mass_error", "length_error"):
            value = finite_float(f"{name} bound", getattr(self, name), nonnegative=True)
            if value >= 1.0:
                raise InputError(f"{name} bound must be below 1, got {value}")
            object.__setattr__(self, name, value)

    def inertia_range(self) -> tuple[float, float]:
        """The factors by which a true link's inertia may exceed or fall short of the
        nominal one: mass ``1 / (1 -+ e_m)`` times length squared ``1 / (1 -+ e_l)^2``."""
        lo = 1.0 / ((1.0 + self.mass_error) * (1.0 + self.length_error) ** 2)
        hi = 1.0 / ((1.0 - self.mass_error) * (1.0 - self.length_error) ** 2)
        return lo, hi

    def to_dict(self) -> dict[str, Any]:
        """The bounds as a run's settings record them (``bounds``)."""
        return {
            "payload": self.payload,
            "frame": self.frame,
            "mass_error": self.mass_error,
            "length_error": self.length_error,
        }


def default_bounds(model: Any) -> Bounds:
    """The default set for an arm (a ``pinocchio.Model``), which the designs assume where the
    user declares no bounds: a payload of ``DEFAULT_PAYLOAD_FRACTION`` of its mass at the end
    effector, mass errors up to ``DEFAULT_MASS_ERROR`` and length errors up to
    ``DEFAULT_LENGTH_ERROR`` per link. ``Bounds()`` (all zero) declares an exact model."""
    import pinocchio as pin

    mass = float(pin.computeTotalMass(model))
    return Bounds(
        payload=DEFAULT_PAYLOAD_FRACTION * mass, mass_error=DEFAULT_MASS_ERROR, length_error=DEFAULT_LENGTH_ERROR
    )
