"""External load torques on the joints: ``tau_L(t, q, v) -> (nv,)`` [N m].

A load torque opposes the drive: the joints feel ``tau - tau_L`` (Jezernik, Curk & Harnik
1994: "load torque varying from zero to the nominal value"). Profiles:

- :class:`StepLoad`: ``tau_L = value`` from ``start`` on (0 before);
- :class:`RampLoad`: from 0 at ``start`` to ``value`` at ``start + rise``, then held;
- any callable ``f(t, q, v)`` returning one torque per joint.

The simulator logs the load at every sample (signal ``load``), so an observer's estimate
can be compared with it. A step exactly at a sample time is already seen by the last RK4
stage of the step that ends there (weight 1/6, an impulse of ``value dt / 6``); a step
between samples or a ramp avoids that.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smcpin._validate import finite_float, floats
from smcpin._value import ByValue
from smcpin.errors import InputError

FloatArray = NDArray[np.float64]

LoadTorque = Callable[[float, FloatArray, FloatArray], FloatArray]


def _values(value: ArrayLike) -> FloatArray:
    x = np.atleast_1d(floats("a load torque", value))
    if x.ndim != 1 or not np.all(np.isfinite(x)):
        got = np.asarray(value).tolist()
        raise InputError(f"a load torque must be a finite scalar or one value per joint, got {got}")
    return x


@dataclass(frozen=True, eq=False)
class StepLoad(ByValue):
    """``value`` [N m per joint] from ``start`` [s] on."""

    value: Any
    start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _values(self.value))
        object.__setattr__(self, "start", finite_float("start", self.start, nonnegative=True))

    def __call__(self, t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        return self.value if t >= self.start else 0.0 * self.value  # type: ignore[no-any-return]

    def to_dict(self) -> dict[str, Any]:
        """The load as a run's settings record it (under ``load``)."""
        return {"kind": "step", "value": self.value.tolist(), "start": self.start}


@dataclass(frozen=True, eq=False)
class RampLoad(ByValue):
    """From 0 at ``start`` [s] to ``value`` [N m per joint] at ``start + rise``, then held."""

    value: Any
    start: float = 0.0
    rise: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _values(self.value))
        object.__setattr__(self, "start", finite_float("start", self.start, nonnegative=True))
        object.__setattr__(self, "rise", finite_float("rise", self.rise, positive=True))

    def __call__(self, t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        s = min(max((t - self.start) / self.rise, 0.0), 1.0)
        return s * self.value  # type: ignore[no-any-return]

    def to_dict(self) -> dict[str, Any]:
        """The load as a run's settings record it (under ``load``)."""
        return {"kind": "ramp", "value": self.value.tolist(), "start": self.start, "rise": self.rise}


def parse_load(text: str) -> StepLoad | RampLoad:
    """A load from text: ``'step value=40,15 [start=0.5]'`` or ``'ramp value=40,15 [start=0.5]
    [rise=1]'`` (values per joint [N m], times [s])."""
    words = text.split()
    kinds = {"step": StepLoad, "ramp": RampLoad}
    if not words or words[0] not in kinds:
        raise InputError(f"load {text!r}: expected 'step value=V1,V2,...' or 'ramp value=... start=T rise=S'")
    cls = kinds[words[0]]
    allowed = {"value", "start"} | ({"rise"} if cls is RampLoad else set())
    args: dict[str, Any] = {}
    for word in words[1:]:
        key, sep, value = word.partition("=")
        if not sep or key not in allowed:
            raise InputError(f"load {text!r}: {word!r} is not one of {', '.join(sorted(k + '=' for k in allowed))}")
        if key in args:
            raise InputError(f"load {text!r}: {key}= given twice")
        try:
            numbers = [float(x) for x in value.split(",")]
        except ValueError:
            raise InputError(f"load {text!r}: {key} must be numbers, got {value!r}") from None
        if key != "value" and len(numbers) != 1:
            raise InputError(f"load {text!r}: {key} is one time [s], got {value!r}")
        args[key] = numbers if key == "value" else numbers[0]
    if "value" not in args:
        raise InputError(f"load {text!r}: value=... (N m per joint) is required")
    return cls(**args)


def describe(load: Any) -> dict[str, Any] | None:
    """The load's settings entry."""
    if load is None:
        return None
    to_dict = getattr(load, "to_dict", None)
    return to_dict() if callable(to_dict) else {"kind": "function", "repr": repr(load)}
