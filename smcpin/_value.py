"""Equality and hashing by value for the toolkit's records.

References, uncertainties, loads, plant options, gains and output maps hold arrays, on
which a dataclass's own ``==`` raises ("truth value of an array is ambiguous") and
``hash`` fails. :class:`ByValue` gives them the value semantics users expect of a frozen
record: two are equal when they are of one type and would be recorded the same (their
``to_dict``), so they compare, hash, go in sets and serve as dictionary keys. Arrays and
lists of the same numbers are the same value (``Kp=[1, 2]`` equals ``Kp=np.array([1., 2.])``).
A dataclass subclass keeps these methods whether or not it is declared with ``eq=False``:
each subclass holds them in its own namespace, and a dataclass never replaces an ``__eq__``
or ``__hash__`` its class defines.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class _NaN:
    """NaN as a value: equal to itself, with one hash (a float NaN is neither), so a record
    holding NaN equals itself, as a result holding NaN does."""

    def __repr__(self) -> str:
        return "nan"


_NAN = _NaN()


def frozen(x: Any) -> Any:
    """``x`` as nested tuples of plain values: hashable, with arrays and lists alike."""
    if isinstance(x, np.ndarray | np.generic):
        x = x.tolist()
    if isinstance(x, float) and x != x:
        return _NAN
    if isinstance(x, dict):
        return tuple(sorted((str(k), frozen(v)) for k, v in x.items()))
    if isinstance(x, list | tuple):
        return tuple(frozen(i) for i in x)
    return x


class ByValue:
    """Mixin: ``==`` and ``hash`` by type and ``to_dict()``. The arrays a dataclass record
    holds are made read-only copies once its ``__post_init__`` has run, so that its value
    (and its hash, in a set or as a key) cannot change behind it."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for method in ("__eq__", "__hash__"):  # the inherited ones, as the class's own: a later
            if method not in cls.__dict__:  # ``@dataclass`` (eq=True by default) keeps them
                setattr(cls, method, getattr(cls, method))
        # the __post_init__ a dataclass would call: its own, or one it inherits, from a record
        # (which freezes already) or from a mixin of the user's (which does not)
        run = cls.__dict__.get("__post_init__", getattr(cls, "__post_init__", None))
        if getattr(run, "_freezes", False):
            return

        def __post_init__(self: Any) -> None:
            if run is not None:
                run(self)
            for name, value in list(vars(self).items()):
                if isinstance(value, np.ndarray):  # a copy: the caller's own array stays writable
                    fixed = value.copy()
                    fixed.flags.writeable = False
                    object.__setattr__(self, name, fixed)

        __post_init__._freezes = True  # type: ignore[attr-defined]
        __post_init__.__doc__ = run.__doc__ if run is not None else None
        cls.__post_init__ = __post_init__  # type: ignore[attr-defined]

    def _value(self) -> Any:
        return frozen(self.to_dict())  # type: ignore[attr-defined]  # every record has its own

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, ByValue)
        return bool(self._value() == other._value())

    def __hash__(self) -> int:
        return hash((type(self).__qualname__, self._value()))
