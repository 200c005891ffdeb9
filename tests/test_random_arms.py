"""Random arms (smcpin.random_arms): deterministic in the seed, genuinely spatial, drawn over
their decades, with effort limits that cover the default reference with a payload, and
usable as any robot (load_robot, simulate)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smcpin
from smcpin import random_arms
from smcpin.random_arms import (
    LENGTH_RANGE,
    MARGIN,
    MASS_RANGE,
    PAYLOAD_FRACTION,
    random_arm,
    random_arm_spec,
    random_arm_urdf,
    write_random_arm,
)
from smcpin.robots import effort_limits, robot_from_spec

SEEDS = range(40)


@pytest.fixture(scope="module")
def specs() -> dict[int, smcpin.chain.ChainSpec]:
    return {seed: random_arm_spec(seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def arms(tmp_path_factory: pytest.TempPathFactory) -> dict[int, smcpin.Robot]:
    folder = tmp_path_factory.mktemp("random_arms")
    return {seed: random_arm(seed, folder=folder) for seed in (1, 11, 23, 27)}  # 7, 3, 2 and 2 joints


def test_the_same_seed_writes_the_same_bytes_and_other_seeds_other_arms(tmp_path, specs, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    first = write_random_arm(5, tmp_path / "a")
    second = write_random_arm(5, tmp_path / "b")
    assert first.name == second.name == "random-5.urdf"
    assert first.read_bytes() == second.read_bytes() == random_arm_urdf(5).encode()
    cached = write_random_arm(5)  # the per-user cache: the same text under a digest
    assert cached.parent == tmp_path / "cache" / "smcpin-chains" and cached.name.startswith("random-5_")
    assert cached.read_bytes() == first.read_bytes()
    assert b'<robot name="random-5">' in first.read_bytes() and b"seed 5" in first.read_bytes()
    other = write_random_arm(5, tmp_path / "a", joints=3)  # another arm of the seed replaces the file
    assert other == first and b"3 joints;" in first.read_bytes()
    texts = {random_arm_urdf(seed) for seed in range(8)}
    assert len(texts) == 8
    drawn = {(spec.n, tuple(map(tuple, spec.axes)), tuple(spec.masses)) for spec in specs.values()}
    assert len(drawn) == len(specs)  # every seed its own arm, not only its own text


def test_the_number_of_joints_is_drawn_over_its_range(specs):
    counts = [spec.n for spec in specs.values()]
    assert min(counts) >= 2 and max(counts) <= 12
    assert len(set(counts)) >= 8  # spread over the range, not one count
    small = [random_arm_spec(seed, joints=(3, 4)).n for seed in range(16)]
    assert set(small) == {3, 4}
    assert random_arm_spec(9, joints=4).n == 4
    # the n-joint arm of a seed is one arm, whatever range n was drawn from
    for seed in (0, 14, 23):
        assert random_arm_spec(seed, joints=specs[seed].n) == specs[seed]


def test_the_axes_are_mixed_and_the_arm_is_spatial(specs, arms):
    seen = set()
    for spec in specs.values():
        axes = np.array(spec.axes)
        assert axes.shape == (spec.n, 3)
        assert np.all(np.sort(np.abs(axes), axis=1) == [0.0, 0.0, 1.0])  # each +-x, +-y or +-z
        yaw, pitch, roll = (np.abs(axes[:, k]) == 1 for k in (2, 1, 0))
        assert yaw.any() and pitch.any()  # a vertical (z) axis and a horizontal pitch (y)
        assert not (roll[1:] & roll[:-1]).any()  # no two roll joints about one line
        seen |= {tuple(a) for a in axes}
    assert len(seen) == 6  # every signed axis is drawn
    for seed, robot in arms.items():  # the loaded model turns about the axes drawn
        model = robot.model
        for j in range(1, model.njoints):
            joint = model.joints[j]
            data = joint.createData()
            joint.calc(data, pin.neutral(model))
            motion = np.asarray(data.S).reshape(6)  # (linear, angular) in the joint's frame
            assert np.allclose(motion[:3], 0) and np.allclose(motion[3:], specs[seed].axes[j - 1])
        # the tip reaches out of every plane (a planar arm's tip stays in one)
        data = model.createData()
        tips = []
        for q in np.random.default_rng(0).uniform(-1.0, 1.0, size=(50, model.nq)):
            pin.framesForwardKinematics(model, data, q)
            tips.append(data.oMf[robot.frame_id("tip")].translation.copy())
        spread = np.linalg.svd(np.array(tips) - np.mean(tips, axis=0), compute_uv=False)
        assert spread[2] > 0.01 * spread[0], (robot.name, spread)
        # and gravity loads it: some joint bears a torque at the start
        assert np.abs(pin.computeGeneralizedGravity(model, data, robot.q_start)).max() > 0.01


def test_masses_and_lengths_are_drawn_log_uniformly_over_a_decade(specs, arms):
    for robot in arms.values():  # read back from the loaded model
        model = robot.model
        masses = np.array([model.inertias[j].mass for j in range(1, model.njoints)])
        lengths = 2 * np.array([model.inertias[j].lever[0] for j in range(1, model.njoints)])  # centre at mid-link
        assert np.all((masses >= MASS_RANGE[0]) & (masses <= MASS_RANGE[1]))
        assert np.all((lengths >= LENGTH_RANGE[0] - 1e-12) & (lengths <= LENGTH_RANGE[1] + 1e-12))
        offsets = [model.jointPlacements[j].translation[0] for j in range(2, model.njoints)]
        assert np.allclose(offsets, lengths[:-1])  # each joint sits at the end of the link before
        assert MASS_RANGE[1] / MASS_RANGE[0] == pytest.approx(10) == LENGTH_RANGE[1] / LENGTH_RANGE[0]
    masses = np.concatenate([spec.masses for spec in specs.values()])
    lengths = np.concatenate([spec.lengths for spec in specs.values()])
    assert len(masses) > 200
    for values, (low, high) in ((masses, MASS_RANGE), (lengths, LENGTH_RANGE)):
        assert values.min() >= low and values.max() <= high
        # log-uniform: the logarithm's median at the decade's middle (a uniform draw's median
        # is 0.55 of the way up the values, 0.82 of the way up the logarithm)
        middle = np.log(values / low) / np.log(high / low)
        assert abs(np.median(middle) - 0.5) < 0.1
        assert np.mean(middle < 0.25) > 0.15 and np.mean(middle > 0.75) > 0.15


def _needed(robot: smcpin.Robot) -> np.ndarray:
    """The largest |torque| of the default reference's runs of 0.5, 1 and 2 s, sampled every
    millisecond, with a point payload of 20 % of the arm's mass at the tip: the inverse
    dynamics, and gravity held at each position."""
    model = robot.model.copy()
    mass = sum(model.inertias[j].mass for j in range(1, model.njoints))
    tip = model.frames[model.getFrameId("tip")]
    point = pin.Inertia(0.2 * mass, np.zeros(3), np.zeros((3, 3)))
    model.inertias[tip.parentJoint] = model.inertias[tip.parentJoint] + tip.placement.act(point)
    data = model.createData()
    need = np.zeros(model.nv)
    for duration in (0.5, 1.0, 2.0):
        samples = robot.default_reference(duration).evaluate(np.arange(0.0, duration + 5e-4, 1e-3))
        for q, v, a in zip(samples.position, samples.velocity, samples.acceleration, strict=True):
            need = np.maximum(need, np.abs(pin.rnea(model, data, q, v, a)))
            need = np.maximum(need, np.abs(pin.rnea(model, data, q, 0 * v, 0 * a)))
    return need


def test_the_effort_limits_cover_the_default_reference_with_a_payload(arms):
    assert MARGIN == 2.0 and PAYLOAD_FRACTION == 0.2
    for robot in arms.values():
        limits = effort_limits(robot.model)
        assert not np.any(robot.model.damping) and not np.any(robot.model.friction)  # no URDF friction to add
        need = _needed(robot)
        assert np.all(np.isfinite(limits)) and np.all(limits > 0)
        assert np.all(limits >= MARGIN * need * (1 - 1e-9)), (robot.name, limits / need)
        top = np.argmax(need)  # the most loaded joint's limit is the margin, rounded up to 3 digits
        assert limits[top] <= MARGIN * need[top] * 1.01
        assert np.all(limits >= 0.05 * limits.max() * (1 - 1e-9))  # the floor
    roomier = random_arm_spec(1, margin=3.0).effort  # a larger margin scales every limit
    ratio = np.array(roomier) / np.array(random_arm_spec(1).effort)
    assert np.allclose(ratio, 1.5, rtol=0.02)


def test_a_random_arm_loads_and_runs_computed_torque(arms, tmp_path):
    robot = arms[1]
    assert robot.name == "random-1" and robot.end_effector == "tip" and robot.nv == 7
    assert robot.urdf_path.name == "random-1.urdf"
    again = smcpin.load_robot(str(robot.urdf_path))  # a URDF file like any other
    assert again.nv == robot.nv and np.array_equal(effort_limits(again.model), effort_limits(robot.model))
    rebuilt = robot_from_spec(robot.spec)  # a saved run's spec rebuilds the model and the start
    assert np.array_equal(effort_limits(rebuilt.model), effort_limits(robot.model))
    assert np.array_equal(rebuilt.q_start, robot.q_start)
    assert np.allclose([i.mass for i in rebuilt.model.inertias], [i.mass for i in robot.model.inertias])
    for arm in (robot, arms[11]):
        result = smcpin.simulate(arm, "ctm", duration=0.5)
        assert result.status == "completed"
        for values in (result.q, result.v, result.command, result.torque):
            assert np.all(np.isfinite(values))
        assert np.abs(result.error).max() < 0.02  # the exact model tracks
        assert np.all(np.abs(result.command) < effort_limits(arm.model))  # within the limits: no saturation
        assert np.ptp(result.q, axis=0).max() > 0.05  # it moved


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"seed": -1}, r"seed must be a non-negative integer, got -1"),
        ({"seed": True}, r"seed must be a non-negative integer, got True"),
        ({"seed": 1.5}, r"seed must be a non-negative integer, got 1.5"),
        ({"seed": "3"}, r"seed must be a non-negative integer, got '3'"),
        ({"joints": 1}, r"at least 2 joints .*got 1"),
        ({"joints": (1, 4)}, r"at least 2 joints .*got 1"),
        ({"joints": (5, 3)}, r"joints range \(5, 3\) is empty: expected low <= high"),
        ({"joints": (2,)}, r"joints must be a number of joints or a range \(low, high\) of two integers, got \(2,\)"),
        ({"joints": True}, r"joints must be a number of joints or a range .*got True"),
        ({"joints": 2.5}, r"joints must be a number of joints or a range .*got 2.5"),
        ({"joints": (2, 101)}, r"random arm of up to 101 joints: 101 is above the limit of 100"),
        ({"margin": 0.5}, r"margin must be at least 1 .*got 0.5"),
        ({"margin": float("nan")}, r"margin must be finite"),
        ({"margin": None}, r"margin must be a number, got None"),
        ({"folder": 3}, r"folder must be a path .*got int"),
    ],
)
def test_bad_arguments_are_one_line_input_errors(arguments, message):
    arguments = {"seed": 0, **arguments}
    with pytest.raises(smcpin.InputError, match=message) as info:
        random_arm(arguments.pop("seed"), **arguments)
    assert "\n" not in str(info.value)


def test_a_folder_that_is_a_file_is_refused(tmp_path):
    path = tmp_path / "taken"
    path.write_text("")
    with pytest.raises(smcpin.InputError, match="is a file, expected a folder"):
        write_random_arm(0, path)
    with pytest.raises(smcpin.InputError, match="cannot create"):  # a folder is made, not its parents
        write_random_arm(0, tmp_path / "no" / "such")
    with pytest.raises(smcpin.InputError, match="seed must be"):
        random_arms.random_arm_urdf(-2)
