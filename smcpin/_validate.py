"""Validation of user input: explicit checks that name the problem and what was expected."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smcpin.errors import GainError, InputError, ShapeError

FloatArray = NDArray[np.float64]


def is_number(value: Any, *, finite: bool = False) -> bool:
    """``value`` is a number as JSON gives them (an int or a float, not a bool) that a float
    can hold (a huge integer cannot), and finite if asked."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the floats
        return False
    return not finite or math.isfinite(x)


def finite_float(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a float, refusing non-numbers, non-finite and (optionally) signs."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the floats (read from a file, say)
        raise InputError(f"{name} must be finite, got an integer of {_digits(value)} digits") from None
    except (TypeError, ValueError) as err:
        raise InputError(f"{name} must be a number, got {_clip(value)}") from err
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {x!r}")
    if positive and not x > 0:
        raise InputError(f"{name} must be positive, got {x!r}")
    if nonnegative and x < 0:
        raise InputError(f"{name} must be non-negative, got {x!r}")
    return x


def check_seed(seed: Any, what: str = "seed") -> int:
    """A seed for ``numpy.random.default_rng`` (or another count, named ``what``): a
    non-negative integer."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"{what} must be a non-negative integer, got {seed!r}")
    return int(seed)


def periods(value: float, period: float) -> int | None:
    """How many ``period`` make ``value`` (a positive whole number), or None where ``value``
    is no such multiple (to 1e-9 relative): the one rule for durations, delays and a saved
    run's time grid."""
    n = round(value / period)
    if n < 1 or abs(n * period - value) > 1e-9 * max(value, period):
        return None
    return int(n)


def multiple(name: str, value: float, period: float, *, of: str = "the control period") -> int:
    """:func:`periods`, or one :class:`InputError` naming ``name`` and ``of``."""
    n = periods(value, period)
    if n is None:
        raise InputError(f"{name} = {value:g} s must be a positive multiple of {of} {period:g} s")
    return n


def floats(name: str, value: Any) -> FloatArray:
    """``value`` as an array of floats, or one :class:`InputError` naming ``name``."""
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name} must be numeric, got {_clip(value)}") from err


def vector(name: str, value: ArrayLike, n: int, *, broadcast: bool = True) -> FloatArray:
    """Return a finite float vector of length ``n`` (a scalar is broadcast when allowed)."""
    arr = floats(name, value)
    if arr.ndim == 0 and broadcast:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        expected = f"({n},)" + (" or a scalar" if broadcast else "")
        raise ShapeError(name, expected, arr.shape)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {arr.tolist()}")
    return arr.copy()


def gain_matrix(name: str, value: ArrayLike, n: int) -> FloatArray:
    """Return a gain as an ``n x n`` matrix.

    Accepts a scalar (times identity), a vector of ``n`` diagonal entries or an ``n x n``
    matrix. The matrix must be finite and positive definite (its symmetric part), which for
    diagonal gains means every entry positive.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise GainError(f"gain {name} must be numeric, got {value!r}") from err
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.shape == (n,):
        arr = np.diag(arr)
    elif arr.shape != (n, n):
        raise GainError(f"gain {name} has shape {arr.shape}, expected a scalar, ({n},) or ({n}, {n})")
    if not np.all(np.isfinite(arr)):
        raise GainError(f"gain {name} must be finite, got {arr.tolist()}")
    sym = 0.5 * (arr + arr.T)
    if np.linalg.eigvalsh(sym).min() <= 0.0:
        raise GainError(f"gain {name} must be positive (definite), got {_short(arr)}")
    return np.array(arr, dtype=float)


def check_gain(name: str, value: Any) -> None:
    """Validate a gain before the robot is known: finite, positive, square if a matrix
    (its size is checked against the robot later, with :func:`gain_matrix`)."""
    gain_matrix(name, value, np.asarray(value).shape[0] if np.ndim(value) else 1)


def positive_gain(name: str, value: Any) -> float:
    """A scalar gain that must be finite and positive."""
    try:
        return finite_float(name, value, positive=True)
    except InputError as err:
        raise GainError(f"gain {err}") from None


def nonnegative_gain(name: str, value: Any) -> float:
    """A scalar gain that must be finite and non-negative."""
    try:
        return finite_float(name, value, nonnegative=True)
    except InputError as err:
        raise GainError(f"gain {err}") from None


def _digits(value: int) -> int:
    """Decimal digits of a (huge) integer, without converting it to text."""
    return int(abs(int(value)).bit_length() * math.log10(2)) + 1


def _clip(value: Any, width: int = 80) -> str:
    """``repr(value)``, cut to ``width`` characters (a hostile value may be huge)."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def _short(arr: FloatArray) -> str:
    if arr.ndim == 2 and np.count_nonzero(arr - np.diag(np.diag(arr))) == 0:
        return f"diag{np.diag(arr).tolist()}"
    return str(arr.tolist())
