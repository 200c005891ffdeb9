"""The nominal model's kinematic quantities against finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smcpin


@pytest.mark.parametrize(("name", "frame"), [("panda", "panda_hand"), ("chain-4-spatial", "tip"), ("lee1991", "tip")])
def test_frame_jacobian_and_its_derivative_match_finite_differences(name, frame, rng):
    robot = smcpin.load_robot(name)
    nominal = smcpin.NominalModel(robot.model)
    model = robot.model
    h = 1e-6
    for _ in range(3):
        q = robot.q_start + rng.uniform(-0.3, 0.3, robot.nq)
        v = rng.normal(size=robot.nv)
        qc, vc = q[:, None], v[:, None]
        J = nominal.frame_jacobian(qc, frame)
        assert J.shape == (1, 6, robot.nv)
        J = J[0]
        # position rate = J_linear v
        p_plus = nominal.frame_position(pin.integrate(model, q, v * h)[:, None], frame)
        p_minus = nominal.frame_position(pin.integrate(model, q, -v * h)[:, None], frame)
        assert p_plus.shape == (3, 1)
        np.testing.assert_allclose(J[:3] @ v, (p_plus - p_minus)[:, 0] / (2 * h), rtol=1e-6, atol=1e-7)
        # dJ/dt along v
        dJ = nominal.frame_jacobian_time_variation(qc, vc, frame)
        assert dJ.shape == (1, 6, robot.nv)
        dJ = dJ[0]
        J_plus = nominal.frame_jacobian(pin.integrate(model, q, v * h)[:, None], frame)[0]
        J_minus = nominal.frame_jacobian(pin.integrate(model, q, -v * h)[:, None], frame)[0]
        np.testing.assert_allclose(dJ, (J_plus - J_minus) / (2 * h), rtol=1e-5, atol=1e-6)
        # the drift acceleration of the origin is dJ/dt v for the linear part
        drift = nominal.frame_drift(qc, vc, frame)
        assert drift.shape == (6, 1)
        np.testing.assert_allclose(drift[:3, 0], dJ[:3] @ v, rtol=1e-9, atol=1e-9)


def test_constant_and_mean_inertia(lee):
    nominal = smcpin.NominalModel(lee.model, q_start=lee.q_start)
    M0 = nominal.constant_inertia()
    assert M0.shape == (2, 2)
    np.testing.assert_allclose(M0, nominal.mass_matrix(lee.q_start[:, None])[0])
    np.testing.assert_allclose(nominal.constant_inertia(diagonal=True), np.diag(np.diag(M0)))
    Q = np.array([[0.0, 0.0], [0.0, np.pi / 2], [0.0, np.pi]])
    np.testing.assert_allclose(
        nominal.mean_inertia(Q), np.mean([nominal.mass_matrix(q[:, None])[0] for q in Q], axis=0)
    )
    with pytest.raises(smcpin.ShapeError, match="configurations"):
        nominal.mean_inertia(np.zeros((3, 5)))


def test_inverse_dynamics_includes_the_nominal_friction(ferrara, rng):
    nominal = smcpin.NominalModel(ferrara.model)
    q, v, a = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    qc, vc, ac = q[:, None], v[:, None], a[:, None]
    expected = nominal.mass_matrix(qc)[0] @ a + nominal.nonlinear_effects(qc, vc)[:, 0]
    tau = nominal.inverse_dynamics(qc, vc, ac)
    assert tau.shape == (2, 1)
    np.testing.assert_allclose(tau[:, 0], expected, rtol=1e-10)
    np.testing.assert_allclose(
        nominal.nonlinear_effects(qc, vc)[:, 0] - pin.nonLinearEffects(ferrara.model, nominal.data, q, v),
        0.01 * v,
        rtol=1e-10,
    )


def test_shapes_are_checked(lee):
    nominal = smcpin.NominalModel(lee.model)
    with pytest.raises(smcpin.ShapeError, match=r"q has shape \(3,\), expected \(2, 1\) columns"):
        nominal.mass_matrix(np.zeros(3))
    with pytest.raises(smcpin.UnknownNameError, match="unknown frame 'hand'"):
        nominal.frame_jacobian(np.zeros((2, 1)), "hand")
