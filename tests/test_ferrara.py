"""Ferrara & Magnani (2007): the sub-optimal second order algorithm alone, and the laws'
qualitative behaviour on the paper's arm under its 50 kg load."""

from __future__ import annotations

import numpy as np
import pytest

import smcpin
from controllers import make_controller
from controllers.ferrara import SubOptimal
from smcpin.outputs import LinearJointOutput


def test_sub_optimal_algorithm_steers_a_double_integrator_to_zero():
    """y1' = y2, y2' = F + eta, |F| <= F_bar, V_M > max(F_bar/alpha*, 4 F_bar/(3 - alpha*))."""
    F_bar, alpha_star = 1.0, 0.5
    V_M = 1.1 * max(F_bar / alpha_star, 4 * F_bar / (3 - alpha_star))
    law = SubOptimal(1, V_M, alpha_star)
    dt, y1, y2 = 1e-4, np.array([1.0]), np.array([0.0])
    law.nu = np.zeros(1)
    history = []
    for k in range(int(8.0 / dt)):
        t = k * dt
        nu_before = law.nu.copy()
        law.step(y1, dt)
        eta = (law.nu - nu_before) / dt  # the discontinuous control: y2' = F + eta
        F = F_bar * 0.9 * np.sin(3 * t)
        y2 = y2 + dt * (F + eta)
        y1 = y1 + dt * y2
        history.append((t, abs(y1[0]), abs(y2[0])))
    h = np.array(history)
    # converges: from y1 = 1 to the discretisation's residual, and stays there
    late = h[h[:, 0] > 6.0]
    assert late[:, 1].max() < 1e-3 and late[:, 2].max() < 5e-2
    # and it does so in finite time: the envelope contracts geometrically (each extremum
    # at most half the previous, as the algorithm's y1M / 2 rule enforces)
    assert h[h[:, 0] > 3.0][:, 1].max() < 0.05


def _ferrara_run(name, **params):
    robot = smcpin.load_robot("ferrara2007")
    out = LinearJointOutput([[1, 0], [1, 1]], names=["theta1", "theta1+theta2"])
    ref = smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0)
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(50.0, "tip"),))
    ctrl = make_controller(name, output=out, B0_configuration=[0.0, np.pi / 2], **params)
    return smcpin.simulate(robot, ctrl, ref, duration=10.0, q0=[np.pi / 4, -np.pi / 2], v0=[0.0, 0.0], uncertainty=unc)


@pytest.fixture(scope="module")
def ferrara_runs():
    return {name: _ferrara_run(name) for name in ("inverse-dynamics", "fosmc", "fosmc-smooth", "sosmc")}


def test_inverse_dynamics_does_not_converge_under_the_load(ferrara_runs):
    tail = ferrara_runs["inverse-dynamics"].metrics()["error_tail_max"]
    assert min(tail) > 0.03  # rad: a steady error remains (the paper's Fig. 2)


def test_sliding_modes_track_and_second_order_is_continuous(ferrara_runs):
    m = {k: r.metrics() for k, r in ferrara_runs.items()}
    for name in ("fosmc", "fosmc-smooth", "sosmc"):
        assert max(m[name]["error_tail_max"]) < 0.01, name
    # the first order law chatters; the second order one's nu2 is continuous (its total
    # variation far below)
    assert max(m["sosmc"]["nu2_tv"]) < max(m["fosmc"]["nu2_tv"]) / 10
    assert max(m["sosmc"]["S_tail_max"]) < max(m["fosmc"]["S_tail_max"])


def test_bad_ferrara_parameters():
    with pytest.raises(smcpin.GainError, match="alpha_star must be in"):
        make_controller("sosmc", alpha_star=1.5)
    with pytest.raises(smcpin.GainError, match="rho must be positive"):
        make_controller("fosmc", rho=0.0)
    with pytest.raises(smcpin.InputError, match="output"):
        make_controller("fosmc", output="tasks")
    with pytest.raises(smcpin.GainError, match="T2 must be finite and positive"):
        make_controller("fosmc-smooth", T2=-1.0)


def test_reproduce_ferrara2007_command_line(tmp_path, capsys):
    import json

    from smcpin.cli import main

    code = main(["reproduce", "ferrara2007", "--out", str(tmp_path / "out"), "--json", str(tmp_path / "runs.json")])
    assert code == 0
    assert "FAILS" not in capsys.readouterr().out
    runs = json.loads((tmp_path / "runs.json").read_text())["runs"]
    assert [r["id"] for r in runs] == ["inverse-dynamics", "fosmc", "fosmc-smooth", "sosmc"]
    for r in runs:
        assert {
            "S_max",
            "S_rms",
            "S_tv",
            "S_tail_max",
            "nu2_max",
            "nu2_rms",
            "nu2_tv",
            "nu2_tail_max",
            "error_tail_max",
        } <= set(r["metrics"])
        assert r["settings"]["output"]["kind"] == "linear" and r["timing"]["steps"] == 10001
    assert len(list((tmp_path / "out").glob("fig*.png"))) == 10


def test_task_space_output_from_the_command_line(tmp_path, capsys):
    import json

    from smcpin.cli import main

    js = tmp_path / "run.json"
    assert (
        main(
            [
                "simulate",
                "--robot",
                "chain-3",
                "--controller",
                "sosmc",
                "--output",
                "frame:tip:xz",
                "--duration",
                "0.5",
                "--json",
                str(js),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "tip.x" in out and "tip.z" in out and "error_max [m]" in out
    run = json.loads(js.read_text())["runs"][0]
    assert run["settings"]["output"] == {
        "kind": "frame",
        "frame": "tip",
        "axes": [0, 2],
        "names": ["tip.x", "tip.z"],
        "unit": "m",
        "continuous": [False, False],
    }
    assert run["settings"]["reference"]["kind"] == "sinusoid"  # the default task-space circle
    assert main(["simulate", "--controller", "ctm", "--output", "frame:tip"]) == 2
    assert "tracks the joints only" in capsys.readouterr().err
    # a stretched arm is singular for its tip position: said, not a linear-algebra traceback
    assert main(["simulate", "--robot", "lee1991", "--controller", "sosmc", "--output", "frame:tip:xz"]) == 1
    assert "the output map is singular" in capsys.readouterr().err


def test_default_task_reference_starts_at_the_start_output(lee):
    from smcpin.outputs import FrameOutput
    from smcpin.simulate import task_reference

    out = FrameOutput("tip", axes=(0, 2))
    ref = task_reference(out, lee, radius=0.05, frequency=0.5)
    z0 = out.value(lee.model, lee.model.createData(), lee.q_start)
    s = ref.evaluate(np.linspace(0.0, 2.0, 201))
    np.testing.assert_allclose(s.position[0], z0, atol=1e-12)
    centre = z0 - 0.05 * z0 / np.linalg.norm(z0)  # towards the base: inside the workspace
    np.testing.assert_allclose(np.linalg.norm(s.position - centre, axis=1), 0.05, rtol=1e-12)  # a 5 cm circle
    assert np.linalg.norm(s.position, axis=1).max() <= np.linalg.norm(z0) + 1e-12


def test_exact_known_part_gives_the_designed_third_order_error_dynamics():
    """One link with constant inertia (so B0 = B exactly) and the exact known part M:
    then edd + Kv ed + Kp e + Ki int(e) = 0 (eq. 12 with nu2 cancelling the rest), whose
    solution for x = [int e, e, ed] is exp(A t) x0 with A of eq. (14)."""
    from scipy.linalg import expm

    from controllers.ferrara import FirstOrderSMC

    robot = smcpin.make_chain(1, masses=2.0, lengths=0.5, damping=0.3)
    true = robot.model  # no payload, no model error: the nominal model is the true one

    class ExactKnownPart(FirstOrderSMC):
        def known_part(self, q, v):
            # (B0 - B) qdd - C qd - Fv qd - g with B0 = B: minus the exact non-inertial torques
            return -self.nominal.nonlinear_effects(q, v)

    Kp, Kv, Ki = 35.0, 7.0, 20.0
    law = ExactKnownPart(Kp=Kp, Kv=Kv, Ki=Ki, rho=1e-9, Gamma_s=1e-9, M=[0.0])
    ref = smcpin.Quintic(start=[0.2], end=[0.8], duration=2.0)
    e0 = 0.05
    dt = 1e-4
    res = smcpin.simulate(robot, law, ref, duration=2.0, control_dt=dt, q0=[0.2 + e0], v0=[0.0])
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-Ki, -Kp, -Kv]])
    x0 = np.array([0.0, e0, 0.0])
    designed = np.array([(expm(A * t) @ x0)[1] for t in res.time])
    e = -res.error[:, 0]  # Ferrara's e = Z - Z_r
    assert true.nv == 1
    assert np.abs(e - designed).max() < 2e-3 * e0  # the zero-order hold at 0.1 ms is all that is left


def test_task_space_tracking_on_the_panda_under_payload_and_mass_error(panda):
    """The hand follows a 5 cm circle; fosmc-smooth removes most of what the payload and the
    mass error leave to inverse dynamics. (A length error would bias any task-space law that
    reads its output through the nominal kinematics: not part of this check.)"""
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(2.0, "panda_hand"),), model_error=smcpin.ModelError(0.1, 0.0))
    gains = dict(output="frame:panda_hand", Kp=400.0, Kv=40.0, Ki=800.0)
    tails = {}
    for name in ("inverse-dynamics", "fosmc-smooth"):
        res = smcpin.simulate(panda, make_controller(name, **gains), duration=3.0, uncertainty=unc)
        assert res.output.shape == (3001, 3) and res.settings["output"]["unit"] == "m"
        tails[name] = max(res.metrics()["error_tail_max"])
    assert tails["fosmc-smooth"] < 2e-3  # [m]
    assert tails["fosmc-smooth"] < tails["inverse-dynamics"] / 5
