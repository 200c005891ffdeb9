"""What a controller is given: the nominal model, computed with Pinocchio, on columns.

A :class:`NominalModel` holds the controller's (erroneous, payload-free) Pinocchio model of
every rollout a run steps together, and gives the quantities a law needs on rollout
columns (see :mod:`smcpin.columns`): ``q`` is ``(nq, B)``, ``v`` and ``a`` ``(nv, B)``,
results ``(k, B)`` for vectors and ``(B, r, c)`` for matrices. Constant design quantities
(an inertia at the start, the mean inertia along the reference) are one ``(n, n)`` matrix
when the rollouts share the nominal model and a ``(B, n, n)`` stack otherwise; apply them
with :func:`smcpin.columns.matvec`. Controllers get this object and the measurements, never
the true plant.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from smcpin._validate import vector
from smcpin.bounds import Bounds
from smcpin.columns import ModelColumns, per_rollout, symmetric
from smcpin.errors import InputError, ShapeError
from smcpin.friction import friction_torque
from smcpin.robots import (
    attach_inertia,
    configuration,
    continuous_mask,
    dof_names,
    effort_limits,
    frame_id,
    joint_coordinates,
)

FloatArray = NDArray[np.float64]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class NominalModel:
    """The controller's model of the arm, for each of ``size`` rollouts.

    Args:
        models: the nominal ``pinocchio.Model``, or one per rollout (columns whose models
            are the same object or equal are evaluated together).
        q_start: the robot's default start configuration.
        end_effector: the robot's end-effector frame.
        threads: Pinocchio threads of the rollouts' pooled calls (see :class:`~smcpin.columns.ModelColumns`).

    Attributes:
        model: the first rollout's nominal model (read it, do not modify it); every
            rollout's model has its structure (joints, frames, dimensions).
        models: one model per rollout.
        size: the number of rollouts ``B``.
        shared: every rollout has the same nominal model.
        nq, nv: configuration and velocity dimensions.
        damping, coulomb: the viscous [N m s/rad] and Coulomb [N m] friction the nominal
            model believes in (from the URDF), ``(nv, 1)`` when the rollouts' agree, else ``(nv, B)``;
            included in :meth:`inverse_dynamics` and :meth:`nonlinear_effects`.
        joint_names: one name per velocity coordinate.
        q_start: the robot's default start configuration ``(nq,)``.
        motors: the DC motors' nominal (catalogue) data, one per joint, when motor-driven.
        effort_limit: ``(nv, 1)`` the torque each joint's actuator can give [N m] (the URDF's
            effort limits where the actuators saturate, inf where they do not), the data
            of the actuators the designer has.
        bounds: the declared uncertainty bounds (:class:`smcpin.Bounds`), for design rules.
    """

    def __init__(
        self,
        models: pin.Model | Sequence[pin.Model],
        *,
        q_start: ArrayLike | None = None,
        end_effector: str = "",
        threads: int = 1,
    ) -> None:
        self._columns = ModelColumns([models] if isinstance(models, pin.Model) else list(models), threads)
        self.models = self._columns.models
        self.model = self.models[0]
        self.data = self.model.createData()
        self.size = self._columns.B
        self.shared = self._columns.shared
        self.nq = int(self.model.nq)
        self.nv = int(self.model.nv)
        self.damping = per_rollout([m.damping for m in self.models])
        self.coulomb = per_rollout([m.friction for m in self.models])
        #: the nominal model declares joint friction (URDF damping or Coulomb friction)
        self.has_friction = bool(np.any(self.damping) or np.any(self.coulomb))
        #: ``inverse_dynamics(q, v, a) = M(q) a + h(q, v)`` (nominal friction included) per
        #: column, one RNEA pass each: the hot path of computed torque, not validated.
        self.inverse_dynamics: Callable[[FloatArray, FloatArray, FloatArray], FloatArray] = (
            self._make_inverse_dynamics()
        )
        self._zero_v: FloatArray | None = None
        self.joint_names = dof_names(self.model)
        self._continuous = continuous_mask(self.model)
        self.end_effector = end_effector
        self.q_start = pin.neutral(self.model) if q_start is None else np.array(q_start, dtype=float)
        self.motors: list[Any] | None = None
        self.effort_limit = effort_limits(self.model)[:, None]
        #: the uncertainty the designer declares (:class:`~smcpin.bounds.Bounds`, set by the
        #: simulator): design rules may choose gains from it, never correct the model with it
        self.bounds: Bounds | None = None

    # -- dynamics, per column ---------------------------------------------------------------
    def _make_inverse_dynamics(self) -> Callable[[FloatArray, FloatArray, FloatArray], FloatArray]:
        rnea, damping, coulomb = self._columns.rnea, self.damping, self.coulomb
        if not self.has_friction:
            return rnea
        if not coulomb.any():
            return lambda q, v, a: rnea(q, v, a) + damping * v
        return lambda q, v, a: rnea(q, v, a) + friction_torque(v, damping, coulomb)

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """``M(q)`` of each column, ``(B, nv, nv)`` (symmetric)."""
        return self._columns.mass_matrix(self._q(q))

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``h(q, v)`` per column ``(nv, B)``: Coriolis, centrifugal, gravity and the nominal
        friction (an RNEA pass at zero acceleration)."""
        qq, vv = self._q(q), self._v(v)
        zero = self._zero_v
        if zero is None or zero.shape != vv.shape:  # shared, never written: rnea only reads it
            zero = self._zero_v = np.zeros(vv.shape)
            zero.flags.writeable = False
        return self.inverse_dynamics(qq, vv, zero)

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Gravity torque ``g(q)`` per column ``(nv, B)``."""
        qq = self._q(q)
        values = self._columns.each(lambda m, d, qb: np.array(pin.computeGeneralizedGravity(m, d, qb)), qq)
        return np.stack(values, axis=1)

    def friction_torque(self, v: FloatArray) -> FloatArray:
        """Viscous plus (smoothed) Coulomb friction per column, see
        :func:`smcpin.friction.friction_torque`."""
        return friction_torque(v, self.damping, self.coulomb)

    def constant_inertia(self, q: ArrayLike | None = None, *, diagonal: bool = False) -> FloatArray:
        """A constant nominal inertia: ``M(q)`` at the configuration ``q`` (``(nq,)``, default
        the start): ``(nv, nv)`` when the rollouts share the nominal model, else
        ``(B, nv, nv)``. With ``diagonal`` only the diagonal is kept (decentralised)."""
        q0 = self.q_start if q is None else np.asarray(q, dtype=float)
        if q0.shape != (self.nq,):
            raise ShapeError("q", f"({self.nq},)", q0.shape)
        M = self._per_model(lambda m, d: symmetric(pin.crba(m, d, q0)))
        if diagonal:
            M = M * np.eye(self.nv)
        return M

    def mean_inertia(self, configurations: ArrayLike) -> FloatArray:
        """``M(q)`` averaged over configurations ``(k, nq)`` (e.g. along the reference):
        ``(nv, nv)`` when shared, else ``(B, nv, nv)``."""
        Q = np.asarray(configurations, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.nq or Q.shape[0] == 0:
            raise ShapeError("configurations", f"(k, {self.nq}) with k >= 1", Q.shape)
        return self._per_model(lambda m, d: np.mean([symmetric(pin.crba(m, d, q)) for q in Q], axis=0))

    def mean_inertia_along(self, reference: Any) -> FloatArray:
        """:meth:`mean_inertia` over the configurations of a joint-space reference's samples
        (``ReferenceSamples``; continuous joints converted); the start configuration's inertia
        when the reference is not in joint coordinates."""
        position = reference.position
        if position.ndim != 2 or position.shape[1] != self.nv:
            return self.mean_inertia(np.array([self.q_start]))
        return self.mean_inertia(np.array([self.configuration(x) for x in position]))

    def with_payload(self, model: pin.Model, mass: float, frame: str | None = None) -> pin.Model:
        """A copy of one of the nominal models carrying a point mass [kg] at ``frame``
        (default the end effector): what a design rule checks a declared payload bound on."""
        name = frame or self.end_effector
        if not name:
            raise InputError("a payload bound needs a frame: the robot has no end effector")
        return attach_inertia(model.copy(), name, pin.Inertia(float(mass), np.zeros(3), np.zeros((3, 3))))

    def with_link_errors(self, model: pin.Model, mass: ArrayLike, length: ArrayLike) -> pin.Model:
        """A copy of one of the nominal models whose links are scaled as
        :func:`smcpin.uncertainty.nominal_model` scales a true arm (mass by ``1 - mass``, length
        by ``1 - length``, per link): what a design rule checks declared error bounds on."""
        from smcpin.uncertainty import ModelError, nominal_model  # it builds on the robot's model, as this does

        return nominal_model(model, ModelError(mass=mass, length=length))

    def per_model(self, fn: Callable[[pin.Model, pin.Data], Any]) -> list[Any]:
        """``fn(model, data)`` once per distinct nominal model, as a value per rollout (the
        same object for rollouts that share the model)."""
        cols = self._columns
        out: list[Any] = [None] * self.size
        for i, g in enumerate(cols.groups):
            value = fn(self.models[g[0]], cols.datas[i])
            for b in g:
                out[b] = value
        return out

    @property
    def groups(self) -> list[list[int]]:
        """The rollouts of each distinct nominal model, in the order :meth:`per_model` visits them."""
        return [list(g) for g in self._columns.groups]

    def _per_model(self, fn: Callable[[pin.Model, pin.Data], FloatArray]) -> FloatArray:
        """``fn(model, data)`` once per distinct model: one value when shared, else a stack
        with one entry per rollout."""
        values = self.per_model(fn)
        return values[0] if self.shared else np.array(values)

    # -- kinematics, per column -------------------------------------------------------------
    def frame_id(self, name: str) -> int:
        """The index of the nominal model's frame ``name`` (a link's body frame where a link
        and a joint share the name); an unknown name is an :class:`UnknownNameError`."""
        return frame_id(self.model, name)

    def frame_position(self, q: ArrayLike, frame: int | str) -> FloatArray:
        """World position [m] of a frame per column ``(3, B)``."""
        fid = self.frame_id(frame) if isinstance(frame, str) else frame

        def one(model: pin.Model, data: pin.Data, qb: FloatArray) -> FloatArray:
            pin.framesForwardKinematics(model, data, qb)
            return np.array(data.oMf[fid].translation)

        return np.stack(self._columns.each(one, self._q(q)), axis=1)

    def frame_jacobian(self, q: ArrayLike, frame: int | str) -> FloatArray:
        """``(B, 6, nv)`` Jacobians of a frame (linear; angular), world-aligned axes at the frame."""
        fid = self.frame_id(frame) if isinstance(frame, str) else frame
        values = self._columns.each(
            lambda m, d, qb: np.array(pin.computeFrameJacobian(m, d, qb, fid, _LOCAL_WORLD_ALIGNED)), self._q(q)
        )
        return np.array(values)

    def frame_jacobian_time_variation(self, q: ArrayLike, v: ArrayLike, frame: int | str) -> FloatArray:
        """``dJ/dt`` ``(B, 6, nv)`` of :meth:`frame_jacobian` along the velocity ``v``."""
        fid = self.frame_id(frame) if isinstance(frame, str) else frame

        def one(model: pin.Model, data: pin.Data, qb: FloatArray, vb: FloatArray) -> FloatArray:
            pin.computeJointJacobiansTimeVariation(model, data, qb, vb)
            pin.updateFramePlacements(model, data)
            return np.array(pin.getFrameJacobianTimeVariation(model, data, fid, _LOCAL_WORLD_ALIGNED))

        return np.array(self._columns.each(one, self._q(q), self._v(v)))

    def frame_drift(self, q: ArrayLike, v: ArrayLike, frame: int | str) -> FloatArray:
        """Classical acceleration of a frame's origin at zero joint acceleration ``(6, B)``:
        ``dJ/dt v`` for the linear part, the drift term ``L2 qd`` of a task-space output."""
        fid = self.frame_id(frame) if isinstance(frame, str) else frame

        def one(model: pin.Model, data: pin.Data, qb: FloatArray, vb: FloatArray) -> FloatArray:
            pin.forwardKinematics(model, data, qb, vb, np.zeros(model.nv))
            pin.updateFramePlacements(model, data)
            return np.array(pin.getFrameClassicalAcceleration(model, data, fid, _LOCAL_WORLD_ALIGNED).vector)

        return np.stack(self._columns.each(one, self._q(q), self._v(v)), axis=1)

    def output_terms(self, output: Any, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """An output map on the nominal model per column: ``Z`` ``(r, B)``, ``L1`` ``(B, r, nv)``
        and the drift ``L2 qd`` ``(r, B)`` (Ferrara & Magnani 2007, eqs. 6-7)."""

        def one(model: pin.Model, data: pin.Data, qb: FloatArray, vb: FloatArray) -> tuple[Any, Any, Any]:
            return output.value(model, data, qb), output.jacobian(model, data, qb), output.drift(model, data, qb, vb)

        terms = self._columns.each(one, q, v)
        Z = np.stack([t[0] for t in terms], axis=1)
        L1 = np.array([t[1] for t in terms])
        drift = np.stack([t[2] for t in terms], axis=1)
        return Z, L1, drift

    # -- coordinates ------------------------------------------------------------------------
    def joint_coordinates(self, q: ArrayLike) -> FloatArray:
        """One coordinate per velocity (the angle of continuous joints) per column ``(nv, B)``."""
        qq = self._q(q)
        if self.nq == self.nv:
            return qq.copy()
        return np.stack([joint_coordinates(self.model, qq[:, b]) for b in range(qq.shape[1])], axis=1)

    def coordinate_error(self, r: FloatArray, q: FloatArray) -> FloatArray:
        """``r - x(q)`` in joint coordinates per column, wrapped to (-pi, pi] on continuous
        joints. Hot path (no validation); for ``nq == nv`` it is plain ``r - q``."""
        if self.nq == self.nv:
            return r - q
        e = r - self.joint_coordinates(q)
        e[self._continuous] = np.remainder(e[self._continuous] + np.pi, 2 * np.pi) - np.pi
        return e

    def configuration(self, x: ArrayLike) -> FloatArray:
        """The configuration ``(nq,)`` with joint coordinates ``x`` ``(nv,)`` (design time)."""
        return configuration(self.model, vector("joint coordinates", x, self.nv, broadcast=False))

    def _q(self, q: ArrayLike) -> FloatArray:
        arr = np.asarray(q, dtype=float)
        if arr.ndim != 2 or arr.shape[0] != self.nq or arr.shape[1] != self.size:
            raise ShapeError("q", f"({self.nq}, {self.size}) columns", arr.shape)
        return arr

    def _v(self, v: ArrayLike) -> FloatArray:
        arr = np.asarray(v, dtype=float)
        if arr.ndim != 2 or arr.shape[0] != self.nv or arr.shape[1] != self.size:
            raise ShapeError("v", f"({self.nv}, {self.size}) columns", arr.shape)
        return arr

    def __repr__(self) -> str:
        return f"NominalModel({self.model.name!r}, nq={self.nq}, nv={self.nv}, rollouts={self.size})"
