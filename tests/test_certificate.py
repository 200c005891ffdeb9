"""Certificates: a run's error bound is given only where every premise it rests on holds,
before the run on the declared set and after it on what the run measured; a certified bound
is never below the run's own error, and a void one names the premise that broke."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import smcpin
from smcpin import matrix
from smcpin.controllers import make_controller
from smcpin.errors import DesignWarning
from smcpin.experiments import lee1991 as lee_exp

LAWS = ("smc-thm1", "smc-thm2", "fosmc", "fosmc-smooth")
CASE3 = smcpin.Bounds(payload=1.0, mass_error=0.1, length_error=0.1)


def _run(robot, law, **kw):
    kw.setdefault("duration", 1.0)
    kw.setdefault("settle", 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DesignWarning)
        return smcpin.simulate(robot, law, lee_exp.reference(), uncertainty=lee_exp.uncertainty("case3"), **kw)


@pytest.mark.parametrize("law", LAWS)
def test_a_certified_run_stays_within_its_bound_and_every_premise_held(lee, law):
    """Lee's case 3 declared: the designs' premises hold before the run and on it, the bound is
    the one the design recorded, and the measured error is within it."""
    result = _run(lee, law, bounds=CASE3)
    c = result.certificate()
    assert c["status"] == "certified", c["why"]
    assert c["error_bound"] == result.settings["design"]["error_bound"] > 0
    assert all(p["held"] for p in c["premises"]) and any(p.get("measured") for p in c["premises"])
    assert max(result.metrics()["error_max"]) <= c["error_bound"]
    assert result.to_json_run()["certificate"] == json.loads(json.dumps(c))


@pytest.mark.parametrize("law", ["smc-thm1", "smc-thm2"])
def test_lemma1_turns_the_measured_surface_into_the_error_bound(lee, law):
    """The fact a Lee certificate rests on, checked on the run itself: with x = (int e, e) and
    s = xd2 + Kv x2 + Kp x1 (6), ||e(t)|| <= K ||x(0)|| + K max||s|| / lambda (Lemma 1)."""
    result = _run(lee, law, bounds=CASE3)
    d = result.settings["design"]
    s, e = result.signals["s"], result.error
    K, lam = d["lemma1_K"], d["lemma1_lambda"]
    assert np.linalg.norm(e, axis=1).max() <= K * np.linalg.norm(s, axis=1).max() / lam + K * np.linalg.norm(e[0]) * 2


def test_a_cold_start_voids_the_certificate_and_says_which_premise_broke(lee):
    """Started 0.05 rad off the reference without settling: the surface starts outside its
    ball and the residual jumps, so no bound is promised."""
    result = _run(lee, "smc-thm1", bounds=CASE3, settle=0.0, q0=[0.05, -0.05])
    c = result.certificate()
    assert c["status"] == "void" and c["error_bound"] is None
    assert "measured N" in c["why"] or "ball" in c["why"] or "starts on the reference" in c["why"]
    broken = [p for p in c["premises"] if not p["held"]]
    assert broken and all(p.get("measured") for p in broken)  # the design's own premises held


@pytest.mark.parametrize("law", LAWS)
def test_a_reference_the_limits_cannot_drive_on_the_declared_set_is_not_certified(lee, law):
    """A payload bound of 60 kg: the motion needs more than the URDF's effort limit on that
    corner, so the design records no bound and says why, before the run."""
    with pytest.warns(DesignWarning, match="cannot drive"):
        result = smcpin.simulate(
            lee, law, lee_exp.reference(), duration=0.2, settle=0.1, bounds=smcpin.Bounds(payload=60.0)
        )
    d = result.settings["design"]
    assert d["error_bound"] is None and d["certificate"]["status"] == "void"
    assert "effort limits" in d["certificate"]["why"]
    assert result.certificate()["status"] == "void"


def test_gains_given_by_hand_give_no_certificate(lee):
    result = _run(lee, make_controller("smc-thm1", gains="paper"), bounds=CASE3)
    assert result.certificate() == {"status": "none", "error_bound": None, "why": None, "premises": []}


@pytest.mark.parametrize("law", LAWS)
def test_a_truth_beyond_the_declared_set_is_never_certified_below_its_error(lee, law):
    """Declared: 0.1 kg and 1 % errors; the truth: case 3 (1 kg, 10 %). Whatever the run
    does, a certificate it keeps is one its error honours."""
    result = _run(lee, law, bounds=smcpin.Bounds(payload=0.1, mass_error=0.01, length_error=0.01))
    c = result.certificate()
    assert c["status"] in ("certified", "void")
    if c["status"] == "certified":
        assert max(result.metrics()["error_max"]) <= c["error_bound"]
    else:
        assert c["why"].startswith("not met: ")


def test_a_saved_run_gives_the_same_certificate(lee, tmp_path):
    result = _run(lee, "fosmc", bounds=CASE3)
    loaded = smcpin.load_result(result.save(tmp_path / "run.npz"))
    assert loaded.certificate() == result.certificate()


def test_the_matrix_reports_each_cells_certificate_and_no_certified_cell_is_above_its_bound():
    report = matrix.run(["lee1991"], ["smc-thm1", "fosmc", "sosmc", "ctm"], "standard")
    cells = {c["controller"]: c for c in report["cells"]}
    assert cells["ctm"]["certificate"] == "none" and cells["ctm"]["error_bound"] is None
    for c in report["cells"]:
        assert c["certificate"] in ("certified", "void", "none")
        if c["certificate"] == "certified":
            assert c["within_bound"] is True and c["error_max"] <= c["error_bound"]
        elif c["certificate"] == "void":
            assert c["error_bound"] is None and c["certificate_why"].startswith("not met: ")
    assert "certified cells above their bound" in matrix.table(report)


def test_nothing_declared_designs_for_the_default_set_and_says_so(lee):
    """No bounds: the designs assume the default set (a payload of 20 % of the arm's mass at
    its end effector, 10 % mass and 5 % length errors), recorded as not declared; Bounds()
    declares an exact model, and the designs differ accordingly (a heavier worst case needs a
    larger switching gain)."""
    import pinocchio as pin

    from smcpin.bounds import default_bounds

    default = _run(lee, "smc-thm1", duration=0.2)
    exact = _run(lee, "smc-thm1", duration=0.2, bounds=smcpin.Bounds())
    mass = pin.computeTotalMass(lee.model)
    assert default.settings["bounds"] == {
        "payload": pytest.approx(0.2 * mass),
        "frame": None,
        "mass_error": 0.1,
        "length_error": 0.05,
        "declared": False,
    }
    assert default_bounds(lee.model).to_dict() | {"declared": False} == default.settings["bounds"]
    assert exact.settings["bounds"] == {**smcpin.Bounds().to_dict(), "declared": True}
    d, e = default.settings["design"], exact.settings["design"]
    assert d["gains"]["kx2"] > e["gains"]["kx2"] and d["contraction"] > e["contraction"]


@pytest.mark.parametrize("law", ["smc-thm1", "fosmc"])
def test_where_no_constant_inertia_contracts_the_design_follows_the_nominal_mass_matrix(law):
    """A 12-link spatial chain under the standard scenario: its inertia varies along the motion
    more than one constant J_N (B0) can follow (contraction above 0.95), so the design takes
    J(q) = c M_hat(q), whose contraction the declared set bounds; the law then uses, at each
    sample, c times the nominal model's mass matrix at the measured q (Lee's eq. (19) checked
    on the logs), and tracks."""
    import pinocchio as pin

    robot = smcpin.load_robot("chain-12-spatial")
    sc = matrix.scenario("standard")
    (u,), (p,) = (x[:1] for x in matrix.rollouts(robot, sc))
    result = smcpin.simulate(
        robot, law, uncertainty=u, plant=p, duration=1.0, settle=0.5, bounds=matrix.declared(robot, sc)
    )
    d = result.settings["design"]
    assert d["base"] == "configuration" and "ours" in d["J_N" if law == "smc-thm1" else "B0"]
    assert d["contraction"] < 0.95
    assert max(result.metrics()["error_max"]) < 1e-2
    if law == "smc-thm1":
        nominal = smcpin.nominal_model(robot.model, u.model_error)
        data = nominal.createData()
        h = result.settings["control_dt"]
        k = np.arange(1, len(result.time))
        J = np.array([d["scale"] * pin.crba(nominal, data, q) for q in result.q[k]])
        J = np.triu(J) + np.swapaxes(np.triu(J, 1), 1, 2)
        dv = (result.v[k] - result.v[k - 1]) / h
        expected = result.torque[k - 1] - np.einsum("kij,kj->ki", J, dv)
        np.testing.assert_allclose(result.signals["tau_D"][k], expected, rtol=1e-7, atol=1e-7 * np.abs(expected).max())


def test_the_command_line_says_each_runs_certificate_in_one_line(capsys):
    from smcpin.cli import main

    base = ["simulate", "--robot", "lee1991", "--duration", "0.3"]
    assert main([*base, "--controller", "smc-thm1", "--settle", "0.5"]) == 0
    assert "certificate: certified, error within " in capsys.readouterr().out
    assert main([*base, "--controller", "smc-thm1"]) == 0  # a cold start: the residual jumps
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("certificate:")]
    assert len(line) == 1 and line[0].startswith("certificate: void, no error bound (not met: ")
    assert main([*base, "--controller", "ctm"]) == 0
    assert "certificate: none (the law's design gives no error bound)" in capsys.readouterr().out


def test_a_certificate_is_void_where_its_premises_cannot_be_checked(lee, ferrara):
    """No certificate on trust: a saved run whose law this session cannot find, a run with
    measurement noise (the bound is on the measured error), and a task-space output whose
    reference has as many channels as the arm has joints (the design saw no joint states)."""
    from smcpin.plant import PlantOptions

    result = _run(lee, "smc-thm1", bounds=CASE3)
    assert result.certificate()["status"] == "certified"
    result.law = None
    result.settings = {**result.settings, "controller": {"name": "a-law-of-another-session"}}
    c = result.certificate()
    assert c["status"] == "void" and "law is at hand" in c["why"]
    noisy = _run(lee, "smc-thm1", bounds=CASE3, plant=PlantOptions(noise_q=1e-6, seed=1))
    assert noisy.certificate()["status"] == "void" and "measurements are exact" in noisy.certificate()["why"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        task = smcpin.simulate(ferrara, make_controller("fosmc", output="frame:tip:xz"), duration=0.2)
    assert task.reference.shape[1] == ferrara.nv  # as many channels as joints
    d = task.settings["design"]
    assert d["certificate"]["status"] == "void" and "joint coordinates" in d["certificate"]["why"]
