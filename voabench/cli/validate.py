"""``voabench validate``: check a config and show what it would run, running nothing."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from voabench.cli._common import EXIT_OK, add_matrix_options, config_help, overrides

#: scenarios and runs ``validate`` lists (a plan can have a million)
SHOW_SCENARIOS = 20
SHOW_RUNS = 8


def register(sub: Any) -> None:
    """Add the ``validate`` parser to the subcommands ``sub``."""
    p = sub.add_parser(
        "validate",
        help="check a config and show what it would run",
        description="Validate CONFIG (and the overrides) without running anything.",
    )
    p.add_argument("config", metavar="CONFIG", help=config_help())
    add_matrix_options(p)
    p.add_argument("--dump", action="store_true", help="print every resolved scenario as YAML")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Load the config and print its scenarios (and first runs of a sample)."""
    from voabench._support import collector

    with collector.paused():  # start-up: imports and the config
        import yaml

        from voabench.config import load_experiment

        experiment = load_experiment(args.config, overrides(args))
    print(
        f"{experiment.source}: valid; config {experiment.name!r}, hash {experiment.hash[:16]}, "
        f"{experiment.n_runs} run(s)"
    )
    sample = experiment.sample
    shown = experiment.templates if sample is not None else experiment.scenarios
    for s in shown[:SHOW_SCENARIOS]:
        print(
            f"  scenario {s.name!r}: {s.mode}, {s.task.path} "
            f"for {s.duration:g} s at dt {s.control.dt:g} s "
            f"({s.n_ticks} ticks); schemes {', '.join(s.scheme_names)}; solvers "
            f"{', '.join(x.name for x in s.solvers)}; seeds {s.seeds}; repeat {s.repeat}"
        )
    if len(shown) > SHOW_SCENARIOS:
        print(f"  ... and {len(shown) - SHOW_SCENARIOS} more scenario(s)")
    if sample is not None:
        keys = ", ".join(v.key for v in sample.variables)
        print(f"  sample: {sample.n} scene(s) per scenario, seed {sample.seed}, drawing {keys}")
        from itertools import islice

        from voabench.harness.plan import iter_jobs

        runs = [r for job in islice(iter_jobs(experiment), SHOW_RUNS) for r in job.runs]
        print("  first runs: " + ", ".join(r.run_id for r in runs[:SHOW_RUNS]))
    if args.dump:
        print(
            yaml.safe_dump(experiment.resolved(), sort_keys=False, default_flow_style=None), end=""
        )
    return EXIT_OK
