"""A process that gets the report step ready while the runs go, then writes the outputs.

The report step of a run imports matplotlib, scipy.stats and the reporting modules and loads
matplotlib's fonts (together about a second and a half), and then draws. None of that depends on
the runs, so :func:`report_host` forks a process before them that does it at once, beside the
runs, and then waits. When the runs are stored, :meth:`ReportHost.write_outputs` hands it the
output directory; it writes the reports and figures (drawing them in processes it forks,
which inherit what it loaded) and answers with what it wrote.

The host is a fork of the command taken before any run (so it has the command's plugins and
modules, and no thread). ``voabench run`` forks it as soon as the config is loaded, before it
imports the runs' own modules (pandas, numba, the harness): the host imports them too, on the
core the command's imports and warm-up leave free, instead of waiting for the runs to end
with the rest of its preparation. It ignores Ctrl-C and SIGTERM, which the command handles;
it ends when the command closes it or when the command is gone (its end of the pipe closes).
Where fork is not available or not safe (see :func:`voabench._support.parent.can_fork`), or
the host fails for any reason, the command writes the outputs itself, as it would without a
host: the files written are the same either way.
"""

from __future__ import annotations

import builtins
import contextlib
import multiprocessing
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

#: how the host writes an output directory: ``write(out, figures, page, study)`` returns the
#: report's path and the figures drawn (:func:`voabench.workflows.pipeline.write_outputs`)
Write = Callable[[Path, bool, "bool | None", Any], tuple[Path, list[Path]]]

#: seconds a closing command waits for its host to end before it kills it
CLOSE_TIMEOUT_S = 5.0

_current: ReportHost | None = None


def _prepare(study: bool, imports: Sequence[str] = ()) -> None:
    """Import the reporting stack (with scipy.stats for a ``study``'s statistics, and the
    modules named in ``imports``: the write's own, where the host was forked before it was
    imported) and draw a small figure with text (font lookup and glyph caches), so that the
    figures drawn later, and the processes forked to draw them, start warm."""
    import importlib
    import io

    from matplotlib.figure import Figure

    if study:
        import scipy.stats  # noqa: F401

    import voabench.reporting.html.report_html  # noqa: F401
    import voabench.reporting.study  # noqa: F401

    for name in imports:
        importlib.import_module(name)
    from voabench.reporting.drawing import DPI

    fig = Figure(figsize=(2.0, 1.5), dpi=DPI)
    ax = fig.add_subplot()
    ax.plot([0.0, 1.0], [0.0, 1.0], marker="o", label="warm-up")
    ax.set_xlabel("t [s]")
    ax.set_title("warm-up")
    fig.legend()
    fig.savefig(io.BytesIO(), format="png")
    fig.savefig(io.BytesIO(), format="svg")


@contextlib.contextmanager
def _idle_priority() -> Iterator[None]:
    """Run the block only on CPU time nothing else wants (Linux's ``SCHED_IDLE``; elsewhere
    as usual): the preparation must not slow the runs beside it, which may keep every core
    busy. The normal policy is back for what follows (the drawing the command waits on);
    a process without the privilege to take it back (``RLIMIT_NICE``) runs the block as
    usual."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_NICE)
        if os.geteuid() != 0 and soft != resource.RLIM_INFINITY and soft < 20:
            raise PermissionError("without the privilege to take the normal policy back")
        before = os.sched_getscheduler(0)
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, TypeError, OSError, ImportError):
        yield
        return
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, before, os.sched_param(0))


def _serve(
    conn: Connection,
    command_end: Connection,
    parent: int,
    study: bool,
    idle: bool,
    write: Write,
    imports: Sequence[str] = (),
) -> None:
    """The host's life: prepare, then ``write`` the outputs of each directory asked for. The
    command's end of the pipe, inherited, is closed first: the host sees the command go (end
    of file) only once no process holds that end."""
    import signal

    from voabench._support import collector
    from voabench._support.parent import die_with_parent

    die_with_parent(parent)  # never writing into the output after the command was killed
    command_end.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    with (
        _idle_priority() if idle else contextlib.nullcontext(),
        collector.paused(),
        contextlib.suppress(Exception),
    ):
        _prepare(study, imports)
    from voabench.reporting.study import study_tables

    studies: dict[str, Any] = {}
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):  # the command is gone
            return
        if message is None:
            return
        if message[0] == "study":  # no answer: what it made waits for the write
            _, out, figures = message
            try:
                studies[out] = study_tables(Path(out), figures)
            except Exception:  # noqa: BLE001 - the write computes them again, and says why
                studies.pop(out, None)
            continue
        _, out, figures, page = message
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                study = studies.pop(out, None)
                report, drawn = write(Path(out), figures, page, study)
            reply: tuple[Any, ...] = (
                "ok",
                str(report),
                [str(p) for p in drawn],
                [(str(w.message), w.category.__name__) for w in caught],
            )
        except BaseException as exc:  # noqa: BLE001 - said to the command, which writes again
            reply = ("failed", f"{type(exc).__name__}: {exc}")
        try:
            conn.send(reply)
        except (OSError, ValueError):
            return


class ReportHost:
    """The forked report process of one command (see the module's docstring)."""

    def __init__(
        self, write: Write, study: bool = False, idle: bool = False, imports: Sequence[str] = ()
    ) -> None:
        from voabench._support.parent import can_fork

        self._write = write
        self._conn: Connection | None = None
        self._proc: Any = None
        if not can_fork():
            return
        ours, theirs = multiprocessing.Pipe()
        proc = multiprocessing.get_context("fork").Process(  # not a daemon: it forks
            target=_serve,
            args=(theirs, ours, os.getpid(), study, idle, write, tuple(imports)),
            name="voabench-report",
        )
        try:
            proc.start()
        except OSError:  # no process to spare: the command writes its outputs itself
            ours.close()
            return
        finally:
            theirs.close()
        self._conn, self._proc = ours, proc

    def start_study(self, out: Path, figures: bool = True) -> None:
        """Have the host compute the statistics of the study in ``out`` (and start drawing its
        figures) now, while this process goes on; :meth:`write_outputs` of ``out`` then uses
        them."""
        if self._conn is not None:
            try:
                self._conn.send(("study", str(out), figures))
            except (OSError, ValueError):
                self.close()

    def write_outputs(
        self, out: Path, figures: bool = True, page: bool | None = None
    ) -> tuple[Path, list[Path]]:
        """The host's ``write`` of ``out``, by the host where it is there and answers, else in
        this process."""
        if self._conn is not None:
            try:
                self._conn.send(("write", str(out), figures, page))
                reply = self._conn.recv()
            except (EOFError, OSError):
                reply = ("failed", "the report process ended")
            if reply[0] == "ok":
                _, report, drawn, caught = reply
                for text, category in caught:
                    kind = getattr(builtins, category, None)
                    if not (isinstance(kind, type) and issubclass(kind, Warning)):
                        kind = RuntimeWarning
                    warnings.warn(text, kind, stacklevel=2)
                return Path(report), [Path(p) for p in drawn]
            self.close()  # written again here, where the error (if any) is raised as itself
        return self._write(out, figures, page, None)

    def close(self) -> None:
        """End the host (it finishes what it writes first)."""
        conn, proc = self._conn, self._proc
        self._conn = self._proc = None
        if conn is not None:
            with contextlib.suppress(OSError, ValueError):
                conn.send(None)
            conn.close()
        if proc is not None:
            proc.join(CLOSE_TIMEOUT_S)
            if proc.is_alive():
                proc.kill()
                proc.join()


def _forget_in_child() -> None:
    """In a process forked from the command (a pool worker, say): close its copy of the
    command's end of the host's pipe, so that the host still sees the command go."""
    global _current
    host, _current = _current, None
    if host is not None and host._conn is not None:
        with contextlib.suppress(OSError):
            host._conn.close()
        host._conn = host._proc = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)


def host_settings(
    sampled: bool, figures: bool, jobs: int, executor: str
) -> tuple[bool, bool, bool]:
    """``(enabled, study, idle)`` of :func:`report_host` for a command that runs a ``sampled``
    study or not, draws ``figures`` or not, on ``jobs`` workers of ``executor``: a host where
    there is something to write beside the runs (figures, or a study's statistics), idle
    while the runs keep every core of this machine busy."""
    busy = executor == "local" and jobs >= (os.cpu_count() or 1)
    return figures or sampled, sampled, busy


@contextlib.contextmanager
def report_host(
    write: Write,
    enabled: bool = True,
    study: bool = False,
    idle: bool = False,
    imports: Sequence[str] = (),
) -> Iterator[ReportHost | None]:
    """The command's report host for the ``with`` block, writing with ``write``
    (:func:`voabench.workflows.pipeline.write_outputs`; made ready for a ``study``'s statistics
    too; ``idle``: preparing on idle CPU time only, for runs that keep every core busy; with a
    core to spare the scheduler would leave an idle-priority host waiting beside them; the
    modules named in ``imports`` imported while it prepares): started here, or the one an
    enclosing block started (``voabench run``'s, or a study's for its worst runs); None when
    not ``enabled``."""
    global _current
    if not enabled:
        yield None
        return
    if _current is not None:
        yield _current
        return
    host = ReportHost(write, study, idle, imports)
    _current = host
    try:
        yield host
    finally:
        _current = None
        host.close()
