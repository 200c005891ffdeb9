"""MuJoCo as the bench's peer: it reads the same URDF and simulates the same rigid bodies
(M(q) and the bias forces agree), and its computed-torque loop from Python follows the same
trajectory as smcpin's ``ctm`` with the same integrator. (Times are the bench's, never
asserted here.)"""

from __future__ import annotations

import dataclasses
import os
import sys

import numpy as np
import pytest

import smcpin
from smcpin import bench, peers
from smcpin.plant import PlantOptions

try:
    import mujoco  # noqa: F401

    MISSING = ""
except ImportError as err:  # the test extras install it; outside CI the tests skip
    MISSING = f"MuJoCo is not installed: {err}"

needs_mujoco = pytest.mark.skipif(bool(MISSING) and not os.environ.get("CI"), reason=MISSING)


@pytest.fixture(autouse=True)
def _mujoco_in_ci() -> None:
    if MISSING and os.environ.get("CI"):  # a skipped peer test in CI would hide a broken bench
        pytest.fail(f"CI must run the MuJoCo tests: {MISSING}")


@needs_mujoco
@pytest.mark.parametrize("name", ["lee1991", "panda", "ur5", "chain-4-spatial"])
def test_mujoco_reads_the_same_rigid_bodies_from_the_urdf(name):
    """lee1991's point masses (bounded at 1e-12 kg m^2 for MuJoCo), the Panda with its
    fingers locked, a UR5, a generated spatial chain: M(q) and h(q, v) agree to 1e-9."""
    robot = smcpin.load_robot(name)
    agreement = peers.model_agreement(robot, peers.mujoco_model(robot), samples=20)
    assert set(agreement) == {"mass_matrix", "bias", "forward_dynamics", "damping"}
    assert peers.agrees(agreement), agreement


@needs_mujoco
def test_the_forward_dynamics_check_sees_missing_damping():
    """The Panda's URDF damping (0.003 N m s/rad) is in both engines' forward dynamics: a
    MuJoCo model without it is not the same arm, though M(q) and the bias still agree."""
    robot = smcpin.load_robot("panda")
    mj = peers.mujoco_model(robot)
    mj.dof_damping[:] = 0.0
    agreement = peers.model_agreement(robot, mj, samples=10)
    assert agreement["mass_matrix"] <= peers.AGREEMENT and agreement["bias"] <= peers.AGREEMENT
    assert agreement["forward_dynamics"] > 1e-7 and not peers.agrees(agreement)


@needs_mujoco
def test_a_joint_locked_away_from_zero_is_fixed_where_smcpin_locked_it(tmp_path):
    """The locked joint's child sits at the locked angle (read from smcpin's reduced model),
    not at the URDF's zero: locked at 0 instead, the check sees a different arm."""
    chain = smcpin.load_robot("chain-4-spatial")
    q0 = np.array([0.0, 0.9, 0.0, 0.0])
    robot = smcpin.load_urdf(chain.urdf_path, lock_joints=[chain.model.names[2]], q_start=q0)
    assert robot.nv == 3
    agreement = peers.model_agreement(robot, peers.mujoco_model(robot), samples=20)
    assert agreement["mass_matrix"] <= peers.AGREEMENT and agreement["bias"] <= peers.AGREEMENT
    at_zero = smcpin.load_urdf(chain.urdf_path, lock_joints=[chain.model.names[2]])
    wrong = peers.model_agreement(robot, peers.mujoco_model(at_zero), samples=20)
    assert wrong["mass_matrix"] > 1e-3


@needs_mujoco
def test_the_model_check_sees_a_different_mass(tmp_path):
    """The check can fail: MuJoCo given a URDF whose second link is 10 % heavier."""
    robot = smcpin.load_robot("lee1991")
    text = robot.urdf_path.read_text().replace('<mass value="0.782"/>', '<mass value="0.8602"/>', 2)
    heavier = tmp_path / "heavier.urdf"
    heavier.write_text(text.replace('<mass value="0.8602"/>', '<mass value="0.782"/>', 1))
    other = dataclasses.replace(robot, urdf_path=heavier)
    agreement = peers.model_agreement(robot, peers.mujoco_model(other), samples=20)
    assert agreement["mass_matrix"] > 1e-2


@needs_mujoco
@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("name", ["lee1991", "panda"])
def test_mujocos_loop_follows_smcpins_ctm_trajectory(name, integrator):
    """The same law on the same model with the same integrator and hold: the same states to
    1e-9 rad over 0.3 s (the Panda's short reference saturates joints: clipping agrees too),
    so the same tracking error to three digits, at its peak and at the end."""
    robot = smcpin.load_robot(name)
    _, samples, Q = peers.mujoco_ctm(robot, peers.mujoco_model(robot, integrator), 0.3)
    result = smcpin.simulate(robot, "ctm", duration=0.3, control_dt=1e-3, plant=PlantOptions(integrator=integrator))
    assert samples == len(result.time) == 301
    np.testing.assert_allclose(Q, result.q, rtol=0, atol=1e-9)
    assert np.abs(result.q[-1] - result.q[0]).max() > 1e-2  # it moved
    position = robot.default_reference(0.3).evaluate(result.time).position
    theirs, ours = peers.tracking_error(position, Q), peers.tracking_error(position, result.q)
    assert theirs["peak"] > 1e-7
    assert peers.same_to_digits(theirs["peak"], ours["peak"]) and peers.same_to_digits(theirs["end"], ours["end"])


@needs_mujoco
def test_the_two_integrators_are_told_apart():
    """MuJoCo's Euler and smcpin's RK4 differ (by 1e-6 rad here): the trajectory test above
    compares like with like, and would see a mismatched integrator."""
    robot = smcpin.load_robot("lee1991")
    _, _, Q = peers.mujoco_ctm(robot, peers.mujoco_model(robot, "euler"), 0.3)
    result = smcpin.simulate(robot, "ctm", duration=0.3, control_dt=1e-3, plant=PlantOptions(integrator="rk4"))
    assert np.abs(Q - result.q).max() > 1e-7


def test_same_to_digits_is_half_a_unit_of_the_third_digit():
    assert peers.same_to_digits(8.974e-5, 8.9744e-5) and peers.same_to_digits(0.0, 0.0)
    assert peers.same_to_digits(0.0999, 0.09994)  # 9.99e-2 and 9.994e-2
    assert not peers.same_to_digits(8.97e-5, 8.98e-5) and not peers.same_to_digits(1.0, 1.006)
    # errors at rounding level (the Panda's final error, 1e-12 rad) are the same whatever their digits
    assert not peers.same_to_digits(1.2e-12, 1.3e-12) and peers.same_to_digits(1.2e-12, 1.3e-12, floor=1e-10)


@needs_mujoco
@pytest.mark.parametrize(
    ("name", "why"),
    [("kinova", "continuous or spherical joints"), ("ferrara2007", "mimic joints"), ("z1", "Coulomb friction")],
)
def test_robots_mujoco_cannot_take_as_smcpin_does_are_refused_in_one_line(name, why):
    with pytest.raises(peers.PeerUnavailable, match=why) as err:
        peers.mujoco_model(smcpin.load_robot(name))
    assert "\n" not in str(err.value)


@needs_mujoco
def test_a_robot_without_a_urdf_file_is_refused():
    robot = smcpin.load_robot("lee1991")
    with pytest.raises(peers.PeerUnavailable, match="no URDF file"):
        peers.mujoco_urdf(dataclasses.replace(robot, urdf_path=None))


@needs_mujoco
def test_an_old_mujoco_is_refused_with_what_to_install(monkeypatch):
    import mujoco

    monkeypatch.setattr(mujoco, "__version__", "3.2.7")
    with pytest.raises(peers.PeerUnavailable, match=r"MuJoCo 3.2.7 is installed.*>= 4.1"):
        peers.import_mujoco()


@needs_mujoco
def test_a_robot_whose_check_fails_is_reported_and_not_timed_against_mujoco(monkeypatch):
    """The checks run before any timing; a robot that fails them keeps its own loops but
    gets no MuJoCo loop or ratio, and the failure is a line of the report (the command's
    status is then 1)."""
    robots = {"lee1991": smcpin.load_robot("lee1991"), "panda": smcpin.load_robot("panda")}
    real = peers.model_agreement

    def damaged(robot, mj, **kw):
        out = real(robot, mj, **kw)
        return {**out, "mass_matrix": 0.1} if robot.name == "panda" else out

    monkeypatch.setattr(peers, "model_agreement", damaged)
    models, report = bench._peers(robots, 0.2)
    assert {r for r, _ in models} == {"lee1991"}
    failures = bench.peer_failures({"peers": report})
    assert len(failures) == 1 and "panda: the models differ" in failures[0]
    assert "lee1991" in report["mujoco"]["robots"] and "failed" not in report["mujoco"]["robots"]["lee1991"]


def test_without_mujoco_the_bench_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now fails
    with pytest.raises(peers.PeerUnavailable, match=r"pip install 'smcpin\[peers\]'"):
        peers.import_mujoco()
    models, report = bench._peers({"lee1991": smcpin.load_robot("lee1991")}, 0.1)
    assert models == {} and "smcpin[peers]" in report["mujoco"]["missing"]
    text = bench.table(
        {
            "machine": bench.machine(),
            "rounds": 1,
            "duration": 0.1,
            "loops": {},
            "batch": {},
            "pinocchio_us": {},
            "reproduce_lee1991_s": 1.0,
            "peers": report,
        }
    )
    assert "MuJoCo not compared" in text and "smcpin[peers]" in text
