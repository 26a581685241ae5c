"""The errors voabench raises on purpose: one root, each kind with its exit code and one line.

Every class derives from :class:`VoabenchError`, so a Python user can write ``except
VoabenchError``; those that code catches as ``ValueError`` or ``ImportError`` keep that base
too. The command line turns an error into ``<prefix><message>`` on stderr and its
:attr:`~VoabenchError.exit_code` (2: the input was wrong and nothing was done; 1: the work
failed or was interrupted), in one place (:func:`voabench.cli.main`).
"""

from __future__ import annotations

import reprlib
from collections.abc import Iterable
from typing import Any

EXIT_ERROR = 1
EXIT_USAGE = 2


#: a value that aliases expand to gigabytes is never formatted in full
MAX_SHOWN = 200

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlong = 4, 40
_REPR.maxstring = _REPR.maxother = MAX_SHOWN


def short(value: Any) -> str:
    """``repr(value)`` cut short (reprlib, then at :data:`MAX_SHOWN` characters)."""
    text = _REPR.repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


class VoabenchError(Exception):
    """Base of every error voabench raises on purpose."""

    #: the command line's exit code for this error
    exit_code: int = EXIT_ERROR
    #: what the command line prints before the message
    prefix: str = "error: "


class ConfigError(VoabenchError, ValueError):
    """A bad configuration: the message is one line naming the key or the file."""

    exit_code = EXIT_USAGE
    prefix = "config error: "


class UnknownName(ConfigError):
    """A name that is not registered: the message lists the known ones."""

    def __init__(self, kind: str, name: object, known: Iterable[str], where: str = "") -> None:
        self.kind, self.name, self.known = kind, name, sorted(known)
        lead = f"{where}: " if where else ""
        super().__init__(f"{lead}unknown {kind} {short(name)}; known: {', '.join(self.known)}")


class UsageError(VoabenchError):
    """Bad command-line arguments (exit 2)."""

    exit_code = EXIT_USAGE


class OutputRefused(VoabenchError, ValueError):
    """The output directory cannot be written (exit 2): not a voabench output, not a
    directory, a symbolic link on the way, or in use by another process."""

    exit_code = EXIT_USAGE

    def __init__(self, out: object, detail: str) -> None:
        super().__init__(f"--out {out}: {detail}")
        self.out, self.detail = out, detail


class DirectoryInUse(VoabenchError, ValueError):
    """Another process holds the output directory's lock (exit 2)."""

    exit_code = EXIT_USAGE


class ViewError(VoabenchError, ValueError):
    """A run cannot be replayed or reported from what the output directory holds (exit 2)."""

    exit_code = EXIT_USAGE


class MissingExtraError(VoabenchError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    exit_code = EXIT_USAGE


class Interrupted(VoabenchError, RuntimeError):
    """The run was interrupted (Ctrl-C, SIGTERM); finished runs are kept (exit 1)."""

    prefix = ""


class ClusterLost(VoabenchError, RuntimeError):
    """Chunks were lost to the cluster, not to their runs (the scheduler went away, a chunk
    kept killing its workers, a future was cancelled, no worker came): their runs are not
    stored, so ``--resume`` runs them again; every chunk already handed on stays written."""


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message ('' if it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else ""


def describe(exc: BaseException) -> str:
    """One line: the exception's type and the first line of its message."""
    text = first_line(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class ConformanceError(AssertionError):
    """A plugin that does not meet its contract (``voabench.testing``'s checks): the message
    names the check and the case. An ``AssertionError``, so a plugin author's test fails with it."""
