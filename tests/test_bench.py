"""The benchmark compares like with like: its hand-written loop computes what smcpin's
computed-torque run computes. (Times are measured by ``smcpin bench``, never asserted.)"""

from __future__ import annotations

import json

import numpy as np
import pytest

import smcpin
from smcpin import bench
from smcpin import peers as peers_module
from smcpin.cli import main


@pytest.mark.parametrize("name", ["lee1991", "panda"])
def test_hand_written_loop_is_the_same_closed_loop_as_simulate_with_ctm(name):
    """Same law (one rnea on the exact model plus the URDF damping), same plant (aba, RK4,
    damping, effort limits), same reference samples: the same trajectory to rounding."""
    robot = smcpin.load_robot(name)
    _, steps, q, v = bench.hand_written_ctm(robot, 0.2)
    result = smcpin.simulate(robot, "ctm", duration=0.2, control_dt=1e-3)
    assert steps == len(result.time) == 201
    np.testing.assert_allclose(q, result.q[-1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(v, result.v[-1], rtol=0, atol=1e-8)
    assert np.abs(result.v).max() > 1e-2  # it moved


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ctm", "smc-thm1", "fosmc", "vsc-pi"])
def test_law_cost_replays_a_run_with_the_same_commands(name):
    """The replayed law gets the run's states (and currents) and returns the run's commands:
    its time is the law's alone, on the same work."""
    robot = smcpin.load_robot("lee1991")
    options = {"actuator": "dc-motor"} if name.startswith("vsc") else {}
    result = smcpin.simulate(robot, name, duration=0.05, control_dt=1e-3, **options)
    us, commands = bench.law_cost(robot, name, result)
    assert us > 0
    np.testing.assert_allclose(commands, result.command, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_bench_quick_reports_every_controller_on_both_robots(tmp_path, capsys):
    import smcpin.controllers as controllers

    try:  # with MuJoCo (the test extras install it; test_peers fails in CI without it) beside ours
        import mujoco  # noqa: F401

        peers = ["--peers"]
    except ImportError:
        peers = []
    report = tmp_path / "bench.json"
    assert main(["bench", "--quick", *peers, "--json", str(report)]) == 0
    text = capsys.readouterr().out
    assert "x hand" in text and "reproduce lee1991" in text and ("x MuJoCo" in text) == bool(peers)
    doc = json.loads(report.read_text())
    assert set(doc["loops"]) == {"lee1991", "panda"}
    laws = {*controllers.REGISTRY, bench.EXAMPLE_LAW}  # the out-of-tree example law beside ours
    theirs = {bench.MUJOCO_RK4, bench.MUJOCO_EULER, bench.CTM_EULER} if peers else set()
    for loops in doc["loops"].values():
        assert set(loops) == {bench.HAND, bench.PLANT, *laws, *theirs}
        for name, entry in loops.items():  # what each loop's plant is, kept apart
            kind = controllers.REGISTRY[name].command_kind if name in controllers.REGISTRY else "torque"
            assert entry["actuator"] == ("dc-motor" if kind == "voltage" else "torque"), name
            assert entry["integrator"] == ("euler" if name in (bench.MUJOCO_EULER, bench.CTM_EULER) else "rk4"), name
        for entry in loops.values():
            s = entry["us_per_step"]
            assert 0 < s["min"] <= s["median"] <= s["max"] and ("ratio_to_mujoco_rk4" in entry) == bool(peers)
        if peers:
            assert loops[bench.MUJOCO_RK4]["ratio_to_mujoco_rk4"] == 1.0
    if peers:
        for name, checks in doc["peers"]["mujoco"]["robots"].items():  # the same model, the same tracking
            assert "failed" not in checks and peers_module.agrees(checks["agreement"]), name
            assert checks["rk4"]["same_to_3_digits"] and checks["euler"]["same_to_3_digits"], name
    assert doc["machine"]["cores"] >= 1 and doc["reproduce_lee1991_s"] > 0
    assert set(doc["pinocchio_us"]["panda"]) >= {"aba", "rnea", "crba", "integrate"}
    assert {(e["controller"], e["case"]) for e in doc["batch"]["panda"]} == {
        (c, case) for c in laws for case in bench.BATCH_CASES
    }
    for e in doc["batch"]["panda"]:
        assert e["ratio_to_single"] > 0 and ("gain_over_payload_per_rollout" in e) == (e["case"] == "8 payloads x 8")
        assert ("ratio_to_mujoco_rk4" in e) == bool(peers)
