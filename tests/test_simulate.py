"""Closed-loop facts: computed torque's designed error dynamics, convergence, delay, hold,
saturation, noise, disturbances, divergence, files."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import smcpin
from smcpin.controllers import make_controller
from smcpin.plant import PlantOptions

LEE_CASES = {
    "case1": smcpin.Uncertainty(),
    "case2": smcpin.Uncertainty(payloads=(smcpin.Payload(0.5, "tip"),), model_error=smcpin.ModelError(0.1, 0.1)),
    "case3": smcpin.Uncertainty(payloads=(smcpin.Payload(1.0, "tip"),), model_error=smcpin.ModelError(0.1, 0.1)),
}


def _designed_error(e0, ed0, t, Kp=400.0, Kv=40.0):
    """Solution of edd + Kv ed + Kp e = 0 (double root when Kv^2 = 4 Kp)."""
    w = math.sqrt(Kp)
    assert Kv == pytest.approx(2 * w)
    return (e0 + (ed0 + w * e0) * t[:, None]) * np.exp(-w * t[:, None])


@pytest.mark.filterwarnings("ignore::smcpin.errors.ReferenceWarning")  # half the motion is enough
def test_computed_torque_on_exact_model_gives_the_designed_error_dynamics(lee):
    ref = smcpin.Cycloidal(start=[0.0, 0.0], end=[1.0, -1.0], duration=1.0)
    r0 = ref.evaluate(0.0)
    e0 = np.array([0.05, -0.03])
    deviations = []
    for dt in (1e-3, 5e-4):
        res = smcpin.simulate(lee, "ctm", ref, duration=0.5, control_dt=dt, q0=r0.position[0] - e0, v0=r0.velocity[0])
        deviations.append(np.abs(res.error - _designed_error(e0, np.zeros(2), res.time)).max())
    # the zero-order hold of the command is the only departure from the continuous design:
    # it is first order in the control period
    assert deviations[0] < 5e-3 * np.abs(e0).max()
    assert 1.8 < deviations[0] / deviations[1] < 2.2


@pytest.mark.parametrize("n", range(2, 9))
def test_n_link_chains_load_simulate_and_track(n):
    for name in (f"chain-{n}", f"chain-{n}-spatial"):
        robot = smcpin.load_robot(name)
        assert robot.nv == n
        unc = smcpin.Uncertainty(payloads=(smcpin.Payload(0.3, "tip"),), model_error=smcpin.ModelError(0.05, 0.05))
        exact = smcpin.simulate(robot, "ctm", duration=1.0)
        uncertain = smcpin.simulate(robot, "ctm", duration=1.0, uncertainty=unc)
        assert np.ptp(exact.reference, axis=0).max() == pytest.approx(0.3)  # +-0.3 rad quintic per joint
        # exact model: only the zero-order hold separates it from the designed dynamics
        assert max(exact.metrics()["error_max"]) < 1e-3
        # 5 % errors and an unknown payload: bounded, but an order of magnitude worse
        assert 10 * max(exact.metrics()["error_max"]) < max(uncertain.metrics()["error_max"]) < 0.5


@pytest.mark.parametrize("case", ["case1", "case2", "case3"])
def test_lee_ctm_metrics_converged_at_the_default_step(lee, case):
    kw = dict(duration=2.0, delay=2e-3, uncertainty=LEE_CASES[case])
    base = smcpin.simulate(lee, "ctm", **kw).metrics()
    half = smcpin.simulate(lee, "ctm", plant=PlantOptions(sim_dt=5e-4), **kw).metrics()
    for key in ("error_max", "error_rms", "control_max", "control_rms", "control_tv"):
        np.testing.assert_allclose(half[key], base[key], rtol=1e-2, err_msg=key)


def test_euler_is_available_but_less_accurate(lee):
    kw = dict(duration=2.0, delay=2e-3)
    rk4 = smcpin.simulate(lee, "ctm", **kw).metrics()["error_max"]
    euler = smcpin.simulate(lee, "ctm", plant=PlantOptions(integrator="euler"), **kw).metrics()["error_max"]
    fine = smcpin.simulate(lee, "ctm", plant=PlantOptions(integrator="euler", sim_dt=1e-4), **kw).metrics()["error_max"]
    # Euler converges (to RK4's answer) at first order
    assert np.all(np.abs(np.subtract(fine, rk4)) < np.abs(np.subtract(euler, rk4)) / 5)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["z1", "xarm7"])
def test_stiff_joint_friction_runs_converged_at_the_default_step(name):
    """z1 and xarm7 carry URDF damping and Coulomb friction with time constants of 1e-4 to
    1e-7 s on light joints. The default plant takes the friction implicitly there: a run
    under a payload and mass error is stable at the 1 ms control period (integrated in
    steps of 0.1 ms), and halving the integration step moves error_max by < 1 % (the
    samples, 1 ms apart, are the same instants); rollouts stepped together equal runs
    alone."""
    robot = smcpin.load_robot(name)
    uncs = [smcpin.Uncertainty(payloads=(smcpin.Payload(m),), model_error=smcpin.ModelError(0.1)) for m in (0.2, 0.5)]
    kw = dict(duration=0.5, settle=0.2)
    many = smcpin.simulate_many(robot, "ctm", uncertainties=uncs, **kw)
    assert many[0].settings["integrator"] == "rosenbrock" and many[0].settings["sim_dt"] == pytest.approx(1e-4)
    for u, r in zip(uncs, many, strict=True):
        half = smcpin.simulate(robot, "ctm", uncertainty=u, plant=PlantOptions(sim_dt=5e-5), **kw)
        e1, e2 = max(r.metrics()["error_max"]), max(half.metrics()["error_max"])
        assert abs(e1 - e2) < 0.01 * e2
        alone = smcpin.simulate(robot, "ctm", uncertainty=u, **kw)
        np.testing.assert_allclose(r.q, alone.q, rtol=1e-12, atol=1e-14)


def test_payload_degrades_computed_torque(lee):
    errs = [
        max(smcpin.simulate(lee, "ctm", duration=2.0, delay=2e-3, uncertainty=u).metrics()["error_max"])
        for u in LEE_CASES.values()
    ]
    assert errs[0] < math.radians(0.05)  # about 0.01 deg: the 2 ms delay only
    assert errs[1] > 50 * errs[0] and errs[2] > errs[1]  # several degrees with payload


def test_input_delay_shifts_the_applied_torque(lee):
    res = smcpin.simulate(lee, "ctm", duration=0.2, delay=3e-3, plant=PlantOptions(saturate=False))
    np.testing.assert_array_equal(res.torque[3:], res.command[:-3])
    np.testing.assert_array_equal(res.torque[:3], np.repeat(res.command[:1], 3, axis=0))


def test_torque_saturates_at_the_effort_limit(lee):
    ctm = make_controller("ctm", Kp=4e4, Kv=400.0)
    ref = smcpin.Constant(value=[1.0, 0.0])
    res = smcpin.simulate(lee, ctm, ref, duration=0.3, q0=[0.0, 0.0], v0=[0.0, 0.0])
    assert np.abs(res.command).max() > 100.0
    assert np.abs(res.torque).max() == pytest.approx(100.0)  # lee1991.urdf effort="100"
    free = smcpin.simulate(
        lee, ctm, ref, duration=0.3, q0=[0.0, 0.0], v0=[0.0, 0.0], plant=PlantOptions(saturate=False)
    )
    np.testing.assert_array_equal(free.torque, free.command)


def test_measurement_noise_is_seeded(lee):
    runs = [
        smcpin.simulate(lee, "ctm", duration=0.2, plant=PlantOptions(noise_q=1e-4, noise_v=1e-3, seed=s))
        for s in (1, 1, 2)
    ]
    np.testing.assert_array_equal(runs[0].command, runs[1].command)
    assert not np.array_equal(runs[0].command, runs[2].command)


def test_constant_disturbance_gives_the_predicted_steady_state_error():
    """CTM, exact model, constant torque d on a hanging link: edd + Kv ed + Kp e = -d / M."""
    robot = smcpin.make_chain(1, masses=1.0, lengths=0.4)
    q_hang = np.array([-np.pi / 2])
    d = 0.2
    res = smcpin.simulate(
        robot,
        "ctm",
        smcpin.Constant(value=q_hang),
        duration=1.0,
        q0=q_hang,
        v0=[0.0],
        disturbance=lambda t, q, v: np.array([d]),
    )
    M = smcpin.NominalModel(robot.model).mass_matrix(res.q[-1][:, None])[0, 0, 0]
    assert res.error[-1, 0] == pytest.approx(-d / (M * 400.0), rel=1e-3)


def test_mimic_arm_simulates_under_the_papers_load(ferrara):
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(50.0, "tip"),))
    res = smcpin.simulate(ferrara, "ctm", duration=1.0, uncertainty=unc)
    assert res.status == "completed" and np.all(np.isfinite(res.q))
    assert res.q.shape == (1001, 2)


def test_panda_tracks_with_payload_and_model_error(panda):
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(2.0, "panda_hand"),), model_error=smcpin.ModelError(0.1, 0.1))
    res = smcpin.simulate(panda, "ctm", duration=1.0, uncertainty=unc)
    exact = smcpin.simulate(panda, "ctm", duration=1.0)
    assert res.q.shape == (1001, 7)
    assert max(exact.metrics()["error_max"]) < 1e-3
    assert 10 * max(exact.metrics()["error_max"]) < max(res.metrics()["error_max"]) < 0.2


def test_divergence_stops_with_time_joint_and_partial_result(lee):
    # a gain far beyond what a 1 ms sampled loop can hold: the discrete loop is unstable
    wild = make_controller("ctm", Kp=1e7, Kv=1e4)
    with pytest.raises(smcpin.SimulationDiverged) as info:
        smcpin.simulate(lee, wild, duration=2.0, plant=PlantOptions(saturate=False))
    err = info.value
    assert 0.0 < err.time < 2.0
    assert err.joint in ("joint1", "joint2")
    assert err.quantity in ("q", "v", "command")
    assert f"t = {err.time:.6g} s" in str(err)
    partial = err.result
    assert partial.status == "diverged"
    assert len(partial.time) == round(err.time / 1e-3)
    assert np.all(np.isfinite(partial.q)) and np.all(np.abs(partial.v) <= 1e3)


def test_save_and_load_round_trip(lee, tmp_path):
    res = smcpin.simulate(lee, "ctm", duration=0.3, uncertainty=LEE_CASES["case2"], delay=2e-3)
    path = res.save(tmp_path / "run.npz")
    back = smcpin.load_result(path)
    for name in ("time", "q", "v", "reference", "output", "command", "torque"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.settings == res.settings
    assert back.settings["uncertainty"]["payloads"][0]["mass"] == 0.5
    assert back.settings["controller"]["params"] == {"Kp": 400.0, "Kv": 40.0}
    assert back.metrics() == res.metrics()
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]  # no temporary file left


def test_failed_write_leaves_nothing_half_written(tmp_path):
    from smcpin._io import atomic_write

    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_write(target) as fh:
        fh.write(b"partial")
        raise RuntimeError("disk full")
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["out.bin"]


def test_loop_timing_is_recorded(lee):
    res = smcpin.simulate(lee, "ctm", duration=0.1)
    assert res.timing["steps"] == 101 and res.timing["loop_s"] > 0


def test_result_arrays_have_the_documented_shapes(lee):
    res = smcpin.simulate(lee, "ctm", duration=0.1, progress=True)
    n = 101
    shapes = {
        "time": (n,),
        "q": (n, 2),
        "v": (n, 2),
        "reference": (n, 2),
        "reference_velocity": (n, 2),
        "reference_acceleration": (n, 2),
        "output": (n, 2),
        "command": (n, 2),
        "torque": (n, 2),
    }
    for name, shape in shapes.items():
        value = getattr(res, name)
        assert isinstance(value, np.ndarray) and value.shape == shape and value.dtype == float, name
    np.testing.assert_allclose(res.time, np.arange(n) * 1e-3)
    np.testing.assert_array_equal(res.output, res.q)


@pytest.mark.slow
def test_continuous_joints_are_tracked_in_joint_coordinates():
    robot = smcpin.load_robot("kinova")  # continuous joints: nq = 9, nv = 6
    assert (robot.nq, robot.nv) == (9, 6)
    start = robot.q_start.copy()
    ref = smcpin.Quintic(
        start=smcpin.NominalModel(robot.model).joint_coordinates(start[:, None])[:, 0],
        end=[1.5707, 2.618, -1.5707, 3.6, 2.618, 0.0],
        duration=1.0,
    )  # joint 4 crosses pi
    res = smcpin.simulate(robot, "ctm", ref, duration=1.5)
    assert res.q.shape == (1501, 9) and res.output.shape == (1501, 6)
    assert res.output[-1, 3] == pytest.approx(3.6, abs=1e-3)  # unwrapped, not 3.6 - 2 pi
    assert max(res.metrics()["error_max"]) < 1e-3


@pytest.mark.slow
def test_continuous_joint_metrics_are_wrapped_when_the_reference_starts_beyond_pi():
    robot = smcpin.load_robot("kinova")
    start = smcpin.NominalModel(robot.model).joint_coordinates(robot.q_start[:, None])[:, 0]
    start[0] = 3.5  # joint 1 is continuous: its coordinate is read in (-pi, pi]
    end = start.copy()
    end[0] = 3.7
    res = smcpin.simulate(robot, "ctm", smcpin.Quintic(start=start, end=end, duration=1.0), duration=1.0)
    assert res.settings["output"]["continuous"][0] is True
    assert max(res.metrics()["error_max"]) < 1e-3


def test_ferrara_arm_tracks_under_ctm_without_saturating(ferrara):
    res = smcpin.simulate(ferrara, "ctm", duration=1.0)
    assert max(res.metrics()["error_max"]) < 1e-3
    np.testing.assert_array_equal(res.torque, res.command)  # the limits are far away


def test_a_disturbance_that_keeps_its_arguments_sees_them_unchanged(lee):
    """The plant evaluates its RK4 stages in a table it reuses; a disturbance gets copies, so
    what it kept (or wrote into) is its own."""
    kept: list[tuple[np.ndarray, np.ndarray]] = []

    def disturbance(t, q, v):
        kept.append((q, q.copy()))
        q += 1.0  # writing into its argument changes nothing for the plant
        return np.zeros(2)

    pushed = smcpin.simulate(lee, "ctm", duration=0.02, control_dt=1e-3, disturbance=disturbance)
    quiet = smcpin.simulate(lee, "ctm", duration=0.02, control_dt=1e-3)
    assert len(kept) >= 4 * 20
    assert all(np.array_equal(q, before + 1.0) for q, before in kept)
    np.testing.assert_array_equal(pushed.q, quiet.q)


def test_a_start_on_continuous_joints_takes_angles_or_unit_pairs():
    """Where continuous joints make nq != nv, q0 is the configuration (cos, sin per such
    joint) or the nv joint angles, the same start either way; a pair off the unit circle
    ((0, 0), a natural "zero pose" typed as nq zeros) or any other size is one line naming
    what is expected."""
    from smcpin.robots import configuration

    kinova = smcpin.load_robot("kinova")
    assert kinova.nq > kinova.nv
    angles = np.linspace(-0.3, 0.3, kinova.nv)
    by_angles = smcpin.simulate(kinova, "ctm", duration=0.01, q0=angles)
    by_pairs = smcpin.simulate(kinova, "ctm", duration=0.01, q0=configuration(kinova.model, angles))
    assert np.array_equal(by_angles.q, by_pairs.q) and np.allclose(by_angles.q[0], configuration(kinova.model, angles))
    with pytest.raises(smcpin.InputError, match=r"continuous joint .* takes \(cos, sin\).*norm 0"):
        smcpin.simulate(kinova, "ctm", duration=0.01, q0=np.zeros(kinova.nq))
    with pytest.raises(smcpin.InputError, match=rf"expected \({kinova.nq},\), with \(cos, sin\).* or \({kinova.nv},\)"):
        smcpin.simulate(kinova, "ctm", duration=0.01, q0=np.zeros(3))
