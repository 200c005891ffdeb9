"""File writes that never destroy what a path points at, and JSON reads that fail in one line.

A regular file (or a new one) is written atomically: a temporary file in the target's
folder, then one rename, so a reader never sees half a file. A symlink is written through
to the file it points at (the link stays a link); a device or a FIFO (``/dev/null``,
``/dev/stdout`` on a pipe, a named pipe) is written directly, since renaming a file over it
would replace the device; a folder or a socket is refused. The path ``-`` is the standard
output (the command line's convention).

What smcpin writes as JSON (``--json``, a sweep's journal, a matrix report) is strict
JSON, which any parser reads (JavaScript's ``JSON.parse`` refuses ``NaN`` and ``Infinity``):
a figure that is not finite is written as ``null`` (:func:`strict_json`), and read back as
NaN where a number was (:func:`nan_for_null`).

A JSON file (a motor table, a sweep's description and journal, a result's metadata) is
read by :func:`read_json` / :func:`parse_json`: an unreadable, oversized, non-UTF-8,
malformed or too deeply nested file is one :class:`~smcpin.errors.InputError`, never a
traceback. What the parsed value must hold is checked by each file kind's reader.
"""

from __future__ import annotations

import contextlib
import json
import math
import numbers
import os
import stat
import sys
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from smcpin.errors import InputError


def output_target(path: str | os.PathLike[str], label: str) -> tuple[bool, Path, os.stat_result | None]:
    """How an output ``path`` is written: ``(in_place, target, info)``. ``in_place`` for a
    device or a pipe (written as it is); else ``target`` is the regular file to replace
    atomically (a symlink's target) and ``info`` its status (None for a new file). A folder,
    a socket or a missing folder is refused, the message starting with ``label``."""
    given = Path(path)
    if str(path) == "-":  # the standard output
        return True, given, None
    try:
        info: os.stat_result | None = os.stat(given)  # through symlinks: what the path points at
    except (FileNotFoundError, NotADirectoryError):
        info = None
    except OSError as err:
        raise InputError(f"{label}: {err.strerror or err}") from None
    if info is not None and not stat.S_ISREG(info.st_mode):
        if stat.S_ISDIR(info.st_mode):
            raise InputError(f"{label} is a folder, expected a file name")
        if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) or stat.S_ISFIFO(info.st_mode):
            return True, given, info
        raise InputError(f"{label} is neither a file, a device nor a pipe")
    # a symlink (to a file, or dangling) is written through to its target: the link stays
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{label}: {missing_folder(folder)}")
    return False, target, info


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success rename it over ``path``.

    On any error the temporary file is removed and ``path`` is left as it was, so a reader
    never sees a half-written file.
    """
    given = Path(path)
    if str(path) == "-":  # the standard output, as it is (never closed here)
        out = sys.stdout.buffer if "b" in mode else sys.stdout
        yield out
        out.flush()
        return
    in_place, target, info = output_target(given, str(given))
    if in_place:  # a device or a pipe: written in place, never replaced
        try:
            with open(given, mode) as fh:
                yield fh
        except OSError as err:  # (a full device: named by the output, not left unnamed)
            raise _named(err, given) from None
        return
    folder = target.parent if str(target.parent) else Path(".")
    try:  # the temporary name is never longer than a name the folder allows for the file
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name[:200]}.", suffix=".tmp", dir=folder)
    except OSError as err:  # named by the file asked for, not by the temporary one
        raise OSError(err.errno, err.strerror, str(given)) from None
    umask = os.umask(0)
    os.umask(umask)
    # an existing file keeps its permissions; a new one gets what open() would have given
    os.chmod(tmp, stat.S_IMODE(info.st_mode) if info is not None else 0o666 & ~umask)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as err:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(err, OSError) and err.filename in (None, tmp):  # a full disk: named by the output
            raise _named(err, given) from None
        raise


def _named(err: OSError, path: Path) -> OSError:
    """``err`` naming the output ``path`` (a write's error names no file, or the temporary one)."""
    return OSError(err.errno, err.strerror or str(err), str(path))


def cannot_create_in(folder: str | os.PathLike[str]) -> str:
    """Why no file can be made in ``folder`` ("" when one can): a file is made there and
    removed at once, which finds what permission bits do not (a read-only or a virtual file
    system such as ``/proc``, a full quota)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            return ""
    except OSError as err:
        return err.strerror or type(err).__name__


def sha256_of(path: str | os.PathLike[str]) -> str:
    """The sha256 of a file's contents (a fingerprint: did the file change since?), or one
    :class:`InputError` where it cannot be read."""
    import hashlib

    try:
        with open(path, "rb") as fh:
            return hashlib.file_digest(fh, "sha256").hexdigest()
    except OSError as err:
        raise InputError(f"cannot read {path} to fingerprint it: {err.strerror or err}") from None


def same_file(a: str | os.PathLike[str] | None, b: str | os.PathLike[str] | None) -> bool:
    """Two output paths that name the same file (through symlinks and relative paths; ``-``,
    the standard output, is one file)."""
    if a is None or b is None:
        return False
    if "-" in (str(a), str(b)):
        return str(a) == str(b)
    return os.path.realpath(a) == os.path.realpath(b)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> int:
    """Write ``text`` to ``path`` atomically and return the number of bytes written."""
    data = text.encode("utf-8")
    with atomic_write(path, "wb") as fh:
        fh.write(data)
    return len(data)


def make_folder(path: str | os.PathLike[str]) -> Path:
    """Create a folder (not its parents: a typo in a path should not build a tree)."""
    folder = Path(path)
    refuse_non_folder(folder, str(folder))
    parent = folder.parent if str(folder.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"cannot create {folder}: {missing_folder(parent)}")
    folder.mkdir(exist_ok=True)
    return folder


def refuse_non_folder(folder: Path, label: str) -> None:
    """Refuse, in one line starting with ``label``, a path given for a folder that is a file
    or a link to nothing (a new folder, not there yet, passes)."""
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{label} is a file, expected a folder")
    if folder.is_symlink() and not folder.exists():
        raise InputError(f"{label} is a link to nothing (its target is missing, or a loop), expected a folder")


def missing_folder(folder: Path) -> str:
    """Why ``folder``, which is not a folder, cannot take a file: it is a file, a link to
    nothing, or it does not exist."""
    if folder.exists():
        return f"{folder} is a file, not a folder"
    if folder.is_symlink():
        return f"{folder} is a link to nothing (its target is missing, or a loop)"
    return f"folder {folder} does not exist"


def plain_json(x: Any) -> Any:
    """``x`` as plain JSON values, value by value: mappings, lists, tuples and arrays as
    dicts and lists, numbers as ints and floats, and a float that is not finite (NaN, an
    infinity) as None, so that the JSON written is strict; text keeps its words ("NaN")."""
    if isinstance(x, dict):
        return {k: plain_json(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return plain_json(x.tolist())
    if isinstance(x, list | tuple):
        return [plain_json(v) for v in x]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, str) or x is None:
        return x
    if isinstance(x, numbers.Integral):
        return int(x)
    if isinstance(x, numbers.Real):
        return float(x) if math.isfinite(x) else None
    return x


def json_default(x: Any) -> Any:
    """What ``json.dumps`` writes for the values a run's records hold besides plain ones
    (``default=``): arrays and NumPy numbers as lists and numbers, paths as text."""
    if isinstance(x, np.ndarray | np.generic):
        return np.asarray(x).tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"cannot serialise {type(x).__name__}")


def strict_json(x: Any, **options: Any) -> str:
    """``x`` as strict JSON text (:func:`plain_json`: a figure that is not finite is null);
    ``options`` as for :func:`json.dumps`."""
    return json.dumps(plain_json(x), allow_nan=False, **options)


def nan_for_null(row: dict[str, Any], numbers_only: Any = None) -> dict[str, Any]:
    """A row read back from strict JSON: a null where a number was (a field's value, or an
    item of a list of numbers) as NaN again, so that what reads it (a sweep's resume and
    table) sees what was written. ``numbers_only``: the fields to restore (default: every
    field, for a row whose fields are all numbers, text or lists of numbers)."""
    out = dict(row)
    for key, value in row.items():
        if numbers_only is not None and key not in numbers_only:
            continue
        if value is None:
            out[key] = math.nan
        elif isinstance(value, list) and any(v is None for v in value):
            out[key] = [math.nan if v is None else v for v in value]
    return out


#: the largest JSON file read (a motor table or a sweep description is a few kB)
MAX_JSON_BYTES = 64 * 2**20


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """The JSON value in file ``path``, a ``what`` (e.g. "motor table"): one line of
    error for a missing, unreadable, oversized, non-UTF-8 or malformed file."""
    p = Path(path)
    try:
        info = os.stat(p)
        if not stat.S_ISREG(info.st_mode):  # a device or a pipe may never end (/dev/zero)
            raise InputError(f"{what} {p} is not a regular file")
        size = info.st_size
        if size > MAX_JSON_BYTES:
            top = MAX_JSON_BYTES >> 20
            raise InputError(f"{what} {p} is {size / 2**20:.0f} MiB, above the {top} MiB a JSON file may be")
        data = p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} not found: {p}") from None
    except OSError as err:
        raise InputError(f"cannot read {what} {p}: {err.strerror or err}") from None
    return parse_json(data, f"{what} {p}")


def shown_file(text: str) -> str:
    """A file of the user's as a report names it: its file name, not the folders it lies in
    (``/home/ana/arms/arm.urdf`` -> ``arm.urdf``); a name that is no path is as given."""
    if not isinstance(text, str) or not any(sep and sep in text for sep in (os.sep, os.altsep)):
        return text
    return Path(text).name


def shown_reference(text: str | None) -> str | None:
    """A reference's text form as a report gives it: a file it reads by the file's name."""
    import shlex

    from smcpin.references import reference_file

    if not isinstance(text, str) or reference_file(text) is None:
        return text
    parts = shlex.split(text)
    return shlex.join([shown_file(parts[0]), *parts[1:]])


def parse_json(data: bytes | str, where: str, *, strict: bool = False) -> Any:
    """``data`` parsed as JSON; ``where`` names it in the one-line error. ``strict``: as
    smcpin writes it now (:func:`strict_json`), without the tokens NaN and Infinity and
    without a number beyond the floats (``1e999``, which Python reads as infinity)."""
    try:
        text = data.decode("utf-8") if isinstance(data, bytes) else data
    except UnicodeDecodeError:
        raise InputError(f"{where} is not UTF-8 text (JSON was expected)") from None
    try:
        if strict:
            return json.loads(text, parse_constant=_not_strict, parse_float=_finite_float)
        return json.loads(text)
    except RecursionError:
        raise InputError(f"{where} is not readable: its JSON is nested too deeply") from None
    except ValueError as err:  # also integers of more digits than Python converts
        raise InputError(f"{where} is not valid JSON: {str(err)[:120]}") from None


def _not_strict(token: str) -> Any:
    raise ValueError(f"{token} is not JSON (a figure that is not finite is written as null)")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text[:40]} is beyond the floats")
    return value


def array_headers(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype[Any]]]:
    """Shape and dtype of every array of an ``.npz``, read from the headers alone (so that a
    small file that claims a huge array is refused before anything is decompressed)."""
    out = {}
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if info.flag_bits & 0x1:  # (zipfile would raise RuntimeError: a password is asked for)
                raise zipfile.BadZipFile(f"{info.filename} is encrypted")
            if info.compress_type not in _ZIP_METHODS:  # (zipfile would raise NotImplementedError)
                raise zipfile.BadZipFile(f"{info.filename} is compressed by method {info.compress_type}")
            with archive.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                shape, _, dtype = read(fh)
            out[info.filename.removesuffix(".npy")] = (tuple(shape), dtype)
    return out


#: what an ``.npz`` that cannot be read raises on the way: a truncated or foreign archive
#: (an encrypted member, or one compressed by a method Python lacks, is refused as such by
#: :func:`array_headers`), damaged compressed data (zlib.error)
_NPZ_ERRORS = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error)
#: the compression methods Python's zipfile reads
_ZIP_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA)


def read_npz(
    path: Path, unreadable: str, check: Callable[[dict[str, tuple[tuple[int, ...], np.dtype[Any]]]], None]
) -> dict[str, Any]:
    """Every array of the ``.npz`` at ``path``, read once ``check`` has passed their headers
    (:func:`array_headers`: shapes and dtypes, nothing decompressed) and never unpickled; a
    file that cannot be read as one is ``InputError(unreadable)``."""
    try:
        headers = array_headers(path)
    except _NPZ_ERRORS:
        raise InputError(unreadable) from None
    check(headers)
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: np.array(data[key]) for key in data.files}
    except _NPZ_ERRORS:
        raise InputError(unreadable) from None
