"""Every kind of file smcpin reads, damaged in each of the ways a disk, a kill or a hostile
sender damages it: each ends in one line with status 2 (never a traceback, a hang or a
silent figure), and a sweep's damaged journal rows are run again, not adopted."""

from __future__ import annotations

import io
import json
import warnings
import zipfile

import numpy as np
import pytest

import smcpin
from smcpin.cli import main
from smcpin.errors import InputError


def _one_line_error(capsys, *words):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    for word in words:
        assert word in err[0], err[0]
    return err[0]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """The parts of a real result file: its arrays and its metadata."""
    path = tmp_path_factory.mktemp("result") / "run.npz"
    assert (
        main(["simulate", "--robot", "lee1991", "--controller", "smc-thm2", "--duration", "0.02", "--save", str(path)])
        == 0
    )
    with np.load(path) as data:
        arrays = {key: np.array(data[key]) for key in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    return arrays, meta


def _write(path, arrays, meta_text):
    np.savez_compressed(path, **arrays, meta=np.array(meta_text))
    return path


def _cut(arrays, n):
    return {key: value[:n] for key, value in arrays.items()}


def _damage(arrays, meta):
    """(name, arrays, metadata text, a word of the expected message) for each damage."""
    n = len(arrays["time"])
    m = json.dumps
    q_int = {**arrays, "q": arrays["q"].astype(np.int64)}
    q_text = {**arrays, "q": arrays["q"].astype(str)}
    q_nan = {**arrays, "q": np.where(np.arange(n)[:, None] == 3, np.nan, arrays["q"])}
    backwards = {**arrays, "time": arrays["time"][::-1].copy()}
    yield "settings not an object", arrays, m({**meta, "settings": [1, 2]}), "settings"
    yield "metadata not an object", arrays, m([meta]), "not an smcpin result file"
    yield "empty arrays", {**arrays, "q": arrays["q"][:0]}, m(meta), "shape (0, 2)"
    yield "mismatched rows", {**arrays, "v": arrays["v"][:-1]}, m(meta), "v is"
    yield "mismatched widths", {**arrays, "torque": arrays["torque"][:, :1]}, m(meta), "torque has 1 columns"
    yield "integer dtype", q_int, m(meta), "int64"
    yield "text dtype", q_text, m(meta), "expected float64"
    yield "NaN state", q_nan, m(meta), "not finite"
    yield "time backwards", backwards, m(meta), "not increasing"
    yield "a flat time", {**arrays, "time": np.zeros((n, 1))}, m(meta), "time is a float64 array of shape"
    yield "all empty but completed", _cut(arrays, 0), m({**meta, "timing": {**meta["timing"], "steps": 0}}), "completed"
    yield "steps disagree", arrays, m({**meta, "timing": {**meta["timing"], "steps": n + 5}}), "timing steps"
    yield "deep metadata", arrays, "[" * 100000 + "]" * 100000, "nested too deeply"
    yield "not JSON", arrays, "{settings: 1", "not valid JSON"
    yield "huge integer", arrays, m(meta).replace('"loop_s": ', '"loop_s": 1' + "0" * 400 + ', "x": '), "loop_s"
    yield "thousands of digits", arrays, m(meta).replace('"steps": ', '"steps": ' + "9" * 5000 + ', "x": '), "JSON"
    yield "unknown status", arrays, m({**meta, "status": "great"}), "status"
    yield "other format", arrays, m({**meta, "format": 99}), "format"
    output = {**meta["settings"]["output"], "continuous": [True]}
    yield "output flags short", arrays, m({**meta, "settings": {**meta["settings"], "output": output}}), "continuous"
    units = {**meta["settings"]["output"], "units": ["rad"]}
    yield "output units short", arrays, m({**meta, "settings": {**meta["settings"], "output": units}}), "output.units"
    joint_units = {**meta["settings"]["robot"], "units": ["rad"]}
    yield (
        "joint units short",
        arrays,
        m({**meta, "settings": {**meta["settings"], "robot": joint_units}}),
        "robot.units",
    )
    robot = {**meta["settings"]["robot"], "nv": 7}
    yield "robot size disagrees", arrays, m({**meta, "settings": {**meta["settings"], "robot": robot}}), "robot.nv"
    yield "units not text", arrays, m({**meta, "signal_units": {"s": 3}}), "signal units"
    yield "divergence not an object", arrays, m({**meta, "divergence": "soon"}), "divergence"
    yield "a foreign array", {**arrays, "extra": np.zeros(3)}, m(meta), "does not have"
    shifted = {**arrays, "time": arrays["time"] + 0.5 * meta["settings"]["control_dt"]}
    yield "time off the grid", shifted, m(meta), "off the control grid"
    stretched = {**arrays, "time": arrays["time"] * 2.0}
    yield "time on another grid", stretched, m(meta), "sample 2 is at"
    yield (
        "a completed run cut short",
        _cut(arrays, n - 1),
        m({**meta, "timing": {**meta["timing"], "steps": n - 1}}),
        (f"holds {n - 1} samples"),
    )
    settings = meta["settings"]
    short = {**settings, "duration": settings["duration"] / 2}
    divergence = {"time": 0.0, "joint": "joint1", "quantity": "v", "value": 2e3, "bound": 1e3}
    stopped = {**meta, "settings": short, "status": "diverged", "divergence": divergence}
    yield "a stopped run longer than its duration", arrays, m(stopped), "make at most"
    yield "no control period", arrays, m({**meta, "settings": {**settings, "control_dt": "fast"}}), "control_dt"
    odd = {**settings, "duration": settings["duration"] + 0.5 * settings["control_dt"]}
    yield "a duration off the period", arrays, m({**meta, "settings": odd}), "no multiple of its control period"
    yield "no duration", arrays, m({**meta, "settings": {**settings, "duration": -1}}), "settings duration"
    yield "a reserved signal name", {**arrays, "signal:error": arrays["signal:s"]}, m(meta), "never gives a signal"
    yield "a signal's rows", {**arrays, "signal:s": arrays["signal:s"][:2]}, m(meta), "signal 's'"


def test_every_damaged_result_file_is_one_line_and_draws_nothing(saved, tmp_path, capsys):
    arrays, meta = saved
    ok = _write(tmp_path / "ok.npz", arrays, json.dumps(meta))
    assert smcpin.load_result(ok).q.shape == arrays["q"].shape  # the undamaged parts load
    plots = tmp_path / "plots"
    cases = list(_damage(arrays, meta))
    assert len(cases) >= 20
    for k, (name, damaged, text, word) in enumerate(cases):
        path = _write(tmp_path / f"bad{k}.npz", damaged, text)
        with pytest.raises(InputError, match=None) as caught:
            smcpin.load_result(path)
        assert word in str(caught.value) and "\n" not in str(caught.value), (name, str(caught.value))
        assert main(["plot", str(path), "--out", str(plots)]) == 2, name
        _one_line_error(capsys, word)
    assert not plots.exists() or not any(plots.iterdir())


def _zip_damaged(path, how):
    """``path``'s archive with its metadata member damaged ``how``: "method" (a compression
    method Python lacks), "encrypted" (the flag that asks for a password) or "data" (bytes
    inside its compressed data changed)."""
    blob = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("meta.npy")
    local, central = info.header_offset, blob.index(b"PK\x01\x02")  # its local header, the directory's first
    while blob[central + 46 : central + 54] != b"meta.npy":  # the directory's entry of it
        central = blob.index(b"PK\x01\x02", central + 4)
    if how == "method":
        for at in (local + 8, central + 10):
            blob[at : at + 2] = (98).to_bytes(2, "little")
    elif how == "encrypted":
        for at in (local + 6, central + 8):
            blob[at] |= 1
    else:
        start = local + 30 + int.from_bytes(blob[local + 26 : local + 28], "little")
        start += int.from_bytes(blob[local + 28 : local + 30], "little")
        middle = start + info.compress_size // 2
        blob[middle : middle + 16] = bytes(b ^ 0xA5 for b in blob[middle : middle + 16])
    damaged = path.with_name(f"{how}.npz")
    damaged.write_bytes(bytes(blob))
    return damaged


@pytest.mark.parametrize("how", ["method", "encrypted", "data"])
def test_a_damaged_archive_member_is_one_line(saved, tmp_path, capsys, how):
    """A member compressed by a method Python lacks, one marked encrypted, or one whose
    compressed bytes are damaged: the result file (and the same damage in a reference
    file) is one line with status 2, not NotImplementedError, RuntimeError or zlib.error."""
    arrays, meta = saved
    damaged = _zip_damaged(_write(tmp_path / "run.npz", arrays, json.dumps(meta)), how)
    with pytest.raises(InputError, match="not an smcpin result file"):
        smcpin.load_result(damaged)
    assert main(["plot", str(damaged), "--out", str(tmp_path / "figures")]) == 2
    _one_line_error(capsys, "not an smcpin result file")
    reference = tmp_path / "reference.npz"
    time = np.linspace(0.0, 0.1, 11)
    np.savez_compressed(reference, time=time, position=np.zeros((11, 2)), meta=np.array("x"))
    damaged = _zip_damaged(reference, how)
    argv = ["simulate", "--robot", "lee1991", "--controller", "ctm", "--duration", "0.1", "--reference", str(damaged)]
    assert main(argv) == 2
    _one_line_error(capsys, "is not a readable .npz")


def test_a_small_file_claiming_a_huge_array_is_refused_before_decompressing(saved, tmp_path, capsys):
    """The header of an array says its size: a file of a few kB that claims 80 GB is refused
    from the header, without reading (or allocating) the array."""
    arrays, meta = saved
    path = _write(tmp_path / "bomb.npz", arrays, json.dumps(meta))
    header = io.BytesIO()
    np.lib.format.write_array_header_2_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**10,)})
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("signal:huge.npy", header.getvalue() + b"\0" * 64)
    assert path.stat().st_size < 100_000
    assert main(["plot", str(path), "--out", str(tmp_path / "plots")]) == 2
    _one_line_error(capsys, "GiB of arrays", "SMCPIN_MAX_LOG_GIB")


def test_save_refuses_what_load_would_refuse(saved, tmp_path):
    """Result.save checks what it writes with the reader's own rules, so nothing it
    writes is unreadable."""
    arrays, meta = saved
    path = _write(tmp_path / "ok.npz", arrays, json.dumps(meta))
    result = smcpin.load_result(path)
    result.q = result.q[:-1]
    with pytest.raises(InputError, match="q is"):
        result.save(tmp_path / "bad.npz")
    assert not (tmp_path / "bad.npz").exists()


def test_a_run_without_samples_loads_but_is_neither_plotted_nor_shown(saved, tmp_path, capsys):
    """A run that diverged before its first sample is a valid file (its divergence is
    kept), but there is nothing to draw: one line says so."""
    arrays, meta = saved
    divergence = {"time": 0.0, "joint": "joint1", "quantity": "v", "value": 2e3, "bound": 1e3}
    empty = {**meta, "status": "diverged", "divergence": divergence, "timing": {**meta["timing"], "steps": 0}}
    path = _write(tmp_path / "empty.npz", _cut(arrays, 0), json.dumps(empty))
    result = smcpin.load_result(path)
    assert result.status == "diverged" and result.divergence["joint"] == "joint1" and len(result.time) == 0
    assert main(["plot", str(path), "--out", str(tmp_path / "plots")]) == 2
    _one_line_error(capsys, "no samples to plot", "diverged")
    with pytest.raises(InputError, match="no samples to show"):
        result.to_html(tmp_path / "run.html")
    assert not (tmp_path / "run.html").exists()


@pytest.mark.slow
def test_a_hostile_name_in_a_result_makes_no_path(saved, tmp_path):
    """The controller's name in a file becomes part of a figure's file name: only its safe
    characters do, so a name cannot point a figure elsewhere."""
    arrays, meta = saved
    settings = {**meta["settings"], "controller": {**meta["settings"]["controller"], "name": "../../x\0y" * 30}}
    path = _write(tmp_path / "name.npz", arrays, json.dumps({**meta, "settings": settings}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no missing glyphs: the title shows printable characters only
        written = smcpin.load_result(path).plot(tmp_path / "plots")
    assert written and all(p.parent == tmp_path / "plots" and len(p.name) < 100 for p in written)


@pytest.mark.parametrize(
    "spec, word",
    [
        ({"kind": "bundled"}, "not a spec smcpin writes"),
        ({"kind": "chain", "chain": {"n": 2, "colour": "red"}}, "not a chain spec"),
        ({"kind": "bundled", "name": "lee1991", "lock_joints": [1]}, "list of names"),
        ({"kind": "moon", "name": "x"}, "not a spec smcpin writes"),
        ([1, 2], "not a spec smcpin writes"),
    ],
)
def test_a_damaged_robot_spec_is_one_line(spec, word):
    from smcpin.robots import robot_from_spec

    with pytest.raises(InputError, match=word):
        robot_from_spec(spec)


MOTORS = ["simulate", "--robot", "lee1991", "--controller", "vsc-pi", "--duration", "0.01", "--actuator", "dc-motor"]
MOTOR = {"resistance": 1.0, "inductance": 0.01, "torque_constant": 0.1, "back_emf": 0.1, "voltage_limit": 48.0}


@pytest.mark.parametrize(
    "content, word",
    [
        (b"[" * 100000 + b"]" * 100000, "nested too deeply"),
        (b"\xff\xfe[1]", "not UTF-8"),
        (json.dumps([{**MOTOR, "resistance": 10**400}]).encode(), "finite"),
        (json.dumps([{**MOTOR, "resistance": 1e999}]).encode(), "finite"),
        (json.dumps([{**MOTOR, "name": 5}, MOTOR]).encode(), "must be text"),
        (json.dumps([{**MOTOR, "voltage_limit": True}, MOTOR]).encode(), "must be a number"),
        (json.dumps({"motors": "two"}).encode(), "expected a list of motors"),
        (b"", "not valid JSON"),
    ],
)
def test_a_damaged_motor_table_is_one_line(tmp_path, capsys, content, word):
    table = tmp_path / "motors.json"
    table.write_bytes(content)
    assert main([*MOTORS, "--motors", str(table)]) == 2
    _one_line_error(capsys, word)


SWEEP = ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0,1", "--duration", "0.05"]


def test_a_damaged_sweep_description_is_one_line(tmp_path, capsys):
    out = tmp_path / "s"
    assert main([*SWEEP, "--out", str(out)]) == 0
    capsys.readouterr()
    for content, word in [
        (b"[" * 100000 + b"]" * 100000, "nested too deeply"),
        (b"\xff\xfe{}", "not UTF-8"),
        (b'{"robot": 1' + b"0" * 5000 + b"}", "not valid JSON"),
        (b"[]", "different sweep"),
    ]:
        (out / "sweep.json").write_bytes(content)
        assert main([*SWEEP, "--out", str(out)]) == 2
        _one_line_error(capsys, word)


def test_damaged_journal_rows_are_run_again_and_said_once(tmp_path, capsys):
    """Rows that are not UTF-8, not JSON, lack keys, have the wrong types, overflow the
    floats or name a sample of another grid are ignored (one warning counts them) and
    their samples run again; the good rows are kept as they were."""
    out = tmp_path / "s"
    assert main([*SWEEP, "--out", str(out), "--json", str(tmp_path / "first.json")]) == 0
    first = json.loads((tmp_path / "first.json").read_text())["rows"]
    journal = out / "samples.jsonl"
    good, other = journal.read_bytes().splitlines()
    row = json.loads(other)
    damaged = [
        b"\xff\xfe\x00garbage",
        b"[" * 50000,
        json.dumps({"id": row["id"]}).encode(),  # keys missing
        json.dumps({**row, "error_rms": "small"}).encode(),
        json.dumps({**row, "payload": 10**400}).encode(),
        json.dumps({**row, "payload": 5.0}).encode(),  # not this grid's sample
        json.dumps({**row, "friction": [{"a": 1}]}).encode(),
        json.dumps({**row, "error_max": 1.0}).replace('"error_max": 1.0', '"error_max": 1e999').encode(),
        json.dumps({**row, "error_rms": float("nan")}).encode(),  # a NaN token: smcpin writes null
    ]
    assert b"1e999" in damaged[-2] and b"NaN" in damaged[-1]
    journal.write_bytes(b"\n".join([good, *damaged]) + b"\n")
    from smcpin.sweep import JournalWarning

    with pytest.warns(JournalWarning) as caught:
        assert main([*SWEEP, "--out", str(out), "--json", str(tmp_path / "again.json")]) == 0
    said = [str(w.message) for w in caught if w.category is JournalWarning]
    assert len(said) == 1 and f"{len(damaged)} damaged row(s)" in said[0], said
    again = json.loads((tmp_path / "again.json").read_text())["rows"]
    assert [r["id"] for r in again] == [r["id"] for r in first]
    assert again[0] == first[0]  # kept from the journal
    assert again[1]["error_rms"] == first[1]["error_rms"]  # run again, to the same figures


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "FIFO", "FOLDER"])
def test_a_file_that_is_not_regular_is_refused_without_reading_it(tmp_path, capsys, device):
    """A device, a pipe or a folder named as an input is refused from its type: reading
    /dev/zero would never end, a FIFO would block."""
    import os

    path = device
    if device == "FIFO":
        path = str(tmp_path / "fifo")
        os.mkfifo(path)
    elif device == "FOLDER":
        path = str(tmp_path)
    assert main([*MOTORS, "--motors", path]) == 2
    _one_line_error(capsys, "not a regular file")
    assert main(["plot", path, "--out", str(tmp_path / "plots")]) == 2
    _one_line_error(capsys, "not a regular file")
    assert main(["simulate", "--robot", path, "--duration", "0.01"]) == 2
    _one_line_error(capsys, "not a regular file")


def test_a_sweep_folder_whose_journal_is_a_fifo_is_refused(tmp_path, capsys):
    import os

    out = tmp_path / "s"
    out.mkdir()
    os.mkfifo(out / "samples.jsonl")
    assert main([*SWEEP, "--out", str(out)]) == 2
    _one_line_error(capsys, "not a regular file")


# -- found in review ---------------------------------------------------------------------------
def test_a_result_file_never_makes_smcpin_import_a_module(saved, tmp_path):
    """A law's import path in a file resolves only against modules already loaded: opening
    a crafted file does not import what it names."""
    import sys

    arrays, meta = saved
    controller = {**meta["settings"]["controller"], "class": "smcpin_never_imported_module:Law", "name": "x:Y"}
    path = _write(
        tmp_path / "r.npz", arrays, json.dumps({**meta, "settings": {**meta["settings"], "controller": controller}})
    )
    result = smcpin.load_result(path)
    assert "error_max" in result.metrics() and "smcpin_never_imported_module" not in sys.modules
    assert "x" not in sys.modules or sys.modules["x"] is not None


def test_only_float64_arrays_are_a_result_and_save_refuses_what_load_would(saved, tmp_path, capsys):
    arrays, meta = saved
    path = _write(tmp_path / "f32.npz", {**arrays, "q": arrays["q"].astype(np.float32)}, json.dumps(meta))
    assert main(["plot", str(path), "--out", str(tmp_path / "p")]) == 2
    _one_line_error(capsys, "float32", "float64")
    result = smcpin.load_result(_write(tmp_path / "ok.npz", arrays, json.dumps(meta)))
    result.time = np.arange(len(result.time))  # integers
    with pytest.raises(InputError, match="expected float64"):
        result.save(tmp_path / "int.npz")


def test_a_run_whose_robot_changed_since_is_refused_in_one_line(saved, tmp_path):
    import dataclasses

    arrays, meta = saved
    result = smcpin.load_result(_write(tmp_path / "ok.npz", arrays, json.dumps(meta)))
    robot = dict(meta["settings"]["robot"], spec={"kind": "bundled", "name": "jezernik1994", "lock_joints": []})
    moved = dataclasses.replace(result, settings={**result.settings, "robot": robot})
    from smcpin.viewer import robots_of

    robots_of([moved])  # the same sizes: fine
    robot["spec"] = {"kind": "chain", "chain": {"n": 3}}
    with pytest.raises(smcpin.SmcpinError, match="its robot has changed since the run"):
        robots_of([dataclasses.replace(result, settings={**result.settings, "robot": robot})])
    with pytest.raises(InputError, match="no bundled robot of that name"):
        from smcpin.robots import robot_from_spec

        robot_from_spec({"kind": "bundled", "name": "/etc/passwd"})


def test_only_json_goes_to_the_standard_output(tmp_path, capsys):
    for flag in ("--save", "--html"):
        assert main(["simulate", "--duration", "0.02", flag, "-"]) == 2
        _one_line_error(capsys, f"{flag} -: only --json writes to the standard output")
    assert main(["reproduce", "lee1991", "--html", "-", "--out", str(tmp_path)]) == 2
    _one_line_error(capsys, "only --json")


def test_a_bom_and_a_numeric_first_row_keep_every_sample(tmp_path):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf0,0,0\n1,0.5,-0.5\n2,1,-1\n")
    assert smcpin.load_reference(bom).times.tolist() == [0.0, 1.0, 2.0]
    typo = tmp_path / "typo.csv"
    typo.write_text("O,0,0\n1,0.5,-0.5\n2,1,-1\n")  # a letter O where a 0 belongs: data, not a header
    with pytest.raises(InputError, match="line 1 column 1: 'O' is not a number"):
        smcpin.load_reference(typo)
    tabs = tmp_path / "tabs.csv"
    tabs.write_text("0\t0\n1\t1\n")
    with pytest.raises(InputError, match="separated by commas"):
        smcpin.load_reference(tabs)


def test_a_small_npz_reference_claiming_huge_arrays_is_refused_from_its_headers(tmp_path):
    path = tmp_path / "bomb.npz"
    np.savez(path, time=np.arange(3.0), position=np.zeros((3, 2)))
    header = io.BytesIO()
    np.lib.format.write_array_header_2_0(header, {"descr": "<f8", "fortran_order": False, "shape": (10**9, 2)})
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("extra.npy", header.getvalue())
    with pytest.raises(InputError, match="MiB of arrays"):
        smcpin.load_reference(path)


def test_a_sweep_folder_that_cannot_be_taken_up_is_not_left_locked(tmp_path):
    from smcpin import sweep

    a = sweep.SweepSpec(robot="lee1991", controllers=("ctm",), payloads=(0.0,), duration=0.05)
    b = sweep.SweepSpec(robot="lee1991", controllers=("ctm",), payloads=(1.0,), duration=0.05)
    sweep.run(a, folder=tmp_path / "s")
    with pytest.raises(InputError, match="holds a different sweep"):
        sweep.run(b, folder=tmp_path / "s")
    assert sweep.run(a, folder=tmp_path / "s").skipped == 1  # not "another sweep is writing"


def test_an_interrupted_sweep_says_how_to_resume_in_one_line(tmp_path, capsys, monkeypatch):
    from smcpin import sweep

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "run", interrupted)
    assert main([*SWEEP, "--out", str(tmp_path / "s")]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0], "smcpin sweep: interrupted"] and "the same command resumes" in err[0], err


def test_quiet_still_says_why_a_reproduction_fails(monkeypatch, capsys, tmp_path):
    from smcpin.experiments import jezernik1994

    monkeypatch.setattr(jezernik1994, "checks", lambda rep: [("a check", False, "it failed")])
    monkeypatch.setattr(jezernik1994, "CONTROLLERS", ("vsc-pi",))
    code = main(["reproduce", "jezernik1994", "--no-figures", "-q", "--out", str(tmp_path / "quiet")])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and "[FAILS] a check: it failed" in err
