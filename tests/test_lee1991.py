"""Lee (1991): the disturbance observer's algebra, Lemma 1, and the paper's experiment."""

from __future__ import annotations

import math
import types

import numpy as np
import pinocchio as pin
import pytest

import smcpin
from smcpin.controllers import make_controller
from smcpin.controllers.lee_smc import check_switching_gain, lemma1
from smcpin.experiments import lee1991 as exp


@pytest.fixture(scope="module")
def reproduction():
    return exp.run()


def test_eq19_estimate_is_the_true_disturbance_with_exact_acceleration(lee, rng):
    """tau_D = tau(t-h) - J_N qdd equals D + (J - J_N) qdd on the true plant when qdd is exact."""
    true = smcpin.true_model(lee.model, [smcpin.Payload(1.0, "tip")])
    data = true.createData()
    J_N = smcpin.NominalModel(smcpin.nominal_model(lee.model, smcpin.ModelError(0.1, 0.1))).constant_inertia(
        np.zeros(2)
    )
    for _ in range(10):
        q, v, tau = rng.uniform(-1, 1, 2), rng.normal(size=2), rng.normal(size=2) * 5
        qdd = pin.aba(true, data, q, v, tau)  # the exact acceleration that tau produced
        tau_D = tau - J_N @ qdd  # eq. (19) with no delay and an exact acceleration
        J = pin.crba(true, data, q)
        D = pin.nonLinearEffects(true, data, q, v)
        np.testing.assert_allclose(tau_D, D + (J - J_N) @ qdd, rtol=1e-9, atol=1e-9)


def _lee_step_by_hand(
    name, J_N, h, r, rd, rdd, q, v, v_prev, tau_prev, int_e, Kp=400.0, Kv=40.0, kx1=50.0, kx2=10.0, delta=0.05
):
    """Eqs. (18)-(22) / (34)-(35) written out independently of the controller."""
    e, ed = r - q, rd - v
    s = ed + Kv * e + Kp * int_e
    phi = s / (np.linalg.norm(s) + delta) if name == "smc-thm1" else s / (np.abs(s) + delta)
    qdd_hat = (v - v_prev) / h
    tau_D = tau_prev - J_N @ qdd_hat
    tau_eq = J_N @ (rdd + Kv * ed + Kp * e)
    tau_x = J_N @ (kx1 * s + kx2 * phi)
    return tau_D + tau_eq + tau_x, s, tau_D


@pytest.mark.parametrize("name", ["smc-thm1", "smc-thm2"])
def test_one_sample_of_the_law_is_eqs_18_to_22(lee, name, rng):
    """Two samples of the controller against the equations written out by hand, with the
    surface large against delta so that the two switching functions differ."""
    nominal = smcpin.NominalModel(lee.model, q_start=lee.q_start)
    ctrl = make_controller(name, gains="paper")  # kx1 = 50, kx2 = 10, delta = 0.05, J_N at the start
    h = 1e-3
    q0, v0 = np.array([0.1, -0.2]), np.array([0.3, 0.1])
    ref = exp.reference().evaluate(np.arange(5) * h)
    ctrl.reset(nominal, h, q0[:, None], v0[:, None], ref)
    J_N = ctrl.J_N
    assert J_N.shape == (2, 2)
    np.testing.assert_allclose(J_N, nominal.mass_matrix(lee.q_start[:, None])[0])
    r0, rd0, rdd0 = np.array([0.5, 0.2]), np.array([1.0, -2.0]), np.array([3.0, 1.0])
    tau0 = ctrl.compute(0.0, q0[:, None], v0[:, None], r0[:, None], rd0[:, None], rdd0[:, None])
    assert tau0.shape == (2, 1)
    tau0 = tau0[:, 0]
    expected0, s0, _ = _lee_step_by_hand(name, J_N, h, r0, rd0, rdd0, q0, v0, v0, np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(tau0, expected0, rtol=1e-12)
    assert np.abs(s0).min() > 0.5  # >> delta: Theorem 1 and 2 differ here
    # second sample: the integral of e (trapezoidal), the Euler acceleration, tau(t - h): the
    # torque the arm received, the first command clipped at the effort limits (100 N m)
    applied0 = np.clip(tau0, -lee.model.effortLimit, lee.model.effortLimit)
    assert not np.array_equal(applied0, tau0)  # the limits are met here
    q1, v1 = q0 + h * v0, v0 + np.array([0.05, -0.02])
    r1, rd1, rdd1 = r0 + h * rd0, rd0 + h * rdd0, rdd0
    tau1 = ctrl.compute(h, q1[:, None], v1[:, None], r1[:, None], rd1[:, None], rdd1[:, None])
    assert tau1.shape == (2, 1)
    tau1 = tau1[:, 0]
    int_e = 0.5 * h * ((r0 - q0) + (r1 - q1))
    expected1, s1, tau_D1 = _lee_step_by_hand(name, J_N, h, r1, rd1, rdd1, q1, v1, v0, applied0, int_e)
    np.testing.assert_allclose(tau1, expected1, rtol=1e-12)
    for signal in ("s", "tau_D"):
        assert ctrl.signals[signal].shape == (2, 1), signal
    np.testing.assert_allclose(ctrl.signals["s"][:, 0], s1, rtol=1e-12)
    np.testing.assert_allclose(ctrl.signals["tau_D"][:, 0], tau_D1, rtol=1e-12)
    # the residual of eq. (24) from consecutive surfaces, recovered from the logged s after a run
    phi0 = s0 / (np.linalg.norm(s0) + 0.05) if name == "smc-thm1" else s0 / (np.abs(s0) + 0.05)
    logged = types.SimpleNamespace(signals={"s": np.array([s0, s1])})
    n, unit = ctrl.evaluation_signals(logged)["n"]
    assert unit == "rad/s^2" and np.array_equal(n[0], [0.0, 0.0])  # no sample before the start
    np.testing.assert_allclose(n[1], (s1 - s0) / h + 50.0 * s0 + 10.0 * phi0, rtol=1e-12)
    other = "smc-thm2" if name == "smc-thm1" else "smc-thm1"
    wrong, _, _ = _lee_step_by_hand(other, J_N, h, r0, rd0, rdd0, q0, v0, v0, np.zeros(2), np.zeros(2))
    assert not np.allclose(tau0, wrong, rtol=1e-6)  # the test tells the two theorems apart


@pytest.mark.slow
def test_controller_logs_the_observer_estimate(lee):
    """In closed loop, tau_D tracks D + (J - J_N) qdd of the true arm (the disturbance it
    estimates) to within a small fraction of the inertia-error part it has to learn."""
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(1.0, "tip"),), model_error=smcpin.ModelError(0.1, 0.1))
    ctrl = make_controller("smc-thm2")
    res = smcpin.simulate(lee, ctrl, exp.reference(), duration=2.0, uncertainty=unc, settle=0.2)
    true = smcpin.true_model(lee.model, unc.resolved("tip").payloads)
    data = true.createData()
    J_N = ctrl.J_N
    errors, inertia_part = [], []
    for k in range(100, 2000, 25):
        q, v = res.q[k], res.v[k]
        qdd = pin.aba(true, data, q, v, res.torque[k - 1])  # the acceleration over the last sample
        inertia = (pin.crba(true, data, q) - J_N) @ qdd
        expected = pin.nonLinearEffects(true, data, q, v) + inertia
        errors.append(np.abs(res.signals["tau_D"][k] - expected).max())
        inertia_part.append(np.abs(inertia).max())
    assert max(errors) < 0.05 * max(inertia_part)


@pytest.mark.slow
def test_lemma1_constants_match_the_paper():
    L = lemma1(Kp=400.0, Kv=40.0, lam=10.0)
    assert L.K == pytest.approx(14.7, rel=0.01)
    assert L.eps1(1.0) == pytest.approx(1.47, rel=0.01)
    assert L.eps2(1.0) == pytest.approx(592.0, rel=0.01)
    assert L.gamma_for(0.01) == pytest.approx(0.0068, rel=0.01)  # the paper's gamma (in deg)

    # closed form of the supremum for the double pole: ||exp(A t)|| e^{lambda t} peaks near t = 0.1
    def weighted(t):
        M = np.exp(-20 * t) * np.array([[1 + 20 * t, t], [-400 * t, 1 - 20 * t]])
        return np.linalg.norm(M, 2) * math.exp(10 * t)

    assert weighted(L.t_sup) == pytest.approx(L.K, rel=1e-6)
    # the supremum over a fine grid of the closed form: K is the sup, not just a value
    brute = max(weighted(t) for t in np.linspace(0.0, 2.0, 20001))
    assert L.K == pytest.approx(brute, rel=1e-6)
    with pytest.raises(smcpin.InputError, match="below the slowest pole"):
        lemma1(lam=25.0)


@pytest.mark.slow
def test_lemma1_bound_holds_in_simulation(lee):
    """Whenever ||s|| has stayed below gamma, ||e|| stays below eps1 = gamma K / lambda."""
    L = lemma1()
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(1.0, "tip"),), model_error=smcpin.ModelError(0.1, 0.1))
    res = smcpin.simulate(lee, "smc-thm1", exp.reference(), duration=2.0, uncertainty=unc, settle=0.5)
    s_norm = np.linalg.norm(res.signals["s"], axis=1)
    gamma = float(np.maximum.accumulate(s_norm)[-1])  # the bound ||s|| kept over the whole run
    e_norm = np.linalg.norm(res.error, axis=1)
    assert np.abs(res.error[0]).max() < gamma / L.K  # the lemma's initial condition
    assert e_norm.max() <= L.eps1(gamma)
    # and at every instant, with gamma_t the bound s has kept so far (and the initial
    # condition ||[int e; e](0)|| <= gamma_t / K of the lemma)
    running = np.maximum(np.maximum.accumulate(s_norm), L.K * e_norm[0])
    assert np.all(e_norm <= L.eps1(running))


def test_switching_gain_conditions():
    ok = check_switching_gain(50.0, 10.0, 0.05, N=0.3, N_inf=0.25)
    assert ok["thm1"]["satisfied"] and ok["thm2"]["satisfied"]
    assert ok["thm1"]["bound"] == pytest.approx(0.3 - 2.5)
    bad = check_switching_gain(0.0, 0.1, 0.05, N=0.3, N_inf=0.3)
    assert not bad["thm1"]["satisfied"] and not bad["thm2"]["satisfied"]


@pytest.mark.slow
def test_the_papers_table_relations_hold(reproduction):
    checks = exp.checks(reproduction)
    assert len(checks) == 9
    failing = [(what, detail) for what, ok, detail in checks if not ok]
    assert not failing, failing


#: today's Table 1 (deg, N m), confirmed by an independent simulation of eq. (46) with
#: scipy's DOP853 at rtol 1e-12 (zero-order hold, 2 ms CTM delay, 0.5 s SMC settle)
PINNED = {
    "ctm/case1": {"error_max": 0.02588, "control_max": 5.480},
    "ctm/case2": {"error_max": 5.792, "control_max": 8.400},
    "ctm/case3": {"error_max": 9.966, "control_max": 11.42},
    "smc-thm1/case1": {"error_max": 0.0001435, "s_max": 0.0004689, "N": 0.1298},
    "smc-thm1/case2": {"error_max": 0.0002651, "s_max": 0.0008549, "N": 0.2355},
    "smc-thm1/case3": {"error_max": 0.0003309, "s_max": 0.001063, "N": 0.2920},
    "smc-thm2/case1": {"error_max": 0.0001434, "s_max": 0.0004685, "N": 0.1163},
    "smc-thm2/case2": {"error_max": 0.0002647, "s_max": 0.0008535, "N": 0.2105},
    "smc-thm2/case3": {"error_max": 0.0003303, "s_max": 0.001061, "N": 0.2609},
}


def test_reproduction_matches_the_pinned_table(reproduction):
    for run_id, pinned in PINNED.items():
        row = reproduction.summary(run_id)
        for key, value in pinned.items():
            assert row[key] == pytest.approx(value, rel=0.01), (run_id, key)


def test_reproduction_numbers(reproduction):
    s = {run_id: reproduction.summary(run_id) for run_id in reproduction.runs}
    assert len(s) == 9
    # CTM: about 0.01 deg without error, several degrees with payload
    assert s["ctm/case1"]["error_max"] < 0.05
    assert 1.0 < s["ctm/case2"]["error_max"] < s["ctm/case3"]["error_max"] < 20.0
    # SMC: within about 0.01 deg in every case, barely growing with payload
    for name in ("smc-thm1", "smc-thm2"):
        errs = [s[f"{name}/{c}"]["error_max"] for c in exp.CASES]
        assert max(errs) < 0.01 and errs[2] < 5 * errs[0]
    # the same torque is needed, without chattering: SMC's command is as smooth as CTM's
    for c in exp.CASES:
        assert s[f"smc-thm2/{c}"]["control_tv"] < 1.5 * s[f"ctm/{c}"]["control_tv"]


def test_j_n_choices(lee):
    ref = exp.reference()
    samples = ref.evaluate(np.arange(0, 2.001, 0.01))
    nominal = smcpin.NominalModel(lee.model, q_start=lee.q_start)
    Js = {}
    for choice in ("start", "diagonal", "mean"):
        ctrl = make_controller("smc-thm1", inertia=choice)
        ctrl.reset(nominal, 1e-3, lee.q_start[:, None], np.zeros((2, 1)), samples)
        Js[choice] = ctrl.J_N
        assert Js[choice].shape == (2, 2), choice
    np.testing.assert_allclose(Js["start"], nominal.mass_matrix(lee.q_start[:, None])[0])
    np.testing.assert_allclose(Js["diagonal"], np.diag(np.diag(Js["start"])))
    np.testing.assert_allclose(
        Js["mean"], np.mean([nominal.mass_matrix(q[:, None])[0] for q in samples.position], axis=0)
    )
    with pytest.raises(smcpin.GainError, match="inertia must be one of designed, start, diagonal, mean"):
        make_controller("smc-thm1", inertia="average")
    with pytest.raises(smcpin.ShapeError, match="J_N"):
        smcpin.simulate(lee, make_controller("smc-thm1", J_N=np.eye(3)), duration=0.01)


@pytest.mark.parametrize(
    ("gains", "message"),
    [
        ({"kx1": -1.0}, "kx1 must be non-negative"),
        ({"kx2": float("nan")}, "kx2 must be finite"),
        ({"delta": 0.0}, "delta must be positive"),
        ({"Kp": -400.0}, "Kp must be positive"),
        ({"J_N": [[1.0, 2.0], [2.0, 1.0]]}, "J_N must be positive"),
    ],
)
def test_bad_smc_gains(gains, message):
    with pytest.raises(smcpin.GainError, match=message):
        make_controller("smc-thm2", **gains)


@pytest.mark.slow
@pytest.mark.parametrize("n", range(2, 9))
def test_smc_tracks_n_link_chains_10x_better_than_ctm(n):
    for name in (f"chain-{n}", f"chain-{n}-spatial"):
        robot = smcpin.load_robot(name)
        unc = smcpin.Uncertainty(payloads=(smcpin.Payload(0.3),), model_error=smcpin.ModelError(0.1, 0.1))
        ctm = max(smcpin.simulate(robot, "ctm", duration=1.0, uncertainty=unc, settle=0.2).metrics()["error_max"])
        for law in ("smc-thm1", "smc-thm2"):
            smc = max(smcpin.simulate(robot, law, duration=1.0, uncertainty=unc, settle=0.2).metrics()["error_max"])
            assert smc < ctm / 10, (name, law, smc, ctm)


def test_smc_tracks_the_panda_under_payload_and_model_error(panda):
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(2.0, "panda_hand"),), model_error=smcpin.ModelError(0.1, 0.1))
    ctm = smcpin.simulate(panda, "ctm", duration=2.0, uncertainty=unc, settle=0.2)
    for law in ("smc-thm1", "smc-thm2"):
        smc = smcpin.simulate(panda, law, duration=2.0, uncertainty=unc, settle=0.2)
        assert max(smc.metrics()["error_max"]) < max(ctm.metrics()["error_max"]) / 10
        assert max(smc.metrics()["control_tv"]) < 2 * max(ctm.metrics()["control_tv"])  # no chattering


@pytest.mark.slow
def test_reproduce_command_line(tmp_path, capsys):
    import json

    from smcpin.cli import main

    code = main(["reproduce", "lee1991", "--out", str(tmp_path / "out"), "--json", str(tmp_path / "runs.json")])
    assert code == 0
    out = capsys.readouterr().out
    assert "Table 1 of Lee (1991)" in out and "FAILS" not in out
    runs = json.loads((tmp_path / "runs.json").read_text())["runs"]
    assert [r["id"] for r in runs] == [f"{c}/{k}" for c in exp.CONTROLLERS for k in exp.CASES]
    for r in runs:
        assert r["controller"] == r["id"].split("/")[0] and r["case"] == r["id"].split("/")[1]
        assert "error_max" in r["metrics"] and r["timing"]["steps"] == 2001
        if r["controller"] != "ctm":
            assert {"s_max", "s_rms", "N", "N_inf"} <= set(r["metrics"])
    figures = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert figures == [
        "fig2-1_ctm_error.png",
        "fig2-2_ctm_command.png",
        "fig3-1_smc-thm1_error.png",
        "fig3-2_smc-thm1_command.png",
        "fig3-3_smc-thm1_s.png",
        "fig4-1_smc-thm2_error.png",
        "fig4-2_smc-thm2_command.png",
        "fig4-3_smc-thm2_s.png",
    ]
    assert len(list((tmp_path / "out" / "runs").glob("*.npz"))) == 9
    assert main(["reproduce", "nope"]) == 2


def _pencil(J, M):
    """The eigenvalues of M^-1 J (real: M positive definite, J symmetric)."""
    from scipy.linalg import eigh

    return eigh(J, M, eigvals_only=True)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::smcpin.errors.DesignWarning")  # kinova's contraction is slow: the point
@pytest.mark.parametrize("name", ["lee1991", "kinova", "panda", "chain-6-spatial"])
def test_designed_j_n_meets_the_time_delay_condition_on_drawn_true_arms(name):
    """The design's condition, checked independently: on true arms drawn within the
    declared bounds (per-link mass errors, a payload up to the bound), at the reference's
    configurations, every eigenvalue of M_true^-1 J_N lies in the recorded [lo, hi], inside
    (0, 1.5]: the disturbance estimate of eq. (19) contracts, as fast as the recorded
    contraction says."""
    from smcpin.controllers.design import EIGENVALUE_CAP
    from smcpin.robots import link_joints

    robot = smcpin.load_robot(name)
    bounds = smcpin.Bounds(payload=0.2 * pin.computeTotalMass(robot.model), mass_error=0.1)
    nominal = smcpin.NominalModel(robot.model, q_start=robot.q_start, end_effector=robot.end_effector)
    nominal.bounds = bounds
    samples = robot.default_reference(1.0).evaluate(np.linspace(0.0, 1.0, 201))
    ctrl = make_controller("smc-thm1")
    ctrl.reset(nominal, 1e-3, robot.q_start[:, None], np.zeros((robot.nv, 1)), samples)
    J_N, design = ctrl.J_N, ctrl.design
    lo, hi = design["eigenvalues"]
    assert 0 < lo < hi <= EIGENVALUE_CAP + 1e-12 and design["contraction"] == pytest.approx(max(1 - lo, hi - 1))
    assert design["contraction"] < 1
    rng = np.random.default_rng(7)
    links = len(link_joints(robot.model))
    seen = []
    for draw in range(6):
        # nominal = (1 - error) true, so the true arm is the URDF's scaled by 1 / (1 - error)
        error = rng.uniform(-0.1, 0.1, links)
        true = smcpin.nominal_model(robot.model, smcpin.ModelError(mass=error / (error - 1.0), length=0.0))
        payload = rng.uniform(0.0, bounds.payload) if draw else bounds.payload
        true = smcpin.true_model(true, (smcpin.Payload(payload),), robot.end_effector) if payload > 0 else true
        data = true.createData()
        for x in samples.position[::10]:
            M = pin.crba(true, data, nominal.configuration(x))
            M = np.triu(M) + np.triu(M, 1).T
            seen.extend(_pencil(J_N, M))
    assert lo - 1e-9 <= min(seen) and max(seen) <= hi + 1e-9
    assert max(seen) <= EIGENVALUE_CAP + 1e-9 and min(seen) > 0


@pytest.mark.slow
def test_designed_j_n_tracks_where_the_start_inertia_does_not():
    """Kinova along its default reference: M(q)^-1 J_N at the start configuration reaches
    eigenvalues far above 2 (the estimate diverges: 0.9 rad of error, torques 200x the
    limits); the designed J_N keeps them in (0, 1.5] and the law tracks within 1e-2 rad, its
    torques within the limits, under a payload and mass error inside the declared bounds."""
    robot = smcpin.load_robot("kinova")
    mass = pin.computeTotalMass(robot.model)
    bounds = smcpin.Bounds(payload=0.2 * mass, mass_error=0.1)
    truth = smcpin.Uncertainty(payloads=(smcpin.Payload(0.15 * mass),), model_error=smcpin.ModelError(-0.08))
    limit = np.array(robot.model.effortLimit)
    runs = {
        choice: smcpin.simulate(
            robot,
            make_controller("smc-thm1", inertia=choice),
            uncertainty=truth,
            duration=1.0,
            settle=0.5,
            bounds=bounds,
        )
        for choice in ("designed", "start")
    }
    designed, start = runs["designed"], runs["start"]
    assert designed.settings["design"]["base"] in ("start", "mean") and designed.settings["bounds"]["payload"] > 0
    assert (
        max(designed.metrics()["error_max"]) < 1e-2 and np.abs(designed.command).max(axis=0).max() <= limit.min() * 10
    )
    assert (np.abs(designed.command) <= limit).all()
    assert max(start.metrics()["error_max"]) > 0.1  # the paper's choice, on this arm
    assert "base" not in start.settings["design"]  # no J_N designed (its gains are)


def test_a_design_that_barely_meets_its_condition_warns():
    """Bounds so wide that one constant J_N can only contract slowly: a DesignWarning, and
    the run goes on with what the rule chose."""
    robot = smcpin.load_robot("lee1991")
    wide = smcpin.Bounds(payload=20.0, mass_error=0.8, length_error=0.3)
    with pytest.warns(smcpin.errors.DesignWarning, match=r"worst contraction of I - M\^-1 J_N is 0.99"):
        result = smcpin.simulate(robot, "smc-thm1", duration=0.05, bounds=wide)
    assert result.settings["design"]["contraction"] > 0.95
    with pytest.raises(smcpin.InputError, match="mass_error bound must be below 1"):
        smcpin.Bounds(mass_error=1.0)
    with pytest.raises(smcpin.InputError, match=r"bounds must be smcpin\.Bounds"):
        smcpin.simulate(robot, "smc-thm1", duration=0.05, bounds={"payload": 1.0})


def test_the_observer_remembers_the_torque_the_arm_received_under_saturation(monkeypatch):
    """Eq. (19)'s tau(t - h) is the torque the arm received: while the command saturates at
    the effort limits (4 N m on a 2-link chain that needs about 6 N m against gravity), the
    estimate is tau_D(t) = torque(t - h) - J_N (v(t) - v(t - h)) / h, the logged applied
    torque, to rounding, and stays of the size of the real torques; remembering the
    computed command instead (a law that does not know its actuators' limits) winds it up
    by six orders of magnitude."""
    import sys

    from smcpin.controllers import make_controller

    robot = smcpin.make_chain(2, effort=4.0)
    law = make_controller("smc-thm1")
    with pytest.warns(smcpin.errors.DesignWarning):
        run = smcpin.simulate(robot, law, duration=1.0, bounds=smcpin.Bounds())  # an exact model declared
    h = run.settings["control_dt"]
    assert (np.abs(run.command) > 4.0 + 1e-9).mean() > 0.3  # it saturates
    expected = run.torque[:-1] - (np.diff(run.v, axis=0) / h) @ law.J_N.T
    np.testing.assert_allclose(run.signals["tau_D"][1:], expected, atol=1e-9 * np.abs(expected).max())
    assert np.abs(run.signals["tau_D"]).max() < 10.0
    simulation = sys.modules["smcpin.simulate"]
    reset = simulation._reset

    def unaware(controller, nominal, *args):  # the law's model of its actuators: unlimited
        nominal.effort_limit = np.full((nominal.nv, 1), np.inf)
        return reset(controller, nominal, *args)

    monkeypatch.setattr(simulation, "_reset", unaware)
    wound = smcpin.simulate(robot, "smc-thm1", duration=1.0, bounds=smcpin.Bounds())  # (no limit known: no warning)
    assert np.abs(wound.signals["tau_D"]).max() > 1e5
