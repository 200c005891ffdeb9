"""Ferrara & Magnani (2007) section 5: compensated inverse dynamics with sliding modes.

The geared two-link arm (Table 1) carries an unknown 50 kg load at the tip of link 2 and
tracks the critically damped reference of eq. (22) on the outputs
``Z = [theta1, theta1 + theta2]`` from ``(pi/4, -pi/2)`` (an initial error), for 10 s,
with the paper's gains, under four laws: inverse dynamics (Fig. 2), first order sliding
mode (Figs. 3-6), its smoothed version (Figs. 7-8) and the sub-optimal second order
algorithm (Figs. 9-11). ``B0`` is the nominal M at theta2 = pi/2 (the paper's B0).

The paper gives no control period; :data:`CONTROL_DT` is 0.5 ms, the longest period at
which the smoothed law's nu2 is continuous after the reaching phase, as its Fig. 7 shows.
The boundary layer of eq. (23), ``y / (|y| + alpha e^{-beta t})``, has the slope
``1 / (alpha e^{-beta t})`` at ``y = 0`` (33 at the start, growing as ``e^{beta t}``): with
``rho`` and the loop through the arm it is a high gain, and sampled and held its loop is
stable only while gain times period stays small enough. Measured (total variation of nu2
per second from 2 to 10 s): 1 ms, 2.1e3 (nu2 reverses about 80 times a second: it
chatters); 0.8 ms, 1.3e3; 0.625 ms, 307; 0.5 ms, 0.39; 0.25 ms, 0.39 (the same: converged).
``smcpin reproduce ferrara2007 --control-dt 0.001`` shows the chattering one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smcpin._io import make_folder
from smcpin.outputs import LinearJointOutput
from smcpin.references import CriticallyDampedExponential
from smcpin.result import Result
from smcpin.robots import load_robot
from smcpin.simulate import simulate
from smcpin.uncertainty import Payload, Uncertainty

#: [s] the control period of the reproduction (the paper gives none; see the module docstring)
CONTROL_DT = 5e-4

DESCRIPTION = "Ferrara & Magnani (2007): inverse dynamics vs. first, smoothed and second order sliding modes"
#: the paper's arm has two joints: the experiment's reference, gains and checks are for two
JOINTS = 2

CONTROLLERS = ("inverse-dynamics", "fosmc", "fosmc-smooth", "sosmc")
DURATION = 10.0  # [s]
LOAD = 50.0  # [kg] the unknown load on link 2 (a point mass at its tip)
Q0 = (math.pi / 4, -math.pi / 2)  # [rad] the initial configuration
B0_CONFIGURATION = (0.0, math.pi / 2)  # B0 = M(theta2 = pi/2), the paper's [[200, 23.5], [23.5, 122.5]]
REACHING = 1.0  # [s] the reaching phase the sliding-phase figures leave out


def run_ids() -> list[str]:
    """The ids of the runs: one per law, its registered name."""
    return list(CONTROLLERS)


def output() -> LinearJointOutput:
    """``Z = [theta1, theta1 + theta2]``: L1 = [[1, 0], [1, 1]], L2 = 0."""
    return LinearJointOutput([[1.0, 0.0], [1.0, 1.0]], names=["theta1", "theta1+theta2"])


def reference() -> CriticallyDampedExponential:
    """Eq. (22): ``Z_r1 = 1.6 (1 - e^-8t - 8t e^-8t)``, ``Z_r2 = 3.2 (1 - ...)`` [rad]."""
    return CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0)


@dataclass
class Reproduction:
    """The four runs, by law."""

    robot: str
    runs: dict[str, Result] = field(default_factory=dict)

    def summary(self, run_id: str) -> dict[str, float]:
        """One row of the table (rad, rad/s^2): the output error's maximum, final and tail
        values, the manifold's peak and final ``|S|``, nu2's range and total variations (over
        the run, and per second after the reaching phase), and the command's variation."""
        r = self.runs[run_id]
        m = r.metrics()
        S, nu2 = r.signals["S"], r.signals["nu2"]
        sliding = r.time >= REACHING
        span = float(r.time[sliding][-1] - r.time[sliding][0]) if sliding.sum() > 1 else 1.0
        return {
            "error_max": float(np.abs(r.error).max()),
            "error_end": float(np.abs(r.error[-1]).max()),
            "error_tail_max": float(max(m["error_tail_max"])),
            "S_peak": float(np.abs(S).max()),
            "S_end": float(np.abs(S[-1]).max()),
            "nu2_min": float(nu2.min()),
            "nu2_max": float(nu2.max()),
            "nu2_tv": float(max(m["nu2_tv"])),
            # per second, after the reaching phase: the chattering (the whole run's figure is
            # dominated by the first 0.5 s, where every law saturates)
            "nu2_tv_sliding": float(np.abs(np.diff(nu2[sliding], axis=0)).sum(axis=0).max() / span),
            "control_tv": float(max(m["control_tv"])),
        }


def run(
    *,
    robot: str = "ferrara2007",
    controllers: Sequence[str] = CONTROLLERS,
    control_dt: float = CONTROL_DT,
    progress: Any = None,
    **_: Any,
) -> Reproduction:
    """Run the experiment with the paper's gains, ``B0`` and known part ``M``;
    ``progress(run_id)`` is called before each run (other keywords are ignored)."""
    from smcpin.controllers import find, make_controller
    from smcpin.controllers.ferrara import PAPER_M, FOSMCParams

    arm = load_robot(robot)
    uncertainty = Uncertainty(payloads=(Payload(LOAD, "tip"),))
    out = Reproduction(robot=robot)
    for name in controllers:
        if progress is not None:
            progress(name)
        # the paper's known part M of eq. (13), for its arm (the laws default to the nominal -h_hat)
        cls = find(name)
        paper = {"M": list(PAPER_M)} if issubclass(cls.Params, FOSMCParams) else {}
        law = make_controller(name, gains="paper", output=output(), B0_configuration=list(B0_CONFIGURATION), **paper)
        out.runs[name] = simulate(
            arm,
            law,
            reference(),
            duration=DURATION,
            control_dt=control_dt,
            q0=list(Q0),
            v0=[0.0, 0.0],
            uncertainty=uncertainty,
        )
    return out


def sliding_dynamics_deviation(run: Result, start: float = 1.5) -> tuple[float, float]:
    """How far the output error of ``run`` strays, from ``start`` on, from the motion that
    S = 0 prescribes with the paper's ``T = [I I I]``: ``int(e) + e + ed = 0``, i.e.
    ``w'' + w' + w = 0`` for ``w = int(e)`` (recovered as ``S - e - ed``), from the measured
    state at ``start``. Returns (max deviation, max |e| from ``start`` on) [rad]."""
    L1 = output().L
    e = -run.error  # Ferrara's e = Z - Z_r
    ed = run.v @ L1.T - run.reference_velocity
    w = run.signals["S"] - e - ed
    k = int(np.searchsorted(run.time, start))
    A = np.array([[0.0, 1.0], [-1.0, -1.0]])  # (w, w') on S = 0
    # exp(A t) = V exp(Lambda t) V^-1 at every sample at once (A's eigenvalues -1/2 +- i sqrt(3)/2)
    lam, V = np.linalg.eig(A)
    decay = np.exp(lam[None, :] * (run.time[k:] - run.time[k])[:, None])  # (samples, 2)
    flows = ((V[None, :, :] * decay[:, None, :]) @ np.linalg.inv(V)).real  # (samples, 2, 2)
    predicted = np.einsum("kj,jc->kc", flows[:, 1, :], np.stack([w[k], e[k]]))
    return float(np.abs(predicted - e[k:]).max()), float(np.abs(e[k:]).max())


def table(rep: Reproduction) -> str:
    """The table ``reproduce ferrara2007`` prints: a row of :meth:`Reproduction.summary` per law."""
    cols = ("error_max", "error_end", "error_tail_max", "S_peak", "S_end", "nu2_min", "nu2_max", "nu2_tv_sliding")
    heads = ("err max", "err end", "err tail", "|S| peak", "|S| end", "nu2 min", "nu2 max", "nu2 tv>1s")
    lines = [
        f"Ferrara & Magnani (2007) on {rep.robot}, 50 kg load, 10 s at {_period(rep)} (rad, rad/s^2; "
        f"tv>1s: total variation per second after t = {REACHING:g} s)",
        f"{'run':<18}" + "".join(f"{h:>11}" for h in heads),
    ]
    for run_id in rep.runs:
        row = rep.summary(run_id)
        lines.append(f"{run_id:<18}" + "".join(f"{row[c]:>11.4g}" for c in cols))
    return "\n".join(lines)


def _period(rep: Reproduction) -> str:
    periods = {float(r.settings["control_dt"]) for r in rep.runs.values()}
    return ", ".join(f"{p * 1e3:g} ms" for p in sorted(periods))


def checks(rep: Reproduction) -> list[tuple[str, bool, str]]:
    """What the paper's figures show (its Figs. 2-11)."""
    s = {k: rep.summary(k) for k in rep.runs}
    out: list[tuple[str, bool, str]] = []
    if "inverse-dynamics" in s:
        x = s["inverse-dynamics"]["error_tail_max"]
        out.append(("inverse dynamics does not converge under the load (Fig. 2)", x > 0.01, f"tail error {x:.3g} rad"))
    for name in ("fosmc", "fosmc-smooth", "sosmc"):
        if name in s:
            x = s[name]["error_tail_max"]
            out.append((f"{name} tracks", x < 0.01, f"tail error {x:.3g} rad"))
    if "fosmc" in s:
        a, b = s["fosmc"]["S_end"], s["fosmc"]["S_peak"]
        out.append(
            (
                "fosmc reaches S = 0 on the scale of Fig. 5 (|S| at the end < 1 % of its peak)",
                a < 0.01 * b,
                f"|S| {a:.3g} at the end, {b:.3g} at most",
            )
        )
    if "fosmc" in s and "fosmc-smooth" in s:
        a, b = s["fosmc"]["nu2_tv_sliding"], s["fosmc-smooth"]["nu2_tv_sliding"]
        out.append(
            (
                "the smoothed law's nu2 is continuous after the reaching (Fig. 7): 1000x less variation than fosmc's",
                b < a / 1000,
                f"tv>1s {b:.3g} vs {a:.3g}",
            )
        )
        a, b = s["fosmc"]["S_end"], s["fosmc-smooth"]["S_end"]
        out.append(
            ("the smoothed law ends farther from S = 0 (Fig. 8)", b > 1.2 * a, f"|S| at the end {b:.3g} vs {a:.3g}")
        )
    if "fosmc" in s and "sosmc" in s:
        a, b = s["fosmc"]["nu2_tv_sliding"], s["sosmc"]["nu2_tv_sliding"]
        out.append(
            (
                "fosmc's nu2 chatters, sosmc's is continuous (Figs. 6, 11)",
                b < a / 10,
                f"tv>1s {b:.3g} vs {a:.3g}",
            )
        )
        a, b = s["fosmc"]["S_end"], s["sosmc"]["S_end"]
        out.append(("sosmc holds S = 0 closer than fosmc", b < a / 10, f"|S| at the end {b:.3g} vs {a:.3g}"))
    if "sosmc" in s:
        deviation, size = sliding_dynamics_deviation(rep.runs["sosmc"])
        out.append(
            (
                "sosmc's error decays as S = 0 prescribes, int(e) + e + ed = 0 (Fig. 10)",
                deviation < 0.01 * size,
                f"{deviation:.2g} rad from it after t = 1.5 s (error up to {size:.2g} rad)",
            )
        )
    return out


FIGURES = (
    (2, "inverse-dynamics", "output", "links' trajectories, inverse dynamics"),
    (3, "fosmc", "output", "links' trajectories, first order SMC"),
    (4, "fosmc", "error", "tracking errors, first order SMC"),
    (5, "fosmc", "S", "sliding manifold, first order SMC"),
    (6, "fosmc", "nu2", "nu2, first order SMC"),
    (7, "fosmc-smooth", "nu2", "nu2, smoothed first order SMC"),
    (8, "fosmc-smooth", "S", "sliding manifold, smoothed first order SMC"),
    (9, "sosmc", "output", "links' trajectories, second order SMC"),
    (10, "sosmc", "error", "tracking errors, second order SMC"),
    (11, "sosmc", "nu2", "nu2, second order SMC"),
)


def figures(rep: Reproduction, folder: Path) -> list[Path]:
    """Figures like the paper's Figs. 2-11 (trajectories drawn with the reference dashed)."""
    from smcpin.plotting import plot_quantity, save_figure

    make_folder(folder)
    written = []
    for number, name, quantity, what in FIGURES:
        if name not in rep.runs:
            continue
        run = rep.runs[name]
        fig = plot_quantity(run, quantity, [name], title=f"Ferrara & Magnani (2007) Fig. {number}: {what}")
        if quantity == "output":
            for i, ax in enumerate(fig.axes):
                ax.plot(run.time, run.reference[:, i], "--", color="grey", linewidth=1.0, label="reference")
                ax.legend(loc="best", fontsize="small")
        written.append(save_figure(fig, folder / f"fig{number}_{name}_{quantity}.png"))
    return written


def recording(rep: Reproduction, path: Path) -> tuple[Path, int]:
    """The four runs side by side in one HTML file at ``path``; returns the path and its size
    in bytes."""
    from smcpin.viewer import record_html

    ids = [i for i in CONTROLLERS if i in rep.runs]
    title = f"Ferrara & Magnani (2007), 50 kg load, left to right: {', '.join(ids)}; grey ghost: reference"
    return record_html([rep.runs[i] for i in ids], path, ids, title=title)
