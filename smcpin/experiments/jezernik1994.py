"""Jezernik, Curk & Harnik (1994) section 5: decentralized VSC of a SCARA with DC motors.

The two-DOF horizontal SCARA (``jezernik1994``: link data estimated for a large SCARA, one
DC servo motor and a 20:1 gear per joint, all in the URDF and its motor table) follows the
cosine rise-and-hold reference of eqs. (29)-(31) (-1.5 rad on each joint in 1.2 s, the
motion of Fig. 2, along which d11 grows from its nominal value to three times it, Fig. 3)
while a load torque rises from zero to its nominal value (Fig. 4), under the bang-bang
armature voltage of eq. (14) at the paper's 0.5 ms, with the PI estimator (``vsc-pi``) and
the linear observer (``vsc-linear``); sliding-mode poles -500, -25, -25.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from smcpin._io import make_folder
from smcpin.loads import RampLoad
from smcpin.result import Result
from smcpin.robots import load_robot
from smcpin.simulate import simulate

DESCRIPTION = "Jezernik, Curk & Harnik (1994): decentralized VSC with DC-motor voltage input, PI vs linear observer"
#: the paper's arm has two joints: the experiment's reference, gains and checks are for two
JOINTS = 2

CONTROLLERS = ("vsc-pi", "vsc-linear")
DURATION = 2.0  # [s] as Figs. 2-8
CONTROL_DT = 5e-4  # [s] the paper's control period
#: the nominal load torque per joint [N m] (20 % and 25 % of the motors' stall torques),
#: ramped from zero over LOAD_RISE from LOAD_START (the paper's "from zero to the nominal value")
LOAD = (40.0, 15.0)
LOAD_START, LOAD_RISE = 0.25, 1.0  # [s]
STEADY = 0.1  # [s] the window at the end over which the steady estimation error is averaged


def run_ids() -> list[str]:
    """The ids of the runs: one per observer, the law's registered name."""
    return list(CONTROLLERS)


def load() -> RampLoad:
    """The load torque: from zero at ``LOAD_START`` to ``LOAD`` [N m per joint] over ``LOAD_RISE``."""
    return RampLoad(list(LOAD), start=LOAD_START, rise=LOAD_RISE)


@dataclass
class Reproduction:
    """The two runs, by law, and the joint-1 inertia d11 along each."""

    robot: str
    runs: dict[str, Result] = field(default_factory=dict)
    d11: dict[str, np.ndarray] = field(default_factory=dict)  # joint-1 inertia along each run

    def summary(self, run_id: str) -> dict[str, float]:
        """One row of the table (rad, N m, A; total variations per second): the tracking
        error, the disturbance estimate's error (per sample, and averaged over the last
        ``STEADY`` seconds), the currents and their largest jump, the voltage's and the
        torque's variation beside a bang-bang torque's, and d11's max / min ratio."""
        r = self.runs[run_id]
        m = r.metrics()
        steady = r.time >= r.time[-1] - STEADY
        current = r.signals["current"]
        torque_peak = float(np.abs(r.torque).max())
        dt = float(r.settings["control_dt"])
        ripple = torque_ripple(r.torque, dt)
        return {
            "error_max": float(max(m["error_max"])),
            "error_rms": float(max(m["error_rms"])),
            "h_error_rms": float(max(m["h_error_rms"])),
            "h_error_tail_max": float(max(m["h_error_tail_max"])),
            # the estimate's steady error, the ripple of the sampled torque averaged out
            "h_error_steady": float(np.abs(r.signals["h_error"][steady].mean(axis=0)).max()),
            "current_max": float(max(m["current_max"])),
            "current_jump": float(np.abs(np.diff(current, axis=0)).max()),
            "control_tv": float(max(m["control_tv"])),
            "torque_tv": float(max(m["torque_tv"])),
            # a torque switching between +-its peak every sample: 2 peak / dt per second
            "bang_bang_torque_tv": 2.0 * torque_peak / dt,
            "torque_peak": torque_peak,
            "ripple_rms": float(np.sqrt((ripple**2).mean(axis=0)).max()),
            "ripple_max": float(np.abs(ripple).max()),
            "d11_ratio": float(self.d11[run_id].max() / self.d11[run_id].min()),
        }


#: [s] the window of the moving average the torque's ripple is measured against
RIPPLE_WINDOW = 5e-3


def torque_ripple(torque: np.ndarray, dt: float) -> np.ndarray:
    """The torque's ripple: its deviation from its centred moving average over
    :data:`RIPPLE_WINDOW` (the window's ends left out), ``(N - 2 n, nv)``."""
    n = max(1, round(RIPPLE_WINDOW / dt))
    kernel = np.ones(n) / n
    smooth = np.column_stack([np.convolve(torque[:, j], kernel, mode="same") for j in range(torque.shape[1])])
    return (torque - smooth)[n:-n]


def run(
    *,
    robot: str = "jezernik1994",
    controllers: Sequence[str] = CONTROLLERS,
    control_dt: float = CONTROL_DT,
    progress: Any = None,
    **_: Any,
) -> Reproduction:
    """Run the experiment with the paper's poles on the arm's DC motors under :func:`load`;
    ``progress(run_id)`` is called before each run (other keywords are ignored)."""
    from smcpin.actuators import dc_motors
    from smcpin.controllers import make_controller

    arm = load_robot(robot)
    out = Reproduction(robot=robot)
    # d11(q) of the arm with the rotors of the motors it is driven by (Fig. 3)
    with_rotors = dc_motors(arm.model, arm.motors).with_rotors(arm.model)
    data = with_rotors.createData()
    for name in controllers:
        if progress is not None:
            progress(name)
        result = simulate(
            arm,
            make_controller(name, gains="paper"),  # the paper's poles
            duration=DURATION,
            control_dt=control_dt,
            actuator="dc-motor",
            load=load(),
        )
        out.runs[name] = result
        out.d11[name] = np.array([pin.crba(with_rotors, data, q)[0, 0] for q in result.q[::20]])
    return out


def table(rep: Reproduction) -> str:
    """The table ``reproduce jezernik1994`` prints: a row of :meth:`Reproduction.summary` per law."""
    cols = (
        "error_max",
        "error_rms",
        "h_error_rms",
        "h_error_steady",
        "current_max",
        "control_tv",
        "torque_tv",
        "bang_bang_torque_tv",
    )
    heads = ("err max", "err rms", "h err rms", "h err end", "I max", "u tv", "tau tv", "bang tv")
    lines = [
        f"Jezernik, Curk & Harnik (1994) on {rep.robot}: load 0 -> {LOAD} N m, {DURATION:g} s at "
        f"{CONTROL_DT * 1e3:g} ms (rad, N m, A; tv per second; h err end: mean over the last {STEADY:g} s; "
        "bang tv: a torque switching between +-its peak every sample)",
        f"{'run':<12}" + "".join(f"{h:>11}" for h in heads),
    ]
    for run_id in rep.runs:
        row = rep.summary(run_id)
        lines.append(f"{run_id:<12}" + "".join(f"{row[c]:>11.4g}" for c in cols))
    return "\n".join(lines)


def checks(rep: Reproduction) -> list[tuple[str, bool, str]]:
    """What the paper's figures show (its Figs. 3-8)."""
    out: list[tuple[str, bool, str]] = []
    for name in rep.runs:
        s = rep.summary(name)
        out.append(
            (
                f"{name}: d11 grows from its nominal value to about three times it (Fig. 3)",
                2.5 < s["d11_ratio"] < 3.5,
                f"max/min {s['d11_ratio']:.2f}",
            )
        )
        out.append(
            (
                f"{name}: the observer follows the load torque, no steady error (Figs. 4-5)",
                s["h_error_steady"] < 0.02 * max(LOAD),
                f"{s['h_error_steady']:.2g} N m averaged over the last {STEADY:g} s (load {max(LOAD):g} N m)",
            )
        )
        out.append(
            (
                f"{name}: tracking error of order 1e-3 rad (Fig. 8)",
                s["error_max"] < 5e-3 and s["error_rms"] < 2e-3,
                f"max {s['error_max']:.2g}, rms {s['error_rms']:.2g} rad",
            )
        )
        out.append(
            (
                f"{name}: currents of tens of amperes, continuous (Figs. 6-7)",
                10.0 < s["current_max"] < 100.0 and s["current_jump"] < 0.15 * s["current_max"],
                f"up to {s['current_max']:.3g} A, at most {s['current_jump']:.2g} A from one sample to the next",
            )
        )
        out.append(
            (
                f"{name}: the voltage switches, the torque only ripples",
                s["torque_tv"] < 0.1 * s["bang_bang_torque_tv"],
                f"torque tv {s['torque_tv']:.3g} vs {s['bang_bang_torque_tv']:.3g} for a bang-bang torque; ripple "
                f"{s['ripple_rms']:.2g} N m rms, {s['ripple_max']:.2g} max on a {s['torque_peak']:.3g} N m peak; "
                f"voltage tv {s['control_tv']:.3g} V/s",
            )
        )
    return out


def figures(rep: Reproduction, folder: Path) -> list[Path]:
    """Figures like the paper's Figs. 2-8."""
    from smcpin.plotting import _pyplot, plot_quantity, save_figure

    plt = _pyplot()
    make_folder(folder)
    written: list[Path] = []
    first = next(iter(rep.runs.values()), None)
    if first is None:
        return written
    title = "Jezernik, Curk & Harnik (1994)"
    written.append(
        save_figure(
            plot_quantity(first, "reference", ["reference"], title=f"{title} Fig. 2: reference, eqs. (29)-(31)"),
            folder / "fig2_reference.png",
        )
    )
    fig, ax = plt.subplots(figsize=(7, 3.5))
    name = next(iter(rep.d11))
    t = first.time[::20]
    ax.plot(t, rep.d11[name], label="d11(q)")
    ax.axhline(rep.d11[name].min(), color="grey", linestyle="--", linewidth=1.0, label="nominal (start)")
    ax.set(xlabel="time [s]", ylabel="d11 [kg m^2]", title=f"{title} Fig. 3: joint-1 inertia along the motion")
    ax.legend(fontsize="small")
    written.append(save_figure(fig, folder / "fig3_d11.png"))
    for number, run_id in ((4, "vsc-pi"), (5, "vsc-linear")):
        if run_id not in rep.runs:
            continue
        r = rep.runs[run_id]
        fig, axes = plt.subplots(r.v.shape[1], 1, figsize=(7, 5), sharex=True, squeeze=False)
        for i, ax in enumerate(axes[:, 0]):
            ax.plot(r.time, r.signals["h_true"][:, i], color="grey", linewidth=0.8, label="h (true, tau - J qdd)")
            ax.plot(r.time, r.signals["h_hat"][:, i], linewidth=1.0, label="h_hat (estimate)")
            ax.plot(r.time, r.signals["load"][:, i], "--", color="black", linewidth=1.0, label="load torque")
            ax.set(ylabel=f"joint {i + 1} [N m]")
            ax.legend(fontsize="x-small", loc="upper left")
        axes[-1, 0].set(xlabel="time [s]")
        axes[0, 0].set_title(f"{title} Fig. {number}: disturbance and its estimate, {run_id}")
        written.append(save_figure(fig, folder / f"fig{number}_{run_id}_disturbance.png"))
    for number, run_id in ((6, "vsc-pi"), (7, "vsc-linear")):
        if run_id in rep.runs:
            fig = plot_quantity(
                rep.runs[run_id], "current", [run_id], title=f"{title} Fig. {number}: currents, {run_id}"
            )
            written.append(save_figure(fig, folder / f"fig{number}_{run_id}_current.png"))
    fig = plot_quantity(list(rep.runs.values()), "error", list(rep.runs), title=f"{title} Fig. 8: tracking error")
    written.append(save_figure(fig, folder / "fig8_error.png"))
    return written


def recording(rep: Reproduction, path: Path) -> tuple[Path, int]:
    """Both runs side by side in one HTML file at ``path``; returns the path and its size in
    bytes."""
    from smcpin.viewer import record_html

    ids = [i for i in CONTROLLERS if i in rep.runs]
    title = f"Jezernik, Curk & Harnik (1994), load 0 -> {LOAD} N m, left to right: {', '.join(ids)}"
    return record_html([rep.runs[i] for i in ids], path, ids, title=title)
