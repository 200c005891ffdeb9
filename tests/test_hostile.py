"""Hostile output paths and late errors: what a write points at survives it, and a command
that cannot finish says so before it runs, in one line with status 2."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import threading

import pytest

import smcpin
from smcpin._io import write_text_atomic
from smcpin.cli import main

QUICK = ["simulate", "--robot", "lee1991", "--controller", "ctm", "--duration", "0.02"]


def _one_line_error(capsys, *words):
    return _one_line_error_text(capsys.readouterr().err, *words)


def test_a_symlink_is_written_through_and_stays_a_link(tmp_path, capsys):
    target = tmp_path / "real.json"
    target.write_text("old")
    os.chmod(target, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert main([*QUICK, "--json", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text())["runs"][0]["controller"] == "ctm"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # the file keeps its permissions
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to(tmp_path / "new.json")
    assert main([*QUICK, "--json", str(dangling)]) == 0
    assert dangling.is_symlink() and json.loads((tmp_path / "new.json").read_text())["runs"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling.json", "link.json", "new.json", "real.json"]


def test_a_fifo_is_written_in_place_not_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    write_text_atomic(fifo, '{"x": 1}')
    reader.join(timeout=10)
    assert got == [b'{"x": 1}'] and stat.S_ISFIFO(os.stat(fifo).st_mode)


@pytest.mark.slow
def test_json_to_stdout_on_a_pipe(tmp_path):
    """``--json /dev/stdout`` writes the JSON into the pipe the caller reads."""
    done = subprocess.run(
        [sys.executable, "-m", "smcpin.cli", *QUICK, "--json", "/dev/stdout"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    start = done.stdout.index("\n{") + 1  # after the metrics table
    decoded, _ = json.JSONDecoder().raw_decode(done.stdout[start:])
    assert decoded["runs"][0]["status"] == "completed"


def test_two_outputs_on_one_path_are_refused_before_the_run(tmp_path, capsys):
    path = tmp_path / "out"
    assert main([*QUICK, "--json", str(path), "--save", str(path)]) == 2
    _one_line_error(capsys, "--json", "--save", "name the same file")
    link = tmp_path / "alias"
    link.symlink_to(path)
    assert main([*QUICK, "--json", str(link), "--html", str(path)]) == 2
    _one_line_error(capsys, "name the same file")
    assert not path.exists()
    assert main(["matrix", "--robot", "lee1991", "--controller", "ctm", "--json", str(path), "--png", str(path)]) == 2
    _one_line_error(capsys, "--png")
    assert main(["reproduce", "lee1991", "--out", str(tmp_path / "r"), "--json", str(path), "--html", str(path)]) == 2
    _one_line_error(capsys, "name the same file")
    assert not (tmp_path / "r").exists()


def test_an_output_never_replaces_a_file_the_command_reads(tmp_path, capsys):
    """An output path naming the URDF, the reference or the result a command reads (also
    through a symlink) is refused before the run, and the input is left as it was."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(smcpin.load_robot("lee1991").urdf_path.read_bytes())
    reference = tmp_path / "ref.csv"
    reference.write_text("t,q1,q2\n0,0,0\n0.05,0.01,0.02\n0.1,0.02,0.03\n")
    alias = tmp_path / "alias.urdf"
    alias.symlink_to(urdf)
    before = {p: p.read_bytes() for p in (urdf, reference)}
    run = ["simulate", "--robot", str(urdf), "--duration", "0.05", "-q"]
    for flag, path, source in [
        ("--save", urdf, "--robot"),
        ("--json", alias, "--robot"),
        ("--html", urdf, "--robot"),
        ("--save", reference, "--reference"),
    ]:
        assert main([*run, "--reference", str(reference), flag, str(path)]) == 2, flag
        _one_line_error(capsys, flag, f"is the {source} file this command reads")
    for flag, path, source in [("--save", reference, "--reference")]:  # a file with options after it
        assert main([*run, "--reference", f"{reference} degree=5", flag, str(path)]) == 2, flag
        _one_line_error(capsys, flag, f"is the {source} file this command reads")
    assert {p: p.read_bytes() for p in before} == before
    saved = tmp_path / "run.npz"
    assert main([*run, "--save", str(saved)]) == 0
    capsys.readouterr()
    assert main(["sweep", "--robot", str(urdf), "--controller", "ctm", "--duration", "0.05", "--json", str(urdf)]) == 2
    _one_line_error(capsys, "--robot file")
    assert urdf.read_bytes() == before[urdf]


def test_an_output_never_replaces_a_users_law_or_a_sweeps_own_files(tmp_path, capsys, monkeypatch):
    """The source file of a law given as module:Class is an input like the URDF (simulate,
    sweep, matrix refuse an output onto it); a sweep's --json inside the sweep's folder
    would replace its description or journal, or leave a file the next run refuses: it is
    refused, and the folder resumes as it was."""
    law = tmp_path / "mylaw.py"
    law.write_text("from smcpin.controllers import ComputedTorque\n\n\nclass Mine(ComputedTorque):\n    name = 'm'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(tmp_path)
    text = law.read_bytes()
    quick = ["--robot", "lee1991", "--controller", "mylaw:Mine", "--duration", "0.05", "-q"]
    for argv in (
        ["simulate", *quick, "--json", "mylaw.py"],
        ["simulate", *quick, "--save", str(law)],
        ["sweep", *quick, "--payload", "0:1:2", "--json", "./mylaw.py"],
        ["matrix", "--robot", "lee1991", "--controller", "mylaw:Mine", "--json", "mylaw.py"],
    ):
        assert main(argv) == 2, argv
        _one_line_error(capsys, "is the --controller file this command reads")
    assert law.read_bytes() == text
    sweep = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.05"]
    assert main([*sweep, "--out", "s"]) == 0
    before = {f.name: f.read_bytes() for f in (tmp_path / "s").iterdir()}
    for inside in ("s/sweep.json", "s/samples.jsonl", "s/report.json"):
        assert main([*sweep, "--out", "s", "--json", inside]) == 2, inside
        _one_line_error(capsys, "inside the sweep's folder s")
    assert {f.name: f.read_bytes() for f in (tmp_path / "s").iterdir()} == before
    assert main([*sweep, "--out", "s", "--json", "report.json"]) == 0
    assert "resumed: 2 samples" in capsys.readouterr().out
    urdf = tmp_path / "arm.urdf"  # the sweep's figure made a link to its URDF: refused, the file kept
    urdf.write_bytes(smcpin.load_robot("lee1991").urdf_path.read_bytes())
    on_file = ["sweep", "--robot", "arm.urdf", "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.05"]
    assert main([*on_file, "--out", "t", "-q"]) == 0
    (tmp_path / "t" / "error_vs_payload.png").unlink()
    (tmp_path / "t" / "error_vs_payload.png").symlink_to(urdf)
    assert main([*on_file, "--out", "t", "-q"]) == 2
    _one_line_error(capsys, "the sweep's figure", "is the --robot file this command reads")
    assert urdf.read_bytes() == smcpin.load_robot("lee1991").urdf_path.read_bytes()


def test_a_folder_or_socket_is_not_an_output(tmp_path, capsys):
    import socket

    assert main([*QUICK, "--json", str(tmp_path)]) == 2
    _one_line_error(capsys, "is a folder")
    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(path))
        assert main([*QUICK, "--json", str(path)]) == 2
        _one_line_error(capsys, "neither a file, a device nor a pipe")
        assert stat.S_ISSOCK(os.stat(path).st_mode)


def test_a_sweep_journal_that_is_a_symlink_is_refused(tmp_path, capsys):
    folder = tmp_path / "sweep"
    folder.mkdir()
    elsewhere = tmp_path / "elsewhere.txt"
    elsewhere.write_text("keep\n")
    (folder / "samples.jsonl").symlink_to(elsewhere)
    argv = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.05"]
    assert main([*argv, "--out", str(folder)]) == 2
    _one_line_error(capsys, "samples.jsonl is a symlink")
    assert elsewhere.read_text() == "keep\n"


def test_reproduce_checks_its_robot_and_outputs_before_running(tmp_path, capsys):
    assert main(["reproduce", "lee1991", "--robot", "panda", "--out", str(tmp_path / "r")]) == 2
    _one_line_error(capsys, "2-joint experiment", "panda has 7 joints")
    assert main(["reproduce", "ferrara2007", "--out", str(tmp_path / "missing" / "r")]) == 2
    _one_line_error(capsys, "does not exist")
    html = str(tmp_path / "no" / "x.html")
    assert main(["reproduce", "jezernik1994", "--out", str(tmp_path / "r"), "--html", html]) == 2
    _one_line_error(capsys, "--html", "does not exist")
    assert not (tmp_path / "r").exists()  # nothing was run or written


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders: there is nothing to refuse")
def test_reproduce_refuses_a_read_only_out_folder_before_running(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert main(["reproduce", "lee1991", "--out", str(locked / "r")]) == 2
        _one_line_error(capsys, "not writable")
    finally:
        locked.chmod(0o700)


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc, a folder no file can be made in")
def test_a_folder_no_file_can_be_made_in_is_refused_before_the_run(tmp_path, capsys):
    """Even for root, whom permission bits do not stop, a folder where no file can be made
    (a virtual file system) is refused before the run, naming it; a write that fails after
    all names the file asked for, not the temporary one it was written through."""
    import smcpin

    assert main([*QUICK, "--json", "/proc/run.json"]) == 2
    _one_line_error(capsys, "--json /proc/run.json: folder /proc is not writable (")
    assert main(["reproduce", "lee1991", "--out", "/proc/lee"]) == 2
    _one_line_error(capsys, "--out /proc/lee: folder /proc is not writable (")
    run = smcpin.simulate("lee1991", "ctm", duration=0.01)
    with pytest.raises(OSError) as caught:
        run.save("/proc/run.npz")
    assert caught.value.filename == "/proc/run.npz"


def test_a_long_file_name_is_written_and_one_too_long_is_refused_before_the_run(tmp_path, capsys):
    """A name as long as the folder allows is written (its temporary file's name is cut to
    fit); a longer one is refused before the run, not after it."""
    import smcpin

    longest = os.pathconf(tmp_path, "PC_NAME_MAX")
    run = smcpin.simulate("lee1991", "ctm", duration=0.01)
    fits = tmp_path / ("r" * (longest - 4) + ".npz")
    assert smcpin.load_result(run.save(fits)) == run
    too_long = tmp_path / ("r" * longest + ".npz")
    assert main([*QUICK, "--save", str(too_long)]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "--save" in captured.err and "File name too long" in captured.err
    assert "error_max" not in captured.out  # refused before the run


def test_messages_stay_one_short_line(tmp_path, capsys):
    assert main([*QUICK[:-2], "--control-dt", "1e-300"]) == 2
    assert len(_one_line_error(capsys, "above the limit")) < 300
    # a server address this machine cannot listen on: refused before the run, not after it
    assert main([*QUICK, "--play", "--host", "10.254.254.254"]) == 2
    captured = capsys.readouterr()
    assert "not an address of this machine" in captured.err and "error_max" not in captured.out
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    argv = ["simulate", "--robot", "lee1991", "--controller", "vsc-pi", "--duration", "0.01"]
    assert main([*argv, "--actuator", "dc-motor", "--motors", str(deep)]) == 2
    _one_line_error(capsys, "nested too deeply")
    binary = tmp_path / "motors.json"
    binary.write_bytes(b"\xff\xfe[1]")
    assert main([*argv, "--actuator", "dc-motor", "--motors", str(binary)]) == 2
    _one_line_error(capsys, "not UTF-8")


def test_a_missing_mesh_is_said_once_and_stops_a_recording_before_the_run(tmp_path, capsys):
    """A URDF whose meshes are missing simulates with one warning line; asking to show or
    record it is refused before the run, in one line naming the mesh and --package-dir."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        '<robot name="mm"><link name="base"/><link name="l1"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
        + "".join(f'<visual><geometry><mesh filename="meshes/gone{k}.stl"/></geometry></visual>' for k in range(8))
        + '<collision><geometry><mesh filename="package://nowhere/m.dae"/></geometry></collision></link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
        '<limit effort="10" velocity="5" lower="-3" upper="3"/></joint></robot>'
    )
    argv = ["simulate", "--robot", str(urdf), "--controller", "ctm", "--duration", "0.02"]
    assert main([*argv, "--html", str(tmp_path / "run.html")]) == 2
    captured = capsys.readouterr()
    assert "error_max" not in captured.out  # nothing ran
    line = _one_line_error_text(captured.err, "gone0.stl", "--package-dir")
    assert len(line) < 400 and not (tmp_path / "run.html").exists()
    from smcpin.errors import GeometryWarning

    with pytest.warns(GeometryWarning) as caught:
        assert main([*argv, "--save", str(tmp_path / "run.npz")]) == 0
    assert len([w for w in caught if w.category is GeometryWarning]) == 1
    capsys.readouterr()
    assert main(["play", str(tmp_path / "run.npz"), "--once"]) == 2  # refused before a server starts
    _one_line_error(capsys, "cannot show", "gone0.stl")


def _one_line_error_text(err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def _png() -> bytes:
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(b"\x00\xff\x00\x00"))
        + chunk(b"IEND", b"")
    )


DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_images>
    <image id="good"><init_from>good.png</init_from></image>
    <image id="passwd"><init_from>{secret}</init_from></image>
    <image id="up"><init_from>../../outside.png</init_from></image>
    <image id="fake"><init_from>fake.png</init_from></image>
  </library_images>
  <library_geometries><geometry id="tri"><mesh>
    <source id="pos"><float_array id="pa" count="9">0 0 0 0.1 0 0 0 0.1 0</float_array><technique_common>
      <accessor source="#pa" count="3" stride="3"><param name="X" type="float"/><param name="Y" type="float"/>
      <param name="Z" type="float"/></accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#tri"/></node></visual_scene>
  </library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"""


@pytest.mark.slow
def test_a_recording_inlines_only_the_robots_own_images(tmp_path, capsys):
    """A mesh naming a local file outside the robot's folders (or a file that is not an
    image) does not get it into the recording; its own texture does; one line says what
    was left out; the page names the URDF without the user's folders."""
    import base64

    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    meshes = tmp_path / "robot" / "meshes"
    meshes.mkdir(parents=True)
    (tmp_path / "robot" / "urdf").mkdir()
    good = _png()
    (meshes / "good.png").write_bytes(good)
    (tmp_path / "outside.png").write_bytes(_png()[:-4] + b"OUTS")  # an image, outside the robot
    (meshes / "fake.png").write_text("FAKE-IMAGE-SECRET")
    (meshes / "tri.dae").write_text(DAE.format(secret=secret))
    urdf = tmp_path / "robot" / "urdf" / "arm.urdf"
    urdf.write_text(
        '<robot name="tex"><link name="base"/><link name="l1"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
        f'<visual><geometry><mesh filename="{meshes / "tri.dae"}"/></geometry></visual></link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
        '<limit effort="10" velocity="5" lower="-3" upper="3"/></joint></robot>'
    )
    from smcpin.textures import TextureWarning

    html = tmp_path / "run.html"
    argv = ["simulate", "--robot", str(urdf), "--controller", "ctm", "--duration", "0.05", "--html", str(html)]
    with pytest.warns(TextureWarning, match=r"left out 3 texture\(s\)") as caught:
        assert main(argv) == 0
    assert len([w for w in caught if w.category is TextureWarning]) == 1  # once, for the robot and its ghost
    import re

    text = html.read_text()
    assert str(tmp_path) not in text  # the caption names the file, not the user's folders (the meshes may)
    # the scene travels as base64 msgpack blobs; the textures as data URIs inside them
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", text)
    assert blobs
    text = text + "".join(base64.b64decode(b).decode("latin-1") for b in blobs)
    assert base64.b64encode(good).decode() in text
    for leaked in (b"TOP-SECRET-CONTENT", b"FAKE-IMAGE-SECRET", (tmp_path / "outside.png").read_bytes()):
        assert base64.b64encode(leaked).decode() not in text and leaked.decode("latin-1") not in text
    assert (meshes / "tri.dae").read_text() == DAE.format(secret=secret)  # the robot's own files untouched


def test_sizes_beyond_their_limits_are_refused_up_front_naming_the_variable(monkeypatch, capsys):
    """Every size a user controls has a limit, raised by an environment variable: refused in
    one line before anything is built or run."""
    assert main(["simulate", "--robot", "chain-1000"]) == 2
    _one_line_error(capsys, "chain of 1000 links", "SMCPIN_MAX_DOF")
    assert main([*QUICK, "--settle", "100000"]) == 2
    _one_line_error(capsys, "SMCPIN_MAX_STEPS")
    sweep = ["sweep", "--robot", "lee1991", "--controller", "ctm"]
    assert main([*sweep, "--samples", "300000000"]) == 2
    _one_line_error(capsys, "SMCPIN_MAX_SWEEP_RUNS")
    assert main([*sweep, "--payload", "0:1:300000000"]) == 2
    _one_line_error(capsys, "asks for 300000000 values", "SMCPIN_MAX_SWEEP_RUNS")
    monkeypatch.setenv("SMCPIN_MAX_DOF", "3")
    assert main([*QUICK[:2], "chain-4", *QUICK[3:]]) == 2
    _one_line_error(capsys, "limit of 3")
    monkeypatch.setenv("SMCPIN_MAX_DOF", "lots")
    assert main(QUICK) == 2
    _one_line_error(capsys, "SMCPIN_MAX_DOF='lots': expected a positive integer")


@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
def test_a_sweeps_workers_end_with_it(tmp_path, sig):
    """Whatever signal ends a sweep on worker processes, its workers end with it (within a
    few seconds), the samples it finished stay on disk."""
    import signal
    import time

    import psutil

    argv = [sys.executable, "-m", "smcpin.cli", "sweep", "--robot", "panda", "--controller", "ctm"]
    argv += ["--payload", "0:1:40", "--duration", "2", "--workers", "2", "--no-batch", "--out", str(tmp_path / "s")]
    sweep = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    parent = psutil.Process(sweep.pid)
    deadline = time.monotonic() + 60
    workers: list[psutil.Process] = []
    while time.monotonic() < deadline and sweep.poll() is None:
        workers = [p for p in parent.children(recursive=True) if "spawn_main" in " ".join(p.cmdline())]
        journal = tmp_path / "s" / "samples.jsonl"
        if len(workers) >= 2 and journal.exists() and journal.stat().st_size > 0:  # the workers are at work
            break
        time.sleep(0.2)
    assert len(workers) >= 2, "the sweep's workers did not start"
    everyone = parent.children(recursive=True)
    sweep.send_signal(getattr(signal, sig))
    sweep.wait(timeout=30)
    _, alive = psutil.wait_procs(everyone, timeout=15)
    assert not alive, [p.cmdline() for p in alive]


@pytest.mark.slow
@pytest.mark.parametrize("arm, law, B", [("lee", "ctm", 1), ("lee", "vsc-pi", 3), ("panda", "smc-thm2", 1)])
def test_the_memory_estimate_is_what_a_run_holds(request, monkeypatch, arm, law, B):
    """The estimate that refuses a run too big for memory (SMCPIN_MAX_LOG_GIB) follows what
    a run really allocates per sample, measured with tracemalloc (which sees NumPy's
    buffers): between the measured growth and 1.5 times it, for a torque law on one rollout,
    a motor law (its current and acceleration logged) on three, and a law that computes
    signals after the run (Lee's residual n) on a 9-joint arm."""
    robot = request.getfixturevalue(arm)
    import tracemalloc

    import smcpin
    from smcpin.controllers import make_controller

    simulation = sys.modules["smcpin.simulate"]  # the module (smcpin.simulate is its function)
    estimates: list[int] = []
    estimate = simulation.memory_estimate
    monkeypatch.setattr(simulation, "memory_estimate", lambda N, **size: estimates.append(estimate(N, **size) / N) or 0)
    dt = make_controller(law).default_control_dt

    def peak(n: int) -> int:
        tracemalloc.start()
        try:
            results = smcpin.simulate_many(robot, law, duration=n * dt, uncertainties=[None] * B)
            assert len(results[0].time) == n + 1
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    small, large = 1000, 5000
    measured = (peak(large) - peak(small)) / (large - small)
    per_sample = estimates[-1]  # the run's whole estimate, made once the law's signals are known
    assert measured <= per_sample <= 1.5 * measured, (measured, per_sample)


def test_an_output_folder_that_is_a_dead_link_or_under_a_file_is_said_as_such(tmp_path, capsys, monkeypatch):
    """A folder output that is a link to nothing (a missing target, a loop) or whose parent
    is a file says so, where it said 'File exists' or 'folder ... does not exist'."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop1").symlink_to(tmp_path / "loop2")
    (tmp_path / "loop2").symlink_to(tmp_path / "loop1")
    (tmp_path / "afile").write_text("x")
    assert main(["simulate", "--robot", "lee1991", "--duration", "0.02", "-q", "--save", "run.npz"]) == 0
    sweep = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.02", "-q"]
    for out in ("dangling", "loop1"):
        for argv in (["plot", "run.npz", "--out", out], [*sweep, "--out", out]):
            assert main(argv) == 2, argv
            _one_line_error(capsys, f"{out} is a link to nothing")
    for argv in (["plot", "run.npz", "--out", "afile/sub"], [*sweep, "--out", "afile/sub"]):
        assert main(argv) == 2, argv
        _one_line_error(capsys, "afile is a file, not a folder")
    assert main(["simulate", "--robot", "lee1991", "--duration", "0.02", "-q", "--json", "afile/x.json"]) == 2
    _one_line_error(capsys, "--json afile/x.json: afile is a file, not a folder")


def test_a_write_that_fails_names_its_output_and_leaves_the_file_as_it_was(tmp_path, capsys, monkeypatch):
    """A full device (/dev/full) or a full disk under a file being replaced: the one line
    names the output, where it said only 'No space left on device'; the file keeps its old
    contents and no temporary file is left beside it."""
    import errno

    if os.path.exists("/dev/full"):
        assert main([*QUICK, "--json", "/dev/full"]) == 2
        _one_line_error(capsys, "No space left on device: /dev/full")
    report = tmp_path / "run.json"
    report.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    assert main([*QUICK, "--json", str(report)]) == 2
    _one_line_error(capsys, f"No space left on device: {report}")
    assert report.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["run.json"]
