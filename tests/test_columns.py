"""One law, one loop: every law, ours and a user's, stepped as the columns of one run gives
what one run per rollout gives, with the options that change what a law computes."""

from __future__ import annotations

import sys
import typing
from pathlib import Path

import numpy as np
import pytest

import smcpin
from smcpin.controllers import REGISTRY, make_controller

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))  # the out-of-tree example law, found by its import path
USER_LAWS = ("custom_law:PDGravity", "custom_law:SuperTwisting")

# law -> (robot, gains and options other than the defaults, simulate options)
CASES = {
    # continuous joints: nq != nv
    "ctm": ("kinova", {"Kp": [300.0, 250.0, 300.0, 250.0, 300.0, 350.0], "Kv": 35.0}, {}),
    "smc-thm1": ("panda", {"inertia": "mean", "kx1": 30.0, "delta": 0.02}, {"settle": 0.05}),
    "smc-thm2": ("ferrara2007", {"inertia": "diagonal", "kx2": 20.0}, {"settle": 0.05}),  # mimic rotors
    "inverse-dynamics": ("panda", {"output": "frame:panda_hand", "Kp": 100.0, "Kv": 20.0}, {}),  # task space
    "fosmc": ("chain-3", {"B0_configuration": [0.2, -0.3, 0.4], "M": "nominal", "rho": 4.0}, {}),
    "fosmc-smooth": (
        "lee1991",
        {"M": [20.0, 5.0], "alpha": 0.1, "Gamma_s": 3.0, "T1": 2.0, "rho": 4.0},
        {"delay": 0.002},
    ),
    "sosmc": ("chain-4-spatial", {"V_M": 300.0, "alpha_star": 0.6, "Kp": 50.0}, {}),
    "vsc-pi": (
        "jezernik1994",
        {"observer_pole": 300.0, "J": "mean"},
        {"load": smcpin.RampLoad([20.0, 5.0], 0.05, 0.1)},
    ),
    "vsc-linear": ("jezernik1994", {"observer_pole": 700.0, "Kv": 40.0}, {}),
    "custom_law:PDGravity": ("chain-5-spatial", {"Kp": 500.0, "Kv": 45.0}, {}),
    "custom_law:SuperTwisting": ("panda", {"lam": 15.0, "k2": 200.0}, {"settle": 0.02}),
}


def _uncertainties(robot):
    """Three different uncertainties: a true and a nominal model each (no pooling)."""
    from smcpin.robots import link_joints

    links = len(link_joints(robot.model))
    return [
        smcpin.Uncertainty(),
        smcpin.Uncertainty(payloads=(smcpin.Payload(0.3),), model_error=smcpin.ModelError(0.1, 0.05)),
        smcpin.Uncertainty(payloads=(smcpin.Payload(0.6),), model_error=smcpin.ModelError.random(0.1, links, seed=4)),
    ]


def _equal(a: smcpin.Result, b: smcpin.Result, rtol: float) -> None:
    assert a.status == b.status and len(a.time) == len(b.time)
    pairs = [(name, getattr(a, name), getattr(b, name)) for name in ("q", "v", "command", "torque", "output")]
    pairs += [(f"signal {k}", a.signals[k], b.signals[k]) for k in b.signals]
    assert set(a.signals) == set(b.signals)
    for name, x, y in pairs:
        scale = max(float(np.abs(y).max()), 1e-12)
        assert float(np.abs(x - y).max()) <= rtol * scale, f"{name}: {np.abs(x - y).max():.3g} of {scale:.3g}"


def test_every_law_is_tested_here():
    assert set(CASES) == set(REGISTRY) | set(USER_LAWS)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_rollouts_stepped_together_equal_one_run_each(name):
    robot_name, gains, options = CASES[name]
    robot = smcpin.load_robot(robot_name)
    uncertainties = _uncertainties(robot)
    plants = [smcpin.PlantOptions(damping=d) for d in (0.0, 0.05, 0.1)]  # and a friction each
    duration = 0.15
    many = smcpin.simulate_many(
        robot, make_controller(name, **gains), uncertainties=uncertainties, plant=plants, duration=duration, **options
    )
    assert len(many) == 3 and all(r.timing["rollouts"] == 3 for r in many)
    for u, p, together in zip(uncertainties, plants, many, strict=True):
        alone = smcpin.simulate(
            robot, make_controller(name, **gains), uncertainty=u, plant=p, duration=duration, **options
        )
        assert alone.status == "completed" and np.abs(alone.command).max() > 0
        _equal(together, alone, rtol=1e-12)
        assert together.settings["uncertainty"] == alone.settings["uncertainty"]
        assert together.settings["plant"] == alone.settings["plant"]
    assert not np.allclose(many[0].q, many[2].q)  # the rollouts did differ


def test_rollouts_that_share_their_models_are_pooled_and_agree_to_rounding():
    """Equal uncertainties share one true and one nominal model: Pinocchio's pool evaluates
    them together; pooled and direct calls agree to rounding."""
    robot = smcpin.load_robot("panda")
    u = smcpin.Uncertainty(payloads=(smcpin.Payload(1.0),), model_error=smcpin.ModelError(0.1))
    many = smcpin.simulate_many(robot, "smc-thm1", uncertainties=[u] * 4, duration=0.2, settle=0.05)
    alone = smcpin.simulate(robot, "smc-thm1", uncertainty=u, duration=0.2, settle=0.05)
    for r in many:
        _equal(r, alone, rtol=1e-9)


def test_pooled_calls_on_two_threads_give_the_same_bits():
    """The pool's threads split the columns; each column is computed as on one thread."""
    robot = smcpin.load_robot("panda")
    light, heavy = (
        smcpin.Uncertainty(payloads=(smcpin.Payload(m),), model_error=smcpin.ModelError(0.1)) for m in (0.5, 2.0)
    )
    # equal models pooled (two groups of three) and a lone column
    uncs = [light] * 3 + [heavy] * 3 + [smcpin.Uncertainty(payloads=(smcpin.Payload(1.0),))]
    options = [smcpin.PlantOptions(damping=0.1 * b) for b in range(len(uncs))]
    one, two = (
        smcpin.simulate_many(robot, "fosmc", uncertainties=uncs, plant=options, duration=0.1, threads=t) for t in (1, 2)
    )
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.torque, b.torque)
    for bad in (0, 1.5, True):
        with pytest.raises(smcpin.InputError, match="threads must be a positive integer"):
            smcpin.simulate_many(robot, "ctm", duration=0.01, threads=bad)


def test_rollouts_whose_friction_needs_the_implicit_plant_are_stepped_apart():
    """``auto`` picks the integrator per rollout (RK4, or the implicit method where the
    friction is too stiff for it): a batch mixing both steps each kind apart, so every
    rollout equals its run alone; a plant of mixed rollouts says so in one line."""
    robot = smcpin.load_robot("chain-3")
    plants = [smcpin.PlantOptions(damping=d) for d in (0.0, 200.0, 0.05, 200.0)]
    full = robot.default_reference(2.0)  # its whole 0.3 rad move, in the 0.1 s run: a brisk one
    move = smcpin.Quintic(start=full.start, end=full.end, duration=0.1)
    many = smcpin.simulate_many(robot, "smc-thm1", move, plant=plants, duration=0.1, settle=0.02)
    assert [r.settings["integrator"] for r in many] == ["rk4", "rosenbrock", "rk4", "rosenbrock"]
    assert [r.timing["rollouts"] for r in many] == [2, 2, 2, 2]
    for p, together in zip(plants, many, strict=True):
        _equal(together, smcpin.simulate(robot, "smc-thm1", move, plant=p, duration=0.1, settle=0.02), rtol=1e-12)
    with pytest.raises(
        smcpin.InputError, match=r"auto resolves to rk4 for rollouts \[0\]; rosenbrock for rollouts \[1\]"
    ):
        smcpin.Plant([robot.model] * 2, 1e-3, plants[:2])


def test_measurement_noise_is_each_rollouts_own():
    robot = smcpin.load_robot("lee1991")
    plants = [smcpin.PlantOptions(noise_q=1e-4, noise_v=1e-3, seed=s) for s in (1, 2)]
    many = smcpin.simulate_many(robot, "ctm", uncertainties=[None, None], plant=plants, duration=0.1)
    for p, together in zip(plants, many, strict=True):
        _equal(together, smcpin.simulate(robot, "ctm", plant=p, duration=0.1), rtol=1e-12)
    assert not np.allclose(many[0].command, many[1].command)


def test_a_diverging_rollout_is_frozen_and_reported_while_the_others_go_on():
    robot = smcpin.load_robot("chain-3")
    heavy = smcpin.Uncertainty(payloads=(smcpin.Payload(100.0),))
    many = smcpin.simulate_many(robot, "smc-thm2", uncertainties=[None, heavy, None], duration=2.0)
    assert [r.status for r in many] == ["completed", "diverged", "completed"]
    with pytest.raises(smcpin.SimulationDiverged) as err:
        smcpin.simulate(robot, "smc-thm2", uncertainty=heavy, duration=2.0)
    d = many[1].divergence
    assert d is not None and 0 < d["time"] < 2.0
    assert (d["time"], d["joint"], d["quantity"]) == (err.value.time, err.value.joint, err.value.quantity)
    _equal(many[1], err.value.result, rtol=1e-12)  # the same samples before the divergence
    # rollouts 0 and 2 share their models: pooled, they agree with a run alone to rounding
    _equal(many[0], smcpin.simulate(robot, "smc-thm2", duration=2.0), rtol=1e-9)
    assert len(many[0].time) == 2001 > len(many[1].time)


def test_a_law_that_replaces_its_signal_is_logged_and_a_wrong_shape_is_an_error():
    from custom_law import SuperTwisting

    robot = smcpin.load_robot("lee1991")
    result = smcpin.simulate(robot, SuperTwisting(), duration=0.1)
    lam = SuperTwisting.Params().lam
    s = (result.reference_velocity - result.v) + lam * result.error  # s = ed + lam e
    np.testing.assert_allclose(result.signals["s"], s, rtol=1e-12, atol=1e-15)
    assert np.abs(result.signals["s"]).max() > 0

    class Flat(SuperTwisting):
        def compute(self, t, q, v, r, rd, rdd):
            u = super().compute(t, q, v, r, rd, rdd)
            self.signals["s"] = self.signals["s"][:, 0]  # a vector, not (channels, rollouts)
            return u

    with pytest.raises(smcpin.SimulationError, match=r"signal 's' to shape \(2,\); expected shape \(2, 1\)"):
        smcpin.simulate(robot, Flat(), duration=0.1)

    class Gone(SuperTwisting):
        def compute(self, t, q, v, r, rd, rdd):
            u = super().compute(t, q, v, r, rd, rdd)
            del self.signals["s"]
            return u

    with pytest.raises(smcpin.SimulationError, match=r"signal 's' to nothing \(it removed the signal\)") as err:
        smcpin.simulate(robot, Gone(), duration=0.1)
    assert err.value.result is not None and len(err.value.result.time) == 0

    class Late(SuperTwisting):
        def compute(self, t, q, v, r, rd, rdd):
            if t >= 0.05:
                self.signals["late"] = np.zeros((1, 1))
            return super().compute(t, q, v, r, rd, rdd)

    with pytest.raises(smcpin.SimulationError, match=r"t = 0.05 s: .*added the signal\(s\) late while running") as err:
        smcpin.simulate(robot, Late(), duration=0.1)  # found at the sample that added it
    assert len(err.value.result.time) == 50


def test_a_law_is_found_by_name_import_path_register_and_entry_point(tmp_path, monkeypatch):
    from smcpin import controllers
    from smcpin.cli import main

    assert controllers.find("custom_law:SuperTwisting").name == "super-twisting"
    with pytest.raises(smcpin.InputError, match="cannot import module 'nope'"):
        controllers.find("nope:Law")
    with pytest.raises(smcpin.InputError, match="has no 'Nope'"):
        controllers.find("custom_law:Nope")
    with pytest.raises(smcpin.InputError, match=r"not a smcpin\.controllers\.Controller subclass"):
        controllers.find("custom_law:main")
    with pytest.raises(smcpin.UnknownNameError, match="module:Class"):
        controllers.find("no-such-law")
    # an installed package's entry point (a distribution's metadata on the path)
    dist = tmp_path / "userlaws-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: userlaws\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[smcpin.controllers]\npd-gravity = custom_law:PDGravity\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert controllers.find("pd-gravity").__name__ == "PDGravity"
    assert "pd-gravity" in controllers.list_controllers()
    # register(): under a name of its own
    from custom_law import SuperTwisting

    monkeypatch.setitem(controllers.REGISTRY, "placeholder", controllers.REGISTRY["ctm"])
    with pytest.raises(smcpin.InputError, match="is taken"):
        controllers.register(SuperTwisting, "placeholder")
    controllers.register(SuperTwisting, "st-demo")
    try:
        assert smcpin.simulate("lee1991", "st-demo", duration=0.05).controller == "super-twisting"
    finally:
        controllers.REGISTRY.pop("st-demo")
    assert main(["controllers"]) == 0


@pytest.mark.slow
def test_the_command_line_runs_a_users_law_alone_and_in_a_sweep(tmp_path, capsys):
    import json
    import os
    import subprocess

    env = {**os.environ, "PYTHONPATH": str(EXAMPLES)}
    smcpin_cli = [sys.executable, "-m", "smcpin.cli"]
    run = subprocess.run(
        [*smcpin_cli, "simulate", "--robot", "lee1991", "--controller", "custom_law:SuperTwisting",
         "--payload", "0.5@tip", "--mass-error", "0.1", "--duration", "0.5", "--gain", "k2=300",
         "--json", str(tmp_path / "run.json")],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    (entry,) = json.loads((tmp_path / "run.json").read_text())["runs"]
    assert entry["controller"] == "super-twisting" and entry["settings"]["controller"]["params"]["k2"] == 300
    assert "s_max" in entry["metrics"]
    sweep = subprocess.run(
        [*smcpin_cli, "sweep", "--robot", "lee1991", "--controller", "custom_law:PDGravity", "--controller", "ctm",
         "--payload", "0:1:2", "--duration", "0.3", "--gain", "custom_law:PDGravity.Kp=900", "--gain", "Kv=30",
         "--workers", "2", "--out", str(tmp_path / "sw"), "--json", str(tmp_path / "sweep.json")],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300,
    )  # fmt: skip
    assert sweep.returncode == 0, sweep.stderr
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert doc["spec"]["gains"] == {"custom_law:PDGravity": {"Kp": 900.0, "Kv": 30.0}, "ctm": {"Kv": 30.0}}
    rows = {r["id"]: r for r in doc["rows"]}
    assert len(rows) == 4 and all(r["status"] == "completed" for r in rows.values())
    assert "e_max" in rows["custom_law:PDGravity/p1/s0"]  # the law's own signal's metrics
    # the same sample simulated alone, with the same gains
    sys.modules.pop("custom_law", None)
    alone = smcpin.simulate(
        "lee1991",
        make_controller("custom_law:PDGravity", Kp=900.0, Kv=30.0),
        uncertainty=smcpin.Uncertainty(payloads=(smcpin.Payload(1.0),)),
        duration=0.3,
    )
    assert rows["custom_law:PDGravity/p1/s0"]["error_max"] == pytest.approx(max(alone.metrics()["error_max"]), rel=1e-9)


def test_sweeps_take_gains_reference_and_control_period():
    from smcpin import sweep

    spec = sweep.SweepSpec(
        robot="lee1991",
        controllers=("ctm", "smc-thm1"),
        payloads=(0.5,),
        duration=0.4,
        control_dt=2e-3,
        gains={"ctm": {"Kp": 100.0, "Kv": 20.0}},
        reference="sinusoid amplitude=0.2 frequency=1",
    )
    rows = {r["controller"]: r for r in sweep.run(spec, threads=2).rows}
    reference = smcpin.parse_reference(
        "sinusoid amplitude=0.2 frequency=1", defaults={"start": [0.0, 0.0], "offset": [0.0, 0.0]}
    )
    for name, gains in (("ctm", {"Kp": 100.0, "Kv": 20.0}), ("smc-thm1", {})):
        alone = smcpin.simulate(
            "lee1991",
            make_controller(name, **gains),
            reference,
            uncertainty=smcpin.Uncertainty(payloads=(smcpin.Payload(0.5),)),
            duration=0.4,
            control_dt=2e-3,
            bounds=smcpin.Bounds(payload=0.5),  # what the sweep declares: its largest payload, its error bounds
        )
        assert rows[name]["steps"] == 201
        assert rows[name]["error_max"] == pytest.approx(max(alone.metrics()["error_max"]), rel=1e-12)
    assert rows["smc-thm1"]["s_max"] > 0 and rows["smc-thm1"]["N"] > 0  # the law's own metrics
    with pytest.raises(smcpin.InputError, match="no parameter Kx"):
        sweep.SweepSpec(robot="lee1991", controllers=("ctm",), gains={"ctm": {"Kx": 1.0}})
    with pytest.raises(smcpin.InputError, match="not a controller of the sweep"):
        sweep.SweepSpec(robot="lee1991", controllers=("ctm",), gains={"fosmc": {"rho": 1.0}})


@pytest.mark.slow
def test_a_controllers_folder_in_the_working_directory_changes_nothing(tmp_path):
    import subprocess

    (tmp_path / "controllers").mkdir()
    (tmp_path / "controllers" / "__init__.py").write_text("raise ImportError('a project of its own')\n")
    code = "import smcpin; r = smcpin.simulate('lee1991', 'ctm', duration=0.01); print(r.status)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "completed", proc.stderr


@pytest.mark.slow
def test_a_rollout_whose_divergence_breaks_a_solve_leaves_the_others_intact():
    """A task-space law's pseudo-inverse fails on a diverged column's NaN: the other rollouts
    are stepped again without it and give what they give alone."""
    robot = smcpin.load_robot("chain-3")
    heavy = smcpin.Uncertainty(payloads=(smcpin.Payload(1000.0),))

    def law():
        return make_controller("inverse-dynamics", output="frame:tip")

    many = smcpin.simulate_many(robot, law(), uncertainties=[None, heavy, None], duration=1.0)
    assert [r.status for r in many] == ["completed", "diverged", "completed"]
    with pytest.raises(smcpin.SimulationDiverged) as err:
        smcpin.simulate(robot, law(), uncertainty=heavy, duration=1.0)
    assert many[1].divergence["time"] == err.value.time
    _equal(many[0], smcpin.simulate(robot, law(), duration=1.0), rtol=1e-9)


class _Broken:
    """Laws that break the interface in the ways a user's law can."""

    @staticmethod
    def make(kind, size=None):
        from smcpin.controllers import ComputedTorque

        class Law(ComputedTorque):
            name = f"broken-{kind}"

            def setup(self, nominal, q0, v0, reference):
                if kind == "setup":
                    raise ValueError("needs a 3-joint arm")
                super().setup(nominal, q0, v0, reference)
                self.add_signal("x", 1, "1")
                if kind in ("error", "s_tail"):  # names the run's own figures and metrics take
                    self.add_signal(kind, 1, "1")
                if kind == "size":  # a size that is no number of channels, or too many
                    self.add_signal("wide", size, "1")

            def evaluation_signals(self, result, rollout=0):
                if kind == "evaluation":  # a signal made after the run, named as the run's own
                    return {"error": (np.zeros_like(result.error), "rad")}
                return super().evaluation_signals(result, rollout)

            def compute(self, t, q, v, r, rd, rdd):
                u = super().compute(t, q, v, r, rd, rdd)
                self.signals["x"][:] = t
                if kind == "vector":
                    return u[:, 0]
                if kind == "inf" and t >= 0.05:
                    u = u.copy()
                    u[0] = np.inf
                if kind == "dict":
                    self.signals = {"x": np.zeros((1, self.size))}
                if kind == "narrow" and t > 0:  # one column after the first sample, for every rollout
                    return u[:, :1]
                if kind == "scalar" and t > 0:
                    return float(u[0, 0])
                if kind == "filters-v":  # a slip: "filtering" the measured velocity in place
                    v *= 0.5
                if kind == "aliases-r":  # a slip: e = r; e -= q
                    e = r
                    e -= q
                return u

        return Law()


def test_laws_that_break_the_interface_are_named_in_one_line():
    robot = smcpin.load_robot("lee1991")
    with pytest.raises(smcpin.InputError, match="its setup failed: ValueError: needs a 3-joint arm"):
        smcpin.simulate(robot, _Broken.make("setup"), duration=0.05)
    with pytest.raises(smcpin.SimulationError, match=r"command of shape \(2,\); expected \(2, 2\)"):
        smcpin.simulate_many(robot, _Broken.make("vector"), uncertainties=[None, None], duration=0.05)
    with pytest.raises(smcpin.SimulationError, match="replaced its signals dictionary"):
        smcpin.simulate(robot, _Broken.make("dict"), duration=0.05)
    for name in ("error", "s_tail"):  # error_max, or s's s_tail_max, would be overwritten
        with pytest.raises(
            smcpin.InputError, match=f"signal name '{name}' is taken by the (run's own|tail metric of signal 's')"
        ):
            smcpin.simulate(robot, _Broken.make(name), duration=0.05)
    with pytest.raises(
        smcpin.SimulationError, match=r"after the run: .*evaluation signal 'error' is taken by the run's own"
    ):
        smcpin.simulate(robot, _Broken.make("evaluation"), duration=0.05)
    for size in (0, -1, 2.5, True, "3"):
        with pytest.raises(smcpin.InputError, match=r"signal 'wide': its size must be a positive whole number"):
            smcpin.simulate(robot, _Broken.make("size", size), duration=0.05)
    with pytest.raises(smcpin.InputError, match=r"signal 'wide' of 1e\+12 channels x 1 rollout\(s\) alone is above"):
        smcpin.simulate(robot, _Broken.make("size", 10**12), duration=0.05)  # refused before allocating 8 TB
    assert smcpin.simulate(robot, _Broken.make("size", np.int64(3)), duration=0.01).signals["wide"].shape == (11, 3)
    with pytest.raises(smcpin.SimulationDiverged, match="command of joint1 = inf is not finite") as err:
        smcpin.simulate(robot, _Broken.make("inf"), duration=0.2)
    assert err.value.time == pytest.approx(0.05) and len(err.value.result.time) == 50


def test_a_law_cannot_change_its_command_shape_or_write_into_the_plant_or_reference():
    """The command's shape is checked at every sample (a column short after the first
    would have Pinocchio read past it, a scalar be applied to every joint). A law that
    writes into the state it is given changes its own copy, never the arm's; the tabulated
    reference is read-only: a slip that writes into it stops the run at once, naming the
    law's line, instead of rewriting the recorded reference."""
    robot = smcpin.load_robot("lee1991")
    with pytest.raises(smcpin.SimulationError, match=r"command of shape \(2, 1\); expected \(2, 3\)") as err:
        smcpin.simulate_many(robot, _Broken.make("narrow"), uncertainties=[None] * 3, duration=0.05)
    assert "t = 0.001 s" in str(err.value)
    with pytest.raises(smcpin.SimulationError, match=r"command of a float; expected \(2, 1\)"):
        smcpin.simulate(robot, _Broken.make("scalar"), duration=0.05)
    with pytest.raises(smcpin.SimulationError, match=r"t = 0 s: .*read-only.*test_columns.py:\d+ in compute"):
        smcpin.simulate(robot, _Broken.make("aliases-r"), duration=0.05)
    for options in ({}, {"settle": 0.01}, {"plant": smcpin.PlantOptions(noise_v=1e-3, seed=1)}):
        filtering = smcpin.simulate(robot, _Broken.make("filters-v"), duration=0.05, **options)
        plain = smcpin.simulate(robot, make_controller("ctm"), duration=0.05, **options)
        np.testing.assert_array_equal(filtering.q, plain.q)  # halving its v moved no arm
        np.testing.assert_array_equal(filtering.v, plain.v)


def test_a_laws_own_metrics_and_evaluation_signals_are_checked():
    """A law's derived metrics cannot replace the run's own (a law reporting error_max = 0
    would pass any matrix cell), are numbers or one per channel (a scalar is one), and a
    failing one is one line naming its line; evaluation signals have one row per sample,
    and a failing one stops the run keeping its results."""
    from smcpin.controllers import ComputedTorque

    robot = smcpin.load_robot("lee1991")

    def law(metrics=None, evaluation=None):
        class Law(ComputedTorque):
            name = "probe"

            @classmethod
            def derived_metrics(cls, signals):
                return metrics(signals) if metrics else {}

            def evaluation_signals(self, result, rollout=0):
                return evaluation(result) if evaluation else {}

        return Law()

    run = smcpin.simulate(robot, law(lambda s: {"peak": 2.5, "per_joint": np.array([1.0, 2.0])}), duration=0.05)
    assert run.metrics()["peak"] == [2.5] and run.metrics()["per_joint"] == [1.0, 2.0]
    cases = [
        (lambda s: {"error_max": [0.0, 0.0]}, r"derived metric 'error_max' is taken by the run's own metric"),
        (lambda s: {"peak": "high"}, r"derived metric 'peak' is 'high'; expected a number or one number per channel"),
        (
            lambda s: {"peak": np.zeros((2, 2))},
            r"derived metric 'peak' is an array of shape \(2, 2\); expected a number",
        ),
        (lambda s: [1.0], r"derived_metrics returned a list; expected a dict"),
        (
            lambda s: s["missing"],
            r"its derived_metrics failed: KeyError: 'missing' \(test_columns.py:\d+ in <lambda>\)",
        ),
    ]
    for metrics, message in cases:
        with pytest.raises(smcpin.InputError, match=message):
            smcpin.simulate(robot, law(metrics), duration=0.05).metrics()

    def rows(k):
        return lambda result: {"true_d": (np.zeros((k, 2)), "N m")}

    assert smcpin.simulate(robot, law(evaluation=rows(51)), duration=0.05).signals["true_d"].shape == (51, 2)
    with pytest.raises(
        smcpin.SimulationError, match=r"'true_d' is values of shape \(3, 2\); expected \(values \(51, k\)"
    ):
        smcpin.simulate(robot, law(evaluation=rows(3)), duration=0.05)
    with pytest.raises(smcpin.SimulationError, match=r"evaluation_signals failed: ZeroDivisionError") as err:
        smcpin.simulate(robot, law(evaluation=lambda result: {"x": (1 / 0, "1")}), duration=0.05)
    assert len(err.value.result.time) == 51 and err.value.result.status == "completed"


def test_a_signal_never_written_or_not_finite_is_said_not_logged_as_zeros():
    """A law that rebinds its attribute (self._e = e) instead of writing into the buffer
    add_signal returned leaves the buffer unwritten: it is logged as NaN, not zeros, and one
    SignalWarning says so; a NaN it computes later is said with its time."""
    from custom_law import PDGravity

    from smcpin.controllers import ComputedTorque
    from smcpin.errors import SignalWarning

    class Rebinds(ComputedTorque):
        def setup(self, nominal, q0, v0, reference):
            super().setup(nominal, q0, v0, reference)
            self._e = self.add_signal("e", nominal.nv, "rad")

        def compute(self, t, q, v, r, rd, rdd):
            self._e = r - q  # not self._e[:] = r - q: the logged buffer is left behind
            return super().compute(t, q, v, r, rd, rdd)

    class TurnsNaN(PDGravity):
        def compute(self, t, q, v, r, rd, rdd):
            u = super().compute(t, q, v, r, rd, rdd)
            if t >= 0.02:
                self._e[1] = np.nan
            return u

    with pytest.warns(SignalWarning, match=r"its signal 'e' was never written: write into the buffer") as caught:
        run = smcpin.simulate("lee1991", Rebinds(), duration=0.05)
    assert np.isnan(run.signals["e"]).all() and caught[0].filename == __file__  # the user's line
    with pytest.warns(SignalWarning, match=r"its signal 'e' is nan from t = 0.02 s \(channel 1\)"):
        smcpin.simulate("lee1991", TurnsNaN(), duration=0.05)


def test_a_gain_column_that_is_not_finite_is_refused_naming_the_gain():
    """smcpin.columns.column, which a user's law makes its gains with (the example does),
    refuses NaN and infinity before the run, as the built-in laws' own checks do."""
    from custom_law import PDGravity

    for value in (np.nan, np.inf, [100.0, -np.inf]):
        with pytest.raises(smcpin.GainError, match=r"gain Kp must be finite, got"):
            smcpin.simulate("lee1991", PDGravity(Kp=value), duration=0.01)


def test_a_failing_law_fails_its_sweep_rows_not_the_sweep(monkeypatch):
    from smcpin import controllers, sweep

    law = type(_Broken.make("setup"))
    monkeypatch.setitem(controllers.REGISTRY, "broken-setup", law)
    spec = sweep.SweepSpec(robot="lee1991", controllers=("ctm", "broken-setup"), duration=0.05)
    rows = sweep.run(spec).rows
    assert [r["status"] for r in rows] == ["completed", "failed"]
    assert "needs a 3-joint arm" in rows[1]["message"]
    with pytest.raises(smcpin.UnknownNameError, match="sinusoidd"):
        sweep.run(sweep.SweepSpec(robot="lee1991", controllers=("ctm",), duration=0.05, reference="sinusoidd a=1"))
    with pytest.raises(smcpin.InputError, match="has 3 channels; controller 'ctm' tracks 2"):
        sweep.run(
            sweep.SweepSpec(robot="lee1991", controllers=("ctm",), duration=0.05, reference="constant value=0,0,0")
        )


def test_a_delay_longer_than_the_settling_holds_the_first_command():
    robot = smcpin.load_robot("lee1991")
    result = smcpin.simulate(robot, "smc-thm1", duration=0.05, settle=0.002, delay=0.005)
    # in flight at t = 0: three stand-ins for the commands before the settling, then its two
    np.testing.assert_array_equal(result.torque[0], result.torque[2])
    assert not np.array_equal(result.torque[3], result.torque[4])
    assert result.status == "completed"


def test_disturbances_and_loads_on_columns():
    robot = smcpin.load_robot("lee1991")

    def push(t, q, v):
        assert q.ndim == 2  # it declared that it takes the columns
        return np.full((2, q.shape[1]), 0.5)

    push.columns = True
    ramp = smcpin.RampLoad([0.3, 0.1], 0.0, 0.1)
    both = smcpin.simulate_many(robot, "ctm", uncertainties=[None, None], disturbance=push, load=ramp, duration=0.2)
    alone = smcpin.simulate(robot, "ctm", disturbance=lambda t, q, v: np.full(2, 0.5), load=ramp, duration=0.2)
    for r in both:
        _equal(r, alone, rtol=1e-9)
        np.testing.assert_allclose(r.signals["load"][-1], [0.3, 0.1])


def test_voltage_laws_take_the_mean_inertia_on_continuous_joints():
    robot = smcpin.load_robot("kinova")
    result = smcpin.simulate(robot, make_controller("vsc-linear", J="mean"), duration=0.05)
    assert result.status == "completed" and result.settings["actuator"]["kind"] == "dc-motor"


def test_a_subclass_keeps_its_own_metrics():
    from smcpin.controllers import LeeSMCTheorem1

    class Tagged(LeeSMCTheorem1):  # inherits the name "smc-thm1"
        metric_units: typing.ClassVar[dict[str, str]] = {"tag": "J", "error_max": "furlong", "s_max": "J"}

        @classmethod
        def derived_metrics(cls, signals):
            return {"tag": [1.0]}

    result = smcpin.simulate("lee1991", Tagged(), duration=0.05)
    assert result.metrics()["tag"] == [1.0] and "N" not in result.metrics()
    assert result.metric_unit("tag") == "J"  # its own metric's declared unit
    assert result.metric_unit("error_max") == "rad" and result.metric_unit("s_max") == "rad/s"  # not a law's to relabel
    from smcpin.controllers import register

    class Unlabelled(LeeSMCTheorem1):
        name = "unlabelled-units"
        metric_units: typing.ClassVar[dict[str, typing.Any]] = {"tag": 3}

    with pytest.raises(smcpin.InputError, match="metric_units must map each of its own metrics to a unit"):
        register(Unlabelled)
    lee = smcpin.simulate("lee1991", LeeSMCTheorem1(), duration=0.05)
    assert lee.metric_unit("N") == lee.metric_unit("N_inf") == "rad/s^2"  # the unit of the signal n


def test_the_command_line_passes_named_gains_through():
    from smcpin.cli import _key_values

    assert _key_values(["output=frame:tip:xz", "Kp=400", "Kv=1,2", "J=mean"], "gain") == {
        "output": "frame:tip:xz",
        "Kp": 400.0,
        "Kv": [1.0, 2.0],
        "J": "mean",
    }


def test_one_joint_arms_step_many_rollouts_as_each_alone():
    """On a one-joint arm Pinocchio's pooled calls mishandle (1, B) arrays (only the first
    column computed, or a corrupted heap with B = 3): every rollout of a batch must be the
    run it is alone, for equal models and for models that differ."""
    import smcpin

    alone = smcpin.simulate("chain-1", "ctm", duration=0.3)
    for uncertainties in ([None] * 3, [None, smcpin.Uncertainty(payloads=(smcpin.Payload(0.5),)), None, None]):
        runs = smcpin.simulate_many("chain-1", "ctm", uncertainties=uncertainties, duration=0.3)
        for run, u in zip(runs, uncertainties, strict=True):
            own = alone if u is None else smcpin.simulate("chain-1", "ctm", duration=0.3, uncertainty=u)
            np.testing.assert_allclose(run.q, own.q, atol=1e-12)


def test_symmetric_takes_the_upper_triangle_whatever_the_lower_holds():
    """``crba`` fills the upper triangle; the symmetric matrix is built from it alone."""
    from smcpin.columns import symmetric

    rng = np.random.default_rng(7)
    for n in range(1, 10):
        M = rng.normal(size=(n, n))  # the lower triangle is garbage here
        expected = np.triu(M) + np.triu(M, 1).T
        out = symmetric(M)
        np.testing.assert_array_equal(out, expected)
        assert out is not M and not np.shares_memory(out, M)
