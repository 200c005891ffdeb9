"""The papers' reproductions are pinned: the nine Lee runs, the four Ferrara & Magnani runs
and the two Jezernik, Curk & Harnik runs give the numbers they gave when the pins were
written (``tests/data/make_reproduction_pins.py``), to 1e-9 of each array's scale."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from smcpin.experiments import experiment

PINS = Path(__file__).parent / "data" / "reproductions.npz"
EVERY = 10
TOLERANCE = 1e-9


def _close(name: str, got: np.ndarray, pinned: np.ndarray) -> None:
    assert got.shape == pinned.shape, f"{name}: shape {got.shape}, pinned {pinned.shape}"
    scale = max(float(np.abs(pinned).max()), 1e-300)
    worst = float(np.abs(got - pinned).max()) / scale
    assert worst <= TOLERANCE, f"{name}: moved by {worst:.3g} of its scale {scale:.3g}"


@pytest.mark.parametrize("paper", ["lee1991", "ferrara2007", "jezernik1994"])
def test_reproduction_is_pinned(paper):
    with np.load(PINS) as data:
        pinned = {k: data[k] for k in data.files if k.startswith(paper + "/")}
    rep = experiment(paper).run()
    assert {f"{paper}/{r}" for r in rep.runs} == {k.split(":")[0] for k in pinned}
    for run_id, result in rep.runs.items():
        key = f"{paper}/{run_id}"
        _close(f"{key} q", result.q[::EVERY], pinned[f"{key}:q"])
        _close(f"{key} command", result.command[::EVERY], pinned[f"{key}:command"])
        _close(f"{key} torque", result.torque[::EVERY], pinned[f"{key}:torque"])
        signals = {k.split(":signal:")[1] for k in pinned if k.startswith(key + ":signal:")}
        assert signals <= set(result.signals), f"{key}: signals {sorted(signals - set(result.signals))} missing"
        for name in signals:
            _close(f"{key} {name}", result.signals[name][::EVERY], pinned[f"{key}:signal:{name}"])
        metrics = json.loads(str(pinned[f"{key}:metrics"]))
        got = result.metrics()
        for name, values in metrics.items():
            _close(f"{key} metric {name}", np.array(got[name]), np.array(values))
