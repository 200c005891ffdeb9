"""Ferrara & Magnani (2007): the sub-optimal second order algorithm alone, and the laws'
qualitative behaviour on the paper's arm under its 50 kg load."""

from __future__ import annotations

import numpy as np
import pytest

import smcpin
from smcpin.controllers import make_controller
from smcpin.controllers.ferrara import SubOptimal
from smcpin.outputs import LinearJointOutput


@pytest.mark.slow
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


def _ferrara_run(name, duration=10.0, control_dt=1e-3, **params):
    robot = smcpin.load_robot("ferrara2007")
    out = LinearJointOutput([[1, 0], [1, 1]], names=["theta1", "theta1+theta2"])
    ref = smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0)
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(50.0, "tip"),))
    if name in ("fosmc", "fosmc-smooth"):
        params.setdefault("M", [100.0, 100.0])  # the paper's known part, for its arm
    ctrl = make_controller(name, gains="paper", output=out, B0_configuration=[0.0, np.pi / 2], **params)
    return smcpin.simulate(
        robot,
        ctrl,
        ref,
        duration=duration,
        control_dt=control_dt,
        q0=[np.pi / 4, -np.pi / 2],
        v0=[0.0, 0.0],
        uncertainty=unc,
    )


@pytest.fixture(scope="module")
def ferrara_runs():
    return {name: _ferrara_run(name) for name in ("inverse-dynamics", "fosmc", "fosmc-smooth", "sosmc")}


@pytest.mark.slow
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


# the paper's arm in closed form (Ferrara & Magnani 2007, Table 1) with the 50 kg load at the tip
B0_PAPER = np.array([[200.0, 23.5], [23.5, 122.5]])
L1_PAPER = np.array([[1.0, 0.0], [1.0, 1.0]])
KI, GAMMA, RHO, M_PAPER = np.array([20.0, 45.0]), np.array([5.0, 10.0]), 10.0, np.array([100.0, 100.0])


def _paper_gravity(q, load=50.0, g=9.81):
    """g1, g2 of the paper's arm with a point load at the tip of link 2 (a2 = 1 m)."""
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    g1 = (50 * 0.5 + 5 * 1 + 50 * 1) * g * c1 + 50 * 0.5 * g * c12 + load * g * (c1 + c12)
    g2 = 50 * 0.5 * g * c12 + load * g * c12
    return np.array([g1, g2])


def test_first_order_law_settles_where_its_constant_rho_balances_the_load(ferrara_runs):
    """At rest eq. (12) with nu2 of (16) has the equilibrium x = [c, 0, 0] (T = [I I I]):
    S^T T A x = -sum(Ki c^2) < 0, so Ki c = -rho Ki c - Gamma c + L1 B0^-1 dM with
    dM = -g(q) - M: the manifold settles at c = L1 B0^-1 dM / (Ki (1 + rho) + Gamma), not
    at 0; a state-independent rho can only shrink it. The smoothed law (23) lowers the
    effective rho to rho |y| / (|y| + alpha e^-beta t), so it settles farther out."""
    for name in ("fosmc", "fosmc-smooth"):
        run = ferrara_runs[name]
        assert np.abs(run.v[-1]).max() < 1e-3  # at rest at 10 s
        d = L1_PAPER @ np.linalg.solve(B0_PAPER, -_paper_gravity(run.q[-1]) - M_PAPER)
        gain = 1.0
        if name == "fosmc-smooth":  # fixed point of c = d / (Ki (1 + rho s(c)) + Gamma)
            decay = 0.03 * np.exp(-0.05 * run.time[-1])
            for _ in range(200):
                c = d / (KI * (1 + RHO * gain) + GAMMA)
                y = abs(float(np.sum(KI * c * c)))
                gain = y / (y + decay)
        c = d / (KI * (1 + RHO * gain) + GAMMA)
        np.testing.assert_allclose(run.signals["S"][-1], c, rtol=0.05, err_msg=name)
        nu2 = -L1_PAPER @ np.linalg.solve(B0_PAPER, M_PAPER) - (RHO * gain * KI + GAMMA) * c
        np.testing.assert_allclose(run.signals["nu2"][-1], nu2, rtol=0.02, err_msg=name)
    smooth, sharp = (np.abs(ferrara_runs[k].signals["S"][-1]) for k in ("fosmc-smooth", "fosmc"))
    assert np.all(smooth > 1.2 * sharp)


@pytest.mark.slow
def test_second_order_accuracy_is_quadratic_in_the_period_first_order_chatter_grows_with_its_inverse():
    """Sampled at tau, the sub-optimal algorithm keeps |S| = O(tau^2) and nu2's variation at
    alpha V_M per second whatever tau (continuous), while the first order law's nu2 jumps
    every sample: its variation grows as 1/tau."""
    band, tv = {}, {}
    for name in ("sosmc", "fosmc"):
        for dt in (1e-3, 5e-4):
            run = _ferrara_run(name, duration=4.0, control_dt=dt)
            late = run.time > 3.0
            band[name, dt] = np.abs(run.signals["S"][late]).max()
            tv[name, dt] = np.abs(np.diff(run.signals["nu2"][run.time > 1.0], axis=0)).sum(axis=0).max()
    assert 3.2 < band["sosmc", 1e-3] / band["sosmc", 5e-4] < 4.8
    assert band["sosmc", 1e-3] < 400.0 * 1e-3**2 * 1.5  # V_M tau^2
    assert abs(tv["sosmc", 1e-3] / tv["sosmc", 5e-4] - 1.0) < 0.05
    assert tv["sosmc", 1e-3] <= 400.0 * 3.0 * 1.01  # |d(nu2)/dt| <= V_M over 3 s
    assert 1.6 < tv["fosmc", 5e-4] / tv["fosmc", 1e-3] < 2.4


def test_second_order_error_follows_the_motion_on_the_manifold(ferrara_runs):
    """Once S = 0, int(e) + e + ed = 0: w = int(e) obeys w'' + w' + w = 0 (integrated here
    from the state at t = 1.5 s); the paper's T = [I I I] makes this slow (time constant 2 s),
    which is why sosmc's error is still about 6e-3 rad at 10 s."""
    from scipy.integrate import solve_ivp

    run = ferrara_runs["sosmc"]
    e = -run.error
    ed = run.v @ L1_PAPER.T - run.reference_velocity
    w = run.signals["S"] - e - ed
    k = int(np.searchsorted(run.time, 1.5))
    for i in range(2):
        sol = solve_ivp(
            lambda t, y: [y[1], -y[1] - y[0]],
            (run.time[k], run.time[-1]),
            [w[k, i], e[k, i]],
            t_eval=run.time[k:],
            rtol=1e-10,
            atol=1e-12,
        )
        assert np.abs(sol.y[1] - e[k:, i]).max() < 2e-3 * np.abs(e[k:, i]).max()
    assert 2e-3 < np.abs(e[-1]).max() < 1e-2


def test_bad_ferrara_parameters():
    with pytest.raises(smcpin.GainError, match="alpha_star must be in"):
        make_controller("sosmc", alpha_star=1.5)
    with pytest.raises(smcpin.GainError, match="rho must be positive"):
        make_controller("fosmc", rho=0.0)
    with pytest.raises(smcpin.InputError, match="output"):
        make_controller("fosmc", output="tasks")
    with pytest.raises(smcpin.GainError, match="T2 must be finite and positive"):
        make_controller("fosmc-smooth", T2=-1.0)


@pytest.mark.slow
def test_reproduce_ferrara2007_command_line(tmp_path, capsys):
    import json

    from smcpin.cli import main
    from smcpin.experiments import ferrara2007 as paper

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
        assert (
            r["settings"]["output"]["kind"] == "linear" and r["timing"]["steps"] == round(10.0 / paper.CONTROL_DT) + 1
        )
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
        "units": ["m", "m"],
        "continuous": [False, False],
    }
    assert run["settings"]["reference"]["kind"] == "sinusoid"  # the default task-space circle
    assert main(["simulate", "--controller", "ctm", "--output", "frame:tip"]) == 2
    assert "tracks the joints only" in capsys.readouterr().err
    # a stretched arm is singular for its tip position: said before the run (bad input), not a
    # linear-algebra traceback
    assert main(["simulate", "--robot", "lee1991", "--controller", "sosmc", "--output", "frame:tip:xz"]) == 2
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


@pytest.mark.slow
def test_exact_known_part_gives_the_designed_third_order_error_dynamics():
    """One link with constant inertia (so B0 = B exactly) and the exact known part M:
    then edd + Kv ed + Kp e + Ki int(e) = 0 (eq. 12 with nu2 cancelling the rest), whose
    solution for x = [int e, e, ed] is exp(A t) x0 with A of eq. (14)."""
    from scipy.linalg import expm

    from smcpin.controllers.ferrara import FirstOrderSMC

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
    exact = smcpin.Bounds()  # declared: B0 designed for the exact model is B itself
    res = smcpin.simulate(robot, law, ref, duration=2.0, control_dt=dt, q0=[0.2 + e0], v0=[0.0], bounds=exact)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-Ki, -Kp, -Kv]])
    x0 = np.array([0.0, e0, 0.0])
    designed = np.array([(expm(A * t) @ x0)[1] for t in res.time])
    e = -res.error[:, 0]  # Ferrara's e = Z - Z_r
    assert true.nv == 1
    assert np.abs(e - designed).max() < 2e-3 * e0  # the zero-order hold at 0.1 ms is all that is left


@pytest.mark.slow
def test_task_space_tracking_on_the_panda_under_payload_and_mass_error(panda):
    """The hand follows a 5 cm circle; fosmc-smooth and sosmc remove most of what the payload
    and the mass error leave to inverse dynamics. T1 = 25, T2 = 10 put the motion on S = 0
    at a double pole -5 (the paper's T = [I I I] has a 2 s time constant)."""
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(2.0, "panda_hand"),), model_error=smcpin.ModelError(0.1, 0.0))
    gains = dict(gains="paper", output="frame:panda_hand", Kp=400.0, Kv=40.0, Ki=800.0)
    surface = dict(T1=25.0, T2=10.0)
    tails = {}
    for name in ("inverse-dynamics", "fosmc-smooth", "sosmc"):
        extra = surface if name != "inverse-dynamics" else {}
        res = smcpin.simulate(panda, make_controller(name, **gains, **extra), duration=3.0, uncertainty=unc)
        assert res.output.shape == (3001, 3) and res.settings["output"]["unit"] == "m"
        tails[name] = max(res.metrics()["error_tail_max"])
    assert tails["fosmc-smooth"] < 1e-3  # [m]
    assert tails["sosmc"] < 4e-3
    assert max(tails["fosmc-smooth"], tails["sosmc"]) < tails["inverse-dynamics"] / 4


@pytest.mark.slow
def test_a_length_error_biases_the_hand_by_the_nominal_kinematics(panda):
    """A task-space law reads its output through the nominal kinematics: with 10 % length
    error it tracks the nominal hand position (what it sees) to a few mm while the true hand
    is off by the forward kinematics' disagreement, centimetres, which no feedback on the
    nominal output can see."""
    from smcpin.outputs import parse_output
    from smcpin.uncertainty import nominal_model

    error = smcpin.ModelError(0.1, 0.1)
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(2.0, "panda_hand"),), model_error=error)
    law = make_controller(
        "fosmc-smooth", gains="paper", output="frame:panda_hand", Kp=400.0, Kv=40.0, Ki=800.0, T1=25.0, T2=10.0
    )
    res = smcpin.simulate(panda, law, duration=3.0, uncertainty=unc)
    tail = res.time > 2.7
    seen = parse_output("frame:panda_hand").evaluate(nominal_model(panda.model, error), res.q)
    assert np.linalg.norm(seen - res.reference, axis=1)[tail].max() < 3e-3  # [m]
    bias = np.linalg.norm(res.output - seen, axis=1)[tail]
    assert bias.min() > 0.03
    np.testing.assert_allclose(np.linalg.norm(res.error, axis=1)[tail], bias, atol=3e-3)


@pytest.mark.slow
def test_the_smoothed_law_is_continuous_at_the_reproductions_period_and_chatters_at_1ms():
    """The boundary layer of eq. (23) is a high gain: sampled at 1 ms its loop chatters
    (nu2 reverses tens of times a second after the reaching phase), at the reproduction's
    0.5 ms nu2 is continuous as in Fig. 7 (variation 1000x below), and halving the period
    again changes nothing (the 0.5 ms run has converged)."""
    from smcpin.experiments import ferrara2007 as paper

    def variation(dt):  # total variation of nu2 per second, from 2 s to 10 s, worst output
        run = _ferrara_run("fosmc-smooth", control_dt=dt)
        late = run.time >= 2.0
        nu2 = run.signals["nu2"][late]
        reversals = (np.diff(np.sign(np.diff(nu2, axis=0)), axis=0) != 0).sum(axis=0).max() / 8.0
        return np.abs(np.diff(nu2, axis=0)).sum(axis=0).max() / 8.0, reversals

    assert paper.CONTROL_DT == 5e-4
    (chatter, flips), (smooth, calm), (finer, _) = variation(1e-3), variation(5e-4), variation(2.5e-4)
    assert flips > 20 and calm < 1
    assert chatter > 1000 * smooth
    assert abs(finer - smooth) < 0.05 * smooth


@pytest.mark.parametrize("law", ["inverse-dynamics", "fosmc", "fosmc-smooth", "sosmc"])
def test_a_singular_task_space_start_is_refused_or_warned(law):
    """A stretched arm on a task-space output: L1 loses rank. The sliding mode laws need
    G G^T invertible (eq. 9) and refuse the start before the run; the inverse dynamics takes
    the least-squares L1^+ of eq. (5) and says, in one warning at the user's line, that a
    direction goes uncontrolled and its commands grow without bound near the singularity."""
    from smcpin.errors import DesignWarning

    tip = smcpin.outputs.FrameOutput("tip", axes=(0, 2))
    if law == "inverse-dynamics":
        with pytest.warns(DesignWarning, match=r"singular at the start .* rank 1 < 2.*1 output direction") as caught:
            smcpin.simulate("lee1991", make_controller(law, output=tip), duration=0.01, q0=[0.0, 0.0])
        assert caught[0].filename == __file__
    else:
        with pytest.raises(smcpin.InputError, match=r"output map is singular at the start .* has rank 1 < 2"):
            smcpin.simulate("lee1991", make_controller(law, output=tip), duration=0.01, q0=[0.0, 0.0])
    bent = smcpin.simulate("lee1991", make_controller(law, output=tip), duration=0.01, q0=[0.3, 0.6])
    assert bent.status == "completed"
