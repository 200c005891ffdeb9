"""Results of a simulation: arrays, settings, metrics, and one-file storage."""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smcpin._io import atomic_write, write_text_atomic
from smcpin.errors import InputError
from smcpin.metrics import compute_metrics

FloatArray = NDArray[np.float64]

FORMAT_VERSION = 1
_ARRAYS = ("time", "q", "v", "reference", "reference_velocity", "reference_acceleration", "output", "command", "torque")


@dataclass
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
        timing: ``steps`` and ``loop_s``, the wall time of the simulation loop alone.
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
    timing: dict[str, float] = field(default_factory=dict)
    status: str = "completed"
    divergence: dict[str, Any] | None = None
    #: the law's class, for its own metrics (not stored in files: a loaded result finds it by
    #: its import path, then its registered name)
    law: Any = field(default=None, repr=False, compare=False)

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
        return float(self.time[-1] - self.time[0]) if len(self.time) > 1 else 0.0

    @property
    def controller(self) -> str:
        return str(self.settings.get("controller", {}).get("name", ""))

    @property
    def robot(self) -> str:
        return str(self.settings.get("robot", {}).get("name", ""))

    def metrics(self) -> dict[str, list[float]]:
        """Per-channel metrics (see :mod:`smcpin.metrics`), plus those the controller
        defines from its signals (``Controller.derived_metrics``)."""
        out = compute_metrics(self.time, self.error, self.command, self.signals, self.torque)
        from smcpin.controllers import law_class

        cls = self.law or law_class(self.controller, self.settings.get("controller", {}).get("class"))
        if cls is not None:
            out.update(cls.derived_metrics(self.signals))
        return out

    # -- seeing it ------------------------------------------------------------------------
    def play(self, *, speed: float = 1.0, start: float = 0.0, loop: bool = False, host: str = "127.0.0.1") -> Any:
        """Play the run in the browser (meshcat, on this session's loopback server); returns
        the :class:`~smcpin.viewer.Player` so it can be replayed or sought."""
        from smcpin.viewer import play

        return play(self, speed=speed, start=start, loop=loop, host=host)

    def to_html(self, path: str | os.PathLike[str]) -> tuple[Path, int]:
        """Write a self-contained HTML recording (see :func:`smcpin.viewer.record_html`)."""
        from smcpin.viewer import record_html

        return record_html(self, path)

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
        arrays["meta"] = np.array(json.dumps(meta, default=_json_default))
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        with atomic_write(target, "wb") as fh:
            fh.write(buffer.getvalue())
        return target

    def to_json_run(self, run_id: str | None = None) -> dict[str, Any]:
        """The run as one entry of the ``--json`` ``runs`` list."""
        return {
            "id": run_id or self.controller,
            "robot": self.robot,
            "controller": self.controller,
            "status": self.status,
            "divergence": self.divergence,
            "metrics": self.metrics(),
            "settings": self.settings,
            "timing": self.timing,
        }


def load_result(path: str | os.PathLike[str]) -> Result:
    """Read a file written by :meth:`Result.save`."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"result file not found: {p}")
    not_ours = f"{p} is not an smcpin result file (a .npz written by Result.save or --save)"
    try:
        loaded = np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(not_ours) from err
    if not isinstance(loaded, np.lib.npyio.NpzFile):  # a bare .npy array
        raise InputError(not_ours)
    try:
        with loaded as data:
            meta = json.loads(str(data["meta"]))
            arrays = {name: np.array(data[name]) for name in _ARRAYS}
            signals = {key.split(":", 1)[1]: np.array(data[key]) for key in data.files if key.startswith("signal:")}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise InputError(not_ours) from err
    if not isinstance(meta, dict) or "settings" not in meta:
        raise InputError(not_ours)
    if meta.get("format") != FORMAT_VERSION:
        raise InputError(f"{p} has result format {meta.get('format')!r}, expected {FORMAT_VERSION}")
    return Result(
        **arrays,
        signals=signals,
        signal_units=meta.get("signal_units", {}),
        settings=meta["settings"],
        timing=meta.get("timing", {}),
        status=meta.get("status", "completed"),
        divergence=meta.get("divergence"),
    )


def write_json(path: str | os.PathLike[str], runs: list[dict[str, Any]]) -> int:
    """Write ``{"runs": [...]}`` atomically; return the size in bytes."""
    text = json.dumps({"runs": runs}, indent=2, default=_json_default, allow_nan=True)
    return write_text_atomic(path, text)


def _json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray | np.generic):
        return np.asarray(x).tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"cannot serialise {type(x).__name__}")
