"""Writing your own control law: PD + gravity and a super-twisting sliding mode law.

A law is a :class:`smcpin.controllers.Controller` subclass with a frozen ``Params``
dataclass of gains, a ``setup`` that validates them against the arm, and a ``compute``
written once on rollout columns: ``q`` is ``(nq, B)``, ``v`` ``(nv, B)``, the reference
sample ``(m, 1)`` and the command ``(nv, B)``. The same ``compute`` then serves one run
(B = 1), a batch of rollouts (``smcpin.simulate_many``), a sweep on many processes and
the command line, where this file's laws are named by their import path:

    PYTHONPATH=examples smcpin simulate --robot panda --controller custom_law:SuperTwisting \\
        --payload 2@panda_hand --mass-error 0.1 --settle 0.5
    PYTHONPATH=examples smcpin sweep --robot lee1991 --controller custom_law:PDGravity \\
        --controller ctm --payload 0:1:3 --gain custom_law:PDGravity.Kp=900

Run it:

    python examples/custom_law.py            # both laws beside computed torque on the Panda
    python examples/custom_law.py --save DIR # also save each run (.npz)
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import smcpin
from smcpin.columns import column
from smcpin.controllers import Controller, ControllerParams


@dataclass(frozen=True)
class PDGravityParams(ControllerParams):
    """Gains of PD + gravity compensation (scalars or one value per joint)."""

    Kp: Any = 400.0  # [N m/rad per kg m^2 of the start inertia's diagonal] position gain
    Kv: Any = 40.0  # [N m s/rad per kg m^2] velocity gain


class PDGravity(Controller):
    """``tau = D (Kp e + Kv ed) + g_hat(q)``: a PD law scaled by the diagonal ``D`` of the
    nominal inertia at the start, plus the nominal model's gravity torque."""

    name = "pd-gravity"
    description = "PD + nominal gravity compensation (an example of a user's law)"
    Params = PDGravityParams
    params: PDGravityParams

    def setup(self, nominal: smcpin.NominalModel, q0: Any, v0: Any, reference: Any) -> None:
        n = nominal.nv
        D = nominal.constant_inertia(diagonal=True)  # (n, n), or (B, n, n) when each rollout has its own model
        D = np.diagonal(D, axis1=-2, axis2=-1)  # (n,) or (B, n)
        scale = D.reshape(n, 1) if D.ndim == 1 else D.T  # a column per rollout, or one for all
        self._Kp = column("Kp", self.params.Kp, n) * scale  # (n, 1) or (n, B): broadcasts over the rollouts
        self._Kv = column("Kv", self.params.Kv, n) * scale
        self._e = self.add_signal("e", n, "rad")  # logged: written into in place below

    def compute(self, t: float, q: Any, v: Any, r: Any, rd: Any, rdd: Any) -> Any:
        e = self.nominal.coordinate_error(r, q)  # type: ignore[union-attr]  # r - q per column
        self._e[:] = e
        return self._Kp * e + self._Kv * (rd - v) + self.nominal.gravity(q)  # type: ignore[union-attr]


@dataclass(frozen=True)
class SuperTwistingParams(ControllerParams):
    """Gains of the super-twisting law on ``s = ed + lam e``."""

    lam: float = 20.0  # [1/s] the sliding surface's pole
    k1: float = 30.0  # [rad^(1/2) / s^(3/2)] gain of |s|^(1/2) sign(s)
    k2: float = 400.0  # [rad/s^3] gain of the integral of sign(s)


class SuperTwisting(Controller):
    """Super-twisting sliding mode (Levant's second order algorithm) on top of computed
    torque with the nominal model:

    .. math::
        s = \\dot e + \\lambda e, \\quad
        \\tau = \\hat M(q)\\,(\\ddot q_r + \\lambda \\dot e + k_1 |s|^{1/2} \\mathrm{sign}(s) + z)
                + \\hat h(q, \\dot q), \\quad \\dot z = k_2\\, \\mathrm{sign}(s)

    so that ``ds/dt = -k1 |s|^(1/2) sign(s) - z + d`` with ``d`` what the nominal model
    misses: ``s`` and ``ds/dt`` reach zero in finite time while ``|dd/dt|`` stays below
    about ``k2`` (and ``k1`` is large enough); the command is continuous."""

    robust = True  # smcpin matrix holds it to the pass criteria

    name = "super-twisting"
    description = "super-twisting sliding mode on computed torque (an example of a user's law)"
    Params = SuperTwistingParams
    params: SuperTwistingParams

    def setup(self, nominal: smcpin.NominalModel, q0: Any, v0: Any, reference: Any) -> None:
        for gain in ("lam", "k1", "k2"):
            if not getattr(self.params, gain) > 0:
                raise smcpin.GainError(f"gain {gain} must be positive, got {getattr(self.params, gain)!r}")
        self._z = np.zeros((nominal.nv, self.size))  # the integral term, one column per rollout
        self.add_signal("s", nominal.nv, "rad/s")  # logged: the buffer is replaced below

    def compute(self, t: float, q: Any, v: Any, r: Any, rd: Any, rdd: Any) -> Any:
        p, nominal = self.params, self.nominal
        e = nominal.coordinate_error(r, q)  # type: ignore[union-attr]
        ed = rd - v
        s = ed + p.lam * e
        sign = np.sign(s)
        a = rdd + p.lam * ed + p.k1 * np.sqrt(np.abs(s)) * sign + self._z
        self._z = self._z + self.dt * p.k2 * sign
        self.signals["s"] = s  # replacing the buffer with an array of its shape is logged too
        return nominal.inverse_dynamics(q, v, a)  # type: ignore[union-attr]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--save", type=Path, default=None, help="folder to save the runs in")
    parser.add_argument("--headless", action="store_true", help="print only (nothing to show; kept for CI)")
    args = parser.parse_args()

    robot = smcpin.load_robot("panda")
    # three rollouts stepped together: no payload, 1 kg and 2 kg at the hand, 10 % mass error
    error = smcpin.ModelError(mass=0.1)
    uncertainties = [
        smcpin.Uncertainty(payloads=(smcpin.Payload(m),) if m else (), model_error=error) for m in (0.0, 1.0, 2.0)
    ]
    print(f"{'law':<16}{'payload [kg]':>14}{'error max [rad]':>18}{'control tv [N m/s]':>20}")
    for law in (smcpin.controllers.make_controller("ctm"), PDGravity(Kp=900.0, Kv=60.0), SuperTwisting()):
        results = smcpin.simulate_many(robot, law, uncertainties=uncertainties, duration=1.0, settle=0.5)
        for payload, result in zip((0.0, 1.0, 2.0), results, strict=True):
            m = result.metrics()
            print(f"{law.name:<16}{payload:>14g}{max(m['error_max']):>18.2e}{sum(m['control_tv']):>20.1f}")
            if args.save is not None:
                args.save.mkdir(parents=True, exist_ok=True)
                result.save(args.save / f"{law.name}_{payload:g}kg.npz")


if __name__ == "__main__":
    main()
