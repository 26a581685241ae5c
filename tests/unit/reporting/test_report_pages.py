"""Figures' legends, the study's report.html and ``voabench view STUDY`` (the worst runs)."""

from __future__ import annotations

import json
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from voabench.cli import main


def curves_and_legend(svg: Path) -> tuple[set[str], set[str]]:
    """The labels of the curves (``curve:<label>`` ids) and of the legend texts of an SVG."""
    ids = [e.get("id", "") for e in ET.parse(svg).iter()]
    curves = {i.removeprefix("curve:") for i in ids if i.startswith("curve:")}
    legend = {i.removeprefix("legend:") for i in ids if i.startswith("legend:")}
    return curves, legend


def test_every_curve_of_every_figure_has_a_legend_entry(circle_dir: Path, study_dir: Path):
    svgs = [
        *sorted((circle_dir / "figures").glob("*.svg")),
        *sorted((study_dir / "figures").glob("*.svg")),
        *sorted((study_dir / "worst" / "figures").glob("*.svg")),
    ]
    names = {p.name for p in svgs}
    assert {"rates_base.svg", "activity_base.svg", "performance_profile.svg"} <= names
    assert {"study_ecdf_min_distance.svg", "study_performance_profile.svg"} <= names
    for svg in svgs:
        curves, legend = curves_and_legend(svg)
        assert curves, svg.name
        assert curves <= legend, (svg.name, curves - legend)
        assert svg.with_suffix(".png").is_file()


def test_the_circle_figures_name_every_scheme_and_limit(circle_dir: Path) -> None:
    curves, _ = curves_and_legend(circle_dir / "figures" / "min_distance_base.svg")
    assert {"woa", "toa", "voa", "d1 = 0.05 m", "d2 = 0.1 m"} <= curves
    curves, _ = curves_and_legend(circle_dir / "figures" / "rates_base.svg")
    joints = {f"joint {i}" for i in range(1, 7)}
    assert joints | {
        "wheel 1",
        "wheel 2",
        "limit ±1 rad/s (joints)",
        "limit ±5 rad/s (wheels)",
    } == (curves)


def test_a_study_writes_report_html_from_its_tables(study_dir: Path) -> None:
    text = (study_dir / "report.html").read_text(encoding="utf-8")
    assert '<table class="vb-outcomes">' in text
    assert "plotly.js v" not in text  # no replay on the study page: no library
    pairs = pd.read_csv(study_dir / "paired.csv")
    (row,) = pairs.itertuples()
    assert f'<td class="r">{row.both}</td><td class="r">{row.only_a}</td>' in text
    metrics = pd.read_csv(study_dir / "paired_metrics.csv")
    assert (
        text.count('<td class="l">min distance [m]</td>')
        == (metrics["metric"] == "min_distance_m").sum()
    )
    assert '<a href="worst/report.html">worst/report.html</a>' in text
    for name in ("study_success", "study_ecdf_min_distance", "study_performance_profile"):
        assert f'id="fig-{name}"><svg' in text
    manifest = json.loads((study_dir / "manifest.json").read_text(encoding="utf-8"))
    assert {"report.html", "figures/study_success.svg"} <= set(manifest["outputs"])


def test_view_of_a_study_replays_its_worst_runs(study_dir: Path, tmp_path: Path, capsys) -> None:
    dest = tmp_path / "replay.html"
    assert main(["view", str(study_dir), "--out", str(dest)]) == 0
    text = dest.read_text(encoding="utf-8")
    data = re.search(r'id="voabench-replay-data">(.*?)</script>', text, re.S).group(1)
    shown = sorted(r["id"] for r in json.loads(data)["runs"])
    worst = pd.read_csv(study_dir / "worst" / "summary.csv")
    assert shown == sorted(worst["run_id"])
    # without the worst runs' ticks: exit 2, a one-line message, nothing written
    copy = tmp_path / "copy"
    shutil.copytree(study_dir, copy, ignore=shutil.ignore_patterns("runs"))
    (copy / "worst" / "ticks.parquet").unlink()
    capsys.readouterr()
    assert main(["view", str(copy)]) == 2
    err = capsys.readouterr().err
    assert "is a study" in err and "worst" in err and len(err.strip().splitlines()) == 1
    assert not (copy / "replay.html").exists()


@pytest.mark.parametrize("column", ["active_rows", "theta_dot_8"])
def test_a_figure_without_its_column_is_left_out_with_a_warning(
    circle_dir: Path, tmp_path: Path, column: str
) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(circle_dir, copy, ignore=shutil.ignore_patterns("runs", "figures"))
    ticks = pd.read_parquet(copy / "ticks.parquet")
    drop = [c for c in ticks.columns if c in (column, "pairs_within_d2") or c.startswith(column)]
    if column.startswith("theta_dot"):
        drop = [c for c in ticks.columns if c.startswith("theta_dot_") and int(c[10:]) > 6]
    ticks.drop(columns=drop).to_parquet(copy / "ticks.parquet")
    from voabench.reporting.figures import write_figures
    from voabench.workflows.pipeline import SCENE_MODELS

    with pytest.warns(RuntimeWarning, match="left out"):
        written = {p.name for p in write_figures(copy, SCENE_MODELS)}
    gone = "activity_base.png" if column == "active_rows" else "rates_base.png"
    assert gone not in written and "path3d_base.png" in written


def test_a_page_prepared_before_its_figures_are_drawn_embeds_them(
    circle_dir: Path, tmp_path: Path
) -> None:
    """``voabench run`` computes report.html's tables and replay while the figures are drawn:
    the page it then writes is the page written in one step once they are drawn."""
    from voabench.reporting.figures import figure_jobs, start_drawing
    from voabench.reporting.html import prepare_report_html, write_report_html
    from voabench.workflows.pipeline import SCENE_MODELS

    out = tmp_path / "out"
    shutil.copytree(circle_dir, out)
    shutil.rmtree(out / "figures")
    (out / "report.html").unlink()
    write_page = prepare_report_html(out, SCENE_MODELS)  # no figure on disk yet
    start_drawing(figure_jobs(out, SCENE_MODELS)).wait()
    two_steps = write_page().read_text(encoding="utf-8")
    for name in ("path3d_base", "min_distance_base", "rates_base", "performance_profile"):
        svg = (out / "figures" / f"{name}.svg").read_text(encoding="utf-8")
        body = svg[svg.index("<svg") :]
        assert body[:200] in two_steps, name  # each figure's own SVG, inline
    assert two_steps == write_report_html(out, SCENE_MODELS).read_text(encoding="utf-8")
