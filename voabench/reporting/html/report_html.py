"""``report.html``: the report's tables and figures, and the replay of the default runs.

The page is written from the same content as ``report.md``
(:func:`voabench.reporting.markdown.report_blocks`, computed from the stored tables), by
:func:`voabench.reporting.document.to_html`: tables as HTML tables (the outcome table's cells
coloured by success), the figures embedded as the SVG files drawn beside the PNGs of report.md
(one drawing for both), and the replay of the default runs
(:func:`voabench.reporting.html.default_runs`) after the outcome table.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import pandas as pd

from voabench.reporting.document import Block, Heading, Html
from voabench.reporting.figures import SceneModels


def _replay_html(
    out: Path, summary: pd.DataFrame, manifest: dict[str, Any], models: SceneModels
) -> str:
    from voabench.errors import ViewError
    from voabench.reporting.html.load import load_replays
    from voabench.reporting.html.page import frame_rule_text, replay_section

    try:
        replays = load_replays(out, summary, manifest, models)
    except ViewError as exc:
        return f"<h2>Replay</h2>\n<p>No replay: {html.escape(str(exc))}.</p>\n"
    ids = ", ".join(f"<code>{html.escape(r.run_id)}</code>" for r in replays)
    return (
        "<h2>Replay</h2>\n"
        f'<p class="vb-note">{ids} (<code>voabench view DIR --runs ...</code> shows '
        f"others). {html.escape(frame_rule_text())}</p>\n" + replay_section(replays)
    )


def page_parts(
    out: Path,
    summary: pd.DataFrame,
    manifest: dict[str, Any],
    models: SceneModels,
    figures: bool = True,
) -> tuple[str, list[Block]]:
    """The title and blocks of ``report.html``: the report's, with the replay after the header
    and the outcome table. Figures are blocks that name their files: they need not be drawn
    yet."""
    from voabench.reporting.markdown import read_ticks, report_blocks

    path = out / "ticks.parquet"
    ticks = read_ticks(out) if path.is_file() else pd.DataFrame({"run_id": [], "t": []})
    if "run_id" in ticks.columns:
        ticks["run_id"] = ticks["run_id"].astype(str)
    blocks = report_blocks(summary, ticks, manifest, figures)
    if len(summary):
        # the replay after the header and the outcome table, before the settings
        at = next(
            (i for i, b in enumerate(blocks) if isinstance(b, Heading) and b.text == "Settings"),
            len(blocks),
        )
        blocks.insert(at, Html(_replay_html(out, summary, manifest, models)))
    return f"voabench report: {manifest['config']['name']}", blocks


def page_text(out: Path, title: str, blocks: list[Block]) -> str:
    """The text of ``report.html`` from :func:`page_parts`; the figures' SVG files under
    ``out/figures`` are read now."""
    from voabench.reporting.document import to_html
    from voabench.reporting.html.page import html_page

    return html_page(title, to_html(blocks, out))


def render_report_html(
    out: Path,
    summary: pd.DataFrame,
    manifest: dict[str, Any],
    models: SceneModels,
    figures: bool = True,
) -> str:
    """The text of ``report.html`` (``figures``: with the figures under ``out/figures``, already
    drawn; without, the tables and the replay)."""
    return page_text(out, *page_parts(out, summary, manifest, models, figures))
