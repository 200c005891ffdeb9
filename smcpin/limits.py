"""Limits on the sizes a user controls, each raised by an environment variable.

A size beyond its limit is refused up front, in one line naming the limit and the variable,
instead of exhausting the machine later: Pinocchio's data and the plant's per-step work grow
fast with the number of joints (a 500-link chain took 12 GB), a run's logs and time with its
samples, a sweep's with its draws.
"""

from __future__ import annotations

import os

from smcpin.errors import InputError

#: (environment variable, default) of each limit
LIMITS = {
    "dof": ("SMCPIN_MAX_DOF", 100),  # joints of a robot (velocity coordinates)
    "steps": ("SMCPIN_MAX_STEPS", 20_000_000),  # control samples of a run, settling included
    "sim_steps": ("SMCPIN_MAX_SIM_STEPS", 50_000_000),  # integration steps of a run (substeps of its samples)
    "sweep_runs": ("SMCPIN_MAX_SWEEP_RUNS", 1_000_000),  # payloads x draws x controllers of a sweep
    "log_gib": ("SMCPIN_MAX_LOG_GIB", 4),  # GiB of a run's logs in memory, or of a result file's arrays
}


def limit(kind: str) -> int:
    """The limit of ``kind`` (see :data:`LIMITS`), from its environment variable if set."""
    variable, default = LIMITS[kind]
    text = os.environ.get(variable)
    if text is None:
        return default
    try:
        value = int(float(text))
    except (ValueError, OverflowError):  # (1e999 is infinity, which no integer holds)
        raise InputError(f"{variable}={text!r}: expected a positive integer") from None
    if value < 1:
        raise InputError(f"{variable}={text!r}: expected a positive integer")
    return value


def check(kind: str, value: float, what: str) -> None:
    """Refuse ``value`` above the limit of ``kind``: ``what`` says what was counted."""
    top = limit(kind)
    if not value <= top:  # (a NaN or an infinity is above it too)
        variable = LIMITS[kind][0]
        try:
            shown = f"{float(value):.4g}"
        except OverflowError:  # an integer beyond the floats
            shown = "more than 1e308"
        raise InputError(f"{what}: {shown} is above the limit of {top:g}; set {variable} to raise it")
