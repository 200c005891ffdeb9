"""Figures of runs: tracking error, command and every logged signal, per channel.

Figures are written with matplotlib's object API; on a machine without a display the
command line uses the non-interactive ``Agg`` backend, so figures work headless. The paper experiments
draw their figures with :func:`plot_quantity` (several runs overlaid) and
:func:`save_figure`.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from smcpin._io import atomic_write, make_folder
from smcpin.errors import InputError, SmcpinError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from smcpin.result import Result

FloatArray = NDArray[np.float64]
#: the most channels a figure draws one panel each: a quantity with more is drawn in one panel
MAX_PANELS = 16


def _pyplot() -> Any:
    """pyplot, with whatever backend the user (or matplotlib's own fallback) chose: on a
    machine without a display matplotlib falls back to a non-interactive backend, and the
    command line sets ``MPLBACKEND=Agg`` there. The library never switches it."""
    try:
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - a declared dependency
        raise SmcpinError("figures need matplotlib: pip install matplotlib") from err
    return plt


def quantity(result: Result, name: str) -> tuple[FloatArray, str, list[str]]:
    """A plottable quantity of a run: values (N, k), unit, channel names.

    ``name`` is ``"error"``, ``"command"``, ``"torque"``, ``"output"``, ``"reference"``,
    ``"q"``, ``"v"`` or a logged signal.
    """
    out = result.settings.get("output", {})
    channels = list(out.get("names") or [f"z{i + 1}" for i in range(result.reference.shape[1])])
    joints = list(result.settings.get("robot", {}).get("joints") or [f"joint{i + 1}" for i in range(result.v.shape[1])])
    unit = str(out.get("unit", "rad"))
    command_unit = str(result.settings.get("controller", {}).get("command_unit", "N m"))
    table: dict[str, tuple[FloatArray, str, list[str]]] = {
        "error": (result.error, unit, channels),
        "output": (result.output, unit, channels),
        "reference": (result.reference, unit, channels),
        "command": (
            result.command,
            command_unit,
            joints if result.command.shape[1] == len(joints) else [f"u{i + 1}" for i in range(result.command.shape[1])],
        ),
        "torque": (result.torque, "N m", joints),
        "v": (result.v, "rad/s", joints),
    }
    if result.q.shape[1] == len(joints):
        table["q"] = (result.q, "rad", joints)
    if name in table:
        return table[name]
    if name in result.signals:
        values = result.signals[name]
        return values, result.signal_units.get(name, ""), [f"{name}[{i + 1}]" for i in range(values.shape[1])]
    raise InputError(f"no quantity {name!r} in this result; expected one of {', '.join([*table, *result.signals])}")


def _channel_units(result: Result, name: str, unit: str, n: int) -> list[str]:
    """Each channel's unit where a run records them (a prismatic joint's in m, its speed in
    m/s, its force in N), else the quantity's one unit."""
    joints = result.joint_units()
    if name in ("error", "output", "reference"):
        return result.channel_units()
    if joints is not None and len(joints) == n and name in ("q", "v"):
        return joints if name == "q" else [f"{u}/s" for u in joints]
    if name == "torque" or (name == "command" and unit == "N m" and n == result.v.shape[1]):  # a rail's: a force
        return result.torque_units()
    if name in result.signals:  # a signal per joint: a rail's channel in its own terms
        return result.signal_channel_units(name)
    return [unit] * n


def plot_quantity(
    results: Result | Sequence[Result],
    name: str,
    labels: Sequence[str] | None = None,
    *,
    title: str | None = None,
    scale: float = 1.0,
    unit: str | None = None,
) -> Figure:
    """One subplot per channel of ``name``, every run overlaid (one line each); above
    :data:`MAX_PANELS` channels, one panel with every channel (a run's in one colour), so a
    100-joint arm's figure stays a figure, and a file with a signal of thousands of
    channels draws in seconds."""
    from smcpin.result import Result as _Result

    runs = [results] if isinstance(results, _Result) else list(results)
    if not runs:
        raise InputError("nothing to plot: no results given")
    names = list(labels) if labels is not None else [r.controller or f"run {i + 1}" for i, r in enumerate(runs)]
    if len(names) != len(runs):
        raise InputError(f"{len(names)} labels for {len(runs)} results")
    plt = _pyplot()
    first, base_unit, channels = quantity(runs[0], name)
    n = first.shape[1]
    shown = [unit] * n if unit is not None else _channel_units(runs[0], name, base_unit, n)
    if n > MAX_PANELS:
        return _one_panel(plt, runs, names, name, scale, shown, title, labels is not None)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n + 0.8), sharex=True, squeeze=False)
    for run, label in zip(runs, names, strict=True):
        values, _, _ = quantity(run, name)
        for i in range(min(n, values.shape[1])):
            axes[i, 0].plot(run.time, scale * values[:, i], label=label, linewidth=1.0)
    for i, ax in enumerate(axes[:, 0]):
        ax.set_ylabel(f"{channels[i]}\n[{shown[i]}]" if shown[i] else channels[i])
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if len(runs) > 1 or labels is not None:
        axes[0, 0].legend(loc="best", fontsize="small")
    robot = runs[0].robot
    fig.suptitle(title or f"{name}: {', '.join(dict.fromkeys(names))} on {robot}")
    fig.tight_layout()
    return fig


def _one_panel(
    plt: Any,
    runs: list[Result],
    names: list[str],
    name: str,
    scale: float,
    units: list[str],
    title: str | None,
    given_labels: bool,
) -> Figure:
    """Every channel of ``name`` in one panel: each run's channels in one colour."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 4.8))
    for k, (run, label) in enumerate(zip(runs, names, strict=True)):
        values, _, _ = quantity(run, name)
        lines = ax.plot(run.time, scale * values, color=f"C{k % 10}", linewidth=0.6, alpha=0.6)
        lines[0].set_label(label)
    distinct = list(dict.fromkeys(u for u in units if u))
    ax.set_ylabel(f"{name}\n[{' or '.join(distinct)}]" if distinct else name)
    ax.set_xlabel("time [s]")
    ax.grid(True, alpha=0.3)
    if len(runs) > 1 or given_labels:
        ax.legend(loc="best", fontsize="small")
    fig.suptitle(title or f"{name}: {', '.join(dict.fromkeys(names))} on {runs[0].robot} ({len(units)} channels)")
    fig.tight_layout()
    return fig  # type: ignore[no-any-return]


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 120) -> Path:
    """Write a figure as PNG, atomically, and close it."""
    plt = _pyplot()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    plt.close(fig)
    target = Path(path)
    with atomic_write(target, "wb") as fh:
        fh.write(buffer.getvalue())
    return target


def _file_name(name: str) -> str:
    """A name made safe as part of a file name: letters, digits, ``._-``, at most 60."""
    return re.sub(r"[^0-9A-Za-z_.\-]+", "_", name)[:60]


def _unique(stem: str, taken: set[str]) -> str:
    """``stem.png``, or ``stem_2.png``, ``stem_3.png``... when an earlier figure of the run
    took that name (signals ``s/x`` and ``s_x`` make the same safe name); case-insensitive,
    as file systems can be."""
    name, k = f"{stem}.png", 1
    while name.lower() in taken:
        k += 1
        name = f"{stem}_{k}.png"
    taken.add(name.lower())
    return name


def plot_result(result: Result, out_dir: str | os.PathLike[str] | None = None, *, show: bool = False) -> list[Path]:
    """The standard figures of a run: tracking error, command, and each logged signal.

    With ``out_dir`` each is written as ``<controller>_<quantity>.png`` there; with
    ``show`` they open in windows (where there is a display). Returns the files written.
    """
    result.check_samples("plot")
    folder = None if out_dir is None else Path(out_dir)
    if folder is not None:
        make_folder(folder)
    names = ["error", "command", *result.signals]
    prefix = _file_name(result.controller or "run")
    written = []
    taken: set[str] = set()
    plt = _pyplot()
    for name in names:
        title = "".join(c for c in f"{name} - {result.controller} on {result.robot}" if c.isprintable())[:100]
        fig = plot_quantity(result, name, title=title)
        if folder is not None:
            written.append(save_figure(fig, folder / _unique(f"{prefix}_{_file_name(name)}", taken)))
        elif not show:
            plt.close(fig)
    if show:
        plt.show()
    return written
