"""Analytic reference trajectories: position, velocity, acceleration and jerk.

Every reference is a frozen dataclass over ``dim`` channels (joints or outputs) and is
evaluated on a whole time grid at once (:meth:`Reference.evaluate`), so the simulator can
tabulate it before the loop and the loop pays nothing for it.
"""

from __future__ import annotations

import math
import shlex
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smcpin._validate import finite_float, vector
from smcpin.errors import InputError, UnknownNameError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ReferenceSamples:
    """A reference tabulated on a time grid; each array has shape ``(len(time), dim)``."""

    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray


class Reference(ABC):
    """Base of all references. Subclasses are frozen dataclasses with a ``kind`` name."""

    kind: ClassVar[str]
    #: parameters the command line form must give (the others have natural defaults)
    required: ClassVar[tuple[str, ...]] = ()

    @property
    @abstractmethod
    def dim(self) -> int:
        """Number of channels."""

    @abstractmethod
    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Position, velocity, acceleration, jerk at times ``t`` (shape ``(m,)``)."""

    def evaluate(self, t: ArrayLike) -> ReferenceSamples:
        """Evaluate on the times ``t`` (a scalar or 1-D array) [s]."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if tt.ndim != 1:
            raise InputError(f"reference times must be a scalar or 1-D array, got shape {tt.shape}")
        p, v, a, j = self._evaluate(tt[:, None])
        shape = (tt.shape[0], self.dim)
        return ReferenceSamples(
            tt,
            np.broadcast_to(p, shape).copy(),
            np.broadcast_to(v, shape).copy(),
            np.broadcast_to(a, shape).copy(),
            np.broadcast_to(j, shape).copy(),
        )

    def to_dict(self) -> dict[str, Any]:
        """Parameters as plain JSON-ready values, with ``kind``."""
        out: dict[str, Any] = {"kind": self.kind}
        for key, value in asdict(self).items():  # type: ignore[call-overload]
            out[key] = np.asarray(value).tolist()
        return out


def _vectors(names: tuple[str, ...], values: tuple[Any, ...]) -> list[FloatArray]:
    """Validate a set of per-channel parameters that must share one length."""
    arrays = [np.atleast_1d(np.asarray(v, dtype=float)) for v in values]
    n = max(a.shape[0] for a in arrays)
    return [vector(name, a if a.shape[0] != 1 else a[0], n) for name, a in zip(names, arrays, strict=True)]


@dataclass(frozen=True)
class Cycloidal(Reference):
    """Lee (1991) eq. (47): rest-to-rest cycloid from ``start`` to ``end`` in ``duration``.

    .. math:: q_r(t) = q_i + (q_f - q_i)\\left(\\frac{t}{T} - \\frac{1}{2\\pi}\\sin\\frac{2\\pi t}{T}\\right)

    Held at ``end`` after ``duration``.
    """

    kind: ClassVar[str] = "cycloidal"
    required: ClassVar[tuple[str, ...]] = ("end", "duration")
    start: Any = 0.0  # [rad] or output units
    end: Any = 1.0  # [rad]
    duration: float = 2.0  # T [s]

    def __post_init__(self) -> None:
        a, b = _vectors(("start", "end"), (self.start, self.end))
        object.__setattr__(self, "start", a)
        object.__setattr__(self, "end", b)
        object.__setattr__(self, "duration", finite_float("duration", self.duration, positive=True))

    @property
    def dim(self) -> int:
        return int(self.start.shape[0])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        T = self.duration
        tc = np.clip(t, 0.0, T)
        moving = (t >= 0.0) & (t <= T)
        w = 2.0 * math.pi / T
        d = self.end - self.start
        p = self.start + d * (tc / T - np.sin(w * tc) / (2.0 * math.pi))
        v = np.where(moving, d / T * (1.0 - np.cos(w * tc)), 0.0)
        a = np.where(moving, d / T * w * np.sin(w * tc), 0.0)
        j = np.where(moving, d / T * w * w * np.cos(w * tc), 0.0)
        return p, v, a, j


@dataclass(frozen=True)
class CriticallyDampedExponential(Reference):
    """Ferrara & Magnani (2007) eq. (22): the step response of a critically damped pair.

    .. math:: z_r(t) = z_0 + A\\,(1 - e^{-\\lambda t} - \\lambda t\\, e^{-\\lambda t})

    The paper: ``A = (1.6, 3.2)`` rad, ``lambda = 8`` 1/s, ``z_0 = 0``.
    """

    kind: ClassVar[str] = "exponential"
    required: ClassVar[tuple[str, ...]] = ("amplitude", "rate")
    amplitude: Any = 1.0  # A
    rate: float = 8.0  # lambda [1/s]
    offset: Any = 0.0  # z_0

    def __post_init__(self) -> None:
        a, z0 = _vectors(("amplitude", "offset"), (self.amplitude, self.offset))
        object.__setattr__(self, "amplitude", a)
        object.__setattr__(self, "offset", z0)
        object.__setattr__(self, "rate", finite_float("rate", self.rate, positive=True))

    @property
    def dim(self) -> int:
        return int(self.amplitude.shape[0])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        lam, A = self.rate, self.amplitude
        tp = np.maximum(t, 0.0)
        e = np.exp(-lam * tp)
        p = self.offset + A * (1.0 - (1.0 + lam * tp) * e)
        v = A * lam**2 * tp * e
        a = A * lam**2 * (1.0 - lam * tp) * e
        j = A * lam**3 * (lam * tp - 2.0) * e
        return p, v, a, j


@dataclass(frozen=True)
class CosineRiseHold(Reference):
    """Jezernik, Curk & Harnik (1994) eqs. (29)-(31): half a cosine, then held.

    .. math:: q_r(t) = q_0 + \\frac{\\Delta q}{2}(1 - \\cos\\Omega t),\\quad t < \\pi/\\Omega

    and ``q_0 + Delta q`` afterwards.
    """

    kind: ClassVar[str] = "cosine"
    required: ClassVar[tuple[str, ...]] = ("delta", "omega")
    delta: Any = 1.0  # Delta q [rad]
    omega: float = math.pi  # Omega [rad/s]: the rise lasts pi / Omega
    offset: Any = 0.0  # q_0

    def __post_init__(self) -> None:
        d, q0 = _vectors(("delta", "offset"), (self.delta, self.offset))
        object.__setattr__(self, "delta", d)
        object.__setattr__(self, "offset", q0)
        object.__setattr__(self, "omega", finite_float("omega", self.omega, positive=True))

    @property
    def dim(self) -> int:
        return int(self.delta.shape[0])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        W, half = self.omega, 0.5 * self.delta
        rising = (t >= 0.0) & (t < math.pi / W)
        tc = np.clip(t, 0.0, math.pi / W)
        p = self.offset + half * (1.0 - np.cos(W * tc))
        v = np.where(rising, half * W * np.sin(W * tc), 0.0)
        a = np.where(rising, half * W**2 * np.cos(W * tc), 0.0)
        j = np.where(rising, -half * W**3 * np.sin(W * tc), 0.0)
        return p, v, a, j


@dataclass(frozen=True)
class Quintic(Reference):
    """Rest-to-rest quintic polynomial (zero velocity and acceleration at both ends)."""

    kind: ClassVar[str] = "quintic"
    required: ClassVar[tuple[str, ...]] = ("end", "duration")
    start: Any = 0.0
    end: Any = 1.0
    duration: float = 2.0  # [s]

    def __post_init__(self) -> None:
        a, b = _vectors(("start", "end"), (self.start, self.end))
        object.__setattr__(self, "start", a)
        object.__setattr__(self, "end", b)
        object.__setattr__(self, "duration", finite_float("duration", self.duration, positive=True))

    @property
    def dim(self) -> int:
        return int(self.start.shape[0])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        T, d = self.duration, self.end - self.start
        s = np.clip(t / T, 0.0, 1.0)
        moving = (t >= 0.0) & (t <= T)
        p = self.start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v = np.where(moving, d / T * (30 * s**2 - 60 * s**3 + 30 * s**4), 0.0)
        a = np.where(moving, d / T**2 * (60 * s - 180 * s**2 + 120 * s**3), 0.0)
        j = np.where(moving, d / T**3 * (60 - 360 * s + 360 * s**2), 0.0)
        return p, v, a, j


@dataclass(frozen=True)
class Sinusoid(Reference):
    """``offset + amplitude * sin(2 pi frequency t + phase)`` per channel."""

    kind: ClassVar[str] = "sinusoid"
    required: ClassVar[tuple[str, ...]] = ("amplitude", "frequency")
    amplitude: Any = 0.2
    frequency: Any = 0.5  # [Hz]
    phase: Any = 0.0  # [rad]
    offset: Any = 0.0

    def __post_init__(self) -> None:
        a, f, ph, c = _vectors(
            ("amplitude", "frequency", "phase", "offset"),
            (self.amplitude, self.frequency, self.phase, self.offset),
        )
        if np.any(f < 0):
            raise InputError(f"frequency must be non-negative, got {f.tolist()}")
        for key, value in zip(("amplitude", "frequency", "phase", "offset"), (a, f, ph, c), strict=True):
            object.__setattr__(self, key, value)

    @property
    def dim(self) -> int:
        return int(self.amplitude.shape[0])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        w = 2.0 * math.pi * self.frequency
        arg = w * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        A = self.amplitude
        return self.offset + A * s, A * w * c, -A * w**2 * s, -A * w**3 * c


@dataclass(frozen=True)
class Constant(Reference):
    """Hold ``value`` (a set-point regulation task)."""

    kind: ClassVar[str] = "constant"
    required: ClassVar[tuple[str, ...]] = ("value",)
    value: Any = field(default=0.0)

    def __post_init__(self) -> None:
        (v,) = _vectors(("value",), (self.value,))
        object.__setattr__(self, "value", v)

    @property
    def dim(self) -> int:
        return int(self.value.shape[0])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        z = np.zeros_like(t) * self.value
        return self.value + z, z, z, z


REFERENCES: dict[str, type[Reference]] = {
    cls.kind: cls for cls in (Cycloidal, CriticallyDampedExponential, CosineRiseHold, Quintic, Sinusoid, Constant)
}


def reference_from_dict(spec: dict[str, Any]) -> Reference:
    """Rebuild a reference from :meth:`Reference.to_dict` output."""
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in REFERENCES:
        raise UnknownNameError("reference kind", str(kind), sorted(REFERENCES))
    cls = REFERENCES[kind]
    allowed = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    for key in spec:
        if key not in allowed:
            raise InputError(f"reference {kind!r} has no parameter {key!r}; expected: {', '.join(sorted(allowed))}")
    try:
        return cls(**spec)
    except TypeError as err:  # pragma: no cover - guarded above
        raise InputError(f"bad parameters for reference {kind!r}: {err}") from err


def parse_reference(text: str, defaults: dict[str, Any] | None = None) -> Reference:
    """Parse the command line form ``"KIND key=value key=v1,v2 ..."``.

    Vectors are comma-separated. ``defaults`` fills parameters not given (the command line
    passes the robot's start coordinates as ``start`` and ``offset``); the parameters in the
    kind's ``required`` must be given.

    Example:
        ``parse_reference("cycloidal start=0,0 end=1.047,-1.047 duration=2")``
    """
    try:
        parts = shlex.split(text)
    except ValueError as err:
        raise InputError(f"cannot parse reference {text!r}: {err}") from err
    if not parts:
        raise InputError("empty reference; expected 'KIND key=value ...'")
    spec: dict[str, Any] = {"kind": parts[0]}
    if parts[0] not in REFERENCES:
        raise UnknownNameError("reference kind", parts[0], sorted(REFERENCES))
    allowed = {f.name for f in fields(REFERENCES[parts[0]])}  # type: ignore[arg-type]
    for key, value in (defaults or {}).items():
        if key in allowed:
            spec[key] = value
    given: set[str] = set()
    for item in parts[1:]:
        key, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"reference parameter {item!r} is not of the form key=value")
        if key not in allowed:
            raise InputError(f"reference {parts[0]!r} has no parameter {key!r}; expected: {', '.join(sorted(allowed))}")
        try:
            numbers = [float(x) for x in value.split(",")]
        except ValueError as err:
            raise InputError(f"reference parameter {key}={value!r} is not a number list") from err
        spec[key] = numbers[0] if len(numbers) == 1 else numbers
        given.add(key)
    missing = [name for name in REFERENCES[parts[0]].required if name not in given]
    if missing:
        raise InputError(f"reference {parts[0]!r} needs {', '.join(missing)} (e.g. {_EXAMPLES[parts[0]]!r})")
    return reference_from_dict(spec)


_EXAMPLES = {
    "cycloidal": "cycloidal start=0,0 end=1.047,-1.047 duration=2",
    "exponential": "exponential amplitude=1.6,1.6 rate=8",
    "cosine": "cosine delta=-1.5,1.5 omega=2.6",
    "quintic": "quintic end=0.5,-0.5 duration=2",
    "sinusoid": "sinusoid amplitude=0.2 frequency=0.5",
    "constant": "constant value=0.3,-0.2",
}
