"""References: the papers' closed forms, and derivatives against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

import smcpin
from smcpin.references import parse_reference

ALL = [
    smcpin.Cycloidal(start=[0.0, 0.1], end=[1.0, -1.0], duration=2.0),
    smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0),
    smcpin.CosineRiseHold(delta=[-1.5, 1.0], omega=2.5, offset=[0.2, 0.0]),
    smcpin.Quintic(start=[0.0, 0.5, -0.2], end=[1.0, 0.0, 0.3], duration=1.5),
    smcpin.Sinusoid(amplitude=[0.2, 0.1], frequency=[0.5, 1.5], phase=[0.0, 1.0], offset=[1.0, 0.0]),
    smcpin.Constant(value=[0.3, -0.2]),
]


@pytest.mark.parametrize("ref", ALL, ids=lambda r: r.kind)
def test_derivatives_match_central_differences(ref):
    t = np.linspace(0.013, 1.17, 40)  # inside the moving phases, away from the switch points
    h = 1e-6
    s, sp, sm = ref.evaluate(t), ref.evaluate(t + h), ref.evaluate(t - h)
    np.testing.assert_allclose(s.velocity, (sp.position - sm.position) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(s.acceleration, (sp.velocity - sm.velocity) / (2 * h), rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(s.jerk, (sp.acceleration - sm.acceleration) / (2 * h), rtol=1e-5, atol=1e-4)


def test_lee_eq47_cycloid_is_rest_to_rest():
    ref = smcpin.Cycloidal(start=[0, 0], end=[math.radians(60), math.radians(-60)], duration=2.0)
    s = ref.evaluate([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(s.position[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(s.position[1], [math.radians(30), math.radians(-30)], rtol=1e-12)
    np.testing.assert_allclose(s.position[2:], [[math.radians(60), math.radians(-60)]] * 2, rtol=1e-12)
    np.testing.assert_allclose(s.velocity[[0, 2, 3]], 0.0, atol=1e-12)


def test_ferrara_eq22_values():
    ref = smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0)
    t = np.array([0.0, 0.25, 1.0, 10.0])
    s = ref.evaluate(t)
    z1 = 1.6 - 1.6 * np.exp(-8 * t) - 12.8 * t * np.exp(-8 * t)
    z2 = 3.2 - 3.2 * np.exp(-8 * t) - 25.6 * t * np.exp(-8 * t)
    np.testing.assert_allclose(s.position, np.column_stack([z1, z2]), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(s.velocity[0], 0.0)


def test_jezernik_eq29_rises_then_holds():
    ref = smcpin.CosineRiseHold(delta=[-1.5], omega=math.pi / 1.2)
    s = ref.evaluate([0.0, 0.6, 1.2, 2.0])
    np.testing.assert_allclose(s.position[:, 0], [0.0, -0.75, -1.5, -1.5], atol=1e-12)
    np.testing.assert_allclose(s.velocity[2:, 0], 0.0, atol=1e-12)


def test_parse_reference_and_round_trip():
    ref = parse_reference("cycloidal start=0,0 end=1.047,-1.047 duration=2")
    assert isinstance(ref, smcpin.Cycloidal) and ref.dim == 2
    again = smcpin.references.reference_from_dict(ref.to_dict())
    np.testing.assert_array_equal(again.evaluate([0.7]).position, ref.evaluate([0.7]).position)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("spiral", "unknown reference kind 'spiral'"),
        ("cycloidal end=1 duration=-1", "duration must be positive"),
        ("cycloidal start=0,0 end=1,2,3 duration=1", "shape"),
        ("quintic speed=2", "no parameter 'speed'"),
        ("quintic end", "key=value"),
        ("quintic end=a", "not a number"),
        ("quintic duration=2", "needs end"),
        ("sinusoid amplitude=1 frequency=nan", "finite"),
    ],
)
def test_bad_references_are_refused(text, message):
    with pytest.raises(smcpin.SmcpinError, match=message):
        parse_reference(text)
