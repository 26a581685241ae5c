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
Per-run figures are drawn only for the worst runs, which ``voabench run`` reruns alone with every
tick stored into ``worst/`` (its own report, figures and ticks; a fixed number of runs, see
:data:`voabench.workflows.pipeline.WORST_RERUNS`); the report links them when ``worst/`` is there.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from voabench.reporting.figures import OUTCOME_COLOURS, save_figure
from voabench.reporting.manifest import is_study as is_study
from voabench.results.stats import (
    N_BOOTSTRAP,
    PAIRED_METRICS,
    drawn_columns,
    ecdf,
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


def metrics_section(metrics: pd.DataFrame) -> str:
    """The paired comparisons of continuous metrics (paired_metrics.csv) as Markdown."""
    from voabench.reporting.markdown import table

    if metrics.empty:
        return ""
    out = (
        "\nPaired comparisons of continuous metrics on the same scenes (paired_metrics.csv): "
        "the median over scenes of A - B, its 95 % percentile bootstrap interval "
        f"({N_BOOTSTRAP} resamples of the scenes, seeded), the two-sided Wilcoxon signed-rank p "
        "(zero differences dropped; - where every difference is equal or fewer than 2 scenes "
        "have both values) and Holm's adjustment over every row of the table.\n\n"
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
    out += table(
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
    return out


def study_section(
    summary: pd.DataFrame,
    stats: pd.DataFrame,
    pairs: pd.DataFrame,
    worst: pd.DataFrame,
    metrics: pd.DataFrame | None = None,
) -> str:
    from voabench.reporting.markdown import code, dist, err, table

    n_scenes = summary[["scenario", "seed", "repeat"]].drop_duplicates().shape[0]
    out = (
        "## Study\n\n"
        f"{len(summary)} runs on {n_scenes} random scenes; every scheme and solver ran on the "
        "same scenes. Rates with their Wilson 95 % interval (stats.csv).\n\n"
    )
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
    out += table(
        ["Scheme", "Solver", "Runs", "Success [95 % CI]", "Collided", "Lost path", "Failed"], rows
    )
    out += (
        "\nPaired comparisons of success on the same scenes (paired.csv): counts of scenes where "
        "both succeed, only A, only B, neither; the difference in success rate A - B in "
        "percentage points with Newcombe's 95 % interval for paired proportions (1998, method "
        "10); p from the exact McNemar test (two-sided binomial test of only A out of only A + "
        "only B) and Holm's adjustment over every row of the table.\n\n"
    )
    out += table(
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
    if metrics is not None:
        out += metrics_section(metrics)
    drawn = drawn_columns(worst)
    out += (
        f"\nThe {N_WORST} runs with the smallest obstacle distance per scheme and solver "
        "(worst_cases.csv, with every drawn value); rerun one alone, every tick stored, with "
        "`voabench run CONFIG --only RUN_ID`.\n\n"
    )
    out += table(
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
    return out


def worst_section(worst_dir: Path) -> str:
    """Links to the worst runs rerun with every tick (``worst/``), if they were."""
    if not (worst_dir / "report.md").is_file():
        return ""
    try:
        runs = pd.read_csv(worst_dir / "summary.csv", usecols=["run_id"])["run_id"].tolist()
    except (OSError, ValueError):
        runs = []
    from voabench.reporting.markdown import code

    listed = ", ".join(code(r) for r in runs)
    out = (
        f"## Worst runs, every tick\n\nThe worst run of each scheme and solver ({listed}) "
        f"rerun alone with every tick stored: [{WORST_DIR}/report.md]({WORST_DIR}/report.md), "
        "its tables and figures.\n\n"
    )
    figures = sorted((worst_dir / "figures").glob("*.png"))
    out += "".join(f"![{p.stem}]({WORST_DIR}/figures/{p.name})\n\n" for p in figures)
    return out


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float | np.number) and not isinstance(x, bool)


def _figure(w: float = 7.0, h: float = 4.2) -> tuple[Figure, Any]:
    fig = Figure(figsize=(w, h), dpi=110, layout="constrained")
    return fig, fig.subplots()


def _success_figure(path: Path, stats: pd.DataFrame) -> None:
    s = stats[stats["outcome"] == "success"].reset_index(drop=True)
    fig, ax = _figure()
    labels = [f"{r.scheme}\n{r.solver}" for r in s.itertuples()]
    x = np.arange(len(s))
    ax.bar(x, 100 * s["rate"], color="tab:green", alpha=0.7)
    ax.errorbar(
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
    ax.set_xticks(x, labels)
    ax.set_ylim(0, 100)
    ax.set_ylabel("success [%] (Wilson 95 % interval)")
    ax.set_title("Success rate per scheme and solver")
    save_figure(fig, path)


def _ecdf_figure(
    path: Path, summary: pd.DataFrame, column: str, label: str, log: bool, lines: list[float]
) -> None:
    fig, ax = _figure()
    for (scheme, solver), df in summary.groupby(["scheme", "solver"], sort=False):
        x, y = ecdf(df[column].to_numpy(float))
        if log:
            keep = x > 0
            x, y = x[keep], y[keep]
        name = scheme if summary["solver"].nunique() == 1 else f"{scheme} / {solver}"
        ax.step(x, y, where="post", label=name)
    for v in lines:
        ax.axvline(v, color="gray", ls="--", lw=0.8)
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of scenes")
    ax.set_ylim(0, 1)
    ax.legend()
    ax.set_title(f"ECDF of {label}")
    save_figure(fig, path)


def _obstacle_figure(path: Path, summary: pd.DataFrame) -> bool:
    cx, cy = "obstacles.0.position.0", "obstacles.0.position.1"
    if cx not in summary.columns or cy not in summary.columns:
        return False
    schemes = list(dict.fromkeys(summary["scheme"]))
    fig = Figure(figsize=(3.2 * len(schemes), 3.4), dpi=110, layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(schemes), sharex=True, sharey=True))
    for ax, scheme in zip(axes, schemes, strict=True):
        df = summary[summary["scheme"] == scheme]
        for outcome, colour in OUTCOME_COLOURS.items():
            sel = df[df["outcome"] == outcome]
            if len(sel):
                ax.scatter(sel[cx], sel[cy], s=4, color=colour, label=outcome)
        ax.set_title(scheme)
        ax.set_xlabel("obstacle x [m]")
        ax.set_aspect("equal")
    axes[0].set_ylabel("obstacle y [m]")
    axes[-1].legend(fontsize=7, markerscale=2)
    save_figure(fig, path)
    return True


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    df.to_csv(tmp, index=False)
    os.replace(tmp, path)


def write_study_outputs(out: Path, figures: bool = True) -> list[str]:
    """Write the study's tables, report and (with ``figures``) figures into ``out``; return the
    names written."""
    import pyarrow.parquet as pq

    from voabench.reporting.manifest import read_manifest
    from voabench.reporting.markdown import header_section, settings_section, versions_section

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
    pairs = paired(summary)
    metrics = paired_metrics(summary)
    worst = worst_cases(summary, N_WORST)
    _write_csv(stats, out / STATS_FILE)
    _write_csv(pairs, out / PAIRED_FILE)
    _write_csv(metrics, out / PAIRED_METRICS_FILE)
    _write_csv(worst, out / WORST_FILE)
    fig_dir = out / "figures"
    drawn: list[str] = []
    if len(summary) and figures:
        fig_dir.mkdir(exist_ok=True)
        _success_figure(fig_dir / FIGURES[0], stats)
        d1 = float(summary["d1"].iloc[0])
        _ecdf_figure(
            fig_dir / FIGURES[1], summary, "min_distance_m", "min distance [m]", False, [d1]
        )
        tol = float(summary["success_tolerance"].iloc[0])
        _ecdf_figure(
            fig_dir / FIGURES[2], summary, "max_pos_err_m", "max position error [m]", True, [tol]
        )
        drawn = list(FIGURES[:3])
        if _obstacle_figure(fig_dir / FIGURES[3], summary):
            drawn.append(FIGURES[3])
    parts = [header_section(summary, manifest), settings_section(manifest)]
    if len(summary):
        parts.append(study_section(summary, stats, pairs, worst, metrics))
        parts.append(worst_section(out / WORST_DIR))
    parts.append(versions_section(manifest))
    if drawn:
        parts.append(
            "## Figures\n\n" + "".join(f"![{Path(n).stem}](figures/{n})\n\n" for n in drawn)
        )
    text = "\n".join(p for p in parts if p).rstrip("\n") + "\n"
    tmp = out / f".report.md.tmp-{os.getpid()}"
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out / "report.md")
    tables = [STATS_FILE, PAIRED_FILE, PAIRED_METRICS_FILE, WORST_FILE]
    return [*tables, "report.md", *(f"figures/{f}" for f in drawn)]
