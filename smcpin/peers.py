"""MuJoCo beside smcpin in ``smcpin bench --peers``: the same URDF, the same closed loop.

MuJoCo reads the robot's own URDF with its own parser (:func:`mujoco_urdf` only removes
what dynamics does not use: visuals, collisions and the joints the robot locks, which become
fixed joints at their locked placement). :func:`model_agreement` then checks that both
engines simulate the same rigid bodies: ``M(q)`` and the bias forces ``h(q, v)`` agree at
random states, and so do the forward dynamics with the URDF's damping. :func:`mujoco_ctm` is
the computed-torque loop a MuJoCo user writes in Python, in its leanest form: with MuJoCo's
RK4, ``mj_fwdPosition`` and ``mj_fwdVelocity`` (for ``M`` and the bias), ``mj_fullM``, the
law, the rest of the forward pass and ``mj_RungeKutta`` (what ``mj_forward`` then
``mj_step`` compute, without the forward pass done twice); with its semi-implicit Euler,
``mj_step1``, the law, ``mj_step2``.

MuJoCo is optional (``pip install 'smcpin[peers]'``); nothing else in smcpin imports it.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from smcpin.columns import has_mimic, symmetric
from smcpin.errors import InputError
from smcpin.robots import Robot, effort_limits, frame_id, joint_coordinates_limits

FloatArray = NDArray[np.float64]

INTEGRATORS = ("rk4", "euler")
#: [kg m^2] MuJoCo refuses a moving body without rotational inertia (the point masses of
#: ``lee1991``): the bench gives such bodies this much, whose effect on M(q) is far below the
#: agreement the model check asks for (:data:`AGREEMENT`)
MIN_INERTIA = 1e-12
#: the largest relative difference of M(q) and h(q, v) between the engines taken as "the same model"
AGREEMENT = 1e-9
#: [rad or m] tracking errors both below this are rounding, the same whatever their digits
ERROR_FLOOR = 1e-10
#: the MuJoCo the loop is written for (``mj_fullM(m, d, dst)``)
MUJOCO_VERSION = (4, 1)
INSTALL_HINT = "pip install 'smcpin[peers]' (or pip install 'mujoco>=4.1')"


class PeerUnavailable(InputError):
    """MuJoCo is not installed, or cannot simulate this robot as smcpin does."""


def import_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`PeerUnavailable` saying how to install it."""
    try:
        import mujoco
    except ImportError as err:
        raise PeerUnavailable(f"MuJoCo is not installed ({err}): {INSTALL_HINT}") from None
    version = str(getattr(mujoco, "__version__", "0"))
    try:
        found = tuple(int(part) for part in version.split(".")[:2])
    except ValueError:
        found = (0, 0)
    if found < MUJOCO_VERSION:
        raise PeerUnavailable(f"MuJoCo {version} is installed, the peer loop needs MuJoCo >= 4.1: {INSTALL_HINT}")
    return mujoco


def mujoco_urdf(robot: Robot) -> str:
    """The robot's URDF as MuJoCo is given it: visuals and collisions removed (no meshes are
    needed), every moving joint the robot locked made fixed at the placement it was locked
    at (read from smcpin's reduced model), and a ``<mujoco><compiler>`` element that keeps
    the URDF's inertias as they are (no balancing) and bounds a zero rotational inertia at
    :data:`MIN_INERTIA`.

    Raises:
        PeerUnavailable: the robot has no URDF file (it came from a Pinocchio model), has
            mimic joints or joints whose configuration is not an angle or a length
            (continuous joints, nq != nv), which MuJoCo's URDF import represents otherwise,
            or Coulomb friction (MuJoCo's ``frictionloss`` is a constraint, not smcpin's
            smoothed friction).
    """
    model = robot.model
    if robot.urdf_path is None or not robot.urdf_path.is_file():
        raise PeerUnavailable(f"robot {robot.name!r} has no URDF file for MuJoCo to load (it came from a model)")
    if model.nq != model.nv:
        raise PeerUnavailable(
            f"robot {robot.name!r} has continuous or spherical joints (nq {model.nq} != nv {model.nv}): MuJoCo's "
            "URDF import gives them other coordinates; compare on an arm of revolute and prismatic joints"
        )
    if has_mimic(model):
        raise PeerUnavailable(f"robot {robot.name!r} has mimic joints, which MuJoCo's URDF import does not couple")
    if np.any(model.friction):
        raise PeerUnavailable(
            f"robot {robot.name!r} has Coulomb friction (URDF <dynamics friction>), which MuJoCo solves as a "
            "constraint (frictionloss) and smcpin smooths: compare on an arm without it"
        )
    root = ET.parse(robot.urdf_path).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    moving = set(model.names[1:])
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for joint in root.iter("joint"):
        if joint.get("type") in ("fixed", None) or joint.get("name") in moving:
            continue
        # locked: the child link sits where the reduced model put it relative to its parent
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise PeerUnavailable(f"joint {joint.get('name')!r} of {robot.urdf_path.name} lacks a parent or child")
        placement = (
            data.oMf[frame_id(model, str(parent.get("link")))].inverse()
            * data.oMf[frame_id(model, str(child.get("link")))]
        )
        for element in list(joint):
            if element.tag not in ("parent", "child"):
                joint.remove(element)
        joint.set("type", "fixed")
        xyz, rpy = placement.translation, pin.rpy.matrixToRpy(placement.rotation)
        ET.SubElement(
            joint,
            "origin",
            {"xyz": " ".join(repr(float(x)) for x in xyz), "rpy": " ".join(repr(float(x)) for x in rpy)},
        )
    for old in root.findall("mujoco"):
        root.remove(old)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(
        extension,
        "compiler",
        {"discardvisual": "true", "balanceinertia": "false", "boundinertia": repr(MIN_INERTIA), "angle": "radian"},
    )
    return ET.tostring(root, encoding="unicode")


def mujoco_model(robot: Robot, integrator: str = "rk4", dt: float = 1e-3) -> Any:
    """MuJoCo's model of the robot (:func:`mujoco_urdf`) set up as smcpin's plant: the robot's
    gravity, the step ``dt``, the integrator (``"rk4"`` or ``"euler"``); no constraints (the
    plant has neither joint limits nor contacts) and no implicit damping in Euler (smcpin's
    semi-implicit Euler takes the URDF damping explicitly, as MuJoCo's RK4 does). Its joints
    are checked to be smcpin's, in the same order."""
    mujoco = import_mujoco()
    if integrator not in INTEGRATORS:
        raise InputError(f"unknown MuJoCo integrator {integrator!r}; expected one of {', '.join(INTEGRATORS)}")
    text = mujoco_urdf(robot)
    try:
        mj = mujoco.MjModel.from_xml_string(text)
    except ValueError as err:
        reason = " ".join(str(err).split())
        raise PeerUnavailable(f"MuJoCo cannot load {robot.name!r}: {reason}") from None
    names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(mj.njnt)]
    ours = list(robot.model.names[1:])
    if names != ours or mj.nv != robot.model.nv:
        if sorted(names) == sorted(ours):
            j = next(i for i, (a, b) in enumerate(zip(names, ours, strict=True)) if a != b)
            why = f"in another order (joint {j + 1} is {names[j]!r} there, {ours[j]!r} here)"
        else:
            why = f"other joints ({len(names)} there, {len(ours)} here; e.g. {sorted(set(names) ^ set(ours))[:3]})"
        raise PeerUnavailable(f"MuJoCo reads {robot.name!r} with {why}: the bench compares the same joints in order")
    mj.opt.gravity[:] = robot.model.gravity.linear
    mj.opt.timestep = dt
    mj.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4 if integrator == "rk4" else mujoco.mjtIntegrator.mjINT_EULER
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT) | int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP)
    return mj


def model_agreement(robot: Robot, mj: Any, samples: int = 50, seed: int = 0) -> dict[str, float]:
    """The largest relative differences between Pinocchio (smcpin's plant) and MuJoCo at
    ``samples`` random states, each over the largest entry of smcpin's value: of ``M(q)``
    (``crba`` / ``mj_fullM``), of the bias forces ``h(q, v)`` (``nonLinearEffects`` /
    ``qfrc_bias``), of the forward dynamics under a random torque (the plant's
    acceleration, the URDF damping included / MuJoCo's ``qacc``), and of the joint damping
    (URDF ``<dynamics damping>``). :func:`agrees` tells whether they are the same model."""
    from smcpin.plant import Plant

    mujoco = import_mujoco()
    model = robot.model
    plant = Plant(model, 1e-3)
    data, md = model.createData(), mujoco.MjData(mj)
    rng = np.random.default_rng(seed)
    lower, upper = joint_coordinates_limits(model)  # inf where the URDF gives none
    lower, upper = np.where(np.isfinite(lower), lower, -np.pi), np.where(np.isfinite(upper), upper, np.pi)
    M = np.zeros((mj.nv, mj.nv))
    worst = {"mass_matrix": 0.0, "bias": 0.0, "forward_dynamics": 0.0}

    def relative(theirs: FloatArray, ours: FloatArray) -> float:
        return float(np.abs(theirs - ours).max() / max(np.abs(ours).max(), 1e-300))

    for _ in range(samples):
        q, v = rng.uniform(lower, upper), rng.normal(size=model.nv)
        tau = rng.normal(size=model.nv) * np.abs(pin.computeGeneralizedGravity(model, data, q)).max()
        md.qpos[:], md.qvel[:], md.qfrc_applied[:] = q, v, tau
        mujoco.mj_forward(mj, md)
        mujoco.mj_fullM(mj, md, M)
        Mp = symmetric(pin.crba(model, data, q))
        h = pin.nonLinearEffects(model, data, q, v)
        a = plant.acceleration(0.0, q[:, None], v[:, None], tau[:, None])[:, 0]
        worst["mass_matrix"] = max(worst["mass_matrix"], relative(M, Mp))
        worst["bias"] = max(worst["bias"], relative(md.qfrc_bias, h))
        worst["forward_dynamics"] = max(worst["forward_dynamics"], relative(md.qacc, a))
    damping = np.asarray(model.damping, dtype=float)
    worst["damping"] = float(np.abs(mj.dof_damping - damping).max() / max(np.abs(damping).max(), 1.0))
    return worst


def agrees(agreement: dict[str, float]) -> bool:
    """Every difference of :func:`model_agreement` within :data:`AGREEMENT`."""
    return all(value <= AGREEMENT for value in agreement.values())


def mujoco_ctm(
    robot: Robot, mj: Any, duration: float, Kp: float = 400.0, Kv: float = 40.0
) -> tuple[float, int, FloatArray]:
    """MuJoCo's computed-torque loop from Python, as smcpin runs ``ctm`` on the exact model:
    the robot's default reference tabulated beforehand, ``tau = M(q) (qdd_r + Kv ed + Kp e)
    + h(q, v) + D v`` (MuJoCo's own M and bias; D the URDF damping), clipped at the URDF
    effort limits and applied as ``qfrc_applied``, held for a step of ``mj.opt.timestep``;
    ``q`` logged. RK4: the forward pass's position and velocity stages before the law, the
    rest after it, then ``mj_RungeKutta`` (``mj_forward`` and ``mj_step`` without the
    forward pass twice; the same states); Euler: ``mj_step1`` and ``mj_step2`` around the
    law. One forward pass a step either way. Returns (loop seconds, samples, q log
    (samples, nv))."""
    mujoco = import_mujoco()
    dt = float(mj.opt.timestep)
    n = int(duration / dt + 0.5)
    samples = robot.default_reference(duration).evaluate(np.arange(n + 1) * dt)
    P, V, A = samples.position, samples.velocity, samples.acceleration
    md = mujoco.MjData(mj)
    md.qpos[:], md.qvel[:] = P[0], V[0]
    nv = mj.nv
    M, Q = np.zeros((nv, nv)), np.empty((n + 1, nv))
    limit = effort_limits(robot.model)
    lower = -limit
    damping = mj.dof_damping.copy()
    qpos, qvel, bias, applied = md.qpos, md.qvel, md.qfrc_bias, md.qfrc_applied
    rk4 = mj.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    position, velocity = mujoco.mj_fwdPosition, mujoco.mj_fwdVelocity
    actuation, acceleration, constraint, runge_kutta = (
        mujoco.mj_fwdActuation,
        mujoco.mj_fwdAcceleration,
        mujoco.mj_fwdConstraint,
        mujoco.mj_RungeKutta,
    )
    step1, step2, full_m = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_fullM
    start = time.perf_counter()
    for k in range(n + 1):
        if rk4:
            position(mj, md)
            velocity(mj, md)
        else:
            step1(mj, md)
        Q[k] = qpos
        full_m(mj, md, M)
        a = A[k] + Kv * (V[k] - qvel) + Kp * (P[k] - qpos)
        applied[:] = np.minimum(np.maximum(M @ a + bias + damping * qvel, lower), limit)
        if k == n:
            break
        if rk4:
            actuation(mj, md)
            acceleration(mj, md)
            constraint(mj, md)
            runge_kutta(mj, md, 4)
        else:
            step2(mj, md)
    return time.perf_counter() - start, n + 1, Q


def tracking_error(position: FloatArray, q: FloatArray) -> dict[str, float]:
    """The largest joint error ``|q_r - q|`` over a run [rad or m], and at its last sample."""
    e = np.abs(np.asarray(position) - np.asarray(q))
    return {"peak": float(e.max()), "end": float(e[-1].max())}


def same_to_digits(a: float, b: float, digits: int = 3, floor: float = 0.0) -> bool:
    """``a`` and ``b`` agree to ``digits`` significant digits: they differ by at most half a
    unit of the last of those digits (of the larger of the two); both at most ``floor``
    count as the same (rounding, whatever its digits)."""
    scale = max(abs(a), abs(b))
    if scale <= floor or scale == 0.0:
        return True
    unit = 10.0 ** (math.floor(math.log10(scale)) - digits + 1)
    return abs(a - b) <= 0.5 * unit
