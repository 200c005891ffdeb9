"""Output maps ``Z = Gamma(q)``: what a controller tracks.

An output map knows its dimension and channel names and evaluates ``Z`` on any model, so
the simulator can report the true output (the true arm's) beside the reference while the
controller works with the nominal one. Joint-space control uses :class:`JointOutput`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from smcpin.robots import continuous_mask, dof_names, joint_coordinates

FloatArray = NDArray[np.float64]


class Output(ABC):
    """Base of output maps."""

    kind: str = ""

    @abstractmethod
    def dim(self, model: pin.Model) -> int:
        """Number of output channels on ``model``."""

    @abstractmethod
    def names(self, model: pin.Model) -> list[str]:
        """Channel names, for tables and figures."""

    @abstractmethod
    def evaluate(self, model: pin.Model, configurations: FloatArray) -> FloatArray:
        """``Z`` for each row of ``configurations`` (shape ``(N, nq)``) -> ``(N, dim)``."""

    unit: str = "rad"

    def continuous(self, model: pin.Model) -> NDArray[np.bool_]:
        """Channels that are angles of unbounded joints (errors on them are wrapped)."""
        return np.zeros(self.dim(model), dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind}


class JointOutput(Output):
    """``Z = q``: the joint coordinates (one per velocity; continuous joints as angles)."""

    kind = "joints"

    def dim(self, model: pin.Model) -> int:
        return int(model.nv)

    def names(self, model: pin.Model) -> list[str]:
        return dof_names(model)

    def continuous(self, model: pin.Model) -> NDArray[np.bool_]:
        return continuous_mask(model)

    def evaluate(self, model: pin.Model, configurations: FloatArray) -> FloatArray:
        Q = np.asarray(configurations, dtype=float)
        if model.nq == model.nv:
            return Q.copy()
        X = np.array([joint_coordinates(model, q) for q in Q]).reshape(len(Q), model.nv)
        # continuous joints: angles in (-pi, pi] per sample, unwrapped along time
        mask = continuous_mask(model)
        X[:, mask] = np.unwrap(X[:, mask], axis=0)
        return X
