"""Jezernik, Curk & Harnik (1994): decentralized sliding mode control with DC motors, step by step.

1. the SCARA and its DC motors (armature voltage in, current measured);
2. the reference of eqs. (29)-(31) and a load torque rising from zero to its nominal value;
3. two decentralized laws, one per joint: the bang-bang voltage of eq. (14) on the switching
   function (15), with the PI disturbance estimator or the linear observer;
4. what the paper's figures show: the estimate follows the load, the current stays
   continuous and the torque smooth although the voltage switches, the error is ~1e-3 rad;
5. the same law on a 6-DOF UR5 with motors sized from its URDF.

Run it:

    python examples/jezernik1994.py               # table, then figures in windows (if any)
    python examples/jezernik1994.py --headless    # no windows (figures with --save)
    python examples/jezernik1994.py --save out/   # keep the runs (.npz) and the figures
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import smcpin
from smcpin.controllers import make_controller


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="no windows (figures are written with --save)")
    parser.add_argument("--save", type=Path, default=None, help="folder for the runs and the figures")
    args = parser.parse_args()

    # -- 1. The arm and its motors -----------------------------------------------------------
    # A horizontal two-DOF SCARA (gravity does no work) with a DC servo motor and a 20:1 gear
    # per joint. The paper gives no data: the URDF's comment and the motor table say where
    # every number comes from. The motors' rotors enter the joints as Pinocchio's armature.
    robot = smcpin.load_robot("jezernik1994")
    motors = smcpin.load_motor_table(robot.motors)
    for i, m in enumerate(motors, start=1):
        print(
            f"motor {i}: R = {m.resistance} ohm, L = {m.inductance * 1e3:g} mH (L/R = {m.time_constant * 1e3:g} ms), "
            f"N K_m = {m.gear * m.torque_constant:g} N m/A, U = {m.voltage_limit:g} V"
        )

    # -- 2. Reference and load -----------------------------------------------------------------
    # Eqs. (29)-(31): q_r = q_0 + (dq / 2)(1 - cos(Omega t)) until pi / Omega = 1.2 s, then held,
    # dq = -1.5 rad on each joint (the robot's default reference). Along it d11 triples.
    reference = robot.default_reference(2.0)
    load = smcpin.RampLoad([40.0, 15.0], start=0.25, rise=1.0)  # [N m], opposing the joints

    # -- 3. The laws ---------------------------------------------------------------------------
    # Per joint: J_i = d_ii at the start (the "nominal" inertia), qdd_hat = (tau - h_hat) / J
    # (10) with tau = N K_m i from the measured current, sigma* (15) with Kv = 50, Kp = 625
    # (poles -25, -25) and u = +-U by the sign of sigma* (14), held over 0.5 ms. The observer's
    # pole is -500: the PI estimator (l_P = 1000, l_I = 500^2) or the linear one.
    runs = {}
    for name in ("vsc-pi", "vsc-linear"):
        runs[name] = smcpin.simulate(
            robot, make_controller(name), reference, duration=2.0, control_dt=5e-4, actuator="dc-motor", load=load
        )

    # -- 4. What the figures show --------------------------------------------------------------
    print(f"\n{'law':<12}{'error max [rad]':>17}{'current max [A]':>17}{'load estimate at 2 s [N m]':>30}")
    for name, result in runs.items():
        m = result.metrics()
        steady = result.time > 1.9
        h_hat = result.signals["h_hat"][steady].mean(axis=0)
        print(
            f"{name:<12}{max(m['error_max']):>17.2e}{max(m['current_max']):>17.1f}"
            f"{np.array2string(h_hat, precision=1):>30}"
        )
        tv_bang = 2 * np.abs(result.torque).max() / 5e-4
        print(
            f"{'':<12}voltage tv {max(m['control_tv']):.3g} V/s; torque tv {max(m['torque_tv']):.3g} N m/s, "
            f"{max(m['torque_tv']) / tv_bang:.1%} of a bang-bang torque's"
        )
    print("\nThe voltage switches almost every sample, but the inductance keeps the current (and the")
    print("torque) continuous; the estimates follow the load (40, 15) N m, so sigma* stays near the")
    print("manifold sigma = 0 and the error stays ~1e-3 rad while d11 triples.")

    # -- 5. Beyond two links -------------------------------------------------------------------
    # Any URDF: with no motor table, smcpin.size_motors picks a motor per joint from the effort
    # and velocity limits (stall at twice the effort limit, no-load speed 1.5 x the velocity
    # limit, L/R = 10 ms, a 100:1 gear).
    ur5 = smcpin.load_robot("ur5")
    result = smcpin.simulate(ur5, "vsc-pi", duration=2.0, actuator="dc-motor")
    print(f"\nUR5, sized motors, vsc-pi: error max {max(result.metrics()['error_max']):.2e} rad per joint at most")

    if args.save is not None:
        args.save.mkdir(parents=True, exist_ok=True)
        from smcpin.plotting import plot_quantity, save_figure

        for name, result in runs.items():
            result.save(args.save / f"{name}.npz")
            for quantity in ("error", "current", "h_hat"):
                save_figure(plot_quantity(result, quantity), args.save / f"{name}_{quantity}.png")
        print(f"runs and figures saved in {args.save}")
    if not args.headless:
        import matplotlib.pyplot as plt

        from smcpin.plotting import plot_quantity

        plot_quantity(list(runs.values()), "current", list(runs))
        plt.show()


if __name__ == "__main__":
    main()
