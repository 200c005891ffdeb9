"""Output maps ``Z = Gamma(q)``: what a controller tracks.

An output map knows its dimension and channel names and evaluates, on any model, ``Z``,
its Jacobian ``L1 = dGamma/dq`` and the drift ``L2 qd = (d/dt L1) qd`` (Ferrara &
Magnani 2007, eqs. 6-7: ``Zd = L1 qd``, ``Zdd = L1 qdd + L2 qd``). A controller evaluates
them on its nominal model; the simulator reports the true output beside the reference.

- :class:`JointOutput`: ``Z = q`` (joint coordinates), ``L1 = I``, ``L2 = 0``.
- :class:`LinearJointOutput`: ``Z = L q`` (e.g. the paper's ``[theta1, theta1 + theta2]``).
- :class:`FrameOutput`: a frame's world position (or a subset of its axes), ``L1`` its
  Jacobian and ``L2 qd`` its drift acceleration, from Pinocchio.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from smcpin._value import ByValue
from smcpin.errors import InputError, ShapeError
from smcpin.robots import continuous_mask, dof_names, frame_id, joint_coordinates

FloatArray = NDArray[np.float64]


class Output(ABC):
    """Base of output maps. The built-in maps compare and hash by value (their
    ``to_dict``); a map of another class compares by identity unless it defines its own
    ``__eq__`` and ``__hash__``."""

    kind: str = ""

    @abstractmethod
    def dim(self, model: pin.Model) -> int:
        """Number of output channels on ``model``."""

    @abstractmethod
    def names(self, model: pin.Model) -> list[str]:
        """Channel names, for tables and figures."""

    @abstractmethod
    def value(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        """``Z = Gamma(q)`` (r,)."""

    @abstractmethod
    def jacobian(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        """``L1 = dGamma/dq`` (r x nv)."""

    @abstractmethod
    def drift(self, model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray) -> FloatArray:
        """``L2 qd = (d/dt L1) qd`` (r,): the output acceleration at zero joint acceleration."""

    def evaluate(self, model: pin.Model, configurations: FloatArray) -> FloatArray:
        """``Z`` for each row of ``configurations`` (shape ``(N, nq)``) -> ``(N, dim)``."""
        data = model.createData()
        Q = np.asarray(configurations, dtype=float)
        return np.array([self.value(model, data, q) for q in Q]).reshape(len(Q), self.dim(model))

    unit: str = "rad"

    def units(self, model: pin.Model) -> list[str]:
        """The unit of each channel (the map's :attr:`unit` for all of them, unless a map
        knows better: a joint output gives a prismatic joint's in m)."""
        return [self.unit] * self.dim(model)

    def continuous(self, model: pin.Model) -> NDArray[np.bool_]:
        """Channels that are angles of unbounded joints (errors on them are wrapped)."""
        return np.zeros(self.dim(model), dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        """The output map as a run's settings record it (under ``output``): its kind and
        its parameters."""
        return {"kind": self.kind}


class JointOutput(ByValue, Output):
    """``Z = q``: the joint coordinates (one per velocity; continuous joints as angles)."""

    kind = "joints"

    def dim(self, model: pin.Model) -> int:
        return int(model.nv)

    def names(self, model: pin.Model) -> list[str]:
        return dof_names(model)

    def continuous(self, model: pin.Model) -> NDArray[np.bool_]:
        return continuous_mask(model)

    def units(self, model: pin.Model) -> list[str]:
        return joint_units(model)

    def value(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        return joint_coordinates(model, q)

    def jacobian(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        return np.eye(model.nv)

    def drift(self, model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray) -> FloatArray:
        return np.zeros(model.nv)

    def evaluate(self, model: pin.Model, configurations: FloatArray) -> FloatArray:
        Q = np.asarray(configurations, dtype=float)
        if model.nq == model.nv:
            return Q.copy()
        X = np.array([joint_coordinates(model, q) for q in Q]).reshape(len(Q), model.nv)
        # continuous joints: angles in (-pi, pi] per sample, unwrapped along time
        mask = continuous_mask(model)
        X[:, mask] = np.unwrap(X[:, mask], axis=0)
        return X


class LinearJointOutput(ByValue, Output):
    """``Z = L x(q)`` with ``x`` the joint coordinates: constant ``L1 = L``, ``L2 = 0``.

    Ferrara & Magnani (2007) section 5: ``L = [[1, 0], [1, 1]]`` gives
    ``Z = [theta1, theta1 + theta2]``, the absolute angles of the two links.
    """

    kind = "linear"

    def __init__(self, L: ArrayLike, names: Sequence[str] | None = None) -> None:
        matrix = np.asarray(L, dtype=float)
        if matrix.ndim != 2 or matrix.shape[0] == 0 or not np.all(np.isfinite(matrix)):
            raise InputError(f"L must be a finite (r, n) matrix, got {matrix.tolist()}")
        if np.linalg.matrix_rank(matrix) < matrix.shape[0]:
            raise InputError(f"L must have full row rank (independent outputs), got {matrix.tolist()}")
        self.L = matrix
        self._names = list(names) if names is not None else [f"z{i + 1}" for i in range(matrix.shape[0])]
        if len(self._names) != matrix.shape[0]:
            raise InputError(f"{len(self._names)} names for {matrix.shape[0]} outputs")

    def _check(self, model: pin.Model) -> None:
        if self.L.shape[1] != model.nv:
            raise ShapeError("L", f"(r, {model.nv}) for a robot with {model.nv} joints", self.L.shape)

    def dim(self, model: pin.Model) -> int:
        self._check(model)
        return int(self.L.shape[0])

    def names(self, model: pin.Model) -> list[str]:
        return list(self._names)

    def value(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        return self.L @ joint_coordinates(model, q)  # type: ignore[no-any-return]

    def jacobian(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        return self.L

    def drift(self, model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray) -> FloatArray:
        return np.zeros(self.L.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "L": self.L.tolist(), "names": self._names}


class FrameOutput(ByValue, Output):
    """The world position of a frame, or some of its axes: ``Z = p(q)[axes]``.

    ``L1`` is the linear part of the frame Jacobian (world-aligned axes at the frame) and
    ``L2 qd`` the classical acceleration of the frame origin at zero joint acceleration.
    Planar arms in the x-z plane use ``axes=(0, 2)``.
    """

    kind = "frame"
    unit = "m"
    frame: str
    axes: tuple[int, ...]
    _rows: list[int]

    def __init__(self, frame: str, axes: Sequence[int] = (0, 1, 2)) -> None:
        if not isinstance(frame, str) or not frame:
            raise InputError(f"frame must be a frame name, got {frame!r}")
        idx = [int(a) for a in axes]
        if not idx or any(a not in (0, 1, 2) for a in idx) or len(set(idx)) != len(idx):
            raise InputError(f"axes must be distinct values among 0, 1, 2 (x, y, z), got {list(axes)}")
        object.__setattr__(self, "frame", frame)
        object.__setattr__(self, "axes", tuple(idx))
        object.__setattr__(self, "_rows", list(idx))  # the index numpy takes (a tuple is another)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"a FrameOutput is a fixed value (it hashes by it): make a new one, not {name}")

    def _fid(self, model: pin.Model) -> int:
        return frame_id(model, self.frame)

    def dim(self, model: pin.Model) -> int:
        self._fid(model)
        return len(self.axes)

    def names(self, model: pin.Model) -> list[str]:
        return [f"{self.frame}.{'xyz'[a]}" for a in self.axes]

    def value(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        fid = self._fid(model)
        pin.forwardKinematics(model, data, q)
        return np.array(pin.updateFramePlacement(model, data, fid).translation[self._rows])

    def jacobian(self, model: pin.Model, data: pin.Data, q: FloatArray) -> FloatArray:
        J = pin.computeFrameJacobian(model, data, q, self._fid(model), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return np.array(J[self._rows])

    def drift(self, model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray) -> FloatArray:
        fid = self._fid(model)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return np.array(acc.linear[self._rows])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "frame": self.frame, "axes": list(self.axes)}


def parse_output(text: str) -> Output:
    """The command line form: ``joints``, ``frame:NAME`` or ``frame:NAME:xz`` (axes)."""
    if text == "joints":
        return JointOutput()
    kind, _, rest = text.partition(":")
    if kind == "frame" and rest:
        name, _, axes = rest.partition(":")
        if axes and not set(axes) <= set("xyz"):
            raise InputError(f"output {text!r}: axes must be letters among x, y, z")
        return FrameOutput(name, ["xyz".index(a) for a in axes] if axes else (0, 1, 2))
    raise InputError(f"output {text!r}: expected 'joints', 'frame:NAME' or 'frame:NAME:AXES' (e.g. frame:tip:xz)")


def joint_units(model: pin.Model) -> list[str]:
    """The unit of each joint coordinate: m for a prismatic joint, rad for the others."""
    units: list[str] = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = joint.shortname()
        units += [
            "m" if "Prismatic" in kind or kind in ("JointModelPX", "JointModelPY", "JointModelPZ") else "rad"
        ] * joint.nv
    return units


def unit_of(units: Sequence[str]) -> str:
    """One unit for channels of ``units``: theirs where they share one, else each named
    (``rad or m``: a table's row of mixed joints)."""
    distinct = list(dict.fromkeys(units))
    return " or ".join(distinct) if distinct else ""
