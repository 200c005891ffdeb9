"""The command line: tables, JSON, saved results, and one-line errors with status 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import smcpin
from smcpin.cli import main
from smcpin.errors import ReferenceWarning


def test_robots_and_controllers_list(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ("lee1991", "ferrara2007", "chain-N", "panda", "ur5", "kinova"):
        assert name in out
    assert main(["controllers"]) == 0
    assert "ctm" in capsys.readouterr().out


def test_simulate_prints_metrics_and_writes_json_and_result(tmp_path, capsys):
    json_path, npz = tmp_path / "run.json", tmp_path / "run.npz"
    code = main(
        [
            "simulate",
            "--robot",
            "lee1991",
            "--controller",
            "ctm",
            "--payload",
            "0.5@tip",
            "--mass-error",
            "0.1",
            "--length-error",
            "0.1",
            "--delay",
            "0.002",
            "--duration",
            "0.5",
            "--json",
            str(json_path),
            "--save",
            str(npz),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "error_max [rad]" in out and "control_tv [N m/s]" in out and "joint2" in out
    doc = json.loads(json_path.read_text())
    (run,) = doc["runs"]
    assert run["id"] == "ctm" and run["robot"] == "lee1991" and run["controller"] == "ctm"
    assert set(run["timing"]) == {"steps", "loop_s", "rollouts"} and run["timing"]["steps"] == 501
    assert run["timing"]["rollouts"] == 1 and run["divergence"] is None
    assert len(run["metrics"]["error_max"]) == 2
    assert run["settings"]["uncertainty"]["payloads"][0]["frame"] == "tip"
    assert run["settings"]["delay"] == 0.002
    # the JSON and the saved result agree with the API on the same settings
    result = smcpin.load_result(npz)
    np.testing.assert_allclose(run["metrics"]["error_max"], result.metrics()["error_max"])


def test_simulate_gains_reference_integrator(capsys):
    code = main(
        [
            "simulate",
            "--robot",
            "chain-3",
            "--gain",
            "Kp=100,200,300",
            "--gain",
            "Kv=20",
            "--reference",
            "sinusoid amplitude=0.1 frequency=1 offset=0.3,-0.4,0.3",
            "--integrator",
            "euler",
            "--sim-dt",
            "0.0005",
            "--duration",
            "0.2",
        ]
    )
    assert code == 0
    assert "joint3" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "nope"], "unknown robot 'nope'"),
        (["--robot", "/nonexistent/arm.urdf"], "URDF file not found"),
        (["--controller", "pid"], "unknown controller 'pid'"),
        (["--gain", "Kp=-1"], "Kp must be positive"),
        (["--gain", "Kp"], "not of the form NAME=VALUE"),
        (["--gain", "Kp=strong"], "gain Kp must be numeric (default 400.0), got 'strong'"),
        (["--gain", "Kp=nan"], "Kp must be finite"),
        (["--gain", "Kp=400,400,400"], "Kp has shape (3,)"),
        (["--duration", "abc"], "invalid float value"),
        (["--duration", "-2"], "duration must be positive"),
        (["--duration", "1e9"], "SMCPIN_MAX_STEPS"),
        (["--robot", "chain-90", "--duration", "19000"], "GiB in memory"),
        (["--control-dt", "0"], "control_dt must be positive"),
        (["--sim-dt", "0.0003"], "must divide the control period"),
        (["--sim-dt", "1e-12", "--duration", "0.01"], "1e+09 is above the limit of 5e+07; set SMCPIN_MAX_SIM_STEPS"),
        (["--sim-dt", "1e-320", "--duration", "0.01"], "inf is above the limit of 5e+07; set SMCPIN_MAX_SIM_STEPS"),
        (["--sim-dt", "1e-306", "--duration", "1000"], "1e+303 is above the limit of 5e+07; set SMCPIN_MAX_SIM_STEPS"),
        (["--delay", "0.0005"], "multiple of the control period"),
        (["--delay", "5"], "must be shorter than the run"),
        (["--payload", "heavy"], "KG[@FRAME]"),
        (["--payload", "-1"], "payload mass must be positive"),
        (["--payload", "1@wrist"], "unknown frame 'wrist'"),
        (["--mass-error", "x"], "'x' is not a number"),
        (["--mass-error", "0.1,0.1,0.1"], "mass error has shape (3,)"),
        (["--length-error", "1.5"], "must be below 1"),
        (["--random-error", "0.1", "--seed", "-1"], "seed must be a non-negative integer"),
        (["--noise-q", "0.1", "--seed", "-1"], "seed must be a non-negative integer"),
        (["--noise-q", "-0.1"], "noise_q must be non-negative"),
        (["--reference", "spiral"], "unknown reference kind"),
        (["--reference", "cycloidal start=0,0"], "needs end, duration"),
        (["--integrator", "verlet"], "invalid choice"),
        (["--q0", "0,0,0"], "q0 has shape"),
        (["--lock-joints", "joint1,joint2"], "without a movable joint"),
        (["--lock-joints", "elbow"], "unknown joint 'elbow'"),
        (["--robot", "ferrara2007", "--lock-joints", "motor2_rotor_joint"], "is a mimic joint"),
        (["--package-dir", "/nonexistent/meshes"], "package directory not found"),
        (["--save", "/"], "is a folder"),
        (["--json", "/nonexistent/dir/run.json"], "does not exist"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    try:
        code = main(["simulate", "--duration", "0.05", *argv])
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


@pytest.mark.slow
def test_malformed_urdf_from_the_console_script(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    proc = subprocess.run(
        [sys.executable, "-m", "smcpin.cli", "simulate", "--robot", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "malformed URDF" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_divergence_exits_1_and_saves_the_partial_result(tmp_path, capsys):
    npz = tmp_path / "partial.npz"
    js = tmp_path / "partial.json"
    code = main(
        ["simulate", "--gain", "Kp=1e7", "--gain", "Kv=1e4", "--no-saturation", "--save", str(npz), "--json", str(js)]
    )
    assert code == 1
    err = capsys.readouterr().err
    assert "simulation diverged at t = " in err and "Traceback" not in err
    assert ".result" not in err  # the Python API's remark is not the command line's
    assert f"partial result ({len(smcpin.load_result(npz).time)} samples) saved to {npz}" in err
    partial = smcpin.load_result(npz)
    assert partial.status == "diverged" and 0 < len(partial.time) < 2001
    (run,) = json.loads(js.read_text())["runs"]
    assert run["status"] == "diverged" and "diverged at t" in run["error"] and ".result" not in run["error"]
    assert run["timing"]["steps"] == len(partial.time)


def test_reference_defaults_start_at_the_robot(capsys, tmp_path):
    npz = tmp_path / "r.npz"
    assert (
        main(
            [
                "simulate",
                "--robot",
                "lee1991",
                "--reference",
                "quintic end=0.5,-0.5 duration=1",
                "--duration",
                "1",
                "--save",
                str(npz),
            ]
        )
        == 0
    )
    result = smcpin.load_result(npz)
    np.testing.assert_allclose(result.reference[0], [0.0, 0.0])
    np.testing.assert_allclose(result.reference[-1], [0.5, -0.5])


def test_a_reference_file_is_simulated_whole_unless_a_duration_cuts_it(capsys, tmp_path):
    """Without --duration the run covers the file's whole motion (to the next control
    period); a --duration that ends it earlier says so in one warning line."""
    csv, npz = tmp_path / "move.csv", tmp_path / "r.npz"
    csv.write_text("t,q1,q2\n0,0,0\n1.5,0.5,-0.5\n3.2004,1.0,0.2\n")
    assert main(["simulate", "--robot", "lee1991", "--reference", str(csv), "--save", str(npz), "-q"]) == 0
    whole = smcpin.load_result(npz)
    assert whole.duration == pytest.approx(3.201, abs=1e-12)
    np.testing.assert_allclose(whole.reference[-1], [1.0, 0.2], atol=1e-12)
    with pytest.warns(ReferenceWarning, match=r"moves until 3.2004 s but the run lasts 2 s: the last 1.2004 s"):
        assert main(["simulate", "--robot", "lee1991", "--reference", str(csv), "--duration", "2", "-q"]) == 0


def test_junk_result_file_is_refused(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not an archive")
    with pytest.raises(smcpin.InputError, match="not an smcpin result file"):
        smcpin.load_result(junk)


def test_simulate_declares_bounds_for_the_design(tmp_path, capsys):
    out = tmp_path / "run.json"
    argv = ["simulate", "--robot", "lee1991", "--controller", "smc-thm1", "--duration", "0.05", "--json", str(out)]
    assert main([*argv, "--bound", "payload=0.5", "--bound", "mass_error=0.1"]) == 0
    import json

    run = json.loads(out.read_text())["runs"][0]
    declared = {"payload": 0.5, "frame": None, "mass_error": 0.1, "length_error": 0.0, "declared": True}
    assert run["settings"]["bounds"] == declared
    assert run["settings"]["design"]["base"] in ("start", "mean") and 0 < run["settings"]["design"]["contraction"] < 1
    capsys.readouterr()
    assert main([*argv, "--bound", "mass=0.1"]) == 2
    err = capsys.readouterr().err
    assert (
        "--bound mass: expected one of frame, length_error, mass_error, payload" in err and len(err.splitlines()) == 1
    )


# -- shell conventions -----------------------------------------------------------------------
SMCPIN = [sys.executable, "-m", "smcpin.cli"]


def test_version_is_the_package_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"smcpin {smcpin.__version__}" == f"smcpin {version('smcpin')}"


@pytest.mark.slow
def test_json_dash_is_the_standard_output_alone(capsys, tmp_path):
    """With --json -, the standard output is the JSON and nothing else (the table goes to
    standard error): a pipe into a JSON reader works, for every command with --json."""
    assert main(["simulate", "--duration", "0.05", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["runs"][0]["controller"] == "ctm" and "error_max [rad]" in err
    sweep = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0,1", "--duration", "0.05"]
    assert main([*sweep, "--out", str(tmp_path / "sweep"), "--json", "-"]) == 0
    out, err = capsys.readouterr()
    assert len(json.loads(out)["rows"]) == 2 and "wrote" not in out
    assert main(["matrix", "--robot", "lee1991", "--controller", "ctm", "--json", "-"]) == 0
    out, _ = capsys.readouterr()
    assert json.loads(out)["cells"]
    assert main(["simulate", "--duration", "0.05", "--json", "-", "--save", "-"]) == 2  # the JSON alone
    assert "--save -: only --json writes to the standard output" in capsys.readouterr().err


def test_quiet_prints_nothing_but_errors(capsys, tmp_path):
    assert main(["simulate", "--duration", "0.05", "--quiet", "--json", str(tmp_path / "r.json")]) == 0
    assert capsys.readouterr() == ("", "")
    assert (tmp_path / "r.json").is_file()
    assert main(["simulate", "--duration", "0.05", "-q", "--robot", "nope"]) == 2
    assert "unknown robot" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--robot", "nope"],
        ["simulate", "--duration", "-1"],
        ["play", "/nonexistent.npz"],
        ["plot", "/nonexistent.npz"],
        ["reproduce", "nope"],
        ["sweep", "--robot", "nope", "--controller", "ctm"],
        ["matrix", "--robot", "nope"],
        ["bench", "--json", "/nonexistent/folder/b.json"],
        ["simulate", "--gain", "Kp=1e7", "--gain", "Kv=1e4", "--no-saturation"],  # diverges: status 1
    ],
    ids=lambda argv: argv[0] + ("-diverges" if "--no-saturation" in argv else ""),
)
def test_every_command_has_one_error_prefix(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == (1 if "--no-saturation" in argv else 2)
    assert len(err) == 1 and err[0].startswith(f"smcpin {argv[0]}: error: "), err


@pytest.mark.slow
def test_a_reader_that_goes_away_ends_the_command_quietly():
    """`smcpin robots | head -1`: when the reader has closed the pipe, the command ends with
    the status of a program ended by SIGPIPE (141) and says nothing."""
    import subprocess

    for command in (["robots"], ["controllers"]):
        read, write = os.pipe()
        os.close(read)  # the reader is gone before anything is written
        proc = subprocess.run([*SMCPIN, *command], stdout=write, stderr=subprocess.PIPE, text=True, timeout=60)
        os.close(write)
        assert proc.returncode == 141 and proc.stderr == "", (proc.returncode, proc.stderr)


@pytest.mark.slow
def test_progress_bars_on_a_terminal_only(tmp_path):
    """simulate, sweep, matrix and reproduce draw a progress bar on standard error when it is
    a terminal, and nothing of it in a pipe or a log (or when quiet)."""
    import fcntl
    import pty
    import struct
    import subprocess
    import termios

    commands = {
        "simulate": ["simulate", "--duration", "25"],  # 25,000 steps: long enough for a bar
        "sweep": ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0,1", "--duration", "0.5"],
        "matrix": ["matrix", "--robot", "lee1991", "--controller", "ctm"],
        "reproduce": ["reproduce", "jezernik1994", "--no-figures", "--out", str(tmp_path / "rep")],
    }
    for name, argv in commands.items():
        if name == "sweep":
            argv = [*argv, "--out", str(tmp_path / "sweep")]
        piped = subprocess.run([*SMCPIN, *argv], capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert piped.returncode in (0, 1), (name, piped.stderr)
        assert "\r" not in piped.stderr and "it/s" not in piped.stderr and "%|" not in piped.stderr, (
            name,
            piped.stderr,
        )
        leader, follower = pty.openpty()
        fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a terminal's size
        chunks: list[bytes] = []

        def read(fd: int = leader, chunks: list[bytes] = chunks) -> None:  # drain the terminal meanwhile
            while True:
                try:
                    chunk = os.read(fd, 65536)
                except OSError:  # every writer closed
                    return
                if not chunk:
                    return
                chunks.append(chunk)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        tty = subprocess.run([*SMCPIN, *argv], stdout=subprocess.DEVNULL, stderr=follower, timeout=300, cwd=tmp_path)
        os.close(follower)
        reader.join(timeout=10)
        os.close(leader)
        drawn = b"".join(chunks)
        assert tty.returncode in (0, 1), name
        assert b"\r" in drawn and b"|" in drawn, (name, drawn[-300:])


def test_a_task_space_runs_table_puts_each_row_under_its_own_names(capsys):
    """The output's metrics sit under the output's channels, the command's under the
    joints: every row of the printed table has as many cells as the header above it."""
    argv = [
        "simulate",
        "--robot",
        "panda",
        "--controller",
        "fosmc",
        "--output",
        "frame:panda_hand",
        "--duration",
        "0.02",
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("certificate: void, no error bound (not met: the reference is in joint coordinates")
    lines = [line for line in out[:-1] if line and not line.startswith("robot ")]
    headers = [k for k, line in enumerate(lines) if line.startswith("metric")]
    assert len(headers) == 2 and "panda_hand.z" in lines[headers[0]] and "panda_joint7" in lines[headers[1]]
    for start, end in zip(headers, [*headers[1:], len(lines)], strict=True):
        width = len(lines[start].split()) - 1
        for row in lines[start + 1 : end]:
            assert len(row.split("]")[-1].split()) == width, row
    assert any(line.startswith("torque_max [N m]") for line in lines[headers[1] :])
    # as many outputs as joints: the command's rows are still the joints'
    argv = ["simulate", "--robot", "lee1991", "--controller", "fosmc", "--output", "frame:tip:xz", "--q0", "0.3,0.6"]
    assert main([*argv, "--duration", "0.02"]) == 0
    lines = capsys.readouterr().out.splitlines()
    joints = next(k for k, line in enumerate(lines) if line.split()[:3] == ["metric", "joint1", "joint2"])
    assert lines[joints - 1].startswith("nu2_tail_max") and lines[joints + 1].startswith("control_max")
    assert not any(line.startswith(("control_", "torque_")) for line in lines[:joints])


def test_a_diverged_run_writes_its_partial_recording_as_save_writes_its_partial_result(tmp_path, capsys):
    html, npz = tmp_path / "d.html", tmp_path / "d.npz"
    argv = ["simulate", "--robot", "lee1991", "--controller", "ctm", "--duration", "0.5", "--gain", "Kv=2050"]
    assert main([*argv, "--no-saturation", "--save", str(npz), "--html", str(html)]) == 1
    err = capsys.readouterr().err
    assert "simulation diverged" in err and f"partial recording (412 samples) written to {html}" in err
    assert html.stat().st_size > 0 and "<html" in html.read_text()[:2000].lower()
    assert len(smcpin.load_result(npz).time) == 412
