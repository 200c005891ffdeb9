"""Child processes that end with the process that started them (Linux)."""

from __future__ import annotations

import ctypes
import os
import signal


def die_with_parent(parent: int | None = None) -> None:  # pragma: no cover - runs in a child process
    """Ask Linux to SIGTERM this process when its parent dies, even by SIGKILL
    (``prctl(PR_SET_PDEATHSIG)``); elsewhere, nothing (the parent's own cleanup ends it).
    With ``parent`` (the pid that started it), a child whose parent died before this ran
    (while it was starting) ends at once."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if parent is not None and os.getppid() != parent:
        os._exit(1)
