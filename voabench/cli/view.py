"""``voabench view``: write an interactive HTML replay of runs of an output directory."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voabench.cli._common import EXIT_OK, UsageError, check_stored_tables
from voabench.errors import ViewError


def register(sub: Any) -> None:
    """Add the ``view`` parser to the subcommands ``sub``."""
    p = sub.add_parser(
        "view",
        help="write an interactive HTML replay of runs of an output directory",
        description=(
            "Write one self-contained HTML file (plotly.js embedded; opens offline from disk) "
            "replaying up to four runs of DIR side by side from its stored tables: the robot "
            "in 3-D with the obstacles and their d1/d2 shells, a time slider, and the distance "
            "and error plots. Default runs: for a sweep, the worst run of each scheme; for a "
            "study (sample), the worst runs it reran with every tick into DIR/worst; "
            "otherwise one run per scheme of the first scenario and solver."
        ),
    )
    p.add_argument("dir", metavar="DIR", help="output directory of voabench run")
    p.add_argument(
        "--runs",
        nargs="+",
        metavar="RUN_ID",
        help="runs to show, at most four, as in summary.csv's run_id (space-separated)",
    )
    p.add_argument("--out", metavar="FILE.html", help="output file (default DIR/replay.html)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Check DIR's tables, then write the replay file."""
    from voabench.reporting.html import replay_source, write_view
    from voabench.workflows.pipeline import SCENE_MODELS

    out = Path(args.dir)
    dest = Path(args.out) if args.out else None
    if dest is not None and dest.is_dir():
        raise UsageError(f"view: --out {args.out}: is a directory (give a file name)")
    if dest is not None and not dest.parent.is_dir():
        raise UsageError(f"view: --out {args.out}: no such directory {dest.parent}")
    try:
        source = replay_source(out)
        if source.is_dir() and all(
            (source / n).is_file() for n in ("summary.csv", "manifest.json")
        ):
            check_stored_tables(source, "view", ticks=(source / "ticks.parquet").is_file())
        path = write_view(out, SCENE_MODELS, args.runs, dest)
    except ViewError as exc:  # said as the command's own error
        raise UsageError(f"view: {exc}") from None
    size = path.stat().st_size / 1e6
    print(f"wrote {path} ({size:.1f} MB); open it in a browser (works offline)")
    return EXIT_OK
