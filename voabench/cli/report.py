"""``voabench report``: rewrite a run directory's reports and figures from its stored tables."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from voabench.cli._common import EXIT_OK, UsageError, check_stored_tables
from voabench.errors import OutputRefused


def register(sub: Any) -> None:
    """Add the ``report`` parser to the subcommands ``sub``."""
    p = sub.add_parser(
        "report",
        help="rewrite report.md, report.html and figures/ from a run directory",
        description=(
            "Regenerate DIR/report.md, DIR/report.html (the tables, the figures and the replay of "
            "the default runs) and DIR/figures/ from DIR's stored tables and manifest."
        ),
    )
    p.add_argument("dir", metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Check DIR, then rewrite its outputs under its lock."""
    from voabench.harness.outdir import check_folders, output_lock, recover

    out = Path(args.dir)
    if not out.is_dir():
        raise UsageError(f"report: {args.dir}: no such directory")
    try:
        with output_lock(out):  # never beside a run or another report writing there
            recover(out)
            check_folders(out)
            path, figures = _report(args, out)
    except OutputRefused as exc:  # DIR is the argument here, not an --out
        raise UsageError(f"report: {exc.detail}") from None
    print(f"wrote {path}, report.html and {len(figures)} figure(s) in {out / 'figures'}")
    return EXIT_OK


def _report(args: argparse.Namespace, out: Path) -> tuple[Path, list[Path]]:
    from voabench.reporting.manifest import read_manifest
    from voabench.reporting.study import is_study
    from voabench.workflows.pipeline import rewrite_outputs

    if not (out / "summary.csv").is_file() and not (out / "summary.parquet").is_file():
        raise UsageError(f"report: {args.dir}: no summary.csv (not a voabench run directory)")
    if not (out / "manifest.json").is_file():
        raise UsageError(f"report: {args.dir}: no manifest.json (not a voabench run directory)")
    try:
        manifest = read_manifest(out)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise UsageError(f"report: {out / 'manifest.json'}: not valid JSON ({exc})") from None
    if isinstance(manifest, dict) and manifest.get("plugins"):
        from voabench.config.plugins import load_recorded

        load_recorded(manifest["plugins"])  # a plugin path's stored task is read with it
    if isinstance(manifest, dict) and is_study(manifest):
        if not (out / "summary.parquet").is_file():
            raise UsageError(f"report: {args.dir}: no summary.parquet")
    else:
        if not (out / "ticks.parquet").is_file():
            raise UsageError(f"report: {args.dir}: no ticks.parquet (not a voabench run directory)")
        check_stored_tables(out)
    try:
        return rewrite_outputs(out)
    except KeyError as exc:
        raise UsageError(
            f"report: {out}: a stored table lacks {exc} (written by another voabench?)"
        ) from None
