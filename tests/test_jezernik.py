"""Jezernik, Curk & Harnik (1994): the SCARA with DC motors, the reproduction's relations on
the real runs, and the decentralized laws on a 6-DOF arm."""

from __future__ import annotations

import json

import numpy as np
import pytest

import smcpin
import smcpin.loads
from smcpin.cli import main
from smcpin.experiments import jezernik1994 as experiment


@pytest.fixture(scope="module")
def rep():
    return experiment.run()


def test_scara_inertia_matches_its_closed_form_and_triples_along_the_motion():
    """With the rotors' reflected inertia (armature 0.08, 0.04 kg m^2), the URDF's links give
    d11 = 6.60 + 0.08 + 4.49 cos q2, d12 = 1.93 + 2.25 cos q2, d22 = 1.93 + 0.04 (its
    comment); along the reference (q2 from 2.5 to 1.0 rad) d11 triples."""
    robot = smcpin.load_robot("jezernik1994")
    motors = smcpin.DCMotors(smcpin.load_motor_table(robot.motors))
    nominal = smcpin.NominalModel(motors.with_rotors(robot.model))
    for q2 in np.linspace(-2.5, 2.5, 11):
        M = nominal.mass_matrix([[0.3], [q2]])
        assert M.shape == (1, 2, 2)
        M = M[0]
        c = np.cos(q2)
        np.testing.assert_allclose(
            M, [[6.68 + 4.49 * c, 1.93 + 2.25 * c], [1.93 + 2.25 * c, 1.97]], atol=0.01, err_msg=f"q2 = {q2}"
        )
    d11 = [nominal.mass_matrix([[0.0], [q2]])[0, 0, 0] for q2 in np.linspace(1.0, 2.5, 31)]
    assert 2.8 < max(d11) / min(d11) < 3.2
    assert np.allclose(
        smcpin.NominalModel(robot.model).mass_matrix([[0.0], [1.0]])[0],
        nominal.mass_matrix([[0.0], [1.0]])[0] - np.diag([0.08, 0.04]),
    )


@pytest.mark.slow
def test_reproduction_shows_what_the_papers_figures_show(rep):
    failing = [(what, detail) for what, ok, detail in experiment.checks(rep) if not ok]
    assert not failing
    assert set(rep.runs) == {"vsc-pi", "vsc-linear"}


def test_load_and_disturbance_logs_obey_their_definitions(rep):
    """The logged load is the ramp 0 -> (40, 15) N m; once the arm holds still, the true
    disturbance of eq. (5), h = tau - J qdd, averages to the load plus the joints' viscous
    friction (the arm is horizontal: no gravity), and each estimate to h."""
    for name, run in rep.runs.items():
        t = run.time
        ramp = np.clip((t - experiment.LOAD_START) / experiment.LOAD_RISE, 0.0, 1.0)[:, None] * np.array(
            experiment.LOAD
        )
        np.testing.assert_allclose(run.signals["load"], ramp, atol=1e-12)
        hold = t > 1.6
        damping = np.array(smcpin.load_robot("jezernik1994").model.damping)
        expected = np.array(experiment.LOAD) + damping * run.v[hold].mean(axis=0)
        np.testing.assert_allclose(run.signals["h_true"][hold].mean(axis=0), expected, atol=0.5, err_msg=name)
        np.testing.assert_allclose(run.signals["h_hat"][hold].mean(axis=0), expected, atol=0.5, err_msg=name)


def test_motor_torque_and_current_obey_the_motor_equations(rep):
    """tau = N K_m i at every sample, and the inductance bounds the current's change over a
    sample: |di| <= (U + R |i| + K_e N |qd|) dt / L (eq. 7), so the current is continuous
    although the voltage switches between +-U."""
    motors = smcpin.DCMotors(smcpin.load_motor_table(smcpin.load_robot("jezernik1994").motors))
    for name, run in rep.runs.items():
        i = run.signals["current"]
        np.testing.assert_allclose(run.torque, motors.torque_gain * i, rtol=1e-12, err_msg=name)
        dt = run.settings["control_dt"]
        bound = (motors.U + motors.R * np.abs(i[:-1]) + motors.emf_gain * np.abs(run.v[:-1])) * dt / motors.L
        assert np.all(np.abs(np.diff(i, axis=0)) <= 1.05 * bound + 1e-9), name
        u = run.command
        assert set(np.unique(np.abs(u))) <= set(motors.U) | {0.0}  # bang-bang (14)
        switches = (np.diff(np.sign(u), axis=0) != 0).sum(axis=0)
        assert switches.min() > 0.2 * len(u)  # it switches most samples


@pytest.mark.slow
def test_reproduce_jezernik1994_command_line(tmp_path, capsys):
    out, report = tmp_path / "out", tmp_path / "runs.json"
    assert main(["reproduce", "jezernik1994", "--out", str(out), "--json", str(report)]) == 0
    text = capsys.readouterr().out
    assert "FAILS" not in text and text.count("[ok]") == 10
    figures = sorted(p.name for p in out.glob("fig*.png"))
    assert [f.split("_")[0] for f in figures] == [f"fig{n}" for n in range(2, 9)]
    runs = json.loads(report.read_text())["runs"]
    assert [r["id"] for r in runs] == ["vsc-pi", "vsc-linear"]
    for r in runs:
        m = r["metrics"]
        for key in ("h_error_rms", "h_error_tail_max", "torque_tv", "control_tv", "sigma_max", "h_hat_rms"):
            assert len(m[key]) == 2 and all(np.isfinite(m[key])), key
        assert r["settings"]["actuator"]["kind"] == "dc-motor" and r["settings"]["control_dt"] == 5e-4


def test_ur5_with_sized_dc_motors_tracks_from_the_command_line(tmp_path, capsys):
    """Any URDF arm: motors sized from the UR5's limits, vsc-pi at its 0.5 ms period, the
    default quintic of +-0.3 rad per joint under gravity."""
    report = tmp_path / "ur5.json"
    argv = ["simulate", "--robot", "ur5", "--actuator", "dc-motor", "--controller", "vsc-pi", "--json", str(report)]
    assert main(argv) == 0
    run = json.loads(report.read_text())["runs"][0]
    assert run["settings"]["control_dt"] == 5e-4 and len(run["settings"]["actuator"]["motors"]) == 6
    assert max(run["metrics"]["error_max"]) < 0.02  # [rad], on a 0.3 rad motion
    assert max(run["metrics"]["error_rms"]) < 0.01


def _reset_one_joint(name, dt=5e-4, **params):
    """A law on a 1-joint arm, reset with an exact J = 1 kg m^2 and a 1 N m/A motor."""
    from smcpin.controllers import make_controller

    arm = smcpin.make_chain(1, masses=1.0, axes=[[0.0, 0.0, 1.0]])
    law = make_controller(name, J=1.0, torque_constant=1.0, voltage=10.0, **params)
    samples = smcpin.Constant(value=[0.0]).evaluate(np.arange(4) * dt)
    law.reset(smcpin.NominalModel(arm.model), dt, np.zeros((1, 1)), np.zeros((1, 1)), samples)
    return law


def test_linear_observer_is_exact_for_a_held_torque_and_a_speed_linear_over_the_period():
    """h_hat[k+1] = d h_hat[k] + (1 - d)(tau - J dv/dt): with tau = 5 N m held and qdd = 10
    rad/s^2 (so h = tau - J qdd = -5 N m) the estimate converges to -5 exactly, as the
    sampled first-order lag 1 - d^k, with no bias from the speed's change over the period."""
    dt, l = 5e-4, 500.0
    law = _reset_one_joint("vsc-linear", dt)
    d = np.exp(-l * dt)
    for k in range(60):
        h_hat = law.estimate(np.array([[5.0]]), np.array([[10.0 * k * dt]]))
        assert h_hat.shape == (1, 1)
        np.testing.assert_allclose(h_hat, [[-5.0 * (1.0 - d**k)]], rtol=0, atol=1e-12)


def test_sampled_pi_estimator_refuses_an_unstable_pole():
    """With l_P = 2 l, l_I = l^2 the sampled error dynamics have trace 2 - 2a - a^2 and
    determinant 1 - 2a (a = l dt): stable while a < 2 sqrt(2) - 2 = 0.828 (Jury)."""
    from smcpin.controllers.jezernik import sampled_pi_radius

    for a, stable in ((0.25, True), (0.82, True), (0.835, False), (1.0, False)):
        radius = sampled_pi_radius(np.array([2 * 500.0]), np.array([500.0**2]), a / 500.0)
        assert (radius < 1.0) == stable, (a, radius)
        eig = np.roots([1.0, -(2 - 2 * a - a * a), 1 - 2 * a])  # the closed form
        np.testing.assert_allclose(radius, np.abs(eig).max(), rtol=1e-9)
    _reset_one_joint("vsc-pi", 1.6e-3, observer_pole=500.0)  # a = 0.8: accepted
    with pytest.raises(smcpin.GainError, match="unstable"):
        _reset_one_joint("vsc-pi", 2e-3, observer_pole=500.0)  # a = 1
    _reset_one_joint("vsc-linear", 2e-3, observer_pole=500.0)  # the exactly sampled linear observer has no limit


@pytest.mark.parametrize("dt", [2.5e-4, 5e-4, 1e-3, 2e-3])
def test_designed_poles_follow_the_period_and_keep_the_sampled_estimator_stable(dt):
    """The rule: l = 0.25 / dt (the paper's 500 at 0.5 ms), a double sliding pole l / 10
    (Kv = 2 p, Kp = p^2); the sampled PI estimator is then stable at every period (a = l dt
    = 0.25 < 0.83), and given gains are kept."""
    from smcpin.controllers.jezernik import PAPER_GAINS, sampled_pi_radius

    law = _reset_one_joint("vsc-pi", dt)
    l, p = 0.25 / dt, 0.025 / dt
    assert law._l == pytest.approx(l) and law.design["observer_pole"] == pytest.approx(l)
    np.testing.assert_allclose(law._Kv, [[2 * p]])
    np.testing.assert_allclose(law._Kp, [[p * p]])
    assert sampled_pi_radius(np.array([2 * l]), np.array([l * l]), dt) < 1.0
    paper = _reset_one_joint("vsc-pi", dt, **PAPER_GAINS) if dt <= 1.6e-3 else None
    if paper is not None:
        assert paper.design == {} and paper._l == 500.0 and paper._Kp[0, 0] == 625.0


@pytest.mark.slow
def test_designed_poles_track_where_the_papers_do_not():
    """Under the matrix's standard scenario (a payload of 20 % of the arm's mass, 10 % mass
    errors, friction draws), the voltage laws with the designed poles track within 1e-2 rad
    on arms where the paper's poles (tuned for its SCARA) do not."""
    from smcpin import matrix
    from smcpin.controllers.jezernik import PAPER_GAINS

    sc = matrix.scenario("standard")
    for robot in ("ur10", "chain-5"):
        designed = matrix.run_cell(robot, "vsc-linear", sc)
        paper = matrix.run_cell(robot, "vsc-linear", sc, PAPER_GAINS)
        assert designed["pass"] and designed["error_max"] < 1e-2, (robot, designed)
        assert not paper["pass"] and paper["error_max"] > designed["error_max"], (robot, paper)


def test_bad_loads_and_motor_arguments_are_named():
    with pytest.raises(smcpin.InputError, match="load torque function failed at t = 0: ZeroDivisionError"):
        smcpin.simulate("jezernik1994", "vsc-pi", load=lambda t, q, v: 1 / 0, duration=0.01)
    with pytest.raises(smcpin.InputError, match="motors must be a list of DCMotor"):
        smcpin.simulate("jezernik1994", "vsc-pi", motors=123, duration=0.01)
    run = smcpin.simulate("jezernik1994", "vsc-pi", load=lambda t, q, v: [1.0, 2.0], duration=0.01)
    np.testing.assert_array_equal(run.signals["load"][-1], [1.0, 2.0])  # any callable, lists too
    with pytest.raises(smcpin.InputError, match="given twice"):
        smcpin.loads.parse_load("step value=1 value=2")
    with pytest.raises(smcpin.InputError, match="one time"):
        smcpin.loads.parse_load("ramp value=1 start=1,2")
