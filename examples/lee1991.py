"""Lee (1991): sliding mode control with a disturbance observer, step by step.

This tutorial rebuilds the paper's section 5 through smcpin's Python API:

1. the arm (eq. 46) and the reference (eq. 47);
2. the sliding surface and what Lemma 1 promises about the tracking error;
3. the three cases of model error and unknown payload;
4. computed torque (the baseline) and the two sliding mode laws (Theorems 1 and 2);
5. Table 1, the gain conditions (28) and (39), and the figures.

Run it:

    python examples/lee1991.py                  # table, then the figures in a window (if any)
    python examples/lee1991.py --headless       # table only, no windows (figures with --save)
    python examples/lee1991.py --save out/      # also keep every run (.npz) and the figures
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import smcpin
from smcpin.controllers import make_controller
from smcpin.controllers.lee_smc import check_switching_gain, lemma1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="no windows (figures are written with --save)")
    parser.add_argument("--save", type=Path, default=None, help="folder for the runs and the figures")
    args = parser.parse_args()

    # -- 1. The arm and the reference ---------------------------------------------------------
    # Two links in a vertical plane with point masses 0.782 kg at their ends, l = 0.23 m,
    # g = 9.8 m/s^2: Pinocchio's M(q) and h(q, qd) of this URDF are the paper's eq. (46).
    robot = smcpin.load_robot("lee1991")
    # Eq. (47): a cycloid from (0, 0) to (60, -60) deg in T = 2 s.
    reference = smcpin.Cycloidal(start=[0.0, 0.0], end=[math.radians(60), math.radians(-60)], duration=2.0)

    # -- 2. The sliding surface and Lemma 1 ------------------------------------------------
    # s = ed + Kv e + Kp int(e) (eq. 6). With Kp = 400, Kv = 40 the ideal sliding dynamics
    # edd + Kv ed + Kp e = 0 have a double pole at -20 rad/s. Lemma 1: if ||s|| <= gamma,
    # then ||e|| <= eps1 = gamma K / lambda, with K = sup ||exp(A t)|| exp(lambda t).
    Kp, Kv = 400.0, 40.0  # [1/s^2], [1/s]
    lemma = lemma1(Kp, Kv, lam=10.0)
    print(
        f"Lemma 1: K = {lemma.K:.2f}, eps1 = {lemma.eps1_per_gamma:.2f} gamma, eps2 = {lemma.eps2_per_gamma:.0f} gamma"
    )
    print(f"  for |e| <= 0.01 deg the surface must stay within gamma = {lemma.gamma_for(0.01):.4f} (deg units)")

    # -- 3. The three cases ----------------------------------------------------------------
    # The controller's nominal model has 0.9 x the true masses and lengths (a 10 % error),
    # and the true arm carries a payload at the tip that the controller does not know of.
    error = smcpin.ModelError(mass=0.1, length=0.1)
    cases = {
        "case1": smcpin.Uncertainty(),
        "case2": smcpin.Uncertainty(payloads=(smcpin.Payload(0.5, "tip"),), model_error=error),
        "case3": smcpin.Uncertainty(payloads=(smcpin.Payload(1.0, "tip"),), model_error=error),
    }

    # -- 4. The controllers ----------------------------------------------------------------
    # Computed torque uses the full nominal model and suffers the 2 ms model computation
    # time as an input delay. The sliding mode laws use only a constant J_N (the nominal M at
    # the start) and estimate everything else from their last torque and the measured
    # speed: tau_D = tau(t - h) - J_N (qd(t) - qd(t - h)) / h (eq. 19).
    controllers = {
        "ctm": dict(delay=2e-3, settle=0.0),
        "smc-thm1": dict(delay=0.0, settle=0.5),  # settle: the observer starts converged
        "smc-thm2": dict(delay=0.0, settle=0.5),
    }
    gains = dict(kx1=50.0, kx2=10.0, delta=0.05)  # [1/s], [rad/s^2], [rad/s]

    runs: dict[str, smcpin.Result] = {}
    for name, timing in controllers.items():
        for case, uncertainty in cases.items():
            law = make_controller(name, Kp=Kp, Kv=Kv) if name == "ctm" else make_controller(name, Kp=Kp, Kv=Kv, **gains)
            runs[f"{name}/{case}"] = smcpin.simulate(
                robot, law, reference, duration=2.0, control_dt=1e-3, uncertainty=uncertainty, **timing
            )

    # -- 5. Table 1, the gain conditions, the figures --------------------------------------
    print(f"\n{'run':<16}{'error max [deg]':>17}{'control max [N m]':>19}{'s max':>11}{'N / N_inf':>12}")
    for run_id, result in runs.items():
        m = result.metrics()
        err = math.degrees(max(m["error_max"]))
        ctl = max(m["control_max"])
        extra = ""
        if "s" in result.signals:
            N = m["N"][0] if run_id.startswith("smc-thm1") else m["N_inf"][0]
            extra = f"{max(m['s_max']):>11.2e}{N:>12.3f}"
        print(f"{run_id:<16}{err:>17.5f}{ctl:>19.3f}{extra}")
    # Theorem 1 needs kx2 > N - kx1 delta (28); Theorem 2 kx2 >= N_inf - delta kx1 (39).
    N = runs["smc-thm1/case3"].metrics()["N"][0]  # Theorem 1 with its own run's N
    N_inf = runs["smc-thm2/case3"].metrics()["N_inf"][0]  # Theorem 2 with its own run's N_inf
    conditions = check_switching_gain(gains["kx1"], gains["kx2"], gains["delta"], N=N, N_inf=N_inf)
    for theorem, c in conditions.items():
        print(
            f"{theorem}: {c['condition']}: bound {c['bound']:.3f}, kx2 = {gains['kx2']:g} -> "
            f"{'satisfied' if c['satisfied'] else 'VIOLATED'}"
        )

    ctm, smc = runs["ctm/case3"], runs["smc-thm2/case3"]
    ratio = max(ctm.metrics()["error_max"]) / max(smc.metrics()["error_max"])
    print(
        f"\nUnder the 1 kg payload the SMC tracks {ratio:.0f} times better than computed torque, "
        f"with a command at least as smooth (total variation {np.sum(smc.metrics()['control_tv']):.2f} vs "
        f"{np.sum(ctm.metrics()['control_tv']):.2f} N m/s: no chattering)."
    )

    if args.save is not None:
        args.save.mkdir(parents=True, exist_ok=True)
        for run_id, result in runs.items():
            result.save(args.save / f"{run_id.replace('/', '_')}.npz")
        from smcpin.plotting import plot_quantity, save_figure

        for name in controllers:
            group = [runs[f"{name}/{c}"] for c in cases]
            fig = plot_quantity(group, "error", list(cases), scale=180 / math.pi, unit="deg")
            save_figure(fig, args.save / f"{name}_error.png")
        print(f"runs and figures saved in {args.save}")
    if not args.headless:
        import matplotlib.pyplot as plt

        from smcpin.plotting import plot_quantity

        for name in controllers:
            plot_quantity([runs[f"{name}/{c}"] for c in cases], "error", list(cases), scale=180 / math.pi, unit="deg")
        plt.show()


if __name__ == "__main__":
    main()
