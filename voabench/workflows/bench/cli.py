"""``voabench bench``'s command line: the one parser, the table registry and ``main``."""

from __future__ import annotations

import argparse
import os
import platform
import sys
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path as FsPath

import pandas as pd

from voabench._support.argtypes import whole_number_at_least
from voabench._support.constants import ACCURACIES
from voabench.errors import EXIT_USAGE, UsageError
from voabench.solvers import NATIVE
from voabench.workflows.bench import (
    closed_loop,
    lvi_pdnn,
    native_vs_generic,
    python_scheme,
    startup,
    study,
)
from voabench.workflows.bench import compile as compile_time
from voabench.workflows.bench.case import BenchCase, BenchSettings, case_from_config, default_case
from voabench.workflows.bench.obstacle_scaling import (
    KINDS,
    SCALING_CONFIGS,
    SCALING_DURATION,
    obstacle_scaling_table,
)

DESCRIPTION = """\
``voabench bench``: what a control tick costs, measured on a closed-loop experiment.

Six tables, each printed and written as CSV under ``--out``:

- ``closed_loop``: per (scheme, solver, loop), the median and p95 tick time, the median solve
  and build times, ticks per second and the wall time of the whole experiment (the simulation
  loop alone, tables excluded); median over ``--repeat`` runs after one warm-up run. ``loop``
  is ``python`` and, where the run allows it (DAQP, the discrete LVI-PDNN), ``compiled``: both
  loops on the same scene, their runs interleaved; ``tick_vs_python`` is the compiled tick over
  the Python one, also printed.
- ``python_scheme``: VOA written as a Python scheme (``voa_twin``, the rows of
  ``examples/plugins/voa_scheme.py``) beside the compiled ``voa``, DAQP: median and p95 tick,
  the median tick and build on the ticks with rows (where the Python scheme is called), and how
  far its trajectory is from the compiled VOA's.
- ``native_vs_generic``: each native adapter beside its ``qpsolvers:<name>`` generic call on
  the same recorded QP sequence, warm and cold, with the speed-up; for a backend that reports
  its own time (PIQP), that time and the speed-up it bounds (generic call over backend time:
  what an adapter with no overhead at all would reach).
- ``lvi_pdnn``: the compiled discrete LVI-PDNN, warm-started, driving the loop, and its
  agreement with the reference solver on the same QP sequence.
- ``compile``: first-call compile time of the compiled kernels in a fresh process, with an
  empty numba cache and again with the cache the first process left.
- ``study``: runs per second of a study (a ``--study-runs`` sample of the circle study
  ``study_circle_random``, DAQP, no ticks stored) with 1 and 2 local workers and with a
  2-worker Dask ``LocalCluster``, each from start to compacted tables (worker start-up
  included); parallel efficiency = (2-worker runs/s) / (2 x 1-worker runs/s); overhead per run
  = (wall x workers - the runs' own loop time) / runs. A first row times the same runs in this
  process once it is warm, as in a pool worker after its first chunk (no start-up, no
  tables): the overhead there is what each run costs outside its simulation loop. Two last
  rows run ``voabench run`` on the same study with 1 and 2 local workers, launch to exit
  (imports, runs, worst reruns, reports, figures), in fresh processes: their efficiency is the
  whole process's, and ``fixed_s`` is the wall time less the same runs' wall time in this
  process, what the study costs outside its runs.
- ``startup``: the wall time, launch to exit, of ``voabench --help``, ``voabench validate
  quick`` and ``voabench run quick`` (into an empty folder), each the median of 5 fresh
  processes with a warm numba cache (``wall_s_median``), the repetitions interleaved.

``--obstacles N [N ...]`` times instead how the tick grows with the number of obstacles
(``obstacle_scaling``, written as ``obstacle_scaling.csv``): VOA with DAQP on the circle of each
robot's embedded config (``--presets``), with N obstacles scattered around the path (seeded):
as a point cloud (kind ``cloud``: the grid and the per-link cap) and as listed spheres (kind
``listed``: every pair evaluated, the config's own obstacle first; up to ``--max-listed``).
Per row: the medians over ticks of the pairs within d2, the QP's rows, the build, solve and tick
times, the tick's p95, and what the obstacles did to the run.

Timings are wall-clock medians on a shared machine: compare rows of one run, not across runs.
"""

#: a table of a plain ``voabench bench``: the case and the command line's settings in, rows out
TableFunction = Callable[[BenchCase, BenchSettings], pd.DataFrame]

#: the tables of a plain ``voabench bench``, in the order they run and print (``--skip`` names)
TABLES: dict[str, TableFunction] = {
    "closed_loop": closed_loop.table,
    "python_scheme": python_scheme.table,
    "native_vs_generic": native_vs_generic.table,
    "lvi_pdnn": lvi_pdnn.table,
    "compile": compile_time.table,
    "study": study.table,
    "startup": startup.table,
}

_at_least_one = whole_number_at_least(1)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``voabench bench`` (the tables, or the obstacle table with ``--obstacles``)."""
    ap = argparse.ArgumentParser(
        prog="voabench bench",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "config",
        nargs="?",
        default=None,
        help="config file or embedded name (default: the paper circle)",
    )
    ap.add_argument("--scenario", default=None, help="scenario of CONFIG (default: the first)")
    ap.add_argument("--out", default="results/bench", help="folder for the CSV tables")
    ap.add_argument("--schemes", nargs="+", default=["woa", "toa", "voa", "damper"])
    ap.add_argument("--solvers", nargs="+", default=list(NATIVE))
    ap.add_argument(
        "--repeat", type=_at_least_one, default=3, help="timed runs per (scheme, solver)"
    )
    ap.add_argument("--accuracy", default="default", choices=list(ACCURACIES))
    ap.add_argument("--duration", type=float, default=None, help="override the run length [s]")
    ap.add_argument("--skip", nargs="*", default=[], choices=list(TABLES))
    ap.add_argument(
        "--study-runs", type=int, default=400, help="runs of the study table (default 400)"
    )
    ap.add_argument(
        "--obstacles",
        nargs="+",
        type=int,
        default=None,
        metavar="N",
        help="time VOA/DAQP with N obstacles around the path instead (obstacle_scaling.csv)",
    )
    ap.add_argument(
        "--presets",
        nargs="+",
        default=None,
        help=f"robots of the obstacle table (default: {' '.join(SCALING_CONFIGS)})",
    )
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=list(KINDS))
    ap.add_argument(
        "--max-listed", type=int, default=1000, help="largest N timed as listed spheres"
    )
    return ap


def _machine_line() -> str:
    load = ""
    if hasattr(os, "getloadavg"):  # the machine may be shared: say how busy it was
        load = ", load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())
    return (
        f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}{load}"
    )


def _print(title: str, df: pd.DataFrame) -> None:
    print(f"\n## {title}\n")
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


def _split(values: Sequence[str]) -> list[str]:
    """Space- or comma-separated names."""
    return [s for part in values for s in part.split(",") if s]


#: what one invocation does: its header line and, per table name, the call that computes it
Plan = tuple[str, dict[str, Callable[[], pd.DataFrame]]]


def _tables_plan(args: argparse.Namespace) -> Plan:
    """The registered tables, less ``--skip``, on the case of CONFIG."""
    todo = [name for name in TABLES if name not in args.skip]
    if "study" in todo and args.study_runs < 1:
        raise UsageError("--study-runs must be at least 1")
    settings = BenchSettings(
        schemes=_split(args.schemes),
        solvers=_split(args.solvers),
        repeat=args.repeat,
        accuracy=args.accuracy,
        duration=args.duration,
        study_runs=args.study_runs,
    )
    case = (
        default_case(args.duration)
        if args.config is None
        else case_from_config(args.config, args.scenario, args.duration)
    )
    ticks, dt_ms = case.control.n_ticks, case.control.dt * 1e3
    header = f"# voabench bench: {case.name}, {ticks} ticks of {dt_ms:g} ms"
    return header, {name: partial(TABLES[name], case, settings) for name in todo}


def _obstacles_plan(args: argparse.Namespace) -> Plan:
    """The obstacle-scaling table alone."""
    from voabench.robot import PRESETS

    presets = args.presets or [p for p in SCALING_CONFIGS if p in PRESETS]
    for p in presets:
        if p not in SCALING_CONFIGS:
            raise UsageError(
                f"--presets: no circle config for {p!r}; known: {', '.join(SCALING_CONFIGS)}"
            )
    if any(n < 1 for n in args.obstacles):
        raise UsageError("--obstacles: counts must be >= 1")
    duration = args.duration or SCALING_DURATION
    header = f"# voabench bench --obstacles: VOA/DAQP, {duration:g} s per run, {args.repeat} runs"
    run = partial(
        obstacle_scaling_table,
        presets,
        args.obstacles,
        args.kinds,
        args.repeat,
        args.max_listed,
        duration,
    )
    return header, {"obstacle_scaling": run}


def main(argv: Sequence[str] | None = None) -> int:
    """``voabench bench [ARGS ...]``: compute, print and write the tables; the exit code."""
    args = build_parser().parse_args(argv)
    try:
        header, todo = _obstacles_plan(args) if args.obstacles is not None else _tables_plan(args)
    except UsageError as exc:
        print(f"voabench bench: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    out = FsPath(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(header)
    print(_machine_line())
    tables = {name: compute() for name, compute in todo.items()}
    for name, df in tables.items():
        _print(name, df)
        df.to_csv(out / f"{name}.csv", index=False)
    print(f"\nwrote {', '.join(f'{n}.csv' for n in tables)} to {out}")
    return 0
