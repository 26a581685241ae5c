"""The outputs of a study (a config with ``sample:``), from ``summary.parquet`` alone.

- ``stats.csv``: per (scheme, solver, outcome): count, n, rate, Wilson 95 % bounds;
- ``paired.csv``: paired comparisons of success, with exact McNemar p-values, the difference in
  success rate with Newcombe's 95 % interval and Holm-adjusted p-values;
- ``paired_metrics.csv``: paired comparisons of min distance, max and RMS position error and
  median solve time: median difference, bootstrap 95 % interval, Wilcoxon p (Holm-adjusted);
- ``worst_cases.csv``: the :data:`N_WORST` scenes with the smallest obstacle distance per
  (scheme, solver), with their drawn values;
- ``report.md``: the config and machine, the study section (the four tables), versions;
- ``figures/study_success.png`` (success rate and interval per scheme and solver),
  ``figures/study_ecdf_min_distance.png`` and ``figures/study_ecdf_max_error.png`` (one ECDF
  per scheme), ``figures/study_obstacles.png`` (the first obstacle's drawn position coloured
  by outcome, when it is drawn).

The cost does not grow with the run count beyond reading the summary's columns (about 100 bytes
per run for the ones used here: 100 MB at a million runs) and sorting them for the ECDFs.
The worst runs are rerun alone with every tick stored into ``worst/`` (its own tables, ticks,
report and replay; a fixed number of runs, see :data:`voabench.workflows.pipeline.WORST_RERUNS`);
the report links them when ``worst/`` is there, with their figures once ``voabench report
DIR/worst`` has drawn them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from voabench.reporting.document import Block, Figures, Heading, Link, Para, Table
from voabench.reporting.drawing import FigureJob, log_scale, save_figure, start_drawing
from voabench.reporting.figures import OUTCOME_COLOURS
from voabench.reporting.manifest import is_study as is_study
from voabench.results.stats import (
    N_BOOTSTRAP,
    PAIRED_METRICS,
    drawn_columns,
    outcome_rates,
    paired,
    paired_metrics,
    worst_cases,
)

N_WORST = 5
STATS_FILE = "stats.csv"
PAIRED_FILE = "paired.csv"
PAIRED_METRICS_FILE = "paired_metrics.csv"
WORST_FILE = "worst_cases.csv"
#: the folder of the worst runs rerun with every tick stored (a voabench output of its own)
WORST_DIR = "worst"
FIGURES = (
    "study_success.png",
    "study_ecdf_min_distance.png",
    "study_ecdf_max_error.png",
    "study_obstacles.png",
    "study_performance_profile.png",
)


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.1f} %"


def _p(x: float) -> str:
    if not np.isfinite(x):
        return "-"
    return f"{x:.2g}" if x >= 1e-4 else f"{x:.1e}"


def _pp(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:+.1f}"


#: how paired_metrics' metrics read in the report: name, unit
METRIC_LABELS = {
    "min_distance_m": ("min distance", "m"),
    "max_pos_err_m": ("max position error", "m"),
    "rms_pos_err_m": ("RMS position error", "m"),
    "solve_us_median": ("median solve time", "µs"),
}


def _g(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{x:.3g}"


def _paired_rows(pairs: pd.DataFrame) -> list[tuple[Any, ...]]:
    rows = []
    for r in pairs.itertuples():
        same = r.only_a + r.only_b == 0
        rows.append(
            (
                r.factor,
                r.fixed,
                r.a,
                r.b,
                r.both,
                r.only_a,
                r.only_b,
                r.neither,
                f"{_pp(r.diff)} [{_pp(r.diff_low)}, {_pp(r.diff_high)}]",
                f"{_p(r.p_value)} (same outcome on all {r.n})" if same else _p(r.p_value),
                _p(r.p_holm),
            )
        )
    return rows


def metrics_section(metrics: pd.DataFrame) -> list[Block]:
    """The paired comparisons of continuous metrics (paired_metrics.csv)."""
    if metrics.empty:
        return []
    intro = (
        "Paired comparisons of continuous metrics on the same scenes (paired_metrics.csv): "
        "the median over scenes of A - B, its 95 % percentile bootstrap interval "
        f"({N_BOOTSTRAP} resamples of the scenes, seeded), the two-sided Wilcoxon signed-rank p "
        "(zero differences dropped; - where every difference is equal or fewer than 2 scenes "
        "have both values) and Holm's adjustment over every row of the table."
    )
    rows = []
    for r in metrics.itertuples():
        name, unit = METRIC_LABELS.get(r.metric, (r.metric, ""))
        rows.append(
            (
                f"{name} [{unit}]" if unit else name,
                r.factor,
                r.fixed,
                r.a,
                r.b,
                r.n,
                _g(r.median_a),
                _g(r.median_b),
                f"{_g(r.median_diff)} [{_g(r.diff_low)}, {_g(r.diff_high)}]",
                _p(r.p_wilcoxon),
                _p(r.p_holm),
            )
        )
    table = Table(
        [
            "Metric",
            "Differs",
            "Held",
            "A",
            "B",
            "Scenes",
            "Median A",
            "Median B",
            "Median A - B [95 % CI]",
            "p",
            "p (Holm)",
        ],
        rows,
    )
    return [Para((intro,)), table]


def study_section(
    summary: pd.DataFrame,
    stats: pd.DataFrame,
    pairs: pd.DataFrame,
    worst: pd.DataFrame,
    metrics: pd.DataFrame | None = None,
) -> list[Block]:
    from voabench.reporting.document import code
    from voabench.reporting.markdown import dist, err

    n_scenes = summary[["scenario", "seed", "repeat"]].drop_duplicates().shape[0]
    out: list[Block] = [
        Heading(2, "Study"),
        Para(
            (
                f"{len(summary)} runs on {n_scenes} random scenes; every scheme and solver ran "
                "on the same scenes. Rates with their Wilson 95 % interval (stats.csv).",
            )
        ),
    ]
    rows = []
    for (scheme, solver), df in stats.groupby(["scheme", "solver"], sort=False):
        by = df.set_index("outcome")
        s = by.loc["success"]
        rows.append(
            (
                scheme,
                solver,
                int(s["n"]),
                f"{_pct(s['rate'])} [{_pct(s['rate_low'])}, {_pct(s['rate_high'])}]",
                *(
                    f"{int(by.loc[o, 'count'])} ({_pct(by.loc[o, 'rate'])})"
                    for o in ("collided", "lost_path", "failed")
                ),
            )
        )
    out.append(
        Table(
            ["Scheme", "Solver", "Runs", "Success [95 % CI]", "Collided", "Lost path", "Failed"],
            rows,
        )
    )
    paired_intro = (
        "Paired comparisons of success on the same scenes (paired.csv): counts of scenes where "
        "both succeed, only A, only B, neither; the difference in success rate A - B in "
        "percentage points with Newcombe's 95 % interval for paired proportions (1998, method "
        "10); p from the exact McNemar test (two-sided binomial test of only A out of only A + "
        "only B) and Holm's adjustment over every row of the table."
    )
    out.append(Para((paired_intro,)))
    out.append(
        Table(
            [
                "Differs",
                "Held",
                "A",
                "B",
                "Both",
                "Only A",
                "Only B",
                "Neither",
                "A - B [pp, 95 % CI]",
                "p",
                "p (Holm)",
            ],
            _paired_rows(pairs),
        )
    )
    if metrics is not None:
        out += metrics_section(metrics)
    drawn = drawn_columns(worst)
    worst_intro = (
        f"The {N_WORST} runs with the smallest obstacle distance per scheme and solver "
        "(worst_cases.csv, with every drawn value); rerun one alone, every tick stored, with ",
        code("voabench run CONFIG --only RUN_ID"),
        ".",
    )
    out.append(Para(worst_intro))
    out.append(
        Table(
            ["Run", "Outcome", "Min distance [m]", "Max error [m]", *drawn],
            [
                (
                    code(r["run_id"]),
                    r["outcome"],
                    dist(r["min_distance_m"]),
                    err(r["max_pos_err_m"]),
                    *(f"{float(r[c]):.4g}" if _is_number(r[c]) else str(r[c]) for c in drawn),
                )
                for _, r in worst.iterrows()
            ],
        )
    )
    return out


def worst_section(worst_dir: Path) -> list[Block]:
    """Links to the worst runs rerun with every tick (``worst/``), if they were; the page links
    their own report.html and replay where they are there."""
    if not (worst_dir / "report.md").is_file():
        return []
    try:
        runs = pd.read_csv(worst_dir / "summary.csv", usecols=["run_id"])["run_id"].tolist()
    except (OSError, ValueError):
        runs = []
    from voabench.reporting.document import code

    listed: list[Any] = []
    for k, r in enumerate(runs):
        listed += [", "] * (k > 0) + [code(r)]
    page = f"{WORST_DIR}/report.html" if (worst_dir / "report.html").is_file() else None
    parts: list[Any] = [
        "The worst run of each scheme and solver (",
        *listed,
        ") rerun alone with every tick stored: ",
        Link(f"{WORST_DIR}/report.md", f"{WORST_DIR}/report.md", page),
        ", their tables",
    ]
    if (worst_dir / "ticks.parquet").is_file():
        parts += ["; ", code("voabench view STUDY"), " replays them"]
    figures = sorted((worst_dir / "figures").glob("*.png"))
    if not figures:
        parts += ["; ", code(f"voabench report DIR/{WORST_DIR}"), " draws their figures"]
    return [
        Heading(2, "Worst runs, every tick"),
        Para((*parts, ".")),
        Figures([f"{WORST_DIR}/figures/{p.name}" for p in figures], embed=False),
    ]


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float | np.number) and not isinstance(x, bool)


def _success_figure(path: Path, stats: pd.DataFrame) -> None:
    from voabench.reporting.drawing import legend, new_figure, tag

    s = stats[stats["outcome"] == "success"].reset_index(drop=True)
    fig, axes = new_figure(1, 1, (max(3.0, 0.9 * len(s)), 3.0), legend_in=1.8, xlabel=False)
    ax = axes[0, 0]
    labels = [f"{r.scheme}\n{r.solver}" for r in s.itertuples()]
    x = np.arange(len(s))
    tag(ax.bar(x, 100 * s["rate"], color="tab:green", alpha=0.7), "success rate")
    bars = ax.errorbar(
        x,
        100 * s["rate"],
        yerr=[
            100 * np.maximum(s["rate"] - s["rate_low"], 0.0),
            100 * np.maximum(s["rate_high"] - s["rate"], 0.0),
        ],
        fmt="none",
        ecolor="black",
        capsize=4,
    )
    tag(bars, "Wilson 95 % interval")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylim(0, 100)
    ax.set_ylabel("success [%]")
    legend(fig, [ax])
    fig.suptitle("Success rate per scheme and solver")
    save_figure(fig, path)


def _ecdf_figure(
    path: Path,
    summary: pd.DataFrame,
    column: str,
    label: str,
    log: bool,
    lines: list[tuple[float, str]],
) -> None:
    """One ECDF per (scheme, solver), with its pointwise 95 % band shaded; each curve starts at
    0 at its smallest value and runs on at 1 to the largest value of any curve."""
    from matplotlib.patches import Patch

    from voabench.reporting.drawing import CYCLE, colour, legend, new_figure, style, tag
    from voabench.results.profiles import ECDF_CONFIDENCE, ecdf_band

    fig, axes = new_figure(1, 1, (5.2, 3.2), legend_in=2.0)
    ax = axes[0, 0]
    groups = list(summary.groupby(["scheme", "solver"], sort=False))
    one_solver = summary["solver"].nunique() == 1
    every = summary[column].to_numpy(float)
    every = every[np.isfinite(every) & ((every > 0) if log else True)]
    right = float(every.max()) if every.size else 1.0
    for k, ((scheme, solver), df) in enumerate(groups):
        x, f, low, high = ecdf_band(df[column].to_numpy(float))
        if log:
            keep = x > 0
            x, f, low, high = x[keep], f[keep], low[keep], high[keep]
        if x.size:
            x, f = np.r_[x[0], x, right], np.r_[0.0, f, f[-1]]
            low, high = np.r_[0.0, low, low[-1]], np.r_[0.0, high, high[-1]]
        name = scheme if one_solver else f"{scheme} / {solver}"
        c = colour(scheme, k) if one_solver else CYCLE[k % len(CYCLE)]
        band = ax.fill_between(x, low, high, step="post", color=c, alpha=0.18, lw=0)
        band.set_gid(f"band:{name}")
        (line,) = ax.step(x, f, where="post", lw=1.2, color=c, **style(k, len(groups), f))
        tag(line, name)
    for v, name in lines:
        tag(ax.axvline(v, color="gray", ls="--", lw=0.8), name)
    if log:
        log_scale(ax, "x")
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of scenes [-]")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    shade = Patch(color="0.6", alpha=0.35)
    legend(fig, [ax], extra=[(shade, f"{100 * ECDF_CONFIDENCE:g} % pointwise band (shaded)")])
    fig.suptitle(f"ECDF of {label}")
    save_figure(fig, path)


def _obstacle_figure(path: Path, summary: pd.DataFrame) -> bool:
    from voabench.reporting.drawing import legend, new_figure, tag

    cx, cy = "obstacles.0.position.0", "obstacles.0.position.1"
    if cx not in summary.columns or cy not in summary.columns:
        return False
    schemes = list(dict.fromkeys(summary["scheme"]))
    fig, axes = new_figure(1, len(schemes), (2.6, 2.6), share=True, legend_in=1.2)
    for ax, scheme in zip(axes[0], schemes, strict=True):
        df = summary[summary["scheme"] == scheme]
        for outcome, c in OUTCOME_COLOURS.items():
            sel = df[df["outcome"] == outcome]
            if len(sel):
                tag(ax.scatter(sel[cx], sel[cy], s=4, color=c, rasterized=False), outcome)
        ax.set_title(scheme, fontsize=9)
        ax.set_xlabel("obstacle x [m]")
        ax.set_aspect("equal")
    axes[0, 0].set_ylabel("obstacle y [m]")
    legend(fig, list(axes[0]), title="outcome", markerscale=2)
    fig.suptitle("Outcome by the obstacle's drawn position", fontsize=10)
    save_figure(fig, path)
    return True


def _profile_figure(path: Path, summary: pd.DataFrame) -> None:
    """The performance profile over the study's runs: a problem is a scene and scheme, a
    solver's time on it its run's median solve time; a failed or unsolved run never solves."""
    from voabench.reporting.drawing import profile_figure

    keys = ["scenario", "seed", "repeat", "scheme"]
    ok = ~summary["outcome"].isin(["failed", "unsolved"])
    t = summary["solve_us_median"].where(ok)
    times = summary.assign(t=t).set_index([*keys, "solver"])["t"].unstack("solver")
    times = times.reindex(columns=list(dict.fromkeys(summary["solver"])))
    profile_figure(path, times, "problems (a scene and scheme; time: the run's median)")


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    df.to_csv(tmp, index=False)
    os.replace(tmp, path)


@dataclass
class StudyTables:
    """What :func:`study_tables` computed and wrote, for :func:`write_study_outputs`."""

    summary: pd.DataFrame
    manifest: dict[str, Any]
    stats: pd.DataFrame
    pairs: pd.DataFrame
    metrics: pd.DataFrame
    worst: pd.DataFrame
    figures: bool
    names: list[str]
    drawing: Any


def study_tables(out: Path, figures: bool = True) -> StudyTables:
    """Compute the study's statistics from ``summary.parquet`` and write ``stats.csv``,
    ``paired.csv``, ``paired_metrics.csv`` and ``worst_cases.csv``, with ``figures`` drawing
    its figures (on their way when this returns). Nothing of it reads ``worst/``, so it can go
    beside the worst runs' reruns."""
    import pyarrow.parquet as pq

    from voabench.reporting.manifest import read_manifest

    names = pq.read_schema(out / "summary.parquet").names
    wanted = [
        "run_id",
        "scenario",
        "scheme",
        "solver",
        "mode",
        "seed",
        "repeat",
        "outcome",
        "min_distance_m",
        "max_pos_err_m",
        *(m for m in PAIRED_METRICS if m not in ("min_distance_m", "max_pos_err_m")),
        "d1",
        "success_tolerance",
        "sample_index",
    ]
    columns = [c for c in wanted if c in names] + [c for c in names if "." in c]
    summary = pd.read_parquet(out / "summary.parquet", columns=columns)
    manifest = read_manifest(out)
    stats = outcome_rates(summary)
    fig_dir = out / "figures"
    if figures:
        fig_dir.mkdir(exist_ok=True)
    jobs = figure_jobs(fig_dir, summary, stats) if len(summary) and figures else []
    drawing = start_drawing(jobs)  # drawn while the other tables and report.md are written
    pairs = paired(summary)
    metrics = paired_metrics(summary)
    worst = worst_cases(summary, N_WORST)
    _write_csv(stats, out / STATS_FILE)
    _write_csv(pairs, out / PAIRED_FILE)
    _write_csv(metrics, out / PAIRED_METRICS_FILE)
    _write_csv(worst, out / WORST_FILE)
    return StudyTables(
        summary, manifest, stats, pairs, metrics, worst, figures, [j.path.name for j in jobs],
        drawing,
    )  # fmt: skip


def write_study_outputs(
    out: Path, figures: bool = True, tables: StudyTables | None = None
) -> list[str]:
    """Write the study's tables, report and (with ``figures``) figures into ``out``; return the
    names written. ``tables``: what :func:`study_tables` already did for ``out``."""
    from voabench.reporting.document import to_markdown
    from voabench.reporting.markdown import (
        figures_section,
        header_section,
        settings_section,
        versions_section,
    )
    from voabench.reporting.outcomes import outcomes_section

    t = tables if tables is not None and tables.figures == figures else None
    if t is None:
        if tables is not None:
            tables.drawing.wait()
        t = study_tables(out, figures)
    summary, manifest, names = t.summary, t.manifest, t.names
    blocks = [*header_section(summary, manifest), *outcomes_section(summary)]
    blocks += settings_section(manifest)
    if len(summary):
        blocks += study_section(summary, t.stats, t.pairs, t.worst, t.metrics)
        blocks += worst_section(out / WORST_DIR)
    blocks += versions_section(manifest)
    blocks += figures_section([f"figures/{n}" for n in names])
    _write_text(out / "report.md", to_markdown(blocks))
    written = [STATS_FILE, PAIRED_FILE, PAIRED_METRICS_FILE, WORST_FILE]
    if not figures:  # report.html is the report with its figures embedded
        return [*written, "report.md"]
    drawn = {p.name for p in t.drawing.wait()}
    names = [n for n in names if n in drawn]
    _write_text(out / "report.html", study_page(out, manifest, blocks))
    svgs = [f"figures/{Path(n).with_suffix('.svg').name}" for n in names]
    return [*written, "report.md", "report.html", *(f"figures/{f}" for f in names), *svgs]


def figure_jobs(fig_dir: Path, summary: pd.DataFrame, stats: pd.DataFrame) -> list[FigureJob]:
    """The study's figures, to draw into ``fig_dir``."""
    d1 = float(summary["d1"].iloc[0])
    tol = float(summary["success_tolerance"].iloc[0])
    jobs = [
        FigureJob(_success_figure, fig_dir / FIGURES[0], (stats,)),
        FigureJob(
            _ecdf_figure,
            fig_dir / FIGURES[1],
            (summary, "min_distance_m", "min distance [m]", False, [(d1, f"d1 = {d1:g} m")]),
        ),
        FigureJob(
            _ecdf_figure,
            fig_dir / FIGURES[2],
            (
                summary,
                "max_pos_err_m",
                "max position error [m]",
                True,
                [(tol, f"tolerance {tol:g} m")],
            ),
        ),
    ]
    if {"obstacles.0.position.0", "obstacles.0.position.1"} <= set(summary.columns):
        jobs.append(FigureJob(_obstacle_figure, fig_dir / FIGURES[3], (summary,)))
    if "solve_us_median" in summary.columns:
        jobs.append(FigureJob(_profile_figure, fig_dir / FIGURES[4], (summary,)))
    return jobs


def study_page(out: Path, manifest: dict[str, Any], blocks: list[Block]) -> str:
    """The text of a study's ``report.html``: the report's blocks, figures embedded."""
    from voabench.reporting.document import to_html
    from voabench.reporting.html.page import html_page

    title = f"voabench study: {manifest['config']['name']}"
    return html_page(title, to_html(blocks, out), plotly=False)


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
