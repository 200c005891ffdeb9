"""Metrics against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from smcpin.metrics import channel_stats, compute_metrics


def test_sine_rms_max_and_total_variation():
    A, f, T = 0.3, 2.0, 3.0
    t = np.linspace(0.0, T, 300001)
    x = A * np.sin(2 * np.pi * f * t)
    s = channel_stats(x[:, None], T)
    assert s["max"][0] == pytest.approx(A, rel=1e-9)
    assert s["rms"][0] == pytest.approx(A / np.sqrt(2), rel=1e-4)
    assert s["tv"][0] == pytest.approx(4 * A * f, rel=1e-6)  # 4 A per period, per second


def test_the_rms_of_huge_values_is_their_rms_not_an_overflow():
    """A command of 1e299 (a law with absurd gains, saturated by the actuators) has the
    square-wave rms U, not NaN from x * x overflowing; ordinary values keep their bits."""
    import warnings

    U = 1.6e299
    x = U * np.where(np.arange(1001) % 2 == 0, 1.0, -1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = channel_stats(np.stack([x, x / U], axis=1), 1.0)
    assert s["rms"][0] == pytest.approx(U, rel=1e-12) and s["rms"][1] == np.sqrt(np.mean(x / U * (x / U)))


def test_bang_bang_total_variation_and_tail():
    U = 5.0  # switching every 1 ms sample
    x = U * np.where(np.arange(1001) % 2 == 0, 1.0, -1.0)
    s = channel_stats(x, 1.0)
    assert s["tv"][0] == pytest.approx(2 * U * 1000, rel=1e-12)
    ramp = np.linspace(0.0, 1.0, 101)
    assert channel_stats(ramp, 1.0)["tail_max"][0] == pytest.approx(1.0)
    assert channel_stats(ramp[::-1], 1.0)["tail_max"][0] == pytest.approx(0.1, abs=1e-12)


def test_compute_metrics_names_every_signal():
    t = np.linspace(0, 1, 11)
    m = compute_metrics(t, np.zeros((11, 2)), np.ones((11, 2)), {"s": np.ones((11, 3))})
    assert set(m) == {
        "error_max",
        "error_rms",
        "error_tail_max",
        "control_max",
        "control_rms",
        "control_tv",
        "s_max",
        "s_rms",
        "s_tv",
        "s_tail_max",
    }
    assert m["s_max"] == [1.0, 1.0, 1.0]
    assert m["control_tv"] == [0.0, 0.0]
