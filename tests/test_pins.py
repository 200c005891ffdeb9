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
#: runs that a change at the level of rounding moves further than TOLERANCE: Ferrara &
#: Magnani's smoothed law switches like the sign in its reaching phase (the first 0.63 s
#: at the reproduction's 0.5 ms), so a 1e-15 change of q0 (or another build of the math
#: libraries) moves its command by a few percent and its configurations and metrics by
#: about 1e-5 (measured by the test below). They are pinned by their configurations and
#: metrics, to this relative tolerance; their commands and signals are not compared
#: sample by sample.
SENSITIVE = {"ferrara2007/fosmc-smooth": 5e-4}
SENSITIVE_LAWS = {key.split("/")[1] for key in SENSITIVE}


def _close(name: str, got: np.ndarray, pinned: np.ndarray, tolerance: float = TOLERANCE) -> None:
    assert got.shape == pinned.shape, f"{name}: shape {got.shape}, pinned {pinned.shape}"
    scale = max(float(np.abs(pinned).max()), 1e-300)
    worst = float(np.abs(got - pinned).max()) / scale
    assert worst <= tolerance, f"{name}: moved by {worst:.3g} of its scale {scale:.3g}"


@pytest.mark.slow
@pytest.mark.parametrize("paper", ["lee1991", "ferrara2007", "jezernik1994"])
def test_reproduction_is_pinned(paper):
    with np.load(PINS) as data:
        pinned = {k: data[k] for k in data.files if k.startswith(paper + "/")}
    rep = experiment(paper).run()
    assert {f"{paper}/{r}" for r in rep.runs} == {k.split(":")[0] for k in pinned}
    for run_id, result in rep.runs.items():
        key = f"{paper}/{run_id}"
        tolerance = SENSITIVE.get(key, TOLERANCE)
        _close(f"{key} q", result.q[::EVERY], pinned[f"{key}:q"], tolerance)
        signals = {k.split(":signal:")[1] for k in pinned if k.startswith(key + ":signal:")}
        assert signals <= set(result.signals), f"{key}: signals {sorted(signals - set(result.signals))} missing"
        if key not in SENSITIVE:
            _close(f"{key} command", result.command[::EVERY], pinned[f"{key}:command"])
            _close(f"{key} torque", result.torque[::EVERY], pinned[f"{key}:torque"])
            for name in signals:
                _close(f"{key} {name}", result.signals[name][::EVERY], pinned[f"{key}:signal:{name}"])
        metrics = json.loads(str(pinned[f"{key}:metrics"]))
        got = result.metrics()
        for name, values in metrics.items():
            _close(f"{key} metric {name}", np.array(got[name]), np.array(values), tolerance)


@pytest.mark.slow
def test_the_loosely_pinned_runs_are_the_rounding_sensitive_ones():
    """A run is pinned loosely only when a change at the level of rounding (1e-15 on q0)
    really moves it beyond TOLERANCE, and its tolerance is at least ten times what that
    change does to its configurations and metrics (so the pin is not flaky) and not a
    hundred times more (so it is not a formality)."""
    import smcpin
    from smcpin.controllers import make_controller
    from smcpin.controllers.ferrara import PAPER_M
    from smcpin.experiments import ferrara2007 as paper

    arm = smcpin.load_robot("ferrara2007")
    uncertainty = smcpin.Uncertainty(payloads=(smcpin.Payload(paper.LOAD, "tip"),))

    def run(law: str, dq: float) -> smcpin.Result:
        options = {"gains": "paper", "output": paper.output(), "B0_configuration": list(paper.B0_CONFIGURATION)}
        controller = make_controller(law, **options, M=list(PAPER_M))
        q0 = list(np.asarray(paper.Q0) + dq)
        return smcpin.simulate(
            arm,
            controller,
            paper.reference(),
            duration=paper.DURATION,
            control_dt=paper.CONTROL_DT,
            q0=q0,
            v0=[0.0, 0.0],
            uncertainty=uncertainty,
        )

    def moved(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))

    for law in ("fosmc-smooth", "fosmc"):
        a, b = run(law, 0.0), run(law, 1e-15)
        tolerance = SENSITIVE.get(f"ferrara2007/{law}", TOLERANCE)
        metrics = max(moved(np.array(v), np.array(b.metrics()[k])) for k, v in a.metrics().items())
        if law in SENSITIVE_LAWS:
            assert moved(a.command, b.command) > 1e3 * TOLERANCE  # not pinnable sample by sample
        assert max(moved(a.q, b.q), metrics) <= tolerance / 10, (law, moved(a.q, b.q), metrics)
        if law in SENSITIVE_LAWS:
            assert max(moved(a.q, b.q), metrics) >= tolerance / 1000, (law, moved(a.q, b.q), metrics)
