"""Ctrl-C and SIGTERM as a stop request that cannot be lost.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the main thread happens to be;
raised inside a finalizer or a library's broad ``except`` it is swallowed, and the run goes on
as if nothing had been asked. The handlers installed here also record the request, and the
harness calls :func:`check` at its safe points (after each stored chunk, before the result is
swapped in), so a swallowed interrupt still stops the run there. Inside :func:`deferred` (the
swap of a finished result into the output directory) a signal is only recorded, and acted on
when the block ends: the directory is never left half old, half new.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

_requested = False
_deferring = 0


def _on_signal(signum: int, frame: object) -> None:
    global _requested
    _requested = True
    if not _deferring:
        raise KeyboardInterrupt


def check() -> None:
    """Raise KeyboardInterrupt if a stop was asked for (and not yet acted on by a raise that
    reached its handler)."""
    if _requested and not _deferring:
        raise KeyboardInterrupt


def requested() -> bool:
    """Whether a stop was asked for since :func:`install`: an error raised meanwhile may be a
    library's wrapping of the KeyboardInterrupt (pydantic's serializers turn one into a
    ``PydanticSerializationError``)."""
    return _requested


@contextmanager
def deferred() -> Iterator[None]:
    """A block that a signal does not break into; a stop asked for meanwhile is raised at its
    end."""
    global _deferring
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1
    check()


def install() -> Callable[[], None]:
    """Handle SIGINT (unless the process was started with it ignored, as ``nohup`` and
    background jobs are) and SIGTERM; return the function that puts the previous handlers back.
    From a thread other than the main one nothing is installed."""
    global _requested
    _requested = False
    previous: dict[int, Any] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        old = signal.getsignal(sig)
        if sig == signal.SIGINT and old is signal.SIG_IGN:
            continue
        try:
            signal.signal(sig, _on_signal)
        except ValueError:  # not the main thread
            return lambda: None
        previous[sig] = old

    def restore() -> None:
        for sig, old in previous.items():
            signal.signal(sig, old)

    return restore
