"""The viewer: our meshcat server (loopback, owned, stoppable), live playback and offline
recordings checked in a real headless Chromium, and the figures."""

from __future__ import annotations

import contextlib
import itertools
import re
import time

import numpy as np
import pinocchio as pin
import psutil
import pytest
from browser import (
    changed_fraction,
    chromium,
    node_children,
    projected_extent,
    screenshot,
    shown_time,
    three_from_world,
    three_rotation,
    wait_for,
    world_matrix,
    world_position,
)

import smcpin
from smcpin.cli import main
from smcpin.viewer import MeshcatServer, Player, ViewerError, connect, fit_camera, record_html


@pytest.fixture(scope="module")
def lee_run():
    unc = smcpin.Uncertainty(payloads=(smcpin.Payload(1.0, "tip"),), model_error=smcpin.ModelError(0.1, 0.1))
    return smcpin.simulate("lee1991", "ctm", duration=1.0, delay=2e-3, uncertainty=unc)


def _listening(pid: int) -> list[tuple[str, int]]:
    conns = psutil.Process(pid).net_connections(kind="inet")
    return sorted((c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN)


def _pose(robot, q, geometry):
    """Pinocchio's world placement (SE3) of a visual geometry at configuration q."""
    data, gdata = robot.model.createData(), pin.GeometryData(robot.visual_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, gdata)
    return gdata.oMg[robot.visual_model.getGeometryId(geometry)].copy()


def _placement(robot, q, geometry):
    return _pose(robot, q, geometry).translation


def _assert_pose(driver, path, pose):
    """The node's three.js world transform is Pinocchio's placement (position and rotation)."""
    T = world_matrix(driver, path)
    np.testing.assert_allclose(T[:3, 3], three_from_world(pose.translation), atol=1e-5)
    np.testing.assert_allclose(T[:3, :3], three_rotation(pose.rotation), atol=1e-5)


# -- the server -----------------------------------------------------------------------------
def test_server_listens_on_loopback_only_and_is_gone_after_stop():
    server = MeshcatServer().start()
    pid = server.pid
    try:
        addresses = _listening(pid)
        assert len(addresses) >= 2  # ZeroMQ and the web server
        assert {ip for ip, _ in addresses} == {"127.0.0.1"}
        assert server.web_url.startswith("http://127.0.0.1:")
    finally:
        server.stop()
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def test_an_explicit_host_is_honoured_for_the_web_server_only():
    with MeshcatServer(host="127.0.0.2") as server:
        ips = {ip for ip, _ in _listening(server.pid)}
        assert ips == {"127.0.0.1", "127.0.0.2"}  # ZeroMQ stays on 127.0.0.1
        assert server.web_url.startswith("http://127.0.0.2:")


@pytest.mark.slow
def test_a_dead_server_gives_an_error_not_a_hang_even_when_its_port_is_taken_again():
    """A viewer whose server died does not talk to whatever listens on the port next (here
    a bare ZeroMQ socket that would answer anything; a server started by another process
    once took it): ZeroMQ's own reconnecting is off, so the request times out, and every
    request after it is refused at once, not sent to the new listener."""
    import threading

    import zmq

    server = MeshcatServer().start()  # starting may take seconds on a loaded machine; the answer is what is timed
    vis = connect(server.zmq_url, timeout=1.0)
    vis["probe"].set_transform(np.eye(4))  # alive: answers
    psutil.Process(server.pid).kill()
    psutil.Process(server.pid).wait(5)
    context = zmq.Context()
    other = context.socket(zmq.REP)
    other.bind(server.zmq_url)
    asked = []

    def answer() -> None:
        if other.poll(3000):
            asked.append(other.recv_multipart())
            other.send(b"ok")

    thread = threading.Thread(target=answer, daemon=True)
    thread.start()
    try:
        start = time.monotonic()
        with pytest.raises(ViewerError, match="did not answer within 1 s"):
            vis["probe"].set_transform(np.eye(4))
        assert time.monotonic() - start < 5.0
        start = time.monotonic()
        with pytest.raises(ViewerError, match=r"did not answer within 1 s .*; connect again to a running server"):
            vis["probe"].set_transform(np.eye(4))
        assert time.monotonic() - start < 0.5  # refused, not sent
        thread.join(5)
        assert asked == []
    finally:
        other.close(linger=0)
        context.term()
        server.stop()


def test_the_zeromq_port_is_the_kernels_choice_not_meshcats_count():
    """The ZeroMQ port is one the kernel picks from its ephemeral range, not meshcat's count
    from 6000, which gave an ended server's port to the next one started (and its clients
    with it)."""
    from pathlib import Path

    low, high = map(int, Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split())
    with MeshcatServer() as server:
        port = int(re.fullmatch(r"tcp://127\.0\.0\.1:(\d+)", server.zmq_url).group(1))
        assert low <= port <= high and not 6000 <= port < 6100
        connect(server.zmq_url, timeout=5.0)["probe"].set_transform(np.eye(4))


def test_bad_host_is_refused():
    with pytest.raises(smcpin.InputError, match="host must be an address"):
        MeshcatServer(host="127.0.0.1; rm -rf /")


# -- recordings -----------------------------------------------------------------------------
@pytest.mark.slow
def test_recording_is_self_contained_and_written_atomically(lee_run, tmp_path):
    path, size = lee_run.to_html(tmp_path / "run.html")
    assert path.stat().st_size == size > 100_000
    text = path.read_text()
    assert 'src="http' not in text and "src='http" not in text  # nothing to fetch
    assert "smcpin-caption" in text and "ctm" in text
    assert [p.name for p in tmp_path.iterdir()] == ["run.html"]


def _our_servers() -> set[int]:
    """The meshcat servers this test process started (and that still run): other processes'
    servers, which may come and go meanwhile, are not counted."""
    servers = set()
    for child in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            if "smcpin._meshcat_server" in " ".join(child.cmdline()) and child.status() != psutil.STATUS_ZOMBIE:
                servers.add(child.pid)
    return servers


@pytest.mark.slow
def test_cli_writes_html_and_plays_once_without_leftover_servers(lee_run, tmp_path, capsys):
    before = _our_servers()
    npz = tmp_path / "run.npz"
    lee_run.save(npz)
    assert main(["play", str(npz), "--once", "--speed", "20"]) == 0
    assert "meshcat viewer: http://127.0.0.1:" in capsys.readouterr().out
    assert main(["simulate", "--duration", "0.2", "--html", str(tmp_path / "r.html")]) == 0
    assert "no network needed" in capsys.readouterr().out
    deadline = time.monotonic() + 5
    while _our_servers() != before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _our_servers() == before  # every server we started is gone, none added


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--speed", "0"], "speed must be positive"),
        (["--speed", "nan"], "speed must be finite"),
        (["--start", "-1"], "start must be non-negative"),
        (["--start", "99"], "after the end of the run"),
        (["--zmq-url", "garbage"], "cannot connect to the meshcat server at 'garbage'"),
        (["--host", "nosuchhost.invalid"], "does not resolve"),
    ],
)
def test_bad_playback_input_is_one_line_and_starts_no_server(lee_run, tmp_path, capsys, argv, message):
    npz = tmp_path / "run.npz"
    lee_run.save(npz)
    before = _our_servers()
    assert main(["play", str(npz), "--once", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert _our_servers() == before


@pytest.mark.parametrize("content", [b"PK\x03\x04garbage", b"junk", None])
def test_bad_result_files_are_refused(tmp_path, capsys, content):
    path = tmp_path / "bad.npz"
    if content is None:
        np.save(tmp_path / "bad.npy", np.zeros(3))
        path = tmp_path / "bad.npy"
    else:
        path.write_bytes(content)
    for command in (["play", str(path), "--once"], ["plot", str(path), "--out", str(tmp_path)]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert "is not an smcpin result file" in err and "Traceback" not in err


@pytest.mark.slow
def test_two_runs_side_by_side(lee_run, tmp_path):
    other = smcpin.simulate("lee1991", "ctm", duration=1.0)
    path, _ = record_html([lee_run, other], tmp_path / "two.html")  # same controller: numbered labels
    text = path.read_text()
    assert "ctm_1: lee1991" in text and "ctm_2: lee1991" in text


# -- figures --------------------------------------------------------------------------------
def test_a_quantity_of_many_channels_is_one_panel_with_every_channel(lee_run, tmp_path):
    """Up to MAX_PANELS channels a panel each; above, one panel with every channel drawn (a
    run's in one colour), where a file with a signal of 3000 channels drew 3000 panels for
    minutes; the PNG stays the size of one figure."""
    import dataclasses

    from smcpin.plotting import MAX_PANELS, plot_quantity

    n = len(lee_run.time)
    wide = np.outer(np.linspace(0.0, 1.0, n), np.arange(1.0, 3001.0))
    signals = {"wide": wide, "few": wide[:, :MAX_PANELS]}
    run = dataclasses.replace(lee_run, signals=signals, signal_units={"wide": "N m"})
    fig = plot_quantity(run, "few")
    assert len(fig.axes) == MAX_PANELS
    fig = plot_quantity([run, run], "wide", labels=["a", "b"])
    (ax,) = fig.axes
    assert len(ax.lines) == 2 * 3000 and ax.get_ylabel() == "wide\n[N m]"
    np.testing.assert_allclose(ax.lines[2999].get_ydata(), wide[:, 2999])
    assert len({line.get_color() for line in ax.lines[:3000]}) == 1 and ax.get_legend() is not None
    files = run.plot(tmp_path)
    assert 10_000 < next(p for p in files if p.name == "ctm_wide.png").stat().st_size < 2_000_000


@pytest.mark.slow
def test_plot_writes_error_command_and_signals_with_units(lee_run, tmp_path):
    from smcpin.plotting import plot_quantity

    files = lee_run.plot(tmp_path)
    assert sorted(p.name for p in files) == ["ctm_command.png", "ctm_error.png"]
    assert all(p.stat().st_size > 10_000 for p in files)
    smc = smcpin.simulate("lee1991", "smc-thm2", duration=0.5)
    files = smc.plot(tmp_path / "smc")
    assert sorted(p.name for p in files) == [f"smc-thm2_{q}.png" for q in ("command", "error", "n", "s", "tau_D")]
    fig = plot_quantity(smc, "tau_D")
    assert [ax.get_ylabel() for ax in fig.axes] == ["tau_D[1]\n[N m]", "tau_D[2]\n[N m]"]
    with pytest.raises(smcpin.InputError, match="cannot create"):
        smc.plot(tmp_path / "missing" / "figs")
    fig = plot_quantity(lee_run, "error")
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["joint1\n[rad]", "joint2\n[rad]"]
    assert "ctm" in fig._suptitle.get_text()  # the controller is named
    fig2 = plot_quantity([lee_run, lee_run], "command", labels=["a", "b"])
    assert [ax.get_ylabel() for ax in fig2.axes] == ["joint1\n[N m]", "joint2\n[N m]"]
    assert len(fig2.axes[0].lines) == 2


def test_signals_with_the_same_safe_name_get_a_figure_each(lee_run, tmp_path):
    """Signal names that differ only in characters a file name cannot hold ("s/x", "s_x")
    or in case ("S_X", and "ERROR" beside the tracking error's figure), each get their own
    figure file: none overwrites another."""
    import dataclasses

    n = len(lee_run.time)
    signals = {name: np.full((n, 1), float(k)) for k, name in enumerate(["s/x", "s_x", "S_X", "ERROR"])}
    run = dataclasses.replace(lee_run, signals=signals, signal_units=dict.fromkeys(signals, "rad"))
    files = run.plot(tmp_path)
    names = [p.name for p in files]
    assert names == [
        "ctm_error.png",
        "ctm_command.png",
        "ctm_s_x.png",
        "ctm_s_x_2.png",
        "ctm_S_X_3.png",
        "ctm_ERROR_2.png",
    ]
    assert len({p.read_bytes() for p in files}) == len(files)


def test_plot_command_line(lee_run, tmp_path, capsys):
    npz = tmp_path / "run.npz"
    lee_run.save(npz)
    assert main(["plot", str(npz), "--out", str(tmp_path / "figs")]) == 0
    assert (tmp_path / "figs" / "ctm_error.png").is_file()
    assert main(["plot", str(tmp_path / "missing.npz")]) == 2
    assert "result file not found" in capsys.readouterr().err
    trap = tmp_path / "trap"  # a figure's name there links to the result: refused, the result kept
    trap.mkdir()
    (trap / "ctm_error.png").symlink_to(npz)
    before = npz.read_bytes()
    assert main(["plot", str(npz), "--out", str(trap)]) == 2
    assert "holds ctm_error.png, which is the result file this command reads" in capsys.readouterr().err
    assert npz.read_bytes() == before


# -- in a real browser ----------------------------------------------------------------------
def _robot_drawn_fraction(driver) -> float:
    """Share of the pixels the robots account for: the page with and without the smcpin node
    (same camera, same grid), so the camera move alone cannot pass for a drawn robot. The
    thin lee1991 arm covers about 0.65 % of an 800 x 600 page, hidden it covers 0."""
    show = (
        "const n = viewer.scene_tree.find(['meshcat', 'smcpin']); n.set_property('visible', arguments[0]);"
        "viewer.set_dirty();"
    )
    driver.execute_script(show, False)
    time.sleep(0.5)
    without = screenshot(driver)
    driver.execute_script(show, True)
    time.sleep(0.5)
    return changed_fraction(screenshot(driver), without)


@pytest.mark.slow
@pytest.mark.browser
def test_live_page_shows_the_robot_and_follows_the_playback(lee_run):
    robot = smcpin.load_robot("lee1991")
    names = sorted(obj.name for obj in robot.visual_model.geometryObjects)
    with MeshcatServer() as server, chromium() as driver:
        driver.get(server.web_url)
        wait_for(lambda: driver.execute_script("return typeof viewer !== 'undefined'"))
        player = Player(lee_run, server=server)
        root = ["meshcat", "smcpin", "ctm"]
        visuals = [*root, "robot", "visuals"]
        # the scene tree holds exactly the model's visual geometries, the ghost and the paths
        assert sorted(wait_for(lambda: node_children(driver, visuals))) == names
        assert sorted(node_children(driver, [*root, "reference", "visuals"])) == names
        assert sorted(node_children(driver, [*root, "paths"])) == ["actual", "reference"]
        time.sleep(1.0)
        assert _robot_drawn_fraction(driver) > 0.003
        # play it (fast), then check the displayed pose against Pinocchio's at the end
        player.play(speed=10.0)
        q_end = lee_run.q[-1]
        link = "link2_0"
        expected = three_from_world(_placement(robot, q_end, link))
        assert not np.allclose(expected, three_from_world(_placement(robot, lee_run.q[0], link)), atol=1e-3)
        wait_for(lambda: np.allclose(world_position(driver, [*visuals, link]), expected, atol=1e-6), timeout=10)
        _assert_pose(driver, [*visuals, link], _pose(robot, q_end, link))
        # the ghost shows the reference configuration
        q_ref_end = lee_run.reference[-1]
        _assert_pose(driver, [*root, "reference", "visuals", link], _pose(robot, q_ref_end, link))
        # and a jump to a time in the middle
        k = 400
        player.seek(lee_run.time[k])
        expected = three_from_world(_placement(robot, lee_run.q[k], link))
        wait_for(lambda: np.allclose(world_position(driver, [*visuals, link]), expected, atol=1e-6), timeout=10)
        _assert_pose(driver, [*visuals, link], _pose(robot, lee_run.q[k], link))
        player.close()


@pytest.mark.slow
@pytest.mark.browser
def test_recording_plays_offline_with_the_runs_duration_and_poses(lee_run, tmp_path):
    robot = smcpin.load_robot("lee1991")
    path, _ = record_html(lee_run, tmp_path / "run.html", fps=25.0)
    with chromium(offline=True) as driver:
        driver.get(path.as_uri())
        visuals = ["meshcat", "smcpin", "ctm", "robot", "visuals"]
        assert sorted(wait_for(lambda: node_children(driver, visuals))) == sorted(
            obj.name for obj in robot.visual_model.geometryObjects
        )
        duration = wait_for(lambda: driver.execute_script("return viewer.animator.duration"))
        assert duration == pytest.approx(lee_run.time[-1], abs=1 / 25.0)
        time.sleep(1.0)
        assert _robot_drawn_fraction(driver) > 0.003  # the robot is drawn
        link = "link2_0"
        for t in (0.4, 0.8):  # key frames at 25 fps
            driver.execute_script("viewer.animator.pause(); viewer.animator.seek(arguments[0]);", t)
            k = int(np.searchsorted(lee_run.time, t + 1e-9)) - 1
            _assert_pose(driver, [*visuals, link], _pose(robot, lee_run.q[k], link))


@pytest.mark.slow
@pytest.mark.browser
def test_recording_of_a_mesh_arm_renders_offline(tmp_path):
    """UR5: meshes embedded in the file load (asynchronously) with no network."""
    robot = smcpin.load_robot("ur5")
    run = smcpin.simulate(robot, "ctm", duration=0.5)
    path, size = record_html(run, tmp_path / "ur5.html", fps=10.0)
    assert size > 1_000_000  # the meshes are in the file
    with chromium(offline=True) as driver:
        driver.get(path.as_uri())
        visuals = ["meshcat", "smcpin", "ctm", "robot", "visuals"]
        names = sorted(obj.name for obj in robot.visual_model.geometryObjects)
        assert sorted(wait_for(lambda: node_children(driver, visuals))) == names
        count = "let c = 0; viewer.scene.traverse(o => { if (o.isMesh) c++; }); return c;"
        wait_for(lambda: driver.execute_script(count) >= len(names), timeout=60)
        time.sleep(1.0)
        assert _robot_drawn_fraction(driver) > 0.003
        driver.execute_script("viewer.animator.pause(); viewer.animator.seek(0.3);")
        link = names[-1]
        _assert_pose(driver, [*visuals, link], _pose(robot, run.q[300], link))


def _start_play(npz, tmp_path):
    import subprocess
    import sys

    proc = subprocess.Popen(  # (-X faulthandler: a hung player shows where, on SIGABRT: _ended)
        [sys.executable, "-X", "faulthandler", "-m", "smcpin.cli", "play", str(npz)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    line = proc.stdout.readline()
    assert "meshcat viewer: http://127.0.0.1:" in line and "Ctrl-C" in line
    servers = [
        c
        for c in psutil.Process(proc.pid).children(recursive=True)
        if "smcpin._meshcat_server" in " ".join(c.cmdline())
    ]
    assert len(servers) == 1
    return proc, servers[0]


def _gone(process, timeout=10.0):
    try:
        process.wait(timeout)
    except psutil.NoSuchProcess:
        pass
    return not process.is_running() or process.status() == psutil.STATUS_ZOMBIE


@pytest.mark.slow
def test_play_serves_until_ctrl_c_then_stops_its_server(lee_run, tmp_path):
    import signal

    npz = tmp_path / "run.npz"
    lee_run.save(npz)
    proc, server = _start_play(npz, tmp_path)
    time.sleep(1.5)
    assert proc.poll() is None  # still looping
    proc.send_signal(signal.SIGINT)
    assert _ended(proc, 20) == 130
    assert _gone(server)


def _ended(proc, timeout):
    """``proc``'s exit status within ``timeout`` [s]; else it fails with the player's Python
    stack (faulthandler's dump on SIGABRT) and what it wrote."""
    import signal
    import subprocess

    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        out, err = proc.communicate(timeout=10)
        pytest.fail(f"the player did not end within {timeout} s; it wrote:\n{out}\n{err}")


@pytest.mark.slow
def test_a_killed_player_leaves_no_orphan_server(lee_run, tmp_path):
    npz = tmp_path / "run.npz"
    lee_run.save(npz)
    proc, server = _start_play(npz, tmp_path)
    proc.kill()  # SIGKILL: no chance to clean up; the server must go with it
    proc.wait(timeout=10)
    assert _gone(server)


# -- framing and the time shown --------------------------------------------------------------
def _assert_framed(extents):
    """Every vertex of the robots, ghosts and paths over the poses ``extents`` were taken at
    is in the window (normalized device coordinates within -1..1, none behind the camera),
    and together they fill a good part of it, around its middle. meshcat's default camera
    (3 m off, at the origin) fails the filling, the camera looking at the origin (the
    robots' base) fails the centring."""
    lo = np.min([e["lo"] for e in extents], axis=0)
    hi = np.max([e["hi"] for e in extents], axis=0)
    assert all(e["count"] > 1000 and e["behind"] == 0 for e in extents)
    assert (lo > -1).all() and (hi < 1).all(), (lo, hi)  # all of it in view
    assert (hi - lo).max() > 0.9, (lo, hi)  # not a speck: half the window or more one way
    assert np.abs(0.5 * (lo + hi)).max() < 0.2, (lo, hi)  # around the middle


def _framing_fails_for(driver, position, target, seek):
    """The check of :func:`_assert_framed` rejects a camera at ``position`` looking at
    ``target`` (three.js axes): it can tell a wrong camera."""
    driver.execute_script(
        "viewer.camera.position.set(...arguments[0]); viewer.controls.target.set(...arguments[1]);"
        "viewer.controls.update(); viewer.set_dirty();",
        position,
        target,
    )
    extents = []
    for t in (0.0, 1.0):
        seek(t)
        extents.append(projected_extent(driver, ["meshcat", "smcpin"]))
    with pytest.raises(AssertionError):
        _assert_framed(extents)


def _old_camera(reach: float, width: float) -> list[float]:
    """Where the camera stood before it framed the robots: looking at the origin."""
    d = max(1.6 * reach, 0.45 * width + 0.8 * reach)
    u = np.array([0.2, 0.35, 1.0])
    return (d * u / np.linalg.norm(u)).tolist()


def test_fit_camera_sees_every_point_within_the_fill():
    rng = np.random.default_rng(7)
    points = rng.normal(size=(200, 3)) * [0.6, 0.1, 0.3] + [0.4, -0.2, 0.5]
    position, target = fit_camera(points, fov=75.0, aspect=4 / 3, fill=0.85)
    np.testing.assert_allclose(target, 0.5 * (points.min(axis=0) + points.max(axis=0)))
    # project with a look-at camera built here: x right, y up, looking at the target
    forward = (target - position) / np.linalg.norm(target - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    q = points - position
    depth = q @ forward
    x = (q @ right) / depth / (np.tan(np.radians(37.5)) * 4 / 3)
    y = (q @ up) / depth / np.tan(np.radians(37.5))
    assert (depth > 0).all()
    assert max(np.abs(x).max(), np.abs(y).max()) == pytest.approx(0.85)  # the tightest that fits
    np.testing.assert_allclose(np.cross(position - target, [0.2, -1.0, 0.35]), 0, atol=1e-12)  # from the side asked
    with pytest.raises(smcpin.InputError, match="not vertical"):
        fit_camera(points, direction=(0.0, 0.0, 1.0))


@pytest.fixture(scope="module")
def smc_run():
    return smcpin.simulate("lee1991", "smc-thm2", duration=1.0)


@pytest.mark.slow
@pytest.mark.browser
def test_recording_frames_the_robots_and_shows_the_time(lee_run, smc_run, tmp_path):
    path, _ = record_html([lee_run, smc_run], tmp_path / "two.html", fps=25.0)
    with chromium(offline=True) as driver:
        driver.get(path.as_uri())
        wait_for(lambda: driver.execute_script("return viewer.animator.duration > 0"))
        wait_for(lambda: len(node_children(driver, ["meshcat", "smcpin", "smc-thm2", "robot", "visuals"])) == 5)
        wait_for(lambda: shown_time(driver))

        # the time box follows the animation as it plays, at the animator's own time
        log = driver.execute_async_script(
            """const done = arguments[arguments.length - 1];
               viewer.animator.reset(); viewer.animator.play();
               const log = [], t0 = performance.now();
               (function poll() {
                 log.push([viewer.animator.time, document.getElementById('smcpin-time').textContent]);
                 // 1.6 s at least (the 1-s run, and a hold at its end), until the end is shown
                 // (a browser starved by a loaded machine plays slower), 20 s at most
                 const waited = performance.now() - t0, text = log[log.length - 1][1];
                 if (waited < 1600 || (!text.startsWith('t = 1.000 s') && waited < 20000)) {
                   setTimeout(poll, 100);
                 } else { done(log); }
               })();"""
        )
        shown = [float(text.split()[2]) for _, text in log[1:]]
        assert all(b >= a for a, b in itertools.pairwise(shown))
        # several distinct times (a browser starved by a loaded machine polls seldom: 3 at least)
        assert len(set(shown)) >= 3 and shown[-1] == pytest.approx(1.0)
        assert all(abs(float(text.split()[2]) - t) < 0.05 for t, text in log[1:])
        assert log[-1][1] == "t = 1.000 s / 1.000 s"

        # a paused, sought recording shows the time of the poses it draws
        def seek(t):
            driver.execute_script("viewer.animator.pause(); viewer.animator.seek(arguments[0]);", t)
            wait_for(lambda: shown_time(driver) == (round(t, 3), 1.0), timeout=30, interval=0.05)

        seek(0.4)
        # the camera frames both robots over their whole motion
        wait_for(lambda: driver.execute_script("return viewer.controls.target.length() > 0.01"))
        extents = []
        for t in np.linspace(0.0, 1.0, 6):
            seek(float(t))
            extents.append(projected_extent(driver, ["meshcat", "smcpin"]))
        _assert_framed(extents)
        _framing_fails_for(driver, [3.0, 1.0, 0.0], [0.0, 0.0, 0.0], seek)  # meshcat's default
        _framing_fails_for(driver, _old_camera(0.46, 2.2 * 0.46), [0.0, 0.0, 0.0], seek)


@pytest.mark.slow
@pytest.mark.browser
def test_live_page_frames_the_robot_shows_the_time_and_plays_in_the_background(lee_run):
    with MeshcatServer() as server, chromium() as driver:
        driver.get(server.web_url)
        wait_for(lambda: driver.execute_script("return typeof viewer !== 'undefined'"))
        player = Player(lee_run, server=server)
        assert player.show(300)._repr_html_() == (
            f'<iframe src="{server.web_url}" style="width: 100%; height: 300px; border: none" '
            'allow="fullscreen"></iframe>'
        )
        wait_for(lambda: len(node_children(driver, ["meshcat", "smcpin", "ctm", "robot", "visuals"])) == 5)
        assert wait_for(lambda: shown_time(driver)) == (0.0, 1.0)

        def seek(t):
            player.seek(t)
            wait_for(lambda: shown_time(driver) == (round(t, 3), 1.0), timeout=30, interval=0.05)

        extents = []
        for t in np.linspace(0.0, 1.0, 4):
            seek(float(t))
            extents.append(projected_extent(driver, ["meshcat", "smcpin"]))
        _assert_framed(extents)

        # in the background: play() returns at once, the page's time advances meanwhile
        started = time.monotonic()
        player.play(speed=0.1, block=False)  # 10 s for the run
        assert time.monotonic() - started < 0.5 and player.playing
        # it starts again from 0 (the page showed 1.0 last), then moves on by itself, however
        # slowly a loaded machine draws it
        seen = [wait_for(lambda: (t := shown_time(driver)[0]) < 1.0 and (t,), interval=0.05)[0]]
        for _ in range(3):
            seen.append(wait_for(lambda: (t := shown_time(driver)[0]) > seen[-1] and (t,), interval=0.05)[0])
        assert seen[-1] < 1.0 and player.playing, seen
        player.stop()
        assert not player.playing
        stopped = shown_time(driver)
        time.sleep(0.4)
        assert shown_time(driver) == stopped and stopped[0] < 1.0  # it stopped where it was
        _framing_fails_for(driver, _old_camera(0.46, 0.0), [0.0, 0.0, 0.0], seek)
        player.close()
