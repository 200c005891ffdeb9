"""What a command prints, and where: one place for the command line's shell conventions.

- A command's text (its tables and the lines that say what it wrote) goes to standard
  output; when its JSON goes there (``--json -``) the text goes to standard error instead,
  so that the standard output is the JSON alone; ``--quiet`` drops the text.
- Progress bars (tqdm) are drawn on standard error, only when it is a terminal and the
  command is not quiet: nothing of them reaches a log or a pipe.
- Errors and warnings are one line each, on standard error, prefixed ``smcpin COMMAND:``.
"""

from __future__ import annotations

import sys
from typing import IO, Any


class Console:
    """The current command's output streams (configured once per command by ``main``)."""

    def __init__(self) -> None:
        self.command = ""
        self.quiet = False
        self.json_to_stdout = False

    def configure(self, command: str, *, quiet: bool = False, json_to_stdout: bool = False) -> None:
        self.command, self.quiet, self.json_to_stdout = command, quiet, json_to_stdout

    @property
    def prefix(self) -> str:
        """``smcpin COMMAND``, the start of every error and warning line."""
        return f"smcpin {self.command}" if self.command else "smcpin"

    def text_stream(self) -> IO[str] | None:
        """Where the command's text goes (None: nowhere, when quiet)."""
        if self.quiet:
            return None
        return sys.stderr if self.json_to_stdout else sys.stdout

    def say(self, *parts: Any, **kwargs: Any) -> None:
        """Print the command's text (a table, what was written) where it belongs."""
        stream = self.text_stream()
        if stream is not None:
            print(*parts, file=stream, **kwargs)

    def note(self, text: str) -> None:
        """A side remark (what was kept of a failed run, how to resume) on standard error,
        unless quiet."""
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)

    @property
    def shows_progress(self) -> bool:
        """Progress bars only on a terminal, and not when quiet."""
        return not self.quiet and _isatty(sys.stderr)

    def bar(self, total: int | None, unit: str, desc: str) -> Bar:
        """A progress bar of ``total`` ``unit``s (drawn only when :attr:`shows_progress`)."""
        return Bar(total, unit, desc) if self.shows_progress else Bar(None, unit, desc, drawn=False)


class Bar:
    """A tqdm bar on standard error, or nothing (``drawn=False``); callbacks for the
    commands' progress hooks: :meth:`done` (``done, total`` counts) and :meth:`step` (one
    more item, named)."""

    def __init__(self, total: int | None, unit: str, desc: str, *, drawn: bool = True) -> None:
        self._tqdm: Any = None
        if drawn:
            from tqdm import tqdm

            self._tqdm = tqdm(
                total=total, unit=unit, desc=desc, leave=False, file=sys.stderr, mininterval=0.25, unit_scale=True
            )

    def done(self, done: int, total: int) -> None:
        if self._tqdm is not None:
            self._tqdm.total = total
            self._tqdm.update(done - self._tqdm.n)

    def step(self, label: str) -> None:
        if self._tqdm is not None:
            self._tqdm.set_postfix_str(str(label)[:40], refresh=False)
            self._tqdm.update(1)

    def close(self) -> None:
        if self._tqdm is not None:
            self._tqdm.close()
            self._tqdm = None

    def __enter__(self) -> Bar:
        return self

    def __exit__(self, *_: Any) -> None:
        self.close()


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or replaced
        return False


#: the command line's console (``smcpin.cli.main`` configures it for each command)
CONSOLE = Console()
