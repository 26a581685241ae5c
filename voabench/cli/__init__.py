"""The ``voabench`` command line (docs/design.md, section 10): one module per command.

    voabench run CONFIG [--out DIR] [--jobs N] [--resume] [--force] [--schemes ...]
                        [--solvers ...] [--duration S] [--repeat N] [--ticks-every N]
                        [--executor local|dask] [--scheduler tcp://HOST:PORT]
                        [--worker-timeout S] [--chunk N] [--only RUN_ID ...] [--no-figures]
                        [--quiet]
    voabench report DIR
    voabench solvers
    voabench validate CONFIG [--schemes ...] [--solvers ...] [--duration S] [--dump]
    voabench export-qps CONFIG --out DIR [--solver NAME] [--schemes ...] [--duration S]
                        [--every K] [--name NAME]
    voabench bench [ARGS ...]
    voabench view DIR [--runs RUN_ID ...] [--out FILE.html]

CONFIG is a YAML file or the name of an embedded config (``quick``, ``paper_circle``, ...). Exit:
0 on success, 2 on a bad config or bad arguments (one line on stderr naming the key, no
traceback, nothing written), 1 for anything else; each error of the
:class:`~voabench.errors.VoabenchError` family brings its own exit code and prefix.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from voabench import __version__
from voabench._support.interrupt import install as install_interrupt
from voabench.cli import bench, export_qps, report, run, solvers, validate, view
from voabench.cli._common import EXIT_ERROR, EXIT_OK, EXIT_USAGE, Parser, UsageError
from voabench.errors import VoabenchError, describe

__all__ = ["EXIT_ERROR", "EXIT_OK", "EXIT_USAGE", "COMMANDS", "UsageError", "build_parser", "main"]

#: the command modules, in the order the help lists them; each has ``register`` and ``run``
COMMANDS = (run, report, solvers, validate, export_qps, view, bench)


def build_parser() -> argparse.ArgumentParser:
    """The ``voabench`` parser: the global options, then each command module's parser."""
    parser = Parser(
        prog="voabench",
        description=(
            "Benchmark and reproduce QP-based obstacle avoidance (WOA / TOA / VOA / damper) of a "
            "wheelchair-mounted JACO2 across QP solvers."
        ),
    )
    parser.add_argument("--version", action="version", version=f"voabench {__version__}")
    parser.add_argument(
        "--traceback", action="store_true", help="show the traceback of an unexpected error"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return parser


def console() -> None:
    """The ``voabench`` program: :func:`main`, then the exit without the interpreter's
    teardown. Freeing every module of a run (numba's and LLVM's among them) took over half a
    second after the last file was written; the exit handlers still run and the standard
    streams are flushed, and every file the command writes is closed before :func:`main`
    returns. What the command's start-up made is frozen out of the garbage collector's walks
    (:func:`voabench._support.collector.for_command`)."""
    import atexit

    from voabench._support import collector

    collector.for_command()
    code = main()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (``voabench ... | head``)
            code = code or EXIT_ERROR
    os._exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """The entry point; an interrupt at any moment (imports included) is one line, exit 1."""
    try:
        return _main(list(sys.argv[1:] if argv is None else argv))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_ERROR


def _main(argv: list[str]) -> int:
    parser = build_parser()
    args: argparse.Namespace | None = None
    restore: Callable[[], None] = lambda: None  # noqa: E731
    try:
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help, --version
            return int(exc.code or 0)
        restore = install_interrupt()
        return args.func(args, argv)
    except VoabenchError as exc:  # the one mapping of the error family to the exit code
        print(f"{exc.prefix}{exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_ERROR
    except Exception as exc:
        if args is None or args.traceback:
            raise
        print(f"error: {describe(exc)} (--traceback shows where)", file=sys.stderr)
        return EXIT_ERROR
    finally:
        restore()


if __name__ == "__main__":
    sys.exit(main())
