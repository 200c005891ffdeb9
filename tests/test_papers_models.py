"""The bundled arms equal the papers' closed forms (written here, independently of the URDFs).

Lee (1991) eq. (46) and Ferrara & Magnani (2007) section 5 (b11, b12, b22, g1, g2), at
seeded random states, to 1e-9 relative.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smcpin

RTOL = 1e-9


def lee_eq46(q, qd, m1=0.782, m2=0.782, l1=0.23, l2=0.23, g=9.8):
    """Lee (1991) eq. (46): inertia M and non-inertial torques h of the point-mass arm."""
    c1, c2, s2 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1])
    c12 = np.cos(q[0] + q[1])
    M11 = l2**2 * m2 + 2 * l1 * l2 * m2 * c2 + l1**2 * (m1 + m2)
    M12 = l2**2 * m2 + l1 * l2 * m2 * c2
    M22 = l2**2 * m2
    h1 = (
        -m2 * l1 * l2 * s2 * qd[1] ** 2
        - 2 * m2 * l1 * l2 * s2 * qd[0] * qd[1]
        + m2 * l2 * g * c12
        + (m1 + m2) * l1 * g * c1
    )
    h2 = m2 * l1 * l2 * s2 * qd[0] ** 2 + m2 * l2 * g * c12
    return np.array([[M11, M12], [M12, M22]]), np.array([h1, h2])


def ferrara_model(q, qd, g=9.81):
    """Ferrara & Magnani (2007) section 5 / Sciavicco-Siciliano: B(q), C(q, qd) qd, g(q)."""
    a1, l1, l2 = 1.0, 0.5, 0.5
    ml1 = ml2 = 50.0
    mm2 = 5.0
    Il1 = Il2 = 10.0
    Im1 = Im2 = 0.01
    kr1 = kr2 = 100.0
    c1, c2, s2 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1])
    c12 = np.cos(q[0] + q[1])
    b11 = Il1 + ml1 * l1**2 + kr1**2 * Im1 + Il2 + ml2 * (a1**2 + l2**2 + 2 * a1 * l2 * c2) + Im2 + mm2 * a1**2
    b12 = Il2 + ml2 * (l2**2 + a1 * l2 * c2) + kr2 * Im2
    b22 = Il2 + ml2 * l2**2 + kr2**2 * Im2
    g1 = (ml1 * l1 + mm2 * a1 + ml2 * a1) * g * c1 + ml2 * l2 * g * c12
    g2 = ml2 * l2 * g * c12
    h = -ml2 * a1 * l2 * s2  # Christoffel coefficient of the textbook arm
    coriolis = np.array([2 * h * qd[0] * qd[1] + h * qd[1] ** 2, -h * qd[0] ** 2])
    return np.array([[b11, b12], [b12, b22]]), coriolis, np.array([g1, g2])


def random_states(rng, n=24, scale=3.0):
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 2), rng.uniform(-scale, scale, 2)


def test_lee1991_inertia_and_nonlinear_effects_equal_eq46(lee, rng):
    model, data = lee.model, lee.model.createData()
    assert model.gravity.linear[2] == pytest.approx(-9.8)
    for q, qd in random_states(rng):
        M_paper, h_paper = lee_eq46(q, qd)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, qd)
        np.testing.assert_allclose(M, M_paper, rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(h, h_paper, rtol=RTOL, atol=1e-12)


def test_lee1991_positive_angles_lift_against_gravity(lee):
    data = lee.model.createData()
    # stretched horizontally (q = 0): holding it takes positive torque at both joints
    tau = pin.computeGeneralizedGravity(lee.model, data, np.zeros(2))
    assert tau[0] > 0 and tau[1] > 0
    # a positive joint-1 angle raises the tip
    pin.framesForwardKinematics(lee.model, data, np.array([0.3, 0.0]))
    assert data.oMf[lee.model.getFrameId("tip")].translation[2] == pytest.approx(0.46 * np.sin(0.3))


def test_ferrara2007_inertia_and_gravity_equal_the_paper(ferrara, rng):
    model, data = ferrara.model, ferrara.model.createData()
    assert (model.nq, model.nv) == (2, 2)  # the rotors are mimic joints, not degrees of freedom
    for q, qd in random_states(rng):
        B, coriolis, g = ferrara_model(q, qd)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(M, B, rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(model, data, q), g, rtol=RTOL, atol=1e-9)
        nle = pin.nonLinearEffects(model, data, q, qd)
        np.testing.assert_allclose(nle, coriolis + g, rtol=RTOL, atol=1e-9)
    np.testing.assert_allclose(ferrara.model.damping, [0.01, 0.01])


def test_ferrara2007_B0_is_the_papers(ferrara):
    nominal = smcpin.NominalModel(ferrara.model)
    B0 = nominal.constant_inertia(np.array([0.0, np.pi / 2]))
    np.testing.assert_allclose(B0, [[200.01, 23.5], [23.5, 122.5]], rtol=1e-12)


def test_every_bundled_robot_loads():
    from smcpin.robots import BUNDLED

    for name in BUNDLED:
        robot = smcpin.load_robot(name)
        assert robot.nv == 2 and robot.end_effector == "tip"


def test_lee1991_midmass_is_eq46_with_the_masses_at_mid_link(rng):
    """The variant that matches the paper's torques: the same closed form with the masses'
    distance from their joints halved (point masses at l/2; the next link still starts at l)."""
    robot = smcpin.load_robot("lee1991-midmass")
    model, data = robot.model, robot.model.createData()
    m, l, g = 0.782, 0.23, 9.8
    for q, qd in random_states(rng, n=10):
        c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q.sum())
        r = l / 2  # centre of each mass
        M11 = m * r**2 + m * (l**2 + r**2 + 2 * l * r * c2)
        M12 = m * (r**2 + l * r * c2)
        M22 = m * r**2
        h = -m * l * r * s2
        nle = np.array(
            [
                2 * h * qd[0] * qd[1] + h * qd[1] ** 2 + (m * r + m * l) * g * c1 + m * r * g * c12,
                -h * qd[0] ** 2 + m * r * g * c12,
            ]
        )
        M = pin.crba(model, data, q)
        np.testing.assert_allclose(M, [[M11, M12], [M12, M22]], rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(pin.nonLinearEffects(model, data, q, qd), nle, rtol=RTOL, atol=1e-12)
