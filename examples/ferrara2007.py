"""Ferrara & Magnani (2007): compensated inverse dynamics with sliding modes, step by step.

1. the geared arm (rotors as mimic joints) and the outputs Z = [theta1, theta1 + theta2];
2. the reference of eq. (22) and the unknown 50 kg load;
3. four laws: inverse dynamics (PD, eqs. 3-5), first order sliding mode (16), its smoothed
   version (23) and the sub-optimal second order algorithm (18)-(21);
4. what the paper's figures show: convergence, the sliding manifold S, the chattering of nu2;
5. the same laws on a 7-DOF arm with the hand position as the output.

Run it:

    python examples/ferrara2007.py               # table, then figures in windows (if any)
    python examples/ferrara2007.py --headless    # no windows (figures with --save)
    python examples/ferrara2007.py --save out/   # keep the runs (.npz) and the figures
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import smcpin
from smcpin.controllers import make_controller
from smcpin.outputs import LinearJointOutput


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="no windows (figures are written with --save)")
    parser.add_argument("--save", type=Path, default=None, help="folder for the runs and the figures")
    args = parser.parse_args()

    # -- 1. The arm and its outputs --------------------------------------------------------
    # Sciavicco-Siciliano's two-link arm with geared motors (k_r = 100): each rotor is a
    # URDF joint that mimics its link joint, so Pinocchio's M(q) is the paper's b11, b12, b22.
    robot = smcpin.load_robot("ferrara2007")
    # The outputs are the links' absolute angles: Z = L q with L = [[1, 0], [1, 1]], so the
    # output Jacobian L1 = L is constant and L2 = 0.
    output = LinearJointOutput([[1.0, 0.0], [1.0, 1.0]], names=["theta1", "theta1+theta2"])

    # -- 2. Reference and load -------------------------------------------------------------
    # Eq. (22): Z_r = A (1 - e^{-8t} - 8t e^{-8t}) with A = (1.6, 3.2) rad. The arm starts at
    # (pi/4, -pi/2), away from the reference, and carries 50 kg at the tip that no law knows.
    reference = smcpin.CriticallyDampedExponential(amplitude=[1.6, 3.2], rate=8.0)
    uncertainty = smcpin.Uncertainty(payloads=(smcpin.Payload(50.0, "tip"),))

    # -- 3. The laws -----------------------------------------------------------------------
    # All use a constant B0 = M(theta2 = pi/2) = [[200, 23.5], [23.5, 122.5]] and the paper's
    # gains (gains="paper"; without it each law designs its own for the arm and the period):
    # Kv = diag(7, 10) [1/s], Kp = diag(35, 70) [1/s^2], Ki = diag(20, 45) [1/s^3],
    # Gamma_s = diag(5, 10), rho = 10, M = (100, 100) N m, alpha = 0.03, beta = 0.05. The known
    # part M is the paper's constant for this arm (on any other arm the laws' default, the
    # nominal model's -h_hat(q, qd), is the one to use).
    common = dict(gains="paper", output=output, B0_configuration=[0.0, math.pi / 2])
    paper_M = {"fosmc": {"M": [100.0, 100.0]}, "fosmc-smooth": {"M": [100.0, 100.0]}}
    laws = {
        name: make_controller(name, **common, **paper_M.get(name, {}))
        for name in ("inverse-dynamics", "fosmc", "fosmc-smooth", "sosmc")
    }
    print("B0 =", np.round(smcpin.NominalModel(robot.model).constant_inertia(np.array([0.0, math.pi / 2])), 2).tolist())

    runs = {}
    for name, law in laws.items():
        runs[name] = smcpin.simulate(
            robot,
            law,
            reference,
            duration=10.0,
            # 0.5 ms: at 1 ms the smoothed law's boundary layer, a high gain, chatters when
            # sampled (nu2 reverses hundreds of times a second); at 0.5 ms it is continuous
            control_dt=5e-4,
            q0=[math.pi / 4, -math.pi / 2],
            v0=[0.0, 0.0],
            uncertainty=uncertainty,
        )

    # -- 4. What the figures show ----------------------------------------------------------
    print(f"\n{'law':<18}{'error at 10 s [rad]':>21}{'|S| at 10 s':>13}{'nu2 range':>20}{'nu2 variation':>15}")
    for name, result in runs.items():
        m = result.metrics()
        nu2 = result.signals["nu2"]
        print(
            f"{name:<18}{np.abs(result.error[-1]).max():>21.2e}{np.abs(result.signals['S'][-1]).max():>13.2e}"
            f"{f'{nu2.min():.0f} .. {nu2.max():.0f}':>20}{max(m['nu2_tv']):>15.3g}"
        )
    print("\nInverse dynamics keeps an error under the load; the sliding mode laws track. The first")
    print("order law's nu2 switches (large variation); the smoothed one's is continuous once the")
    print("reaching phase is over (its variation above is that phase's; at 1 ms it chatters on);")
    print("the second order law integrates a switching signal, so its nu2 and the torque are")
    print("continuous throughout. With a constant rho the first order law")
    print("settles at S = L1 B0^-1 dM / (Ki (1 + rho) + Gamma_s), a few hundredths here (dM: the")
    print("load's gravity the known part M does not cancel); the smoothed one lowers the effective")
    print("rho near S = 0 and settles farther out. sosmc holds S = 0 to O(tau^2), so its error")
    print("follows int(e) + e + ed = 0, whose time constant (2 s) sets its error at 10 s.")

    # -- 5. The same laws in task space ------------------------------------------------------
    # On a 7-DOF Panda the output is the hand position (a frame of the URDF): L1 is its
    # Jacobian and L2 qd its drift acceleration, both on the nominal model. r = 3 < n = 7, so
    # the laws also damp the null space of G. The reference is the default 5 cm circle; the
    # hand carries 2 kg and the nominal masses are 10 % low. T1 = 25, T2 = 10 put the motion
    # on S = 0 at a double pole -5, faster than the paper's T = [I I I].
    panda = smcpin.load_robot("panda")
    hand_load = smcpin.Uncertainty(
        payloads=(smcpin.Payload(2.0, "panda_hand"),), model_error=smcpin.ModelError(mass=0.1)
    )
    task = dict(output="frame:panda_hand", Kp=400.0, Kv=40.0, Ki=800.0)
    print(f"\n{'Panda hand, 5 cm circle':<26}{'error over the last 0.3 s [mm]':>32}")
    for name in ("inverse-dynamics", "fosmc-smooth", "sosmc"):
        surface = {} if name == "inverse-dynamics" else dict(T1=25.0, T2=10.0)
        result = smcpin.simulate(panda, make_controller(name, **task, **surface), duration=3.0, uncertainty=hand_load)
        print(f"{name:<26}{1e3 * max(result.metrics()['error_tail_max']):>32.2f}")

    if args.save is not None:
        args.save.mkdir(parents=True, exist_ok=True)
        from smcpin.plotting import plot_quantity, save_figure

        for name, result in runs.items():
            result.save(args.save / f"{name}.npz")
            for quantity in ("error", "S", "nu2"):
                save_figure(plot_quantity(result, quantity), args.save / f"{name}_{quantity}.png")
        print(f"runs and figures saved in {args.save}")
    if not args.headless:
        import matplotlib.pyplot as plt

        from smcpin.plotting import plot_quantity

        plot_quantity(list(runs.values()), "nu2", list(runs))
        plt.show()


if __name__ == "__main__":
    main()
