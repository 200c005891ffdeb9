"""Actuators: what turns the controller's command into joint torque.

- :class:`IdealTorque` (the default): the command is the joint torque (saturated at the
  URDF effort limits by the plant).
- :class:`DCMotors`: one armature-controlled DC motor and gear per joint (Jezernik, Curk &
  Harnik 1994, eq. 7). The command is the armature voltage ``u`` (clipped at the voltage
  limit); the state is the armature current ``i``, integrated together with the mechanical
  state:

  .. math::
      L \\, di/dt = u - R i - K_e N \\dot q, \\qquad \\tau = N K_m i

  with ``N`` the gear ratio (motor speed ``N qd``). The rotor's inertia reflected through
  the gear, ``N^2 J_rotor``, is added to the joint as Pinocchio's ``armature`` (on the true
  and on the nominal model: it is catalogue data) unless the URDF already models the rotor
  (leave ``rotor_inertia`` at 0 then, e.g. for mimic rotor joints:
  :func:`smcpin.robots.rotor_joints`). The plant measures the current.

Motor data come as one :class:`DCMotor` per joint, in code or from a JSON table (a list of
objects with the field names of :class:`DCMotor`, or ``{"motors": [...]}``), see
:func:`load_motor_table`; :func:`size_motors` picks motors for any URDF from its effort and
velocity limits.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from smcpin._io import read_json
from smcpin._validate import finite_float
from smcpin.errors import InputError, ShapeError, UnknownNameError

FloatArray = NDArray[np.float64]

ACTUATORS = ("torque", "dc-motor")


@dataclass(frozen=True)
class DCMotor:
    """One joint's armature-controlled DC motor and gear (values at the motor shaft)."""

    resistance: float  # R [ohm] armature resistance
    inductance: float  # L [H] armature inductance
    torque_constant: float  # K_m [N m / A]
    back_emf: float  # K_e [V s / rad]
    voltage_limit: float  # U [V]: the converter's supply, |u| <= U
    gear: float = 1.0  # N: joint torque = N K_m i, motor speed = N qd
    rotor_inertia: float = 0.0  # J_rotor [kg m^2] at the motor shaft; the joint sees N^2 J_rotor
    name: str = ""  # e.g. the catalogue part
    source: str = ""  # where the numbers come from

    def __post_init__(self) -> None:
        for f in ("resistance", "inductance", "torque_constant", "back_emf", "voltage_limit", "gear"):
            object.__setattr__(self, f, finite_float(f"motor {f}", getattr(self, f), positive=True))
        if not math.isfinite(1.0 / self.inductance):  # the current's equation divides by it
            raise InputError(f"motor inductance must be a number whose inverse is finite, got {self.inductance!r}")
        object.__setattr__(
            self, "rotor_inertia", finite_float("motor rotor_inertia", self.rotor_inertia, nonnegative=True)
        )

    @property
    def time_constant(self) -> float:
        """Electrical time constant ``L / R`` [s]."""
        return self.inductance / self.resistance

    @property
    def stall_torque(self) -> float:
        """Joint torque at the voltage limit with the rotor locked: ``N K_m U / R`` [N m]."""
        return self.gear * self.torque_constant * self.voltage_limit / self.resistance

    @property
    def no_load_speed(self) -> float:
        """Joint speed at the voltage limit without load or friction: ``U / (K_e N)`` [rad/s]."""
        return self.voltage_limit / (self.back_emf * self.gear)

    def to_dict(self) -> dict[str, Any]:
        """The motor's fields by name: one entry of a motor table (``load_motor_table``)."""
        return asdict(self)


class IdealTorque:
    """The command is the joint torque itself (no actuator dynamics)."""

    kind = "torque"
    command_unit = "N m"

    def to_dict(self) -> dict[str, Any]:
        """The actuator as a run's settings record it: ``{"kind": "torque"}``."""
        return {"kind": self.kind}


class DCMotors:
    """A DC motor per joint; vectorised over the joints for the plant's inner loop."""

    kind = "dc-motor"
    command_unit = "V"

    def __init__(self, motors: Sequence[DCMotor]) -> None:
        motors = list(motors)
        if not motors or not all(isinstance(m, DCMotor) for m in motors):
            raise InputError("DCMotors takes a non-empty list of DCMotor, one per joint")
        self.motors = motors
        self.n = len(motors)
        get = lambda name: np.array([getattr(m, name) for m in motors], dtype=float)  # noqa: E731
        self.R, self.L, self.Km, self.Ke = get("resistance"), get("inductance"), get("torque_constant"), get("back_emf")
        self.gear, self.U = get("gear"), get("voltage_limit")
        self.torque_gain = self.gear * self.Km  # tau = N K_m i
        self.emf_gain = self.Ke * self.gear  # back EMF = K_e N qd
        self.inv_L = 1.0 / self.L
        self._lay_out(columns=True)  # the plant's state is rollout columns (n, B)

    #: the parameters the formulas read, as ``_name``: (n, 1) columns, or (n,) on vectors
    _FORMULA_PARAMETERS = ("U", "R", "torque_gain", "emf_gain", "inv_L")
    _U: FloatArray
    _R: FloatArray
    _torque_gain: FloatArray
    _emf_gain: FloatArray
    _inv_L: FloatArray

    def _lay_out(self, *, columns: bool) -> None:
        for name in self._FORMULA_PARAMETERS:
            value = getattr(self, name)
            setattr(self, f"_{name}", value[:, None] if columns else value)

    def on_vectors(self) -> DCMotors:
        """The same motors for one rollout's plain vectors ``(n,)`` instead of columns (the
        plant's lone-rollout RK4): the formulas of :meth:`torque`, :meth:`current_rate` and
        :meth:`voltage` with flat parameters."""
        flat = copy.copy(self)
        flat._lay_out(columns=False)
        return flat

    def check(self, nv: int, source: str = "") -> None:
        """Refuse (:class:`ShapeError`) a table that does not hold one motor per joint of an
        arm with ``nv`` joints; ``source``: the file it was read from, which the message names."""
        if self.n != nv:
            named = f"motor table {source} has {self.n} motor(s); the arm has {nv} joints: one motor per joint"
            expected = f"({nv},): {nv} motors, one per joint"
            raise ShapeError("motor table", expected, (self.n,), named if source else None)

    def voltage(self, u: FloatArray) -> FloatArray:
        """The armature voltage a command ``(n, B)`` gives: clipped at the voltage limit."""
        return np.minimum(np.maximum(u, -self._U), self._U)  # type: ignore[no-any-return]

    def torque(self, i: FloatArray) -> FloatArray:
        """Joint torque ``N K_m i`` [N m] for currents ``(n, B)``."""
        return self._torque_gain * i  # type: ignore[no-any-return]

    def current_rate(self, i: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
        """``di/dt = (u - R i - K_e N qd) / L`` [A/s], on columns ``(n, B)``."""
        return (u - self._R * i - self._emf_gain * v) * self._inv_L  # type: ignore[no-any-return]

    @property
    def time_constants(self) -> FloatArray:
        """The electrical time constant ``L / R`` of each motor [s]."""
        return self.L / self.R  # type: ignore[no-any-return]

    def to_dict(self) -> dict[str, Any]:
        """The actuator as a run's settings record it: its kind and each motor's fields."""
        return {"kind": self.kind, "motors": [m.to_dict() for m in self.motors]}

    @property
    def reflected_inertia(self) -> FloatArray:
        """``N^2 J_rotor`` per joint [kg m^2]."""
        return np.array([m.gear**2 * m.rotor_inertia for m in self.motors])

    def with_rotors(self, model: pin.Model) -> pin.Model:
        """A copy of ``model`` whose joints carry the rotors' reflected inertia (armature)."""
        self.check(model.nv)
        out = model.copy()
        out.armature = np.asarray(model.armature, dtype=float) + self.reflected_inertia
        return out


Actuator = IdealTorque | DCMotors


def load_motor_table(path: str | os.PathLike[str]) -> list[DCMotor]:
    """Motors from a JSON file: a list of objects (one per joint, fields of :class:`DCMotor`)
    or ``{"motors": [...]}``."""
    p = Path(path)
    data = read_json(p, "motor table")
    rows = data.get("motors") if isinstance(data, dict) else data
    if not isinstance(rows, list) or not rows:
        raise InputError(f"motor table {p}: expected a list of motors (or {{'motors': [...]}})")
    names = {f.name for f in fields(DCMotor)}
    required = {"resistance", "inductance", "torque_constant", "back_emf", "voltage_limit"}
    motors = []
    for k, row in enumerate(rows):
        if not isinstance(row, dict):
            raise InputError(f"motor table {p}: entry {k} is not an object")
        unknown, missing = sorted(set(row) - names), sorted(required - set(row))
        if unknown or missing:
            raise InputError(
                f"motor table {p}: entry {k} "
                + (f"has unknown fields {unknown}" if unknown else f"lacks {missing}")
                + f"; expected fields: {sorted(names)}"
            )
        for key, value in row.items():
            text = key in ("name", "source")
            if not isinstance(value, str) if text else isinstance(value, bool) or not isinstance(value, int | float):
                expected = "text" if text else "a number"
                raise InputError(
                    f"motor table {p}: entry {k} field {key!r} must be {expected}, got {type(value).__name__}"
                )
        try:
            motors.append(DCMotor(**row))
        except InputError as err:
            raise InputError(f"motor table {p}: entry {k}: {err}") from None
    return motors


def size_motors(
    model: pin.Model,
    *,
    voltage: float = 48.0,
    time_constant: float = 1e-2,
    gear: float = 100.0,
    stall_margin: float = 2.0,
    speed_margin: float = 1.5,
    rotor_acceleration: float = 200.0,
) -> list[DCMotor]:
    """Default DC motors for any URDF, one per joint, from its effort and velocity limits.

    For joint ``j`` with effort limit ``tau_max`` and velocity limit ``w_max``: the motor
    reaches ``speed_margin * w_max`` at ``voltage`` without load (``K_e = U / (N w0)``),
    ``K_m = K_e`` (SI units: the same constant), and stalls at ``stall_margin * tau_max``
    (``R = N K_m U / tau_stall``), with the electrical time constant ``time_constant``
    (``L = R T_e``; 10 ms, a servo motor with the converter's smoothing choke, keeps the
    current ripple of a bang-bang voltage at a 0.5-1 ms period to 5-10 % of the stall
    current), and a rotor whose reflected inertia ``N^2 J_rotor = tau_max /
    rotor_acceleration`` (a geared servo's rotor dominates a light wrist's inertia).
    Joints without positive finite limits, or with placeholder limits (above 1e4 N m or
    1e3 rad/s), take 100 N m and 3 rad/s. A joint whose rotor the URDF models (a
    ``<mimic>`` rotor joint that follows it, :func:`smcpin.robots.rotor_joints`, loaded with
    ``mimic=True``) gets a rotor without inertia here, not to count it twice; a finger that
    mimics another finger is no rotor, and leaves the arm's rotors as they are. The motors
    follow the URDF's limits: a placeholder that is not caught gives oversized motors; pass
    a table for real data.
    """
    voltage = finite_float("voltage", voltage, positive=True)
    time_constant = finite_float("time_constant", time_constant, positive=True)
    gear = finite_float("gear", gear, positive=True)
    from smcpin.outputs import joint_units
    from smcpin.robots import rotor_joints

    modelled = {int(model.joints[j].idx_v) for j in rotor_joints(model)}  # the joints the rotors follow

    units = joint_units(model)
    motors = []
    for j in range(model.nv):
        given_tau, given_w = float(model.effortLimit[j]), float(model.velocityLimit[j])
        tau_max = given_tau if 0 < given_tau <= 1e4 else 100.0
        w_max = given_w if 0 < given_w <= 1e3 else 3.0
        linear = units[j] == "m"  # a prismatic joint: a force and a speed in m/s
        taken = [
            f"{value:g} {unit}" + ("" if value == given else f" in place of the URDF's {given:g}")
            for value, given, unit in (
                (tau_max, given_tau, "N" if linear else "N m"),
                (w_max, given_w, "m/s" if linear else "rad/s"),
            )
        ]
        k = voltage / (gear * speed_margin * w_max)
        R = gear * k * voltage / (stall_margin * tau_max)
        motors.append(
            DCMotor(
                resistance=R,
                inductance=R * time_constant,
                torque_constant=k,
                back_emf=k,
                voltage_limit=voltage,
                gear=gear,
                rotor_inertia=0.0 if j in modelled else tau_max / (rotor_acceleration * gear**2),
                name=f"sized for joint {j + 1}",
                source=f"smcpin.size_motors from the URDF limits ({', '.join(taken)})",
            )
        )
    return motors


def dc_motors(model: pin.Model, motors: Any = None) -> DCMotors:
    """A DC motor per joint of ``model``: ``motors`` a list of :class:`DCMotor`, a JSON table
    path, or None to size them from the URDF (:func:`size_motors`)."""
    if motors is None:
        table = size_motors(model)
    elif isinstance(motors, str | os.PathLike):
        table = load_motor_table(motors)
    elif isinstance(motors, Sequence) and all(isinstance(m, DCMotor) for m in motors):
        table = list(motors)
    else:
        raise InputError(f"motors must be a list of DCMotor or a JSON table path, got {motors!r}")
    actuator = DCMotors(table)
    actuator.check(model.nv, str(motors) if isinstance(motors, str | os.PathLike) else "")
    return actuator


def make_actuator(name: str | Actuator | None, model: pin.Model, motors: Any = None) -> Actuator:
    """An actuator by name (``"torque"``, ``"dc-motor"``) or as given; ``motors`` for the
    DC motors: a list of :class:`DCMotor`, a JSON table path, or None to size them from
    the URDF (:func:`size_motors`)."""
    if isinstance(name, IdealTorque | DCMotors):
        actuator = name
    elif name is None or name == "torque":
        if motors is not None:
            raise InputError("motor data given for the ideal torque actuator; use actuator='dc-motor'")
        actuator = IdealTorque()
    elif name == "dc-motor":
        actuator = dc_motors(model, motors)
    else:
        raise UnknownNameError("actuator", str(name), list(ACTUATORS))
    if isinstance(actuator, DCMotors):
        actuator.check(model.nv)
    return actuator
