"""The ``smcpin`` command line.

Bad input exits with status 2 and one line on stderr; a diverged simulation exits with
status 1 (after saving the partial result when ``--save`` was given).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
import warnings
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any, NoReturn

from smcpin._console import CONSOLE
from smcpin._io import make_folder, strict_json
from smcpin.errors import GeometryWarning, InputError, SimulationDiverged, SimulationError, SmcpinError


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line (and exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


say = CONSOLE.say


def _wrote(path: str, size: int | None) -> None:
    """Say what a JSON output was written to (nothing when it went to the standard output)."""
    if path != "-":
        say(f"wrote {path} ({size} bytes)")


#: the help of --gains, shared by the commands that take it
GAINS_HELP = (
    "a named gain set: designed (the default: each law's design rule, from the arm, the reference, the period "
    "and the declared bounds) or paper (the gains of the law's paper); --gain values override it"
)


def _numbers(text: str) -> float | list[float]:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or a comma-separated list of numbers") from None
    return values[0] if len(values) == 1 else values


def _key_values(items: Sequence[str], what: str, text: Collection[str] = ()) -> dict[str, Any]:
    """``NAME=VALUE`` items as a mapping: each value a number or numbers where it parses as
    them, else its text; the names in ``text`` keep the text as given (a law's gains whose
    default is text or true/false, :func:`smcpin.controllers.base.text_gains`)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(f"{what} {item!r} is not of the form NAME=VALUE")
        if key in text:
            out[key] = value
            continue
        try:
            out[key] = _numbers(value)
        except argparse.ArgumentTypeError:
            # a named choice (J=mean, M=nominal, output=frame:tip:xz); the law's Params validate it
            out[key] = value
    return out


def _bounds(items: Sequence[str]) -> Any:
    """``--bound NAME=VALUE`` as :class:`smcpin.Bounds` (None when none is given)."""
    if not items:
        return None
    import dataclasses

    from smcpin.bounds import Bounds

    values = _key_values(items, "--bound")
    names = {f.name for f in dataclasses.fields(Bounds)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise InputError(f"--bound {', '.join(unknown)}: expected one of {', '.join(sorted(names))}")
    if "frame" in values:
        values["frame"] = str(values["frame"])
    return Bounds(**values)


#: the files the running command reads, as (option, path): an output naming one is refused
_READS: list[tuple[str, str]] = []


def _reads(args: argparse.Namespace) -> list[tuple[str, str]]:
    """The input files among a command's arguments: a URDF, a reference or motor table, a
    saved result."""
    from smcpin.references import reference_file

    found = []
    for name in ("robot", "reference", "motors", "result"):
        value = getattr(args, name, None)
        for item in value if isinstance(value, list) else [value]:
            if name == "reference" and isinstance(item, str):  # a file, options after it
                item = str(reference_file(item) or item)
            if isinstance(item, str) and item != "-" and os.path.isfile(item):
                found.append((name if name == "result" else f"--{name}", item))
    laws = getattr(args, "controller", None)
    for law in laws if isinstance(laws, list) else [laws]:
        source = _law_source(law)
        if source is not None:
            found.append(("--controller", source))
    return found


def _law_source(law: Any) -> str | None:
    """The source file of a law given as ``module:Class`` (None for a registered name, or
    where it cannot be found: loading the law says why, later)."""
    import importlib.util

    if not isinstance(law, str) or ":" not in law:
        return None
    try:  # (a dotted module imports its package: whatever that raises, loading the law says)
        spec = importlib.util.find_spec(law.split(":", 1)[0])
    except Exception:
        return None
    origin = getattr(spec, "origin", None)
    return origin if isinstance(origin, str) and os.path.isfile(origin) else None


def _writable(path: str | None, what: str) -> None:
    """Refuse an output path that cannot be written, before the run rather than after it:
    one that names a file the command reads (it would be replaced), or one where no file
    can be made. A device or a pipe (``/dev/null``, ``/dev/stdout``) is written in place and
    needs only to be writable itself; a symlink is checked where it points."""
    from smcpin._io import output_target, same_file

    if path is None:
        return
    if path == "-":  # the standard output: for the JSON alone (a table goes to standard error then)
        if what != "--json":
            raise InputError(f"{what} -: only --json writes to the standard output; give {what} a file name")
        return
    for option, source in _READS:
        if same_file(path, source):
            raise InputError(f"{what} {path} is the {option} file this command reads: give the output another path")
    in_place, target, _ = output_target(path, f"{what} {path}")
    if in_place:
        if not os.access(target, os.W_OK):
            raise InputError(f"{what} {path} is not writable")
        return
    folder = target.parent if str(target.parent) else Path(".")
    _check_folder(folder, f"{what} {path}")


def _check_folder(folder: Path, what: str) -> None:
    """Refuse a folder no file can be made in: no write permission, or (found by making
    one there and removing it) a read-only or virtual file system, which permission bits
    do not show to root."""
    from smcpin._io import cannot_create_in

    why = "permission denied" if not os.access(folder, os.W_OK) else cannot_create_in(folder)
    if why:
        raise InputError(f"{what}: folder {folder} is not writable ({why})")


def _writable_folder(out: Path, what: str = "--out") -> Path:
    """Refuse an output folder that cannot be made or written, before the run: a file of
    that name, a missing parent, no write access to it (or to its parent, for a new one)."""
    from smcpin._io import missing_folder, refuse_non_folder

    refuse_non_folder(out, f"{what} {out}")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{what} {out}: {missing_folder(parent)}")
    _check_folder(out if out.exists() else parent, f"{what} {out}")
    return out


def _outside_folder(path: str | None, what: str, folder: Path) -> None:
    """Refuse an output inside a sweep's folder, which holds the sweep's own files alone:
    it would replace one of them (its description, its journal) or make the folder one the
    next run refuses."""
    if path is None or path == "-":
        return
    inside, own = Path(os.path.realpath(path)).parent, Path(os.path.realpath(folder))
    if inside == own or own in inside.parents:
        raise InputError(
            f"{what} {path} is inside the sweep's folder {folder}, which holds the sweep's own files alone: "
            "give it a path outside"
        )


def _distinct_outputs(*outputs: tuple[str, str | os.PathLike[str] | None]) -> None:
    """Refuse two outputs of one command that name the same file (one would silently
    replace the other): ``(flag, path)`` pairs, None for an output not asked for."""
    from smcpin._io import same_file

    given = [(flag, path) for flag, path in outputs if path is not None]
    for i, (flag_a, a) in enumerate(given):
        for flag_b, b in given[i + 1 :]:
            if same_file(a, b):
                raise InputError(f"{flag_a} {a} and {flag_b} {b} name the same file: give each output its own path")


def build_parser() -> argparse.ArgumentParser:
    """The parser of the ``smcpin`` command, every subcommand and option (the documentation's
    command-line reference is generated from it)."""
    from smcpin import __version__

    parser = _Parser(prog="smcpin", description="Robust tracking control of robot arms on Pinocchio.")
    parser.add_argument("--version", action="version", version=f"smcpin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sub.add_parser("robots", help="list bundled robots and example-robot-data arms")
    sub.add_parser("controllers", help="list registered controllers")

    sim = sub.add_parser("simulate", help="run one closed-loop simulation and print its metrics")
    sim.add_argument(
        "--robot", default="lee1991", help="bundled name, example-robot-data name, chain-N or a .urdf path"
    )
    sim.add_argument(
        "--controller",
        default="ctm",
        help="a registered controller or entry point (see 'smcpin controllers'), or a law's import path module:Class",
    )
    sim.add_argument(
        "--output",
        default=None,
        metavar="joints|frame:NAME[:AXES]",
        help="what the controller tracks, for laws with an output map (fosmc, sosmc, ...): the joints, or a "
        "frame's position (e.g. frame:panda_hand, frame:tip:xz); the reference is then in output space",
    )
    sim.add_argument(
        "--gains",
        default=None,
        metavar="SET",
        help=GAINS_HELP,
    )
    sim.add_argument(
        "--gain",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="controller parameter, repeatable; vectors comma-separated (e.g. Kp=400 or Kv=40,30)",
    )
    sim.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="declared uncertainty for the laws' design rules: payload=KG, frame=NAME, mass_error=X, length_error=X",
    )
    sim.add_argument(
        "--payload",
        action="append",
        default=[],
        metavar="KG[@FRAME]",
        help="unknown point-mass payload on the true arm (default frame: the end effector)",
    )
    sim.add_argument(
        "--mass-error",
        type=_numbers,
        default=0.0,
        metavar="X",
        help="relative mass error of the nominal model, nominal = (1 - X) true; per body comma-separated",
    )
    sim.add_argument(
        "--length-error",
        type=_numbers,
        default=0.0,
        metavar="X",
        help="relative length error of the nominal model, nominal = (1 - X) true",
    )
    sim.add_argument(
        "--random-error",
        type=float,
        default=None,
        metavar="X",
        help="draw mass and length errors per body uniformly in [-X, X] (seeded by --seed)",
    )
    sim.add_argument(
        "--reference",
        default=None,
        metavar="'KIND key=value ...'",
        help="reference, e.g. 'cycloidal start=0,0 end=1,-1 duration=2' "
        "(kinds: cycloidal, exponential, cosine, quintic, sinusoid, constant); default: the robot's",
    )
    sim.add_argument(
        "--q0",
        type=_numbers,
        default=None,
        metavar="Q",
        help="initial configuration: nq values, or nv joint angles where continuous joints take (cos, sin) "
        "(default: the reference's)",
    )
    sim.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated time [s] (default 2, or the reference's whole motion when it lasts longer)",
    )
    sim.add_argument(
        "--control-dt",
        type=float,
        default=None,
        metavar="S",
        help="control period [s] (default: the controller's, 0.001; 0.0005 for vsc-pi and vsc-linear)",
    )
    sim.add_argument(
        "--integrator",
        default="auto",
        choices=["auto", "rk4", "rosenbrock", "euler"],  # smcpin.plant.INTEGRATORS (not imported for --help)
        help="plant integrator (default auto: rk4, or rosenbrock where joint friction is too stiff for it)",
    )
    sim.add_argument(
        "--sim-dt", type=float, default=None, metavar="S", help="integration step [s], divides the control period"
    )
    sim.add_argument(
        "--delay", type=float, default=0.0, metavar="S", help="input delay [s], a multiple of the control period"
    )
    sim.add_argument(
        "--settle",
        type=float,
        default=0.0,
        metavar="S",
        help="hold the start for S seconds before t = 0 (not logged), so observers start converged",
    )
    sim.add_argument(
        "--actuator",
        default=None,
        choices=["torque", "dc-motor"],
        help="what the command drives: joint torques, or the armature voltage of a DC motor per joint "
        "(default: what the controller commands; vsc-pi and vsc-linear command voltages)",
    )
    sim.add_argument(
        "--motors",
        default=None,
        metavar="PATH",
        help="DC motor table (JSON, one motor per joint) for --actuator dc-motor; default: the robot's, "
        "else motors sized from the URDF's effort and velocity limits",
    )
    sim.add_argument(
        "--load",
        default=None,
        metavar="'step|ramp value=V1,V2 ...'",
        help="external load torque opposing the joints, e.g. 'ramp value=40,15 start=0.5 rise=1' [N m, s]",
    )
    sim.add_argument("--no-saturation", action="store_true", help="do not clip torques at the URDF effort limits")
    sim.add_argument(
        "--noise-q",
        type=float,
        default=0.0,
        metavar="STD",
        help="position measurement noise [rad; m on a prismatic joint]",
    )
    sim.add_argument(
        "--noise-v",
        type=float,
        default=0.0,
        metavar="STD",
        help="velocity measurement noise [rad/s; m/s on a prismatic joint]",
    )
    sim.add_argument("--seed", type=int, default=0, help="seed of noise and random model errors")
    sim.add_argument(
        "--lock-joints",
        default=None,
        metavar="J1,J2",
        help="joints to lock ('none' for none; default: the robot's grippers and fingers)",
    )
    sim.add_argument(
        "--chain",
        default=None,
        metavar="BASE:TIP",
        help="keep only the joints between two frames, e.g. a mobile manipulator's arm (TIP: the end effector)",
    )
    sim.add_argument(
        "--mimic",
        action="store_true",
        help="keep a URDF's <mimic> joints coupled (default for a URDF file: they move on their own, with a warning)",
    )
    sim.add_argument(
        "--end-effector",
        default=None,
        metavar="FRAME",
        help="the frame a payload attaches to and the viewer traces (default: the robot's own, else the "
        "frame farthest down the arm, not on a finger)",
    )
    sim.add_argument("--package-dir", action="append", default=[], metavar="DIR", help="folder for package:// meshes")
    sim.add_argument(
        "--json", default=None, metavar="PATH", help="write the run's metrics, settings and timing as JSON"
    )
    sim.add_argument("--save", default=None, metavar="PATH", help="save the full result (.npz) for play/plot")
    sim.add_argument("--html", default=None, metavar="PATH", help="write a self-contained HTML recording of the run")
    sim.add_argument(
        "--play", action="store_true", help="play the run in the browser at the end (meshcat), looping until Ctrl-C"
    )
    sim.add_argument("--host", default="127.0.0.1", help="address the viewer serves on (default: this machine only)")
    bar = sim.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None, help="show a progress bar")
    bar.add_argument("--no-progress", dest="progress", action="store_false", help="never show a progress bar")

    play = sub.add_parser("play", help="play a saved result in the browser (meshcat), looping until Ctrl-C")
    play.add_argument("result", help="a result file written by 'smcpin simulate --save'")
    play.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to serve on (default 127.0.0.1: this machine only; 0.0.0.0 shares it)",
    )
    play.add_argument("--speed", type=float, default=1.0, help="playback speed, 1 = real time")
    play.add_argument("--start", type=float, default=0.0, metavar="T", help="start at time T [s]")
    play.add_argument("--once", action="store_true", help="play once and exit (default: loop until Ctrl-C)")
    play.add_argument("--zmq-url", default=None, help="use an already running meshcat server instead of starting one")

    rep = sub.add_parser("reproduce", help="reproduce a paper's experiment: table, figures, recording")
    rep.add_argument("experiment", help="lee1991, ferrara2007 or jezernik1994")
    rep.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="folder for the figures, the runs (.npz) and the recording (default: ./EXPERIMENT-results)",
    )
    rep.add_argument("--json", default=None, metavar="PATH", help="write every run's metrics, settings and timing")
    rep.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    rep.add_argument(
        "--html",
        nargs="?",
        const="",
        default=None,
        metavar="PATH",
        help="write the side-by-side HTML recording (default path: OUT/EXPERIMENT.html)",
    )
    rep.add_argument(
        "--play",
        default=None,
        metavar="RUN_ID",
        help="play a run in the browser at the end (looping until Ctrl-C), e.g. smc-thm2/case3, "
        "or a case (case3) for all its controllers side by side",
    )
    rep.add_argument("--host", default="127.0.0.1", help="address the viewer serves on (default: this machine only)")
    rep.add_argument("--robot", default=None, help="arm variant (lee1991: lee1991 or lee1991-midmass)")
    rep.add_argument(
        "--control-dt",
        type=float,
        default=None,
        metavar="S",
        help="control period [s] (default the experiment's: 1 ms for lee1991, 0.5 ms for the others)",
    )
    rep.add_argument(
        "--error",
        type=float,
        default=None,
        metavar="X",
        help="relative mass and length error of the nominal model, nominal = (1 - X) true (default 0.1)",
    )

    sw = sub.add_parser("sweep", help="robustness sweep: many runs over payloads, model errors and friction")
    sw.add_argument("--robot", required=True, help="bundled name, example-robot-data name, chain-N or a .urdf path")
    sw.add_argument(
        "--controller",
        action="append",
        required=True,
        help="registered controller, entry point or module:Class, repeatable (compared on the same draws)",
    )
    sw.add_argument(
        "--gains",
        default=None,
        metavar="SET",
        help=GAINS_HELP,
    )
    sw.add_argument(
        "--gain",
        action="append",
        default=[],
        metavar="[CONTROLLER.]K=V",
        help="a gain, repeatable: K=V for every controller of the sweep (each must have K), CONTROLLER.K=V for one "
        "(e.g. ctm.Kp=100, mypkg.laws:PD.Kv=30)",
    )
    sw.add_argument(
        "--reference",
        default=None,
        help="the reference of every sample, as for simulate (default: the robot's); in each law's output space",
    )
    sw.add_argument("--payload", default="0", metavar="A:B:N", help="payloads at the end effector [kg], A:B:N or V1,V2")
    sw.add_argument("--mass-error", type=float, default=0.0, metavar="X", help="mass error (bound of the draws)")
    sw.add_argument("--length-error", type=float, default=0.0, metavar="X", help="length error (bound of the draws)")
    sw.add_argument(
        "--friction",
        type=float,
        default=0.0,
        metavar="D",
        help="extra viscous friction [N m s/rad; N s/m on a prismatic joint]",
    )
    sw.add_argument(
        "--samples", type=int, default=1, metavar="N", help="draws per payload (1: the errors exactly as given)"
    )
    sw.add_argument("--seed", type=int, default=0, help="seed of the draws")
    sw.add_argument("--duration", type=float, default=2.0, metavar="S", help="simulated time per sample [s]")
    sw.add_argument("--control-dt", type=float, default=None, metavar="S", help="control period (default: the law's)")
    sw.add_argument("--workers", type=int, default=1, metavar="W", help="processes (or Dask workers) to use")
    sw.add_argument(
        "--threads",
        type=int,
        default=1,
        metavar="T",
        help="Pinocchio threads per batch (keep workers x threads within the cores)",
    )
    sw.add_argument(
        "--no-batch", action="store_true", help="one run per sample (default: a task's samples stepped together)"
    )
    sw.add_argument(
        "--scheduler",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster at ADDRESS (tcp://host:port); alone: a local cluster on 127.0.0.1",
    )
    sw.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="folder for the samples (resumable) and the figure (default: sweep-ROBOT-HASH of the arguments)",
    )
    sw.add_argument("--json", default=None, metavar="PATH", help="write the spec, the summary and every sample as JSON")

    bench = sub.add_parser("bench", help="us per closed-loop step of every controller beside a hand-written loop")
    bench.add_argument("--json", default=None, metavar="PATH", help="write every measurement as JSON")
    bench.add_argument("--quick", action="store_true", help="one short round (a smoke run: no spread, noisier ratios)")
    bench.add_argument(
        "--peers",
        action="store_true",
        help="time MuJoCo's closed loop from Python on the same URDFs beside ours, after checking both engines "
        "simulate the same model (needs pip install 'smcpin[peers]')",
    )

    mx = sub.add_parser("matrix", help="every law on every arm under a standard scenario: pass/fail table")
    mx.add_argument(
        "--robot",
        action="append",
        default=None,
        metavar="R",
        help="an arm (repeat; default: the papers' arms, example-robot-data arms and generated chains, "
        "plus the random arms of --random)",
    )
    mx.add_argument(
        "--random",
        type=int,
        default=None,
        metavar="N",
        help="add N random arms, random-K to random-(K+N-1) (default: 20 when no --robot is named, else 0)",
    )
    mx.add_argument("--seed", type=int, default=0, metavar="K", help="the first random arm's seed (default: 0)")
    mx.add_argument(
        "--arms",
        default=None,
        metavar="DIR",
        help="write the random arms' URDFs here (default: a folder beside --json, NAME-arms, when --json names a file)",
    )
    mx.add_argument(
        "--controller", action="append", default=None, metavar="C", help="a law (repeat; default: every registered law)"
    )
    mx.add_argument("--scenario", default="standard", metavar="NAME", help="standard (default), nominal, cold or heavy")
    mx.add_argument(
        "--undeclared",
        action="store_true",
        help="declare no bounds to the designs: they assume the default set, whatever the scenario draws",
    )
    mx.add_argument(
        "--gains",
        default=None,
        metavar="SET",
        help=GAINS_HELP,
    )
    mx.add_argument(
        "--gain",
        action="append",
        default=[],
        metavar="[C.]K=V",
        help="a gain for every controller (K=V, each must have K) or for one (C.K=V); repeat",
    )
    mx.add_argument("--json", default=None, metavar="PATH", help="write the cells as JSON")
    mx.add_argument("--png", default=None, metavar="PATH", help="draw the heat map of error_max")
    mx.add_argument("--workers", type=int, default=1, metavar="W", help="processes to use")

    plot = sub.add_parser("plot", help="figures of a saved result: tracking error, command, logged signals")
    plot.add_argument("result", help="a result file written by 'smcpin simulate --save'")
    plot.add_argument("--out", default=".", metavar="DIR", help="folder for the PNG files (default: here)")
    for command in sub.choices.values():  # the options every command shares
        command.add_argument(
            "-q", "--quiet", action="store_true", help="print nothing but errors and warnings (no tables, no progress)"
        )
    for command in (sim, rep, sw, bench, mx):
        for action in command._actions:
            if action.dest == "json":
                action.help = f"{action.help} ('-': to the standard output, the text then goes to standard error)"
    return parser


def _one_line_warning(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> str:
    """A warning on the command line: one line, its kind and its message (no source line)."""
    return f"{CONSOLE.prefix}: warning: {category.__name__}: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default: ``sys.argv[1:]``); return the exit status:
    0, 1 for a run that diverged or failed (or a reproduction whose checks fail), 2 for bad
    input (one line on standard error), 130 when interrupted, 141 when the reader of the
    standard output went away (``| head``)."""
    formatwarning, warnings.formatwarning = warnings.formatwarning, _one_line_warning
    try:
        return _main(argv)
    finally:  # a program that calls main() gets its own warning format back
        warnings.formatwarning = formatwarning
        CONSOLE.configure("")
        _READS.clear()


def _main(argv: Sequence[str] | None) -> int:
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("MPLBACKEND", "Agg")  # headless: figures to files only
    parser = build_parser()
    args = parser.parse_args(argv)
    _READS[:] = _reads(args)
    CONSOLE.configure(args.command, quiet=args.quiet, json_to_stdout=getattr(args, "json", None) == "-")
    commands = {
        "robots": _robots,
        "controllers": _controllers,
        "simulate": _simulate,
        "play": _play,
        "reproduce": _reproduce,
        "plot": _plot,
        "bench": _bench,
        "sweep": _sweep,
        "matrix": _matrix,
    }
    try:
        status = commands[args.command](args)
        sys.stdout.flush()  # here, where a reader that went away is caught, not at exit
        return status
    except BrokenPipeError:
        return _reader_gone()
    except SimulationError as err:  # a run that diverged or failed (its partial result saved, if asked)
        print(f"{CONSOLE.prefix}: error: {getattr(err, 'where', err)}", file=sys.stderr)
        return 1
    except SmcpinError as err:
        print(f"{CONSOLE.prefix}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that could not be written after all (disk full, ...)
        print(f"{CONSOLE.prefix}: error: {err.strerror or err}: {err.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{CONSOLE.prefix}: interrupted", file=sys.stderr)
        return 130


def _reader_gone() -> int:
    """The standard output's reader closed it (``smcpin robots | head -1``): end quietly,
    with the status of a program ended by SIGPIPE; what is still buffered goes nowhere."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (captured)
        pass
    return 128 + 13


def _robots(args: argparse.Namespace) -> int:
    from smcpin.robots import list_robots

    robots = list_robots()
    width = max(map(len, robots))
    for name, description in robots.items():
        say(f"{name:<{width}}  {description}")
    return 0


def _controllers(args: argparse.Namespace) -> int:
    from smcpin.controllers import list_controllers

    ctrls = list_controllers()
    width = max(map(len, ctrls))
    for name, description in ctrls.items():
        say(f"{name:<{width}}  {description}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from smcpin.controllers import make_controller
    from smcpin.plant import PlantOptions
    from smcpin.result import write_json
    from smcpin.robots import link_joints, load_robot
    from smcpin.simulate import DEFAULT_DURATION, default_duration, reference_from_text, simulate
    from smcpin.uncertainty import ModelError, Uncertainty, parse_payload

    locks = None
    if args.lock_joints is not None:
        locks = [] if args.lock_joints.strip().lower() == "none" else [j for j in args.lock_joints.split(",") if j]
    chain = None
    if args.chain is not None:
        base, _, tip = args.chain.partition(":")
        if not base or not tip:
            raise InputError(f"--chain {args.chain!r}: expected BASE:TIP, two frame names")
        chain = (base, tip)
    shown = args.html is not None or args.play
    with warnings.catch_warnings():
        if shown:  # said below, as the error it is for a recording
            warnings.simplefilter("ignore", GeometryWarning)
        robot = load_robot(
            args.robot,
            lock_joints=locks,
            package_dirs=args.package_dir,
            chain=chain,
            end_effector=args.end_effector,
            mimic=True if args.mimic else None,
        )
    if shown and robot.geometry_error:
        option = "--html" if args.html is not None else "--play"
        raise InputError(f"{option}: {robot.geometry_error}; give the mesh folders with --package-dir")
    from smcpin.controllers import find
    from smcpin.controllers.base import text_gains

    cls = find(args.controller)
    params = _key_values(args.gain, "gain", text_gains(cls.Params))
    if args.output is not None:
        if "output" not in {f.name for f in dataclasses.fields(cls.Params)}:
            raise InputError(f"controller {args.controller!r} tracks the joints only: it takes no --output")
        params["output"] = args.output
    controller = make_controller(args.controller, gains=args.gains, **params)
    if args.random_error is not None:
        error = ModelError.random(args.random_error, len(link_joints(robot.model)), seed=args.seed)
    else:
        error = ModelError(mass=args.mass_error, length=args.length_error)
    uncertainty = Uncertainty(payloads=tuple(parse_payload(p) for p in args.payload), model_error=error)
    options = PlantOptions(
        integrator=args.integrator,
        sim_dt=args.sim_dt,
        saturate=not args.no_saturation,
        noise_q=args.noise_q,
        noise_v=args.noise_v,
        seed=args.seed,
    )
    _writable(args.json, "--json")
    _writable(args.save, "--save")
    _writable(args.html, "--html")
    _distinct_outputs(("--json", args.json), ("--save", args.save), ("--html", args.html))
    if args.play:
        from smcpin.viewer import check_host

        check_host(args.host)  # before the run, not after it
    reference = None
    if args.reference is not None:
        reference = reference_from_text(args.reference, robot, controller.output, args.duration or DEFAULT_DURATION)
    period = args.control_dt if args.control_dt is not None else controller.default_control_dt
    duration = args.duration if args.duration is not None else default_duration(reference, period)
    n_steps = duration / period if period > 0 else 0
    load = None
    if args.load is not None:
        from smcpin.loads import parse_load

        load = parse_load(args.load)
    progress = args.progress if args.progress is not None else (CONSOLE.shows_progress and n_steps >= 20000)
    try:
        result = simulate(
            robot,
            controller,
            reference,
            duration=args.duration,
            control_dt=args.control_dt,
            uncertainty=uncertainty,
            plant=options,
            delay=args.delay,
            settle=args.settle,
            q0=args.q0,
            progress=progress,
            actuator=args.actuator,
            motors=args.motors,
            load=load,
            bounds=_bounds(args.bound),
        )
    except (SimulationDiverged, SimulationError) as err:
        partial = getattr(err, "result", None)
        if partial is not None and len(partial.time) > 0:
            if args.save:
                partial.save(args.save)
                CONSOLE.note(f"partial result ({len(partial.time)} samples) saved to {args.save}")
            if args.html:
                from smcpin.viewer import record_html

                path, size = record_html(partial, args.html)
                CONSOLE.note(f"partial recording ({len(partial.time)} samples) written to {path} ({size / 1e6:.1f} MB)")
            if args.json:  # last: its metrics include the law's own, which may fail
                run = partial.to_json_run(partial.controller)
                run["error"] = getattr(err, "where", str(err))
                write_json(args.json, [run])
                CONSOLE.note(f"partial metrics written to {args.json}")
        raise
    # the result first, then what needs its metrics (the law's own metrics may fail: the run is kept)
    if args.save:
        path = result.save(args.save)
        say(f"saved {path} ({path.stat().st_size} bytes)")
    if args.html:
        from smcpin.viewer import record_html

        path, size = record_html(result, args.html)
        say(f"wrote {path} ({size / 1e6:.1f} MB): open it in a browser, no network needed")
    _print_table(result)
    if args.json:
        size = write_json(args.json, [result.to_json_run(result.controller)])
        _wrote(args.json, size)
    if args.play:
        _serve(result, host=args.host, speed=1.0, start=0.0, once=False)
    return 0


def _serve(
    result: Any,
    *,
    host: str,
    speed: float,
    start: float,
    once: bool,
    zmq_url: str | None = None,
    labels: list[str] | None = None,
) -> None:
    """Play in the browser; our server is stopped on the way out, Ctrl-C included."""
    from smcpin.viewer import MeshcatServer, Player, check_playback, robots_of

    runs = result if isinstance(result, list) else [result]
    robots = robots_of(runs)  # what cannot be shown is said before a server starts
    check_playback(speed, start, max(float(r.time[-1]) for r in runs))
    server = None if zmq_url else MeshcatServer(host).start()
    try:
        player = Player(result, labels, server=server, zmq_url=zmq_url, robots=robots)
        try:
            say(f"meshcat viewer: {player.url}" + ("" if once else "  (looping; Ctrl-C to stop)"), flush=True)
            if not once:
                time.sleep(1.0)  # give a browser that is already open a moment to connect
            player.play(speed=speed, start=start, loop=not once)
        finally:  # Ctrl-C included: a socket left with a request in flight would hold the exit
            player.close()
    finally:
        if server is not None:
            server.stop()


def _play(args: argparse.Namespace) -> int:
    from smcpin.result import load_result
    from smcpin.viewer import check_host

    if not args.zmq_url:  # a server of ours will listen there
        check_host(args.host)
    result = load_result(args.result)
    _serve(result, host=args.host, speed=args.speed, start=args.start, once=args.once, zmq_url=args.zmq_url)
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from smcpin.experiments import experiment
    from smcpin.result import write_json

    module = experiment(args.experiment)
    # every input and output is checked before the runs, which take a while
    out = _writable_folder(Path(args.out or f"{args.experiment}-results"))
    _writable(args.json, "--json")
    if args.html == "-":
        _writable(args.html, "--html")  # refused: only --json writes to the standard output
    html = None if args.html is None else Path(args.html or out / f"{args.experiment}.html")
    if html is not None and html.is_dir():
        raise InputError(f"--html {html} is a folder, expected an .html file name")
    if html is not None and os.path.realpath(html.parent) != os.path.realpath(out):
        _writable(str(html), "--html")
    _distinct_outputs(("--json", args.json), ("--html", None if html is None else str(html)))
    if args.play is not None:
        from smcpin.viewer import check_host

        check_host(args.host)
    if args.robot:
        from smcpin.robots import load_robot

        joints = load_robot(args.robot).nv
        need = getattr(module, "JOINTS", None)
        if need is not None and joints != need:
            raise InputError(
                f"reproduce {args.experiment} runs the paper's {need}-joint experiment: --robot {args.robot} has "
                f"{joints} joints (use a {need}-joint arm)"
            )
    if args.play is not None and hasattr(module, "run_ids"):
        known = module.run_ids()
        if args.play not in known and not any(i.endswith("/" + args.play) for i in known):
            raise InputError(f"--play {args.play!r}: expected a run id ({', '.join(known)}) or a case")
    if args.error is not None and args.experiment != "lee1991":
        raise InputError(f"--error applies to lee1991 only; {args.experiment} uses the paper's own uncertainty")
    options: dict[str, Any] = (
        {"error": 0.1 if args.error is None else args.error} if args.experiment == "lee1991" else {}
    )
    if args.robot:
        options["robot"] = args.robot
    if args.control_dt is not None:
        from smcpin._validate import finite_float

        options["control_dt"] = finite_float("--control-dt", args.control_dt, positive=True)
    start = time.perf_counter()
    total = len(module.run_ids()) if hasattr(module, "run_ids") else None
    with CONSOLE.bar(total, "run", f"reproduce {args.experiment}") as bar:
        rep = module.run(progress=bar.step, **options)
    elapsed = time.perf_counter() - start
    if args.play is not None and args.play not in rep.runs and not any(i.endswith("/" + args.play) for i in rep.runs):
        raise InputError(f"--play {args.play!r}: expected a run id ({', '.join(rep.runs)}) or a case")
    say(module.table(rep))
    say()
    failed = 0
    for what, ok, detail in module.checks(rep):
        failed += not ok
        say(f"[{'ok' if ok else 'FAILS'}] {what}: {detail}")
        if not ok and CONSOLE.quiet:  # why the status is 1, even when quiet
            print(f"{CONSOLE.prefix}: [FAILS] {what}: {detail}", file=sys.stderr)
    say()
    say(f"{len(rep.runs)} runs in {elapsed:.2f} s")
    runs_dir = make_folder(make_folder(out) / "runs")
    for run_id, result in rep.runs.items():
        result.save(runs_dir / f"{run_id.replace('/', '_')}.npz")
    say(f"saved the runs in {runs_dir}")
    if not args.no_figures:
        files = module.figures(rep, out)
        say(f"wrote {len(files)} figures in {out}")
    if args.json:
        docs = []
        for run_id, result in rep.runs.items():
            doc = result.to_json_run(run_id)
            if "case" in result.settings:
                doc["case"] = result.settings["case"]
            docs.append(doc)
        size = write_json(args.json, docs)
        _wrote(args.json, size)
    if html is not None:
        path, size = module.recording(rep, html)
        say(f"wrote {path} ({size / 1e6:.1f} MB): open it in a browser, no network needed")
    if args.play is not None:
        ids = [args.play] if args.play in rep.runs else [i for i in rep.runs if i.endswith("/" + args.play)]
        _serve(
            [rep.runs[i] for i in ids],
            host=args.host,
            speed=1.0,
            start=0.0,
            once=False,
            labels=[i.replace("/", "_") for i in ids],
        )
    return 1 if failed else 0


def _sweep_gains(
    items: Sequence[str], controllers: Sequence[str], what: str = "sweep", gain_set: str | None = None
) -> dict[str, dict[str, Any]]:
    """``--gain K=V`` for every controller, ``--gain CONTROLLER.K=V`` for one, over the named
    gain set ``--gains SET`` of every controller."""
    from smcpin.controllers import find
    from smcpin.controllers.base import text_gains

    gains: dict[str, dict[str, Any]] = {c: {"gains": gain_set} for c in controllers} if gain_set else {}
    texts = {c: text_gains(find(c).Params) for c in controllers} if items else {}
    for item in items:
        key, sep, _ = item.partition("=")
        owner, dot, name = key.rpartition(".")
        targets = [owner] if dot else list(controllers)
        if dot and owner not in controllers:
            raise InputError(
                f"--gain {item}: {owner!r} is not a --controller of this {what} ({', '.join(controllers)})"
            )
        given = f"{name}={item.partition('=')[2]}" if sep else item
        for target in targets:
            gains.setdefault(target, {}).update(_key_values([given], "gain", texts[target]))
    return gains


def _sweep(args: argparse.Namespace) -> int:
    from smcpin import sweep
    from smcpin._io import write_text_atomic

    spec = sweep.SweepSpec(
        robot=args.robot,
        controllers=tuple(args.controller),
        payloads=sweep.parse_range(args.payload),
        mass_error=args.mass_error,
        length_error=args.length_error,
        friction=args.friction,
        samples=args.samples,
        seed=args.seed,
        duration=args.duration,
        control_dt=args.control_dt,
        batch=not args.no_batch,
        gains=_sweep_gains(args.gain, args.controller, gain_set=args.gains),
        reference=args.reference,
    )
    sweep.cached_robot(spec.robot)  # a bad robot name fails here, before any worker starts
    _writable(args.json, "--json")
    # the default folder is named by the arguments and by the contents of the files they name
    out = _writable_folder(Path(args.out or f"sweep-{Path(spec.robot).stem}-{sweep.digest(spec)}"))
    _outside_folder(args.json, "--json", out)
    if out.is_dir():  # (a link there to an input would replace it)
        _writable(str(out / sweep.FIGURE), "the sweep's figure")
    try:
        with CONSOLE.bar(len(spec.jobs()), "sample", "sweep") as bar:
            result = sweep.run(
                spec,
                folder=out,
                workers=args.workers,
                scheduler=args.scheduler,
                progress=bar.done,
                threads=args.threads,
            )
    except KeyboardInterrupt:
        CONSOLE.note(f"{CONSOLE.prefix}: interrupted; the finished samples are in {out}: the same command resumes")
        raise
    if result.skipped:
        say(f"resumed: {result.skipped} samples were already in {out}")
    say(result.table())
    figure = result.figure(out / sweep.FIGURE)
    say(f"samples in {out / sweep.JOURNAL}; figure {figure}")
    if args.json:
        size = write_text_atomic(args.json, strict_json(result.to_json(), indent=1))
        _wrote(args.json, size)
    return 0


def _bench(args: argparse.Namespace) -> int:
    from smcpin import bench
    from smcpin._io import write_text_atomic

    _writable(args.json, "--json")
    if args.peers:
        from smcpin.peers import PeerUnavailable, import_mujoco

        try:
            import_mujoco()
        except PeerUnavailable as err:  # said up front: the rest of the bench takes minutes
            CONSOLE.note(f"{CONSOLE.prefix}: warning: {err}; the rest of the bench runs")
    with CONSOLE.bar(None, "step", "bench") as bar:
        report = bench.run(quick=args.quick, progress=bar.step, peers=args.peers)
    say(bench.table(report))
    if args.json:
        size = write_text_atomic(args.json, strict_json(report, indent=2))
        _wrote(args.json, size)
    failures = bench.peer_failures(report)
    for line in failures:  # the timing ran; the comparison with MuJoCo did not hold
        print(f"{CONSOLE.prefix}: error: MuJoCo check failed: {line}", file=sys.stderr)
    return 1 if failures else 0


def _matrix(args: argparse.Namespace) -> int:
    from smcpin import matrix

    _writable(args.json, "--json")
    _writable(args.png, "--png")
    _distinct_outputs(("--json", args.json), ("--png", args.png))
    scenario = matrix.scenario(args.scenario)
    if args.undeclared:
        scenario = dataclasses.replace(scenario, declare=False)

    from smcpin.controllers import REGISTRY

    controllers = args.controller or list(REGISTRY)
    gains = _sweep_gains(args.gain, controllers, "matrix", gain_set=args.gains)
    count = args.random if args.random is not None else (0 if args.robot else matrix.DEFAULT_RANDOM)
    robots = [*(args.robot or matrix.DEFAULT_ROBOTS), *matrix.random_robots(count, args.seed)]
    arms = args.arms
    if arms is None and args.json and args.json != "-" and count:
        arms = str(Path(args.json).with_name(Path(args.json).stem + "-arms"))
    if arms is not None and count:
        _writable_folder(Path(arms), "--arms")
    with CONSOLE.bar(len(robots) * len(controllers), "cell", "matrix") as bar:
        report = matrix.run(
            robots,
            controllers,
            scenario,
            gains=gains,
            workers=args.workers,
            progress=bar.done,
        )
    say(matrix.table(report))
    if arms is not None and count:
        written = matrix.write_arms(robots, arms)
        say(f"wrote {len(written)} random arms' URDFs to {arms} (replay a cell: smcpin simulate --robot random-SEED)")
    if args.json:
        path = matrix.write_json(report, args.json)
        _wrote(args.json, None if args.json == "-" else path.stat().st_size)
    if args.png:
        path = matrix.heat_map(report, args.png)
        say(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from smcpin._io import same_file
    from smcpin.plotting import plot_result
    from smcpin.result import load_result

    result = load_result(args.result)
    out = Path(args.out)
    if out.is_dir():  # a figure's name in it may be a link to the result itself
        for entry in out.iterdir():
            if entry.suffix == ".png" and same_file(entry, args.result):
                raise InputError(f"--out {out} holds {entry.name}, which is the result file this command reads")
    for path in plot_result(result, out):
        say(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


def _print_table(result: Any) -> None:
    settings = result.settings
    metrics = result.metrics()
    names = settings["output"]["names"]
    say(
        f"robot {result.robot}  controller {result.controller}  duration {result.duration:g} s  "
        f"steps {result.timing['steps']}  loop {result.timing['loop_s']:.3f} s "
        f"({1e6 * result.timing['loop_s'] / max(result.timing['steps'], 1):.1f} us/step)"
    )
    rows = [(f"{key} [{result.metric_unit(key)}]", values) for key, values in metrics.items()]
    units = result.channel_units()
    if "rad" in units:  # the angles' errors in degrees too ("-" for a prismatic joint's)
        rows.append(
            (
                "error_max [deg]",
                [math.degrees(e) if u == "rad" else None for e, u in zip(metrics["error_max"], units, strict=True)],
            )
        )
    width = max(len(k) for k, _ in rows) + 2
    # a block of rows under each header: the output's channels, then the joints (the
    # command of a task-space law), then any other width
    joints = list(settings["robot"].get("joints") or [])
    blocks: dict[tuple[str, ...], list[tuple[str, Any]]] = {}
    for label, values in rows:
        size, per_joint = len(values), label.startswith(("control_", "torque_"))  # the command's: the joints'
        header = joints if (per_joint or size != len(names)) and size == len(joints) else names
        blocks.setdefault(tuple(header if len(header) == size else [f"[{k}]" for k in range(size)]), []).append(
            (label, values)
        )
    for header, block in blocks.items():
        col = max(12, *(len(n) + 2 for n in header))
        say(f"{'metric':<{width}}" + "".join(f"{n:>{col}}" for n in header))
        for label, values in block:
            cells = "".join(
                f"{'-':>{col}}" if v is None else f"{v:>{col}.4g}" if math.isfinite(v) else f"{'nan':>{col}}"
                for v in values
            )
            say(f"{label:<{width}}{cells}")
    say(_certificate_line(result.certificate()))


def _certificate_line(certificate: dict[str, Any]) -> str:
    """The run's certificate in one line: its bound, why it is void, or that there is none."""
    if certificate["status"] == "certified":
        return f"certificate: certified, error within {certificate['error_bound']:.3g} (every premise held)"
    if certificate["status"] == "void":
        return f"certificate: void, no error bound ({certificate['why']})"
    return "certificate: none (the law's design gives no error bound)"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
