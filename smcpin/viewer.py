"""See a run: live meshcat playback in a browser, and self-contained HTML recordings.

A :class:`MeshcatServer` is a meshcat server process that smcpin starts and owns: bound to
127.0.0.1 unless asked otherwise, stopped exactly (its PID) when done, and killed with
its parent if that dies. Every ZeroMQ call to it has a timeout, so a dead server gives a
:class:`ViewerError` instead of a hang.

A scene holds one or more runs side by side (each robot under its own root node, offset
along ``y``), each with a translucent ghost at the reference configuration and the traced
paths of the end effector (actual in colour, reference in grey). :class:`Player` plays
it in real time; :func:`recording_html` makes it one HTML page that plays offline with
meshcat's own animation controls, which :func:`record_html` writes to a file and
:func:`show` puts in a notebook cell.

The camera frames the robots: it looks at the middle of everything the runs' robots
reach over their trajectories, from far enough to see all of it (:func:`fit_camera`), and
the page shows the time of the poses it draws (see :mod:`smcpin._viewer_page`).
"""

from __future__ import annotations

import atexit
import contextlib
import html as _html
import itertools
import math
import os
import re
import selectors
import socket
import subprocess
import sys
import tempfile
import threading
import time
import types
import uuid
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from smcpin._io import write_text_atomic
from smcpin._process import die_with_parent
from smcpin._validate import finite_float
from smcpin._viewer_page import CLOCK_NODE, TARGET_NODE, with_page_script
from smcpin.errors import GeometryWarning, InputError, ModelWarning, SmcpinError, user_stacklevel
from smcpin.robots import Robot, configuration, robot_from_spec
from smcpin.textures import safe_geometry

if TYPE_CHECKING:
    import meshcat

    from smcpin.result import Result

FloatArray = NDArray[np.float64]

#: [s] how long a ZeroMQ request to the server may take before it is declared dead
DEFAULT_TIMEOUT = 10.0
#: colours (RGBA) of the actual and reference end-effector paths and of the ghost
PATH_COLORS = (0x1F77B4, 0xD62728, 0x2CA02C, 0x9467BD, 0xFF7F0E, 0x8C564B)
REFERENCE_PATH_COLOR = 0x777777
GHOST_RGBA = (0.55, 0.6, 0.7, 0.3)
#: where the camera looks from, seen from the target (world axes, z up): the papers' planar
#: arms move in the x-z plane, so from the -y side, a little from the right and above
CAMERA_DIRECTION = (0.2, -1.0, 0.35)
#: [deg] vertical field of view of meshcat's camera
CAMERA_FOV = 75.0
#: width / height of the smallest window the framing is made for: wider windows show it all
CAMERA_ASPECT = 4.0 / 3.0
#: share of the view (each way) the robots may fill
CAMERA_FILL = 0.85
#: [px] height of a viewer in a notebook cell
CELL_HEIGHT = 480


class ViewerError(SmcpinError, RuntimeError):
    """The meshcat server could not be started, reached or used."""


def _import_meshcat() -> Any:
    try:
        import meshcat
        import meshcat.geometry
        from pinocchio.visualize import MeshcatVisualizer  # noqa: F401
    except ImportError as err:  # pragma: no cover - a declared dependency
        raise ViewerError(f"the viewer needs meshcat: pip install meshcat ({err})") from err
    return meshcat


# -- the server ---------------------------------------------------------------------------
class MeshcatServer:
    """A meshcat server process owned by smcpin.

    Args:
        host: address of the web server; ``127.0.0.1`` (the default) serves this machine
            only. ``0.0.0.0`` shares the viewer with the network: ask for it explicitly.
        timeout: [s] for the server to start, and for each request to it.

    Use as a context manager, or call :meth:`start` and :meth:`stop`.
    """

    def __init__(self, host: str = "127.0.0.1", *, timeout: float = DEFAULT_TIMEOUT) -> None:
        check_host(host)
        self.host = host
        self.timeout = finite_float("timeout", timeout, positive=True)
        self.zmq_url = ""
        self.web_url = ""
        self._proc: subprocess.Popen[bytes] | None = None
        self._log = tempfile.TemporaryFile()

    @property
    def pid(self) -> int | None:
        """The process id of the server this object started (None before :meth:`start`)."""
        return None if self._proc is None else self._proc.pid

    @property
    def alive(self) -> bool:
        """Whether the server this object started is still running."""
        return self._proc is not None and self._proc.poll() is None

    def start(self) -> MeshcatServer:
        """Start the server and wait for its URLs."""
        if self.alive:
            return self
        cmd = [sys.executable, "-u", "-m", "smcpin._meshcat_server", "--host", self.host]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self._proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=self._log,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
            # the kernel's parent-death signal follows the starting *thread*: only tie the
            # server's life to ours when started from the main thread
            preexec_fn=die_with_parent if threading.current_thread() is threading.main_thread() else None,
        )
        atexit.register(self.stop)
        lines = self._read_lines(2)
        try:
            self.zmq_url = re.fullmatch(r"zmq_url=(\S+)", lines[0]).group(1)  # type: ignore[union-attr]
            self.web_url = re.fullmatch(r"web_url=(\S+)", lines[1]).group(1)  # type: ignore[union-attr]
        except (AttributeError, IndexError):
            self.stop()
            raise ViewerError(f"unexpected output from the meshcat server: {lines!r}") from None
        return self

    def _read_lines(self, n: int) -> list[str]:
        assert self._proc is not None and self._proc.stdout is not None
        lines: list[str] = []
        buffer = b""
        deadline = time.monotonic() + self.timeout
        with selectors.DefaultSelector() as sel:
            sel.register(self._proc.stdout, selectors.EVENT_READ)
            while len(lines) < n:
                left = deadline - time.monotonic()
                if left <= 0 or not sel.select(timeout=left):
                    self.stop()
                    raise ViewerError(f"the meshcat server did not start within {self.timeout:g} s{self._tail()}")
                chunk = os.read(self._proc.stdout.fileno(), 4096)
                if not chunk:
                    code = self._proc.wait(timeout=5)
                    self.stop()
                    raise ViewerError(f"the meshcat server exited with status {code}{self._tail()}")
                buffer += chunk
                *done, buffer = buffer.split(b"\n")
                lines.extend(x.decode(errors="replace").strip() for x in done)
        return lines

    def _tail(self) -> str:
        try:
            self._log.seek(0)
            text = self._log.read().decode(errors="replace").strip().splitlines()
        except (OSError, ValueError):
            return ""
        return f": {text[-1]}" if text else ""

    def stop(self, timeout: float = 5.0) -> None:
        """End the server process (exactly the one this object started)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        with contextlib.suppress(Exception):
            atexit.unregister(self.stop)
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=timeout)
        if proc.stdout is not None:
            proc.stdout.close()

    def visualizer(self) -> meshcat.Visualizer:
        """A meshcat ``Visualizer`` connected to this server, with request timeouts."""
        if not self.alive:
            raise ViewerError("the meshcat server is not running (start() it first)")
        return connect(self.zmq_url, timeout=self.timeout)

    def __enter__(self) -> MeshcatServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = f"pid {self.pid}, {self.web_url}" if self.alive else "stopped"
        return f"MeshcatServer({self.host!r}, {state})"


_shared: MeshcatServer | None = None


def check_host(host: str) -> None:
    """Refuse, in one line, a server address that is not an address this machine can listen
    on (before anything is started or run)."""
    if not isinstance(host, str) or not re.fullmatch(r"[0-9A-Za-z.:\-]+", host):
        raise InputError(f"host must be an address such as 127.0.0.1, got {host!r}")
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
    except OSError as err:
        raise InputError(f"host {host!r} does not resolve to an address of this machine ({err})") from None
    _check_listenable(host, infos)


def _check_listenable(host: str, infos: list[Any]) -> None:
    """Refuse an address this machine cannot listen on (not one of its interfaces), in one
    line, before the server tries every port there."""
    for family, kind, proto, _, address in infos:
        with contextlib.suppress(OSError), socket.socket(family, kind, proto) as probe:
            probe.bind((address[0], 0) if family == socket.AF_INET else (address[0], 0, *address[2:]))
            return
    raise InputError(
        f"host {host!r} is not an address of this machine (nothing can listen there): use 127.0.0.1, "
        "0.0.0.0 for every interface, or one of this machine's addresses"
    )


def shared_server(host: str = "127.0.0.1") -> MeshcatServer:
    """The server of this Python session: started on first use, reused after, stopped at exit."""
    global _shared
    if _shared is None or not _shared.alive or _shared.host != host:
        if _shared is not None:
            _shared.stop()
        _shared = MeshcatServer(host).start()
    return _shared


def connect(zmq_url: str, *, timeout: float = DEFAULT_TIMEOUT) -> meshcat.Visualizer:
    """Connect to a running meshcat server (ours or anyone's) with request timeouts."""
    meshcat = _import_meshcat()
    return meshcat.Visualizer(window=_window_class()(zmq_url, timeout))


def _window_class() -> type:
    """meshcat's ViewerWindow with timeouts on every request (a dead server raises)."""
    import zmq
    from meshcat.visualizer import ViewerWindow

    class Window(ViewerWindow):  # type: ignore[misc]
        def __init__(self, zmq_url: str, timeout: float) -> None:
            self.server_proc = None
            self.zmq_url = zmq_url
            self.timeout_ms = int(1000 * timeout)
            self.zmq_socket = None
            self.dead = ""  # why the server is gone for this viewer, once a request timed out
            self.connect_zmq()
            self.web_url = self.request_web_url()
            self.connect_zmq()  # meshcat reconnects after the URL request too

        def connect_zmq(self) -> None:
            if self.zmq_socket is not None:
                self.zmq_socket.close(linger=0)
            sock = self.context.socket(zmq.REQ)
            sock.setsockopt(zmq.RCVTIMEO, self.timeout_ms)
            sock.setsockopt(zmq.SNDTIMEO, self.timeout_ms)
            sock.setsockopt(zmq.LINGER, 0)
            # no reconnecting behind our back: once the server's connection drops, whatever
            # listens on its port later is not the server this viewer talked to (a request
            # then times out with the error below, and the viewer is done)
            sock.setsockopt(zmq.RECONNECT_IVL, -1)
            try:
                sock.connect(self.zmq_url)
            except zmq.ZMQError as err:
                sock.close(linger=0)
                raise ViewerError(
                    f"cannot connect to the meshcat server at {self.zmq_url!r}: {err} "
                    "(expected a URL like tcp://127.0.0.1:6000)"
                ) from None
            self.zmq_socket = sock

        def _guard(self, call: Any, *args: Any) -> Any:
            if self.dead:
                raise ViewerError(f"{self.dead}; connect again to a running server")
            try:
                return call(*args)
            except zmq.Again:
                # a server that missed its reply is gone for this viewer: a new socket to its
                # address would reach whatever listens there next, not the server we had
                self.dead = (
                    f"the meshcat server at {self.zmq_url} did not answer within {self.timeout_ms / 1000:g} s "
                    "(is it still running?)"
                )
                self.close()
                raise ViewerError(self.dead) from None

        def request_web_url(self) -> str:
            return str(self._guard(super().request_web_url))

        def send(self, command: Any) -> None:
            self._guard(super().send, command)

        def get_scene(self) -> str:
            return str(self._guard(super().get_scene))

        def close(self) -> None:
            if self.zmq_socket is not None:
                self.zmq_socket.close(linger=0)
                self.zmq_socket = None

    return Window


# -- scenes -------------------------------------------------------------------------------
@dataclass
class _Track:
    """One run in a scene."""

    label: str
    result: Result
    robot: Robot
    viz: Any  # pinocchio MeshcatVisualizer of the robot
    ghost: Any | None  # ... of the reference configuration
    q: FloatArray  # (N, nq)
    q_ref: FloatArray | None  # (N, nq) reference configurations (joint-space runs)
    root: str


def _robot_of(result: Result, cache: dict[str, Robot]) -> Robot:
    settings = result.settings.get("robot", {})
    spec = settings.get("spec")
    if not spec:
        raise ViewerError("the result does not say which robot it ran on (no settings['robot']['spec'])")
    if not spec.get("end_effector") and isinstance(settings.get("end_effector"), str):
        # the frame the run traced, where the spec leaves it to the default (which may have changed since)
        spec = {**spec, "end_effector": settings["end_effector"]}
    key = repr(sorted(spec.items()))
    if key not in cache:
        with warnings.catch_warnings():  # a robot without its meshes is the error below, not a warning too
            warnings.simplefilter("ignore", GeometryWarning)
            robot = robot_from_spec(spec)
        if robot.geometry_error:
            raise ViewerError(f"cannot show {robot.name}: {robot.geometry_error}")
        cache[key] = robot
    return cache[key]


def robots_of(results: Sequence[Result]) -> list[Robot]:
    """The robot of each run, rebuilt from its settings, refusing (in one line) what cannot
    be shown: no runs, a run without samples, a robot without its meshes. Called before a
    server starts, so that nothing is started for a scene that cannot be built."""
    if not results:
        raise InputError("nothing to show: no results given")
    for result in results:
        result.check_samples("show")
    cache: dict[str, Robot] = {}
    robots = [_robot_of(r, cache) for r in results]
    said: set[str] = set()
    for result, robot in zip(results, robots, strict=True):
        if (result.q.shape[1], result.v.shape[1]) != (robot.nq, robot.nv):
            raise ViewerError(
                f"the run has {result.q.shape[1]} configuration and {result.v.shape[1]} velocity coordinates, "
                f"{robot.name} as loaded now {robot.nq} and {robot.nv}: its robot has changed since the run"
            )
        _check_fingerprint(result, robot, said)
    return robots


def _check_fingerprint(result: Result, robot: Robot, said: set[str]) -> None:
    """One warning where the run's URDF file is not the one it ran on (its sha256 differs):
    the motion is shown on the file as it is now, which may not be the arm that made it."""
    from smcpin._io import sha256_of
    from smcpin.robots import user_urdf

    recorded, path = result.settings.get("robot", {}).get("sha256"), user_urdf(robot)
    if not isinstance(recorded, str) or path is None or str(path) in said or sha256_of(path) == recorded:
        return
    said.add(str(path))
    warnings.warn(
        f"{path.name} changed since the run (its contents differ from those the run recorded): the run is shown "
        "on the file as it is now",
        ModelWarning,
        stacklevel=user_stacklevel(),
    )


def _reference_configurations(robot: Robot, result: Result) -> FloatArray | None:
    """Configurations of the reference, for joint-space runs (None otherwise)."""
    if result.settings.get("output", {}).get("kind", "joints") != "joints":
        return None
    if result.reference.shape[1] != robot.nv:
        return None
    return np.array([configuration(robot.model, x) for x in result.reference])


def _frame_path(robot: Robot, configurations: FloatArray, frame: str) -> FloatArray:
    """World positions (N, 3) of a frame along a trajectory."""
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(frame)
    out = np.empty((len(configurations), 3))
    for k, q in enumerate(configurations):
        pin.forwardKinematics(model, data, q)
        out[k] = pin.updateFramePlacement(model, data, fid).translation
    return out


def _body_points(robot: Robot, configurations: FloatArray) -> FloatArray:
    """World positions of the base, every joint and the end effector along a trajectory."""
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.end_effector)
    out = [np.zeros((1, 3))]
    for q in configurations:
        pin.framesForwardKinematics(model, data, q)
        out.append(np.array([data.oMi[j].translation for j in range(1, model.njoints)] + [data.oMf[fid].translation]))
    return np.vstack(out)


def _ghost_visuals(robot: Robot) -> pin.GeometryModel:
    """The ghost's geometry: the collision meshes when the visuals are detailed meshes
    (an order of magnitude smaller in a recording), else the visuals; translucent grey."""
    meshes = any(os.path.isfile(obj.meshPath) for obj in robot.visual_model.geometryObjects)
    source = robot.collision_model if meshes and len(robot.collision_model.geometryObjects) else robot.visual_model
    ghost = source.copy()
    for obj in ghost.geometryObjects:
        obj.meshColor = np.array(GHOST_RGBA)
        obj.overrideMaterial = True
    return ghost


def _label(result: Result, index: int) -> str:
    name = result.controller or f"run{index}"
    return re.sub(r"[^0-9A-Za-z_.\-]+", "_", name)


def _labels(results: Sequence[Result]) -> list[str]:
    """Default names: the controller, numbered where several runs share one."""
    base = [_label(r, i) for i, r in enumerate(results)]
    if len(set(base)) == len(base):
        return base
    return [f"{name}_{i + 1}" for i, name in enumerate(base)]


def _samples(n: int, count: int = 200) -> NDArray[np.intp]:
    """At most ``count`` row indices spread over ``n`` samples, the first and the last included."""
    return np.unique(np.linspace(0, n - 1, min(n, count)).round().astype(np.intp))


def _geometry_points(robot: Robot, geometry: pin.GeometryModel, configurations: FloatArray) -> FloatArray:
    """World positions of the corners of every geometry's bounding box (in its own frame)
    along a trajectory, and of its origin (a geometry without a finite box: a plane)."""
    boxes = []
    for obj in geometry.geometryObjects:
        try:
            obj.geometry.computeLocalAABB()
            lo, hi = np.array(obj.geometry.aabb_local.min_), np.array(obj.geometry.aabb_local.max_)
        except (AttributeError, RuntimeError):
            lo = hi = np.zeros(3)
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            lo = hi = np.zeros(3)
        boxes.append(np.array(list(itertools.product(*zip(lo, hi, strict=True)))))  # (8, 3)
    model, data, gdata = robot.model, robot.model.createData(), pin.GeometryData(geometry)
    out = [np.zeros((1, 3))]
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geometry, gdata)
        out += [corners @ M.rotation.T + M.translation for corners, M in zip(boxes, gdata.oMg, strict=True)]
    return np.vstack(out)


def _extent(track: _Track, offset: float) -> FloatArray:
    """Points (world, with the run's offset) that bound what the run shows over its whole
    trajectory: its robot's geometries, its ghost's, and the end effector's paths."""
    robot = track.robot
    rows = _samples(len(track.q))
    parts = [_geometry_points(robot, robot.visual_model, track.q[rows]), _body_points(robot, track.q[rows])]
    if track.q_ref is not None:
        parts.append(_body_points(robot, track.q_ref[rows]))
        if track.ghost is not None:
            parts.append(_geometry_points(robot, robot.visual_model, track.q_ref[rows]))
    return np.vstack(parts) + np.array([offset, 0.0, 0.0])


def build_scene(
    visualizer: meshcat.Visualizer,
    results: Sequence[Result],
    labels: Sequence[str] | None = None,
    *,
    spacing: float | None = None,
    ghost: bool = True,
    paths: bool = True,
    robots: Sequence[Robot] | None = None,
) -> list[_Track]:
    """Load every run's robot (and ghost, and paths) into ``visualizer``, side by side
    (``robots``: the runs' robots, from :func:`robots_of`, when they are at hand), and frame
    them all with the camera (:func:`fit_camera`)."""
    _import_meshcat()
    import meshcat.geometry as g
    import meshcat.transformations as tf
    from pinocchio.visualize import MeshcatVisualizer

    names = list(labels) if labels is not None else _labels(results)
    if len(names) != len(results) or len(set(names)) != len(names):
        raise InputError(f"labels must be one distinct name per result, got {names}")
    robots = robots if robots is not None else robots_of(results)
    sampled = [_body_points(rb, r.q[_samples(len(r.q), 50)]) for rb, r in zip(robots, results, strict=True)]
    reach = max(0.1, max(float(np.linalg.norm(p, axis=1).max()) for p in sampled))
    if spacing is None:
        spacing = 2.2 * reach
    visualizer["smcpin"].delete()
    tracks = []
    offsets = [(i - 0.5 * (len(results) - 1)) * spacing for i in range(len(results))]
    for i, (result, robot, label) in enumerate(zip(results, robots, names, strict=True)):
        root = f"smcpin/{label}"
        # side by side along x: the papers' planar arms move in the x-z plane, seen from -y
        visualizer[root].set_transform(tf.translation_matrix([offsets[i], 0.0, 0.0]))
        viz = MeshcatVisualizer(robot.model, None, safe_geometry(robot.visual_model, robot))
        viz.initViewer(viewer=visualizer)
        viz.loadViewerModel(rootNodeName=f"{root}/robot")
        q_ref = _reference_configurations(robot, result) if ghost or paths else None
        ghost_viz = None
        if ghost and q_ref is not None:
            ghost_viz = MeshcatVisualizer(robot.model, None, safe_geometry(_ghost_visuals(robot), robot))
            ghost_viz.initViewer(viewer=visualizer)
            ghost_viz.loadViewerModel(rootNodeName=f"{root}/reference")
        if paths:
            actual = _frame_path(robot, result.q, robot.end_effector)
            visualizer[f"{root}/paths/actual"].set_object(
                g.Line(
                    g.PointsGeometry(actual.T),
                    g.LineBasicMaterial(color=PATH_COLORS[i % len(PATH_COLORS)], linewidth=2),
                )
            )
            if q_ref is not None:
                reference = _frame_path(robot, q_ref, robot.end_effector)
                visualizer[f"{root}/paths/reference"].set_object(
                    g.Line(g.PointsGeometry(reference.T), g.LineBasicMaterial(color=REFERENCE_PATH_COLOR, linewidth=1))
                )
        tracks.append(_Track(label, result, robot, viz, ghost_viz, result.q, q_ref, root))
    points = np.vstack([_extent(track, dx) for track, dx in zip(tracks, offsets, strict=True)])
    _frame_camera(visualizer, points)
    visualizer[CLOCK_NODE].set_transform(_clock(0.0, _duration(results)))
    return tracks


def fit_camera(
    points: FloatArray,
    *,
    direction: Sequence[float] = CAMERA_DIRECTION,
    fov: float = CAMERA_FOV,
    aspect: float = CAMERA_ASPECT,
    fill: float = CAMERA_FILL,
) -> tuple[FloatArray, FloatArray]:
    """Where a perspective camera must stand to see every one of ``points`` (N, 3) [m].

    It looks at the middle of their bounding box, ``target``, from ``direction`` (z up),
    with a vertical field of view ``fov`` [deg] and a window ``aspect`` (width / height)
    wide. A point ``p`` is in view, within ``fill`` of the half-width and half-height,
    when with ``q = p - target`` and the camera's right and up axes ``r`` and ``w``

    .. math::
        |q \\cdot r| \\le f \\tan(\\phi_h / 2)\\,(d - q \\cdot u), \\qquad
        |q \\cdot w| \\le f \\tan(\\phi_v / 2)\\,(d - q \\cdot u),

    ``u`` the unit direction and ``d`` the distance to the target: the smallest ``d`` that
    satisfies both for every point is the camera's. Returns ``(position, target)`` [m].
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) == 0 or not np.isfinite(pts).all():
        raise InputError("the camera needs finite points to frame")
    target = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    u = np.asarray(direction, dtype=float)
    if u.shape != (3,) or not np.isfinite(u).all() or np.linalg.norm(u[:2]) < 1e-6 * np.linalg.norm(u):
        raise InputError(f"the camera's direction must be 3 finite numbers, not vertical, got {direction!r}")
    u = u / np.linalg.norm(u)
    right = np.cross(-u, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -u)
    tan_v = fill * math.tan(math.radians(fov) / 2)
    tan_h = tan_v * aspect
    q = pts - target
    along = q @ u
    d = max(float(np.max(along + np.abs(q @ right) / tan_h)), float(np.max(along + np.abs(q @ up) / tan_v)))
    # and in front of the nearest point (a point alone: a little away from it)
    d = max(d, float(np.max(along)) + 0.1 * float(np.ptp(pts, axis=0).max()), 0.05)
    return target + d * u, target


def _frame_camera(visualizer: meshcat.Visualizer, points: FloatArray) -> None:
    """Frame ``points`` (world) with meshcat's camera (:func:`fit_camera`).

    The camera's position is a property of ``/Cameras/default/rotated/<object>``, in
    three.js axes, (x, z, -y) of ours (Pinocchio's setCameraPosition fails with meshcat
    0.3.2). Its orbit controls look at the origin unless the page's script moves their
    target to the node :data:`~smcpin._viewer_page.TARGET_NODE` (recordings and smcpin's
    server carry that script; another meshcat server keeps looking at the origin).
    """
    import meshcat.transformations as tf

    position, target = fit_camera(points)
    camera = visualizer["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(position[0]), float(position[2]), float(-position[1])])
    far = 4.0 * float(np.linalg.norm(position - target) + np.ptp(points, axis=0).max())
    camera.set_property("far", max(100.0, far))  # meshcat's default, unless the scene is larger
    visualizer[TARGET_NODE].set_transform(tf.translation_matrix(target))


def _clock(t: float, duration: float) -> FloatArray:
    """The clock node's transform: the time shown and the duration, as its x and y [s]."""
    matrix = np.eye(4)
    matrix[0, 3], matrix[1, 3] = min(max(t, 0.0), duration), duration
    return matrix


def _duration(results: Sequence[Result]) -> float:
    return max(float(r.time[-1]) for r in results)


def _show(tracks: Sequence[_Track], t: float) -> None:
    for track in tracks:
        k = _index(track.result.time, t)
        track.viz.display(track.q[k])
        if track.ghost is not None and track.q_ref is not None:
            track.ghost.display(track.q_ref[k])


def _index(time_: FloatArray, t: float) -> int:
    k = int(np.searchsorted(time_, t, side="right")) - 1
    return min(max(k, 0), len(time_) - 1)


# -- live playback ------------------------------------------------------------------------
def check_playback(speed: float, start: float, duration: float) -> tuple[float, float]:
    """Validated playback speed (> 0) and start time (within the run) [s]."""
    speed = finite_float("speed", speed, positive=True)
    start = finite_float("start", start, nonnegative=True)
    if start > duration:
        raise InputError(f"start = {start:g} s is after the end of the run ({duration:g} s)")
    return speed, start


class Player:
    """Real-time playback of one or more runs in a browser.

    Args:
        results: the runs (side by side when several).
        labels: one name per run (default: the controller names).
        server: a running :class:`MeshcatServer` (default: this session's shared one).
        host: address of the shared server when one has to be started.
        zmq_url: connect to an already running meshcat server instead.
        ghost: show the reference ghost (a translucent arm at the reference configuration).
        paths: show the traced end-effector paths (actual in colour, reference in grey).
        robots: the robot of each run (default: rebuilt from the runs' settings).

    The viewer is at :attr:`url`; in a notebook, a player as the value of a cell shows it
    there (:meth:`show`). :meth:`play` blocks until the playback ends, or with
    ``block=False`` plays in a background thread (:meth:`stop` ends it).
    """

    def __init__(
        self,
        results: Result | Sequence[Result],
        labels: Sequence[str] | None = None,
        *,
        server: MeshcatServer | None = None,
        host: str = "127.0.0.1",
        zmq_url: str | None = None,
        ghost: bool = True,
        paths: bool = True,
        robots: Sequence[Robot] | None = None,
    ) -> None:
        self.results = _runs(results)
        robots = robots if robots is not None else robots_of(self.results)
        if zmq_url is not None:
            self.server = None
            self.visualizer = connect(zmq_url)
        else:
            self.server = server or shared_server(host)
            self.visualizer = self.server.visualizer()
        self.url = str(self.visualizer.window.web_url)
        self._lock = threading.Lock()  # one request at a time on the server's socket
        self._playback: tuple[threading.Thread, threading.Event] | None = None
        self.tracks = build_scene(self.visualizer, self.results, labels, ghost=ghost, paths=paths, robots=robots)
        self.duration = _duration(self.results)
        self.seek(0.0)

    def seek(self, t: float) -> None:
        """Show every run at time ``t`` [s]."""
        t = finite_float("time", t)
        with self._lock:
            _show(self.tracks, t)
            self.visualizer[CLOCK_NODE].set_transform(_clock(t, self.duration))

    def play(
        self, speed: float = 1.0, start: float = 0.0, *, loop: bool = False, fps: float = 30.0, block: bool = True
    ) -> None:
        """Play from ``start`` at ``speed`` times real time; loop until interrupted (or
        :meth:`stop`) if asked. With ``block=False``, play in a background thread and return
        at once (a playback already running is stopped first)."""
        speed, start = check_playback(speed, start, self.duration)
        fps = finite_float("fps", fps, positive=True)
        self.stop()
        if block:
            self._run(speed, start, loop, fps, None)
            return
        stop = threading.Event()
        thread = threading.Thread(
            target=self._run, args=(speed, start, loop, fps, stop), name="smcpin-player", daemon=True
        )
        self._playback = (thread, stop)
        thread.start()

    def _run(self, speed: float, start: float, loop: bool, fps: float, stop: threading.Event | None) -> None:
        def pause(seconds: float) -> bool:
            """Wait; False when asked to stop."""
            if stop is None:
                time.sleep(seconds)
                return True
            return not stop.wait(seconds)

        while True:
            t0 = time.perf_counter()
            while True:
                t = start + (time.perf_counter() - t0) * speed
                if t >= self.duration:
                    self.seek(self.duration)
                    break
                self.seek(t)
                if not pause(max(0.0, 1.0 / fps - ((time.perf_counter() - t0) * speed + start - t) / speed)):
                    return
            if not loop or not pause(0.5):
                return
            start = 0.0

    @property
    def playing(self) -> bool:
        """Whether a background playback is running."""
        return self._playback is not None and self._playback[0].is_alive()

    def stop(self, timeout: float = 5.0) -> None:
        """End a background playback (and wait for it, at most ``timeout`` [s])."""
        playback, self._playback = self._playback, None
        if playback is not None:
            thread, stop = playback
            stop.set()
            if thread is not threading.current_thread():
                thread.join(timeout)

    def show(self, height: int = CELL_HEIGHT) -> LiveView:
        """The live viewer for a notebook cell: an iframe of :attr:`url`, ``height`` [px]
        high (it needs this server, reachable from the notebook's browser)."""
        return LiveView(self.url, height)

    def _repr_html_(self) -> str:
        return self.show()._repr_html_()

    def close(self) -> None:
        """Stop playing and disconnect (the shared server keeps running for the next player)."""
        self.stop()
        with contextlib.suppress(Exception):
            self.visualizer.window.close()

    def __repr__(self) -> str:
        runs = ", ".join(t.label for t in self.tracks)
        return f"Player({runs} at {self.url}{', playing' if self.playing else ''})"


def _runs(results: Result | Sequence[Result]) -> list[Result]:
    from smcpin.result import Result as _Result

    return [results] if isinstance(results, _Result) else list(results)


def in_notebook() -> bool:
    """Whether this Python runs a Jupyter kernel (IPython's kernel shell is active)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    shell = ipython.get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


def play(
    results: Result | Sequence[Result],
    *,
    speed: float = 1.0,
    start: float = 0.0,
    loop: bool = False,
    host: str = "127.0.0.1",
    server: MeshcatServer | None = None,
    block: bool | None = None,
) -> Player:
    """Play runs in the browser (see :class:`Player`); prints the URL to open.

    ``block``: wait for the playback to end (the default outside a notebook), or play in
    the background and return at once (the default in a Jupyter kernel, whose cell then
    shows the viewer). Returns the player, to replay, seek or :meth:`~Player.stop` it.
    """
    player = Player(results, server=server, host=host)
    print(f"meshcat viewer: {player.url}", flush=True)
    player.play(speed=speed, start=start, loop=loop, block=not in_notebook() if block is None else block)
    return player


# -- recordings ---------------------------------------------------------------------------
def recording_html(
    results: Result | Sequence[Result],
    labels: Sequence[str] | None = None,
    *,
    fps: float = 30.0,
    ghost: bool = True,
    paths: bool = True,
    title: str | None = None,
) -> str:
    """One self-contained HTML page that plays the runs with meshcat's controls.

    The page inlines meshcat's JavaScript and every mesh: it opens from ``file://`` with no
    network. The animation runs at ``fps`` key frames per second over the whole run. A
    caption names the runs from left to right; a box at the bottom left shows the time.
    The same runs give the same page (meshcat's random object ids are numbered instead).
    """
    from meshcat.animation import Animation

    runs = _runs(results)
    fps = finite_float("fps", fps, positive=True)
    robots = robots_of(runs)
    with MeshcatServer() as server, _numbered_uuids():  # a fresh scene of our own, on loopback
        vis = server.visualizer()
        tracks = build_scene(vis, runs, labels, ghost=ghost, paths=paths, robots=robots)
        duration = _duration(runs)
        anim = Animation(default_framerate=fps)
        n_frames = max(1, math.ceil(duration * fps - 1e-9))
        for frame in range(n_frames + 1):
            t = min(frame / fps, duration)
            with anim.at_frame(vis, frame) as recorder:
                for track in tracks:
                    _display_into(track.viz, recorder, track.q[_index(track.result.time, t)])
                    if track.ghost is not None and track.q_ref is not None:
                        _display_into(track.ghost, recorder, track.q_ref[_index(track.result.time, t)])
                recorder[CLOCK_NODE].set_transform(_clock(t, duration))
        vis.set_animation(anim, play=True, repetitions=1)
        page = vis.static_html()
        vis.close()
    caption = (
        title or "  |  ".join(f"{t.label}: {t.robot.name}" for t in tracks) + "  (left to right; grey ghost: reference)"
    )
    return with_page_script(page.replace("<body>", f"<body>{_caption_html(caption)}", 1))


def record_html(
    results: Result | Sequence[Result],
    path: str | os.PathLike[str],
    labels: Sequence[str] | None = None,
    *,
    fps: float = 30.0,
    ghost: bool = True,
    paths: bool = True,
    title: str | None = None,
) -> tuple[Path, int]:
    """Write :func:`recording_html`'s page to ``path``, atomically; returns the path and
    its size in bytes."""
    target = Path(path)
    if target.is_dir():
        raise InputError(f"{target} is a folder, expected an .html file name")
    page = recording_html(results, labels, fps=fps, ghost=ghost, paths=paths, title=title)
    size = write_text_atomic(target, page)
    return target, size


def show(
    results: Result | Sequence[Result],
    labels: Sequence[str] | None = None,
    *,
    fps: float = 30.0,
    ghost: bool = True,
    paths: bool = True,
    title: str | None = None,
    height: int = CELL_HEIGHT,
) -> Recording:
    """The runs' recording (:func:`recording_html`) for a notebook cell: the value of a cell
    shows it as an iframe holding the whole page, so that it plays in a saved notebook and
    offline; nothing waits for a browser or keeps running. The page is about 1 MB for an arm
    of primitives and 10 MB for one with meshes: a notebook saved with it is that much larger."""
    return Recording(recording_html(results, labels, fps=fps, ghost=ghost, paths=paths, title=title), height)


def _iframe(height: int, *, src: str | None = None, srcdoc: str | None = None) -> str:
    source = f'src="{_html.escape(src or "")}"' if srcdoc is None else f'srcdoc="{_html.escape(srcdoc)}"'
    return f'<iframe {source} style="width: 100%; height: {int(height)}px; border: none" allow="fullscreen"></iframe>'


@dataclass(frozen=True)
class Recording:
    """A recording's page (:func:`recording_html`), shown inline by a notebook.

    Attributes:
        html: the self-contained page.
        height: [px] of the view in a cell.
    """

    html: str
    height: int = CELL_HEIGHT

    def _repr_html_(self) -> str:
        return _iframe(self.height, srcdoc=self.html)

    def save(self, path: str | os.PathLike[str]) -> tuple[Path, int]:
        """Write the page, atomically; returns the path and its size in bytes."""
        target = Path(path)
        return target, write_text_atomic(target, self.html)

    def __repr__(self) -> str:
        return f"Recording({len(self.html):,} characters of HTML; a notebook cell shows it, save(path) writes it)"


@dataclass(frozen=True)
class LiveView:
    """A live viewer (a :class:`Player`'s page at ``url``) for a notebook cell."""

    url: str
    height: int = CELL_HEIGHT

    def _repr_html_(self) -> str:
        return _iframe(self.height, src=self.url)


@contextlib.contextmanager
def _numbered_uuids() -> Iterator[None]:
    """meshcat names each geometry and material by a time-based ``uuid1``: number them
    instead while a recording's scene is built, so that the same runs give the same page
    (the ids only need to be distinct within the scene)."""
    import meshcat.geometry

    counter = itertools.count(1)
    module = meshcat.geometry.uuid
    meshcat.geometry.uuid = types.SimpleNamespace(uuid1=lambda: uuid.UUID(int=next(counter)))
    try:
        yield
    finally:
        meshcat.geometry.uuid = module


def _display_into(viz: Any, recorder: Any, q: FloatArray) -> None:
    """``viz.display(q)`` written into an animation frame instead of the live scene."""
    live = viz.viewer
    viz.viewer = recorder
    try:
        viz.display(q)
    finally:
        viz.viewer = live


def _caption_html(text: str) -> str:
    return (
        '<div id="smcpin-caption" style="position:absolute;top:8px;left:8px;z-index:10;'
        "font:14px sans-serif;color:#222;background:rgba(255,255,255,0.8);padding:4px 8px;"
        f'border-radius:4px">{_html.escape(text)}</div>'
    )
