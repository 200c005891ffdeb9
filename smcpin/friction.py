"""Joint friction: viscous plus Coulomb, the Coulomb part smoothed around zero speed."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: [rad/s] speed below which Coulomb friction is smoothed (tanh). A discontinuous sign
#: would make an explicit integrator chatter around v = 0; at 1 mrad/s the smoothing
#: is far below the speeds of the experiments.
COULOMB_SMOOTHING = 1e-3


def friction_torque(v: FloatArray, damping: FloatArray, coulomb: FloatArray) -> FloatArray:
    """``damping * v + coulomb * tanh(v / COULOMB_SMOOTHING)`` [N m], per joint."""
    tau = damping * v
    if coulomb.any():
        tau = tau + coulomb * np.tanh(v / COULOMB_SMOOTHING)
    return tau  # type: ignore[no-any-return]


def friction_slope(v: FloatArray, damping: FloatArray, coulomb: FloatArray) -> FloatArray:
    """``d friction_torque / dv`` per joint: ``damping + coulomb / v_s * sech^2(v / v_s)``
    [N m s/rad] (the diagonal of the friction's Jacobian, for an implicit integrator)."""
    slope = damping + 0.0 * v
    if coulomb.any():
        slope = slope + (coulomb / COULOMB_SMOOTHING) / np.cosh(np.minimum(np.abs(v) / COULOMB_SMOOTHING, 350.0)) ** 2
    return slope  # type: ignore[no-any-return]
