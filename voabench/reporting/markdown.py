"""``report.md``: the Markdown report of an output directory, in the manner of qpbenchmark's.

A header (config, hash, command, machine, versions), the settings of every scenario, results by
scheme and by solver — success, accuracy, the shifted geometric mean (shift 10 µs) and
percentiles of solve and tick times — every run, the failures with their reasons, and the
figures. It is a pure function of ``summary.csv``, ``ticks.parquet`` and ``manifest.json``:
``voabench report DIR`` rewrites it byte for byte.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from voabench.config.sample import distribution_text
from voabench.config.schema import task_model
from voabench.reporting.document import (
    Block,
    Bullets,
    Em,
    Figures,
    Heading,
    Para,
    Table,
    code,
    to_markdown,
)
from voabench.reporting.figures import figure_files, ordered
from voabench.reporting.manifest import read_manifest
from voabench.reporting.outcomes import outcomes_section
from voabench.results.summary import OUTCOMES, SHGEOM_SHIFT_US, read_summary, shifted_geometric_mean


def _num(x: Any, spec: str) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format(v, spec)


def err(x: Any) -> str:
    return _num(x, ".2e")


def dist(x: Any) -> str:
    return _num(x, ".4f")


def us(x: Any) -> str:
    return _num(x, ".1f")


def _header(summary: pd.DataFrame, manifest: dict[str, Any]) -> list[Block]:
    cfg = manifest["config"]
    mach = manifest["machine"]
    counts = summary["outcome"].value_counts()
    outcome_text = ", ".join(f"{int(counts[o])} {o}" for o in OUTCOMES if o in counts)
    modes = ", ".join(ordered(summary["mode"])) or "-"
    rows = [
        ("Config", code(cfg["source"] or cfg["name"])),
        ("Config hash", code(cfg["hash"][:16])),
        ("Mode", modes),
        ("Runs", f"{len(summary)} ({outcome_text})" if len(summary) else "0"),
        ("Created", manifest["created"]),
        ("Command", code(" ".join(manifest["command"])) if manifest["command"] else "-"),
        ("voabench", manifest["voabench"]),
        ("Python", f"{mach['python']} ({mach['python_implementation']})"),
        ("CPU", f"{mach['cpu']} ({mach['cpu_count']} logical cores, {mach['architecture']})"),
        ("Platform", mach["platform"]),
    ]
    out: list[Block] = [Heading(1, f"voabench report: {cfg['name']}")]
    if cfg.get("description"):
        out.append(Para((str(cfg["description"]),)))
    return [*out, Table(["", ""], rows, ["l", "l"])]


class _Drawn(str):
    """A drawn variable's distribution standing in for its value in the settings table (its
    repr is its text, so that a list holding it reads ``[uniform [0, 0.45], -0.05, 0.85]``)."""

    spec: dict[str, Any]

    def __new__(cls, spec: dict[str, Any]) -> _Drawn:
        self = super().__new__(cls, distribution_text(spec))
        self.spec = spec
        return self

    def __repr__(self) -> str:
        return str(self)


def _with_drawn(scenario: dict[str, Any], variables: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``scenario`` with each drawn key's value replaced by its distribution."""
    out = copy.deepcopy(scenario)
    for key, spec in variables.items():
        parts = [int(p) if p.isdigit() else p for p in key.split(".")]
        node: Any = out
        for part in parts[:-1]:
            try:
                node = node[part]
            except (KeyError, IndexError, TypeError):
                node = None
                break
        try:
            if node is not None and (isinstance(node, dict) or parts[-1] < len(node)):
                node[parts[-1]] = _Drawn(spec)
        except TypeError:
            pass
    return out


def _setting_cell(value: Any, scale: float = 1.0) -> Any:
    """A settings value, or a drawn one's distribution (in the column's units)."""
    if isinstance(value, _Drawn):
        return distribution_text(value.spec, scale) if scale != 1.0 else str(value)
    return value * scale if scale != 1.0 else value


def _task_cell(base: dict[str, Any], drawn: Any) -> str:
    if isinstance(drawn, _Drawn):
        return str(drawn)
    model = task_model(base)
    if drawn == base:
        return model.summary()
    fields = {k: drawn[k] if k in drawn else v for k, v in model}
    return type(model).model_construct(**fields).summary()


def _obstacles_cell(obstacles: Any) -> str:
    if isinstance(obstacles, _Drawn):
        return str(obstacles)
    texts = []
    for o in obstacles:
        if isinstance(o, _Drawn):
            texts.append(str(o))
        else:
            texts.append(str(o["position"]) + (f" r={o['radius']}" if o["radius"] else ""))
    return "; ".join(texts) or "none"


def _at(section: Any, key: str) -> Any:
    """``section[key]``, or the section's distribution where the whole section is drawn."""
    return section if isinstance(section, _Drawn) else section[key]


def _settings(manifest: dict[str, Any]) -> list[Block]:
    resolved = manifest["config"]["resolved"]
    variables = (resolved.get("sample") or {}).get("vars", {})
    rows = []
    for base in resolved["scenarios"]:
        s = _with_drawn(base, variables)
        duration = _at(s["control"], "duration")
        if duration is None:
            duration = _at(s["task"], "duration")
        warm = s["warm_start"]
        rows.append(
            (
                s["name"],
                _task_cell(base["task"], s["task"]),
                _setting_cell(duration),
                _setting_cell(_at(s["control"], "dt"), 1e3),
                _setting_cell(_at(s["control"], "feedback_gain")),
                _setting_cell(_at(s["limits"], "p")),
                _setting_cell(_at(s["avoidance"], "d1")),
                _setting_cell(_at(s["avoidance"], "d2")),
                _obstacles_cell(s["obstacles"]),
                _setting_cell(s["infeasible"]),
                _setting_cell(s["accuracy"]),
                warm if isinstance(warm, _Drawn) else "yes" if warm else "no",
            )
        )
    return [
        Heading(2, "Settings"),
        Table(
            [
                "Scenario",
                "Task",
                "Duration [s]",
                "dt [ms]",
                "k_p [1/s]",
                "p",
                "d1 [m]",
                "d2 [m]",
                "Obstacles [m]",
                "Infeasible",
                "Accuracy",
                "Warm start",
            ],
            rows,
            list("llrrrrrrlll") + ["l"],
        ),
        *_sampled(resolved.get("sample")),
        _solver_settings(manifest),
    ]


#: how each ``sample.method`` draws scene i, for the report
_METHOD_TEXT = {
    "random": "scene i from its own generator, default_rng(SeedSequence(seed, spawn_key=(i,)))",
    "sobol": "scene i = point i of the scrambled Sobol' sequence seeded with the seed",
    "lhs": "scene i = row i of one scrambled Latin hypercube design of n points",
}


def _sampled(sample: dict[str, Any] | None) -> list[Block]:
    """The drawn variables of a study and their distributions (its ``sample:``)."""
    if not sample:
        return []
    method = sample.get("method", "random")
    intro = (
        f"{sample['n']} scenes drawn with seed {sample['seed']}, method {method} "
        f"({_METHOD_TEXT.get(method, method)}); a drawn value shows as its distribution above."
    )
    return [
        Para((intro,)),
        Table(
            ["Drawn variable", "Distribution"],
            [(code(k), distribution_text(v)) for k, v in sample["vars"].items()],
            ["l", "l"],
        ),
    ]


def _solver_settings(manifest: dict[str, Any]) -> Table:
    """One row per solver label: its adapter, accuracy profile and options."""
    rows: dict[str, tuple[str, ...]] = {}
    for s in manifest["config"]["resolved"]["scenarios"]:
        specs = list(s["solvers"]) + ([s["reference"]] if s["mode"] == "replay" else [])
        for spec in specs:
            options = ", ".join(f"{k}={v}" for k, v in sorted(spec["options"].items())) or "-"
            role = "reference" if s["mode"] == "replay" and spec is s["reference"] else "solver"
            rows.setdefault(
                spec["name"],
                (spec["name"], role, spec["solver"], spec["accuracy"] or s["accuracy"], options),
            )
    return Table(
        ["Solver", "Role", "Adapter", "Accuracy", "Options"], list(rows.values()), ["l"] * 5
    )


def _count(df: pd.DataFrame, outcome: str) -> int:
    return int((df["outcome"] == outcome).sum())


def _by_scheme(summary: pd.DataFrame) -> list[Block]:
    rows = []
    for scheme in ordered(summary["scheme"]):
        df = summary[summary["scheme"] == scheme]
        rows.append(
            (
                scheme,
                len(df),
                _count(df, "success"),
                f"{100 * _count(df, 'success') / len(df):.0f}%",
                _count(df, "collided"),
                _count(df, "lost_path"),
                _count(df, "unsolved"),
                _count(df, "failed"),
                err(df["max_pos_err_m"].max()),
                err(df["rms_pos_err_m"].max()),
                dist(df["min_distance_m"].min()),
                int(df["infeasible_ticks"].sum()),
            )
        )
    return [
        Heading(2, "Results by scheme"),
        Para(
            (
                "Worst run of each scheme over every scenario and solver: largest maximum and "
                "RMS position error, smallest obstacle distance; infeasible ticks summed.",
            )
        ),
        Table(
            [
                "Scheme",
                "Runs",
                "Success",
                "Success rate",
                "Collided",
                "Lost path",
                "Unsolved",
                "Failed",
                "Max error [m]",
                "RMS error [m]",
                "Min distance [m]",
                "Infeasible ticks",
            ],
            rows,
        ),
    ]


def _repetitions(summary: pd.DataFrame) -> list[Block]:
    """Wall time of each experiment over its repetitions (the paper's Table I), if repeated."""
    if "repeat" not in summary.columns or summary["repeat"].max() < 1:
        return []
    rows = []
    keys = ["scenario", "scheme", "solver"]
    for key, df in summary[summary["ticks"] > 0].groupby(keys, sort=False):
        w = df["wall_s"].to_numpy(dtype=float)
        rows.append(
            (
                *key,
                len(w),
                f"{w.mean():.4f}",
                f"{w.std(ddof=1) if len(w) > 1 else 0.0:.4f}",
                f"{w.min():.4f}",
                f"{w.max():.4f}",
            )
        )
    return [
        Heading(2, "Wall time over repetitions"),
        Para(
            (
                "Wall time of the whole experiment (the control loop, excluding table writing) "
                "over its repetitions: mean, sample standard deviation, fastest and slowest [s].",
            )
        ),
        Table(
            ["Scenario", "Scheme", "Solver", "Runs", "Mean [s]", "Std [s]", "Min [s]", "Max [s]"],
            rows,
        ),
    ]


def _times(ticks: pd.DataFrame, run_ids: Iterable[str], column: str) -> np.ndarray:
    if column not in ticks.columns:
        return np.zeros(0)
    sel = ticks[ticks["run_id"].isin(set(run_ids))][column].to_numpy(dtype=float)
    return sel[~np.isnan(sel)]


def _pcts(v: np.ndarray) -> list[str]:
    if v.size == 0:
        return ["-"] * 4
    return [us(np.percentile(v, q)) for q in (50, 95, 99)] + [us(v.max())]


def _stored_ticks_note(manifest: dict[str, Any]) -> str:
    """How many ticks ``ticks.parquet`` holds per run (key ``ticks_every``)."""
    every = sorted(
        {int(s.get("ticks_every", 1)) for s in manifest["config"]["resolved"]["scenarios"]}
    )
    if every == [1]:
        return "Times over every tick of every run of the solver."
    if every == [0]:
        return (
            "No tick is stored (ticks_every: 0): the time columns below are empty; "
            "summary.csv's per-run medians use every tick."
        )
    return (
        "Times over the stored ticks of every run of the solver: ticks.parquet keeps one tick "
        f"in {' / '.join(str(e) for e in every)} and each run's last (key ticks_every), so the "
        "percentiles and maxima are those of that sample; summary.csv's columns use every tick."
    )


def _by_solver(summary: pd.DataFrame, ticks: pd.DataFrame, manifest: dict[str, Any]) -> list[Block]:
    solvers = ordered(summary["solver"])
    stats = {}
    for solver in solvers:
        df = summary[summary["solver"] == solver]
        solve = _times(ticks, df["run_id"], "solve_us")
        tick = _times(ticks, df["run_id"], "tick_us")
        stats[solver] = (
            df,
            solve,
            tick,
            shifted_geometric_mean(solve),
            shifted_geometric_mean(tick),
        )
    finite = [v[3] for v in stats.values() if not math.isnan(v[3])]
    best = min(finite) if finite else math.nan
    rows = []
    for solver, (df, solve, tick, sg_solve, sg_tick) in stats.items():
        rel = (
            (sg_solve + SHGEOM_SHIFT_US) / (best + SHGEOM_SHIFT_US)
            if not math.isnan(sg_solve)
            else math.nan
        )
        rows.append(
            (
                solver,
                ", ".join(ordered(df["adapter"])),
                ", ".join(ordered(df["accuracy"])),
                len(df),
                f"{100.0 * _count(df, 'success') / len(df):.0f}%",
                err(df["max_pos_err_m"].max()),
                int(df["infeasible_ticks"].sum()),
                us(sg_solve),
                _num(rel, ".2f"),
                *_pcts(solve),
                us(sg_tick),
                *_pcts(tick)[:2],
            )
        )
    intro = (
        f"{_stored_ticks_note(manifest)} Shifted geometric mean with a shift of "
        f"{SHGEOM_SHIFT_US:g} µs (qpbenchmark's convention); ",
        Em("rel."),
        " is the ratio of shifted means to the fastest solver's (1.00 = fastest).",
    )
    return [
        Heading(2, "Results by solver"),
        Para(intro),
        Table(
            [
                "Solver",
                "Adapter",
                "Accuracy",
                "Runs",
                "Success",
                "Max error [m]",
                "Infeasible ticks",
                "Solve shgeom [µs]",
                "rel.",
                "Solve p50 [µs]",
                "Solve p95 [µs]",
                "Solve p99 [µs]",
                "Solve max [µs]",
                "Tick shgeom [µs]",
                "Tick p50 [µs]",
                "Tick p95 [µs]",
            ],
            rows,
            list("lll") + ["r"] * 13,
        ),
    ]


def _runs(summary: pd.DataFrame) -> list[Block]:
    replay = bool((summary["mode"] == "replay").any())
    # only full-pose runs have an orientation error: a position-only report stays as it was
    pose = "max_orientation_err_rad" in summary and summary["max_orientation_err_rad"].notna().any()
    header = [
        "Run",
        "Outcome",
        "Ticks",
        "Max error [m]",
        "RMS error [m]",
        "Final error [m]",
        "Min distance [m]",
        "Infeasible",
        "Relaxed",
        "Max eq. residual",
        "Solve p50 [µs]",
        "Solve p95 [µs]",
        "Tick p50 [µs]",
    ]
    if pose:
        header.insert(6, "Max orient. error [rad]")
    if replay:
        header.append("Max dev. ref")
    rows = []
    for r in summary.itertuples(index=False):
        row = [
            code(r.run_id),
            r.outcome,
            int(r.ticks),
            err(r.max_pos_err_m),
            err(r.rms_pos_err_m),
            err(r.final_pos_err_m),
            dist(r.min_distance_m),
            int(r.infeasible_ticks),
            int(r.relaxed_ticks),
            err(r.max_eq_residual),
            us(r.solve_us_median),
            us(r.solve_us_p95),
            us(r.tick_us_median),
        ]
        if pose:
            row.insert(6, err(r.max_orientation_err_rad))
        if replay:
            row.append(err(r.max_dev_ref))
        rows.append(row)
    out: list[Block] = [
        Heading(2, "Runs"),
        Table(header, rows, ["l", "l"] + ["r"] * (len(header) - 2)),
    ]
    failed = summary[summary["reason"].astype(str) != ""]
    if len(failed):
        out += [
            Heading(3, "Failures"),
            Bullets(
                [
                    (code(r.run_id), ": " + " ".join(str(r.reason).splitlines()))
                    for r in failed.itertuples()
                ]
            ),
        ]
    return out


def _versions(manifest: dict[str, Any]) -> list[Block]:
    pkgs = Table(
        ["Package", "Version"],
        [(k, v or "not installed") for k, v in manifest["packages"].items()],
        ["l", "l"],
    )
    solvers = Table(
        ["Adapter", "Backend", "Version", "Warm start", "Persistent"],
        [
            (
                s["name"],
                s["backend"],
                s["version"] or "-",
                "yes" if s["supports_warm_start"] else "no",
                "yes" if s["persistent"] else "no",
            )
            for s in manifest["solvers"]
        ],
        ["l", "l", "l", "l", "l"],
    )
    return [Heading(2, "Versions"), pkgs, solvers]


def figures_section(names: Sequence[str]) -> list[Block]:
    """The figures (PNG paths relative to the report)."""
    if not names:
        return []
    return [Heading(2, "Figures"), Figures(list(names))]


def report_blocks(
    summary: pd.DataFrame, ticks: pd.DataFrame, manifest: dict[str, Any], figures: bool = True
) -> list[Block]:
    """The report's content; ``Html`` blocks stand for the page's replay (``figures``: with
    the section that shows the figures)."""
    out = [*_header(summary, manifest), *outcomes_section(summary), *_settings(manifest)]
    if len(summary):
        out += [*_by_scheme(summary), *_by_solver(summary, ticks, manifest)]
        out += [*_repetitions(summary), *_runs(summary)]
    shown = [f"figures/{n}" for n in figure_files(summary, manifest)] if figures else []
    return [*out, *_versions(manifest), *figures_section(shown)]


def render(
    summary: pd.DataFrame, ticks: pd.DataFrame, manifest: dict[str, Any], figures: bool = True
) -> str:
    """The report's text (``figures``: with the section that shows the figures)."""
    return to_markdown(report_blocks(summary, ticks, manifest, figures))


def read_ticks(out: Path) -> pd.DataFrame:
    """``out/ticks.parquet`` without its ``d_<pair>`` columns, which the reports do not show
    (a scene of 2,000 listed obstacles stores 12,000 of them; the replay reads its own)."""
    import pyarrow.parquet as pq

    path = out / "ticks.parquet"
    names = pq.read_schema(path).names
    return pd.read_parquet(path, columns=[c for c in names if not c.startswith("d_")])


def load_tables(out: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]]:
    """``(summary, ticks, manifest)`` of an output directory."""
    summary = read_summary(str(out / "summary.csv"))
    return summary, read_ticks(out), read_manifest(out)


def write_report(out: Path, figures: bool = True) -> Path:
    """(Re)write ``out/report.md`` from the stored tables and manifest (``figures``: linking
    the figures the figure step draws)."""
    summary, ticks, manifest = load_tables(out)
    text = render(summary, ticks, manifest, figures)
    path = out / "report.md"
    tmp = out / f".report.md.tmp-{os.getpid()}"
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def header_section(summary: pd.DataFrame, manifest: dict[str, Any]) -> list[Block]:
    """The report's title, config and machine table."""
    return _header(summary, manifest)


def settings_section(manifest: dict[str, Any]) -> list[Block]:
    """The report's table of scenario and solver settings."""
    return _settings(manifest)


def versions_section(manifest: dict[str, Any]) -> list[Block]:
    """The report's package and solver versions."""
    return _versions(manifest)
