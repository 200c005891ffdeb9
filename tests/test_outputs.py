"""Output maps: L1 and L2 qd against finite differences, on several robots."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smcpin
from smcpin.outputs import FrameOutput, JointOutput, LinearJointOutput, parse_output

CASES = [
    ("lee1991", LinearJointOutput([[1.0, 0.0], [1.0, 1.0]])),
    ("ferrara2007", LinearJointOutput([[1.0, 0.0], [1.0, 1.0]])),
    ("lee1991", FrameOutput("tip", axes=(0, 2))),
    ("ferrara2007", FrameOutput("tip", axes=(0, 2))),
    ("chain-5-spatial", FrameOutput("tip")),
    ("panda", FrameOutput("panda_hand")),
    ("ur5", FrameOutput("tool0", axes=(0, 1))),
    ("kinova", JointOutput()),
]


@pytest.mark.parametrize(("name", "output"), CASES, ids=lambda x: x if isinstance(x, str) else type(x).__name__)
def test_jacobian_and_drift_match_finite_differences(name, output, rng):
    robot = smcpin.load_robot(name)
    model, data = robot.model, robot.model.createData()
    h = 1e-6
    for _ in range(4):
        q = pin.integrate(model, robot.q_start, rng.uniform(-0.4, 0.4, model.nv))
        v = rng.normal(size=model.nv)
        L1 = output.jacobian(model, data, q)
        assert L1.shape == (output.dim(model), model.nv)
        # Zd = L1 qd (6)
        z_plus = output.value(model, data, pin.integrate(model, q, v * h))
        z_minus = output.value(model, data, pin.integrate(model, q, -v * h))
        np.testing.assert_allclose(L1 @ v, (z_plus - z_minus) / (2 * h), rtol=1e-6, atol=1e-7)
        # L2 qd = (d/dt L1) qd (7), the derivative along the motion
        J_plus = output.jacobian(model, data, pin.integrate(model, q, v * h))
        J_minus = output.jacobian(model, data, pin.integrate(model, q, -v * h))
        np.testing.assert_allclose(
            output.drift(model, data, q, v), (J_plus - J_minus) / (2 * h) @ v, rtol=1e-5, atol=1e-6
        )


def test_papers_output_is_the_absolute_link_angles(ferrara):
    out = LinearJointOutput([[1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(out.value(ferrara.model, ferrara.model.createData(), np.array([0.3, -0.5])), [0.3, -0.2])


def test_parse_output_and_errors(lee):
    assert isinstance(parse_output("joints"), JointOutput)
    tip = parse_output("frame:tip:xz")
    assert isinstance(tip, FrameOutput) and tip.axes == (0, 2) and tip.dim(lee.model) == 2
    assert tip.names(lee.model) == ["tip.x", "tip.z"]
    for bad, message in (
        ("frame:tip:w", "axes must be letters"),
        ("task", "expected 'joints'"),
        ("frame:", "expected 'joints'"),
    ):
        with pytest.raises(smcpin.InputError, match=message):
            parse_output(bad)
    with pytest.raises(smcpin.UnknownNameError, match="unknown frame 'hand'"):
        FrameOutput("hand").dim(lee.model)
    with pytest.raises(smcpin.InputError, match="full row rank"):
        LinearJointOutput([[1.0, 1.0], [2.0, 2.0]])
    with pytest.raises(smcpin.ShapeError, match="L"):
        LinearJointOutput([[1.0, 0.0, 0.0]]).dim(lee.model)
