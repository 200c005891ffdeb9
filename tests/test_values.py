"""Records compare and hash by value; results compare by what was simulated."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import smcpin
import smcpin.controllers as controllers
from smcpin.outputs import FrameOutput, JointOutput
from smcpin.references import Cycloidal, Quintic, Sinusoid, Tabulated

# (the record from lists, the same record from arrays, a record that differs in one number)
RECORDS = {
    "payload": (
        lambda: smcpin.Payload(mass=1.0, offset=[0, 0, 0.1], inertia=[[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.02]]),
        lambda: smcpin.Payload(mass=1.0, offset=np.array([0, 0, 0.1]), inertia=np.diag([0.01, 0.01, 0.02])),
        lambda: smcpin.Payload(mass=1.0, offset=[0, 0, 0.2]),
    ),
    "model error": (
        lambda: smcpin.ModelError(mass=[0.1, 0.2], length=0.05),
        lambda: smcpin.ModelError(mass=np.array([0.1, 0.2]), length=np.float64(0.05)),
        lambda: smcpin.ModelError(mass=[0.1, 0.3], length=0.05),
    ),
    "uncertainty": (
        lambda: smcpin.Uncertainty(
            payloads=(smcpin.Payload(mass=2.0),), model_error=smcpin.ModelError(mass=[0.1, 0.2])
        ),
        lambda: smcpin.Uncertainty(
            payloads=(smcpin.Payload(mass=np.float64(2.0)),), model_error=smcpin.ModelError(mass=np.array([0.1, 0.2]))
        ),
        lambda: smcpin.Uncertainty(
            payloads=(smcpin.Payload(mass=2.5),), model_error=smcpin.ModelError(mass=[0.1, 0.2])
        ),
    ),
    "step load": (
        lambda: smcpin.StepLoad(value=[1.0, 2.0], start=0.1),
        lambda: smcpin.StepLoad(value=np.array([1.0, 2.0]), start=0.1),
        lambda: smcpin.StepLoad(value=[1.0, 2.0], start=0.2),
    ),
    "ramp load": (
        lambda: smcpin.RampLoad(value=[1.0, 2.0], rise=0.5),
        lambda: smcpin.RampLoad(value=np.array([1.0, 2.0]), rise=0.5),
        lambda: smcpin.RampLoad(value=[1.0, -2.0], rise=0.5),
    ),
    "plant options": (
        lambda: smcpin.PlantOptions(damping=[0.1, 0.2], coulomb=0.5),
        lambda: smcpin.PlantOptions(damping=np.array([0.1, 0.2]), coulomb=np.float64(0.5)),
        lambda: smcpin.PlantOptions(damping=[0.1, 0.2], coulomb=0.5, seed=1),
    ),
    "cycloid": (
        lambda: Cycloidal(start=[0, 1], end=[1, 2], duration=2.0),
        lambda: Cycloidal(start=np.array([0.0, 1.0]), end=np.array([1.0, 2.0]), duration=2.0),
        lambda: Cycloidal(start=[0, 1], end=[1, 2], duration=3.0),
    ),
    "tabulated": (
        lambda: Tabulated(times=[0, 1, 2], values=[[0, 1], [1, 2], [0, 1]]),
        lambda: Tabulated(times=np.arange(3.0), values=np.array([[0, 1], [1, 2], [0, 1]])),
        lambda: Tabulated(times=[0, 1, 2], values=[[0, 1], [1, 2], [0, 1]], degree=3),
    ),
    "frame output": (
        lambda: FrameOutput("ee", [0, 1]),
        lambda: FrameOutput("ee", np.array([0, 1])),
        lambda: FrameOutput("ee", [0, 2]),
    ),
    "lee gains": (
        lambda: controllers.find("smc-thm2").Params(Kp=[100.0, 50.0], inertia="mean"),
        lambda: controllers.find("smc-thm2").Params(Kp=np.array([100.0, 50.0]), inertia="mean"),
        lambda: controllers.find("smc-thm2").Params(Kp=[100.0, 51.0], inertia="mean"),
    ),
    "ferrara gains": (
        lambda: controllers.find("sosmc").Params(Kp=[100.0, 50.0], output=FrameOutput("ee", [0, 1])),
        lambda: controllers.find("sosmc").Params(Kp=np.array([100.0, 50.0]), output=FrameOutput("ee", (0, 1))),
        lambda: controllers.find("sosmc").Params(Kp=[100.0, 50.0], output=FrameOutput("ee", [0, 2])),
    ),
}


@pytest.mark.parametrize("kind", RECORDS)
def test_records_compare_and_hash_by_value(kind):
    """A record holding arrays compares and hashes like a value (a dataclass's own ``==``
    raises on arrays): lists and arrays of the same numbers are the same record, one
    number changed is another, and records serve as set members and dictionary keys."""
    make, same, other = RECORDS[kind]
    a, b, c = make(), same(), other()
    assert a == b and not a != b
    assert hash(a) == hash(b)
    assert a != c and not a == c
    assert len({a, b, c}) == 2
    assert {a: "first"}[b] == "first"
    assert a != a.to_dict() and a != None  # noqa: E711 - another type is never equal


def test_every_registered_laws_gains_compare_and_hash():
    """The default gains of every registered law equal a second copy and hash alike."""
    for name in controllers.available():
        cls = controllers.find(name)
        first, second = cls.Params(), cls.Params()
        assert first == second and hash(first) == hash(second), name


def test_references_of_different_kinds_are_different():
    """Two references that happen to share parameter values but not their kind differ."""
    q = Quintic(start=[0.0], end=[1.0], duration=1.0)
    s = Sinusoid(amplitude=[1.0], frequency=1.0)
    assert q != s and JointOutput() == JointOutput()


@pytest.fixture(scope="module")
def run():
    return smcpin.simulate("lee1991", "smc-thm2", duration=0.05)


def test_a_result_equals_a_rerun_and_its_saved_copy(run, tmp_path):
    """A deterministic run equals its repetition (the wall time is not compared) and the
    copy read back from its file; a longer run, or one sample changed, is another result.
    Results are mutable, so they are not hashable."""
    again = smcpin.simulate("lee1991", "smc-thm2", duration=0.05)
    assert again == run
    slower = dataclasses.replace(run, timing={**run.timing, "loop_s": run.timing["loop_s"] + 1.0})
    assert slower == run
    elsewhere = dataclasses.replace(run, settings={**run.settings, "versions": {"python": "3.99.0"}})
    assert elsewhere == run  # the same run made by other versions of the software
    path = run.save(tmp_path / "run.npz")
    assert smcpin.load_result(path) == run
    assert smcpin.simulate("lee1991", "smc-thm2", duration=0.06) != run
    changed = dataclasses.replace(run, q=run.q.copy())
    changed.q[-1, 0] += 1e-12
    assert changed != run
    renamed = dataclasses.replace(run, signals={**run.signals, "extra": run.q})
    assert renamed != run
    with pytest.raises(TypeError):
        hash(run)


def test_records_hold_their_value():
    """A record's arrays are read-only copies (the caller's own arrays stay writable), so a
    record in a set or a dict cannot change behind it; NaN in a record equals itself, as in
    a result."""
    times = np.array([0.0, 1.0, 2.0])
    tabulated = Tabulated(times=times, values=[0.0, 1.0, 0.0])
    times[0] = -1.0
    assert tabulated.times[0] == 0.0
    cycloid = Cycloidal(start=[0.0, 1.0], end=[1.0, 2.0])
    kept = {cycloid}
    with pytest.raises(ValueError, match="read-only"):
        cycloid.start[0] = 5.0
    assert cycloid in kept
    tip = FrameOutput("ee", axes=[0, 2])
    with pytest.raises(AttributeError, match="a fixed value"):
        tip.axes = (1,)  # type: ignore[misc]
    assert tip in {FrameOutput("ee", (0, 2))} and tip.names(None) == ["ee.x", "ee.z"]  # type: ignore[arg-type]
    from smcpin._value import frozen  # the records' value: NaN is one value, as in a result

    assert frozen([np.nan, 1.0]) == frozen(np.array([np.nan, 1.0])) != frozen([0.0, 1.0])
    assert hash(frozen([np.nan, 1.0])) == hash(frozen(np.array([np.nan, 1.0])))


def test_results_holding_nan_equal_their_copies(run):
    """NaN equals NaN in a result (a diverged run keeps NaN where it stopped), so a copy
    of such a result is equal to it."""
    signals = {k: v.copy() for k, v in run.signals.items()}
    name = next(iter(signals))
    signals[name][-1] = np.nan
    with_nan = dataclasses.replace(run, signals=signals)
    copy = dataclasses.replace(with_nan, signals={k: v.copy() for k, v in signals.items()})
    assert copy == with_nan and with_nan != run


def test_a_users_gains_declared_as_documented_compare_by_value(monkeypatch):
    """The out-of-tree example declares its gains as writing-a-law.md does, a plain
    ``@dataclass(frozen=True)``: they compare and hash by value like the built-in laws' gains
    (a dataclass's generated ``==`` would raise on the arrays)."""
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "examples"))
    from custom_law import PDGravity

    a, b = PDGravity.Params(Kp=np.array([500.0, 400.0])), PDGravity.Params(Kp=[500.0, 400.0])
    assert a == b and hash(a) == hash(b) and a != PDGravity.Params(Kp=[500.0, 401.0])
    assert {a, b} == {a} and a.Kp.flags.writeable is False


def test_gains_validated_by_a_mixin_are_frozen_too():
    """A ``__post_init__`` inherited from a mixin of the user's (not a record) still runs,
    and the arrays are frozen after it, as with one the class defines."""

    class Positive:
        def __post_init__(self) -> None:
            if np.any(np.asarray(self.k) <= 0):  # type: ignore[attr-defined]
                raise ValueError("k must be positive")

    @dataclasses.dataclass(frozen=True)
    class Gains(Positive, controllers.ControllerParams):
        k: np.ndarray = dataclasses.field(default_factory=lambda: np.ones(2))

    with pytest.raises(ValueError, match="k must be positive"):
        Gains(k=np.array([1.0, -1.0]))
    given = np.array([2.0, 3.0])
    gains = Gains(k=given)
    assert gains.k.flags.writeable is False and given.flags.writeable  # a frozen copy
    with pytest.raises(ValueError, match="read-only"):
        gains.k[0] = 5.0


def test_a_record_that_defines_its_own_equality_keeps_it():
    """Only the inherited methods are pinned to a subclass: one that defines ``__eq__``
    keeps it, and so do its subclasses."""

    @dataclasses.dataclass(frozen=True)
    class Tolerant(controllers.ControllerParams):
        k: float = 1.0

        def __eq__(self, other: object) -> bool:
            return isinstance(other, Tolerant) and abs(self.k - other.k) < 0.5

    @dataclasses.dataclass(frozen=True)
    class Child(Tolerant):
        pass

    assert Tolerant(1.0) == Tolerant(1.2) and Child(1.0) == Child(1.3) and Child(1.0) != Child(2.0)
