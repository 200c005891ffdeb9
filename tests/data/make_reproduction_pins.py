"""Write ``reproductions.npz``: the paper reproductions' runs, pinned.

The pins were written before the laws moved onto rollout columns (commit d08cd4a) and are
kept: ``tests/test_pins.py`` checks that every run still gives the same numbers to 1e-9.
Run it again only for a change that is meant to move the numbers, and say why. Written
again on 2026-12-18 when Ferrara & Magnani's reproduction moved to its 0.5 ms period
(its smoothed law chatters at 1 ms); Lee's and Jezernik's runs were unchanged to 1e-9.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from smcpin.experiments import experiment

EVERY = 10  # keep every 10th sample


def pins() -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {}
    for name in ("lee1991", "ferrara2007", "jezernik1994"):
        rep = experiment(name).run()
        for run_id, result in rep.runs.items():
            key = f"{name}/{run_id}"
            arrays[f"{key}:q"] = result.q[::EVERY]
            arrays[f"{key}:command"] = result.command[::EVERY]
            arrays[f"{key}:torque"] = result.torque[::EVERY]
            for signal, values in result.signals.items():
                arrays[f"{key}:signal:{signal}"] = values[::EVERY]
            arrays[f"{key}:metrics"] = np.array(json.dumps(result.metrics()))
    return arrays


if __name__ == "__main__":
    out = Path(__file__).with_name("reproductions.npz")
    np.savez_compressed(out, **pins())
    print(out, out.stat().st_size, "bytes")
