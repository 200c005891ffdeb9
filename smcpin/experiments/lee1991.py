"""Lee (1991) section 5: computed torque vs. sliding mode control with disturbance observer.

Nine runs: three cases (no error; 10 % mass and length error + 0.5 kg payload; 10 % +
1.0 kg) for computed torque (with the paper's 2 ms model computation time as an input
delay), ``smc-thm1`` and ``smc-thm2``, on the two-link arm of eq. (46) following the
cycloid of eq. (47) for 2 s with the paper's gains.

Choices where the paper is silent: the nominal model has 0.9 x the true
masses and lengths; the payload is a point mass at the tip (on m2); the SMC sample period
h is the control period, 1 ms; ``J_N`` is the nominal M at the start. Every run starts on
the reference at rest. The observer needs ``tau(t0 - h)``, the torque that held the arm
just before the start, which the paper takes for granted: the SMC runs first hold the
start configuration for 0.5 s (``settle``) so that it exists (computed torque keeps no
history and needs none).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smcpin._io import make_folder
from smcpin.references import Cycloidal
from smcpin.result import Result
from smcpin.robots import load_robot
from smcpin.simulate import simulate
from smcpin.uncertainty import ModelError, Payload, Uncertainty

DESCRIPTION = "Lee (1991): CTM vs. SMC with disturbance observer (Theorems 1, 2), 3 cases, Table 1 and Figs. 2-4"
#: the paper's arm has two joints: the experiment's reference, gains and checks are for two
JOINTS = 2

CONTROLLERS = ("ctm", "smc-thm1", "smc-thm2")
CASES = ("case1", "case2", "case3")
CASE_TEXT = {
    "case1": "no modelling error, no payload",
    "case2": "10 % mass and length error + 0.5 kg payload",
    "case3": "10 % mass and length error + 1.0 kg payload",
}
PAYLOADS = {"case1": 0.0, "case2": 0.5, "case3": 1.0}  # [kg]
CTM_DELAY = 2e-3  # [s] the paper's model computation time, an input delay for CTM only
DURATION = 2.0  # [s]
SETTLE = 0.5  # [s]

#: Table 1 of the paper, as printed (two figures per column; the scan's column order is
#: ambiguous)
PAPER: dict[tuple[str, str], dict[str, float]] = {
    ("ctm", "case1"): {"error_max": 0.0066, "error_rms": 0.0073, "control_max": 3.6438, "control_rms": 3.7569},
    ("ctm", "case2"): {"error_max": 3.6375, "error_rms": 3.6801, "control_max": 5.7958, "control_rms": 5.8300},
    ("ctm", "case3"): {"error_max": 6.3872, "error_rms": 6.4713, "control_max": 8.0360, "control_rms": 8.0453},
    ("smc-thm1", "case1"): {
        "error_max": 0.0004,
        "error_rms": 0.0005,
        "control_max": 3.6438,
        "control_rms": 3.7569,
        "s_max": 0.0015,
        "s_rms": 0.0016,
        "N": 0.3281,
    },
    ("smc-thm1", "case2"): {
        "error_max": 0.0008,
        "error_rms": 0.0010,
        "control_max": 5.3968,
        "control_rms": 5.6014,
        "s_max": 0.0031,
        "s_rms": 0.0034,
        "N": 0.4862,
    },
    ("smc-thm1", "case3"): {
        "error_max": 0.0011,
        "error_rms": 0.0016,
        "control_max": 7.1498,
        "control_rms": 7.4476,
        "s_max": 0.0041,
        "s_rms": 0.0044,
        "N": 0.6462,
    },
    ("smc-thm2", "case1"): {
        "error_max": 0.0002,
        "error_rms": 0.0002,
        "control_max": 3.6439,
        "control_rms": 3.7569,
        "s_max": 0.0008,
        "s_rms": 0.0008,
        "N": 0.4681,
    },
    ("smc-thm2", "case2"): {
        "error_max": 0.0004,
        "error_rms": 0.0005,
        "control_max": 5.3968,
        "control_rms": 5.6014,
        "s_max": 0.0015,
        "s_rms": 0.0016,
        "N": 0.6911,
    },
    ("smc-thm2", "case3"): {
        "error_max": 0.0005,
        "error_rms": 0.0006,
        "control_max": 7.1498,
        "control_rms": 7.4476,
        "s_max": 0.0020,
        "s_rms": 0.0021,
        "N": 0.9153,
    },
}


@dataclass
class Reproduction:
    """The nine runs and their summary."""

    robot: str
    runs: dict[str, Result] = field(default_factory=dict)  # id "controller/case" -> result

    def summary(self, run_id: str) -> dict[str, float]:
        """One row of Table 1 in the paper's units (deg, N m): maxima and rms over the run
        and both links (the paper prints one figure per column)."""
        r = self.runs[run_id]
        e = np.degrees(r.error)
        row = {
            "error_max": float(np.abs(e).max()),
            "error_rms": float(np.sqrt(np.mean(e**2))),
            "control_max": float(np.abs(r.command).max()),
            "control_rms": float(np.sqrt(np.mean(r.command**2))),
            "control_tv": float(np.sum(r.metrics()["control_tv"])),
        }
        if "s" in r.signals:
            s = r.signals["s"]
            m = r.metrics()
            row.update(
                s_max=float(np.abs(s).max()),
                s_rms=float(np.sqrt(np.mean(s**2))),
                N=m["N"][0] if r.controller == "smc-thm1" else m["N_inf"][0],
            )
        return row


def run_ids() -> list[str]:
    """The ids of the runs, ``controller/case``."""
    return [f"{name}/{case}" for name in CONTROLLERS for case in CASES]


def uncertainty(case: str, error: float = 0.1) -> Uncertainty:
    """The paper's case: ``error`` is the relative mass and length error of the nominal model."""
    if case == "case1":
        return Uncertainty()
    return Uncertainty(payloads=(Payload(PAYLOADS[case], "tip"),), model_error=ModelError(mass=error, length=error))


def reference() -> Cycloidal:
    """Lee (1991) eq. (47): from (0, 0) to (60, -60) deg in T = 2 s."""
    return Cycloidal(start=[0.0, 0.0], end=[math.radians(60.0), math.radians(-60.0)], duration=2.0)


def run(
    *,
    robot: str = "lee1991",
    controllers: Sequence[str] = CONTROLLERS,
    cases: Sequence[str] = CASES,
    error: float = 0.1,
    control_dt: float = 1e-3,
    settle: float = SETTLE,
    progress: Any = None,
) -> Reproduction:
    """Run the experiment; ``progress(run_id)`` is called before each run."""
    from smcpin.controllers import make_controller

    arm = load_robot(robot)
    out = Reproduction(robot=robot)
    for name in controllers:
        for case in cases:
            run_id = f"{name}/{case}"
            if progress is not None:
                progress(run_id)
            result = simulate(
                arm,
                make_controller(name, gains="paper"),  # the paper's gains and J_N
                reference(),
                duration=DURATION,
                control_dt=control_dt,
                uncertainty=uncertainty(case, error),
                delay=CTM_DELAY if name == "ctm" else 0.0,
                settle=0.0 if name == "ctm" else settle,
            )
            result.settings["case"] = case
            out.runs[run_id] = result
    return out


def table(rep: Reproduction) -> str:
    """Table 1, ours beside the paper's, row by row (deg, N m)."""
    cols = ("error_max", "error_rms", "control_max", "control_rms", "s_max", "s_rms", "N")
    heads = ("error max", "error rms", "ctrl max", "ctrl rms", "s max", "s rms", "N|N_inf")
    units = ("[deg]", "[deg]", "[N m]", "[N m]", "[rad/s]", "[rad/s]", "[rad/s^2]")
    lines = [
        f"Table 1 of Lee (1991) on {rep.robot}: ours (first line) and the paper's (second line)",
        f"{'run':<16}{'':<6}" + "".join(f"{h:>11}" for h in heads),
        f"{'':<22}" + "".join(f"{u:>11}" for u in units),
    ]
    for run_id in rep.runs:
        controller, case = run_id.split("/")
        ours = rep.summary(run_id)
        paper = PAPER.get((controller, case), {})
        lines.append(f"{run_id:<16}{'ours':<6}" + "".join(_cell(ours.get(c)) for c in cols))
        lines.append(f"{'':<16}{'paper':<6}" + "".join(_cell(paper.get(c)) for c in cols))
    return "\n".join(lines)


def _cell(x: float | None) -> str:
    return f"{'':>11}" if x is None else f"{x:>11.4g}"


def checks(rep: Reproduction) -> list[tuple[str, bool, str]]:
    """The relations the paper's experiment must show (section 5, Table 1), evaluated on ``rep``."""
    s = {run_id: rep.summary(run_id) for run_id in rep.runs}
    out: list[tuple[str, bool, str]] = []

    def have(*ids: str) -> bool:
        return all(i in s for i in ids)

    if have("ctm/case1", "ctm/case3"):
        a, b = s["ctm/case1"]["error_max"], s["ctm/case3"]["error_max"]
        out.append(
            (
                "CTM error grows by orders of magnitude with payload",
                b > 100 * a and b > 1.0,
                f"{a:.3g} deg -> {b:.3g} deg",
            )
        )
    for name in ("smc-thm1", "smc-thm2"):
        ids = [f"{name}/{c}" for c in CASES]
        if have(*ids):
            worst = max(s[i]["error_max"] for i in ids)
            out.append((f"{name} stays within 0.01 deg in every case", worst < 0.01, f"max {worst:.3g} deg"))
    for case in CASES:
        if have(f"smc-thm1/{case}", f"smc-thm2/{case}"):
            a, b = s[f"smc-thm1/{case}"]["error_max"], s[f"smc-thm2/{case}"]["error_max"]
            out.append((f"Theorem 2 no worse than Theorem 1 ({case})", b <= a * 1.001, f"{b:.3g} <= {a:.3g} deg"))
        if have(f"ctm/{case}", f"smc-thm2/{case}"):
            a, b = s[f"ctm/{case}"]["control_tv"], s[f"smc-thm2/{case}"]["control_tv"]
            out.append(
                (
                    f"no chattering: SMC command variation close to CTM's ({case})",
                    b < 2.0 * a,
                    f"{b:.3g} vs {a:.3g} N m/s",
                )
            )
    return out


def figures(rep: Reproduction, folder: Path) -> list[Path]:
    """Figs. 2-4 of the paper: per-link tracking errors [deg], control inputs [N m] and (SMC)
    sliding surfaces, the three cases overlaid."""
    from smcpin.plotting import plot_quantity, save_figure

    make_folder(folder)
    written = []
    for fig_no, name in ((2, "ctm"), (3, "smc-thm1"), (4, "smc-thm2")):
        runs = [rep.runs[f"{name}/{c}"] for c in CASES if f"{name}/{c}" in rep.runs]
        if not runs:
            continue
        labels = [CASE_TEXT[c] for c in CASES if f"{name}/{c}" in rep.runs]
        quantities = [("error", 180.0 / math.pi, "deg", "tracking error"), ("command", 1.0, None, "control input")]
        if name != "ctm":
            quantities.append(("s", 1.0, None, "sliding surface"))
        for part, (q, scale, unit, what) in enumerate(quantities, start=1):
            fig = plot_quantity(
                runs,
                q,
                labels,
                scale=scale,
                unit=unit,
                title=f"Lee (1991) Fig. {fig_no}-{part}: {what}, {name} on {rep.robot}",
            )
            written.append(save_figure(fig, folder / f"fig{fig_no}-{part}_{name}_{q}.png"))
    return written


def recording(rep: Reproduction, path: Path) -> tuple[Path, int]:
    """CTM and both SMCs under the 1 kg payload, side by side in one HTML file."""
    from smcpin.viewer import record_html

    ids = [f"{name}/case3" for name in CONTROLLERS if f"{name}/case3" in rep.runs]
    runs = [rep.runs[i] for i in ids]
    labels = [i.replace("/", "_") for i in ids]
    title = f"Lee (1991) case 3 (10 % error + 1 kg payload), left to right: {', '.join(ids)}; grey ghost: reference"
    return record_html(runs, path, labels, title=title)
