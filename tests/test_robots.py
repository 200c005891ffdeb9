"""Every example-robot-data robot: loaded with its base welded, grippers locked, or a sub-chain kept."""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
import pinocchio as pin
import pytest

import smcpin
from smcpin.cli import main
from smcpin.robots import dof_names, erd_names, list_robots


def _erd_urdf(name):
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    loader = ROBOTS[name]
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    return os.path.join(getModelPath(sub), sub)


@pytest.mark.slow
def test_every_example_robot_data_robot_is_listed_with_its_dof_or_why_not(capsys):
    listing = list_robots()
    names = erd_names()
    assert len(names) > 60 and set(names) <= set(listing)
    for name in names:
        text = listing[name]
        assert text.startswith("example-robot-data")
        assert " DOF" in text or "cannot be used: " in text, text
    assert listing["hector"].endswith("cannot be used: it has no movable joint")  # a drone without joints
    assert listing["panda"] == "example-robot-data arm: 7 DOF, 2 gripper/finger joints locked"
    assert listing["allegro_right_hand"] == "example-robot-data hand: 16 DOF"  # a hand keeps its fingers
    assert main(["robots"]) == 0
    assert "so100" in capsys.readouterr().out


def test_a_robot_that_cannot_be_used_says_why_in_one_line(capsys):
    with pytest.raises(smcpin.URDFError, match="'hector' cannot be used: it has no movable joint"):
        smcpin.load_robot("hector")
    assert main(["simulate", "--robot", "iris"]) == 2
    err = capsys.readouterr().err
    assert "'iris' cannot be used" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["a1", "so100", "talos_arm"])
def test_a_floating_base_is_welded_to_the_world(name):
    """With the base welded, M(q) is the joint block of the floating-base M(q) (the same
    URDF with a free-flyer root), at the same joint configuration."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = smcpin.load_robot(name, lock_joints=[])
    assert all(robot.model.joints[j].shortname() != "JointModelFreeFlyer" for j in range(1, robot.model.njoints))
    free = pin.buildModelFromUrdf(_erd_urdf(name), pin.JointModelFreeFlyer())
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    qf = np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], q])
    M, Mf = (pin.crba(m, m.createData(), x) for m, x in ((robot.model, q), (free, qf)))
    np.testing.assert_allclose(np.triu(M), np.triu(Mf[6:, 6:]), rtol=1e-10, atol=1e-12)


@pytest.mark.slow
def test_grippers_are_locked_by_default_and_on_request_not():
    so100 = smcpin.load_robot("so100")
    assert "gripper" not in dof_names(so100.model) and so100.nv == 5  # its jaw (a joint named like a link)
    assert smcpin.load_robot("so100", lock_joints=[]).nv == 6
    z1 = smcpin.load_robot("z1")
    assert "jointGripper" not in dof_names(z1.model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hand = smcpin.load_robot("allegro_right_hand")
    assert hand.nv == 16


@pytest.mark.slow
def test_a_sub_chain_keeps_the_arm_of_a_mobile_manipulator():
    """TIAGo's arm between its torso and its tool: 7 joints, the rest locked at the start
    posture; its M is the arm block of the whole robot's M there."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        arm = smcpin.load_robot("tiago", chain=("torso_lift_link", "arm_tool_link"))
        whole = smcpin.load_robot("tiago", lock_joints=[])
    assert dof_names(arm.model) == [f"arm_{k}_joint" for k in range(1, 8)] and arm.end_effector == "arm_tool_link"
    idx = [whole.model.joints[whole.model.getJointId(n)].idx_v for n in dof_names(arm.model)]
    qa = [whole.model.joints[whole.model.getJointId(n)].idx_q for n in dof_names(arm.model)]
    q = whole.q_start.copy()
    q[qa] = np.linspace(-0.5, 0.5, 7)
    M = pin.crba(whole.model, whole.model.createData(), q)[np.ix_(idx, idx)]
    Ma = pin.crba(arm.model, arm.model.createData(), q[qa])
    np.testing.assert_allclose(np.triu(Ma), np.triu(M), rtol=1e-10, atol=1e-12)
    result = smcpin.simulate(arm, "smc-thm2", duration=0.3, settle=0.1)
    assert result.status == "completed" and np.isfinite(result.q).all()
    by_name = smcpin.load_robot("tiago@torso_lift_link:arm_tool_link")  # the same, in the robot's name
    assert by_name.name == "tiago@torso_lift_link:arm_tool_link" and by_name.nv == 7
    np.testing.assert_array_equal(by_name.q_start, arm.q_start)
    b1_z1 = smcpin.load_robot("b1_z1", chain=("link00", "gripperStator"))  # the z1 on a quadruped
    assert dof_names(b1_z1.model) == [f"joint{k}" for k in range(1, 7)]
    with pytest.raises(smcpin.InputError, match="is not below frame"):
        smcpin.load_robot("tiago", chain=("arm_tool_link", "torso_lift_link"))
    with pytest.raises(smcpin.InputError, match="chain must be two frame names"):
        smcpin.load_robot("tiago", chain=("arm_tool_link",))
    with pytest.raises(smcpin.InputError, match="expected NAME@BASE:TIP"):
        smcpin.load_robot("tiago@torso_lift_link")
    with pytest.raises(smcpin.InputError, match="not of lee1991"):
        smcpin.load_robot("lee1991", chain=("base", "tip"))


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["so101", "talos_arm", "bravo7_no_ee", "ur5_gripper", "finger_edu", "double_pendulum_continuous"]
)
def test_newly_accepted_arms_run_every_kind_of_law(name):
    """Arms outside the thirteen known before: loaded, and a run of a torque law and of a
    voltage law completes with finite states (how well they track is the matrix's job)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = smcpin.load_robot(name)
    for law in ("smc-thm1", "vsc-linear"):
        result = smcpin.simulate(robot, law, duration=0.2, settle=0.05)
        assert result.status == "completed" and np.isfinite(result.q).all() and np.isfinite(result.torque).all()


# -- Pinocchio objects in --------------------------------------------------------------------
@pytest.mark.slow
def test_pinocchio_objects_are_robots(tmp_path):
    """What example_robot_data.load() returns, its pin.Model alone, and a model built by
    hand are accepted by load_robot, simulate and simulate_many: the same dynamics as the
    URDF (M(q) equal), the last frame as the end effector, the wrapper's geometry shown in
    this session; a model without geometry simulates but says why it cannot be shown."""
    import example_robot_data as erd
    import pinocchio as pin

    wrapper = erd.load("ur5")
    by_name = smcpin.load_robot("ur5")
    robot = smcpin.load_robot(wrapper)
    assert robot.nv == 6 and robot.end_effector == wrapper.model.frames[len(wrapper.model.frames) - 1].name
    q = np.random.default_rng(3).uniform(-1, 1, 6)
    np.testing.assert_allclose(
        pin.crba(robot.model, robot.model.createData(), q),
        pin.crba(by_name.model, by_name.model.createData(), q),
        atol=1e-12,
    )
    run = smcpin.simulate(wrapper, "ctm", duration=0.2)
    assert run.status == "completed" and run.robot == "ur5"
    assert run.to_html(tmp_path / "ur5.html")[1] > 1000  # its geometry, in this session
    bare = smcpin.simulate_many(wrapper.model, "smc-thm2", duration=0.1, uncertainties=[None, smcpin.Uncertainty()])
    assert [r.status for r in bare] == ["completed", "completed"]
    with pytest.raises(smcpin.SmcpinError, match="without its geometry"):
        bare[0].to_html(tmp_path / "bare.html")
    chain = smcpin.load_robot(wrapper.model, end_effector="wrist_3_link")
    assert chain.end_effector == "wrist_3_link"
    assert wrapper.model.gravity.linear[2] == pytest.approx(-9.81)  # the user's model is not changed


def test_a_loaded_robot_is_taken_as_it_is_and_options_it_cannot_honour_are_refused():
    """A smcpin.Robot passed to load_robot comes back as it is; another end effector comes
    on a copy (the caller's robot keeps its own), and loading options, which apply only
    when a robot is read from its name or file, are refused in one line, not ignored."""
    panda = smcpin.load_robot("panda")
    assert smcpin.load_robot(panda) is panda
    wrist = smcpin.load_robot(panda, end_effector="panda_link7")
    assert wrist.end_effector == "panda_link7" and wrist.spec["end_effector"] == "panda_link7"
    assert panda.end_effector == "panda_hand" and "end_effector" not in panda.spec and wrist.model is panda.model
    for option in ({"lock_joints": ["panda_joint7"]}, {"lock_joints": []}, {"gravity": 3.7}, {"mimic": False}):
        (name,) = option
        with pytest.raises(smcpin.InputError, match=rf"^{name}: apply when a robot is loaded .*'panda', {name}=") as e:
            smcpin.load_robot(panda, **option)
        assert "\n" not in str(e.value)
    with pytest.raises(smcpin.UnknownNameError, match="unknown frame 'hand'"):
        smcpin.load_robot(panda, end_effector="hand")


def test_pinocchio_objects_that_cannot_be_robots_say_why():
    import pinocchio as pin

    with pytest.raises(
        smcpin.URDFError, match=r"'root_joint' is a floating joint \(6 degrees of freedom, a moving base\)"
    ):
        smcpin.load_robot(pin.buildSampleModelHumanoid())
    with pytest.raises(smcpin.URDFError, match="no movable joint"):
        smcpin.load_robot(pin.Model())
    with pytest.raises(smcpin.InputError, match=r"a pinocchio.Model, a pinocchio.RobotWrapper .* got int"):
        smcpin.simulate(42, "ctm")
    with pytest.raises(smcpin.InputError, match="taken as it is"):
        smcpin.load_robot(pin.buildSampleModelManipulator(), lock_joints=["wrist1_joint"])
    with pytest.raises(smcpin.UnknownNameError, match="unknown frame 'hand'"):
        smcpin.load_robot(pin.buildSampleModelManipulator(), end_effector="hand")


def test_a_saved_run_on_a_pinocchio_model_says_it_cannot_rebuild_it(tmp_path):
    """The model is not in the result file: a result loaded from disk in another process
    (simulated here by forgetting the session's models) says so in one line."""
    import pinocchio as pin

    from smcpin import robots

    run = smcpin.simulate(pin.buildSampleModelManipulator(), "ctm", duration=0.1)
    run.save(tmp_path / "run.npz")
    robots._IN_MEMORY.clear()
    with pytest.raises(smcpin.InputError, match="a result file does not hold"):
        smcpin.load_result(tmp_path / "run.npz").to_html(tmp_path / "run.html")


def test_the_end_effector_asked_for_is_used_checked_and_rebuilt():
    from smcpin.robots import robot_from_spec

    panda = smcpin.load_robot("panda", end_effector="panda_link7")
    assert panda.end_effector == "panda_link7" and robot_from_spec(panda.spec).end_effector == "panda_link7"
    assert smcpin.simulate(panda, "ctm", duration=0.05).settings["robot"]["end_effector"] == "panda_link7"
    with pytest.raises(smcpin.UnknownNameError, match="unknown frame 'nonexistent'"):
        smcpin.load_robot("lee1991", end_effector="nonexistent")


def _link(name: str, mass: float = 1.0) -> str:
    return (
        f'<link name="{name}"><inertial><mass value="{mass}"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )


def _joint(name: str, kind: str, parent: str, child: str, xyz: str = "0 0 0.3", axis: str = "0 0 1") -> str:
    limit = '<limit lower="-0.04" upper="0.04" effort="20" velocity="1"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}</joint>'
    )


def test_the_default_end_effector_ends_the_arm_not_a_finger(tmp_path):
    """A URDF's gripper and finger joints are locked by default (``lock_joints=[]`` keeps
    them). Without an end effector given, a URDF's is the frame farthest down the arm: a
    tool frame past the last link, never a frame on a finger (moving, locked or fixed), even
    where the fingers are deeper and come last in the file; on a hand, its deepest frame."""
    parts = [_link("base"), _link("l1"), _link("l2"), _link("tool", 0.1), _link("left", 0.05), _link("right", 0.05)]
    parts += [_link("left_tip", 0.01), _link("right_tip", 0.01)]
    parts += [
        _joint("j1", "revolute", "base", "l1"),
        _joint("j2", "revolute", "l1", "l2", axis="0 1 0"),
        _joint("tool_joint", "fixed", "l2", "tool", xyz="0 0 0.1"),
        _joint("finger_left", "prismatic", "l2", "left", xyz="0 0.02 0.1", axis="0 1 0"),
        _joint("finger_right", "prismatic", "l2", "right", xyz="0 -0.02 0.1", axis="0 -1 0"),
        _joint("left_tip_joint", "fixed", "left", "left_tip", xyz="0 0 0.05"),
        _joint("right_tip_joint", "fixed", "right", "right_tip", xyz="0 0 0.05"),
    ]
    path = tmp_path / "gripper_arm.urdf"
    path.write_text('<robot name="gripper_arm">' + "".join(parts) + "</robot>")
    with pytest.warns(smcpin.errors.ModelWarning, match=r"finger_left, finger_right are locked .* --lock-joints none"):
        locked = smcpin.load_robot(str(path))  # by default its fingers are locked, as an arm's of example-robot-data
    assert (
        locked.end_effector == "tool"
        and locked.nv == 2
        and locked.spec["lock_joints"] == ["finger_left", "finger_right"]
    )
    free = smcpin.load_robot(str(path), lock_joints=[])
    assert free.end_effector == "tool" and free.nv == 4  # fingers moving, deeper and later in the file
    fixed = path.read_text().replace('type="prismatic"', 'type="fixed"')
    (tmp_path / "fixed_fingers.urdf").write_text(fixed)
    assert smcpin.load_robot(str(tmp_path / "fixed_fingers.urdf")).end_effector == "tool"
    model = pin.buildModelFromUrdf(str(path))
    assert smcpin.robot_from_model(model).end_effector == "tool"
    run = tmp_path / "run.json"  # the command line names another frame
    argv = ["simulate", "--robot", str(path), "--end-effector", "l2", "--duration", "0.01", "--json", str(run)]
    assert main(argv) == 0 and '"end_effector": "l2"' in run.read_text()
    import example_robot_data

    kinova = example_robot_data.load("kinova")  # its finger tips are the model's last frames
    assert smcpin.robot_from_model(kinova).end_effector == "j2s6s200_end_effector"
    assert smcpin.load_robot(smcpin.load_robot("kinova").urdf_path).end_effector == "j2s6s200_end_effector"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hand = smcpin.load_robot("allegro_right_hand")  # all fingers: the deepest of them
    assert hand.end_effector.endswith("_tip")


def test_the_default_reference_lies_inside_the_joint_limits(tmp_path):
    """Joints with room move 0.3 (either way); a narrow range moves 0.4 of the way to its
    farther limit: every sample of the default reference is inside the limits. A start
    outside its limits stays the start (the robot's own) and moves 0.3 towards the range; a
    range of no width (lower = upper) is no limit."""
    parts = [_link("base"), _link("l1"), _link("l2"), _link("l3")]
    parts += [
        _joint("wide", "revolute", "base", "l1").replace('lower="-0.04" upper="0.04"', 'lower="-3" upper="3"'),
        _joint("narrow", "revolute", "l1", "l2", axis="0 1 0").replace(
            'lower="-0.04" upper="0.04"', 'lower="-0.2" upper="0.2"'
        ),
        _joint("offset", "revolute", "l2", "l3", axis="0 1 0").replace(
            'lower="-0.04" upper="0.04"', 'lower="0.5" upper="1"'
        ),
    ]
    path = tmp_path / "limited.urdf"
    path.write_text('<robot name="limited">' + "".join(parts) + "</robot>")
    with pytest.warns(smcpin.errors.ModelWarning, match=r"joint offset starts at 0 outside its limits \[0.5, 1\]"):
        robot = smcpin.load_robot(str(path))
    reference = robot.default_reference(2.0)
    assert np.allclose(reference.start, [0.0, 0.0, 0.0]) and np.allclose(reference.end, [0.3, 0.08, 0.3])
    samples = reference.evaluate(np.linspace(0.0, 2.0, 201)).position
    assert np.all(samples[:, :2] >= [-3.0, -0.2]) and np.all(samples[:, :2] <= [3.0, 0.2])
    assert np.all(np.diff(samples[:, 2]) >= 0)  # the joint outside its range only moves towards it
    unlimited = path.read_text().replace('lower="-0.2" upper="0.2"', 'lower="0" upper="0"')
    (tmp_path / "unlimited.urdf").write_text(unlimited)
    with pytest.warns(smcpin.errors.ModelWarning, match="joint offset starts at 0"):
        unlimited_robot = smcpin.load_robot(str(tmp_path / "unlimited.urdf"))
    assert unlimited_robot.default_reference(2.0).end[1] == pytest.approx(-0.3)


def test_a_short_run_moves_as_gently_as_a_full_one():
    """A generic arm's default reference takes half the run; a run under 1 s moves less, so
    its peak acceleration is the 1-s run's (a 0.3 rad quintic in 0.5 s: 5.7735 x 0.3 / 0.25
    = 6.93 rad/s^2) and the move ends inside the run, where it used to take 0.1 s at least
    (a 0.2-s run moved 0.3 rad in 0.1 s, 173 rad/s^2)."""
    robot = smcpin.load_robot("chain-3")
    peak = 10.0 / math.sqrt(3.0) * 0.3 / 0.5**2  # a quintic's peak acceleration: 5.7735 x amplitude / T^2
    for duration in (0.05, 0.2, 0.6, 1.0, 3.0):
        reference = robot.default_reference(duration)
        t = np.linspace(0.0, duration, 4001)
        samples = reference.evaluate(t)
        moved = np.abs(np.asarray(reference.end) - np.asarray(reference.start))
        assert moved == pytest.approx(np.full(3, 0.3 * min(1.0, duration**2)))
        assert np.abs(samples.acceleration).max() <= peak * (1 + 1e-9)
        if duration <= 1.0:
            assert np.abs(samples.acceleration).max() == pytest.approx(peak, rel=1e-3)
        assert np.allclose(samples.position[t >= duration / 2], reference.end)  # holds for the second half
    with pytest.raises(smcpin.InputError, match="duration"):
        robot.default_reference(0.0)


def _mimic_gripper(path, relation: str):
    """A 1-joint arm with two sliding fingers, the right one mimicking the left by
    ``relation`` (the <mimic> element's attributes), written to ``path``."""
    parts = [_link("base"), _link("l1"), _link("left", 0.05), _link("right", 0.05)]
    parts += [
        _joint("j1", "revolute", "base", "l1"),
        _joint("finger_left", "prismatic", "l1", "left", axis="0 1 0"),
        _joint("finger_right", "prismatic", "l1", "right", axis="0 -1 0").replace(
            "</joint>", f'<mimic joint="finger_left" {relation}/></joint>'
        ),
    ]
    path.write_text(f'<robot name="{path.stem}">' + "".join(parts) + "</robot>")
    return path


def test_a_urdfs_mimic_joints_are_coupled_locked_with_their_leader_or_said_to_move_alone(tmp_path):
    """A finger that mimics another: locked with it by default; with the fingers kept and
    mimic=False it moves on its own, which one warning says; --mimic keeps it coupled."""
    from smcpin.errors import ModelWarning

    path = _mimic_gripper(tmp_path / "mimic_gripper.urdf", 'multiplier="1"')
    with pytest.warns(ModelWarning, match="gripper joints finger_left, finger_right are locked"):
        assert smcpin.load_robot(str(path)).nv == 1  # both fingers locked
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        only_leader = smcpin.load_robot(str(path), lock_joints=["finger_left"])  # its follower with it
        assert only_leader.nv == 1 and only_leader.spec["lock_joints"] == ["finger_left", "finger_right"]
    with pytest.warns(ModelWarning, match=r"1 mimic joint\(s\) \(finger_right follows finger_left\) move on their own"):
        assert smcpin.load_robot(str(path), lock_joints=[]).nv == 3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        coupled = smcpin.load_robot(str(path), lock_joints=[], mimic=True)
    assert coupled.nv == 2
    run = tmp_path / "run.json"
    argv = ["simulate", "--robot", str(path), "--lock-joints", "none", "--mimic", "--duration", "0.01"]
    assert main([*argv, "--json", str(run)]) == 0 and '"nv": 2' in run.read_text()
    with pytest.raises(smcpin.InputError, match="example-robot-data robot 'panda' is loaded with them as joints"):
        smcpin.load_robot("panda", mimic=True)  # refused, not ignored


def test_a_locked_mimic_joint_sits_where_its_leader_puts_it(tmp_path):
    """A follower locked with its leader is placed by the file's relation (q = -1 * q_leader
    + 0.01 here), with mimic joints kept (mimic=True) or not: M(q) about the arm's vertical
    axis is its closed form, the links' izz plus each finger's m y^2 at that placement."""
    from smcpin.errors import ModelWarning

    path = _mimic_gripper(tmp_path / "gripper.urdf", 'multiplier="-1" offset="0.01"')
    expected = 3 * 0.01 + 0.05 * (0.03**2 + 0.02**2)  # the left finger at 0.03, the right at -(-0.03) + 0.01
    loads = {
        "independent": {"q_start": np.array([0.0, 0.03, 0.03])},  # the follower's own 0.03 is not used
        "mimic": {"q_start": np.array([0.0, 0.03]), "mimic": True},
    }
    for kind, options in loads.items():
        with pytest.warns(ModelWarning, match="gripper joints finger_left"):
            robot = smcpin.load_urdf(path, lock_joints=None, **options)
        assert robot.nv == 1 and robot.spec["lock_joints"] == ["finger_left", "finger_right"], kind
        M = pin.crba(robot.model, robot.model.createData(), np.zeros(1))
        assert M[0, 0] == pytest.approx(expected, rel=1e-12), kind
    with pytest.raises(smcpin.InputError, match="cannot lock 'finger_right' alone: it is a mimic joint"):
        smcpin.load_urdf(path, lock_joints=["finger_right"], mimic=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert smcpin.load_urdf(path, lock_joints=["finger_right"]).nv == 2  # an independent joint here


def test_a_locked_rotor_arm_keeps_the_rotor_of_its_locked_joint():
    """ferrara2007 with joint2 locked: its rotor (a mimic joint) is locked with it, and the
    1-joint arm's inertia is the full arm's M_11 at that joint's start."""
    full = smcpin.load_robot("ferrara2007")
    locked = smcpin.load_robot("ferrara2007", lock_joints=["joint2"])
    assert locked.nv == 1 and locked.spec["lock_joints"] == ["joint2"]
    q = full.q_start.copy()
    M_full = pin.crba(full.model, full.model.createData(), q)
    M = pin.crba(locked.model, locked.model.createData(), q[:1])
    assert M[0, 0] == pytest.approx(M_full[0, 0], rel=1e-12)
    # the paper's motion is of both joints: the locked arm runs a default reference of its one
    assert not locked.own_reference and locked.default_reference(0.2).dim == 1
    assert smcpin.simulate(locked, "ctm", duration=0.05).status == "completed"


def test_a_prismatic_joints_quantities_are_in_metres(tmp_path, capsys):
    """Each channel has its unit: a prismatic joint's error and position in m, its speed in
    m/s, its force in N, a revolute joint's in rad, rad/s and N m; the table's degrees are
    for the angles only; a saved run keeps the units, and an older file without them loads."""
    from smcpin.plotting import plot_quantity

    parts = [_link("base"), _link("carriage"), _link("arm")]
    parts += [
        _joint("rail", "prismatic", "base", "carriage", axis="1 0 0").replace(
            'lower="-0.04" upper="0.04"', 'lower="-1" upper="1"'
        ),
        _joint("shoulder", "revolute", "carriage", "arm", axis="0 1 0"),
    ]
    path = tmp_path / "gantry.urdf"
    path.write_text('<robot name="gantry">' + "".join(parts) + "</robot>")
    run = smcpin.simulate(str(path), "ctm", duration=0.05)
    assert run.settings["output"]["units"] == ["m", "rad"] and run.settings["output"]["unit"] == "m or rad"
    assert run.channel_units() == ["m", "rad"] and run.metric_unit("error_max") == "m or rad"
    labels = {name: [ax.get_ylabel() for ax in plot_quantity(run, name).axes] for name in ("error", "v", "torque")}
    assert labels == {
        "error": ["rail\n[m]", "shoulder\n[rad]"],
        "v": ["rail\n[m/s]", "shoulder\n[rad/s]"],
        "torque": ["rail\n[N]", "shoulder\n[N m]"],
    }
    assert [ax.get_ylabel() for ax in plot_quantity(run, "command").axes] == ["rail\n[N]", "shoulder\n[N m]"]
    assert run.metric_unit("torque_max") == "N or N m" and run.metric_unit("control_tv") == "(N or N m)/s"
    rail, shoulder = smcpin.size_motors(smcpin.load_robot(str(path)).model)
    assert "(20 N, 1 m/s)" in rail.source and "(20 N m, 1 rad/s)" in shoulder.source
    saved = tmp_path / "run.npz"
    run.save(saved)
    assert smcpin.load_result(saved).channel_units() == ["m", "rad"]
    import json

    with np.load(saved) as stored:  # as an earlier version wrote it: no units
        arrays = {k: stored[k] for k in stored.files}
    meta = json.loads(str(arrays.pop("meta")))
    del meta["settings"]["output"]["units"], meta["settings"]["robot"]["units"]
    older = tmp_path / "older.npz"
    np.savez_compressed(older, **arrays, meta=np.array(json.dumps(meta)))
    assert smcpin.load_result(older).channel_units() == ["m or rad"] * 2
    assert main(["simulate", "--robot", str(path), "--duration", "0.05"]) == 0
    degrees = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("error_max [deg]"))
    assert degrees.split()[2] == "-" and float(degrees.split()[3]) > 0
    lee = smcpin.simulate(str(path), "smc-thm1", duration=0.05)  # a law's signals, one channel per joint
    assert lee.signal_channel_units("tau_D") == ["N", "N m"] and lee.signal_channel_units("s") == ["m/s", "rad/s"]
    assert lee.metric_unit("tau_D_max") == "N or N m" and lee.metric_unit("s_tv") == "(m/s or rad/s)/s"
    assert lee.metric_unit("N") == lee.metric_unit("N_inf") == "m/s^2 or rad/s^2"  # Lee's own, of n
    assert [ax.get_ylabel() for ax in plot_quantity(lee, "tau_D").axes] == ["tau_D[1]\n[N]", "tau_D[2]\n[N m]"]


def test_a_json_report_names_a_users_urdf_by_its_file_and_a_saved_run_keeps_its_path(tmp_path):
    """--json is a report: no folder of the user's in it (the URDF and its mesh folders by
    name); a saved result keeps the path, which play reloads the robot from."""
    import json

    folder = tmp_path / "home" / "someone" / "project"
    meshes = folder / "meshes"
    meshes.mkdir(parents=True)
    path = _mimic_gripper(folder / "arm.urdf", 'multiplier="1"')
    report, saved = tmp_path / "run.json", tmp_path / "run.npz"
    argv = ["simulate", "--robot", str(path), "--package-dir", str(meshes), "--duration", "0.01", "-q"]
    assert main([*argv, "--json", str(report), "--save", str(saved)]) == 0
    text = report.read_text()
    assert str(folder) not in text and str(tmp_path) not in text
    (run,) = json.loads(text)["runs"]
    assert run["settings"]["robot"]["spec"]["path"] == "arm.urdf"
    assert run["settings"]["robot"]["spec"]["package_dirs"] == ["meshes"]
    assert smcpin.load_result(saved).settings["robot"]["spec"]["path"] == str(path.resolve())


def test_sweep_and_matrix_reports_name_a_users_files_by_their_names(tmp_path, capsys, monkeypatch):
    """A sweep's and a matrix's --json (and the matrix's heat map) name the user's URDF and
    reference file without the folders they lie in; the sweep's own folder keeps the paths
    it resumes from."""
    import json

    folder = tmp_path / "home" / "someone" / "project"
    folder.mkdir(parents=True)
    urdf = folder / "arm.urdf"
    urdf.write_bytes(smcpin.load_robot("lee1991").urdf_path.read_bytes())
    reference = folder / "motion.csv"
    reference.write_text("t,q1,q2\n0,0,0\n0.05,0.01,-0.01\n0.1,0.02,-0.02\n")
    out, report = tmp_path / "s", tmp_path / "sweep.json"
    argv = ["sweep", "--robot", str(urdf), "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.1"]
    assert main([*argv, "--reference", f"{reference} degree=3", "--out", str(out), "--json", str(report), "-q"]) == 0
    text = report.read_text()
    assert str(folder) not in text and "home" not in text
    spec = json.loads(text)["spec"]
    assert spec["robot"] == "arm.urdf" and spec["reference"] == "motion.csv degree=3"
    assert str(urdf) in (out / "sweep.json").read_text()  # what a resume checks the file against
    matrix = tmp_path / "matrix.json"
    assert main(["matrix", "--robot", str(urdf), "--controller", "ctm", "--json", str(matrix), "-q"]) == 0
    text = matrix.read_text()
    assert str(folder) not in text and json.loads(text)["robots"] == ["arm.urdf"]
    from smcpin import matrix as matrix_module
    from smcpin import plotting
    from smcpin.matrix import _shown

    drawn = []  # the figures as drawn: the heat map's robots, the sweep's title
    real_save = plotting.save_figure
    monkeypatch.setattr(plotting, "save_figure", lambda fig, path: drawn.append(fig) or real_save(fig, path))
    matrix_module.heat_map(matrix_module.run([str(urdf)], ["ctm"], "nominal"), tmp_path / "m.png")
    assert [t.get_text() for t in drawn[-1].axes[0].get_yticklabels()] == ["arm.urdf"]
    assert main([*argv, "--out", str(tmp_path / "s2"), "-q"]) == 0
    assert drawn[-1].axes[0].get_title().startswith("sweep on arm.urdf:")
    two = {"robots": [str(urdf), "other/arm.urdf", "panda"], "cells": [{"robot": str(urdf)}, {"robot": "panda"}]}
    shown = _shown(two)  # two files of one name: their last folders tell them apart, no more
    assert shown["robots"] == ["project/arm.urdf", "other/arm.urdf", "panda"]
    assert shown["cells"] == [{"robot": "project/arm.urdf"}, {"robot": "panda"}]


def test_a_run_shown_after_its_urdf_changed_says_so(tmp_path):
    """A run records the sha256 of the user's URDF it ran on; showing it after the file was
    edited says so in one warning (the motion is shown on the file as it is now); a file as
    it was, a built-in robot, say nothing."""
    from smcpin.errors import ModelWarning
    from smcpin.viewer import robots_of

    path = tmp_path / "arm.urdf"
    path.write_bytes(smcpin.load_robot("lee1991").urdf_path.read_bytes())
    run = smcpin.simulate(str(path), "ctm", duration=0.02)
    assert len(run.settings["robot"]["sha256"]) == 64
    assert smcpin.simulate("lee1991", "ctm", duration=0.02).settings["robot"]["sha256"] is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robots_of([run])
    path.write_text(path.read_text().replace('value="0.782"', 'value="1.5"', 1))
    with pytest.warns(ModelWarning, match="arm.urdf changed since the run") as caught:
        robots_of([run, run])
    assert len([w for w in caught if w.category is ModelWarning]) == 1  # once for both
    # a robot loaded before its file was edited runs the model it read: its run says that file's
    loaded = smcpin.load_robot(str(path))
    path.write_text(path.read_text().replace('value="1.5"', 'value="2.5"', 1))
    before_edit = smcpin.simulate(loaded, "ctm", duration=0.02)
    assert before_edit.settings["robot"]["sha256"] == loaded.urdf_sha256 != smcpin.load_robot(str(path)).urdf_sha256
    with pytest.warns(ModelWarning, match="changed since the run"):
        robots_of([before_edit])


def test_only_a_grippers_joints_are_locked_by_their_names_words(tmp_path):
    """In a URDF file a joint is a gripper's by a word of its name (finger, gripper, jaw,
    ...; camelCase split), never by a part of a word ("middle", "bearing", "handle"), and
    only where no arm joint is below it; without one, the file loads as written, silently,
    and ends at its last link."""
    parts = [_link("base"), _link("l1"), _link("l2"), _link("l3"), _link("l4", 0.1)]
    parts += [
        _joint("shoulder", "revolute", "base", "l1"),
        _joint("middle", "revolute", "l1", "l2", axis="0 1 0"),
        _joint("wrist_bearing", "revolute", "l2", "l3", axis="0 1 0"),
        _joint("handle", "revolute", "l3", "l4"),
    ]
    path = tmp_path / "words.urdf"
    path.write_text('<robot name="words">' + "".join(parts) + "</robot>")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot = smcpin.load_robot(str(path))
    assert robot.nv == 4 and robot.end_effector == "l4"
    assert smcpin.robot_from_model(pin.buildModelFromUrdf(str(path))).end_effector == "l4"
    # a "gripper" joint with the arm below it is the arm's
    renamed = path.read_text().replace('name="middle"', 'name="gripperMount"')
    (tmp_path / "mount.urdf").write_text(renamed)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert smcpin.load_robot(str(tmp_path / "mount.urdf")).nv == 4
    from smcpin.robots import gripper_joints

    assert gripper_joints(pin.buildModelFromUrdf(str(path))) == []


def test_a_saved_run_is_shown_at_the_end_effector_it_traced():
    """A run's settings name the end effector it traced; showing it rebuilds the robot with
    that frame, even where the robot's default has changed since (an earlier version chose
    another frame)."""
    import dataclasses

    from smcpin.viewer import robots_of

    run = smcpin.simulate("lee1991", "ctm", duration=0.02)
    robot_settings = {**run.settings["robot"], "end_effector": "link2"}
    older = dataclasses.replace(run, settings={**run.settings, "robot": robot_settings})
    assert robots_of([run])[0].end_effector == "tip" and robots_of([older])[0].end_effector == "link2"
