"""Equality and hashing by value for the toolkit's records.

References, uncertainties, loads, plant options, gains and output maps hold arrays, on
which a dataclass's own ``==`` raises ("truth value of an array is ambiguous") and
``hash`` fails. :class:`ByValue` gives them the value semantics users expect of a frozen
record: two are equal when they are of one type and would be recorded the same (their
``to_dict``), so they compare, hash, go in sets and serve as dictionary keys. Arrays and
lists of the same numbers are the same value (``Kp=[1, 2]`` equals ``Kp=np.array([1., 2.])``).
A dataclass subclass is declared with ``eq=False`` so that it keeps these methods.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def frozen(x: Any) -> Any:
    """``x`` as nested tuples of plain values: hashable, with arrays and lists alike."""
    if isinstance(x, np.ndarray | np.generic):
        x = x.tolist()
    if isinstance(x, dict):
        return tuple(sorted((str(k), frozen(v)) for k, v in x.items()))
    if isinstance(x, list | tuple):
        return tuple(frozen(i) for i in x)
    return x


class ByValue:
    """Mixin: ``==`` and ``hash`` by type and ``to_dict()``."""

    def to_dict(self) -> dict[str, Any]:  # pragma: no cover - every record defines its own
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, ByValue)
        return bool(frozen(self.to_dict()) == frozen(other.to_dict()))

    def __hash__(self) -> int:
        return hash((type(self).__qualname__, frozen(self.to_dict())))
