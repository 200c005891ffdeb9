"""Results of a simulation: arrays, settings, metrics, and one-file storage."""

from __future__ import annotations

import html
import io
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, overload

import numpy as np
from numpy.typing import NDArray

from smcpin._io import (
    atomic_write,
    json_default,
    parse_json,
    read_npz,
    shown_file,
    strict_json,
    write_text_atomic,
)
from smcpin._validate import is_number, periods
from smcpin.errors import InputError, failure
from smcpin.metrics import compute_metrics, reserved_signal

if TYPE_CHECKING:
    from smcpin.viewer import Player, Recording

FloatArray = NDArray[np.float64]

FORMAT_VERSION = 1
_ARRAYS = ("time", "q", "v", "reference", "reference_velocity", "reference_acceleration", "output", "command", "torque")


@dataclass(eq=False)
class Result:
    """One simulated run, sampled at the control period.

    Sample ``k`` is taken at ``time[k]``: the state measured then, the reference, and the
    command computed from them (applied, after any delay, over the next period).

    Attributes:
        time: (N,) [s].
        q: (N, nq) configurations; v: (N, nv) velocities of the true arm.
        reference, reference_velocity, reference_acceleration: (N, m) in output space.
        output: (N, m) the true output (joint coordinates for joint-space control).
        command: (N, nu) the controller's command; torque: (N, nv) the joint torque applied
            (delayed, saturated).
        signals: name -> (N, k) internal signals the controller logged.
        signal_units: name -> unit.
        settings: how the run was made (robot, controller, gains, uncertainty, plant...).
        timing: ``steps`` and ``loop_s``, the wall time of the simulation loop alone (not
            compared by ``==``, which compares what was simulated).
        status: ``"completed"``, ``"diverged"`` or ``"failed"``.
        divergence: for a diverged run, where: ``time`` [s], ``joint``, ``quantity``
            (``"q"``, ``"v"`` or ``"command"``), ``value`` and ``bound``; else None.
    """

    time: FloatArray
    q: FloatArray
    v: FloatArray
    reference: FloatArray
    reference_velocity: FloatArray
    reference_acceleration: FloatArray
    output: FloatArray
    command: FloatArray
    torque: FloatArray
    signals: dict[str, FloatArray] = field(default_factory=dict)
    signal_units: dict[str, str] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict, compare=False)
    status: str = "completed"
    divergence: dict[str, Any] | None = None
    #: the law's class, for its own metrics (not stored in files: a loaded result finds it by
    #: its import path, then its registered name)
    law: Any = field(default=None, repr=False, compare=False)

    def __eq__(self, other: object) -> bool:
        """The same samples, signals, settings, status and divergence (NaN equals NaN, so a
        diverged run equals its saved copy); the wall time, the versions of the software
        that ran it and the law's class are not compared."""
        if type(other) is not type(self):
            return NotImplemented

        def value(r: Result, name: str) -> Any:
            x = getattr(r, name)
            return {k: v for k, v in x.items() if k != "versions"} if name == "settings" else x

        return all(_same(value(self, f.name), value(other, f.name)) for f in fields(self) if f.compare)

    __hash__ = None  # type: ignore[assignment]  # a result is mutable

    @property
    def error(self) -> FloatArray:
        """Tracking error ``reference - output`` (N, m) (Lee's sign: reference minus actual),
        wrapped to (-pi, pi] on the angles of continuous joints."""
        e = self.reference - self.output
        wrap = np.asarray(self.settings.get("output", {}).get("continuous", []), dtype=bool)
        if wrap.any() and wrap.shape == (e.shape[1],):
            e[:, wrap] = np.remainder(e[:, wrap] + np.pi, 2 * np.pi) - np.pi
        return e

    @property
    def duration(self) -> float:
        """The time from the first sample to the last [s] (0 with fewer than two samples)."""
        return float(self.time[-1] - self.time[0]) if len(self.time) > 1 else 0.0

    @property
    def controller(self) -> str:
        """The name of the run's controller, from its settings ('' when they do not say)."""
        return str(self.settings.get("controller", {}).get("name", ""))

    @property
    def robot(self) -> str:
        """The name of the run's robot, from its settings ('' when they do not say)."""
        return str(self.settings.get("robot", {}).get("name", ""))

    def metrics(self) -> dict[str, list[float]]:
        """Per-channel metrics (see :mod:`smcpin.metrics`), plus those the controller
        defines from its signals (``Controller.derived_metrics``)."""
        out = compute_metrics(self.time, self.error, self.command, self.signals, self.torque)
        cls = self._law_class()
        if cls is not None:
            out.update(_derived_metrics(cls, self.signals, out))
        return out

    def certificate(self) -> dict[str, Any]:
        """Whether the run holds the error bound its law's design promised
        (:func:`smcpin.certificate.evaluate`): ``status`` ``"certified"`` (with
        ``error_bound`` [rad]), ``"void"`` (``why`` names the premise that broke) or
        ``"none"`` (the design gives no bound), and every premise checked."""
        from smcpin.certificate import evaluate

        return evaluate(self)

    def _law_class(self) -> Any:
        """The run's law (its class), where it can be found: the run's own, or the one its
        settings name; None otherwise."""
        from smcpin.controllers import law_class

        return self.law or law_class(self.controller, self.settings.get("controller", {}).get("class"))

    def check_samples(self, doing: str) -> None:
        """Refuse, in one line, to ``doing`` (e.g. "plot") a run without samples (one that
        diverged or failed before its first)."""
        if len(self.time) == 0:
            raise InputError(
                f"the run of {self.controller or 'a law'} on {self.robot or 'a robot'} has no samples to {doing}: "
                f"it {self.status} before its first sample"
            )

    def channel_units(self) -> list[str]:
        """The unit of each output channel (m for a prismatic joint's, rad for a revolute
        one's); a file of an earlier version, without them, gives its one output unit."""
        output = self.settings.get("output", {})
        units = output.get("units")
        if isinstance(units, list) and len(units) == self.error.shape[1]:
            return [str(u) for u in units]
        return [str(output.get("unit", ""))] * self.error.shape[1]

    def joint_units(self) -> list[str] | None:
        """The unit of each joint coordinate (rad, m for a prismatic joint) as the run
        recorded it; None for a file of an earlier version, which does not."""
        units = self.settings.get("robot", {}).get("units")
        return [str(u) for u in units] if isinstance(units, list) and len(units) == self.v.shape[1] else None

    def torque_units(self) -> list[str]:
        """The unit of each joint's torque: N m, N on a prismatic joint (N m throughout for
        a file of an earlier version)."""
        joints = self.joint_units()
        return ["N" if u == "m" else "N m" for u in joints] if joints else ["N m"] * self.v.shape[1]

    def signal_channel_units(self, name: str) -> list[str]:
        """The unit of each channel of signal ``name``: its declared unit, written for a
        revolute joint, in a prismatic joint's terms on the channels of such joints (a
        signal of one channel per joint: N m -> N, rad -> m, rad/s^2 -> m/s^2)."""
        values, unit = self.signals[name], self.signal_units.get(name, "")
        joints = self.joint_units()
        n = values.shape[1] if values.ndim == 2 else 1
        if joints is None or len(joints) != n or "m" not in joints:
            return [unit] * n
        return [linear_unit(unit) if u == "m" else unit for u in joints]

    def _torque_unit(self) -> str:
        """One unit for a table's row of torques: N m, N, or "N or N m" on a mix."""
        from smcpin.outputs import unit_of

        return unit_of(self.torque_units())

    def metric_unit(self, key: str) -> str:
        """The unit of metric ``key`` (see :meth:`metrics`): the output's unit for the error,
        the command's for the control, N m for the joint torque, a signal's own unit for its
        statistics, per second more for a total variation (``_tv``), the law's
        ``metric_units`` for a metric of its own; "" when unknown."""
        base, _, stat = key.rpartition("_")
        if base.endswith("_tail"):
            base, stat = base[:-5], "tail_max"
        declared = getattr(self._law_class(), "metric_units", None)
        own = base in ("error", "control", "torque") or base in self.signals  # the run's (no law's to relabel)
        if not own and isinstance(declared, dict) and isinstance(declared.get(key), str):
            unit = declared[key]
            if unit.startswith("signal:"):
                from smcpin.outputs import unit_of

                name = unit.removeprefix("signal:")
                return unit_of(self.signal_channel_units(name)) if name in self.signals else ""
            return unit
        if base == "error":  # (one for all channels: "rad or m" on mixed joints; see channel_units)
            unit = str(self.settings.get("output", {}).get("unit", ""))
        elif base == "control":
            unit = str(self.settings.get("controller", {}).get("command_unit", ""))
            unit = self._torque_unit() if unit == "N m" else unit
        elif base == "torque":
            unit = self._torque_unit()
        elif base in self.signals:
            from smcpin.outputs import unit_of

            unit = unit_of(self.signal_channel_units(base))
        else:
            unit = self.signal_units.get(base, "")
        if stat == "tv" and unit:
            return f"({unit})/s" if " or " in unit else f"{unit}/s"
        return unit

    # -- seeing it ------------------------------------------------------------------------
    def __repr__(self) -> str:
        """One line: robot, controller, duration, samples, status (the arrays are left out)."""
        where = ""
        if self.divergence:
            where = f" at {_number(self.divergence.get('time'))} s"
        return (
            f"Result(robot={_short(self.robot)}, controller={_short(self.controller)}, "
            f"duration={self.duration:g} s, samples={len(self.time)}, status={_short(self.status)}{where})"
        )

    def _repr_html_(self) -> str:
        """A notebook's summary: the run in one line, then its metrics, one row per metric
        and one column per channel (4 significant figures), with units."""
        e = html.escape
        head = (
            f"robot <b>{e(self.robot)}</b> &middot; controller <b>{e(self.controller)}</b> &middot; "
            f"{self.duration:g} s, {len(self.time)} samples &middot; {e(self.status)}"
        )
        lines = [f'<div class="smcpin-result"><p style="margin:0 0 4px 0">{head}</p>']
        if self.divergence:
            d = self.divergence
            lines.append(
                f'<p style="margin:0 0 4px 0;color:#b00020">diverged at t = {_number(d.get("time"))} s: '
                f"{e(str(d.get('quantity', '')))} of {e(str(d.get('joint', '')))} reached "
                f"{_number(d.get('value'))} (bound {_number(d.get('bound'))})</p>"
            )
        lines.append(self._metrics_table())
        lines.append("</div>")
        return "\n".join(lines)

    def _metrics_table(self) -> str:
        e = html.escape
        outputs = [str(x) for x in self.settings.get("output", {}).get("names") or []]
        joints = [str(x) for x in self.settings.get("robot", {}).get("joints") or []]
        metrics = self.metrics()
        width = max([len(outputs), *(len(v) for v in metrics.values())])

        def channels(n: int) -> list[str]:
            return outputs if n == len(outputs) else joints if n == len(joints) else [str(i + 1) for i in range(n)]

        def header(labels: list[str]) -> str:
            cells = "".join(f"<th>{e(x)}</th>" for x in labels) + "<th></th>" * (width - len(labels))
            return f'<tr><th style="text-align:left">metric</th><th style="text-align:left">unit</th>{cells}</tr>'

        shown = channels(len(outputs) or width)
        rows = [f"<thead>{header(shown)}</thead><tbody>"]
        for key, values in metrics.items():
            labels = channels(len(values))
            if len(values) > 1 and labels != shown:  # other channels (e.g. joints for a task-space output)
                shown = labels
                rows.append(header(shown))
            cells = [f"<td>{_number(v)}</td>" for v in values]
            if len(values) == 1 and width > 1:
                cells = [f'<td colspan="{width}">{_number(values[0])}</td>']
            else:
                cells += ["<td></td>"] * (width - len(values))
            rows.append(
                f'<tr><td style="text-align:left">{e(key)}</td>'
                f'<td style="text-align:left">{e(self.metric_unit(key))}</td>{"".join(cells)}</tr>'
            )
        rows.append("</tbody>")
        return '<table class="smcpin-metrics">' + "".join(rows) + "</table>"

    def play(
        self,
        *,
        speed: float = 1.0,
        start: float = 0.0,
        loop: bool = False,
        host: str = "127.0.0.1",
        block: bool | None = None,
    ) -> Player:
        """Play the run in the browser (meshcat, on this session's loopback server); returns
        the :class:`~smcpin.viewer.Player` so it can be replayed, sought or stopped.

        ``block``: wait until the playback ends (the default, except in a notebook), or play
        in the background and return at once (the default in a Jupyter kernel: the player,
        as the value of a cell, shows the live viewer there)."""
        from smcpin.viewer import play

        return play(self, speed=speed, start=start, loop=loop, host=host, block=block)

    @overload
    def to_html(self, path: None = None, *, fps: float = 30.0) -> str: ...

    @overload
    def to_html(self, path: str | os.PathLike[str], *, fps: float = 30.0) -> tuple[Path, int]: ...

    def to_html(self, path: str | os.PathLike[str] | None = None, *, fps: float = 30.0) -> str | tuple[Path, int]:
        """The self-contained HTML recording (see :func:`smcpin.viewer.recording_html`): with
        no ``path``, the page as text; else written there atomically, returning the path and
        its size in bytes."""
        from smcpin.viewer import record_html, recording_html

        if path is None:
            return recording_html(self, fps=fps)
        return record_html(self, path, fps=fps)

    def show(self, *, height: int = 480, fps: float = 30.0) -> Recording:
        """The recording for a notebook cell (see :func:`smcpin.viewer.show`): it plays inline,
        in a saved notebook and offline, and nothing keeps running."""
        from smcpin.viewer import show

        return show(self, fps=fps, height=height)

    def plot(self, out_dir: str | os.PathLike[str] | None = None, *, show: bool = False) -> list[Path]:
        """Tracking error, command and every logged signal (see :func:`smcpin.plotting.plot_result`)."""
        from smcpin.plotting import plot_result

        return plot_result(self, out_dir, show=show)

    # -- files ----------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write one ``.npz`` file (arrays + JSON settings), atomically; return its path."""
        target = Path(path)
        arrays: dict[str, Any] = {name: getattr(self, name) for name in _ARRAYS}
        for name, values in self.signals.items():
            arrays[f"signal:{name}"] = values
        meta = {
            "format": FORMAT_VERSION,
            "settings": self.settings,
            "timing": self.timing,
            "status": self.status,
            "divergence": self.divergence,
            "signal_units": self.signal_units,
        }
        text = json.dumps(meta, default=json_default)
        check_result_file(arrays, self.signals, json.loads(text), f"result for {target}")  # what load_result reads
        arrays["meta"] = np.array(text)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        with atomic_write(target, "wb") as fh:
            fh.write(buffer.getvalue())
        return target

    def to_json_run(self, run_id: str | None = None) -> dict[str, Any]:
        """The run as one entry of the ``--json`` ``runs`` list: a report, which names a URDF
        file of the user's by its file name, not the folders it lies in (a saved result,
        which ``smcpin play`` reloads the robot from, keeps the path)."""
        settings = self.settings
        spec = settings.get("robot", {}).get("spec")
        if isinstance(spec, dict) and spec.get("kind") == "urdf":
            named = {**spec, "path": shown_file(str(spec.get("path", "")))}
            named["package_dirs"] = [shown_file(str(d)) for d in spec.get("package_dirs", [])]
            settings = {**settings, "robot": {**settings["robot"], "spec": named}}
        return {
            "id": run_id or self.controller,
            "robot": self.robot,
            "controller": self.controller,
            "status": self.status,
            "divergence": self.divergence,
            "metrics": self.metrics(),
            "certificate": self.certificate(),
            "settings": settings,
            "timing": self.timing,
        }


def _short(name: str, limit: int = 40) -> str:
    """A name for a one-line summary: quoted, escaped, cut to ``limit`` characters."""
    return repr(name if len(name) <= limit else name[: limit - 3] + "...")


def linear_unit(unit: str) -> str:
    """``unit``, written for a revolute joint, for a prismatic one: N m -> N, rad -> m
    (rad/s -> m/s, N m s/rad -> N s/m)."""
    import re

    unit = re.sub(r"\bN m\b", "N", unit)
    return re.sub(r"\brad\b", "m", unit)


def _derived_metrics(cls: Any, signals: dict[str, FloatArray], taken: dict[str, Any]) -> dict[str, list[float]]:
    """A law's own metrics (``derived_metrics``), checked: each a number or one number per
    channel, under a name the run's own metrics (``taken``) do not use."""
    law = getattr(cls, "name", "") or cls.__name__
    try:
        derived = cls.derived_metrics(signals)
    except (Exception, SystemExit) as err:  # (a law may not end the program)
        raise InputError(f"controller {law!r}: its derived_metrics failed: {failure(err)}") from err
    if not isinstance(derived, dict):
        raise InputError(
            f"controller {law!r}: derived_metrics returned a {type(derived).__name__}; "
            "expected a dict of metric name -> one number per channel"
        )
    out: dict[str, list[float]] = {}
    for name, values in derived.items():
        if not isinstance(name, str) or not name:
            raise InputError(f"controller {law!r}: a derived metric's name must be a non-empty string, got {name!r}")
        if name in taken:
            raise InputError(
                f"controller {law!r}: derived metric {name!r} is taken by the run's own metric of that name; "
                "choose another"
            )
        try:
            array = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            array = np.zeros(0)
        if array.ndim > 1 or array.size == 0:
            got = f"an array of shape {array.shape}" if array.ndim > 1 else " ".join(f"{values!r:.60}".split())
            raise InputError(
                f"controller {law!r}: derived metric {name!r} is {got}; expected a number or one number per channel"
            )
        out[name] = [float(x) for x in np.atleast_1d(array)]
    return out


def _same(a: Any, b: Any) -> bool:
    """``a`` and ``b`` hold the same values: arrays element by element (NaN equal to NaN),
    dictionaries key by key, sequences item by item."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return False
        numeric = x.dtype.kind in "fc" and y.dtype.kind in "fc"
        return bool(np.array_equal(x, y, equal_nan=numeric))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True
    return bool(a == b)


def _number(x: Any) -> str:
    """A value with 4 significant figures ("nan" for what is not a number)."""
    if isinstance(x, bool) or not isinstance(x, int | float | np.floating | np.integer):
        return "nan"
    return f"{float(x):.4g}"


def load_result(path: str | os.PathLike[str]) -> Result:
    """Read a file written by :meth:`Result.save`, checked against what ``save`` writes
    (:func:`check_result_file`): a damaged or foreign file is one :class:`InputError`."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"result file not found: {p}")
    if not p.is_file():  # a folder, a device or a pipe (which may never end)
        raise InputError(f"{p} is not a regular file, expected a result file (.npz)")
    not_ours = f"{p} is not an smcpin result file (a .npz written by Result.save or --save)"
    stored = read_npz(p, not_ours, lambda headers: _check_headers(headers, str(p)))
    text = str(stored.pop("meta"))
    arrays = {name: stored[name] for name in _ARRAYS}
    signals = {key.split(":", 1)[1]: value for key, value in stored.items() if key.startswith("signal:")}
    meta = parse_json(text, f"{p}'s metadata")
    if not isinstance(meta, dict) or "settings" not in meta:
        raise InputError(not_ours)
    check_result_file(arrays, signals, meta, str(p))
    return Result(
        **arrays,
        signals=signals,
        signal_units=meta["signal_units"],
        settings=meta["settings"],
        timing=meta["timing"],
        status=meta["status"],
        divergence=meta["divergence"],
    )


# -- what a result file holds ---------------------------------------------------------------
_STATUSES = ("completed", "diverged", "failed")
#: the arrays' widths: the configuration, velocity, output and command sizes
_WIDTHS = {
    "q": "nq",
    "v": "nv",
    "torque": "nv",
    "reference": "m",
    "reference_velocity": "m",
    "reference_acceleration": "m",
    "output": "m",
    "command": "nu",
}


def _check_headers(headers: dict[str, tuple[tuple[int, ...], np.dtype[Any]]], where: str) -> None:
    from smcpin.limits import limit

    for name, (shape, dtype) in headers.items():
        if name == "meta":
            if dtype.kind != "U" or shape != ():
                raise InputError(f"{where}: its metadata is a {dtype} array of shape {shape}, expected one string")
        elif name not in _ARRAYS and not name.startswith("signal:"):
            raise InputError(f"{where} holds an array {name[:40]!r} that a result file does not have")
        elif dtype.kind != "f" or dtype.itemsize != 8:
            raise InputError(f"{where}: array {name[:40]!r} has dtype {dtype}, expected float64")
    missing = [name for name in ("meta", *_ARRAYS) if name not in headers]
    if missing:
        raise InputError(f"{where} is not a complete result file: it lacks {', '.join(missing)}")
    size = sum(int(np.prod(shape, dtype=float)) * dtype.itemsize for shape, dtype in headers.values())
    top = limit("log_gib")
    if size > top * 2**30:
        raise InputError(
            f"{where} holds {size / 2**30:.3g} GiB of arrays, above the limit of {top} GiB; "
            "set SMCPIN_MAX_LOG_GIB to raise it"
        )


def check_result_file(
    arrays: dict[str, Any], signals: dict[str, Any], meta: dict[str, Any], where: str = "result"
) -> None:
    """Check a result's parts as :meth:`Result.save` writes them and :func:`load_result`
    reads them: every array of floats with one row per sample (N rows, the state, output
    and command arrays finite), the widths consistent with each other and with the
    settings, the metadata's keys and types (format, status, timing, divergence, units, the
    settings' robot, controller and output), and the time grid: sample ``k`` at ``k``
    control periods, as many samples as the duration holds for a completed run (no more for
    one that stopped). Raises :class:`InputError` naming the first problem."""

    def bad(problem: str) -> NoReturn:
        raise InputError(f"{where}: {problem}")

    time = np.asarray(arrays["time"])
    if time.ndim != 1 or time.dtype != np.float64:
        bad(f"time is a {time.dtype} array of shape {time.shape}, expected float64 of shape (N,)")
    N = len(time)
    sizes: dict[str, int] = {}
    for name, size in _WIDTHS.items():
        a = np.asarray(arrays[name])
        if a.dtype != np.float64 or a.ndim != 2 or a.shape[0] != N or a.shape[1] < 1:
            bad(f"{name} is a {a.dtype} array of shape {a.shape}, expected float64 of shape ({N}, {size})")
        if sizes.setdefault(size, a.shape[1]) != a.shape[1]:
            bad(f"{name} has {a.shape[1]} columns where the other arrays have {size} = {sizes[size]}")
    for name in _ARRAYS:
        if not np.isfinite(arrays[name]).all():
            bad(f"{name} holds values that are not finite")
    if N > 1 and not (np.diff(time) > 0).all():
        bad("its time is not increasing")
    for name, values in signals.items():
        if reserved_signal(name):
            bad(f"signal {name[:40]!r} has a name smcpin never gives a signal: {reserved_signal(name)} use it")
        a = np.asarray(values)
        if a.dtype != np.float64 or a.ndim != 2 or a.shape[0] != N or a.shape[1] < 1:
            bad(f"signal {name[:40]!r} is a {a.dtype} array of shape {a.shape}, expected float64 of shape ({N}, k)")
    _check_meta(meta, N, sizes, bad)
    _check_grid(time, meta["settings"], meta["status"], bad)


def _check_grid(time: FloatArray, settings: dict[str, Any], status: str, bad: Callable[[str], NoReturn]) -> None:
    """The samples lie on the run's control grid: ``time[k] = k control_dt``, one more
    sample than control periods in the duration for a completed run, no more otherwise."""
    for key in ("control_dt", "duration"):
        value: Any = settings.get(key)
        if not is_number(value, finite=True) or value <= 0:
            bad(f"settings {key} is {str(value)[:20]}, expected a positive number of seconds")
    dt, duration = float(settings["control_dt"]), float(settings["duration"])
    n = periods(duration, dt)
    if n is None:
        bad(f"its duration {duration:g} s is no multiple of its control period {dt:g} s")
    expected = n + 1
    N = len(time)
    if N > expected or (status == "completed" and N != expected):
        want = f"{expected}" if status == "completed" else f"at most {expected}"
        bad(f"it holds {N} samples where {duration:g} s every {dt:g} s make {want}")
    off = np.abs(time - np.arange(N) * dt) > 1e-9 * max(duration, dt)
    if off.any():
        k = int(np.argmax(off))
        bad(f"its sample {k + 1} is at {time[k]:g} s, off the control grid (expected {k * dt:g} s every {dt:g} s)")


def _check_meta(meta: dict[str, Any], N: int, sizes: dict[str, int], bad: Any) -> None:
    if meta.get("format") != FORMAT_VERSION:
        bad(f"result format {str(meta.get('format'))[:20]!r}, expected {FORMAT_VERSION}")
    for key, container in (("settings", dict), ("timing", dict), ("signal_units", dict), ("status", str)):
        if not isinstance(meta.get(key), container):
            bad(f"its {key} is {type(meta.get(key)).__name__}, expected {container.__name__}")
    if meta["status"] not in _STATUSES:
        bad(f"status {meta['status'][:20]!r}, expected one of {', '.join(_STATUSES)}")
    if meta["status"] == "completed" and N == 0:
        bad("a completed run without samples")
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in meta["signal_units"].items()):
        bad("its signal units are not names mapped to units")
    timing = meta["timing"]
    steps = timing.get("steps")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps != N:
        bad(f"timing steps {str(steps)[:20]}, expected the {N} samples it holds")
    if not is_number(timing.get("loop_s", 0.0), finite=True) or timing.get("loop_s", 0.0) < 0:
        bad("timing loop_s is not a non-negative number")
    divergence = meta.get("divergence")
    if divergence is not None:
        if not isinstance(divergence, dict):
            bad(f"its divergence is {type(divergence).__name__}, expected an object or null")
        if not is_number(divergence.get("time"), finite=True) or not isinstance(divergence.get("joint"), str):
            bad("its divergence lacks a finite time or a joint name")
        if not all(is_number(divergence.get(k)) for k in ("value", "bound")):
            bad("its divergence lacks the diverging value or its bound")
    settings = meta["settings"]
    fields: dict[str, dict[str, type]] = {
        "robot": {"name": str},
        "controller": {"name": str, "command_unit": str},
        "output": {"kind": str, "unit": str, "names": list, "continuous": list},
    }
    for section, keys in fields.items():
        part = settings.get(section)
        if not isinstance(part, dict):
            bad(f"its settings lack the {section} object")
        for key, kind in keys.items():
            if not isinstance(part.get(key), kind):
                bad(f"settings {section}.{key} is {type(part.get(key)).__name__}, expected {kind.__name__}")
    robot, output = settings["robot"], settings["output"]
    for key, size in (("nq", "nq"), ("nv", "nv")):
        if key in robot and robot[key] != sizes[size]:
            bad(f"settings robot.{key} = {str(robot[key])[:20]} but the arrays have {sizes[size]} columns")
    checks: tuple[tuple[str, Any, type, int], ...] = (
        ("robot.joints", robot.get("joints"), str, sizes["nv"]),
        ("robot.units", robot.get("units"), str, sizes["nv"]),
        ("output.names", output["names"], str, sizes["m"]),
        ("output.continuous", output["continuous"], bool, sizes["m"]),
        ("output.units", output.get("units"), str, sizes["m"]),
    )
    for label, values, kind, count in checks:
        wrong = not isinstance(values, list) or len(values) != count or not all(isinstance(x, kind) for x in values)
        if wrong and not (label in ("robot.joints", "robot.units", "output.units") and values is None):  # (older files)
            bad(f"settings {label} is not {count} {kind.__name__} values")
    controller_class = settings["controller"].get("class")
    if not isinstance(robot.get("spec", {}), dict) or not isinstance(controller_class, str | None):
        bad("settings robot.spec or controller.class has the wrong type")
    if not isinstance(robot.get("sha256"), str | None):
        bad("settings robot.sha256 is not the text of a fingerprint")


def write_json(path: str | os.PathLike[str], runs: list[dict[str, Any]]) -> int:
    """Write ``{"runs": [...]}`` atomically; return the size in bytes."""
    text = strict_json({"runs": runs}, indent=2, default=json_default)  # a figure not finite: null
    return write_text_atomic(path, text)
