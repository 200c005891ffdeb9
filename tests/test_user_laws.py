"""A user's law on the command line and through the API: its gains' kinds, how it is made,
what a run records of it, and its failures, each one line (status 2) or the run's failure."""

from __future__ import annotations

import json
import sys
import textwrap
import warnings

import pytest

import smcpin
from smcpin.cli import main
from smcpin.controllers import make_controller
from smcpin.errors import GainError, InputError

LAWS = textwrap.dedent(
    """
    import dataclasses
    import os
    import pathlib
    import time

    from smcpin.controllers import Controller, ControllerParams


    class PD(Controller):
        name = "pd"

        def setup(self, nominal, q0, v0, reference):
            pass

        def compute(self, t, q, v, r, rd, rdd):
            return 100 * (r - q) + 10 * (rd - v) + self.nominal.gravity(q)


    @dataclasses.dataclass(frozen=True, eq=False)
    class SwitchParams(ControllerParams):
        gravity: bool = True
        mode: str = "a"
        Kp: float = 100.0


    class Switch(PD):
        Params = SwitchParams
        seen = []

        def setup(self, nominal, q0, v0, reference):
            Switch.seen.append((self.params.gravity, self.params.mode, self.params.Kp))


    class NeedsFrame(PD):
        def __init__(self, frame, **kw):
            super().__init__(**kw)


    class Thing:
        pass


    class Recorded:
        def to_dict(self):
            return {"kind": "recorded", "value": 3}


    @dataclasses.dataclass(frozen=True, eq=False)
    class ThingParams(ControllerParams):
        thing: object = dataclasses.field(default_factory=Thing)


    class HoldsThing(PD):
        Params = ThingParams


    @dataclasses.dataclass(frozen=True, eq=False)
    class RecordedParams(ControllerParams):
        thing: object = dataclasses.field(default_factory=Recorded)


    class HoldsRecorded(PD):
        Params = RecordedParams


    class Arrays:
        def to_dict(self):
            import numpy
            return {"gains": numpy.array([1.0, 2.0]), "scale": numpy.float64(0.5)}


    @dataclasses.dataclass(frozen=True, eq=False)
    class PathParams(ControllerParams):
        table: object = dataclasses.field(default_factory=lambda: pathlib.Path("gains.csv"))
        arrays: object = dataclasses.field(default_factory=Arrays)


    class HoldsPath(PD):
        Params = PathParams


    @dataclasses.dataclass(frozen=True, eq=False)
    class GainsParams(ControllerParams):
        gains: float = 1.0


    class NamedGains(PD):
        Params = GainsParams


    class Broke(PD):
        def compute(self, t, q, v, r, rd, rdd):
            if t >= 0.3:
                raise ValueError("my law broke")
            return super().compute(t, q, v, r, rd, rdd)


    class Exits(PD):
        def compute(self, t, q, v, r, rd, rdd):
            if t >= 0.1:
                raise SystemExit(3)
            return super().compute(t, q, v, r, rd, rdd)


    class NanCommand(PD):
        def compute(self, t, q, v, r, rd, rdd):
            u = super().compute(t, q, v, r, rd, rdd)
            return u * float("nan") if t >= 0.02 else u


    class NanSignal(PD):
        def setup(self, nominal, q0, v0, reference):
            self.s = self.add_signal("s", 1, "rad/s")

        def compute(self, t, q, v, r, rd, rdd):
            self.s[:] = float("nan")
            return super().compute(t, q, v, r, rd, rdd)


    class BadMetrics(PD):
        @classmethod
        def derived_metrics(cls, signals):
            return signals["missing"]


    class ExitMetrics(PD):
        @classmethod
        def derived_metrics(cls, signals):
            raise SystemExit(3)


    class Dies(PD):
        def setup(self, nominal, q0, v0, reference):
            time.sleep(1.0)  # the other law's samples finish first

        def compute(self, t, q, v, r, rd, rdd):
            if t >= 0.1:
                os._exit(1)
            return super().compute(t, q, v, r, rd, rdd)
    """
)


@pytest.fixture
def laws(tmp_path, monkeypatch):
    """The module ``userlaws`` of the laws above, importable (also by worker processes)."""
    (tmp_path / "userlaws.py").write_text(LAWS)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "userlaws", raising=False)
    import userlaws

    yield userlaws
    sys.modules.pop("userlaws", None)


def _simulate(*args: str) -> list[str]:
    return ["simulate", "--robot", "lee1991", "--duration", "0.05", "-q", *args]


def test_a_bool_gain_is_read_as_true_or_false_and_a_text_gain_keeps_its_text(laws, capsys):
    for given, expected in [("false", False), ("ON", True)]:
        laws.Switch.seen.clear()
        assert main(_simulate("--controller", "userlaws:Switch", "--gain", f"gravity={given}", "--gain", "mode=1")) == 0
        assert laws.Switch.seen == [(expected, "1", 100.0)]
    assert main(_simulate("--controller", "userlaws:Switch", "--gain", "gravity=maybe")) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("smcpin simulate: error: ") and "gravity" in err and "true/false" in err and "\n" not in err
    # the API reads the same words the same way, and refuses the same
    for given, expected in [("false", False), ("OFF", False), ("0", False), ("No", False), ("yes", True), (1, True)]:
        assert make_controller("userlaws:Switch", gravity=given).params.gravity is expected
    with pytest.raises(GainError, match="gravity"):
        make_controller("userlaws:Switch", gravity="sometimes")
    with pytest.raises(GainError, match="gravity"):
        make_controller("userlaws:Switch", gravity=2)
    with pytest.raises(GainError, match="Kp must be numeric"):
        make_controller("userlaws:Switch", Kp="high")
    # a gain of another type whose default is a named choice takes numbers as numbers
    # (Ferrara's M: Any = "nominal", or a vector of torques)
    from smcpin.controllers import find
    from smcpin.controllers.base import text_gains

    assert "M" not in text_gains(find("fosmc").Params) and text_gains(laws.Switch.Params) == {"gravity", "mode"}
    argv = ["--robot", "ferrara2007", "--controller", "fosmc", "--gain", "M=5,3", "--json", "-"]
    assert main(_simulate(*argv)) == 0
    (run,) = json.loads(capsys.readouterr().out)["runs"]
    assert run["settings"]["controller"]["params"]["M"] == [5.0, 3.0]


def test_sweep_gains_keep_a_text_gain_per_law(laws):
    from smcpin.cli import _sweep_gains

    gains = _sweep_gains(["userlaws:Switch.mode=2", "gravity=off"], ["userlaws:Switch"])
    assert gains == {"userlaws:Switch": {"mode": "2", "gravity": "off"}}
    assert _sweep_gains(["Kp=2"], ["userlaws:Switch", "ctm"]) == {"userlaws:Switch": {"Kp": 2.0}, "ctm": {"Kp": 2.0}}
    # the spec holds a true/false gain as the law reads it: gravity=off and gravity=false are
    # one sweep, in one default folder
    from smcpin.sweep import SweepSpec, digest

    specs = [
        SweepSpec(robot="lee1991", controllers=("userlaws:Switch",), gains={"userlaws:Switch": {"gravity": word}})
        for word in ("off", "false", "0", False)
    ]
    assert {spec.gains["userlaws:Switch"]["gravity"] for spec in specs} == {False}
    assert len({digest(spec) for spec in specs}) == 1
    assert specs[0].law("userlaws:Switch").params.gravity is False


def test_a_sweep_folder_written_with_a_gains_text_resumes(laws, tmp_path):
    """A folder whose sweep.json holds a true/false gain as text (as written before the spec
    held it as a bool) is the same sweep: it resumes, it is not refused as another."""
    import json

    from smcpin import sweep

    spec = sweep.SweepSpec(
        robot="lee1991",
        controllers=("userlaws:Switch",),
        payloads=(0.0,),
        duration=0.05,
        gains={"userlaws:Switch": {"gravity": "off"}},
    )
    folder = tmp_path / "s"
    sweep.run(spec, folder=folder)
    described = json.loads((folder / sweep.SPEC_FILE).read_text())
    assert described["gains"]["userlaws:Switch"]["gravity"] is False
    described["gains"]["userlaws:Switch"]["gravity"] = "off"
    (folder / sweep.SPEC_FILE).write_text(json.dumps(described))
    assert sweep.run(spec, folder=folder).skipped == 1
    described["gains"]["userlaws:Switch"]["gravity"] = "on"  # another sweep: still refused
    (folder / sweep.SPEC_FILE).write_text(json.dumps(described))
    with pytest.raises(smcpin.InputError, match="holds a different sweep"):
        sweep.run(spec, folder=folder)


@pytest.mark.parametrize("init", ['raise RuntimeError("boom in init")', "def f(:"])
def test_a_law_whose_package_fails_to_import_is_one_line(tmp_path, monkeypatch, capsys, init):
    """--controller pkg.mod:Class whose package raises, or does not parse, when imported:
    one line naming the module and the error (the command looks for the law's file among
    its inputs before it runs, which imports the package)."""
    (tmp_path / "brokenpkg").mkdir()
    (tmp_path / "brokenpkg" / "__init__.py").write_text(init + "\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(_simulate("--controller", "brokenpkg.laws:Law")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "importing 'brokenpkg.laws' failed" in err[0], err


def test_a_law_that_requires_a_constructor_argument_is_one_line(laws, capsys):
    assert main(_simulate("--controller", "userlaws:NeedsFrame")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("smcpin simulate: error: controller 'userlaws:NeedsFrame'") and "'frame'" in err
    with pytest.raises(InputError, match=r"NeedsFrame.*'frame'"):
        make_controller(laws.NeedsFrame)


def test_a_gain_holding_an_object_is_recorded_by_its_to_dict_or_refused_before_the_run(laws, tmp_path, capsys):
    out = tmp_path / "run.json"
    # an object without to_dict(): refused when the law is made, before the run, in one line
    assert main(_simulate("--controller", "userlaws:HoldsThing", "--save", str(tmp_path / "run.npz"))) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gain thing holds a Thing" in err and "to_dict()" in err
    assert not (tmp_path / "run.npz").exists()
    with pytest.raises(GainError, match="gain thing holds a Thing"):
        make_controller("userlaws:HoldsThing")
    # an object with to_dict(): recorded as what it returns, in --json and in a saved result that loads
    npz = tmp_path / "rec.npz"
    assert main(_simulate("--controller", "userlaws:HoldsRecorded", "--json", str(out), "--save", str(npz))) == 0
    (run,) = json.loads(out.read_text())["runs"]
    assert run["settings"]["controller"]["params"]["thing"] == {"kind": "recorded", "value": 3}
    loaded = smcpin.load_result(npz)
    assert loaded.settings["controller"]["params"]["thing"] == {"kind": "recorded", "value": 3}
    # what the writers record besides plain values (a path, NumPy values) is no reason to refuse
    assert main(_simulate("--controller", "userlaws:HoldsPath", "--json", str(out))) == 0
    (run,) = json.loads(out.read_text())["runs"]
    assert run["settings"]["controller"]["params"]["table"] == "gains.csv"
    assert run["settings"]["controller"]["params"]["arrays"] == {"gains": [1.0, 2.0], "scale": 0.5}
    # the built-in output map is recorded the same way as before
    fosmc = make_controller("fosmc", output="frame:tip:xz")
    assert fosmc.params.to_dict()["output"] == fosmc.params.output.to_dict()


def test_a_gain_named_like_make_controllers_own_arguments_is_refused_in_one_line(laws, capsys):
    assert main(_simulate("--controller", "userlaws:NamedGains", "--gain", "gains=200,20")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "field 'gains'" in err and "rename the field" in err
    with pytest.raises(InputError, match="field 'gains'"):
        make_controller("userlaws:NamedGains")
    with pytest.raises(InputError, match="field 'gains'"):
        smcpin.controllers.register(laws.NamedGains)


ENTRY_POINTS = """[smcpin.controllers]
ctm = userlaws:PD
pd-user = userlaws:PD
"""


def test_an_entry_point_named_like_a_built_in_law_is_said_once(laws, tmp_path, monkeypatch, capsys):
    from smcpin import controllers

    info = tmp_path / "userlaws_dist-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: userlaws-dist\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    monkeypatch.setattr(controllers, "_SHADOWED", set())
    monkeypatch.setattr(controllers, "_SHADOWS_CHECKED", False)
    with pytest.warns(controllers.ShadowedLawWarning, match=r"'ctm' of userlaws-dist .*hidden") as caught:
        assert controllers.find("ctm") is controllers.ComputedTorque
        controllers.find("ctm")
        controllers.available()
    assert len(caught) == 1 and caught[0].filename == __file__  # the user's line
    assert controllers.find("pd-user") is laws.PD  # the others are found as before
    monkeypatch.setattr(controllers, "_SHADOWED", set())
    with pytest.warns(controllers.ShadowedLawWarning, match="userlaws-dist") as caught:
        assert main(["controllers"]) == 0
    assert len(caught) == 1 and "pd-user" in capsys.readouterr().out
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        controllers.find("ctm")  # said once per process


def test_a_matrix_cell_whose_law_raises_keeps_the_laws_message(laws, tmp_path):
    from smcpin import matrix

    report = matrix.run(["lee1991"], ["userlaws:Broke"], "nominal")
    (cell,) = report["cells"]
    assert cell["status"] == "failed" and not cell["pass"]
    assert "ValueError: my law broke (userlaws.py:" in cell["message"] and "in compute)" in cell["message"]
    assert "my law broke" in matrix.table(report)
    matrix.write_json(report, tmp_path / "m.json")
    (written,) = json.loads((tmp_path / "m.json").read_text())["cells"]
    assert written["message"] == cell["message"]


def test_a_law_that_raises_systemexit_fails_its_samples_not_the_sweep(laws, tmp_path):
    from smcpin import matrix, sweep

    spec = sweep.SweepSpec(robot="lee1991", controllers=("userlaws:PD", "userlaws:Exits"), duration=0.2)
    result = sweep.run(spec, folder=tmp_path / "s")
    by = {r["controller"]: r for r in result.rows}
    assert by["userlaws:PD"]["status"] == "completed"
    assert by["userlaws:Exits"]["status"] == "failed" and "SystemExit(3)" in by["userlaws:Exits"]["message"]
    assert len((tmp_path / "s" / sweep.JOURNAL).read_text().splitlines()) == 2
    (cell,) = matrix.run(["lee1991"], ["userlaws:Exits"], "nominal")["cells"]
    assert cell["status"] == "failed" and "SystemExit(3)" in cell["message"]


def test_a_law_that_raises_systemexit_fails_its_run_and_its_own_metrics_fail_their_rows(laws, tmp_path, capsys):
    """SystemExit in a law is the run's failure, with the samples before it, in simulate as
    in a sweep; a law whose derived_metrics fail fails its sweep rows, not the sweep."""
    from smcpin import sweep

    with pytest.raises(smcpin.SimulationError, match=r"t = 0.1 s: the law raised SystemExit\(3\), and a law") as err:
        smcpin.simulate("lee1991", make_controller("userlaws:Exits"), duration=0.2)
    assert len(err.value.result.time) == 100
    assert main(["simulate", "--controller", "userlaws:Exits", "--duration", "0.2", "-q"]) == 1
    assert "SystemExit(3)" in capsys.readouterr().err
    spec = sweep.SweepSpec(robot="lee1991", controllers=("userlaws:PD", "userlaws:BadMetrics"), duration=0.1)
    by = {r["controller"]: r for r in sweep.run(spec, folder=tmp_path / "s").rows}
    assert by["userlaws:PD"]["status"] == "completed" and by["userlaws:BadMetrics"]["status"] == "failed"
    assert "derived_metrics failed: KeyError: 'missing'" in by["userlaws:BadMetrics"]["message"]
    saved = tmp_path / "bad.npz"  # the run is kept before its metrics are asked for
    assert main(_simulate("--controller", "userlaws:BadMetrics", "--save", str(saved))) == 2
    assert "derived_metrics failed" in capsys.readouterr().err and len(smcpin.load_result(saved).time) == 51
    run = smcpin.simulate("lee1991", make_controller("userlaws:ExitMetrics"), duration=0.05)
    with pytest.raises(InputError, match=r"derived_metrics failed: the law raised SystemExit\(3\)"):
        run.metrics()  # one of the law's own methods: it may not end the program either
    from smcpin import matrix

    cells = matrix.run(["lee1991"], ["userlaws:BadMetrics", "userlaws:ExitMetrics", "ctm"], "nominal")["cells"]
    assert [c["status"] for c in cells] == ["failed", "failed", "completed"]  # its cell, not the matrix
    assert "KeyError: 'missing'" in cells[0]["message"] and "SystemExit(3)" in cells[1]["message"]


def test_a_worker_that_dies_keeps_the_finished_samples_and_says_so_in_one_line(laws, tmp_path, capsys):
    from smcpin import sweep

    out = tmp_path / "s"
    argv = ["sweep", "--robot", "lee1991", "--controller", "userlaws:PD", "--controller", "userlaws:Dies"]
    argv += ["--payload", "0,1", "--duration", "0.2", "--workers", "2", "--out", str(out), "-q"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "a worker process died" in err
    assert "userlaws:Dies/p0/s0" in err and "the same command runs the rest" in err
    rows = [json.loads(line) for line in (out / sweep.JOURNAL).read_text().splitlines()]
    assert sorted(r["id"] for r in rows) == ["userlaws:PD/p0/s0", "userlaws:PD/p1/s0"]
    assert all(r["status"] == "completed" for r in rows)


def test_a_dask_worker_that_dies_keeps_the_finished_samples_and_says_so_in_one_line(laws, tmp_path):
    """As with worker processes: the samples a dead Dask worker took are named, every
    finished one is kept (on disk with a folder, as the error's sweep without one)."""
    from smcpin import sweep

    spec = sweep.SweepSpec(robot="lee1991", controllers=("userlaws:PD", "userlaws:Dies"), duration=0.2)
    with pytest.raises(sweep.WorkerDied, match=r"a worker process died .* userlaws:Dies/p0/s0") as err:
        sweep.run(spec, workers=2, scheduler="local")
    assert "\n" not in str(err.value) and "rows of this error's .sweep" in str(err.value)
    assert err.value.unfinished == ["userlaws:Dies/p0/s0"]
    assert [r["id"] for r in err.value.sweep.rows] == ["userlaws:PD/p0/s0"]
    with pytest.raises(sweep.WorkerDied, match=r"kept in .*samples.jsonl: the same command runs the rest"):
        sweep.run(spec, workers=2, scheduler="local", folder=tmp_path / "s")
    rows = [json.loads(line) for line in (tmp_path / "s" / sweep.JOURNAL).read_text().splitlines()]
    assert [r["id"] for r in rows] == ["userlaws:PD/p0/s0"]


def _strict(text: str) -> object:
    """JSON as a strict parser (JavaScript's JSON.parse) reads it: NaN and Infinity refused."""

    def refuse(token: str) -> None:
        raise AssertionError(f"{token} is not JSON")

    return json.loads(text, parse_constant=refuse)


def test_json_outputs_and_the_sweep_journal_are_strict_json_and_resume_to_the_same_table(laws, tmp_path):
    from smcpin import sweep

    out = tmp_path / "run.json"
    assert main(_simulate("--controller", "userlaws:NanCommand", "--json", str(out))) == 1  # diverged
    (run,) = _strict(out.read_text())["runs"]
    assert run["divergence"]["quantity"] == "command" and run["divergence"]["value"] is None
    from smcpin.result import write_json

    write_json(tmp_path / "api.json", [{"value": float("nan"), "bound": float("inf")}])  # the API writes the same
    assert _strict((tmp_path / "api.json").read_text()) == {"runs": [{"value": None, "bound": None}]}
    spec = sweep.SweepSpec(robot="lee1991", controllers=("userlaws:NanSignal",), payloads=(0.0, 1.0), duration=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a signal that is NaN throughout may be said
        first = sweep.run(spec, folder=tmp_path / "s")
        again = sweep.run(spec, folder=tmp_path / "s")
    lines = (tmp_path / "s" / sweep.JOURNAL).read_text().splitlines()
    rows = [_strict(line) for line in lines]
    assert len(rows) == 2 and all(r["status"] == "completed" and r["s_max"] is None for r in rows)
    assert again.skipped == 2 and again.table() == first.table()
    assert all(r["s_max"] != r["s_max"] for r in again.rows)  # NaN again, as it was computed
    argv = ["sweep", "--robot", "lee1991", "--controller", "userlaws:NanSignal", "--duration", "0.05", "-q"]
    assert main([*argv, "--payload", "0,1", "--out", str(tmp_path / "s"), "--json", str(tmp_path / "s.json")]) == 0
    doc = _strict((tmp_path / "s.json").read_text())
    assert [r["s_max"] for r in doc["rows"]] == [None, None]


def test_a_sweeps_table_says_its_first_failure_and_its_figure_draws_no_empty_legend(laws, tmp_path):
    from smcpin import sweep

    spec = sweep.SweepSpec(robot="lee1991", controllers=("userlaws:Broke",), payloads=(0.0, 1.0), duration=0.4)
    result = sweep.run(spec)
    table = result.table()
    last = table.splitlines()[-1]
    assert last.startswith("first failure (2 failed): userlaws:Broke/p0/s0: ")
    assert "ValueError: my law broke (userlaws.py:" in last
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib's "No artists with labels found to put in legend"
        assert result.figure(tmp_path / "f.png").stat().st_size > 0
