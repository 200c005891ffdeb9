"""Robustness sweeps: reproducible draws shared by the controllers, identical results in
this process, on processes and on a local Dask cluster, resumable after an interruption,
and diverging samples recorded rather than fatal."""

from __future__ import annotations

import hashlib
import json
import re
import warnings

import numpy as np
import pytest

import smcpin
from smcpin import sweep
from smcpin.cli import main
from smcpin.errors import ReferenceWarning


def _spec(**kw):
    base = dict(
        robot="lee1991",
        controllers=("ctm", "smc-thm1"),
        payloads=(0.0, 0.5, 1.0),
        mass_error=0.1,
        samples=2,
        seed=3,
        duration=0.3,
    )
    return sweep.SweepSpec(**{**base, **kw})


def _rows(result):
    return [{k: v for k, v in r.items() if k != "loop_s"} for r in result.rows]


def _same_to_rounding(a, b):
    assert [r["id"] for r in a] == [r["id"] for r in b]
    for x, y in zip(a, b, strict=True):
        for key in set(x) - {"rollouts"}:  # how many samples a task stepped together
            if isinstance(x[key], float):
                # pooled and direct Pinocchio calls agree to ~1e-12; a law's residual signal (Lee's n,
                # a difference quotient of s) magnifies that by 1/h
                assert np.isclose(x[key], y[key], rtol=1e-9, atol=0), (x["id"], key)
            else:
                assert x[key] == y[key], (x["id"], key)


def test_ranges():
    assert sweep.parse_range("0:2:5") == (0.0, 0.5, 1.0, 1.5, 2.0)
    assert sweep.parse_range("1") == (1.0,) and sweep.parse_range("0,0.3") == (0.0, 0.3)
    for bad in ("0:2", "a:b:3", "0:1:0", "", "2:0:3"):
        with pytest.raises(smcpin.InputError, match="A:B:N"):
            sweep.parse_range(bad)


def test_draws_are_seeded_by_payload_and_sample_only():
    """Common random numbers: every controller meets the same plants; draws do not depend
    on the order they are run in, and change with the seed."""
    spec = _spec()
    robot = smcpin.load_robot("lee1991")
    a = sweep.draw(spec, robot, 1, 1)
    assert a == sweep.draw(spec, robot, 1, 1) != sweep.draw(spec, robot, 1, 0)
    assert a != sweep.draw(_spec(seed=4), robot, 1, 1)
    assert all(abs(x) <= 0.1 for x in a["mass_error"]) and len(a["mass_error"]) == 2
    exact = sweep.draw(_spec(samples=1), robot, 0, 0)
    assert exact["mass_error"] == [0.1, 0.1] and exact["friction"] == [0.0, 0.0]
    rows = sweep.run(spec).rows
    by_draw: dict = {}
    for r in rows:
        by_draw.setdefault((r["payload_index"], r["sample"]), []).append(r["mass_error"])
    assert all(len(v) == 2 and v[0] == v[1] for v in by_draw.values())


@pytest.mark.slow
def test_in_process_processes_and_local_dask_give_identical_samples(tmp_path):
    """The same rows wherever the samples run; a warning of the runs (here: the reference
    moves past the duration) is said once per sweep in the sweep's own process, in its own
    category, wherever the samples ran."""
    spec = _spec(reference="quintic end=0.2,-0.2 duration=0.5")
    runs = []
    for where in ({}, {"workers": 2}, {"workers": 2, "scheduler": "local", "folder": tmp_path / "d"}):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            runs.append(sweep.run(spec, **where))
        said = [(w.category, str(w.message)) for w in caught if w.category is not ResourceWarning]
        assert {w.filename for w in caught if w.category is ReferenceWarning} == {__file__}  # the user's line
        assert said == [
            (
                ReferenceWarning,
                "the reference moves until 0.5 s but the run lasts 0.3 s: the last 0.2 s "
                "of its motion are not simulated",
            )
        ], where
    here, pooled, dask = runs
    assert len(here.rows) == 12 and all(r["status"] == "completed" for r in here.rows)
    assert _rows(here) == _rows(pooled) == _rows(dask)
    assert (tmp_path / "d" / sweep.JOURNAL).read_text().count("\n") == 12


def test_a_warning_made_an_error_stops_a_sweep_after_its_rows_are_kept(tmp_path):
    """Under a filter that turns the runs' warning into an error, the sweep stops at the
    first task, but that task's rows are in the journal: the same command resumes."""
    spec = _spec(controllers=("ctm",), payloads=(0.0,), reference="quintic end=0.2,-0.2 duration=0.5")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReferenceWarning)
        with pytest.raises(ReferenceWarning):
            sweep.run(spec, folder=tmp_path / "s")
    assert (tmp_path / "s" / sweep.JOURNAL).read_text().count("\n") == 2  # both draws of the task
    assert sweep.run(spec, folder=tmp_path / "s").skipped == 2


def test_local_dask_cluster_listens_on_loopback_only():
    distributed = pytest.importorskip("distributed")
    cluster = sweep.local_cluster(1)
    try:
        with distributed.Client(cluster) as client:
            assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
            assert all(w.startswith("tcp://127.0.0.1:") for w in client.scheduler_info()["workers"])
            # the scheduler runs in this process: everything it listens on is loopback, and
            # no dashboard answers on 8787
            import psutil

            listening = [c.laddr for c in psutil.Process().net_connections("inet") if c.status == psutil.CONN_LISTEN]
            assert listening and all(a.ip == "127.0.0.1" for a in listening)
            assert all(a.port != 8787 for a in listening)
    finally:
        cluster.close()


@pytest.mark.slow
def test_an_interrupted_sweep_keeps_its_samples_and_resumes(tmp_path):
    spec = _spec()
    folder = tmp_path / "sweep"

    def stop_after_first_chunk(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep.run(spec, folder=folder, chunk=5, progress=stop_after_first_chunk)
    kept = (folder / sweep.JOURNAL).read_text().splitlines()
    assert len(kept) == 5
    with open(folder / sweep.JOURNAL, "a") as fh:
        fh.write('{"id": "ctm/p2/s1", "cut sho')  # a line cut short by a kill
    resumed = sweep.run(spec, folder=folder, chunk=5)
    assert resumed.skipped == 5
    # the tasks are fixed slices of the sweep: resumed, every sample had the same batch
    # companions as in one go, so the numbers are the same to the last bit
    assert _rows(resumed) == _rows(sweep.run(spec, chunk=5))
    _same_to_rounding(_rows(resumed), _rows(sweep.run(spec)))  # other task sizes: to rounding
    again = sweep.run(spec, folder=folder, chunk=5)
    assert again.skipped == 12 and _rows(again) == _rows(resumed)
    with pytest.raises(smcpin.InputError, match="different sweep"):
        sweep.run(_spec(seed=9), folder=folder)


def test_a_sweep_folder_is_ours_alone(tmp_path):
    spec = _spec(controllers=("ctm",), payloads=(0.0,), samples=1)
    folder = tmp_path / "s"
    held = sweep._lock(sweep.make_folder(folder))
    with pytest.raises(smcpin.InputError, match="another sweep is writing"):
        sweep.run(spec, folder=folder)
    held.close()
    sweep.run(spec, folder=folder)
    with open(folder / sweep.JOURNAL, "a") as fh:  # a row of another grid is not adopted
        fh.write(json.dumps({"id": "ctm/p7/s0", "controller": "ctm", "status": "completed"}) + "\n")
    result = sweep.run(spec, folder=folder)
    assert result.skipped == 1 and [r["id"] for r in result.rows] == ["ctm/p0/s0"]
    (folder / sweep.SPEC_FILE).unlink()
    with pytest.raises(smcpin.InputError, match=r"has no sweep\.json"):
        sweep.run(spec, folder=folder)


@pytest.mark.slow
def test_bad_sweeps_are_refused_before_running(monkeypatch):
    with pytest.raises(smcpin.InputError, match="multiple of ctm's control period"):
        _spec(duration=0.0015)
    with pytest.raises(smcpin.InputError, match="given twice"):
        _spec(controllers=("ctm", "ctm"))
    for bad in ("2:0:3", "0:2:1"):
        with pytest.raises(smcpin.InputError, match="A:B:N"):
            sweep.parse_range(bad)
    for address in ("nope", "inproc://x", "http://127.0.0.1:80"):
        with pytest.raises(smcpin.InputError, match=r"tcp://HOST:PORT"):
            sweep.run(_spec(samples=1, payloads=(0.0,)), scheduler=address)
    monkeypatch.setattr(sweep, "DASK_TIMEOUT", 1.0)
    with pytest.raises(smcpin.InputError, match="cannot use the Dask scheduler"):
        sweep.run(_spec(samples=1, payloads=(0.0,)), scheduler="tcp://127.0.0.1:9")  # nothing listens


def test_a_diverging_sample_is_recorded_with_its_time_and_the_sweep_goes_on():
    spec = sweep.SweepSpec(robot="chain-3", controllers=("smc-thm2",), payloads=(0.0, 100.0), duration=2.0)
    rows = sweep.run(spec).rows
    assert [r["status"] for r in rows] == ["completed", "diverged"]
    assert 0 < rows[1]["t_diverged"] < 2.0 and "joint" in rows[1]["where"]
    summary = sweep.Sweep(spec, rows).summary()["smc-thm2"]
    assert summary["completed"] == 1 and summary["diverged"] == 1


def test_the_table_gives_each_laws_error_and_command_variation_in_its_own_unit():
    spec = sweep.SweepSpec(robot="jezernik1994", controllers=("ctm", "vsc-pi"), payloads=(0.0,), duration=0.05)
    lines = sweep.run(spec).table().splitlines()
    assert "control_tv [command/s]" in lines[1] and "error_max [output]" in lines[1]
    assert lines[2].startswith("ctm") and lines[2].endswith(" N m/s") and lines[2].count("] rad") == 2
    assert lines[3].startswith("vsc-pi") and lines[3].endswith(" V/s")
    tip = {"inverse-dynamics": {"output": "frame:tip:xz"}}  # a task-space law's error is in m
    spec = sweep.SweepSpec(
        robot="chain-3", controllers=("inverse-dynamics",), payloads=(0.0,), duration=0.05, gains=tip
    )
    assert sweep.run(spec).table().splitlines()[2].count("] m") == 2


def test_computed_torque_degrades_with_the_payload_the_sliding_mode_law_does_not():
    """Lee (1991)'s claim over a sweep: computed torque's error grows with the unknown
    payload; the SMC with the disturbance observer stays orders of magnitude below."""
    spec = _spec(payloads=(0.0, 0.5, 1.0, 2.0), duration=2.0, samples=1)
    result = sweep.run(spec)
    ctm = [m for _, m, _, _ in result.by_payload()["ctm"]]
    smc = [m for _, m, _, _ in result.by_payload()["smc-thm1"]]
    assert all(np.diff(ctm) > 0)
    assert all(s < c / 100 for s, c in zip(smc[1:], ctm[1:], strict=True))


@pytest.mark.slow
def test_sweep_command_line(tmp_path, capsys):
    report = tmp_path / "sweep.json"
    argv = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--controller", "smc-thm2", "--payload", "0:1:3"]
    argv += ["--mass-error", "0.1", "--samples", "2", "--duration", "0.2", "--out", str(tmp_path / "o")]
    assert main([*argv, "--json", str(report)]) == 0
    out = capsys.readouterr().out
    assert "ctm" in out and "smc-thm2" in out and (tmp_path / "o" / "error_vs_payload.png").stat().st_size > 0
    doc = json.loads(report.read_text())
    assert len(doc["rows"]) == 12 and set(doc["summary"]) == {"ctm", "smc-thm2"}
    assert main(argv) == 0 and "resumed: 12 samples" in capsys.readouterr().out
    for bad, message in (
        (["--controller", "nope"], "unknown controller"),
        (["--payload", "x"], "A:B:N"),
        (["--samples", "0"], "samples must be a positive integer"),
        (["--workers", "0"], "workers must be a positive integer"),
    ):
        args = ["sweep", "--robot", "lee1991", "--duration", "0.1", "--out", str(tmp_path / "b")]
        args += bad if bad[0] == "--controller" else ["--controller", "ctm", *bad]
        assert main(args) == 2
        assert message in capsys.readouterr().err


# -- a sweep's input files: fingerprinted, and a resume after an edit is refused --------------

SMALL = dict(controllers=("ctm",), payloads=(0.0, 1.0), duration=0.05)


def _urdf(tmp_path, name="g2.urdf"):
    """A copy of a bundled arm's URDF, as a user's file."""
    from smcpin.robots import robots_dir

    path = tmp_path / name
    path.write_text((robots_dir() / "lee1991.urdf").read_text())
    return path


def _heavier(path):
    text = path.read_text()
    assert '<mass value="0.782"/>' in text
    path.write_text(text.replace('<mass value="0.782"/>', '<mass value="7.82"/>', 1))


def test_a_sweep_on_an_edited_urdf_is_not_resumed_from_the_old_rows(tmp_path):
    """The tester's case: the same arguments on a URDF edited in between. Unchanged, the
    sweep resumes to identical rows; edited, the folder's rows are of the old arm, so the
    resume is refused naming the file (and nothing in the folder changes); the default
    folder of the edited file is another one; the file edited back resumes again."""
    urdf = _urdf(tmp_path)
    spec = sweep.SweepSpec(robot=str(urdf), **SMALL)
    folder = tmp_path / "s"
    first = sweep.run(spec, folder=folder)
    assert set(first.inputs) == {"robot"} and first.inputs["robot"]["path"] == str(urdf.resolve())
    stored = json.loads((folder / sweep.SPEC_FILE).read_text())
    assert stored["inputs"] == first.inputs and len(stored["inputs"]["robot"]["sha256"]) == 64
    again = sweep.run(spec, folder=folder)
    assert again.skipped == 2 and _rows(again) == _rows(first)
    before = {name: (folder / name).read_bytes() for name in (sweep.SPEC_FILE, sweep.JOURNAL)}
    name = sweep.digest(spec)
    original = urdf.read_text()
    _heavier(urdf)
    with pytest.raises(smcpin.InputError, match=r"robot file .*g2\.urdf changed since the sweep in .* another --out"):
        sweep.run(spec, folder=folder)
    assert {n: (folder / n).read_bytes() for n in before} == before
    assert sweep.digest(spec) != name
    edited = sweep.run(spec, folder=tmp_path / "t")  # the edited arm, not this process's copy of the old one
    assert edited.rows[0]["torque_rms"] > 2 * first.rows[0]["torque_rms"]  # a link 10x heavier to hold
    urdf.write_text(original)
    assert sweep.digest(spec) == name and sweep.run(spec, folder=folder).skipped == 2


@pytest.mark.slow
def test_the_sweep_command_puts_an_edited_urdf_in_a_folder_of_its_own(tmp_path, monkeypatch, capsys):
    """Run again after an edit, the command names another default folder (the digest covers
    the file's contents) and computes the edited arm; unchanged, it resumes."""
    monkeypatch.chdir(tmp_path)
    urdf = _urdf(tmp_path)
    argv = ["sweep", "--robot", urdf.name, "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.05"]
    assert main([*argv, "--json", "a.json"]) == 0
    _heavier(urdf)
    assert main([*argv, "--json", "b.json"]) == 0
    assert main(argv) == 0 and "resumed: 2 samples" in capsys.readouterr().out
    assert len(list(tmp_path.glob("sweep-g2-*"))) == 2
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("a.json", "b.json"))
    assert a["inputs"]["robot"]["sha256"] != b["inputs"]["robot"]["sha256"]
    assert b["rows"][0]["torque_rms"] > 2 * a["rows"][0]["torque_rms"]  # a link 10x heavier to hold


def test_a_users_law_whose_module_changed_is_not_resumed(tmp_path, monkeypatch):
    (tmp_path / "fp_tiny_law.py").write_text(
        "from smcpin.controllers import ComputedTorque\n\n\nclass Tiny(ComputedTorque):\n    name = 'fp-tiny'\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = sweep.SweepSpec(robot="lee1991", **{**SMALL, "controllers": ("fp_tiny_law:Tiny", "ctm")})
    first = sweep.run(spec, folder=tmp_path / "s")
    assert set(first.inputs) == {"controller fp_tiny_law:Tiny"}  # smcpin's own laws and robots are not
    assert first.inputs["controller fp_tiny_law:Tiny"]["path"] == "fp_tiny_law.py"  # no folder of the user's
    assert str(tmp_path) not in json.dumps(first.to_json())
    assert sweep.run(spec, folder=tmp_path / "s").skipped == 4
    with open(tmp_path / "fp_tiny_law.py", "a") as fh:
        fh.write("GAIN = 2.0  # an edit\n")
    with pytest.raises(smcpin.InputError, match=r"controller fp_tiny_law:Tiny's module .*fp_tiny_law\.py changed"):
        sweep.run(spec, folder=tmp_path / "s")


def test_a_changed_reference_file_is_not_resumed(tmp_path):
    csv = tmp_path / "ref.csv"
    csv.write_text("t,q1,q2\n0,0,0\n0.05,0.1,-0.1\n")
    spec = sweep.SweepSpec(robot="lee1991", reference=f"{csv} degree=3", **SMALL)
    assert set(sweep.run(spec, folder=tmp_path / "s").inputs) == {"reference"}
    csv.write_text("t,q1,q2\n0,0,0\n0.05,0.2,-0.2\n")
    with pytest.raises(smcpin.InputError, match=r"reference file .*ref\.csv changed"):
        sweep.run(spec, folder=tmp_path / "s")


def test_a_sweep_folder_of_the_previous_version_without_fingerprints(tmp_path):
    """A sweep.json without fingerprints (written before they were recorded) resumes as
    before when the sweep reads no file of the user's: it is the same description, byte for
    byte. One of a sweep on a user's file is refused: whether the file changed since cannot
    be told."""
    builtin = sweep.SweepSpec(robot="lee1991", **SMALL)
    first = sweep.run(builtin, folder=tmp_path / "b")
    assert first.inputs == {}
    assert (tmp_path / "b" / sweep.SPEC_FILE).read_text() == json.dumps(builtin.to_dict(), sort_keys=True)
    earlier = hashlib.sha256(json.dumps(builtin.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
    assert sweep.digest(builtin) == earlier  # the default folder name of earlier versions
    assert sweep.run(builtin, folder=tmp_path / "b").skipped == 2

    spec = sweep.SweepSpec(robot=str(_urdf(tmp_path)), **SMALL)
    sweep.run(spec, folder=tmp_path / "u")
    (tmp_path / "u" / sweep.SPEC_FILE).write_text(json.dumps(spec.to_dict(), sort_keys=True))  # as it was written
    with pytest.raises(smcpin.InputError, match=r"earlier smcpin and records no fingerprint of .*g2\.urdf"):
        sweep.run(spec, folder=tmp_path / "u")


def test_a_robot_loaded_from_another_version_of_its_file_is_loaded_again(tmp_path):
    """A process keeps its robots from one sweep to the next (a Dask worker may outlive its
    sweep): given the fingerprint the sweep recorded, the robot of an older file is loaded
    again, and a file that is not the fingerprinted one either is refused."""
    urdf = _urdf(tmp_path, "fp_reload.urdf")
    old = sweep.cached_robot(str(urdf))
    spec = sweep.SweepSpec(robot=str(urdf), **SMALL)
    _heavier(urdf)
    inputs = sweep.fingerprints(spec)
    new = sweep.cached_robot(str(urdf))
    assert new is not old and new.model.inertias[1].mass == pytest.approx(10 * old.model.inertias[1].mass)
    with pytest.raises(smcpin.InputError, match=r"fp_reload\.urdf changed while the sweep ran"):
        sweep.cached_robot(str(urdf), "0" * 64)
    stale = sweep.describe(spec, {"robot": {**inputs["robot"], "sha256": "0" * 64}})
    with pytest.raises(smcpin.InputError, match="changed while the sweep ran"):
        sweep.run_chunk(stale, [{"controller": "ctm", "payload_index": 0, "sample": 0, "payload": 0.0}])


SCARA = """<?xml version="1.0"?>
<robot name="rp">
  <link name="base"/>
  <link name="l1">
    <inertial><origin xyz="0.2 0 0"/><mass value="3"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l2">
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.5"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="100" velocity="5"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 -1"/><limit lower="0" upper="0.2" effort="200" velocity="5"/>
  </joint>
</robot>
"""


def test_the_table_keeps_its_columns_apart_on_an_arm_of_mixed_units(tmp_path):
    urdf = tmp_path / "rp.urdf"
    urdf.write_text(SCARA)
    spec = sweep.SweepSpec(
        robot=str(urdf), controllers=("ctm", "smc-thm1"), payloads=(0.0, 0.5, 1.0), samples=2, duration=0.1
    )
    table = sweep.run(spec).table()
    assert "rad or m" in table
    header, *rows = table.splitlines()[1:]
    ends = [m.end() for m in re.finditer(r"\]", header)]  # where each column ends
    for row in rows:
        assert "rad or m" in row and not re.search(r"rad or m\S", row)
        cells = re.split(r"\s{2,}", row.strip())
        assert len(cells) == 7, row  # name, 3 counts, 3 figures: two spaces apart at least
        assert [m.end() for m in re.finditer(r"\S+(?: \S+)*", row)][-3:] == ends  # under their headers


def test_a_folder_of_other_files_is_not_taken_for_a_sweeps(tmp_path, capsys):
    theirs = tmp_path / "mine"
    theirs.mkdir()
    (theirs / "error_vs_payload.png").write_bytes(b"my own figure")
    argv = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--duration", "0.05", "-q", "--out"]
    assert main([*argv, str(theirs)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a sweep's" in err and "error_vs_payload.png" in err
    assert sorted(p.name for p in theirs.iterdir()) == ["error_vs_payload.png"]
    assert (theirs / "error_vs_payload.png").read_bytes() == b"my own figure"
    (tmp_path / "empty").mkdir()
    assert main([*argv, str(tmp_path / "empty")]) == 0  # an empty folder is made a sweep's
    capsys.readouterr()
    assert main([*argv[:-2], "--out", str(tmp_path / "empty")]) == 0  # and resumes
    assert "resumed: 1 samples" in capsys.readouterr().out
