"""A run's certificate: the error bound its law's design promises, and whether it holds.

A design records an error bound (``settings["design"]["certificate"]``) only where every
premise it rests on holds on the declared set before the run
(:func:`smcpin.controllers.design.certify`): the reference can be driven within the effort
limits on the set's corners (the uniform ones and six drawn per link: a sample, not every
corner), the disturbance estimate contracts, the paper's condition holds. After the run,
:func:`evaluate` checks what the run itself shows of those premises: it completed, its
measurements were exact, its command stayed within the effort limits, and the law's own
measured premises (:meth:`smcpin.controllers.Controller.run_premises`: Lee's measured
residual and surface, Ferrara & Magnani's surface). The answer is one of

- ``certified``: every premise held; ``error_bound`` is the promise (``error_max`` above it
  is a defect of ours, and ``smcpin matrix`` counts it as such);
- ``void``: a premise broke, named in ``why``; no bound is given;
- ``none``: the law's design gives no bound (gains given by hand, a law without one).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: the relative slack of the effort check: a command at the limit is within it
_EFFORT_SLACK = 1e-9


def unmet(premise: str, held: bool, figures: str) -> str:
    """A premise that broke, as a certificate's ``why`` says it."""
    return f"not met: {premise}" + (f" ({figures})" if figures else "")


def evaluate(result: Any, law: Any = None) -> dict[str, Any]:
    """The certificate of one run: ``{"status", "error_bound", "why", "premises"}`` (see the
    module's docstring); ``law``: the run's law class (``result``'s own where not given)."""
    design = result.settings.get("design") or {}
    before = design.get("certificate")
    if not before:
        return {"status": "none", "error_bound": None, "why": None, "premises": []}
    premises = [dict(p) for p in before.get("premises", [])]
    if before.get("status") != "certified":
        return {"status": "void", "error_bound": None, "why": before.get("why"), "premises": premises}
    checks: list[tuple[str, bool, str]] = [
        ("the run completed", result.status == "completed", f"status {result.status}")
    ]
    plant = result.settings.get("plant") or {}
    noise = max(float(plant.get("noise_q") or 0.0), float(plant.get("noise_v") or 0.0))
    checks.append(
        (
            "the measurements are exact (the bound is on the measured error)",
            noise == 0.0,
            f"measurement noise of {noise:g}" if noise else "",
        )
    )
    limits = design.get("effort_limit")
    law = law if law is not None else result._law_class()
    if limits is not None and getattr(law, "command_kind", "torque") == "torque" and len(result.command):
        limit = np.array([np.inf if x is None else float(x) for x in limits])
        peak = np.abs(result.command[:, : limit.size]).max(axis=0)
        over = peak > limit * (1.0 + _EFFORT_SLACK)
        j = int(np.argmax(peak / limit)) if np.isfinite(limit).any() else 0
        names = result.settings.get("robot", {}).get("joints") or []
        joint = names[j] if j < len(names) else f"joint {j}"
        checks.append(
            (
                "the command stays within the effort limits",
                not bool(over.any()),
                f"{joint}: peak {peak[j]:.3g} N m, limit {limit[j]:.3g} N m",
            )
        )
    if law is None:  # a saved run whose law this session cannot find: its own premises go unchecked
        checks.append(("the run's law is at hand to check its measured premises", False, "its class is not loaded"))
    elif result.status == "completed":
        checks.extend(law.run_premises(design, result))
    premises += [{"premise": p, "held": bool(held), "figures": fig, "measured": True} for p, held, fig in checks]
    broken = next((c for c in checks if not c[1]), None)
    if broken is not None:
        why = unmet(*broken)
        return {"status": "void", "error_bound": None, "why": why, "premises": premises}
    return {"status": "certified", "error_bound": before.get("error_bound"), "why": None, "premises": premises}
