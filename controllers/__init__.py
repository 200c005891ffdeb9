"""Control laws for smcpin (installed as ``smcpin.controllers``), found by name.

A law is a :class:`~smcpin.controllers.base.Controller` subclass written once on rollout
columns. It is found by

- a registered name: the laws below, and any class given to :func:`register`;
- an installed package's entry point in the group ``smcpin.controllers``
  (``[project.entry-points."smcpin.controllers"] pd-gravity = "mypkg.laws:PDGravity"``);
- its import path ``module:Class`` (``mypkg.laws:PDGravity``), which is also how worker
  processes and Dask workers find a law: they import its module.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import warnings
from importlib import metadata
from typing import Any

from smcpin.controllers.base import RESERVED_GAINS, Controller, ControllerParams
from smcpin.controllers.computed_torque import ComputedTorque, ComputedTorqueParams
from smcpin.controllers.ferrara import (
    FerraraParams,
    FirstOrderSMC,
    FOSMCParams,
    InverseDynamics,
    SmoothFirstOrderSMC,
    SmoothFOSMCParams,
    SOSMCParams,
    SubOptimalSOSMC,
)
from smcpin.controllers.jezernik import DecentralizedVSC, LinearObserverVSC, PIObserverVSC, PIParams, VSCParams
from smcpin.controllers.lee_smc import LeeSMCParams, LeeSMCTheorem1, LeeSMCTheorem2
from smcpin.errors import InputError, SmcpinError, UnknownNameError, user_stacklevel

#: the entry point group an installed package registers its laws in
ENTRY_POINT_GROUP = "smcpin.controllers"

#: name -> controller class: the built-in laws and those given to :func:`register`; the
#: command line and the contract tests read this (with :func:`available`).
REGISTRY: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (
        ComputedTorque,
        LeeSMCTheorem1,
        LeeSMCTheorem2,
        InverseDynamics,
        FirstOrderSMC,
        SmoothFirstOrderSMC,
        SubOptimalSOSMC,
        PIObserverVSC,
        LinearObserverVSC,
    )
}


def register(cls: type[Controller], name: str | None = None) -> type[Controller]:
    """Register a law under ``name`` (default ``cls.name``); usable as a class decorator.

    A law registered this way is known to this process only: a sweep on worker processes
    or Dask workers finds it by its import path, so its module must be importable there.
    """
    _check_law(cls, f"{cls!r}")
    key = name or cls.name
    if not isinstance(key, str) or not key or ":" in key:
        raise InputError(f"a controller name must be a non-empty string without ':', got {key!r}")
    known = REGISTRY.get(key)
    if known is not None and known is not cls:
        raise InputError(f"controller name {key!r} is taken by {import_path(known)}; register under another name")
    REGISTRY[key] = cls
    return cls


class ShadowedLawWarning(UserWarning):
    """An installed package's entry point has the name of a registered law (a built-in
    one, e.g. ``ctm``): the name finds the registered law, never the entry point's; its
    ``module:Class`` still finds it."""


#: the (name, entry point) pairs already warned of as hidden, so each is said once
_SHADOWED: set[tuple[str, str]] = set()
#: whether this process has looked for entry points hidden by registered laws
_SHADOWS_CHECKED = False


def entry_points() -> dict[str, Any]:
    """The laws installed packages declare (group ``smcpin.controllers``): name -> entry
    point (one named like a registered law is hidden by it, with a
    :class:`ShadowedLawWarning`, once)."""
    global _SHADOWS_CHECKED
    points = {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    _SHADOWS_CHECKED = True
    for name, ep in points.items():
        if name in REGISTRY and (name, ep.value) not in _SHADOWED:
            _SHADOWED.add((name, ep.value))
            dist = getattr(getattr(ep, "dist", None), "name", None) or "an installed package"
            warnings.warn(
                f"the entry point {name!r} of {dist} ({ep.value}) is hidden by the registered law {name!r} "
                f"({import_path(REGISTRY[name])}): the name {name!r} runs the registered one; name that law "
                f"by its import path {ep.value}, or rename its entry point",
                ShadowedLawWarning,
                stacklevel=user_stacklevel(),
            )
    return points


def available() -> dict[str, str]:
    """Every law that can be named: registered ones and installed entry points, name ->
    where it comes from (``module:Class``)."""
    out = {name: import_path(cls) for name, cls in REGISTRY.items()}
    for name, ep in entry_points().items():
        out.setdefault(name, ep.value)
    return out


def find(spec: str | type[Controller]) -> type[Controller]:
    """The law class named by ``spec``: a registered name, an entry point's name or an
    import path ``module:Class``."""
    if isinstance(spec, type):
        _check_law(spec, repr(spec))
        return spec
    if not isinstance(spec, str) or not spec:
        raise InputError(f"a controller is a registered name or module:Class, got {spec!r}")
    if spec in REGISTRY:
        if not _SHADOWS_CHECKED:  # said once per process, where a name might mean another law
            entry_points()
        return REGISTRY[spec]
    if ":" in spec:
        return _import(spec)
    points = entry_points()
    if spec in points:
        try:
            cls = points[spec].load()
        except Exception as err:
            raise InputError(
                f"controller {spec!r}: its entry point {points[spec].value} failed to load: {type(err).__name__}: {err}"
            ) from None
        _check_law(cls, f"entry point {spec!r} ({points[spec].value})")
        return cls  # type: ignore[no-any-return]
    raise UnknownNameError("controller", spec, [*sorted(available()), "module:Class"])


def _import(path: str) -> type[Controller]:
    module_name, _, qualname = path.partition(":")
    if not module_name or not qualname:
        raise InputError(f"controller {path!r}: expected module:Class, e.g. mypkg.laws:PDGravity")
    try:
        obj: Any = importlib.import_module(module_name)
    except ImportError as err:
        raise InputError(
            f"controller {path!r}: cannot import module {module_name!r} ({err}); is it installed or on PYTHONPATH?"
        ) from None
    except Exception as err:
        raise InputError(
            f"controller {path!r}: importing {module_name!r} failed: {type(err).__name__}: {err}"
        ) from None
    for part in qualname.split("."):
        if not hasattr(obj, part):
            raise InputError(f"controller {path!r}: module {module_name!r} has no {qualname!r}")
        obj = getattr(obj, part)
    _check_law(obj, repr(path))
    return obj  # type: ignore[no-any-return]


def _check_law(cls: Any, what: str) -> None:
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise InputError(f"controller {what} is not a smcpin.controllers.Controller subclass")
    abstract = getattr(cls, "__abstractmethods__", None)
    if abstract:
        missing = ", ".join(sorted(abstract))
        raise InputError(f"controller {what} does not implement {missing}")
    units = getattr(cls, "metric_units", {})
    if not isinstance(units, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in units.items()):
        raise InputError(
            f"controller {what}: metric_units must map each of its own metrics to a unit (text, or 'signal:NAME'), "
            f"got {units!r}"[:300]
        )
    params = getattr(cls, "Params", None)
    if isinstance(params, type) and dataclasses.is_dataclass(params):
        taken = [f.name for f in dataclasses.fields(params) if f.name in RESERVED_GAINS]
        if taken:
            raise InputError(
                f"controller {what}: its Params field {taken[0]!r} has a name a law is made with "
                f"({', '.join(RESERVED_GAINS)} are make_controller's and Controller's own arguments): rename the field"
            )


def import_path(cls: type[Controller] | Controller) -> str:
    """``module:Class`` of a law: how another process imports it."""
    klass = cls if isinstance(cls, type) else type(cls)
    return f"{klass.__module__}:{klass.__qualname__}"


def list_controllers() -> dict[str, str]:
    """Every law that can be named, name -> one-line description (an entry point that
    fails to load says so)."""
    out = {name: cls.description for name, cls in REGISTRY.items()}
    for name, ep in entry_points().items():
        if name not in out:
            try:
                out[name] = find(name).description or ep.value
            except InputError as err:
                out[name] = f"(cannot load: {err})"
    return out


def make_controller(spec: str | type[Controller], /, gains: str | None = None, **params: Any) -> Controller:
    """A law by registered name, entry point or ``module:Class``, with keyword gains
    (validated) over a named gain set (``gains``: ``"designed"``, the default, or one of the
    law's :attr:`~Controller.gain_sets`, e.g. ``"paper"``).

    A law is made from its gains alone: a class whose ``__init__`` requires another
    argument is refused in one line naming it; no gain may be named ``gains``, ``params``
    or ``self`` (:data:`~smcpin.controllers.base.RESERVED_GAINS`)."""
    cls = find(spec)
    path = import_path(cls)
    what = repr(path) if not isinstance(spec, str) or spec == path else f"{spec!r} ({path})"
    try:
        inspect.signature(cls).bind(gains=gains, **params)
    except TypeError as err:
        raise InputError(
            f"controller {what} cannot be made from its gains: {err}; a law is made "
            "with keyword gains alone, so its __init__ may require no other argument"
        ) from None
    except ValueError:  # no signature to read: the call below says what is wrong
        pass
    try:
        return cls(gains=gains, **params)
    except SmcpinError:
        raise
    except TypeError as err:  # raised by the law's own __init__
        raise InputError(f"controller {what}: making it failed: TypeError: {err}") from err


def law_class(name: str, path: str | None = None) -> type[Controller] | None:
    """The class of a run's law, from its result's settings, or None where it cannot be
    found here. A file's settings never make smcpin import a module: the import path
    ``module:Class`` resolves only when that module is already loaded (a law this session
    imported or ran), else the law's registered name or installed entry point does."""
    import sys

    if path and ":" in path:
        module, _, attr = path.partition(":")
        cls = getattr(sys.modules.get(module), attr, None)
        if isinstance(cls, type) and issubclass(cls, Controller):
            return cls
    if name and ":" not in name:
        try:
            return find(name)
        except (InputError, UnknownNameError):
            return None
    return None


__all__ = [
    "ENTRY_POINT_GROUP",
    "REGISTRY",
    "ComputedTorque",
    "ComputedTorqueParams",
    "Controller",
    "ControllerParams",
    "DecentralizedVSC",
    "FOSMCParams",
    "FerraraParams",
    "FirstOrderSMC",
    "InverseDynamics",
    "LeeSMCParams",
    "LeeSMCTheorem1",
    "LeeSMCTheorem2",
    "LinearObserverVSC",
    "PIObserverVSC",
    "PIParams",
    "SOSMCParams",
    "ShadowedLawWarning",
    "SmoothFOSMCParams",
    "SmoothFirstOrderSMC",
    "SubOptimalSOSMC",
    "VSCParams",
    "available",
    "entry_points",
    "find",
    "import_path",
    "law_class",
    "list_controllers",
    "make_controller",
    "register",
]
