"""Analytic identities of the plant: aba vs. M^-1 (tau - h), friction, energy conservation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smcpin
from smcpin.plant import Plant, PlantOptions


def _mass_matrix(model, data, q):
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lee1991", "ferrara2007", "chain-4", "chain-5-spatial", "panda", "kinova"])
def test_plant_acceleration_is_M_inverse_of_tau_minus_h_minus_friction(name, rng):
    robot = smcpin.load_robot(name)
    model, data = robot.model, robot.model.createData()
    plant = Plant(model, 1e-3)
    for _ in range(10):
        q = (
            pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
            if model.nq != model.nv
            else rng.uniform(-2, 2, model.nq)
        )
        v, tau = rng.normal(size=model.nv), rng.normal(size=model.nv) * 5
        M = _mass_matrix(model, data, q)
        h = pin.nonLinearEffects(model, data, q, v)
        expected = np.linalg.solve(M, tau - h - model.damping * v)
        a = plant.acceleration(0.0, q[:, None], v[:, None], tau[:, None])
        assert a.shape == (model.nv, 1)
        np.testing.assert_allclose(a[:, 0], expected, rtol=1e-9, atol=1e-9)


def test_aba_equals_M_inverse_tau_minus_h(panda, rng):
    model, data = panda.model, panda.model.createData()
    for _ in range(20):
        q, v, tau = rng.uniform(-2, 2, 7), rng.normal(size=7), rng.normal(size=7) * 10
        M = _mass_matrix(model, data, q)
        h = pin.nonLinearEffects(model, data, q, v)
        np.testing.assert_allclose(pin.aba(model, data, q, v, tau), np.linalg.solve(M, tau - h), rtol=1e-9, atol=1e-9)


def test_panda_damping_from_the_urdf_is_applied(panda):
    """aba ignores URDF damping (0.003 on the Panda's arm joints); the plant does not."""
    assert np.all(panda.model.damping > 0)
    plant = Plant(panda.model, 1e-3)
    q, v, tau = panda.q_start, np.full(7, 2.0), np.zeros(7)
    data = panda.model.createData()
    drop = pin.aba(panda.model, data, q, v, tau) - plant.acceleration(0.0, q[:, None], v[:, None], tau[:, None])[:, 0]
    M = _mass_matrix(panda.model, data, q)
    np.testing.assert_allclose(M @ drop, panda.model.damping * v, rtol=1e-9, atol=1e-12)


def test_coulomb_friction_opposes_motion():
    robot = smcpin.make_chain(1, friction=0.5, masses=1.0, lengths=0.3)
    plant = Plant(robot.model, 1e-3)
    q = np.array([-np.pi / 2])  # hanging: gravity torque is zero
    for v in (0.5, -0.5):
        a = plant.acceleration(0.0, q[:, None], np.array([[v]]), np.zeros((1, 1)))[:, 0]
        M = _mass_matrix(robot.model, robot.model.createData(), q)[0, 0]
        assert a[0] * M == pytest.approx(-0.5 * np.sign(v), rel=1e-6)


def _energy_drift(robot, integrator, dt, duration=1.0, seed=3):
    rng = np.random.default_rng(seed)
    plant = Plant(robot.model, dt, PlantOptions(integrator=integrator, sim_dt=dt))
    q, v = rng.uniform(-1, 1, robot.nq)[:, None], rng.uniform(-2, 2, robot.nv)[:, None]
    e0 = plant.energy(q, v)
    drift = 0.0
    for k in range(round(duration / dt)):
        q, v = plant.step(k * dt, q, v, np.zeros((robot.nv, 1)))
        drift = max(drift, abs(plant.energy(q, v) - e0))
    return drift


@pytest.mark.parametrize("name", ["lee1991", "chain-3-spatial"])
def test_energy_is_conserved_to_the_integrators_order(name):
    """Zero torque, no friction: the energy error of a 1 s run shrinks as dt (Euler) and dt^4 (RK4).

    Bounds stated from the runs: semi-implicit Euler at 1 ms keeps |E - E0| below 5e-2 J on
    these arms; RK4 at 1 ms below 1e-7 J.
    """
    robot = smcpin.load_robot(name)
    assert not np.any(robot.model.damping) and not np.any(robot.model.friction)
    euler = [_energy_drift(robot, "euler", dt) for dt in (1e-3, 5e-4)]
    rk4 = [_energy_drift(robot, "rk4", dt) for dt in (4e-3, 2e-3)]
    assert euler[0] < 5e-2
    assert 1.6 < euler[0] / euler[1] < 2.6  # first order
    assert _energy_drift(robot, "rk4", 1e-3) < 1e-7
    assert rk4[0] / rk4[1] > 10.0  # fourth order: ideally 16
    ros2 = [_energy_drift(robot, "rosenbrock", dt) for dt in (2e-3, 1e-3)]
    assert 3.0 < ros2[0] / ros2[1] < 5.0  # second order (without friction W = I: an explicit RK2)


def test_the_implicit_plant_takes_a_stiff_damper_at_its_closed_form():
    """A 1-link chain without gravity, at rest, under a constant torque tau with
    viscous friction d: ``I v' = tau - d v``, ``v(t) = tau/d (1 - exp(-d t / I))``. With
    ``d / I`` 1e5 times the step's rate, explicit RK4 blows up; ROS2 (L-stable, exact
    Jacobian here) decays to ``tau / d`` and follows the closed form once the fast mode
    has died (its error there is the O(dt^2) of the slow motion: none)."""
    import warnings

    d, tau, dt = 50.0, 0.2, 1e-3
    robot = smcpin.make_chain(1, masses=0.01, lengths=0.1, damping=d)
    robot.model.gravity = pin.Motion.Zero()
    I = float(pin.crba(robot.model, robot.model.createData(), np.array([-np.pi / 2]))[0, 0])
    assert d / I * dt > 1e3
    for integrator, stable in (("rosenbrock", True), ("rk4", False)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", smcpin.errors.StiffnessWarning)
            plant = Plant(robot.model, dt, PlantOptions(integrator=integrator))
        q, v = np.array([[-np.pi / 2]]), np.zeros((1, 1))
        with np.errstate(all="ignore"):
            for k in range(20):
                q, v = plant.step(k * dt, q, v, np.array([[tau]]))
        if stable:
            assert v[0, 0] == pytest.approx(tau / d * (1 - np.exp(-d * 20 * dt / I)), rel=1e-9)
        else:
            assert not abs(v[0, 0]) < 1e3  # explicit: the fast mode grew without bound
    assert Plant(robot.model, dt).integrator == "rosenbrock"  # what auto takes here


@pytest.mark.slow
def test_plant_warns_when_its_step_is_longer_than_a_joints_friction_time_constant():
    """z1's last joint: M_66 ~ 8e-4 kg m^2 with d = 1 N m s/rad is a 0.8 ms viscous time
    constant, its smoothed Coulomb friction (1 N m at 1 mrad/s) far shorter: explicit RK4
    at 1 ms warns; the default (auto) takes the implicit method there and does not. The
    Panda (d = 0.003) and the papers' arms are fine with RK4 at 1 ms."""
    import warnings

    z1 = smcpin.load_robot("z1")
    viscous, dry = smcpin.Plant(z1.model, 1e-5).friction_time_constants()
    inertia = np.diag(pin.crba(z1.model, z1.model.createData(), pin.neutral(z1.model)))
    np.testing.assert_allclose(viscous, inertia / np.array(z1.model.damping), rtol=1e-12)
    from smcpin.friction import COULOMB_SMOOTHING

    np.testing.assert_allclose(dry, inertia * COULOMB_SMOOTHING / np.array(z1.model.friction), rtol=1e-12)
    with pytest.warns(smcpin.errors.StiffnessWarning, match="joint6"):
        smcpin.Plant(z1.model, 1e-3, PlantOptions(integrator="rk4"))
    for name in ("panda", "lee1991", "ferrara2007", "z1", "xarm7"):
        with warnings.catch_warnings():
            warnings.simplefilter("error", smcpin.errors.StiffnessWarning)
            plant = smcpin.Plant(smcpin.load_robot(name).model, 1e-3)
        assert plant.integrator == ("rosenbrock" if name in ("z1", "xarm7") else "rk4")
