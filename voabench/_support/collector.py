"""The garbage collector kept out of a command's start-up.

Imports, the config and the kernels' warm-up allocate objects that live until the command
ends; the collections their allocations trigger find nothing to free, and took about a tenth
of a command's start-up (full collections over a heap that only grows). :func:`paused` turns
the collector off for such a block. In the ``voabench`` program (:func:`for_command`), it then
moves what exists to the permanent generation (:func:`gc.freeze`), so that later collections do
not walk it either (nor, in the processes forked later, copy its pages by walking it): the
process ends with the command. A program that calls voabench's functions keeps its collector
as it was, only paused for those blocks: a freeze there would keep for good any cycle that was
garbage at that moment. The runs and everything after them collect as usual.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

_freeze = False


def for_command() -> None:
    """This process is the ``voabench`` program: it ends when its command does, so what its
    start-up made may be frozen after each :func:`paused` block."""
    global _freeze
    _freeze = True


@contextlib.contextmanager
def paused() -> Iterator[None]:
    """The block without automatic garbage collection; after it (in the ``voabench`` program,
    :func:`for_command`) what exists is frozen, and the collector is back as it was (a block
    inside another stays paused). With numba's cache empty the block runs as usual: the first
    run compiles the kernels (at import too), and numba's compiler makes garbage cycles by the
    million (with the collector off, ``run quick``'s first run took 0.9 GB instead of 0.6)."""
    from voabench._support import numba_cache

    if numba_cache.is_empty():
        yield
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if _freeze:
            gc.freeze()
        if enabled:
            gc.enable()
