"""Computed torque under model error and an unknown payload, through the Python API.

This is the baseline of Lee (1991) section 5: the two-link arm of eq. (46) follows the
cycloidal reference of eq. (47) under computed torque with gains Kp = 400, Kv = 40 (a
double pole at -20 rad/s), and the model computation time of 2 ms as an input delay.
The controller's nominal model has 10 % smaller masses and lengths than the true arm,
and the true arm carries a payload at the tip that the controller does not know about.

Run it:

    python examples/computed_torque.py            # table of the three cases
    python examples/computed_torque.py --save DIR # also save each run (.npz)
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import smcpin
from smcpin.controllers import make_controller


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", type=Path, default=None, help="folder to save the runs in")
    parser.add_argument("--headless", action="store_true", help="print only (nothing to show yet; kept for CI)")
    args = parser.parse_args()

    # 1. The true arm: Lee's point-mass arm, bundled with smcpin.
    robot = smcpin.load_robot("lee1991")

    # 2. The reference, Lee eq. (47): a cycloid from (0, 0) to (60, -60) deg in T = 2 s.
    reference = smcpin.Cycloidal(start=[0.0, 0.0], end=[math.radians(60), math.radians(-60)], duration=2.0)

    # 3. The three cases of the paper: what separates the true arm from the nominal model.
    error = smcpin.ModelError(mass=0.1, length=0.1)  # nominal = 0.9 x true masses and lengths
    cases = {
        "case 1: exact model": smcpin.Uncertainty(),
        "case 2: 10 % error + 0.5 kg": smcpin.Uncertainty(payloads=(smcpin.Payload(0.5, "tip"),), model_error=error),
        "case 3: 10 % error + 1.0 kg": smcpin.Uncertainty(payloads=(smcpin.Payload(1.0, "tip"),), model_error=error),
    }

    # 4. The controller: computed torque on the nominal model.
    ctm = make_controller("ctm", Kp=400.0, Kv=40.0)  # [1/s^2], [1/s]

    print(f"{'case':<30}{'error max [deg]':>22}{'control max [N m]':>22}{'control tv [N m/s]':>22}")
    for label, uncertainty in cases.items():
        # 5. Simulate 2 s at 1 kHz, with the 2 ms computation time as an input delay.
        result = smcpin.simulate(
            robot, ctm, reference, duration=2.0, control_dt=1e-3, delay=2e-3, uncertainty=uncertainty
        )
        m = result.metrics()
        err = ", ".join(f"{math.degrees(x):.4f}" for x in m["error_max"])
        ctl = ", ".join(f"{x:.3f}" for x in m["control_max"])
        tv = ", ".join(f"{x:.3f}" for x in m["control_tv"])
        print(f"{label:<30}{err:>22}{ctl:>22}{tv:>22}")
        if args.save is not None:
            args.save.mkdir(parents=True, exist_ok=True)
            path = result.save(args.save / f"ctm_{label.split(':')[0].replace(' ', '')}.npz")
            print(f"  saved {path}")
    # The error grows by orders of magnitude with the payload: computed torque is only as
    # good as its model. The sliding mode laws of Lee (1991) address exactly this.


if __name__ == "__main__":
    main()
