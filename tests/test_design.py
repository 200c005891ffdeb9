"""The design rules against their papers' conditions, checked independently (closed forms,
simulated filters and sliding dynamics, measured closed loops), the named gain sets, and
every robust law with its designed gains on generated chains and example-robot-data arms."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from scipy.signal import lsim

import smcpin
from smcpin import matrix
from smcpin.cli import main
from smcpin.controllers import REGISTRY, make_controller
from smcpin.controllers.ferrara import LOOP_GAIN_X_DT, SubOptimal, surface_error_gain
from smcpin.controllers.lee_smc import N_MARGIN, SLOPE_RATIO, SWITCH_GAIN_X_DT, lemma1, ultimate_bound
from smcpin.errors import DesignError, DesignWarning
from smcpin.experiments import lee1991 as lee_exp

ROBUST = sorted(name for name, cls in REGISTRY.items() if cls.robust)


# -- the pieces the rules are built from ---------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("T", [(400.0, 40.0, 1.0), (4.0, 4.0, 1.0), (1.0, 1.0, 1.0), (25.0, 10.0, 2.0)])
def test_surface_error_gain_is_the_worst_case_of_the_filter(T):
    """sup |e| <= c sup |S| with c the L1 norm of e = s / (T3 s^2 + T2 s + T1) S; the input
    that reaches it is S(t) = sign h(t_end - t), simulated here by scipy's lsim. For the
    designed S = (d/dt + lambda)^2 int(e), c = 2 / (e lambda)."""
    c = surface_error_gain(*T)
    T1, T2, T3 = T
    if T == (400.0, 40.0, 1.0):
        assert c == pytest.approx(2.0 / (math.e * 20.0), rel=1e-4)
    poles = np.roots([T3, T2, T1])
    t_end = 40.0 / float(-poles.real.max())
    t = np.linspace(0.0, t_end, 40001)
    _, h, _ = lsim(([1.0, 0.0], [T3, T2, T1]), U=np.r_[1.0 / (t[1] - t[0]), np.zeros(len(t) - 1)], T=t)
    worst = np.sign(h[::-1])  # S(t) = sign h(t_end - t)
    _, e, _ = lsim(([1.0, 0.0], [T3, T2, T1]), U=worst, T=t)
    assert abs(e[-1]) == pytest.approx(c, rel=2e-3)
    rng = np.random.default_rng(3)
    for _ in range(3):  # any other input bounded by 1 stays within c
        _, e, _ = lsim(([1.0, 0.0], [T3, T2, T1]), U=rng.uniform(-1.0, 1.0, len(t)), T=t)
        assert np.abs(e).max() <= c * (1 + 1e-3)


def test_ultimate_bound_is_where_the_sliding_dynamics_settle_against_the_worst_residual():
    """Lee's (24), ds/dt = n - kx1 s - kx2 s / (||s|| + delta), with the residual pushing s
    outward at its bound N: s settles exactly on ||s|| = gamma, from outside and from inside."""
    kx1, kx2, delta, N = 50.0, 3.0, 0.015, 2.0
    gamma = ultimate_bound(kx1, kx2, delta, N)
    assert kx1 * gamma + kx2 * gamma / (gamma + delta) == pytest.approx(N, rel=1e-12)
    direction = np.array([0.6, -0.8, 0.0])
    for start in (10.0 * gamma, 0.1 * gamma):
        s = start * direction
        for _ in range(40000):  # 0.4 s at 10 us: many time constants 1/kx1
            norm = np.linalg.norm(s)
            s = s + 1e-5 * (N * s / norm - kx1 * s - kx2 * s / (norm + delta))
        assert np.linalg.norm(s) == pytest.approx(gamma, rel=1e-6)
    assert ultimate_bound(0.0, 1.0, 0.1, 2.0) == math.inf  # no gain outweighs N
    assert ultimate_bound(0.0, 4.0, 0.1, 2.0) == pytest.approx(0.1)  # kx2 gamma / (gamma + delta) = N


# -- Lee (1991) ------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", ["smc-thm1", "smc-thm2"])
def test_lee_design_meets_conditions_28_39_and_its_lemma1_bound_holds_on_the_papers_arm(lee, name):
    """The paper's arm, case 3 (10 % mass and length error, 1 kg payload), declared as
    bounds: the designed kx2 meets (28) / (39) N_MARGIN times over for the estimated N, at the
    paper's slope; the measured N of the run is below what the design allowed for, and the
    measured error is inside Lemma 1's bound eps1 = gamma K / lambda."""
    bounds = smcpin.Bounds(payload=1.0, mass_error=0.1, length_error=0.1)
    case3 = lee_exp.uncertainty("case3")
    result = smcpin.simulate(lee, name, lee_exp.reference(), duration=2.0, settle=0.5, uncertainty=case3, bounds=bounds)
    d, g = result.settings["design"], result.settings["design"]["gains"]
    assert (g["Kp"], g["Kv"]) == (400.0, 40.0)  # the double pole at -20 at 1 ms: the paper's
    assert (g["kx1"] + g["kx2"] / g["delta"]) * 1e-3 == pytest.approx(SWITCH_GAIN_X_DT)
    assert g["kx2"] / g["delta"] == pytest.approx(SLOPE_RATIO * g["kx1"])
    need = d["N_estimate"] if name == "smc-thm1" else d["N_inf_estimate"]
    assert g["kx2"] + g["kx1"] * g["delta"] == pytest.approx(N_MARGIN * need)
    lemma = lemma1(400.0, 40.0, 10.0, 2)
    assert d["error_bound"] == pytest.approx(d["gamma"] * lemma.K / lemma.lam)
    m = result.metrics()
    measured = max(m["N"] if name == "smc-thm1" else m["N_inf"])
    assert measured < N_MARGIN * need  # the condition held on the run
    assert type(make_controller(name)).check_design(d, m) is True
    assert max(m["error_max"]) < d["error_bound"]
    # halving the period doubles the designed pole and halves the switching slope's period
    fast = make_controller(name)
    nominal = smcpin.NominalModel(lee.model, q_start=lee.q_start, end_effector=lee.end_effector)
    samples = lee_exp.reference().evaluate(np.arange(0, 2, 5e-4))
    fast.reset(nominal, 5e-4, lee.q_start[:, None], np.zeros((2, 1)), samples)
    assert fast.design["gains"]["Kp"] == pytest.approx(1600.0) and fast.design["gains"]["kx1"] == pytest.approx(100.0)


@pytest.mark.slow
def test_lee_residual_estimate_covers_the_measured_one_on_several_arms():
    """The a-priori N of the design against the N measured on a run (the settle removes the
    cold start): within the design's margin on the Panda, the UR5 and a 6-link spatial chain."""
    sc = replace(matrix.scenario("standard"), rollouts=1)
    for robot in ("panda", "ur5", "chain-6-spatial"):
        arm = smcpin.load_robot(robot)
        u, p = matrix.rollouts(arm, sc)
        (result,) = matrix._simulate(arm, make_controller("smc-thm1"), u, p, sc, matrix.declared(arm, sc))
        estimate = result.settings["design"]["N_estimate"]
        assert max(result.metrics()["N"]) < N_MARGIN * estimate, robot


# -- Ferrara & Magnani (2007) ----------------------------------------------------------------
def _reset(law, robot, bounds, dt=1e-3, duration=1.0):
    nominal = smcpin.NominalModel(robot.model, q_start=robot.q_start, end_effector=robot.end_effector)
    nominal.bounds = bounds
    samples = robot.default_reference(duration).evaluate(np.arange(0.0, duration + dt / 2, dt))
    law.reset(nominal, dt, robot.q_start[:, None], np.zeros((robot.nv, 1)), samples)
    return law


def test_ferrara_designed_surface_sits_on_the_pids_poles(panda, rng):
    """The designed PID has a triple pole at lambda and the surface S = (d/dt + lambda)^2 int(e):
    then T A x = -lambda S for every state x (the law's own T A x of (16)), the sign of
    S^T T A x is constant off the surface, and the first order law reaches S = 0 at
    (1 + rho) lambda + Gamma_s, within the period's limit."""
    law = _reset(make_controller("fosmc"), panda, smcpin.Bounds(payload=2.0, mass_error=0.1))
    lam = 0.02 / 1e-3
    T = law.gains["T"]
    np.testing.assert_allclose([t[0, 0] for t in T], [lam**2, 2 * lam, 1.0])
    np.testing.assert_allclose(law.gains["Ki"][:, 0], lam**3)
    for _ in range(5):
        x = tuple(rng.normal(size=(7, 1)) for _ in range(3))
        np.testing.assert_allclose(law.surface_rate(x, T), -lam * law.surface(x, T), rtol=1e-9, atol=1e-9)
    d = law.design
    assert d["aligned"] and d["rho_needed"] > 1
    assert d["reaching_gain"] == pytest.approx((1 + law.gains["rho"]) * lam + law.gains["Gamma_s"][0, 0])
    assert d["reaching_gain"] * 1e-3 <= LOOP_GAIN_X_DT + 1e-12


def test_ferrara_first_order_design_holds_its_surface_and_error_bound_in_closed_loop(panda):
    """On the Panda under a payload and mass error inside the declared bounds, the first order
    law with its designed gains keeps ||S|| inside the ball of condition (17) after the
    reaching time, and the error inside the bound it records (the tolerance)."""
    bounds = smcpin.Bounds(payload=2.0, mass_error=0.1)
    truth = smcpin.Uncertainty(payloads=(smcpin.Payload(1.6),), model_error=smcpin.ModelError(0.08))
    result = smcpin.simulate(panda, "fosmc", uncertainty=truth, duration=1.0, settle=0.5, bounds=bounds)
    d = result.settings["design"]
    assert d["error_bound"] == pytest.approx(0.01)
    after = result.time >= d["reaching_time"]
    assert np.linalg.norm(result.signals["S"], axis=1)[after].max() <= d["S_ball"]
    assert max(result.metrics()["error_max"]) <= d["error_bound"]


def test_no_finite_rho_is_a_clear_error_naming_condition_17(panda, capsys):
    """The paper's surface T = [I I I] on the designed PID is not aligned with it: S^T T A x
    vanishes off S = 0, so a given Gamma_s must carry the declared disturbance alone; too
    small a Gamma_s leaves no finite rho."""
    law = make_controller("fosmc", T1=1.0, T2=1.0, T3=1.0, Gamma_s=1.0)
    with pytest.raises(DesignError, match=r"no finite rho satisfies Ferrara & Magnani's condition \(17\).*Gamma_s >="):
        _reset(law, panda, smcpin.Bounds(payload=2.0, mass_error=0.1))
    argv = ["simulate", "--robot", "panda", "--controller", "fosmc", "--duration", "0.1", "--bound", "payload=2"]
    argv += ["--gain", "T1=1", "--gain", "T2=1", "--gain", "T3=1", "--gain", "Gamma_s=1"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "(17)" in err[0] and "Traceback" not in err[0]
    # with Gamma_s left to the design, the same surface is designed, not refused (Gamma_s
    # as large as the period allows, which cannot hold the tolerance here: it says so)
    with pytest.warns(DesignWarning, match=r"holds the error within"):
        unaligned = _reset(make_controller("fosmc", T1=1.0, T2=1.0, T3=1.0), panda, smcpin.Bounds(payload=2.0))
    assert unaligned.gains["rho"] == 2.0 and unaligned.gains["Gamma_s"][0, 0] == pytest.approx(LOOP_GAIN_X_DT / 1e-3)


def test_a_tolerance_the_period_cannot_hold_warns_with_the_bound_it_can():
    """A reaching gain above the period's limit: the design keeps the limit and says which
    error it can hold instead of the tolerance."""
    arm = smcpin.load_robot("chain-5")
    mass = pin.computeTotalMass(arm.model)
    with pytest.warns(DesignWarning, match=r"condition \(17\).*holds the error within"):
        law = _reset(make_controller("fosmc", tolerance=1e-4), arm, smcpin.Bounds(payload=0.3 * mass, mass_error=0.2))
    assert law.design["error_bound"] > 1e-4 and law.design["reaching_gain"] * 1e-3 == pytest.approx(LOOP_GAIN_X_DT)


@pytest.mark.slow
def test_sub_optimal_design_meets_its_condition_for_the_plants_gain_range():
    """alpha* and V_M of the sub-optimal law for d2S/dt2 = F + G eta with G in [G_m, G_M] (the
    eigenvalues of M^-1 B0): alpha* = 3 G_m / (4 G_m + G_M) (the paper's 0.6 at G = 1),
    V_M above max(F/(alpha* G_m), 4F/(3 G_m - alpha* G_M)); the algorithm then steers a
    double integrator with either extreme gain and a switching drift of size F to zero."""
    law = _reset(make_controller("sosmc"), smcpin.load_robot("ur5"), smcpin.Bounds(payload=2.0, mass_error=0.1))
    d, g = law.design, law.gains
    G_m, G_M = d["G"]
    F = d["F_bar"]
    assert g["alpha_star"] == pytest.approx(3 * G_m / (4 * G_m + G_M))
    assert d["condition_met"] and g["V_M"] > max(F / (g["alpha_star"] * G_m), 4 * F / (3 * G_m - g["alpha_star"] * G_M))
    assert 3 * 1.0 / (4 * 1.0 + 1.0) == 0.6  # G_m = G_M = 1: the paper's condition
    dt = 1e-5
    for G in (G_m, G_M):
        so = SubOptimal(1, g["V_M"], g["alpha_star"])
        y, yd, nu_prev = np.array([1.0]), np.array([0.0]), np.zeros(1)
        for k in range(int(0.5 / dt)):
            nu = so.step(y, dt)
            eta, nu_prev = (nu - nu_prev) / dt, nu.copy()
            yd = yd + dt * (F * np.sign(math.sin(40.0 * k * dt)) + G * eta)
            y = y + dt * yd
        assert abs(y[0]) < 1e-3, G


# -- Jezernik, Curk & Harnik (1994) ----------------------------------------------------------
def test_voltage_law_design_checks_the_motors_against_the_reference():
    """The law switches the full voltage: a joint follows only while its motor gives, at the
    speed the reference asks, the torque the declared arm needs. On the paper's arm the
    motors have margin; on the Ferrara arm (a 50 kg link) they cannot, and the design says so."""
    ok = smcpin.simulate("jezernik1994", "vsc-pi", duration=0.05)
    assert min(m for m in ok.settings["design"]["motor_margin"] if m is not None) > 1
    with pytest.warns(DesignWarning, match="the motor of joint1 cannot drive this reference"):
        smcpin.simulate("ferrara2007", "vsc-pi", duration=0.05, bounds=smcpin.Bounds(payload=10.0))


# -- gain sets ---------------------------------------------------------------------------------
def test_every_law_has_its_papers_gain_set_and_unknown_sets_are_one_line_errors(lee):
    from smcpin.controllers.ferrara import PAPER_GAINS as FERRARA
    from smcpin.controllers.jezernik import PAPER_GAINS as JEZERNIK
    from smcpin.controllers.lee_smc import PAPER_GAINS as LEE

    for name, cls in REGISTRY.items():
        assert "paper" in cls.gain_sets, name
    lee_law = make_controller("smc-thm2", gains="paper")
    assert {k: getattr(lee_law.params, k) for k in LEE} == LEE
    assert make_controller("vsc-linear", gains="paper").params.observer_pole == JEZERNIK["observer_pole"]
    fo = _reset(make_controller("fosmc", gains="paper"), lee, smcpin.Bounds())
    np.testing.assert_allclose(fo.gains["Kv"][:, 0], FERRARA["Kv"])
    assert fo.gains["rho"] == 10.0 and fo.design == {}  # nothing designed
    assert make_controller("smc-thm1", gains="paper", kx2=3.0).params.kx2 == 3.0  # a gain over the set
    with pytest.raises(smcpin.InputError, match="has no gain set 'tuned'; expected one of: designed, paper"):
        make_controller("fosmc", gains="tuned")
    result = smcpin.simulate(lee, make_controller("smc-thm1", gains="paper"), duration=0.05)
    assert result.settings["controller"]["params"]["kx2"] == 10.0


def test_gains_paper_on_the_command_line(tmp_path, capsys):
    path = tmp_path / "run.json"
    argv = ["simulate", "--robot", "lee1991", "--controller", "smc-thm1", "--duration", "0.05", "--json", str(path)]
    assert main([*argv, "--gains", "paper"]) == 0
    (run,) = json.loads(path.read_text())["runs"]
    assert run["settings"]["controller"]["params"]["kx1"] == 50.0 and run["settings"]["design"] == {}
    assert main([*argv, "--gains", "best"]) == 2
    assert "no gain set 'best'" in capsys.readouterr().err


# -- every robust law, designed, on chains and arms --------------------------------------------
CHAINS = [f"chain-{n}" for n in (2, 3, 4, 6, 8, 10, 12)] + [f"chain-{n}-spatial" for n in (2, 3, 5, 7, 9, 11)]
ARMS = ["panda", "ur5", "ur10", "kinova", "z1", "xarm7"]


@pytest.fixture(scope="module")
def designed_cells():
    sc = replace(matrix.scenario("standard"), rollouts=1)
    report = matrix.run(CHAINS + ARMS, ROBUST, sc, workers=2)
    return {(c["robot"], c["controller"]): c for c in report["cells"]}


@pytest.mark.slow
def test_every_robust_law_with_designed_gains_tracks_or_its_design_says_why(designed_cells):
    """One draw of the standard scenario (a payload of 20 % of the arm's mass, mass and length
    errors, extra friction), declared as bounds, on chains of 2 to 12 links, planar and
    spatial, and six example-robot-data arms: every cell tracks within 1e-2 rad and the
    effort limits, or its design warned that it cannot meet its condition here, or the run
    measured its condition broken (Lee's N on stiff friction the bounds do not declare);
    never a silent failure. A design that did not warn keeps its recorded error bound."""
    assert len(designed_cells) == len(ROBUST) * (len(CHAINS) + len(ARMS))
    for key, c in designed_cells.items():
        explained = bool(c.get("design_warning")) or c.get("condition_held") is False
        assert c["pass"] or explained, (key, c.get("error_max"), c.get("message"))
        if not explained:
            assert c.get("within_bound") is not False, (key, c["error_max"], c["error_bound"])
    # what the designs achieve today, measured: a regression guard, not a goal
    for law in ("smc-thm1", "smc-thm2", "fosmc", "fosmc-smooth"):
        for robot in ("panda", "ur5", "ur10", "z1", *CHAINS[:5], *CHAINS[7:11]):
            assert designed_cells[robot, law]["pass"], (robot, law, designed_cells[robot, law]["error_max"])
    for law in ("smc-thm1", "smc-thm2"):
        assert designed_cells["kinova", law]["pass"]
    for law in ("vsc-pi", "vsc-linear"):
        assert all(designed_cells[r, law]["pass"] for r in [*CHAINS, "panda", "ur5", "ur10", "z1", "xarm7"]), law
    for robot in ("panda", "ur5", "chain-2", "chain-3", "chain-4", "chain-2-spatial", "chain-3-spatial"):
        assert designed_cells[robot, "sosmc"]["pass"], robot
