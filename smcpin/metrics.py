"""Tracking and chattering metrics, per channel, in SI units.

For a signal ``x`` sampled at ``t_0..t_{N-1}`` (duration ``T = t_{N-1} - t_0``):

- ``max``: ``max |x|``; ``rms``: ``sqrt(mean(x^2))``;
- ``tail_max``: ``max |x|`` over the last 10 % of the samples;
- ``tv``: total variation per second, ``sum |x_{k+1} - x_k| / T``: the chattering measure
  (a bang-bang signal of amplitude U switching every sample scores ``2 U / dt``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

TAIL_FRACTION = 0.1
#: names a law's signal cannot take: the run's own arrays, figures and metrics use them
#: (``error_max`` is the tracking error's: a signal "error" would overwrite it)
RESERVED_SIGNALS = ("time", "q", "v", "output", "reference", "command", "torque", "error", "control")


def reserved_signal(name: str) -> str:
    """What already uses ``name`` among a run's quantities and metrics ("" when nothing
    does): a signal ``X`` gives the metrics ``X_max``, ``X_rms``, ``X_tv`` and ``X_tail_max``,
    so a name ending in ``_tail`` would share them with another signal's."""
    if name in RESERVED_SIGNALS:
        return f"the run's own quantities and metrics ({', '.join(RESERVED_SIGNALS)})"
    if name.endswith("_tail"):
        return f"the tail metric of signal {name[:-5]!r} ({name}_max)"
    return ""


def channel_stats(x: FloatArray, duration: float) -> dict[str, list[float]]:
    """``max``, ``rms``, ``tail_max`` and ``tv`` of each column of ``x`` (shape (N, m))."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    if n == 0:
        nan = [math.nan] * x.shape[1]
        return {"max": nan, "rms": nan, "tail_max": nan, "tv": nan}
    tail = x[n - max(1, math.ceil(TAIL_FRACTION * n)) :]
    tv = np.abs(np.diff(x, axis=0)).sum(axis=0) / duration if n > 1 and duration > 0 else np.zeros(x.shape[1])
    peak = np.abs(x).max(axis=0)
    with np.errstate(over="ignore"):
        rms = np.sqrt(np.mean(x * x, axis=0))
    huge = np.isfinite(peak) & (peak > 1e150)  # x * x would overflow: the rms of x / peak, times peak
    if huge.any():
        rms[huge] = peak[huge] * np.sqrt(np.mean((x[:, huge] / peak[huge]) ** 2, axis=0))
    return {
        "max": peak.tolist(),
        "rms": rms.tolist(),
        "tail_max": np.abs(tail).max(axis=0).tolist(),
        "tv": np.asarray(tv).tolist(),
    }


def compute_metrics(
    time: FloatArray,
    error: FloatArray,
    command: FloatArray,
    signals: dict[str, FloatArray],
    torque: FloatArray | None = None,
) -> dict[str, list[float]]:
    """The standard metrics of a run, name -> one float per channel.

    ``error_max``, ``error_rms``, ``error_tail_max``, ``control_max``, ``control_rms``,
    ``control_tv``, ``torque_max``, ``torque_rms``, ``torque_tv`` (the joint torque, when
    given), and ``X_max``, ``X_rms``, ``X_tv``, ``X_tail_max`` for every logged
    signal ``X``.
    """
    duration = float(time[-1] - time[0]) if len(time) > 1 else 0.0
    out: dict[str, list[float]] = {}
    e = channel_stats(error, duration)
    out["error_max"], out["error_rms"], out["error_tail_max"] = e["max"], e["rms"], e["tail_max"]
    c = channel_stats(command, duration)
    out["control_max"], out["control_rms"], out["control_tv"] = c["max"], c["rms"], c["tv"]
    if torque is not None:
        tq = channel_stats(torque, duration)
        out["torque_max"], out["torque_rms"], out["torque_tv"] = tq["max"], tq["rms"], tq["tv"]
    for name, values in signals.items():
        s = channel_stats(values, duration)
        for stat in ("max", "rms", "tv", "tail_max"):
            out[f"{name}_{stat}"] = s[stat]
    return out
