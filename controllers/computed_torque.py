"""Computed torque on the nominal model (Lee 1991 section 5's CTM baseline).

.. math:: \\tau = \\hat M(q)\\,(\\ddot q_r + K_v \\dot e + K_p e) + \\hat h(q, \\dot q),
          \\qquad e = q_r - q

evaluated as one RNEA pass of the nominal model at the commanded acceleration, per rollout
column. On an exact model the error obeys ``edd + Kv ed + Kp e = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smcpin._validate import check_gain, gain_matrix
from smcpin.columns import matvec
from smcpin.controllers.base import Controller, ControllerParams
from smcpin.nominal import NominalModel
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ComputedTorqueParams(ControllerParams):
    """Gains of computed torque (scalar, per-joint vector or matrix).

    The defaults are Lee (1991)'s: a double pole at -20 rad/s.
    """

    Kp: Any = 400.0  # [1/s^2] position gain
    Kv: Any = 40.0  # [1/s] velocity gain

    def __post_init__(self) -> None:
        # shape-free checks here; the shapes are checked against the robot in setup()
        check_gain("Kp", self.Kp)
        check_gain("Kv", self.Kv)


class ComputedTorque(Controller):
    """``tau = M_hat(q)(qdd_r + Kv ed + Kp e) + h_hat(q, v)`` with the nominal model."""

    name = "ctm"
    description = "computed torque on the nominal model (one RNEA call)"
    Params = ComputedTorqueParams
    params: ComputedTorqueParams
    #: Lee (1991)'s gains for its baseline: the defaults
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {"paper": {"Kp": 400.0, "Kv": 40.0}}

    def setup(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        n = nominal.nv
        Kp = gain_matrix("Kp", self.params.Kp, n)
        Kv = gain_matrix("Kv", self.params.Kv, n)
        self._diagonal = bool(
            np.count_nonzero(Kp - np.diag(np.diag(Kp))) == 0 and np.count_nonzero(Kv - np.diag(np.diag(Kv))) == 0
        )
        # diagonal gains as (n, 1) columns that broadcast over the rollouts, else matrices
        self._Kp, self._Kv = (
            (np.diag(Kp).reshape(n, 1).copy(), np.diag(Kv).reshape(n, 1).copy()) if self._diagonal else (Kp, Kv)
        )
        self._joint_space = nominal.nq == nominal.nv
        self._rnea = nominal.inverse_dynamics
        self._error = nominal.coordinate_error

    def compute(
        self, t: float, q: FloatArray, v: FloatArray, r: FloatArray, rd: FloatArray, rdd: FloatArray
    ) -> FloatArray:
        e = r - q if self._joint_space else self._error(r, q)
        if self._diagonal:
            a = rdd + self._Kv * (rd - v) + self._Kp * e
        else:
            a = rdd + matvec(self._Kv, rd - v) + matvec(self._Kp, e)
        return self._rnea(q, v, a)
