"""Robustness sweeps: reproducible draws shared by the controllers, identical results in
this process, on processes and on a local Dask cluster, resumable after an interruption,
and diverging samples recorded rather than fatal."""

from __future__ import annotations

import json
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
