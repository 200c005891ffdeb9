"""smcpin: robust tracking control of robot manipulators on Pinocchio.

Load an arm (:func:`load_robot`), pick a controller from :mod:`smcpin.controllers`, and
:func:`simulate` it against the true plant (or :func:`simulate_many` rollouts together),
with payloads and model errors the controller does not know about.
"""

from __future__ import annotations

__version__ = "0.1.0"


from smcpin import _checkout  # noqa: F401  (in a source checkout: finds smcpin.controllers)
from smcpin.actuators import DCMotor, DCMotors, IdealTorque, load_motor_table, size_motors
from smcpin.bounds import Bounds, default_bounds
from smcpin.errors import (
    GainError,
    InputError,
    ShapeError,
    SimulationDiverged,
    SimulationError,
    SmcpinError,
    UnknownNameError,
    URDFError,
)
from smcpin.loads import RampLoad, StepLoad
from smcpin.nominal import NominalModel
from smcpin.plant import Plant, PlantOptions
from smcpin.random_arms import random_arm
from smcpin.references import (
    Constant,
    CosineRiseHold,
    CriticallyDampedExponential,
    Cycloidal,
    Quintic,
    Reference,
    Sinusoid,
    Tabulated,
    load_reference,
    parse_reference,
    waypoints,
)
from smcpin.result import Result, load_result
from smcpin.robots import Robot, list_robots, load_robot, load_urdf, make_chain, robot_from_model
from smcpin.simulate import simulate, simulate_many
from smcpin.uncertainty import ModelError, Payload, Uncertainty, nominal_model, true_model

__all__ = [
    "Bounds",
    "Constant",
    "CosineRiseHold",
    "CriticallyDampedExponential",
    "Cycloidal",
    "DCMotor",
    "DCMotors",
    "GainError",
    "IdealTorque",
    "InputError",
    "ModelError",
    "NominalModel",
    "Payload",
    "Plant",
    "PlantOptions",
    "Quintic",
    "RampLoad",
    "Reference",
    "Result",
    "Robot",
    "ShapeError",
    "SimulationDiverged",
    "SimulationError",
    "Sinusoid",
    "SmcpinError",
    "StepLoad",
    "Tabulated",
    "URDFError",
    "Uncertainty",
    "UnknownNameError",
    "__version__",
    "default_bounds",
    "list_robots",
    "load_motor_table",
    "load_reference",
    "load_result",
    "load_robot",
    "load_urdf",
    "make_chain",
    "nominal_model",
    "parse_reference",
    "random_arm",
    "robot_from_model",
    "simulate",
    "simulate_many",
    "size_motors",
    "true_model",
    "waypoints",
]
