"""DC motor actuators and Jezernik, Curk & Harnik (1994)'s disturbance observers.

The motor alone against the closed forms of ``L di/dt = u - R i - K_e N qd``,
``tau = N K_m i``; the plant's integration of the electrical state; the observers alone
on one joint whose disturbance is exactly the load; the laws' decentralization; errors;
and the motor sizing rule."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math

import numpy as np
import pinocchio as pin
import pytest

import smcpin
from smcpin.actuators import dc_motors
from smcpin.controllers import make_controller
from smcpin.nominal import NominalModel

#: a vertical joint axis: gravity along -z does no work on the joint
VERTICAL = [[0.0, 0.0, 1.0]]


def _inertia(robot: smcpin.Robot) -> float:
    """The (constant) inertia of a 1-joint arm about its axis [kg m^2]."""
    return float(pin.crba(robot.model, robot.model.createData(), np.zeros(1))[0, 0])


@pytest.fixture(scope="module")
def jezernik() -> smcpin.Robot:
    return smcpin.load_robot("jezernik1994")


# -- the motor alone ----------------------------------------------------------------------
MOTOR = smcpin.DCMotor(
    resistance=2.0, inductance=0.02, torque_constant=0.1, back_emf=0.1, voltage_limit=24.0, gear=10.0
)


def test_locked_rotor_current_rises_with_the_electrical_time_constant():
    """Rotor locked (qd = 0): L di/dt = u - R i, so i(t) = u/R (1 - exp(-t R/L)); a 1e9 kg
    link about a vertical axis does not move under the motor's few N m."""
    arm = smcpin.make_chain(1, masses=1e9, axes=VERTICAL)
    dt, u = 1e-3, 12.0  # below the 24 V limit: not clipped
    plant = smcpin.Plant(arm.model, dt, actuator=smcpin.DCMotors([MOTOR]))
    R, tau_e = MOTOR.resistance, MOTOR.time_constant
    q, v = np.zeros((1, 1)), np.zeros((1, 1))
    current = []
    for k in range(60):  # six time constants L/R = 10 ms
        q, v = plant.step_motor(k * dt, q, v, np.array([[u]]))
        assert q.shape == v.shape == plant.current.shape == (1, 1)
        current.append(plant.current[0, 0])
    t = dt * np.arange(1, 61)
    expected = u / R * (1.0 - np.exp(-t / tau_e))
    for k in (2, 5, 10, 20, 30, 59):  # 0.3 to 6 L/R
        assert abs(current[k] - expected[k]) < 1e-3 * expected[k], (t[k], current[k], expected[k])
    assert abs(v[0, 0]) < 1e-6  # it really was locked: no back EMF to speak of
    # the joint torque is N K_m i
    np.testing.assert_allclose(plant.motor_torque(), MOTOR.gear * MOTOR.torque_constant * plant.current, rtol=1e-15)


def test_free_running_motor_reaches_the_no_load_speed():
    """No load, friction or gravity work: at steady state di/dt = 0 and J qdd = N K_m i = 0,
    so i = 0 and u = K_e N qd: qd = u / (K_e N). The speed lags the no-load ramp by the
    mechanical time constant R J / (K_e K_m N^2): q(t) -> u/(K_e N) (t - R J/(K_e K_m N^2))."""
    arm = smcpin.make_chain(1, masses=1.0, lengths=0.3, axes=VERTICAL)
    assert not np.any(arm.model.damping) and not np.any(arm.model.friction)
    J, m = _inertia(arm), MOTOR
    tau_m = m.resistance * J / (m.back_emf * m.torque_constant * m.gear**2)  # 60 ms
    dt, u, n = 1e-3, 12.0, 1000  # 1 s: about 17 tau_m
    plant = smcpin.Plant(arm.model, dt, actuator=smcpin.DCMotors([m]))
    q, v = np.zeros((1, 1)), np.zeros((1, 1))
    for k in range(n):
        q, v = plant.step_motor(k * dt, q, v, np.array([[u]]))
    w0 = u / (m.back_emf * m.gear)  # 12 rad/s
    assert abs(v[0, 0] - w0) < 1e-6 * w0
    assert abs(plant.current[0, 0]) < 1e-6 * u / m.resistance
    assert abs(q[0, 0] - w0 * (n * dt - tau_m)) < 1e-4 * w0 * tau_m
    # at the voltage limit the speed is the motor's no-load speed
    for k in range(n, 2 * n):
        q, v = plant.step_motor(k * dt, q, v, np.array([[1e3]]))  # clipped at 24 V
    assert abs(v[0, 0] - m.no_load_speed) < 1e-6 * m.no_load_speed


# -- integration of the electrical state --------------------------------------------------
def test_the_current_and_the_motion_are_one_fourth_order_rk4_state():
    """A free 1-joint arm on a motor is linear in ``x = (q, qd, i)``: ``qd' = N K_m i / J``,
    ``L i' = u - R i - K_e N qd``; its exact state at T is ``expm`` of the augmented
    system. The plant integrates the current with the arm in one RK4: its error at T falls
    16-fold when the step halves (fourth order in the coupled state, not only in q, qd)."""
    from scipy.linalg import expm

    arm = smcpin.make_chain(1, masses=1.0, lengths=0.3, axes=VERTICAL)
    J, m, u, T, control_dt = _inertia(arm), MOTOR, 12.0, 0.2, 4e-3
    A = np.zeros((4, 4))  # d/dt (q, qd, i, 1)
    A[0, 1] = 1.0
    A[1, 2] = m.gear * m.torque_constant / J
    A[2, 1:] = -m.back_emf * m.gear / m.inductance, -m.resistance / m.inductance, u / m.inductance
    exact = expm(A * T) @ np.array([0.0, 0.0, 0.0, 1.0])
    errors = []
    for sim_dt in (2e-3, 1e-3):
        plant = smcpin.Plant(arm.model, control_dt, smcpin.PlantOptions(sim_dt=sim_dt), actuator=smcpin.DCMotors([m]))
        q, v = np.zeros((1, 1)), np.zeros((1, 1))
        for k in range(round(T / control_dt)):
            q, v = plant.step_motor(k * control_dt, q, v, np.array([[u]]))
        state = np.array([q[0, 0], v[0, 0], plant.current[0, 0]])
        errors.append(np.abs(state - exact[:3]) / np.abs(exact[:3]))
    assert errors[0].max() > 1e-9  # the error is the method's, far above rounding
    np.testing.assert_array_less(12.0, errors[0] / errors[1])
    np.testing.assert_array_less(errors[0] / errors[1], 20.0)


def test_motors_on_continuous_joints_with_substeps_sample_the_periods_first_acceleration():
    """On an arm whose configuration is not a vector (kinova: continuous joints, nq != nv),
    with 4 substeps a period: the acceleration the plant reports for a period is the true
    one at its start, under the motors' torque there; the current moves with the voltage."""
    arm = smcpin.load_robot("kinova")
    actuator = dc_motors(arm.model)
    plant = smcpin.Plant(arm.model, 1e-3, smcpin.PlantOptions(sim_dt=2.5e-4), actuator=actuator)
    assert plant.substeps == 4 and arm.model.nq != arm.model.nv
    q, v = arm.q_start[:, None].copy(), np.zeros((arm.nv, 1))
    volts = np.random.default_rng(7).uniform(-1.0, 1.0, (5, arm.nv, 1)) * actuator.U[:, None]
    for k, u in enumerate(volts):
        expected = plant.acceleration(k * 1e-3, q, v, plant.motor_torque())
        before = plant.current.copy()
        q, v = plant.step_motor(k * 1e-3, q, v, u)
        np.testing.assert_allclose(plant.sample_acceleration, expected, rtol=1e-12, atol=1e-12)
        assert np.all(np.isfinite(q)) and not np.array_equal(plant.current, before)
    # the unit quaternions of the continuous joints stay unit (the stages integrate on the manifold)
    cs = q[: arm.model.nq, 0]
    for j in range(1, arm.model.njoints):
        joint = arm.model.joints[j]
        if joint.nq == 2:
            np.testing.assert_allclose(np.hypot(*cs[joint.idx_q : joint.idx_q + 2]), 1.0, rtol=1e-12)


def test_step_motor_on_a_torque_plant_is_refused_in_one_line():
    arm = smcpin.make_chain(1)
    with pytest.raises(smcpin.InputError, match="step_motor drives DC motors"):
        smcpin.Plant(arm.model, 1e-3).step_motor(0.0, np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))


def _bang_bang(robot, motors, sim_dt, seed=20261214, periods=1000, control_dt=5e-4):
    """Drive the plant open loop with a seeded random +-U voltage per control period."""
    actuator = smcpin.DCMotors(motors)
    plant = smcpin.Plant(robot.model, control_dt, smcpin.PlantOptions(sim_dt=sim_dt), actuator=actuator)
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(periods, robot.nv))
    q, v = robot.q_start.copy()[:, None], np.zeros((robot.nv, 1))
    Q, V, I = (np.empty((periods, robot.nv)) for _ in range(3))
    for k in range(periods):
        q, v = plant.step_motor(k * control_dt, q, v, (actuator.U * signs[k])[:, None])
        Q[k], V[k], I[k] = q[:, 0], v[:, 0], plant.current[:, 0]
    return plant, Q, V, I


def _relative_change(a, b):
    """Largest change between two runs, per channel, over the first run's range."""
    return max(float((np.abs(x - y).max(axis=0) / np.ptp(x, axis=0)).max()) for x, y in zip(a[1:], b[1:], strict=True))


@pytest.mark.slow
def test_default_step_resolves_the_motors_halving_it_moves_a_run_by_less_than_1e_5(jezernik):
    """RK4 on (q, v, i) with at least MOTOR_STEPS_PER_TAU steps per fastest L/R is converged:
    halving the step changes the state and current histories of a bang-bang run by < 1e-5
    of their range (2e-8 on 2026-12-23). The same motors made faster (the fastest L/R half
    the 0.5 ms control period) get substeps, and need them: halving those moves the run by
    < 1e-5 (6e-7), one step per period by more than 1 % (20 %)."""
    dt, per_tau = 5e-4, smcpin.plant.MOTOR_STEPS_PER_TAU
    table = smcpin.load_motor_table(jezernik.motors)
    base = _bang_bang(jezernik, table, None, control_dt=dt)
    fastest = min(m.time_constant for m in table)
    assert base[0].substeps == max(1, math.ceil(dt * per_tau / fastest))
    assert np.ptp(base[3], axis=0).min() > 20.0  # A: the run really exercises the motors
    assert _relative_change(base, _bang_bang(jezernik, table, base[0].dt / 2, control_dt=dt)) < 1e-5

    # the same motors with the fastest L/R half the control period: the step must shrink
    fast = [dataclasses.replace(m, inductance=m.inductance * 0.5 * dt / fastest) for m in table]
    base = _bang_bang(jezernik, fast, None, periods=400, control_dt=dt)
    assert base[0].substeps == math.ceil(dt * per_tau / min(m.time_constant for m in fast)) >= per_tau
    assert _relative_change(base, _bang_bang(jezernik, fast, base[0].dt / 2, periods=400, control_dt=dt)) < 1e-5
    assert _relative_change(base, _bang_bang(jezernik, fast, dt, periods=400, control_dt=dt)) > 1e-2


# -- the disturbance observers alone ------------------------------------------------------
OBSERVER_POLE = 500.0
LOAD, LOAD_START, RISE = 20.0, 0.01, 0.2  # N m, s, s (the ramp is still rising at the end)
OBSERVER_DT, OBSERVER_RUN = 1e-4, 0.1  # s
SERVO = smcpin.DCMotor(
    resistance=0.5, inductance=0.02, torque_constant=0.1, back_emf=0.1, voltage_limit=48.0, gear=20.0
)


@pytest.fixture(scope="module")
def observer_runs():
    """Each law holding a 1-joint horizontal arm (no damping, no gravity work) at rest
    under a step and a ramp load, with J the joint's exact inertia."""
    arm = smcpin.make_chain(1, masses=10.0, lengths=0.5, axes=VERTICAL)
    J = _inertia(arm)
    loads = {
        "step": smcpin.StepLoad(LOAD, start=LOAD_START),
        "ramp": smcpin.RampLoad(LOAD, start=LOAD_START, rise=RISE),
    }
    runs = {}
    for name in ("vsc-linear", "vsc-pi"):
        for kind, load in loads.items():
            law = make_controller(name, J=J, observer_pole=OBSERVER_POLE)
            result = smcpin.simulate(
                arm,
                law,
                smcpin.Constant(value=[0.3]),
                duration=OBSERVER_RUN,
                control_dt=OBSERVER_DT,
                actuator="dc-motor",
                motors=[SERVO],
                load=load,
            )
            runs[name, kind] = (law, result, J)
    return runs


def _steady(result):
    """Mean estimation error once the observers have settled (20 to 45 time constants 1/l
    after the load starts); the mean averages out the bang-bang current ripple."""
    late = result.time > LOAD_START + 20.0 / OBSERVER_POLE
    return float(np.mean(result.signals["h_error"][late, 0]))


def test_with_the_exact_inertia_the_true_disturbance_is_the_load(observer_runs):
    """One joint, no friction or gravity work: J qdd = tau - tau_L, so h = tau - J qdd = tau_L
    at every sample; the law holds the joint through the load."""
    for (name, kind), (law, result, J) in observer_runs.items():
        np.testing.assert_array_equal(law.J, [[J]])
        s = result.signals
        np.testing.assert_allclose(s["h_true"], s["load"], rtol=0, atol=1e-9 * LOAD, err_msg=f"{name} {kind}")
        np.testing.assert_allclose(s["h_error"], s["h_hat"] - s["h_true"], rtol=0, atol=1e-12)
        assert s["load"][-1, 0] > 0.4 * LOAD  # the load was really there
        assert np.abs(result.q[:, 0] - 0.3).max() < 2e-3, (name, kind)  # rad: held


def test_linear_observer_is_a_first_order_lag_of_a_step_load(observer_runs):
    """h_hat = l/(s+l) h: a step L0 at t0 gives L0 (1 - exp(-l (t - t0))). Sampled, the
    estimate may be up to one sample ahead of or behind that curve (the plant's integrator
    meets the step inside a sample), and it holds its input over a sample in which the
    bang-bang current ramps: half a sample's current ripple N K_m U dt / (2 L) on top."""
    _, result, _ = observer_runs["vsc-linear", "step"]
    l, dt, t = OBSERVER_POLE, OBSERVER_DT, result.time
    h_hat = result.signals["h_hat"][:, 0]
    tau = np.maximum(t - LOAD_START, 0.0)
    lag = np.where(t >= LOAD_START, LOAD * (1.0 - np.exp(-l * tau)), 0.0)
    one_sample = LOAD * (1.0 - math.exp(-l * dt)) * np.exp(-l * np.maximum(tau - dt, 0.0))
    ripple = SERVO.gear * SERVO.torque_constant * SERVO.voltage_limit * dt / (2.0 * SERVO.inductance)
    assert ripple < 0.02 * LOAD
    error = np.abs(h_hat - lag)
    assert np.all(error <= one_sample + ripple), float((error - one_sample - ripple).max())
    # time constant 1/l: 63 % of the step within a sample of t0 + 1/l (the estimate at sample
    # k has seen the torque up to sample k - 1: it crosses at most one sample late)
    k63 = int(np.argmax(h_hat > (1.0 - math.exp(-1.0)) * LOAD))
    assert abs(t[k63] - (LOAD_START + 1.0 / l)) <= dt * (1 + 1e-6)
    assert abs(_steady(result)) < 1e-3 * LOAD


def test_linear_observer_lags_a_ramp_load_by_slope_over_l(observer_runs):
    """A ramp of slope a through l/(s+l) lags by a/l at steady state (to within one sample of
    the ramp, a dt, for the sampled observer)."""
    _, result, _ = observer_runs["vsc-linear", "ramp"]
    slope = LOAD / RISE
    lag = -_steady(result)
    assert abs(lag - slope / OBSERVER_POLE) < slope * OBSERVER_DT, (lag, slope / OBSERVER_POLE)


def test_pi_estimator_has_no_steady_error_for_a_step_or_a_ramp_load(observer_runs):
    """h_hat/h = (l_P s + l_I)/(s^2 + l_P s + l_I): 1 - that = s^2/(...) has a double zero at
    s = 0, so both a step and a ramp are followed without steady-state error (the linear
    observer leaves slope/l on the ramp)."""
    slope = LOAD / RISE
    step = _steady(observer_runs["vsc-pi", "step"][1])
    ramp = _steady(observer_runs["vsc-pi", "ramp"][1])
    assert abs(step) < 1e-4 * LOAD
    assert abs(ramp) < 1e-2 * slope / OBSERVER_POLE
    linear = _steady(observer_runs["vsc-linear", "ramp"][1])
    assert abs(ramp) < 1e-2 * abs(linear)


# -- decentralization ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ["vsc-pi", "vsc-linear"])
def test_joint_one_law_reads_only_joint_one(jezernik, name):
    """Each joint's law reads only its own q_i, qd_i and current i_i (every gain diagonal):
    perturbing joint 2's measurements after reset leaves joint 1's command, sigma* and
    disturbance estimate bit for bit the same, sample after sample, while joint 2's change."""
    table = smcpin.load_motor_table(jezernik.motors)
    nominal = NominalModel(jezernik.model, q_start=jezernik.q_start, end_effector=jezernik.end_effector)
    nominal.motors = table
    dt, n = 5e-4, 200
    samples = jezernik.default_reference().evaluate(dt * np.arange(n))
    q0, v0 = samples.position[0][:, None], samples.velocity[0][:, None]
    laws = [make_controller(name), make_controller(name)]
    for law in laws:
        law.reset(nominal, dt, q0, v0, samples)
    np.testing.assert_array_equal(laws[0].J, laws[1].J)
    rng = np.random.default_rng(20261214)
    joint2_differs = 0
    for k in range(n):
        q = samples.position[k] + 0.01 * rng.standard_normal(2)
        v = samples.velocity[k] + 0.1 * rng.standard_normal(2)
        i = 10.0 * rng.standard_normal(2)
        joint2 = np.array([0.0, 1.0])  # the perturbation: joint 2's channel only
        perturbed = (q + 0.3 * rng.standard_normal() * joint2, v + 2.0 * rng.standard_normal() * joint2)
        di = 20.0 * rng.standard_normal() * joint2
        out = []
        for law, (qm, vm, im) in zip(laws, ((q, v, i), (*perturbed, i + di)), strict=True):
            law.current[:] = im[:, None]  # the simulator writes the measured current in place
            r, rd, rdd = samples.position[k], samples.velocity[k], samples.acceleration[k]
            u = law.compute(k * dt, qm[:, None], vm[:, None], r[:, None], rd[:, None], rdd[:, None])
            assert u.shape == law.signals["sigma"].shape == law.signals["h_hat"].shape == (2, 1)
            out.append((u[:, 0].copy(), law.signals["sigma"][:, 0].copy(), law.signals["h_hat"][:, 0].copy()))
        (ua, sa, ha), (ub, sb, hb) = out
        assert ua[0] == ub[0] and sa[0] == sb[0] and ha[0] == hb[0], k
        joint2_differs += sa[1] != sb[1]
    assert joint2_differs > 0.9 * n  # the perturbation really reaches joint 2's law


# -- errors -------------------------------------------------------------------------------
def _table(tmp_path, rows, name="motors.json"):
    path = tmp_path / name
    path.write_text(rows if isinstance(rows, str) else json.dumps(rows))
    return path


JOINT1 = {"resistance": 0.5, "inductance": 0.005, "torque_constant": 0.11, "back_emf": 0.11, "voltage_limit": 48.0}


def test_bad_actuator_input_is_named(tmp_path, jezernik):
    """Every bad actuator, motor table or load gives an SmcpinError subclass naming it."""
    with pytest.raises(smcpin.InputError, match=r"'vsc-pi' commands armature voltages.*actuator='dc-motor'"):
        smcpin.simulate(jezernik, "vsc-pi", actuator="torque", duration=0.01)
    with pytest.raises(smcpin.InputError, match=r"'ctm' commands joint torques, but the actuator is 'dc-motor'"):
        smcpin.simulate(jezernik, "ctm", actuator="dc-motor", duration=0.01)
    with pytest.raises(smcpin.UnknownNameError, match=r"unknown actuator 'stepper'; expected one of: torque, dc-motor"):
        smcpin.simulate(jezernik, "ctm", actuator="stepper", duration=0.01)
    with pytest.raises(smcpin.InputError, match="motor data given for the ideal torque actuator"):
        smcpin.simulate(jezernik, "ctm", motors=smcpin.load_motor_table(jezernik.motors), duration=0.01)

    missing = {k: v for k, v in JOINT1.items() if k != "inductance"}
    with pytest.raises(smcpin.InputError, match=r"entry 1 lacks \['inductance'\]; expected fields"):
        smcpin.load_motor_table(_table(tmp_path, [JOINT1, missing]))
    with pytest.raises(smcpin.InputError, match=r"entry 0 has unknown fields \['resistence'\]"):
        smcpin.load_motor_table(_table(tmp_path, {"motors": [{**JOINT1, "resistence": 1.0}]}))
    with pytest.raises(smcpin.InputError, match="is not valid JSON"):
        smcpin.load_motor_table(_table(tmp_path, '[{"resistance": 0.5,}]'))
    with pytest.raises(smcpin.InputError, match="motor table not found"):
        smcpin.load_motor_table(tmp_path / "absent.json")
    with pytest.raises(smcpin.InputError, match="expected a list of motors"):
        smcpin.load_motor_table(_table(tmp_path, {"motors": []}))
    one = _table(tmp_path, [JOINT1], "one.json")
    with pytest.raises(  # a file: named
        smcpin.ShapeError, match=r"motor table .*one\.json has 1 motor\(s\); the arm has 2 joints: one motor per joint"
    ):
        smcpin.simulate(jezernik, "vsc-pi", motors=one, duration=0.01)
    with pytest.raises(
        smcpin.ShapeError, match=r"motor table has shape \(1,\), expected \(2,\): 2 motors, one per joint"
    ):
        smcpin.simulate(jezernik, "vsc-pi", motors=smcpin.load_motor_table(one), duration=0.01)
    with pytest.raises(smcpin.ShapeError, match="motor table"):
        smcpin.Plant(jezernik.model, 5e-4, actuator=smcpin.DCMotors(smcpin.load_motor_table(one)))

    for value in (0.0, -0.5, math.nan):
        with pytest.raises(smcpin.InputError, match="motor resistance must be"):
            smcpin.DCMotor(**{**JOINT1, "resistance": value})
    with pytest.raises(smcpin.InputError, match="motor resistance must be positive"):
        smcpin.load_motor_table(_table(tmp_path, [{**JOINT1, "resistance": -1.0}]))
    with pytest.raises(smcpin.InputError, match="non-empty list of DCMotor"):
        smcpin.DCMotors([])

    with pytest.raises(smcpin.InputError, match=r"load torque must be a finite .*got nan"):
        smcpin.StepLoad(math.nan)
    with pytest.raises(smcpin.InputError, match=r"load torque must be a finite .*\[1\.0, inf\]"):
        smcpin.RampLoad([1.0, math.inf])
    with pytest.raises(smcpin.InputError, match="rise must be positive"):
        smcpin.RampLoad(1.0, rise=0.0)
    with pytest.raises(smcpin.InputError, match="load must be a function"):
        smcpin.simulate(jezernik, "vsc-pi", load=5.0, duration=0.01)
    with pytest.raises(smcpin.InputError, match=r"load torque at t = 0 is not finite: \[0\.0, nan\]"):
        smcpin.simulate(jezernik, "vsc-pi", load=lambda t, q, v: np.array([0.0, math.nan]), duration=0.01)
    with pytest.raises(smcpin.ShapeError, match="load torque has shape"):
        smcpin.simulate(jezernik, "vsc-pi", load=lambda t, q, v: np.zeros(3), duration=0.01)

    with pytest.raises(smcpin.GainError, match="J must be 'mean', None or"):
        make_controller("vsc-pi", J="median")
    with pytest.raises(smcpin.GainError, match="observer_pole must be positive"):
        make_controller("vsc-linear", observer_pole=0.0)
    arm = smcpin.make_chain(1, axes=VERTICAL)
    with pytest.raises(smcpin.InputError, match="needs the motors' torque constants and voltage"):
        make_controller("vsc-pi").reset(NominalModel(arm.model), 1e-3, np.zeros((1, 1)), np.zeros((1, 1)), _samples(1))
    for error in (smcpin.InputError, smcpin.ShapeError, smcpin.GainError, smcpin.UnknownNameError):
        assert issubclass(error, smcpin.SmcpinError)


def _samples(n):
    return smcpin.Constant(value=np.zeros(n)).evaluate(np.zeros(1))


# -- sizing -------------------------------------------------------------------------------
def test_size_motors_meets_the_urdf_limits_with_the_margins():
    """size_motors: K_e = K_m = U/(N speed_margin w_max), R = N K_m U/(stall_margin tau_max),
    L = R T_e; so the stall torque N K_m U/R is stall_margin tau_max and the no-load speed
    U/(K_e N) is speed_margin w_max, joint by joint; joints without limits take 100 N m and
    3 rad/s."""
    ur5 = smcpin.load_robot("ur5")
    effort, speed = np.array(ur5.model.effortLimit), np.array(ur5.model.velocityLimit)
    assert np.all(effort > 0) and np.all(speed > 0) and len(set(effort)) > 1 and len(set(speed)) > 1
    defaults = {k: p.default for k, p in inspect.signature(smcpin.size_motors).parameters.items() if k != "model"}
    custom = {"voltage": 24.0, "time_constant": 1e-3, "gear": 50.0, "stall_margin": 3.0, "speed_margin": 1.2}
    for given in ({}, custom):
        p = {**defaults, **given}
        motors = smcpin.size_motors(ur5.model, **given)
        assert len(motors) == ur5.nv
        for j, m in enumerate(motors):
            assert m.stall_torque == pytest.approx(p["stall_margin"] * effort[j], rel=1e-12)
            assert m.no_load_speed == pytest.approx(p["speed_margin"] * speed[j], rel=1e-12)
            assert m.time_constant == pytest.approx(p["time_constant"], rel=1e-12)
            assert m.voltage_limit == p["voltage"] and m.gear == p["gear"]
            assert m.torque_constant == m.back_emf
    unlimited = pin.Model(ur5.model)
    unlimited.effortLimit = np.where(np.arange(ur5.nv) == 0, 0.0, effort)
    unlimited.velocityLimit = np.where(np.arange(ur5.nv) == 1, math.inf, speed)
    motors = smcpin.size_motors(unlimited, **custom)
    assert motors[0].stall_torque == pytest.approx(3.0 * 100.0, rel=1e-12)
    assert motors[1].no_load_speed == pytest.approx(1.2 * 3.0, rel=1e-12)
    assert motors[1].stall_torque == pytest.approx(3.0 * effort[1], rel=1e-12)
    assert motors[0].no_load_speed == pytest.approx(1.2 * speed[0], rel=1e-12)
    assert "100 N m in place of the URDF's 0" in motors[0].source  # says what it substituted
    assert "3 rad/s in place of the URDF's inf" in motors[1].source and "in place" not in motors[2].source


def test_motors_whose_time_constant_needs_too_many_steps_are_refused_before_the_run(jezernik):
    """The default step resolves the fastest L/R with 8 steps: a motor table whose inductance
    makes L/R tiny asks for more integration steps than SMCPIN_MAX_SIM_STEPS, refused in one
    line naming that time constant (it ran for hours)."""
    table = smcpin.load_motor_table(jezernik.motors)
    for inductance in (1e-7, 1e-300):  # 2.4e4 steps a period, 2.4e8 in the run; 5e298 in one period
        tiny = [dataclasses.replace(m, inductance=inductance) for m in table]
        refused = r"the motors' fastest L/R of [0-9.e+-]+ s.*\): .* SMCPIN_MAX_SIM_STEPS"
        with pytest.raises(smcpin.InputError, match=refused):
            smcpin.simulate(jezernik, "vsc-pi", motors=tiny, duration=5.0)
    with pytest.raises(smcpin.InputError, match="motor inductance must be a number whose inverse is finite"):
        dataclasses.replace(table[0], inductance=1e-310)  # 1/L is infinite


def test_a_limit_given_beyond_the_floats_is_one_line(monkeypatch):
    from smcpin.limits import check, limit

    monkeypatch.setenv("SMCPIN_MAX_SIM_STEPS", "1e999")
    with pytest.raises(smcpin.InputError, match=r"SMCPIN_MAX_SIM_STEPS='1e999': expected a positive integer"):
        limit("sim_steps")
    monkeypatch.delenv("SMCPIN_MAX_SIM_STEPS")
    with pytest.raises(smcpin.InputError, match="steps: more than 1e308 is above the limit"):
        check("sim_steps", 10**400, "steps")  # an integer no float holds
