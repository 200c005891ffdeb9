"""References: the papers' closed forms, and derivatives against finite differences."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import smcpin
from smcpin.errors import ReferenceWarning
from smcpin.references import parse_reference

ALL = [
    smcpin.Cycloidal(start=[0.0, 0.1], end=[1.0, -1.0], duration=2.0),
    smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0),
    smcpin.CosineRiseHold(delta=[-1.5, 1.0], omega=2.5, offset=[0.2, 0.0]),
    smcpin.Quintic(start=[0.0, 0.5, -0.2], end=[1.0, 0.0, 0.3], duration=1.5),
    smcpin.Sinusoid(amplitude=[0.2, 0.1], frequency=[0.5, 1.5], phase=[0.0, 1.0], offset=[1.0, 0.0]),
    smcpin.Constant(value=[0.3, -0.2]),
    smcpin.waypoints([[0.0, 0.0], [0.5, -0.3], [1.0, 0.2], [0.8, 0.0]], [0.4, 0.5, 0.5]),
]


@pytest.mark.parametrize("ref", ALL, ids=lambda r: r.kind)
def test_derivatives_match_central_differences(ref):
    t = np.linspace(0.013, 1.17, 40)  # inside the moving phases, away from the switch points
    h = 1e-6
    s, sp, sm = ref.evaluate(t), ref.evaluate(t + h), ref.evaluate(t - h)
    np.testing.assert_allclose(s.velocity, (sp.position - sm.position) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(s.acceleration, (sp.velocity - sm.velocity) / (2 * h), rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(s.jerk, (sp.acceleration - sm.acceleration) / (2 * h), rtol=1e-5, atol=1e-4)


def test_lee_eq47_cycloid_is_rest_to_rest():
    ref = smcpin.Cycloidal(start=[0, 0], end=[math.radians(60), math.radians(-60)], duration=2.0)
    s = ref.evaluate([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(s.position[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(s.position[1], [math.radians(30), math.radians(-30)], rtol=1e-12)
    np.testing.assert_allclose(s.position[2:], [[math.radians(60), math.radians(-60)]] * 2, rtol=1e-12)
    np.testing.assert_allclose(s.velocity[[0, 2, 3]], 0.0, atol=1e-12)


def test_ferrara_eq22_values():
    ref = smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0)
    t = np.array([0.0, 0.25, 1.0, 10.0])
    s = ref.evaluate(t)
    z1 = 1.6 - 1.6 * np.exp(-8 * t) - 12.8 * t * np.exp(-8 * t)
    z2 = 3.2 - 3.2 * np.exp(-8 * t) - 25.6 * t * np.exp(-8 * t)
    np.testing.assert_allclose(s.position, np.column_stack([z1, z2]), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(s.velocity[0], 0.0)


def test_jezernik_eq29_rises_then_holds():
    ref = smcpin.CosineRiseHold(delta=[-1.5], omega=math.pi / 1.2)
    s = ref.evaluate([0.0, 0.6, 1.2, 2.0])
    np.testing.assert_allclose(s.position[:, 0], [0.0, -0.75, -1.5, -1.5], atol=1e-12)
    np.testing.assert_allclose(s.velocity[2:, 0], 0.0, atol=1e-12)


def test_parse_reference_and_round_trip():
    ref = parse_reference("cycloidal start=0,0 end=1.047,-1.047 duration=2")
    assert isinstance(ref, smcpin.Cycloidal) and ref.dim == 2
    again = smcpin.references.reference_from_dict(ref.to_dict())
    np.testing.assert_array_equal(again.evaluate([0.7]).position, ref.evaluate([0.7]).position)


def test_a_scalar_is_every_channels_for_every_kind():
    """With a start of n channels (what the command line passes), a scalar end, amplitude
    or constant value is every channel's, the same for each kind."""
    start = np.array([0.1, 0.2, 0.3])
    for text in ("constant value=0.5", "quintic end=0.5 duration=1", "sinusoid amplitude=0.5 frequency=1"):
        assert parse_reference(text, defaults={"start": start, "offset": start}).dim == 3, text
    assert parse_reference("constant value=0.5").dim == 1  # no start: one channel


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("spiral", "unknown reference kind 'spiral'.*waypoints, PATH.csv, PATH.npz"),
        ("trajectory.txt", "'trajectory.txt' looks like a file: a reference file is PATH.csv or PATH.npz"),
        ("data/run degree=3", "'data/run' looks like a file"),
        ("cycloidal end=1 duration=-1", "duration must be positive"),
        ("cycloidal start=0,0 end=1,2,3 duration=1", "shape"),
        ("quintic speed=2", "no parameter 'speed'"),
        ("quintic end", "key=value"),
        ("quintic end=a", "not a number"),
        ("quintic duration=2", "needs end"),
        ("sinusoid amplitude=1 frequency=nan", "finite"),
    ],
)
def test_bad_references_are_refused(text, message):
    with pytest.raises(smcpin.SmcpinError, match=message):
        parse_reference(text)


# -- references from data --------------------------------------------------------------------
def test_two_waypoints_at_rest_are_the_rest_to_rest_quintic():
    """The quintic spline through two samples with zero velocity and acceleration at both
    ends is the one quintic polynomial with those six conditions."""
    spline = smcpin.waypoints([[0.0, 0.2], [1.0, -0.5]], [2.0])
    quintic = smcpin.Quintic(start=[0.0, 0.2], end=[1.0, -0.5], duration=2.0)
    t = np.linspace(-0.5, 2.5, 301)  # held before and after
    a, b = spline.evaluate(t), quintic.evaluate(t)
    for name in ("position", "velocity", "acceleration", "jerk"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12, err_msg=name)


def test_a_csv_trajectory_gives_its_samples_and_the_derivatives_of_the_motion(tmp_path):
    """Sampled at 10 ms, a sinusoid's spline passes through every sample and recovers its
    velocity and acceleration between them (the interpolation error of a quintic spline,
    O(h^6) in position, is far below these tolerances)."""
    t = np.linspace(0.0, 2.0, 201)
    w = np.pi
    csv = tmp_path / "sin.csv"
    np.savetxt(csv, np.c_[t, np.sin(w * t), 0.5 * np.cos(w * t)], delimiter=",", header="time,j1,j2", comments="")
    ref = smcpin.load_reference(csv, ends="free")
    assert ref.dim == 2 and ref.source == "sin.csv"
    np.testing.assert_allclose(ref.evaluate(t).position, np.c_[np.sin(w * t), 0.5 * np.cos(w * t)], atol=1e-12)
    inner = np.linspace(0.1, 1.9, 97)
    s = ref.evaluate(inner)
    np.testing.assert_allclose(s.velocity[:, 0], w * np.cos(w * inner), atol=1e-8)
    np.testing.assert_allclose(s.acceleration[:, 1], -0.5 * w**2 * np.cos(w * inner), atol=1e-6)
    npz = tmp_path / "sin.npz"
    np.savez(npz, time=t, position=np.c_[np.sin(w * t), 0.5 * np.cos(w * t)])
    same = smcpin.load_reference(npz, ends="free").evaluate(inner)
    np.testing.assert_allclose(same.acceleration, s.acceleration, atol=1e-12)


def test_a_recorded_trajectory_is_tracked_from_the_command_line(tmp_path, capsys):
    """A run's own reference, written as CSV and read back with --reference PATH.csv, is
    tracked as the original (the spline reproduces the cycloid's samples)."""
    import json

    from smcpin.cli import main

    original = smcpin.simulate("lee1991", "ctm", duration=2.0)
    csv = tmp_path / "recorded.csv"
    np.savetxt(csv, np.c_[original.time, original.reference], delimiter=",", header="t,q1,q2", comments="")
    out = tmp_path / "run.json"
    assert main(["simulate", "--reference", str(csv), "--duration", "2", "--json", str(out)]) == 0
    (run,) = json.loads(out.read_text())["runs"]
    assert (
        run["settings"]["reference"]["kind"] == "tabulated" and run["settings"]["reference"]["source"] == "recorded.csv"
    )
    np.testing.assert_allclose(run["metrics"]["error_max"], original.metrics()["error_max"], rtol=0.05)


@pytest.mark.parametrize(
    "content, message",
    [
        ("t,a\n0,0\n2,1\n1,2\n", r"sample 3 \(1 s\) does not come after sample 2"),
        ("t,a,b\n0,0,0\n1,1\n", "line 3 has 2 columns"),
        ("t,a\n0,0\n1,nan\n", "not a finite number"),
        ("t,a\n0,0\n1,x\n", "'x' is not a number"),
        ("t,a\n0,0\n", "1 data row"),
        ("0\n1\n", "separated by commas"),
    ],
)
def test_bad_trajectory_files_are_one_line(tmp_path, content, message):
    csv = tmp_path / "bad.csv"
    csv.write_text(content)
    with pytest.raises(smcpin.InputError, match=message):
        smcpin.load_reference(csv)


def test_waypoints_from_text_and_their_errors():
    ref = parse_reference("waypoints points=0,0;1,-1;0.5,0 durations=1.5,1 degree=3")
    assert isinstance(ref, smcpin.Tabulated) and ref.degree == 3 and ref.dim == 2
    np.testing.assert_allclose(ref.evaluate([0.0, 1.5, 2.5]).position, [[0, 0], [1, -1], [0.5, 0]], atol=1e-12)
    for text, message in [
        ("waypoints points=0,0;1 durations=1", "same number of coordinates"),
        ("waypoints points=0;1 durations=-1", "must be positive"),
        ("waypoints points=0;1;2 durations=1", "3 waypoints need 2 durations"),
        ("waypoints points=0;1", "needs durations"),
        ("waypoints points=0;1 durations=1 degree=4", "expected 3 or 5"),
        ("missing.csv", "not found"),
    ]:
        with pytest.raises(smcpin.InputError, match=message):
            parse_reference(text)


def test_a_csv_with_quoted_cells_reads_as_the_plain_one(tmp_path):
    """RFC 4180 quoting, as spreadsheets may write it: a quoted number is that number and a
    header name may hold a comma."""
    plain, quoted = tmp_path / "plain.csv", tmp_path / "quoted.csv"
    plain.write_text("t,q1,q2\n0,0,0.1\n0.5,0.2,0.3\n1,0.5,0.2\n")
    quoted.write_text('"t [s]","q1, rad","q2"\n"0","0",0.1\n0.5,"0.2",0.3\n"1",0.5,"2e-1"\n')
    a, b = smcpin.load_reference(plain), smcpin.load_reference(quoted)
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.values, b.values)
    bad = tmp_path / "bad.csv"
    bad.write_text('t,q1\n0,0\n1,"0.5 rad"\n')
    with pytest.raises(smcpin.InputError, match=r"line 3 column 2: '0.5 rad' is not a number"):
        smcpin.load_reference(bad)
    bad.write_text('t,q1\n0,"0\n1,0.5\n')  # a quote opened and not closed
    with pytest.raises(smcpin.InputError, match=r"line 2: .*quote"):
        smcpin.load_reference(bad)


def test_waypoints_in_python_read_as_tabulated_values_do_and_bad_ones_are_one_line_errors():
    """A flat list is the waypoints of one output (as Tabulated reads flat values); an
    integral degree given as a float is that degree; what is not a number is refused."""
    one = smcpin.waypoints([0.0, 1.0, 0.5], [1.0, 2.0])
    assert one.dim == 1
    np.testing.assert_allclose(one.evaluate([0.0, 1.0, 3.0]).position[:, 0], [0.0, 1.0, 0.5], atol=1e-12)
    as_float = smcpin.waypoints([[0.0], [1.0]], [1.0], degree=5.0)
    assert as_float.degree == 5 and isinstance(as_float.degree, int)
    same = smcpin.waypoints([[0.0], [1.0]], [1.0])
    t = np.linspace(0.0, 1.0, 7)
    np.testing.assert_array_equal(as_float.evaluate(t).position, same.evaluate(t).position)
    for kwargs, message in [
        ({"points": [["a"], [1.0]], "durations": [1.0]}, "must be numbers"),
        ({"points": [[0.0], [1.0]], "durations": ["x"]}, "must be numbers"),
        ({"points": [[0.0], [1.0]], "durations": [1.0], "degree": 4.0}, "3 or 5"),
        ({"points": [[0.0], [1.0]], "durations": [1.0], "degree": 5.5}, "3 or 5"),
        ({"points": [[0.0], [1.0]], "durations": [1.0], "degree": 5 + 0j}, "3 or 5"),
        ({"points": 1.0, "durations": []}, "at least 2 points"),
        ({"points": [], "durations": []}, "at least 2 points"),
    ]:
        with pytest.raises(smcpin.InputError, match=message):
            smcpin.waypoints(**kwargs)


def test_a_reference_of_the_wrong_size_is_refused_naming_both(tmp_path):
    csv = tmp_path / "two.csv"
    csv.write_text("t,a,b\n0,0,0\n1,0.1,0.1\n")
    with pytest.raises(
        smcpin.InputError, match=r"the reference \(two.csv\) has 2 channel\(s\); controller 'ctm' tracks 7"
    ):
        smcpin.simulate("panda", "ctm", smcpin.load_reference(csv), duration=0.1)


def test_each_reference_says_when_its_motion_stops():
    """``stops_at`` is the end of a rest-to-rest motion (after which the reference holds
    still, at zero velocity); None for a reference that never stops."""
    stopping = {
        parse_reference("cycloidal start=0,0 end=1,1 duration=2.5"): 2.5,
        parse_reference("quintic start=0 end=1 duration=1.25"): 1.25,
        parse_reference("cosine delta=1 omega=2"): math.pi / 2,
        smcpin.waypoints([[0.0], [1.0], [0.5]], [1.0, 2.5]): 3.5,
    }
    for reference, stops_at in stopping.items():
        assert reference.stops_at == pytest.approx(stops_at, rel=1e-12), reference.kind
        after = reference.evaluate([stops_at, stops_at + 0.1, stops_at + 10.0])
        np.testing.assert_allclose(after.velocity, 0.0, atol=1e-9)
        np.testing.assert_allclose(after.position, after.position[[0, 0, 0]], atol=1e-9)
    for text in ("sinusoid amplitude=0.1 frequency=1", "exponential amplitude=1 rate=8", "constant value=0.5"):
        assert parse_reference(text).stops_at is None, text


def test_a_run_lasts_its_references_motion_unless_told_and_warns_when_told_to_cut_it(recwarn):
    """Without a duration a run lasts 2 s, or the reference's whole motion (up to the next
    control period) when it is longer; a duration that ends the run before the motion is
    a one-line ReferenceWarning; one that covers it is silent."""
    long = smcpin.waypoints([[0.0, 0.0], [0.3, -0.2]], [2.5004])
    run = smcpin.simulate("lee1991", "ctm", long)
    assert run.duration == pytest.approx(2.501, abs=1e-12) and run.settings["duration"] == pytest.approx(2.501)
    np.testing.assert_allclose(run.reference[-1], [0.3, -0.2], atol=1e-12)
    short = smcpin.waypoints([[0.0, 0.0], [0.3, -0.2]], [0.5])
    assert smcpin.simulate("lee1991", "ctm", short).duration == pytest.approx(2.0)
    assert smcpin.simulate("lee1991", "ctm", long, control_dt=2e-3).duration == pytest.approx(2.502)
    assert not [w for w in recwarn if issubclass(w.category, ReferenceWarning)]
    smcpin.simulate("lee1991", "ctm", long, duration=2.6)
    assert not [w for w in recwarn if issubclass(w.category, ReferenceWarning)]
    with pytest.warns(ReferenceWarning, match=r"moves until 2.5004 s but the run lasts 1 s: the last 1.5004 s") as w:
        cut = smcpin.simulate("lee1991", "ctm", long, duration=1.0)
    assert cut.duration == pytest.approx(1.0)
    assert [x.filename for x in w] == [__file__]  # the warning names the user's line, not the toolkit's


def test_a_robots_default_reference_cut_short_is_said_too(recwarn):
    """The robot's own reference (lee1991's 2 s cycloid of eq. 47) cut by a short duration
    is said as a given one is, naming it; a default reference built for the run (a generic
    arm's, which moves in the first half of the duration) never is."""
    with pytest.warns(ReferenceWarning, match=r"lee1991's default reference moves until 2 s but the run lasts 0.5 s"):
        smcpin.simulate("lee1991", "ctm", duration=0.5)
    recwarn.clear()
    for duration in (0.2, 0.05):  # (a short run's default motion fits in its first half, however short)
        smcpin.simulate("chain-3", "ctm", duration=duration)
    assert not [w for w in recwarn if issubclass(w.category, ReferenceWarning)]


def test_a_cut_reference_is_said_once_when_the_rollouts_run_in_groups():
    """Rollouts of two integrators (one stiff) run as two groups: the reference's warning
    is still said once, at the user's call."""
    import warnings

    quintic = smcpin.Quintic(start=[0.0, 0.0, 0.0], end=[0.1, 0.1, 0.1], duration=3.0)
    plants = [smcpin.PlantOptions(damping=d) for d in (0.0, 200.0)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        runs = smcpin.simulate_many("chain-3", "ctm", quintic, duration=0.1, plant=plants)
    assert {r.settings["integrator"] for r in runs} == {"rk4", "rosenbrock"}  # two groups
    cut = [w for w in caught if issubclass(w.category, ReferenceWarning)]
    assert len(cut) == 1 and cut[0].filename == __file__


def test_a_settled_run_whose_reference_moves_at_t0_is_warned_of_the_kick():
    """settle holds the arm at rest at the reference's start: a reference moving at t = 0
    begins the run with its velocity as the velocity error, which is said (naming the
    channel and the speed); one starting at rest is not. The kick is real: computed torque
    with the exact model, error max with settle far above the one without."""
    moving = smcpin.Sinusoid(amplitude=[0.2, 0.1], frequency=[1.0, 0.5])  # 2 pi 0.2 = 1.26 rad/s at t = 0
    with pytest.warns(smcpin.errors.ReferenceWarning, match=r"moves at t = 0 \(joint1 at 1.26 rad/s\)"):
        settled = smcpin.simulate("chain-2", "ctm", moving, duration=0.3, settle=0.1)
    plants = [smcpin.PlantOptions(), smcpin.PlantOptions(damping=200.0)]  # rk4 and rosenbrock: two groups
    with pytest.warns(smcpin.errors.ReferenceWarning, match=r"moves at t = 0") as said:
        smcpin.simulate_many("chain-2", "ctm", moving, plant=plants, duration=0.1, settle=0.1)
    assert len([w for w in said if "moves at t = 0" in str(w.message)]) == 1  # said once, for both groups
    with warnings.catch_warnings():
        warnings.simplefilter("error", smcpin.errors.ReferenceWarning)
        free = smcpin.simulate("chain-2", "ctm", moving, duration=0.3)  # starts at the reference's velocity
        smcpin.simulate("chain-2", "ctm", smcpin.Quintic(end=[0.2, 0.1], duration=0.3), duration=0.3, settle=0.1)
    assert max(settled.metrics()["error_max"]) > 100 * max(free.metrics()["error_max"])


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: smcpin.Tabulated([0.0, 1e-300, 2e-300], [[0.0], [0.1], [0.2]]), "cannot be fitted by a spline"),
        (lambda: smcpin.Tabulated([0.0, 1e300], [[0.0], [1.0]]), "cannot be fitted by a spline"),
        (lambda: smcpin.Tabulated([0.0, 0.5, 1.0], [[0.0], [1e308], [0.0]]), "overflows: its velocity"),
        (lambda: smcpin.references.waypoints([[0.0], [1.0]], [1e-300]), "cannot be fitted by a spline"),
    ],
)
def test_data_at_the_ends_of_the_floats_is_refused_in_one_line(make, message):
    """Times a few 1e-300 s apart or 1e300 s long, values of 1e308: the spline cannot be made
    or its derivatives overflow; each is an InputError naming the spacing, not scipy's
    ValueError or LinAlgError."""
    with pytest.raises(smcpin.InputError, match=message) as caught:
        make()
    assert "s apart" in str(caught.value) and "\n" not in str(caught.value)


@pytest.mark.parametrize(
    "text",
    ["cycloidal end=1e308,0 duration=1", "quintic end=1,1 duration=1e-300", "sinusoid amplitude=1e308 frequency=1e10"],
)
def test_an_analytic_reference_that_is_not_finite_is_refused_before_the_run(text, capsys):
    """An analytic reference whose samples overflow is refused naming the quantity, the
    channel and the time, where the run diverged at t = 0 with a NaN command: in one line
    (no numpy warnings before it), by simulate and by a sweep before any sample runs."""
    from smcpin.cli import main

    for argv in (
        ["simulate", "--robot", "lee1991", "--duration", "0.05", "-q"],
        ["sweep", "--robot", "lee1991", "--controller", "ctm", "--payload", "0:1:2", "--duration", "0.05", "-q"],
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # an overflow on the way would end it otherwise
            assert main([*argv, "--reference", text]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is not finite: its" in err[0] and "of channel" in err[0], err
    from smcpin.controllers import make_controller
    from smcpin.simulate import reference_from_text

    robot, law = smcpin.load_robot("lee1991"), make_controller("ctm")
    reference = reference_from_text(text, robot, law.output, 0.05)
    quantity = r"is not finite: its (position|velocity|acceleration|jerk) of channel [12] at t = 0 s is (nan|-?inf)"
    with pytest.raises(smcpin.InputError, match=quantity):
        smcpin.simulate(robot, law, reference, duration=0.05)


def test_a_reference_file_whose_name_has_spaces_is_given_quoted(tmp_path, monkeypatch):
    """--reference "'my motion.csv' degree=3": the text form splits as a shell does, so a
    file name with spaces is quoted (the page on references says so)."""
    from smcpin.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "my motion.csv").write_text("t,q1,q2\n0,0,0\n0.05,0.01,0.02\n0.1,0.02,0.03\n")
    saved = tmp_path / "run.npz"
    argv = ["simulate", "--robot", "lee1991", "--duration", "0.1", "-q", "--save", str(saved)]
    assert main([*argv, "--reference", "'my motion.csv' degree=3"]) == 0
    assert smcpin.load_result(saved).reference[-1] == pytest.approx([0.02, 0.03])
