"""The controller interface: gains in, ``reset``, then one ``compute`` per sample.

A controller sees only what it is entitled to: the :class:`~smcpin.nominal.NominalModel`
(a model with the designer's errors and without the payload), the measured ``q`` and
``v``, the reference, the time and its own past commands. It never imports the plant.

A law is written once, on rollout columns (:mod:`smcpin.columns`): ``compute`` gets ``q``
``(nq, B)`` and ``v`` ``(nv, B)`` for the ``B`` rollouts a run steps together, the
reference sample as ``(m, 1)`` columns, and returns the command ``(nv, B)``. A single run is
``B = 1``; the same ``compute`` serves a batch, a sweep and the command line. Column ``b``
must depend on column ``b`` of the inputs alone (the rollouts do not interact).
"""

from __future__ import annotations

import dataclasses
import json
import numbers
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smcpin._io import json_default
from smcpin._value import ByValue
from smcpin.errors import GainError, InputError, ShapeError, SmcpinError
from smcpin.limits import limit
from smcpin.metrics import reserved_signal
from smcpin.nominal import NominalModel
from smcpin.outputs import JointOutput, Output
from smcpin.references import ReferenceSamples

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True, eq=False)
class ControllerParams(ByValue):
    """Base of every controller's parameter dataclass (frozen, validated in ``__post_init__``)."""

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain JSON values (arrays as lists, an object with a ``to_dict()``
        method, such as an output map, as what it returns): the ``params`` a run's settings
        record for its controller."""
        return {f.name: recorded(getattr(self, f.name)) for f in dataclasses.fields(self)}


def recorded(value: Any) -> Any:
    """A gain's value as a run's settings record it: what its ``to_dict()`` returns for an
    object that has one, else its numbers (or text) as plain lists."""
    to_dict = getattr(value, "to_dict", None)
    if callable(to_dict) and not isinstance(value, type):
        return to_dict()
    return np.asarray(value).tolist()


#: names a law's Params may not use: the arguments :func:`smcpin.controllers.make_controller`
#: and :class:`Controller` take for themselves (a gain set, a Params object)
RESERVED_GAINS = ("gains", "params", "self")

#: the words a gain whose default is true or false may be given as (any case)
_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def text_gains(params: type[ControllerParams]) -> set[str]:
    """The gains of ``params`` declared as text (``mode: str = "a"``) or true/false: the
    command line passes their values as the text given (``mode=1`` stays ``"1"``,
    ``gravity=false`` is read as false by the law), where it reads the other gains' values
    as numbers where they are numbers (a gain of another type whose default is a named
    choice, as Ferrara's ``M: Any = "nominal"``, takes ``M=5,3`` as numbers)."""
    return {
        f.name
        for f in dataclasses.fields(params)
        if isinstance(_default(f), bool) or (f.type in (str, "str") and isinstance(_default(f), str))
    }


def _default(field: dataclasses.Field[Any]) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return dataclasses.MISSING


def _typed_gains(law: str, params: type[ControllerParams], overrides: dict[str, Any]) -> dict[str, Any]:
    """The gains ``overrides`` read by their defaults' kinds: a gain whose default is true or
    false takes a bool or one of the words true/false, yes/no, on/off, 1/0 (the command
    line's text), as a bool; text is refused for a gain whose default is a number or numbers
    (the command line passes what does not parse as numbers as text, for named choices such
    as ``inertia=mean``), so a user's law gets the same one line as the built-in ones, not its
    own ``float()`` error."""
    out = dict(overrides)
    for field in dataclasses.fields(params):
        if field.name not in out:
            continue
        value = out[field.name]
        default = _default(field)
        if isinstance(default, bool):
            out[field.name] = _as_bool(law, field.name, value)
            continue
        if not isinstance(value, str) or default is dataclasses.MISSING:
            continue
        try:
            numeric = default is not None and not isinstance(default, str)
            numeric = numeric and np.asarray(default, dtype=float).size > 0
        except (TypeError, ValueError):
            numeric = False
        if numeric:
            raise GainError(f"controller {law!r}: gain {field.name} must be numeric (default {default}), got {value!r}")
    return out


def _as_bool(law: str, name: str, value: Any) -> bool:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
        return value.strip().lower() in _TRUE
    if isinstance(value, numbers.Real) and value in (0, 1):
        return bool(value)
    raise GainError(
        f"controller {law!r}: gain {name} is true or false: expected one of "
        f"{', '.join(f'{t}/{f}' for t, f in zip(_TRUE, _FALSE, strict=True))} (any case), got {value!r}"
    )


def _recordable(law: str, params: ControllerParams) -> None:
    """Refuse gains a run's settings cannot record (``--json``, ``--save``), before the run
    rather than after it: an object without a ``to_dict()`` method."""
    for field in dataclasses.fields(params):
        value = getattr(params, field.name)
        try:
            json.dumps(recorded(value), allow_nan=True, default=json_default)  # as a run's writers do
        except (TypeError, ValueError) as err:
            raise GainError(
                f"controller {law!r}: gain {field.name} holds a {type(value).__name__}, which a run's settings "
                f"cannot record ({err}): give its class a to_dict() method returning plain JSON values, "
                "or hold numbers, text or true/false"
            ) from None


class Controller(ABC):
    """Base of all control laws.

    Subclasses set ``name`` (the registry name), ``Params`` (a frozen dataclass of gains)
    and implement :meth:`setup` and :meth:`compute`, both on rollout columns. Internal
    signals to be logged (a sliding variable, a disturbance estimate) are declared in
    :meth:`setup` with :meth:`add_signal`, which returns a ``(size, B)`` buffer; ``compute``
    writes into it (``buf[:] = s``) or replaces ``self.signals[name]`` with an array of that
    shape, and the simulator copies the current value into preallocated logs after each
    sample (a value of another shape is an error, never a silent zero).

    Attributes:
        params: the validated parameters.
        nominal: the nominal model (after :meth:`reset`).
        dt: the control period [s] (after :meth:`reset`).
        size: the number of rollouts ``B`` (after :meth:`reset`).
        signals: name -> current value of each logged signal, ``(size, B)``.
        signal_units: name -> unit string, for tables and figures.
        current: with ``measures_current``: the measured motor current ``(nv, B)`` [A],
            written by the simulator before every :meth:`compute`.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    Params: ClassVar[type[ControllerParams]] = ControllerParams
    #: unit of the command (the simulator's ``command`` log)
    command_unit: ClassVar[str] = "N m"
    #: the control period [s] the law is designed for (the simulator's default)
    default_control_dt: ClassVar[float] = 1e-3
    #: ``"torque"`` (joint torques) or ``"voltage"`` (armature voltages of DC motors)
    command_kind: ClassVar[str] = "torque"
    #: a law that reads the motor currents: the simulator writes the measured current
    #: into :attr:`current` before every :meth:`compute`
    measures_current: ClassVar[bool] = False
    #: a law meant to track under model error and unknown payload (the papers' sliding
    #: mode laws), which ``smcpin matrix`` holds to its pass criteria; baselines are not
    robust: ClassVar[bool] = False
    #: named gain sets beside the defaults (``"designed"``: the law's design rule, or its
    #: fixed defaults where it has none): name -> parameters, e.g. ``"paper"``, the gains of
    #: the law's paper; chosen with ``gains=`` (``--gains`` on the command line)
    gain_sets: ClassVar[dict[str, dict[str, Any]]] = {}
    #: the unit of each metric :meth:`derived_metrics` returns: a unit (``"J"``), or
    #: ``"signal:NAME"``, the unit of the logged signal ``NAME`` (per channel, so N and m
    #: on prismatic joints, as :meth:`smcpin.result.Result.signal_channel_units`)
    metric_units: ClassVar[dict[str, str]] = {}

    def __init__(self, params: ControllerParams | None = None, gains: str | None = None, **overrides: Any) -> None:
        if params is not None and (overrides or gains):
            raise InputError("give either a Params object or keyword gains, not both")
        if gains is not None and gains != "designed":
            sets = type(self).gain_sets
            if gains not in sets:
                raise InputError(
                    f"controller {self.name!r} has no gain set {gains!r}; expected one of: "
                    f"{', '.join(['designed', *sets])}"
                )
            overrides = {**sets[gains], **overrides}
        if params is None:
            names = {f.name for f in dataclasses.fields(self.Params)}
            unknown = sorted(set(overrides) - names)
            if unknown:
                raise InputError(
                    f"controller {self.name!r} has no parameter {', '.join(unknown)}; "
                    f"expected: {', '.join(sorted(names))}"
                )
            overrides = _typed_gains(self.name, self.Params, overrides)
            try:
                params = self.Params(**overrides)
            except SmcpinError:
                raise
            except Exception as err:  # a user's Params validating with a plain exception
                raise InputError(f"controller {self.name!r}: bad parameters: {type(err).__name__}: {err}") from err
        elif not isinstance(params, self.Params):
            raise InputError(f"controller {self.name!r} takes {self.Params.__name__}, got {type(params).__name__}")
        _recordable(self.name, params)
        self.params = params
        self.signals: dict[str, FloatArray] = {}
        self.signal_units: dict[str, str] = {}
        self.nominal: NominalModel | None = None
        self.dt = 0.0
        self.size = 0
        self.current: FloatArray | None = None
        #: what the law's design rule chose for this run, and the figures of its condition
        #: (recorded in the run's settings); empty where nothing was designed
        self.design: dict[str, Any] = {}

    # -- lifecycle ------------------------------------------------------------------------
    def reset(
        self,
        nominal: NominalModel,
        dt: float,
        q0: FloatArray,
        v0: FloatArray,
        reference: ReferenceSamples,
    ) -> None:
        """Prepare for a run: take the nominal model, the control period, the initial
        measurement (columns ``(nq, B)`` and ``(nv, B)``, ``B = nominal.size``) and the
        tabulated reference, and clear the internal state."""
        q0 = np.asarray(q0, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        B = nominal.size
        if q0.shape != (nominal.nq, B):
            raise ShapeError("q0", f"({nominal.nq}, {B}) columns", q0.shape)
        if v0.shape != (nominal.nv, B):
            raise ShapeError("v0", f"({nominal.nv}, {B}) columns", v0.shape)
        if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(v0))):
            raise InputError("the initial measurement q0, v0 must be finite")
        if not dt > 0 or not np.isfinite(dt):
            raise InputError(f"the control period must be positive and finite, got {dt!r}")
        m = self.output.dim(nominal.model)
        if reference.position.ndim != 2 or reference.position.shape[1] != m:
            raise ShapeError("reference", f"(k, {m}) samples for controller {self.name!r}", reference.position.shape)
        self.nominal = nominal
        self.dt = float(dt)
        self.size = B
        self.signals = {}
        self.signal_units = {}
        self.design = {}
        self.current = np.zeros((nominal.nv, B)) if self.measures_current else None
        self.setup(nominal, q0, v0, reference)

    @abstractmethod
    def setup(self, nominal: NominalModel, q0: FloatArray, v0: FloatArray, reference: ReferenceSamples) -> None:
        """Validate the gains against the model's dimensions and build the internal state
        (``q0`` ``(nq, B)``, ``v0`` ``(nv, B)``: the first measurement of each rollout)."""

    @abstractmethod
    def compute(
        self, t: float, q: FloatArray, v: FloatArray, r: FloatArray, rd: FloatArray, rdd: FloatArray
    ) -> FloatArray:
        """The command ``(nv, B)`` for the measured ``q`` ``(nq, B)``, ``v`` ``(nv, B)`` at time
        ``t`` and the reference sample (position, velocity, acceleration, each ``(m, 1)``) in
        the controller's output space.

        This is the hot path: shapes were checked in :meth:`reset` and the simulator passes
        arrays of those shapes, so nothing is validated here. Return a new array (the
        simulator logs it by copy, but the plant may hold it for a delayed step)."""

    @classmethod
    def derived_metrics(cls, signals: dict[str, FloatArray]) -> dict[str, list[float]]:
        """Metrics a law defines beyond the standard ones, from one rollout's logged signals
        (name -> ``(N, size)``; e.g. Lee's N and N_inf). Called by
        :meth:`smcpin.result.Result.metrics`."""
        return {}

    @classmethod
    def check_design(cls, design: dict[str, Any], metrics: dict[str, list[float]]) -> bool | None:
        """Whether a run's measured figures (``metrics``) met the condition the law's design
        (``design``, a rollout's record) relied on; None where there is nothing to check."""
        return None

    @classmethod
    def run_premises(cls, design: dict[str, Any], result: Any) -> list[tuple[str, bool, str]]:
        """The premises of the design's certificate (its error bound) that a run can measure,
        checked by :func:`smcpin.certificate.evaluate` after the run: ``(what it says,
        whether it held, the figures)`` each, from one rollout's design record and result.
        A law whose design certifies a bound (:func:`smcpin.controllers.design.certify`)
        overrides it; the default says its run checks nothing, so its certificate is void."""
        return [(f"the law {cls.name!r} checks its design's premises on the run", False, "it defines no run_premises")]

    def evaluation_signals(self, result: Any, rollout: int = 0) -> dict[str, tuple[FloatArray, str]]:
        """Signals computed after a run from the plant's logs of one rollout's ``result``, for
        evaluation only (e.g. the true disturbance a law estimated, to compare with its
        estimate): name -> (values ``(N, k)``, unit). They never reach the law while it runs.
        Default: none."""
        return {}

    # -- helpers --------------------------------------------------------------------------
    def add_design(self, records: list[dict[str, Any]]) -> None:
        """Merge one record per rollout into :attr:`design` (one record when the rollouts
        share the nominal model, else ``{"rollouts": [...]}``)."""
        before = self.design.get("rollouts", [self.design] * len(records))
        merged = [{**old, **new} for old, new in zip(before, records, strict=True)]
        self.design = merged[0] if self.nominal is None or self.nominal.shared else {"rollouts": merged}

    @property
    def output(self) -> Output:
        """The output map the controller tracks (the joint coordinates unless overridden)."""
        return _JOINTS

    @property
    def command_dim(self) -> int:
        """The number of command channels, one per joint of the nominal model (0 before
        :meth:`reset`)."""
        return 0 if self.nominal is None else self.nominal.nv

    def add_signal(self, name: str, size: int, unit: str) -> FloatArray:
        """Declare a logged signal of ``size`` channels and return its ``(size, B)`` buffer
        (one column per rollout). It starts as NaN, so a buffer the law never writes into
        is logged as NaN, and said in one :class:`~smcpin.errors.SignalWarning`, not as zeros."""
        if not isinstance(name, str) or not name or ":" in name:
            raise InputError(f"a signal name must be a non-empty string without ':', got {name!r}")
        taken = reserved_signal(name)
        if taken:
            raise InputError(f"signal name {name!r} is taken by {taken}; choose another")
        if isinstance(size, bool) or not isinstance(size, numbers.Integral) or size < 1:
            raise InputError(f"signal {name!r}: its size must be a positive whole number of channels, got {size!r}")
        top = limit("log_gib")
        if int(size) * self.size * 8 > top * 2**30:  # its logs hold a row of this per sample
            raise InputError(
                f"signal {name!r} of {int(size):.4g} channels x {self.size} rollout(s) alone is above the limit of "
                f"{top} GiB of logs; set SMCPIN_MAX_LOG_GIB to raise it"
            )
        buf = np.full((int(size), self.size), np.nan)
        self.signals[name] = buf
        self.signal_units[name] = unit
        return buf

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"


_JOINTS = JointOutput()
