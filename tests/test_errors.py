"""Every bad input gets a clear error naming the problem and what was expected."""

from __future__ import annotations

import numpy as np
import pytest

import smcpin
from smcpin.controllers import make_controller
from smcpin.plant import PlantOptions

_LINKS = "".join(
    f'<link name="{n}"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
    "</inertial></link>"
    for n in "abc"
)


def _j(name: str, parent: str, child: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/>'
        '<limit effort="1" velocity="1" lower="-1" upper="1"/></joint>'
    )


MALFORMED = {
    "not xml": "this is not a URDF <robot",
    "missing link": """<robot name="r"><link name="a"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="ghost"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "bad number": """<robot name="r"><link name="a"/><link name="b"><inertial><mass value="heavy"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "no joint": """<robot name="r"><link name="a"/></robot>""",
    "negative mass": """<robot name="r"><link name="a"/><link name="b"><inertial><mass value="-1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "indefinite inertia": """<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="-1" iyz="0" izz="1"/></inertial></link>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "zero axis": """<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "massless moving link": """<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "two roots": """<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
        <joint name="k" type="revolute"><parent link="c"/><child link="d"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>""",
    "joint on one link": f"""<robot name="r"><link name="base"/>{_LINKS}
        {_j("j1", "base", "a")}{_j("j2", "b", "b")}</robot>""",
    "link of two joints": f"""<robot name="r"><link name="base"/>{_LINKS}
        {_j("j1", "base", "a")}{_j("j2", "a", "b")}{_j("j3", "b", "c")}{_j("j4", "a", "c")}</robot>""",
    "loop to the root's child": f"""<robot name="r"><link name="base"/>{_LINKS}
        {_j("j1", "base", "a")}{_j("j2", "a", "b")}{_j("j3", "b", "a")}</robot>""",
    "cycle off the root": f"""<robot name="r"><link name="base"/>{_LINKS}
        {_j("j1", "base", "a")}{_j("j2", "b", "c")}{_j("j3", "c", "b")}</robot>""",
}
EXPECTED = {
    "not xml": "not well-formed XML",
    "missing link": "child link 'ghost', which is not defined",
    "bad number": "malformed URDF",
    "no joint": "no movable joint",
    "negative mass": "has mass -1.0, expected >= 0",
    "indefinite inertia": "not positive semi-definite",
    "zero axis": "joint 'j' has a zero axis",
    "massless moving link": "mass matrix is singular",
    "two roots": "expected one root link",
    "joint on one link": "joint 'j2' has link 'b' as both parent and child",
    "link of two joints": "link 'c' is the child of two joints, 'j3' and 'j4' (a closed loop; smcpin simulates trees)",
    "loop to the root's child": "link 'a' is the child of two joints, 'j1' and 'j3'",
    "cycle off the root": "joints 'j2', 'j3' form a cycle (link 'b' hangs below itself, not from the root 'base'",
}


def test_unknown_robot_lists_the_choices():
    with pytest.raises(smcpin.UnknownNameError, match=r"unknown robot 'pandaa'.*panda"):
        smcpin.load_robot("pandaa")


def test_missing_urdf_file(tmp_path):
    with pytest.raises(smcpin.URDFError, match="URDF file not found"):
        smcpin.load_robot(str(tmp_path / "arm.urdf"))


@pytest.mark.parametrize("kind", sorted(MALFORMED))
def test_malformed_urdf(tmp_path, kind):
    path = tmp_path / "bad.urdf"
    path.write_text(MALFORMED[kind])
    with pytest.raises(smcpin.URDFError) as info:
        smcpin.load_robot(str(path))
    assert EXPECTED[kind] in str(info.value) and "\n" not in str(info.value)


def test_missing_mesh_is_a_warning_for_simulation(tmp_path):
    text = (
        (smcpin.robots.robots_dir() / "lee1991.urdf")
        .read_text()
        .replace(
            '<geometry><box size="0.06 0.06 0.06"/></geometry>',
            '<geometry><mesh filename="package://nowhere/base.stl"/></geometry>',
        )
    )
    path = tmp_path / "lee_mesh.urdf"
    path.write_text(text)
    from smcpin.errors import GeometryWarning

    with pytest.warns(GeometryWarning, match="cannot load the geometry") as caught:
        robot = smcpin.load_robot(str(path))
    assert len(caught) == 1 and "\n" not in str(caught[0].message) and len(str(caught[0].message)) < 400
    assert robot.geometry_error
    assert smcpin.simulate(robot, "ctm", duration=0.01).status == "completed"


def test_locking_is_checked():
    with pytest.raises(smcpin.InputError, match="without a movable joint"):
        smcpin.load_robot("lee1991", lock_joints=["joint1", "joint2"])
    with pytest.raises(smcpin.InputError, match="cannot lock 'motor1_rotor_joint' alone: it is a mimic joint"):
        smcpin.load_robot("ferrara2007", lock_joints=["motor1_rotor_joint"])
    locked = smcpin.load_robot("lee1991", lock_joints=["joint2"])
    assert locked.nv == 1 and locked.joint_names == ["joint1"]


def test_unknown_controller_and_parameter():
    with pytest.raises(smcpin.UnknownNameError, match=r"unknown controller 'pid'.*ctm"):
        make_controller("pid")
    with pytest.raises(smcpin.InputError, match="no parameter Kd; expected: Kp, Kv"):
        make_controller("ctm", Kd=1.0)


@pytest.mark.parametrize(
    ("gains", "message"),
    [
        ({"Kp": -400.0}, "Kp must be positive"),
        ({"Kv": 0.0}, "Kv must be positive"),
        ({"Kp": float("nan")}, "Kp must be finite"),
        ({"Kv": float("inf")}, "Kv must be finite"),
        ({"Kp": "strong"}, "Kp must be numeric"),
        ({"Kp": [[1.0, 2.0], [2.0, 1.0]]}, "Kp must be positive"),
    ],
)
def test_bad_gains(gains, message):
    with pytest.raises(smcpin.GainError, match=message):
        make_controller("ctm", **gains)


def test_gain_of_the_wrong_shape_for_the_robot(lee):
    with pytest.raises(smcpin.GainError, match=r"Kp has shape \(3,\), expected a scalar, \(2,\) or \(2, 2\)"):
        smcpin.simulate(lee, make_controller("ctm", Kp=[400.0, 400.0, 400.0]), duration=0.01)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"q0": [0.0, 0.0, 0.0]}, smcpin.ShapeError, r"q0 has shape \(3,\), expected \(2,\)"),
        ({"v0": [0.0]}, smcpin.ShapeError, r"v0 has shape \(1,\), expected \(2,\)"),
        ({"reference": smcpin.Constant(value=[0.0, 0.0, 0.0])}, smcpin.ShapeError, "reference"),
        ({"duration": -1.0}, smcpin.InputError, "duration must be positive"),
        ({"duration": float("nan")}, smcpin.InputError, "duration must be finite"),
        ({"duration": 0.0105}, smcpin.InputError, "multiple of the control period"),
        ({"control_dt": 0.0}, smcpin.InputError, "control_dt must be positive"),
        ({"delay": 0.0015}, smcpin.InputError, "delay = 0.0015 s must be a positive multiple"),
        ({"plant": PlantOptions(sim_dt=3e-4)}, smcpin.InputError, "must divide the control period"),
        ({"q0": [np.nan, 0.0]}, smcpin.InputError, "q0 must be finite"),
        ({"plant": {"integrator": "euler"}}, smcpin.InputError, r"plant must be smcpin.PlantOptions .* got dict"),
        ({"plant": "euler"}, smcpin.InputError, r"plant must be smcpin.PlantOptions .* got str"),
        ({"controller": 3}, smcpin.InputError, r"controller must be a smcpin.controllers.Controller, .* got int"),
        ({"controller": make_controller}, smcpin.InputError, r"controller must be .* got function"),
    ],
)
def test_bad_simulation_arguments(lee, kwargs, error, message):
    controller = kwargs.pop("controller", "ctm")
    with pytest.raises(error, match=message):
        smcpin.simulate(lee, controller, **{"duration": 0.1, **kwargs})


def test_a_laws_class_and_any_iterable_of_rollouts_are_taken(lee):
    """A law's class runs with its default gains, like its name; rollouts may come from any
    iterable (a generator), one uncertainty and plant options each."""
    from smcpin.controllers import ComputedTorque

    by_class = smcpin.simulate(lee, ComputedTorque, duration=0.02)
    assert by_class == smcpin.simulate(lee, "ctm", duration=0.02)
    plants = (PlantOptions(damping=d) for d in (0.0, 2.0))
    runs = smcpin.simulate_many(lee, "ctm", uncertainties=(None for _ in range(2)), plant=plants, duration=0.02)
    assert [r.settings["plant"]["damping"] for r in runs] == [0.0, 2.0]
    with pytest.raises(smcpin.InputError, match="payload frame must be a frame's name"):
        smcpin.Payload(1.0, 3)


def test_bad_plant_options():
    with pytest.raises(
        smcpin.InputError, match=r"unknown integrator 'verlet'; expected one of auto, rk4, rosenbrock, euler"
    ):
        PlantOptions(integrator="verlet")
    with pytest.raises(smcpin.InputError, match="noise_q must be non-negative"):
        PlantOptions(noise_q=-1.0)
    with pytest.raises(smcpin.InputError, match="extra damping must be finite and >= 0"):
        PlantOptions(damping=-0.1)


def test_lock_unknown_joint():
    with pytest.raises(smcpin.UnknownNameError, match="unknown joint 'finger'"):
        smcpin.load_robot("panda", lock_joints=["finger"])


def test_bad_chain_parameters():
    with pytest.raises(smcpin.InputError, match="n >= 1"):
        smcpin.make_chain(0)
    with pytest.raises(smcpin.InputError, match="positive"):
        smcpin.make_chain(3, masses=[1.0, -1.0, 1.0])
    with pytest.raises(smcpin.ShapeError, match="lengths"):
        smcpin.make_chain(3, lengths=[0.1, 0.2])


def test_errors_share_the_root_and_the_builtins():
    assert issubclass(smcpin.ShapeError, ValueError) and issubclass(smcpin.ShapeError, smcpin.SmcpinError)
    assert issubclass(smcpin.UnknownNameError, LookupError)
    assert issubclass(smcpin.SimulationDiverged, RuntimeError)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: smcpin.StepLoad(value="x"), "a load torque must be numeric, got 'x'"),
        (lambda: smcpin.RampLoad(value=[1, "x"]), "a load torque must be numeric"),
        (lambda: smcpin.Quintic(end="a"), "end must be numeric, got 'a'"),
        (lambda: smcpin.Sinusoid(amplitude=["a"] * 1000), r"amplitude must be numeric, got \['a', .*\.\.\.$"),
        (lambda: smcpin.ModelError(mass="x"), "mass error must be numeric"),
        (lambda: smcpin.make_chain("3"), "make_chain takes a number of links or a ChainSpec, got str"),
        (lambda: smcpin.true_model("lee1991"), r"true_model takes a pinocchio.Model \(a Robot's .model\), got str"),
        (lambda: smcpin.nominal_model(3), "nominal_model takes a pinocchio.Model"),
    ],
)
def test_values_of_the_wrong_type_are_one_short_line_naming_the_parameter(make, message):
    with pytest.raises(smcpin.InputError, match=message) as caught:
        make()
    assert len(str(caught.value)) < 200 and "\n" not in str(caught.value)


def test_text_for_a_users_numeric_gain_is_one_line_naming_it():
    """The command line passes a value that is not numbers as text (for named choices):
    a gain whose default is numbers refuses it by name, for a user's law as for ours, and a
    named choice still passes."""
    import dataclasses

    from smcpin.controllers import Controller, ControllerParams

    @dataclasses.dataclass(frozen=True)
    class MineParams(ControllerParams):
        Kp: float = 10.0
        mode: str = "plain"

    class Mine(Controller):
        name = "mine-for-the-test"
        Params = MineParams

        def setup(self, nominal, q0, v0, reference):  # pragma: no cover - never reached
            pass

        def compute(self, t, q, v, r, rd, rdd):  # pragma: no cover
            return 0.0 * v

    with pytest.raises(
        smcpin.InputError, match=r"'mine-for-the-test': gain Kp must be numeric \(default 10.0\), got 'abc'"
    ):
        Mine(Kp="abc")
    assert Mine(mode="other").params.mode == "other" and Mine(Kp=3).params.Kp == 3


def test_a_law_that_raises_is_one_line_saying_where():
    """A law's own exception stops the run in one line that names the exception and the
    law's file, line and function (by file name: no folder of the user's), the exception
    kept as the cause."""
    from smcpin.controllers import Controller, ControllerParams

    class Raising(Controller):
        name = "raising-for-the-test"
        Params = ControllerParams

        def setup(self, nominal, q0, v0, reference):
            pass

        def compute(self, t, q, v, r, rd, rdd):
            if t > 0.004:
                return [][0]  # an IndexError in the user's code
            return 0.0 * v

    with pytest.raises(smcpin.SimulationError) as caught:
        smcpin.simulate("lee1991", Raising(), duration=0.01)
    message = str(caught.value)
    assert message.startswith("simulation failed at t = 0.005 s: IndexError: list index out of range")
    assert message.endswith(" in compute)") and "(test_errors.py:" in message and "/" not in message.split("(")[-1]
    assert isinstance(caught.value.__cause__, IndexError) and len(caught.value.result.time) == 5
