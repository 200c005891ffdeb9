"""``smcpin matrix``: every law on every arm under a standard scenario."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import smcpin
import smcpin.random_arms
from smcpin import matrix
from smcpin.cli import main
from smcpin.controllers import REGISTRY, Controller, make_controller, register

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))  # the out-of-tree example laws


class Blow(Controller):
    """A law that commands far more torque than the arm can bear."""

    name = "test-blow"

    def setup(self, nominal, q0, v0, reference):
        pass

    def compute(self, t, q, v, r, rd, rdd):
        return 1e9 * np.ones_like(v)


def test_the_scenario_is_scaled_to_the_arm_and_the_same_for_every_law():
    sc = matrix.scenario("standard")
    for name in ("lee1991", "chain-4-spatial"):
        robot = smcpin.load_robot(name)
        uncs, plants = matrix.rollouts(robot, sc)
        again, _ = matrix.rollouts(robot, sc)
        assert len(uncs) == sc.rollouts == 3
        mass = pin.computeTotalMass(robot.model)
        inertia = np.diag(pin.crba(robot.model, robot.model.createData(), robot.q_start))
        for u, p, v in zip(uncs, plants, again, strict=True):
            assert u.payloads[0].mass == pytest.approx(0.2 * mass)
            assert np.all(np.abs(u.model_error.mass) <= 0.1) and np.all(np.abs(u.model_error.length) <= 0.05)
            np.testing.assert_array_equal(u.model_error.mass, v.model_error.mass)  # seeded by the rollout alone
            assert np.all(np.asarray(p.damping) <= inertia) and np.all(np.asarray(p.damping) >= 0)
        assert not np.array_equal(uncs[0].model_error.mass, uncs[1].model_error.mass)
    expected = "unknown scenario 'mild'; expected one of standard, nominal, cold, heavy"
    with pytest.raises(smcpin.InputError, match=expected):
        matrix.scenario("mild")


def test_cells_pass_by_their_numbers_and_the_exact_model_tracks():
    """On the exact model computed torque obeys its designed error dynamics: it passes the
    nominal scenario, and fails under the standard one (payload, model error), where Lee's
    sliding mode law passes; each verdict is what the cell's figures say."""
    nominal = matrix.run(["lee1991"], ["ctm", "smc-thm1"], "nominal")
    standard = matrix.run(["lee1991"], ["ctm", "smc-thm1"], "standard")
    cells = {(r["scenario"]["name"], c["controller"]): c for r in (nominal, standard) for c in r["cells"]}
    assert cells["nominal", "ctm"]["pass"] and cells["nominal", "ctm"]["error_max"] < 1e-4
    assert not cells["standard", "ctm"]["pass"] and cells["standard", "ctm"]["error_max"] > 1e-2
    assert cells["standard", "smc-thm1"]["pass"]
    for c in cells.values():
        expected = c["status"] == "completed" and c["error_max"] < matrix.ERROR_LIMIT and c["torque_use"] <= 1.0
        assert c["pass"] == expected
        assert c["robust"] == (c["controller"] != "ctm")
    # the cell is the worst of its rollouts, each a run of its own
    uncs, plants = matrix.rollouts(smcpin.load_robot("lee1991"), matrix.scenario("standard"))
    worst = max(
        max(smcpin.simulate("lee1991", "ctm", uncertainty=u, plant=p, duration=1.0, settle=0.5).metrics()["error_max"])
        for u, p in zip(uncs, plants, strict=True)
    )
    assert cells["standard", "ctm"]["error_max"] == pytest.approx(worst, rel=1e-12)


def test_a_cell_that_diverges_or_fails_fails_alone():
    """A law whose commands blow the arm up diverges in its cell (saying when and where), a
    law that cannot be imported fails its cell: the other cells are untouched, and a user's
    law is named by its import path."""
    register(Blow)
    try:
        report = matrix.run(["chain-2"], ["ctm", "test-blow", "custom_law:PDGravity"], "nominal")
    finally:
        del REGISTRY["test-blow"]
    by = {c["controller"]: c for c in report["cells"]}
    assert by["ctm"]["pass"] and not by["test-blow"]["robust"]
    assert by["test-blow"]["status"] == "diverged" and not by["test-blow"]["pass"]
    assert by["test-blow"]["message"].startswith("diverged at t = ")
    assert by["custom_law:PDGravity"]["status"] == "completed"
    cell = matrix.run_cell("chain-2", "no.such.module:Law", matrix.scenario("nominal"))
    assert cell["status"] == "failed" and not cell["pass"] and "no.such.module" in cell["message"]
    assert all(set(c) == set(matrix.CELL_KEYS) for c in [cell, *report["cells"]])  # every documented key
    assert by["ctm"]["message"] is None and by["ctm"]["design_warning"] is None and cell["error_max"] is None


def test_the_json_has_null_for_what_is_not_finite_and_keeps_a_messages_words(tmp_path):
    report = {"cells": [{"error_max": math.inf, "torque_use": np.float64("nan"), "message": "NaN in q", "n": 3}]}
    cells = json.loads(matrix.write_json(report, tmp_path / "m.json").read_text())["cells"]
    assert cells == [{"error_max": None, "torque_use": None, "message": "NaN in q", "n": 3}]


@pytest.mark.slow
def test_the_command_line_writes_table_json_and_heat_map(tmp_path, capsys):
    out, png = tmp_path / "m.json", tmp_path / "m.png"
    argv = ["matrix", "--robot", "lee1991", "--robot", "chain-3", "--controller", "ctm", "--controller", "smc-thm2"]
    assert main([*argv, "--scenario", "nominal", "--json", str(out), "--png", str(png), "--workers", "2"]) == 0
    text = capsys.readouterr().out
    assert "robust law x arm cells passing:" in text and "chain-3" in text
    report = json.loads(out.read_text())
    assert [(c["robot"], c["controller"]) for c in report["cells"]] == [
        ("lee1991", "ctm"),
        ("lee1991", "smc-thm2"),
        ("chain-3", "ctm"),
        ("chain-3", "smc-thm2"),
    ]
    assert {"robot", "controller", "pass", "error_max", "torque_use", "control_tv"} <= set(report["cells"][0])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # one worker gives the same cells
    one = matrix.run(["lee1991", "chain-3"], ["ctm", "smc-thm2"], "nominal")
    for a, b in zip(one["cells"], report["cells"], strict=True):
        assert a["error_max"] == pytest.approx(b["error_max"], rel=1e-12) and a["pass"] == b["pass"]
    # gains over the defaults, for one law or for all
    tuned = matrix.run(["lee1991"], ["ctm", "smc-thm1"], "nominal", gains={"smc-thm1": {"kx1": 20.0}})
    exact = smcpin.Bounds()  # what the nominal scenario declares
    alone = smcpin.simulate("lee1991", make_controller("smc-thm1", kx1=20.0), duration=1.0, settle=0.5, bounds=exact)
    assert tuned["cells"][1]["error_max"] == pytest.approx(max(alone.metrics()["error_max"]), rel=1e-12)
    assert tuned["gains"] == {"smc-thm1": {"kx1": 20.0}}
    assert (
        main(["matrix", "--robot", "chain-2", "--controller", "ctm", "--gain", "ctm.Kp=100", "--scenario", "nominal"])
        == 0
    )
    assert 'gains over the defaults: {"ctm": {"Kp": 100.0}}' in capsys.readouterr().out
    for bad, message in (
        (["--robot", "nosuch"], "unknown robot"),
        (["--controller", "ctm", "--gain", "kx1=3"], "controller 'ctm' has no parameter kx1"),
        (["--controller", "ctm", "--gain", "fosmc.rho=3"], "'fosmc' is not a --controller of this matrix"),
        (["--scenario", "mild"], "unknown scenario 'mild'"),
        (["--json", str(tmp_path)], "is a folder"),
    ):
        assert main(["matrix", *bad]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1


def test_random_arms_join_the_matrix_by_seed_and_are_written_for_replay(tmp_path, capsys):
    """--random N --seed K adds random-K .. random-(K+N-1), drawn again from their names in
    the workers, with their URDFs written beside the JSON; a cell replays from its name."""
    out = tmp_path / "m.json"
    argv = ["matrix", "--random", "2", "--seed", "5", "--robot", "lee1991", "--controller", "smc-thm1"]
    assert main([*argv, "--json", str(out), "--workers", "2"]) == 0
    report = json.loads(out.read_text())
    assert [c["robot"] for c in report["cells"]] == ["lee1991", "random-5", "random-6"]
    written = sorted(p.name for p in (tmp_path / "m-arms").iterdir())
    assert written == ["random-5.urdf", "random-6.urdf"]
    assert (tmp_path / "m-arms" / "random-5.urdf").read_text() == smcpin.random_arms.random_arm_urdf(5)
    cell = report["cells"][1]
    again = matrix.run_cell("random-5", "smc-thm1", matrix.scenario("standard"))
    assert again["error_max"] == pytest.approx(cell["error_max"], rel=1e-12)
    capsys.readouterr()
    assert main(["matrix", "--random", "-1", "--robot", "lee1991"]) == 2
    assert "--random must be a non-negative integer, got -1" in capsys.readouterr().err


def test_undeclared_bounds_are_the_default_set_and_the_standard_scenario_declares_that_set():
    """The standard scenario's bounds are the default set: declared or not, a cell is the same."""
    sc = matrix.scenario("standard")
    declared = matrix.run_cell("lee1991", "fosmc", sc)
    undeclared = matrix.run_cell("lee1991", "fosmc", replace(sc, declare=False))
    assert declared["error_max"] == undeclared["error_max"] and declared["certificate"] == undeclared["certificate"]
