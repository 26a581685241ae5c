"""The garbage collector kept out of a command's start-up.

Imports, the config and the kernels' warm-up allocate objects that live until the command
ends; the collections their allocations trigger find nothing to free, and took about a tenth
of a command's start-up (full collections over a heap that only grows). :func:`paused` turns
the collector off for such a block and then moves what exists to the permanent generation
(:func:`gc.freeze`), so that later collections do not walk it either (nor, in the processes
forked later, copy its pages by walking it); the runs and everything after them collect as
usual.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator


@contextlib.contextmanager
def paused() -> Iterator[None]:
    """The block without automatic garbage collection; after it, what exists is frozen
    (:func:`gc.freeze`) and the collector is back as it was (a block inside another stays
    paused)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()
