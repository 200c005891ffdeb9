"""What a URDF file of the user's says, read as it means it: mimic fingers and rotors,
sub-chains, malformed trees, starts outside the limits, gravity and inertias."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import smcpin
from smcpin.robots import link_joints, rotor_joints
from smcpin.uncertainty import ModelError, nominal_model


def _link(name: str, mass: float = 1.0, inertia: str = 'ixx="0.01" iyy="0.01" izz="0.01"') -> str:
    off = "" if "ixy" in inertia else ' ixy="0" ixz="0" iyz="0"'
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="{mass}"/>'
        f"<inertia {inertia}{off}/></inertial></link>"
    )


def _joint(name: str, kind: str, parent: str, child: str, *, axis: str = "0 1 0", extra: str = "") -> str:
    limit = '<limit lower="-3" upper="3" effort="50" velocity="3"/>' if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0.3"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def _urdf(tmp_path, name: str, parts: list[str]) -> str:
    path = tmp_path / f"{name}.urdf"
    path.write_text(f'<robot name="{name}">' + "".join(parts) + "</robot>")
    return str(path)


def _gripper_arm(tmp_path, finger: str = "prismatic") -> str:
    """A 2-link arm with two fingers, the right mimicking the left (q = -q_left + 0.01)."""
    parts = [_link("base"), _link("l1", 2.0), _link("l2"), _link("lf", 0.05), _link("rf", 0.05)]
    parts += [
        _joint("j1", "revolute", "base", "l1"),
        _joint("j2", "revolute", "l1", "l2"),
        _joint("left_finger_joint", finger, "l2", "lf"),
        _joint(
            "right_finger_joint",
            finger,
            "l2",
            "rf",
            extra='<mimic joint="left_finger_joint" multiplier="-1" offset="0.01"/>',
        ),
    ]
    return _urdf(tmp_path, f"gripper_{finger}", parts)


@pytest.mark.parametrize("finger", ["prismatic", "revolute"])
def test_a_finger_that_mimics_a_finger_is_a_link_not_a_rotor(tmp_path, finger):
    """With mimic=True a gripper's follower finger is no motor rotor: the sized motors keep
    their rotor inertia (tau_max / (200 N^2), as without the mimic joint), and a mass error
    scales both fingers' inertia."""
    path = _gripper_arm(tmp_path, finger)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the follower moving on its own, without mimic
        coupled = smcpin.load_urdf(path, lock_joints=[], mimic=True)
        independent = smcpin.load_urdf(path, lock_joints=[])
    model = coupled.model
    assert coupled.nv == 3 and rotor_joints(model) == []
    assert [model.names[j] for j in link_joints(model)] == ["j1", "j2", "left_finger_joint", "right_finger_joint"]
    sized = [m.rotor_inertia for m in smcpin.size_motors(model)]
    assert sized == pytest.approx([50 / (200 * 100**2), 50 / (200 * 100**2), 50 / (200 * 100**2)], rel=1e-12)
    assert sized == [m.rotor_inertia for m in smcpin.size_motors(independent.model)][:3]
    nominal = nominal_model(model, ModelError(mass=0.5))
    for name in ("left_finger_joint", "right_finger_joint"):
        j = model.getJointId(name)
        assert nominal.inertias[j].mass == pytest.approx(0.5 * 0.05, rel=1e-12), name


def test_the_rotors_of_ferrara2007_are_still_rotors(ferrara):
    """Its mimic rotor joints (revolute, ending their branch, following arm joints) are
    rotors: no per-link error, and sized motors without rotor inertia (the URDF has it)."""
    model = ferrara.model
    assert sorted(model.names[j] for j in rotor_joints(model)) == ["motor1_rotor_joint", "motor2_rotor_joint"]
    assert [model.names[j] for j in link_joints(model)] == ["joint1", "joint2"]
    assert [m.rotor_inertia for m in smcpin.size_motors(model)] == [0.0, 0.0]


def test_only_the_joint_a_modelled_rotor_follows_gets_a_motor_without_rotor_inertia(tmp_path):
    """An arm whose URDF models the rotor of its first joint only: the second joint's sized
    motor has its rotor inertia."""
    robot = smcpin.load_urdf(_one_rotor_arm(tmp_path), mimic=True)
    assert [robot.model.names[j] for j in rotor_joints(robot.model)] == ["rotor1_joint"]
    assert [m.rotor_inertia for m in smcpin.size_motors(robot.model)] == [0.0, pytest.approx(50 / (200 * 100**2))]


def _one_rotor_arm(tmp_path, multiplier: float = 50.0, centre: str = "0 0 0") -> str:
    """A 2-link arm whose URDF models the rotor of its first joint: a body turned by a mimic
    joint ``multiplier`` times as fast as the joint, its centre of mass at ``centre`` (on the
    axis y by default, as a rotor's is)."""
    rotor = (
        f'<link name="rotor1"><inertial><origin xyz="{centre}"/><mass value="0.5"/>'
        '<inertia ixx="0.001" iyy="0.002" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )
    parts = [_link("base"), _link("l1"), _link("l2"), rotor]
    parts += [
        _joint("j1", "revolute", "base", "l1"),
        _joint("j2", "revolute", "l1", "l2"),
        _joint("rotor1_joint", "revolute", "base", "rotor1", extra=f'<mimic joint="j1" multiplier="{multiplier:g}"/>'),
    ]
    return _urdf(tmp_path, "one_rotor", parts)


@pytest.mark.parametrize(
    ("multiplier", "centre", "rotor"),
    [
        (50.0, "0 0 0", True),
        (-50.0, "0 0.2 0", True),  # along its axis: still balanced
        (1.0, "0 0 0", False),  # as fast as its joint: no gear, a body the link carries
        (0.5, "0 0 0", False),
        (50.0, "0 0 0.1", False),  # its centre off the axis: a coupled link, not a rotor
    ],
)
def test_a_mimic_body_is_a_rotor_only_when_geared_and_balanced(tmp_path, multiplier, centre, rotor):
    """A rotor turns faster than its joint (a multiplier above 1 in size) about its centre
    of mass. A mimic body that ends its branch, with no gripper word in its name, but turns
    no faster than its joint or off its centre of mass is a link (a mass error scales it,
    and the sized motor of its joint keeps its rotor inertia)."""
    model = smcpin.load_urdf(_one_rotor_arm(tmp_path, multiplier, centre), mimic=True).model
    assert (rotor_joints(model) == [model.getJointId("rotor1_joint")]) is rotor
    assert ("rotor1_joint" in [model.names[j] for j in link_joints(model)]) is not rotor
    inertia = smcpin.size_motors(model)[0].rotor_inertia
    assert inertia == (0.0 if rotor else pytest.approx(50 / (200 * 100**2)))


def _tree(tmp_path) -> str:
    """A trunk ``tj`` and two branches, ``laj -> lbj`` and ``raj -> rbj``."""
    parts = [_link(n) for n in ("base", "trunk", "la", "lb", "ra", "rb")]
    parts += [_joint("tj", "revolute", "base", "trunk", axis="0 0 1")]
    parts += [
        _joint(f"{b}{k}j", "revolute", parent, f"{b}{k}")
        for b in "lr"
        for k, parent in (("a", "trunk"), ("b", f"{b}a"))
    ]
    return _urdf(tmp_path, "tree", parts)


def test_a_chain_runs_down_one_branch_and_a_base_on_another_is_refused(tmp_path, capsys):
    """``chain=(base, tip)`` keeps the joints from ``base`` down to ``tip``; a ``base`` on
    another branch than ``tip`` (no joint of it carries ``tip``) is one InputError, from
    Python, the command line and the NAME@BASE:TIP form of an example-robot-data robot."""
    from smcpin.cli import main

    path = _tree(tmp_path)
    assert smcpin.load_robot(path, chain=("trunk", "rb")).joint_names == ["raj", "rbj"]
    assert smcpin.load_robot(path, chain=("base", "lb")).joint_names == ["tj", "laj", "lbj"]
    for base in ("la", "lb"):
        with pytest.raises(smcpin.InputError, match=f"frame 'rb' is not below frame '{base}': they are on different"):
            smcpin.load_robot(path, chain=(base, "rb"))
    with pytest.raises(smcpin.InputError, match="frame 'ra' is not below frame 'rb': no joint between them"):
        smcpin.load_robot(path, chain=("rb", "ra"))
    assert main(["simulate", "--robot", path, "--chain", "la:rb", "--duration", "0.01"]) == 2
    err = capsys.readouterr().err.strip()
    assert "frame 'rb' is not below frame 'la'" in err and len(err.splitlines()) == 1
    with pytest.raises(smcpin.InputError, match="'panda_rightfinger' is not below frame 'panda_leftfinger'"):
        smcpin.load_robot("panda@panda_leftfinger:panda_rightfinger")


def _limited(tmp_path, limits: dict[str, tuple[float, float]], kinds: dict[str, str] | None = None) -> str:
    names = list(limits)
    parts = [_link("base")] + [_link(f"l{k}") for k in range(len(names))]
    for k, name in enumerate(names):
        joint = _joint(name, (kinds or {}).get(name, "revolute"), "base" if k == 0 else f"l{k - 1}", f"l{k}")
        lo, hi = limits[name]
        parts.append(joint.replace('lower="-3" upper="3"', f'lower="{lo}" upper="{hi}"'))
    return _urdf(tmp_path, "limited", parts)


def test_a_start_outside_the_limits_is_said_once_and_its_reference_ends_inside_them(tmp_path):
    """A joint starting at 0 below its range [0.05, 0.25]: one ModelWarning at load naming
    it, none when references are built; its default reference moves towards the range and
    stops at the range's middle, 0.15, where 0.3 would cross the range and leave it (it
    moves 0.3 where the middle is farther); a posture in another turn of a revolute joint's
    range, as example-robot-data's Kinova's, says nothing."""
    path = _limited(tmp_path, {"wj1": (-0.1, 0.1), "wj2": (0.05, 0.25), "far": (1.0, 1.2)})
    with pytest.warns(smcpin.errors.ModelWarning) as caught:
        robot = smcpin.load_urdf(path)
    said = [str(w.message) for w in caught if w.category is smcpin.errors.ModelWarning]
    assert len(said) == 1 and said[0].startswith(
        "limited.urdf: joint wj2 starts at 0 outside its limits [0.05, 0.25]; "
        "joint far starts at 0 outside its limits [1, 1.2]"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reference = robot.default_reference(2.0)
        robot.default_reference(1.0)
    assert reference.end == pytest.approx([0.04, 0.15, 0.3], rel=1e-12)
    samples = reference.evaluate(np.linspace(0.0, 2.0, 201)).position
    assert np.all(samples[:, :2] >= [-0.1, 0.0]) and np.all(samples[:, :2] <= [0.1, 0.25])
    turned = _limited(tmp_path, {"j1": (0.5, 6.0), "slide": (0.1, 0.2)}, {"slide": "prismatic"})
    with pytest.warns(smcpin.errors.ModelWarning) as caught:  # -pi/2 is 3 pi/2 (inside) a turn on
        smcpin.load_urdf(turned, q_start=np.array([-np.pi / 2, 0.0]))
    said = [str(w.message) for w in caught if w.category is smcpin.errors.ModelWarning]
    assert len(said) == 1 and "joint j1" not in said[0] and "joint slide starts at 0 outside" in said[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        smcpin.load_robot("kinova")


@pytest.mark.parametrize("gravity", [float("nan"), float("inf"), -float("inf"), "heavy"])
def test_gravity_that_is_not_a_finite_number_is_refused_at_load(tmp_path, gravity):
    """One InputError when the robot is loaded (a URDF file, a bundled robot, an
    example-robot-data arm), not a divergence later."""
    path = _gripper_arm(tmp_path)
    for load in (
        lambda: smcpin.load_urdf(path, gravity=gravity),
        lambda: smcpin.load_robot(path, gravity=gravity),
        lambda: smcpin.load_robot("lee1991", gravity=gravity),
        lambda: smcpin.load_robot("ur5", gravity=gravity),
    ):
        with pytest.raises(smcpin.InputError, match="gravity must be") as info:
            load()
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kind", "parent", "said"),
    [
        ("planar", "base", "joint 'odd' is a planar joint (3 degrees of freedom in a plane, a moving base)"),
        ("floating", "base", "joint 'odd' is a floating joint (6 degrees of freedom, a moving base)"),
        ("floating", "l1", "joint 'odd' is a floating joint (6 degrees of freedom, after joint 'j1')"),
    ],
)
def test_a_planar_or_floating_joint_is_named_for_what_it_is(tmp_path, kind, parent, said):
    """A planar joint, and a floating joint in the middle of the arm, are not called a
    floating base: the message says what the joint is, and which joints smcpin simulates."""
    parts = [_link("base"), _link("l1"), _link("l2")]
    if parent == "base":
        parts += [_joint("odd", kind, "base", "l1"), _joint("j1", "revolute", "l1", "l2")]
    else:
        parts += [_joint("j1", "revolute", "base", "l1"), _joint("odd", kind, "l1", "l2")]
    with pytest.raises(smcpin.URDFError) as info:
        smcpin.load_urdf(_urdf(tmp_path, f"{kind}_{parent}", parts))
    message = str(info.value)
    assert f"{said}; smcpin simulates fixed-base arms of revolute, continuous and prismatic joints" in message
    assert "floating base" not in message and "\n" not in message


def test_a_continuous_joints_pair_off_the_unit_circle_is_refused_and_1_0_is_no_rotation(tmp_path, capsys):
    """q0 with (cos, sin) per continuous joint: (1, 0) is the angle 0, a pair near the
    circle is normalised, and (0, 0) is refused (it is no angle), saying that (1, 0) is no
    rotation; in Python and on the command line."""
    from smcpin.cli import main
    from smcpin.robots import initial_configuration, joint_coordinates

    parts = [_link("base"), _link("l1"), _link("l2")]
    parts += [_joint("spin", "continuous", "base", "l1", axis="0 0 1"), _joint("j2", "revolute", "l1", "l2")]
    path = _urdf(tmp_path, "spinner", parts)
    model = smcpin.load_urdf(path).model
    assert model.nq == 3 and model.nv == 2
    assert joint_coordinates(model, initial_configuration(model, [1.0, 0.0, 0.2])) == pytest.approx([0.0, 0.2])
    q = initial_configuration(model, [0.0, 1.005, 0.2])
    assert q[:2] == pytest.approx([0.0, 1.0]) and joint_coordinates(model, q)[0] == pytest.approx(np.pi / 2)
    with pytest.raises(
        smcpin.InputError, match=r"got \[0.0, 0.0\] \(norm 0\), a pair on the unit circle \(\(1, 0\) is"
    ):
        initial_configuration(model, [0.0, 0.0, 0.2])
    assert main(["simulate", "--robot", path, "--q0=0,0,0.2", "--duration", "0.01"]) == 2
    err = capsys.readouterr().err.strip()
    assert "(1, 0) is no rotation" in err and len(err.splitlines()) == 1
    assert "``(1, 0)`` is no rotation" in initial_configuration.__doc__


def test_a_links_inertia_that_no_rigid_body_has_is_said_once_naming_the_link(tmp_path):
    """Principal moments breaking I1 + I2 >= I3: the block [[a, b], [b, a]] has the moments
    a - b and a + b, so ixx = iyy = 0.05, ixy = 0.049, izz = 0.002 has 0.001, 0.002 and
    0.099 (0.003 < 0.099): one ModelWarning naming the link and its moments; a breach within
    1e-6 of the trace (a CAD export's rounding), a body that meets it, and an inertia about
    one axis only (ferrara2007's rotors) say nothing; a fixed link welded to the base is
    not read."""
    rotated = 'ixx="0.05" iyy="0.05" izz="0.002" ixy="0.049" ixz="0" iyz="0"'
    moments = np.linalg.eigvalsh([[0.05, 0.049, 0], [0.049, 0.05, 0], [0, 0, 0.002]])
    assert moments == pytest.approx([0.05 - 0.049, 0.002, 0.05 + 0.049], rel=1e-9)  # the closed form

    def arm(name: str, inertia: str, welded: str = 'ixx="0.01" iyy="0.01" izz="0.01"') -> str:
        parts = [_link("base"), _link("l1"), _link("l2", inertia=inertia), _link("plate", inertia=welded)]
        parts += [_joint("j1", "revolute", "base", "l1"), _joint("j2", "revolute", "l1", "l2")]
        parts += [_joint("plate_joint", "fixed", "base", "plate")]
        return _urdf(tmp_path, name, parts)

    with pytest.warns(smcpin.errors.ModelWarning) as caught:
        smcpin.load_urdf(arm("rotated", rotated))
    said = [str(w.message) for w in caught if w.category is smcpin.errors.ModelWarning]
    assert said == [
        "rotated.urdf: link 'l2' (0.001, 0.002, 0.099) has principal moments of inertia that no rigid body has "
        "(I1 + I2 < I3); it simulates as the file says"
    ]
    with pytest.warns(smcpin.errors.ModelWarning, match="'l2' \\(0.01, 0.01, 0.02\\) has principal moments"):
        smcpin.load_urdf(arm("beyond", 'ixx="0.01" iyy="0.01" izz="0.0200002"'))  # 5e-6 of the trace
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        smcpin.load_urdf(arm("rounded", 'ixx="0.01" iyy="0.01" izz="0.02000002"'))  # 5e-7 of the trace
        smcpin.load_urdf(arm("body", 'ixx="0.05" iyy="0.05" izz="0.05" ixy="0.01" ixz="0" iyz="0"'))
        smcpin.load_urdf(arm("welded", 'ixx="0.01" iyy="0.01" izz="0.01"', welded='ixx="0.001" iyy="0.001" izz="0.1"'))
        smcpin.load_robot("ferrara2007")


def test_a_urdf_whose_path_is_not_utf8_is_one_line(tmp_path, capsys):
    """Pinocchio and the XML parser take a file name as UTF-8 text: a name with a byte that
    is not (``arm\\xff.urdf``, made on a system with another encoding) is refused in one line
    showing the byte, not a UnicodeEncodeError traceback."""
    import os

    from smcpin.cli import main

    name = os.fsdecode(b"arm\xff.urdf")
    path = tmp_path / name
    path.write_bytes(smcpin.load_robot("lee1991").urdf_path.read_bytes())
    with pytest.raises(smcpin.errors.URDFError, match=r"arm\\xff\.urdf: the path is not UTF-8 text"):
        smcpin.load_robot(str(path))
    assert main(["simulate", "--robot", str(path), "--duration", "0.02"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not UTF-8 text" in err[0] and "Traceback" not in err[0]
