"""A forked helper process that must not outlive the command that started it."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

#: ``prctl`` option: the signal the calling process gets when its parent ends (Linux)
PR_SET_PDEATHSIG = 1


def can_fork() -> bool:
    """Whether this process may fork a helper or a worker (which then has its modules,
    plugins and kernels without loading them again): on Linux, with no other Python thread (a
    fork copies only the calling thread, and a lock another one held would stay locked)."""
    return sys.platform.startswith("linux") and threading.active_count() == 1


def die_with_parent(parent: int) -> None:
    """Have this process killed (SIGKILL) when its parent ``parent`` ends, and end now if it
    already has. A helper that writes into the command's output (the report host, the
    processes that draw) would otherwise go on writing after ``kill -9`` of the command,
    beside the next command that recovers the folder. Linux only (elsewhere nothing is done:
    helpers are not forked there)."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent ended before the request took hold
        os._exit(1)
