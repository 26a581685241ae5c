"""Interactive replays of stored runs: ``voabench view`` and ``report.html``.

:func:`write_view` writes one self-contained HTML file (plotly.js embedded, works offline from
disk) replaying up to four runs of an output directory side by side, synchronized, from the
stored tables alone (:mod:`voabench.reporting.html.model`). :func:`write_report_html` writes
``report.html`` beside ``report.md``: the report's tables, its figures (embedded SVG) and the
replay of the default runs (:mod:`voabench.reporting.html.report_html`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from voabench.errors import ViewError
from voabench.reporting.figures import SceneModels
from voabench.reporting.html.load import load_replays
from voabench.reporting.html.model import FRAME_INTERVAL, NO_TICKS_HINT, RunReplay
from voabench.reporting.html.select import MAX_RUNS, default_runs

__all__ = [
    "FRAME_INTERVAL",
    "MAX_RUNS",
    "NO_TICKS_HINT",
    "RunReplay",
    "SceneModels",
    "ViewError",
    "default_runs",
    "load_replays",
    "prepare_report_html",
    "replay_source",
    "write_report_html",
    "write_view",
]


def read_output(out: Path):
    """``(summary, manifest)`` of an output directory, or :class:`ViewError` naming what lacks."""
    from voabench.reporting.manifest import read_manifest
    from voabench.results.summary import read_summary

    if not out.is_dir():
        raise ViewError(f"{out}: no such directory")
    for name in ("summary.csv", "manifest.json"):
        if not (out / name).is_file():
            raise ViewError(f"{out}: no {name} (not a voabench output directory)")
    return read_summary(str(out / "summary.csv")), read_manifest(out)


def atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def replay_source(out: Path) -> Path:
    """The output directory whose runs ``voabench view out`` replays: ``out`` itself, or for a
    study (which stores no ticks of its own) the worst runs it reran with every tick into
    ``out/worst``; :class:`ViewError` where that folder holds no ticks."""
    from voabench.reporting.manifest import is_study, read_manifest

    try:
        study = out.is_dir() and is_study(read_manifest(out))
    except (OSError, ValueError, AttributeError):
        return out  # read_output names what is wrong
    if not study:
        return out
    worst = out / "worst"
    if not (worst / "ticks.parquet").is_file() or not (worst / "summary.csv").is_file():
        raise ViewError(
            f"{out} is a study: its replay shows the worst runs rerun with every tick into "
            f"{worst}, which holds no ticks.parquet (voabench run writes it; rerun a run alone "
            "with voabench run CONFIG --only RUN_ID)"
        )
    return worst


def write_view(
    out: Path,
    models: SceneModels,
    run_ids: Sequence[str] | None = None,
    dest: Path | None = None,
) -> Path:
    """Write the replay of ``run_ids`` (default: :func:`default_runs`) of ``out`` to ``dest``
    (default ``out/replay.html``); return the path. ``models`` rebuilds each run's robot from
    its resolved config; a study's are its worst runs (:func:`replay_source`). Nothing is
    written on an error."""
    from voabench.reporting.html.page import replay_page

    source = replay_source(out)
    summary, manifest = read_output(source)
    replays = load_replays(source, summary, manifest, models, run_ids)
    dest = dest if dest is not None else out / "replay.html"
    title = f"voabench replay: {manifest['config']['name']}"
    atomic_write_text(dest, replay_page(replays, title, str(source)))
    return dest


def write_report_html(out: Path, models: SceneModels, figures: bool = True) -> Path:
    """(Re)write ``out/report.html`` from the stored tables and manifest (``figures``: with
    the figures already drawn under ``out/figures``)."""
    from voabench.reporting.html.report_html import render_report_html

    summary, manifest = read_output(out)
    path = out / "report.html"
    atomic_write_text(path, render_report_html(out, summary, manifest, models, figures))
    return path


def prepare_report_html(out: Path, models: SceneModels) -> Callable[[], Path]:
    """:func:`write_report_html` of ``out`` with its figures in two steps: its tables and
    replay now, while the figures are still being drawn; the call returned embeds their SVG
    files and writes the page."""
    from voabench.reporting.html.report_html import page_parts, page_text

    summary, manifest = read_output(out)
    title, blocks = page_parts(out, summary, manifest, models)

    def write() -> Path:
        path = out / "report.html"
        atomic_write_text(path, page_text(out, title, blocks))
        return path

    return write
