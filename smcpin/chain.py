"""Generated n-link serial chains, written as real URDF files with yourdfpy.

A chain is ``n`` cylindrical links joined by revolute joints. Planar chains move in the
vertical x-z plane (every axis ``-y``, like the papers' arms); spatial chains alternate
the axes ``z, -y, -y, z, -y, -y, ...`` (a yaw base, then pitch joints, with a yaw joint
every third link) so the motion is genuinely three-dimensional.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smcpin._io import write_text_atomic
from smcpin._validate import vector
from smcpin.errors import InputError

FloatArray = NDArray[np.float64]

CHAIN_NAME = re.compile(r"^chain-(\d+)(-spatial)?$")


@dataclass(frozen=True)
class ChainSpec:
    """Parameters of a generated chain (per-link values may be scalars)."""

    n: int
    planar: bool = True
    masses: Any = 1.0  # [kg] per link
    lengths: Any = 0.3  # [m] per link
    radius: float = 0.02  # [m] link cylinder radius (inertia and visuals)
    damping: Any = 0.0  # [N m s/rad] URDF viscous friction per joint
    friction: Any = 0.0  # [N m] URDF Coulomb friction per joint
    effort: Any = 1000.0  # [N m] URDF effort limit per joint
    axes: Any = None  # (n, 3) joint axes; None for the planar/spatial default

    def resolved(self) -> dict[str, Any]:
        """Validated per-link arrays."""
        if isinstance(self.n, bool) or not isinstance(self.n, int | np.integer) or self.n < 1:
            raise InputError(f"a chain needs an integer number of links n >= 1, got {self.n!r}")
        n = int(self.n)
        from smcpin.limits import check

        check("dof", n, f"chain of {n} links")
        masses = vector("masses", self.masses, n)
        lengths = vector("lengths", self.lengths, n)
        if np.any(masses <= 0) or np.any(lengths <= 0):
            raise InputError("chain masses and lengths must be positive")
        if not self.radius > 0:
            raise InputError(f"chain radius must be positive, got {self.radius!r}")
        damping = vector("damping", self.damping, n)
        friction = vector("friction", self.friction, n)
        effort = vector("effort", self.effort, n)
        if np.any(damping < 0) or np.any(friction < 0) or np.any(effort <= 0):
            raise InputError("chain damping and friction must be >= 0 and effort limits > 0")
        if self.axes is None:
            if self.planar:
                axes = np.tile([0.0, -1.0, 0.0], (n, 1))
            else:
                axes = np.array([[0.0, 0.0, 1.0] if i % 3 == 0 else [0.0, -1.0, 0.0] for i in range(n)])
        else:
            axes = np.asarray(self.axes, dtype=float)
            if axes.shape != (n, 3) or not np.all(np.isfinite(axes)):
                raise InputError(f"chain axes must be a finite ({n}, 3) array, got shape {axes.shape}")
            norms = np.linalg.norm(axes, axis=1)
            if np.any(norms < 1e-9):
                raise InputError("chain axes must be non-zero vectors")
            axes = axes / norms[:, None]
        return dict(
            n=n,
            masses=masses,
            lengths=lengths,
            radius=float(self.radius),
            damping=damping,
            friction=friction,
            effort=effort,
            axes=axes,
        )


def chain_urdf(spec: ChainSpec) -> str:
    """The URDF text of the chain, built and serialised by yourdfpy."""
    import yourdfpy as ud

    p = spec.resolved()
    n, r = p["n"], p["radius"]
    kind = "planar" if spec.planar else "spatial"
    colors = [ud.Color(rgba=np.array([0.2, 0.4, 0.8, 1.0])), ud.Color(rgba=np.array([0.9, 0.5, 0.1, 1.0]))]
    materials = [ud.Material(name=f"chain_color{k}", color=c) for k, c in enumerate(colors)]
    rot_x_to_z = _origin(rpy=(0.0, np.pi / 2, 0.0))

    links = [
        ud.Link(
            name="base",
            visuals=[
                ud.Visual(
                    name="base_visual",
                    geometry=ud.Geometry(box=ud.Box(size=np.array([4 * r, 4 * r, 4 * r]))),
                    material=materials[0],
                )
            ],
        )
    ]
    joints = []
    for i in range(n):
        m, length = float(p["masses"][i]), float(p["lengths"][i])
        # solid cylinder along x, centre of mass at mid-length
        ixx = 0.5 * m * r * r
        iyy = izz = m * (3 * r * r + length * length) / 12.0
        visual_origin = rot_x_to_z.copy()
        visual_origin[0, 3] = 0.5 * length
        links.append(
            ud.Link(
                name=f"link{i + 1}",
                inertial=ud.Inertial(
                    origin=_origin(xyz=(0.5 * length, 0.0, 0.0)),
                    mass=m,
                    inertia=np.diag([ixx, iyy, izz]),
                ),
                visuals=[
                    ud.Visual(
                        name=f"link{i + 1}_visual",
                        origin=visual_origin,
                        geometry=ud.Geometry(cylinder=ud.Cylinder(radius=r, length=length)),
                        material=materials[i % 2],
                    )
                ],
            )
        )
        offset = 0.0 if i == 0 else float(p["lengths"][i - 1])
        joints.append(
            ud.Joint(
                name=f"joint{i + 1}",
                type="revolute",
                parent="base" if i == 0 else f"link{i}",
                child=f"link{i + 1}",
                origin=_origin(xyz=(offset, 0.0, 0.0)),
                axis=p["axes"][i],
                dynamics=ud.Dynamics(damping=float(p["damping"][i]), friction=float(p["friction"][i])),
                limit=ud.Limit(effort=float(p["effort"][i]), velocity=20.0, lower=-np.pi, upper=np.pi),
            )
        )
    links.append(ud.Link(name="tip"))
    joints.append(
        ud.Joint(
            name="tip_joint",
            type="fixed",
            parent=f"link{n}",
            child="tip",
            origin=_origin(xyz=(float(p["lengths"][-1]), 0.0, 0.0)),
        )
    )
    robot = ud.Robot(name=f"chain{n}_{kind}", links=links, joints=joints, materials=materials)
    urdf = ud.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    text = urdf.write_xml_string()
    return text.decode() if isinstance(text, bytes) else str(text)


def cache_folder() -> Path:
    """The per-user folder generated arms are written to when no folder is given (made)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(tempfile.gettempdir(), f"smcpin-{os.getuid()}")
    folder = Path(base) / "smcpin-chains"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def write_chain(spec: ChainSpec, folder: str | os.PathLike[str] | None = None) -> Path:
    """Write the chain's URDF (atomically) and return its path.

    Without ``folder`` the file goes to a per-user cache keyed by the parameters, so the
    same chain is written once.
    """
    text = chain_urdf(spec)
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    if folder is None:
        target_dir = cache_folder()
    else:
        target_dir = Path(folder)
        target_dir.mkdir(parents=True, exist_ok=True)
    path = target_dir / f"chain{spec.n}_{'planar' if spec.planar else 'spatial'}_{key}.urdf"
    if not path.exists():
        write_text_atomic(path, text)
    return path


def spec_from_name(name: str) -> ChainSpec | None:
    """``chain-N`` (planar) or ``chain-N-spatial``; None when ``name`` is not a chain name."""
    match = CHAIN_NAME.match(name)
    if not match:
        return None
    return ChainSpec(n=int(match.group(1)), planar=match.group(2) is None)


def spec_to_dict(spec: ChainSpec) -> dict[str, Any]:
    """``spec`` as plain JSON values (arrays as lists), as a chain robot's ``spec`` records it."""
    return json.loads(json.dumps(asdict(spec), default=lambda x: np.asarray(x).tolist()))


def _origin(xyz: ArrayLike = (0.0, 0.0, 0.0), rpy: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray:
    """4x4 homogeneous transform from URDF-style xyz and roll-pitch-yaw."""
    import pinocchio as pin

    T = np.eye(4)
    T[:3, :3] = pin.rpy.rpyToMatrix(*np.asarray(rpy, dtype=float))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T
