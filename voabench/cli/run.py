"""``voabench run``: run a config's matrix and write its tables, reports and figures."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voabench.cli._common import (
    EXIT_ERROR,
    EXIT_OK,
    UsageError,
    add_matrix_options,
    check_scheduler,
    config_help,
    count,
    count0,
    names,
    out_dir,
    overrides,
    seconds,
)


def register(sub: Any) -> None:
    """Add the ``run`` parser to the subcommands ``sub``."""
    p = sub.add_parser(
        "run",
        help="run a config's matrix scenario x scheme x solver",
        description="Run every scenario x scheme x solver (x seed x repeat) of CONFIG "
        "and write summary.csv, ticks.parquet, report.md, report.html, manifest.json "
        "and figures/ into DIR.",
    )
    p.add_argument("config", metavar="CONFIG", help=config_help())
    p.add_argument("--out", metavar="DIR", help="output directory (default results/<config name>)")
    p.add_argument(
        "--jobs", type=count, default=1, metavar="N", help="parallel worker processes (default 1)"
    )
    p.add_argument("--resume", action="store_true", help="keep the runs already finished in DIR")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty DIR that is not a voabench output (nothing there is removed)",
    )
    add_matrix_options(p)
    p.add_argument(
        "--ticks-every",
        type=count0,
        metavar="N",
        help="store every N-th tick of each run in ticks.parquet, 0 none (key ticks_every)",
    )
    p.add_argument(
        "--executor",
        choices=["local", "dask"],
        default="local",
        help="local: this machine, --jobs processes (default); dask: a Dask cluster",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address (tcp://HOST:PORT); without it --executor dask starts a "
        "local cluster of --jobs workers",
    )
    p.add_argument(
        "--worker-timeout",
        type=seconds,
        metavar="S",
        help="with --executor dask: seconds to wait on a cluster without workers before "
        "stopping (default 60, long enough for workers started beside the client to register)",
    )
    p.add_argument(
        "--chunk",
        type=count,
        metavar="N",
        help="runs per chunk sent to a worker (default: 1, or about 8 chunks per worker for a "
        "study, at most 50)",
    )
    p.add_argument(
        "--only",
        nargs="+",
        metavar="RUN_ID",
        help="run only these run ids (e.g. a study's worst case), every tick stored",
    )
    p.add_argument(
        "--no-figures",
        action="store_true",
        help="write the tables and report.md only: no figures/, no report.html, no rerun of a "
        "study's worst runs (voabench report DIR draws the figures later)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars, no summary lines")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Run the matrix into ``--out`` and print a line per run (or per scheme and solver)."""
    from voabench._support import collector

    changes = overrides(args)
    only = names(args.only)
    if only and args.ticks_every is None:
        changes["ticks_every"] = 1  # a run picked out of a study: every tick, for its figures
    if args.scheduler is not None and args.executor != "dask":
        raise UsageError("--scheduler needs --executor dask")
    if args.worker_timeout is not None and args.executor != "dask":
        raise UsageError("--worker-timeout needs --executor dask")
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    with collector.paused():  # start-up: imports and the config
        from voabench.config import load_experiment

        experiment = load_experiment(args.config, changes)
    default = Path("results") / experiment.name
    if only:
        default = Path("results") / f"{experiment.name}-only"
    out = out_dir(args.out if args.out is not None else str(default))
    show = not args.quiet and sys.stdout.isatty()
    if not args.quiet:
        n_s = len(experiment.scenarios)
        n = f"{len(only)} of {experiment.n_runs}" if only else str(experiment.n_runs)
        print(f"{experiment.name}: {n} run(s) over {n_s} scenario(s) -> {out}")
    from voabench.workflows.report_host import host_settings, report_host

    # the report host forked before the runs' own imports, which it does beside them
    sampled = experiment.sample is not None and not only
    settings = host_settings(sampled, not args.no_figures, args.jobs, args.executor)
    with report_host(_write_outputs, *settings, imports=["voabench.workflows.pipeline"]):
        with collector.paused():
            from voabench.workflows.pipeline import run_and_report
        # a refused output directory (OutputRefused) is an error of the family: exit 2, one line
        summary = run_and_report(
            experiment,
            out,
            jobs=args.jobs,
            resume=args.resume,
            progress=show,
            command=["voabench", *argv],
            executor=args.executor,
            scheduler=args.scheduler,
            chunk=args.chunk,
            force=args.force,
            only=only,
            figures=not args.no_figures,
            compile_note=not args.quiet,
            **({} if args.worker_timeout is None else {"worker_timeout": args.worker_timeout}),
        )
    failed = summary[summary["outcome"] == "failed"]
    if len(summary) and len(failed) == len(summary):
        first = failed.iloc[0]
        print(
            f"error: every run failed ({len(failed)}); first: {first['run_id']}: {first['reason']}",
            file=sys.stderr,
        )
        return EXIT_ERROR
    if not args.quiet:
        if len(summary) <= 50:
            for r in summary.itertuples():
                print(
                    f"  {r.run_id:<40} {r.outcome:<10} max err {r.max_pos_err_m:.2e} m  "
                    f"min d {r.min_distance_m:.4f} m  infeasible {r.infeasible_ticks}"
                )
        else:
            for (scheme, solver), df in summary.groupby(["scheme", "solver"], sort=False):
                rate = (df["outcome"] == "success").mean()
                print(f"  {scheme}/{solver}: {len(df)} runs, success {100 * rate:.1f} %")
        print(f"wrote {out}: {outputs_line(out)}")
    return EXIT_OK


def _write_outputs(out: Path, figures: bool, page: bool | None, study: Any) -> Any:
    """The report host's write (:func:`voabench.workflows.pipeline.write_outputs`), imported
    where it is called: the host is forked before the pipeline is imported."""
    from voabench.workflows.pipeline import write_outputs

    return write_outputs(out, figures, page, study)


def outputs_line(out: Path) -> str:
    """What the run wrote (its manifest's list): every file at the top by name, each folder
    with its file count (``figures/ (4 files)``); the hidden marker left out."""
    from voabench.harness.store import manifest_outputs

    files, folders = [], {}
    for name in manifest_outputs(out) or []:
        head, sep, _ = name.partition("/")
        if sep:
            folders[head] = folders.get(head, 0) + 1
        elif not name.startswith("."):
            files.append(name)
    return ", ".join(
        [*files, *(f"{d}/ ({n} file{'s' * (n != 1)})" for d, n in sorted(folders.items()))]
    )
