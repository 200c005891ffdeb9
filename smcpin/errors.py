"""One exception root for smcpin, with argument errors that also subclass the built-ins.

Every error a user can trigger with bad input is an :class:`SmcpinError`; the command
line turns these into one line on stderr and exit status 2.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from smcpin.result import Result


class SmcpinError(Exception):
    """Root of every error raised by smcpin."""


class InputError(SmcpinError, ValueError):
    """An argument has a value that cannot be used (wrong sign, not finite, unknown option)."""


class ShapeError(InputError):
    """An array argument has the wrong shape.

    Attributes:
        name: the argument's name.
        expected: the shape that was expected, as text.
        got: the shape that was given.
    """

    def __init__(self, name: str, expected: str, got: Any, message: str | None = None) -> None:
        self.name = name
        self.expected = expected
        self.got = got
        super().__init__(message or f"{name} has shape {got}, expected {expected}")


class GainError(InputError):
    """A controller gain is not finite, not positive, or has the wrong shape."""


class UnknownNameError(SmcpinError, LookupError):
    """A robot, controller, frame, joint or reference name that does not exist.

    Attributes:
        kind: what was looked up ("robot", "controller", "frame", ...).
        name: the name that was asked for.
        choices: the names that exist.
    """

    def __init__(self, kind: str, name: str, choices: list[str] | tuple[str, ...]) -> None:
        self.kind = kind
        self.name = name
        self.choices = list(choices)
        shown = ", ".join(self.choices[:40]) + (" ..." if len(self.choices) > 40 else "")
        super().__init__(f"unknown {kind} {name!r}; expected one of: {shown}")

    def __str__(self) -> str:  # LookupError would quote the message like a KeyError
        return str(self.args[0])


class URDFError(SmcpinError, ValueError):
    """A URDF file is missing, unreadable or malformed, or describes an unsupported robot."""


class GeometryWarning(UserWarning):
    """A robot's meshes could not be loaded: it simulates (the dynamics need no geometry),
    but cannot be shown or recorded (:attr:`~smcpin.Robot.geometry_error` says why)."""


class StiffnessWarning(UserWarning):
    """The plant's explicit integration step is too long for a joint's friction: the run may
    diverge or be inaccurate; a shorter integration step (``sim_dt``) resolves it."""


class DesignWarning(UserWarning):
    """A law's design rule met its condition only barely (or not): the run goes on with
    what the rule chose, recorded in the run's settings under ``design``."""


class ModelWarning(UserWarning):
    """The model simulated or shown is not all the URDF file says, or not what a rigid body
    can be: its gripper joints locked by default, its ``<mimic>`` joints moving on their own
    (``mimic=False``, the default for a URDF file, with them unlocked), the file edited since
    a saved run was made on it, a start configuration outside the joint limits, or a link's
    inertia that no rigid body has (principal moments breaking I1 + I2 >= I3)."""


class SignalWarning(UserWarning):
    """A law's logged signal holds values that are not finite in a run that completed: a
    buffer never written (a law that rebinds its attribute, ``self._e = e``, instead of
    writing into the buffer ``add_signal`` returned, ``self._e[:] = e``), or a NaN computed."""


class ReferenceWarning(UserWarning):
    """A run ends before its reference's motion does: the rest of the motion is not
    simulated (a longer ``duration`` simulates it)."""


def raised_at(err: BaseException) -> str:
    """Where ``err`` was raised, as `` (file.py:line in function)``: the innermost frame
    outside NumPy and Pinocchio (a user's law, most often), by file name only."""
    import traceback

    def library(filename: str) -> bool:
        parts = os.path.normpath(filename).split(os.sep)
        return "numpy" in parts or "pinocchio" in parts

    frames = [f for f in traceback.extract_tb(err.__traceback__) if not library(f.filename)]
    if not frames:
        return ""
    frame = frames[-1]
    return f" ({os.path.basename(frame.filename)}:{frame.lineno} in {frame.name})"


def failure(err: BaseException) -> str:
    """A law's exception in one line: its kind, its message, where it was raised (a
    ``SystemExit`` said as such: a law may not end the program); an smcpin error as its
    message, which already says what went wrong."""
    if isinstance(err, SmcpinError):
        return " ".join(str(err).split())
    where = raised_at(err)
    if isinstance(err, SystemExit):
        return f"the law raised SystemExit({err.code!r}), and a law may not end the program{where}"
    if isinstance(err, ValueError) and "read-only" in str(err):
        where += (
            ": the reference a law is given (r, rd, rdd) and its gains are read-only (e = r - q, not e = r; e -= q)"
        )
    return " ".join(f"{type(err).__name__}: {err}".split()) + where


def user_stacklevel() -> int:
    """The ``stacklevel`` that makes a warning raised by the calling function name the first
    line outside smcpin: the user's call, however deep inside the toolkit it was raised."""
    inside = [os.path.dirname(os.path.abspath(__file__)) + os.sep]
    laws = getattr(sys.modules.get("smcpin.controllers"), "__file__", None)
    if laws:  # the laws' package: inside smcpin when installed, the repository's controllers/ when editable
        inside.append(os.path.dirname(os.path.abspath(laws)) + os.sep)
    frame, level = sys._getframe(1), 1
    while frame.f_back is not None and os.path.abspath(frame.f_code.co_filename).startswith(tuple(inside)):
        frame, level = frame.f_back, level + 1
    return level


class SimulationError(SmcpinError, RuntimeError):
    """A simulation could not be carried out.

    Attributes:
        result: the partial :class:`~smcpin.result.Result` of the samples computed before the
            failure (of the first rollout), or None when nothing was computed.
        results: with :func:`smcpin.simulate_many`, the partial result of every rollout.
    """

    result: Result | None = None
    results: list[Result] | None = None


class SimulationDiverged(SimulationError):
    """The simulated state became non-finite or left its bound.

    The run stops at the first bad sample; what was computed before it is kept.

    Attributes:
        time: simulation time [s] of the first bad sample.
        joint: name of the joint (or command channel) where it happened.
        quantity: ``"q"``, ``"v"`` or ``"command"``.
        value: the offending value.
        result: the partial :class:`~smcpin.result.Result` up to (not including) that sample.
    """

    result: Result

    def __init__(self, time: float, joint: str, quantity: str, value: float, bound: float, result: Result) -> None:
        self.time = time
        self.joint = joint
        self.quantity = quantity
        self.value = value
        self.bound = bound
        self.result = result
        what = "is not finite" if not _finite(value) else f"exceeds its bound {bound:g}"
        #: when and where, without the remark on ``.result`` (the command line's message)
        self.where = f"simulation diverged at t = {time:.6g} s: {quantity} of {joint} = {value:.6g} {what}"
        super().__init__(f"{self.where} (the partial result of {len(result.time)} samples is kept in .result)")


def _finite(x: float) -> bool:
    return x == x and abs(x) != float("inf")


class DesignError(InputError):
    """A law's design rule cannot meet its paper's condition for the declared bounds (at
    this control period): the message names the condition and the bound that broke it."""
