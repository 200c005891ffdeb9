"""Analytic reference trajectories: position, velocity, acceleration and jerk.

Every reference is a frozen dataclass over ``dim`` channels (joints or outputs) and is
evaluated on a whole time grid at once (:meth:`Reference.evaluate`), so the simulator can
tabulate it before the loop and the loop pays nothing for it.
"""

from __future__ import annotations

import csv
import math
import numbers
import os
import shlex
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smcpin._validate import finite_float, floats, vector
from smcpin._value import ByValue
from smcpin.errors import InputError, ShapeError, UnknownNameError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ReferenceSamples:
    """A reference tabulated on a time grid; each array has shape ``(len(time), dim)``."""

    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray


class Reference(ByValue, ABC):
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

    @property
    def stops_at(self) -> float | None:
        """The time [s] at which the motion ends and the reference holds still; None for a
        reference that never does (a sinusoid, an exponential approach, a constant)."""
        return None

    def to_dict(self) -> dict[str, Any]:
        """Parameters as plain JSON-ready values, with ``kind``."""
        out: dict[str, Any] = {"kind": self.kind}
        for key, value in asdict(self).items():  # type: ignore[call-overload]
            out[key] = np.asarray(value).tolist()
        return out


def _vectors(names: tuple[str, ...], values: tuple[Any, ...]) -> list[FloatArray]:
    """Validate a set of per-channel parameters that must share one length."""
    arrays = [np.atleast_1d(floats(name, v)) for name, v in zip(names, values, strict=True)]
    n = max(a.shape[0] for a in arrays)
    return [vector(name, a if a.shape[0] != 1 else a[0], n) for name, a in zip(names, arrays, strict=True)]


@dataclass(frozen=True, eq=False)
class _RestToRest(Reference):
    """A motion from rest at ``start`` (t = 0) to rest at ``end`` (t = ``duration``), held
    there afterwards."""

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

    @property
    def stops_at(self) -> float:
        return self.duration


@dataclass(frozen=True, eq=False)
class Cycloidal(_RestToRest):
    """Lee (1991) eq. (47): rest-to-rest cycloid from ``start`` to ``end`` in ``duration``.

    .. math:: q_r(t) = q_i + (q_f - q_i)\\left(\\frac{t}{T} - \\frac{1}{2\\pi}\\sin\\frac{2\\pi t}{T}\\right)

    Held at ``end`` after ``duration``.
    """

    kind: ClassVar[str] = "cycloidal"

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


@dataclass(frozen=True, eq=False)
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


@dataclass(frozen=True, eq=False)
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

    @property
    def stops_at(self) -> float:
        return math.pi / self.omega

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        W, half = self.omega, 0.5 * self.delta
        rising = (t >= 0.0) & (t < math.pi / W)
        tc = np.clip(t, 0.0, math.pi / W)
        p = self.offset + half * (1.0 - np.cos(W * tc))
        v = np.where(rising, half * W * np.sin(W * tc), 0.0)
        a = np.where(rising, half * W**2 * np.cos(W * tc), 0.0)
        j = np.where(rising, -half * W**3 * np.sin(W * tc), 0.0)
        return p, v, a, j


@dataclass(frozen=True, eq=False)
class Quintic(_RestToRest):
    """Rest-to-rest quintic polynomial (zero velocity and acceleration at both ends)."""

    kind: ClassVar[str] = "quintic"

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        T, d = self.duration, self.end - self.start
        s = np.clip(t / T, 0.0, 1.0)
        moving = (t >= 0.0) & (t <= T)
        p = self.start + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
        v = np.where(moving, d / T * (30 * s**2 - 60 * s**3 + 30 * s**4), 0.0)
        a = np.where(moving, d / T**2 * (60 * s - 180 * s**2 + 120 * s**3), 0.0)
        j = np.where(moving, d / T**3 * (60 - 360 * s + 360 * s**2), 0.0)
        return p, v, a, j


@dataclass(frozen=True, eq=False)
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


@dataclass(frozen=True, eq=False)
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


@dataclass(frozen=True, eq=False)
class Tabulated(Reference):
    """A trajectory from data: ``values`` (N, m) at the increasing ``times`` (N,) [s],
    interpolated by an interpolating B-spline of odd ``degree`` (scipy's
    ``make_interp_spline``: 5, the default, keeps the acceleration and the jerk
    continuous; 3 keeps the acceleration continuous), whose derivatives give the velocity,
    acceleration and jerk. ``ends="rest"`` makes the velocity and the acceleration (for
    degree 5; the velocity for degree 3) vanish at both ends, as for a motion from rest to
    rest; ``ends="free"`` leaves them to the data (a not-a-knot spline). Before the first
    time and after the last the reference holds the first and the last value, at rest.
    Through two samples with ``ends="rest"`` it is the rest-to-rest quintic.

    Build one from a file with :func:`load_reference` (CSV or ``.npz``) or from waypoints
    with :func:`waypoints`. ``source`` names where the data came from (kept in the run's
    settings, beside the data).
    """

    kind: ClassVar[str] = "tabulated"
    required: ClassVar[tuple[str, ...]] = ("times", "values")
    times: Any = (0.0, 1.0)
    values: Any = (0.0, 0.0)
    degree: int = 5
    ends: str = "rest"
    source: str = ""

    def __post_init__(self) -> None:
        from scipy.interpolate import make_interp_spline

        where = f" of {self.source}" if self.source else ""
        try:
            t = np.asarray(self.times, dtype=float)
            x = np.asarray(self.values, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"the times and values{where} must be numbers") from None
        x = x[:, None] if x.ndim == 1 else x
        if t.ndim != 1 or len(t) < 2:
            raise InputError(f"a tabulated reference needs at least 2 times in a 1-D list, got shape {t.shape}{where}")
        if x.ndim != 2 or x.shape[0] != len(t) or x.shape[1] < 1:
            raise ShapeError(f"values{where}", f"({len(t)}, m): one row per time", x.shape)
        for name, array in (("times", t), ("values", x)):
            bad = np.argwhere(~np.isfinite(array))
            if len(bad):
                raise InputError(f"{name}{where} hold a value that is not a finite number, at sample {bad[0][0] + 1}")
        steps = np.diff(t)
        if (steps <= 0).any():
            k = int(np.flatnonzero(steps <= 0)[0])
            raise InputError(
                f"the times{where} must increase: sample {k + 2} ({t[k + 1]:g} s) does not come after sample {k + 1} "
                f"({t[k]:g} s)"
            )
        if not isinstance(self.degree, numbers.Real) or isinstance(self.degree, bool) or self.degree not in (3, 5):
            raise InputError(f"degree must be 3 or 5 (an odd spline degree), got {self.degree!r}")
        object.__setattr__(self, "degree", int(self.degree))  # 5.0 or numpy's 5 is the degree 5
        if self.ends not in ("rest", "free"):
            raise InputError(f"ends must be 'rest' or 'free', got {self.ends!r}")
        if self.ends == "free" and len(t) <= self.degree:
            raise InputError(
                f"ends='free' needs more than {self.degree} samples for degree {self.degree}, got {len(t)}"
            )
        rest = [(d, np.zeros(x.shape[1])) for d in range(1, (self.degree + 1) // 2)]
        bc = (rest, rest) if self.ends == "rest" else None
        spacing = f"samples {steps.min():.3g} to {steps.max():.3g} s apart, values up to {np.abs(x).max():.3g}"
        try:
            with np.errstate(all="ignore"):
                spline = make_interp_spline(t, x, k=self.degree, bc_type=bc, axis=0)
                derivatives = [spline, *(spline.derivative(d) for d in (1, 2, 3))]
        except (ValueError, np.linalg.LinAlgError) as err:  # times too close or too far for the solve
            raise InputError(f"the reference{where} cannot be fitted by a spline ({spacing}): {err}") from None
        if not all(np.isfinite(f.c).all() for f in derivatives):
            raise InputError(
                f"the reference{where} overflows: its velocity, acceleration or jerk is beyond the floats ({spacing})"
            )
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", x)
        object.__setattr__(self, "_derivatives", derivatives)

    @property
    def dim(self) -> int:
        return int(self.values.shape[1])

    @property
    def stops_at(self) -> float:
        return float(self.times[-1])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        tt = t[:, 0]
        inside = ((tt >= self.times[0]) & (tt <= self.times[-1]))[:, None]
        tc = np.clip(tt, self.times[0], self.times[-1])
        p, v, a, j = (f(tc) for f in self._derivatives)  # type: ignore[attr-defined]
        return p, np.where(inside, v, 0.0), np.where(inside, a, 0.0), np.where(inside, j, 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "times": self.times.tolist(),
            "values": self.values.tolist(),
            "degree": self.degree,
            "ends": self.ends,
            "source": self.source,
        }


def waypoints(points: ArrayLike, durations: ArrayLike, *, degree: int = 5, ends: str = "rest") -> Tabulated:
    """A smooth reference through ``points`` (K, m), reaching point ``k + 1``
    ``durations[k]`` seconds after point ``k`` (K - 1 positive durations), from rest to
    rest by default (:class:`Tabulated`)."""
    try:
        p = np.asarray(points, dtype=float)
        d = np.atleast_1d(np.asarray(durations, dtype=float))
    except (TypeError, ValueError):
        raise InputError("waypoints and their durations must be numbers: points (K, m), durations (K - 1,)") from None
    p = p[:, None] if p.ndim == 1 else p  # a list of numbers: the waypoints of one output, as Tabulated reads it
    if p.ndim != 2 or len(p) < 2:
        raise InputError(f"waypoints must be at least 2 points (K, m), got shape {p.shape}")
    if d.ndim != 1 or len(d) != len(p) - 1:
        raise InputError(f"{len(p)} waypoints need {len(p) - 1} durations, got {d.size}")
    if not (np.isfinite(d).all() and (d > 0).all()):
        raise InputError(f"waypoint durations must be positive, got {d.tolist()}")
    return Tabulated(np.concatenate([[0.0], np.cumsum(d)]), p, degree=degree, ends=ends, source="waypoints")


#: the largest reference file read (a CSV of a 10 min trajectory at 1 kHz is about 10 MB)
MAX_REFERENCE_BYTES = 256 * 2**20


def load_reference(path: str | os.PathLike[str], *, degree: int = 5, ends: str = "rest") -> Tabulated:
    """A :class:`Tabulated` reference from a file: a CSV whose first column is the time
    [s] and each further column an output (joint coordinates, or the law's output), with an
    optional header row of names; or an ``.npz`` holding ``time`` (N,) and ``position``
    (N, m). Every problem (unsorted times, rows of different lengths, a cell that is not a
    number, NaN) is one :class:`InputError` naming the row."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"reference file not found: {p}")
    if not p.is_file():
        raise InputError(f"reference {p} is not a regular file")
    size = p.stat().st_size
    if size > MAX_REFERENCE_BYTES:
        raise InputError(f"reference {p} is {size / 2**20:.0f} MiB, above the {MAX_REFERENCE_BYTES >> 20} MiB read")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        times, values = _npz_reference(p)
    elif suffix == ".csv":
        times, values = _csv_reference(p)
    else:
        raise InputError(f"reference file {p}: expected a .csv or .npz file")
    return Tabulated(times, values, degree=degree, ends=ends, source=p.name)


def _csv_reference(p: Path) -> tuple[FloatArray, FloatArray]:
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark, as spreadsheets write it, is not data
    except UnicodeDecodeError:
        raise InputError(f"reference {p} is not UTF-8 text (a CSV file was expected)") from None
    except OSError as err:
        raise InputError(f"cannot read reference {p}: {err.strerror or err}") from None
    rows = [(k + 1, line) for k, line in enumerate(text.splitlines()) if line.strip() and not line.startswith("#")]
    if rows and all("," not in line for _, line in rows):
        raise InputError(
            f"reference {p}: no line has a comma; expected the time and one column per output, separated by commas"
        )
    # RFC 4180 cells: a quoted number or a header name with a comma in it is one cell
    table = []
    for line_no, line in rows:
        try:
            table.append((line_no, next(csv.reader([line], skipinitialspace=True, strict=True))))
        except csv.Error as err:
            raise InputError(f"reference {p}: line {line_no}: {err} (a quote opened and not closed?)") from None
    if table and not any(_numeric(cell) for cell in table[0][1]):
        table = table[1:]  # a header of names (a row with a number in it is data, checked below)
    if len(table) < 2:
        raise InputError(f"reference {p} has {len(table)} data row(s), expected a time column and at least 2 rows")
    width = len(table[0][1])
    if width < 2:
        raise InputError(
            f"reference {p}: line {table[0][0]} has 1 column, expected the time and one per output, separated by commas"
        )
    data = np.empty((len(table), width))
    for i, (line_no, cells) in enumerate(table):
        if len(cells) != width:
            raise InputError(f"reference {p}: line {line_no} has {len(cells)} columns, the first row {width}")
        for j, cell in enumerate(cells):
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise InputError(
                    f"reference {p}: line {line_no} column {j + 1}: {cell.strip()[:20]!r} is not a number"
                ) from None
            if not math.isfinite(data[i, j]):
                raise InputError(
                    f"reference {p}: line {line_no} column {j + 1} is {cell.strip()!r}, not a finite number"
                )
    return data[:, 0], data[:, 1:]


def _numeric(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _npz_reference(p: Path) -> tuple[FloatArray, FloatArray]:

    from smcpin._io import read_npz

    def small(headers: dict[str, tuple[tuple[int, ...], np.dtype[Any]]]) -> None:
        size = sum(int(np.prod(shape, dtype=float)) * dtype.itemsize for shape, dtype in headers.values())
        if size > MAX_REFERENCE_BYTES:
            raise InputError(
                f"reference {p} holds {size / 2**20:.0f} MiB of arrays, above the {MAX_REFERENCE_BYTES >> 20} MiB read"
            )

    data = read_npz(p, f"reference {p} is not a readable .npz of arrays time and position", small)
    missing = [key for key in ("time", "position") if key not in data]
    if missing:
        raise InputError(f"reference {p} lacks {', '.join(missing)}: expected arrays time (N,) and position (N, m)")
    times, values = data["time"], data["position"]
    for name, array in (("time", times), ("position", values)):
        if array.dtype.kind not in "fiu":
            raise InputError(f"reference {p}: {name} has dtype {array.dtype}, expected numbers")
    return times, values


REFERENCES: dict[str, type[Reference]] = {
    cls.kind: cls
    for cls in (Cycloidal, CriticallyDampedExponential, CosineRiseHold, Quintic, Sinusoid, Constant, Tabulated)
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


def reference_file(text: str) -> Path | None:
    """The file a reference's text form reads (``PATH.csv`` or ``PATH.npz``, its first word,
    options after it), whether or not it exists; None for a reference of a kind."""
    try:
        parts = shlex.split(text)
    except ValueError:
        return None
    return Path(parts[0]) if parts and _names_a_file(parts[0]) else None


def _names_a_file(word: str) -> bool:
    return word.lower().endswith((".csv", ".npz"))


def parse_reference(text: str, defaults: dict[str, Any] | None = None) -> Reference:
    """Parse the command line form ``"KIND key=value key=v1,v2 ..."``.

    Vectors are comma-separated. ``defaults`` fills parameters not given (the command line
    passes the robot's start coordinates as ``start`` and ``offset``); the parameters in the
    kind's ``required`` must be given.

    Two forms build a :class:`Tabulated` reference: a file, ``"PATH.csv"`` or
    ``"PATH.npz"`` (:func:`load_reference`), and ``"waypoints points=0,0;1,-1 durations=2"``
    (:func:`waypoints`: points separated by ``;``), each with optional ``degree=3|5`` and
    ``ends=rest|free``.

    Example:
        ``parse_reference("cycloidal start=0,0 end=1.047,-1.047 duration=2")``
    """
    try:
        parts = shlex.split(text)
    except ValueError as err:
        raise InputError(f"cannot parse reference {text!r}: {err}") from err
    if not parts:
        raise InputError("empty reference; expected 'KIND key=value ...'")
    if parts[0] == "waypoints" or _names_a_file(parts[0]):
        return _tabulated_from_text(parts)
    spec: dict[str, Any] = {"kind": parts[0]}
    if parts[0] not in REFERENCES and ("/" in parts[0] or "." in parts[0] or os.path.exists(parts[0])):
        raise InputError(
            f"reference {parts[0]!r} looks like a file: a reference file is PATH.csv or PATH.npz (a kind is one of: "
            f"{', '.join(sorted(REFERENCES))})"
        )
    if parts[0] not in REFERENCES:
        raise UnknownNameError("reference kind", parts[0], [*sorted(REFERENCES), "waypoints", "PATH.csv", "PATH.npz"])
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
    channels = np.size((defaults or {}).get("start", 1))
    if "value" in given and np.ndim(spec["value"]) == 0 and channels > 1:  # as a scalar end or amplitude is
        spec["value"] = [spec["value"]] * channels  # every channel's: constant has no start to take it from
    return reference_from_dict(spec)


def _tabulated_from_text(parts: list[str]) -> Tabulated:
    options: dict[str, Any] = {}
    allowed = ("degree", "ends", "points", "durations") if parts[0] == "waypoints" else ("degree", "ends")
    for item in parts[1:]:
        key, sep, value = item.partition("=")
        if not sep or key not in allowed:
            raise InputError(f"reference parameter {item!r}: expected one of {', '.join(k + '=...' for k in allowed)}")
        options[key] = value
    if "degree" in options:
        if options["degree"] not in ("3", "5"):
            raise InputError(f"reference degree={options['degree']!r}: expected 3 or 5")
        options["degree"] = int(options["degree"])
    if parts[0] != "waypoints":
        return load_reference(parts[0], **options)
    missing = [key for key in ("points", "durations") if key not in options]
    if missing:
        raise InputError(f"reference 'waypoints' needs {', '.join(missing)} (e.g. {_EXAMPLES['waypoints']!r})")
    try:
        rows = [[float(x) for x in row.split(",")] for row in options.pop("points").split(";")]
        durations = [float(x) for x in options.pop("durations").split(",")]
    except ValueError:
        raise InputError(
            f"reference waypoints: points and durations must be numbers (e.g. {_EXAMPLES['waypoints']!r})"
        ) from None
    if len({len(row) for row in rows}) != 1:
        raise InputError(f"reference waypoints: every point needs the same number of coordinates, got {rows}")
    return waypoints(rows, durations, **options)


_EXAMPLES = {
    "waypoints": "waypoints points=0,0;1,-1;0.5,0 durations=1.5,1",
    "cycloidal": "cycloidal start=0,0 end=1.047,-1.047 duration=2",
    "exponential": "exponential amplitude=1.6,1.6 rate=8",
    "cosine": "cosine delta=-1.5,1.5 omega=2.6",
    "quintic": "quintic end=0.5,-0.5 duration=2",
    "sinusoid": "sinusoid amplitude=0.2 frequency=0.5",
    "constant": "constant value=0.3,-0.2",
    "tabulated": "path/to/trajectory.csv (a time column and one column per output)",
}
