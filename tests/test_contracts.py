"""Contract tests over the registry, and the wall between controllers and the plant."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import smcpin
import smcpin.controllers as controllers
from smcpin.references import ReferenceSamples

ROBOTS = ["lee1991", "ferrara2007", "chain-3", "chain-4-spatial", "panda", "kinova"]
FORBIDDEN = ("smcpin.plant", "smcpin.simulate", "smcpin.uncertainty", "smcpin.cli")
FORBIDDEN_NAMES = (
    "smcpin.Plant",
    "smcpin.PlantOptions",
    "smcpin.simulate",
    "smcpin.true_model",
    "smcpin.nominal_model",
    "smcpin.Uncertainty",
)


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return smcpin.load_robot(request.param)


def _reset(ctrl, robot, q, v):
    nominal = smcpin.NominalModel(robot.model, q_start=robot.q_start)
    if ctrl.command_kind == "voltage":  # a voltage law reads the motors' catalogue data
        nominal.motors = smcpin.size_motors(robot.model)
    ref = robot.default_reference()
    ctrl.reset(nominal, 1e-3, q, v, ref.evaluate(np.arange(10) * 1e-3))
    return ref.evaluate([0.0])


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(controllers.REGISTRY))
def test_every_controller_gives_a_finite_deterministic_command(name, robot):
    rng = np.random.default_rng(7)
    q = robot.q_start.copy()[:, None]  # one rollout column
    v = rng.normal(size=(robot.nv, 1)) * 0.1
    outputs = []
    for _ in range(2):
        ctrl = controllers.make_controller(name)
        s: ReferenceSamples = _reset(ctrl, robot, q, v)
        u = ctrl.compute(0.0, q, v, s.position[0][:, None], s.velocity[0][:, None], s.acceleration[0][:, None])
        assert u.shape == (ctrl.command_dim, 1) == (robot.nv, 1)
        assert np.all(np.isfinite(u))
        for name_, buf in ctrl.signals.items():
            assert buf.ndim == 2 and buf.shape[1] == 1 and np.all(np.isfinite(buf)), name_
        outputs.append(np.array(u))
    np.testing.assert_array_equal(outputs[0], outputs[1])


@pytest.mark.parametrize("name", sorted(controllers.REGISTRY))
def test_every_controller_simulates_on_every_robot(name, robot):
    res = smcpin.simulate(robot, controllers.make_controller(name), duration=0.05, control_dt=1e-3)
    assert res.status == "completed" and res.command.shape == (51, robot.nv)


@pytest.mark.parametrize("name", sorted(controllers.REGISTRY))
def test_every_controller_rejects_bad_shapes_at_reset(name):
    robot = smcpin.load_robot("lee1991")
    nominal = smcpin.NominalModel(robot.model)
    nominal.motors = smcpin.size_motors(robot.model)
    ref = robot.default_reference().evaluate(np.arange(5) * 1e-3)
    ctrl = controllers.make_controller(name)
    with pytest.raises(smcpin.ShapeError, match="q0"):
        ctrl.reset(nominal, 1e-3, np.zeros((3, 1)), np.zeros((2, 1)), ref)
    with pytest.raises(smcpin.ShapeError, match="q0"):  # a vector, not a rollout column
        ctrl.reset(nominal, 1e-3, np.zeros(2), np.zeros((2, 1)), ref)
    with pytest.raises(smcpin.ShapeError, match="v0"):
        ctrl.reset(nominal, 1e-3, np.zeros((2, 1)), np.zeros((1, 1)), ref)
    with pytest.raises(smcpin.InputError, match="finite"):
        ctrl.reset(nominal, 1e-3, np.array([[np.nan], [0.0]]), np.zeros((2, 1)), ref)
    with pytest.raises(smcpin.InputError, match="control period"):
        ctrl.reset(nominal, 0.0, np.zeros((2, 1)), np.zeros((2, 1)), ref)


@pytest.mark.parametrize("name", sorted(controllers.REGISTRY))
def test_every_controller_rejects_a_reference_of_the_wrong_size(name):
    robot = smcpin.load_robot("lee1991")
    with pytest.raises(smcpin.ShapeError, match="reference"):
        smcpin.simulate(robot, name, smcpin.Constant(value=[0.0] * 5), duration=0.01)


def test_registry_entries_are_named_and_documented():
    for name, cls in controllers.REGISTRY.items():
        assert cls.name == name and cls.description
        assert cls.__doc__ and cls.Params.__doc__


def test_no_controller_module_imports_the_plant():
    """Controllers see only nominal information: no import of the plant, simulator or true model."""
    folder = Path(controllers.__file__).parent
    files = sorted(folder.glob("*.py"))
    assert files
    for path in files:
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                module = node.module or ""
                names = [module] + [f"{module}.{alias.name}" for alias in node.names]
            else:
                continue
            for imported in names:
                if imported == "smcpin":  # a bare import: then no attribute access to the plant either
                    used = {
                        f"smcpin.{n.attr}"
                        for n in ast.walk(tree)
                        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == "smcpin"
                    }
                    bad = sorted(u for u in used if u.startswith(FORBIDDEN) or u in FORBIDDEN_NAMES)
                    assert not bad, f"{path.name} uses {bad}"
                assert not imported.startswith(FORBIDDEN), f"{path.name} imports {imported}"
                assert imported not in ("smcpin.Plant", "smcpin.simulate", "smcpin.true_model"), (
                    f"{path.name} imports {imported}"
                )
