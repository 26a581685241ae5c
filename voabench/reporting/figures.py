"""Figures of an output directory, drawn from the stored tables and the manifest alone.

Per scenario, the paper's figure kinds and the ones users of mink, NEO and qpbenchmark expect:

- ``path3d_<scenario>``: the robot's links at evenly spaced instants, the end-effector and
  desired paths, the platform's track and the obstacles with their d1 spheres; one panel per
  scheme (Figs. 7-8). Link positions are recomputed from the stored joint angles and pose with
  the robot rebuilt from the manifest's resolved config by the caller's :class:`SceneModels`.
- ``min_distance_<scenario>``: smallest obstacle-link distance against time with the d1 and
  d2 lines (Fig. 9); one panel per solver, one line per scheme.
- ``pos_error_<scenario>``: position error against time, log scale (Fig. 10).
- ``rates_<scenario>``: joint and wheel rates against the robot's rate limits; one row per
  scheme (its first solver's run).
- ``activity_<scenario>``: active inequality rows and obstacle-link pairs within d2 against
  time, one line per scheme (its first solver's run).

And ``solve_time``: the distribution of per-tick solve times of each solver;
``performance_profile``: the Dolan-Moré profile of the solve times
(:mod:`voabench.results.profiles`), a problem being the k-th tick of a scenario and scheme; and,
when the scenarios place the first obstacle at several positions (a sweep), ``obstacle_map``:
each position coloured by the run's outcome, one panel per (solver, scheme), over the desired
path. Each scenario's figures show its first seed and repetition; a sweep draws the
per-scenario figures of its first :data:`MAX_SCENARIO_FIGURES` scenarios only (the map covers
them all).

Every figure is drawn once and saved twice: ``figures/<name>.png`` for report.md and
``figures/<name>.svg`` for report.html, which embeds it. Every curve has a legend entry, and in
the SVG its group's id is ``curve:<label>`` and its legend text's ``legend:<label>``, so that a
page can match the two. Curves that may overlap differ in line style and marker as well as in
colour. The layout is fixed (margins in inches, the legend in a column of its own): the
constrained layout solver cost more than the drawing. Matplotlib draws through its Agg canvas,
without pyplot, so no display or global backend is touched; it is imported by the functions
that draw. The figures of one output are drawn in parallel in forked processes
(:func:`start_drawing`) while the caller writes its tables and report.md.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd

from voabench.reporting.drawing import (
    CYCLE,
    LINESTYLES,
    MAX_POINTS,
    FigureJob,
    colour,
    legend,
    log_scale,
    new_figure,
    profile_figure,
    save_figure,
    start_drawing,
    style,
    tag,
    thin,
)


class LinkModel(Protocol):
    """What a figure needs of a robot: its joint count and its link polyline."""

    @property
    def n_arm(self) -> int: ...

    def link_points(self, theta: np.ndarray, pose: np.ndarray) -> np.ndarray: ...


class DesiredPath(Protocol):
    """What a figure needs of a task: the desired position at given times."""

    def position(self, t: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class SceneModels:
    """How to rebuild a scenario's robot and desired path from its resolved config."""

    robot: Callable[[Any], LinkModel]
    path: Callable[[Any], DesiredPath]


#: instants at which path3d draws the links
SNAPSHOTS = 12
#: per-scenario figures are drawn for this many scenarios at most (a sweep has hundreds)
MAX_SCENARIO_FIGURES = 4
OUTCOME_COLOURS = {
    "success": "tab:green",
    "collided": "tab:red",
    "lost_path": "tab:orange",
    "unsolved": "tab:brown",
    "disagrees": "tab:purple",
    "failed": "tab:gray",
}


def ordered(values: Any) -> list[str]:
    """The distinct values in the order they first appear."""
    out: list[str] = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def scenario_slugs(summary: pd.DataFrame) -> dict[str, str]:
    """A file-name-safe, unique slug per scenario, in order."""
    slugs: dict[str, str] = {}
    for i, name in enumerate(ordered(summary["scenario"])):
        slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "scenario"
        if slug in slugs.values():
            slug = f"{slug}_{i}"
        slugs[name] = slug
    return slugs


def shown_runs(summary: pd.DataFrame, scenario: str) -> pd.DataFrame:
    """The runs a scenario's figures show: first seed, first repetition, with ticks."""
    df = summary[(summary["scenario"] == scenario) & (summary["ticks"] > 0)]
    if not len(df):
        return df
    return df[(df["seed"] == df["seed"].iloc[0]) & (df["repeat"] == df["repeat"].min())]


def _first_per_scheme(runs: pd.DataFrame) -> pd.DataFrame:
    """One run per scheme: its first solver's."""
    return runs.drop_duplicates("scheme", keep="first")


def figure_scenarios(summary: pd.DataFrame) -> dict[str, str]:
    """Scenario -> slug of the scenarios that get per-scenario figures."""
    slugs = scenario_slugs(summary)
    return dict(list(slugs.items())[:MAX_SCENARIO_FIGURES])


def obstacle_positions(manifest: dict[str, Any]) -> dict[str, tuple[float, float, float]]:
    """Scenario -> position of its first obstacle (scenarios without obstacles left out)."""
    out = {}
    for s in manifest["config"]["resolved"]["scenarios"]:
        if s.get("obstacles"):
            out[s["name"]] = tuple(float(v) for v in s["obstacles"][0]["position"])
    return out


def has_obstacle_map(summary: pd.DataFrame, manifest: dict[str, Any]) -> bool:
    """Whether the scenarios are one task with the obstacle at several positions (a sweep)."""
    pos = obstacle_positions(manifest)
    shown = {s for s in summary["scenario"] if s in pos} if len(summary) else set()
    tasks = {
        repr(s["task"]) for s in manifest["config"]["resolved"]["scenarios"] if s["name"] in shown
    }
    return len({pos[s] for s in shown}) > 1 and len(tasks) == 1


def stores_ticks(manifest: dict[str, Any]) -> bool:
    """Whether any scenario keeps tick rows (``ticks_every`` > 0): tick figures need them."""
    scenarios = manifest["config"]["resolved"]["scenarios"]
    return any(int(s.get("ticks_every", 1)) > 0 for s in scenarios)


#: per-scenario figure kinds, in the order the report shows them
SCENARIO_KINDS = ("path3d", "min_distance", "pos_error", "rates", "activity")


def figure_files(summary: pd.DataFrame, manifest: dict[str, Any] | None = None) -> list[str]:
    """The figure file names (PNG) :func:`write_figures` writes for this summary, in order."""
    names: list[str] = []
    if manifest is not None and not stores_ticks(manifest):
        return ["obstacle_map.png"] if has_obstacle_map(summary, manifest) else []
    for scenario, slug in figure_scenarios(summary).items():
        if len(shown_runs(summary, scenario)):
            names += [f"{kind}_{slug}.png" for kind in SCENARIO_KINDS]
    if (summary["ticks"] > 0).any() if len(summary) else False:
        names += ["solve_time.png", "performance_profile.png"]
    if manifest is not None and has_obstacle_map(summary, manifest):
        names.append("obstacle_map.png")
    return names


# --- per-scenario figures ----------------------------------------------------------------------


def _path3d(
    path: Path, scenario: Any, runs: pd.DataFrame, ticks: pd.DataFrame, models: SceneModels
) -> None:
    robot = models.robot(scenario)
    runs = _first_per_scheme(runs)
    schemes = ordered(runs["scheme"])
    cols = min(len(schemes), 3)
    rows = -(-len(schemes) // cols)
    fig, axes = new_figure(rows, cols, (3.6, 3.6), projection="3d", legend_in=1.7)
    for ax in axes.ravel()[len(schemes) :]:
        ax.set_visible(False)
    obstacles = np.array([o.position for o in scenario.obstacles]).reshape(-1, 3)
    theta_cols = [f"theta_{i}" for i in range(1, robot.n_arm + 1)]
    for k, scheme in enumerate(schemes):
        run = runs[runs["scheme"] == scheme].iloc[0]
        t = ticks[ticks["run_id"] == run["run_id"]]
        ax = axes.ravel()[k]
        idx = np.unique(np.linspace(0, len(t) - 1, SNAPSHOTS).round().astype(int))
        greys = np.linspace(0.75, 0.15, idx.size)
        th = t[theta_cols].to_numpy()
        pose = t[["x_o", "y_o", "heading"]].to_numpy()
        drawn = [
            obstacles,
            np.column_stack([pose[:, :2], np.zeros(len(pose))]),
            t[["r_x", "r_y", "r_z"]].to_numpy(),
            t[["rd_x", "rd_y", "rd_z"]].to_numpy(),
        ]
        links = f"links at {idx.size} instants"
        for g, i in zip(greys, idx, strict=True):
            pts = robot.link_points(th[i], pose[i])
            drawn.append(pts)
            (line,) = ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=str(g), lw=1.2)
            tag(line, links)
        # smooth paths: evenly spaced ticks keep their shape
        every = np.unique(np.linspace(0, len(t) - 1, min(len(t), MAX_POINTS)).astype(int))
        rd = t[["rd_x", "rd_y", "rd_z"]].to_numpy()[every]
        r = t[["r_x", "r_y", "r_z"]].to_numpy()[every]
        tag(ax.plot(*rd.T, "k--", lw=0.9)[0], "desired path")
        tag(ax.plot(*r.T, color="tab:blue", lw=1.2)[0], "end effector")
        base = t[["x_o", "y_o"]].to_numpy()[every]
        tag(ax.plot(base[:, 0], base[:, 1], np.zeros(len(base)), color="tab:green", lw=1.0)[0],
            "platform track")  # fmt: skip
        if obstacles.size:
            tag(
                ax.scatter(*obstacles.T, color="tab:red", s=25, depthshade=False),
                "obstacle",
            )
            u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 9j]
            rad = scenario.avoidance.d1
            for o in obstacles:
                wire = ax.plot_wireframe(
                    o[0] + rad * np.cos(u) * np.sin(v),
                    o[1] + rad * np.sin(u) * np.sin(v),
                    o[2] + rad * np.cos(v),
                    color="tab:red",
                    lw=0.3,
                    alpha=0.5,
                )
                tag(wire, f"d1 = {rad:g} m sphere")
        allpts = np.vstack(drawn)
        lo, hi = allpts.min(axis=0), allpts.max(axis=0)
        pad = 0.05 * float((hi - lo).max()) + 1e-3
        lo, hi = lo - pad, hi + pad
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.locator_params(nbins=4)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(f"{scheme} ({run['solver']}): {run['outcome']}", fontsize=9)
    legend(fig, list(axes.ravel()[: len(schemes)]))
    fig.suptitle(f"{scenario.name}: robot links over time")
    save_figure(fig, path)


def _log_floor(values: pd.Series) -> float | None:
    """A lower limit for a log axis that ignores the first ticks' near-zero values."""
    v = values.to_numpy(dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if not v.size:
        return None
    return float(10.0 ** np.floor(np.log10(np.percentile(v, 1))))


def _per_solver(
    path: Path,
    runs: pd.DataFrame,
    ticks: pd.DataFrame,
    column: str,
    ylabel: str,
    title: str,
    log: bool,
    lines: list[tuple[float, str, str]],
) -> None:
    solvers = ordered(runs["solver"])
    cols = min(len(solvers), 3)
    rows = -(-len(solvers) // cols)
    fig, grid = new_figure(rows, cols, (4.2, 2.8), share=True)
    axes = list(grid.ravel())
    for ax in axes[len(solvers) :]:
        ax.set_visible(False)
    for ax, solver in zip(axes, solvers, strict=False):
        sub = runs[runs["solver"] == solver]
        for k, r in enumerate(sub.itertuples()):
            t = ticks[ticks["run_id"] == r.run_id]
            y = t[column].to_numpy(dtype=float)
            if log:
                y = np.where(y > 0, y, np.nan)
            x, y = thin(t["t"].to_numpy(dtype=float), y)
            (line,) = ax.plot(x, y, lw=1.1, color=colour(r.scheme, k), **style(k, len(sub), y))
            tag(line, r.scheme)
        for value, ls, label in lines:
            tag(ax.axhline(value, ls=ls, color="0.3", lw=0.8), label)
        if log:
            log_scale(ax, "y")
            floor = _log_floor(ticks[ticks["run_id"].isin(set(runs["run_id"]))][column])
            if floor is not None:
                ax.set_ylim(bottom=floor)
        ax.set_title(solver, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in grid[-1]:
        ax.set_xlabel("t [s]")
    for row in grid:
        row[0].set_ylabel(ylabel)
    legend(fig, axes[: len(solvers)], title="scheme")
    fig.suptitle(title)
    save_figure(fig, path)


def rate_columns(ticks: pd.DataFrame) -> list[str]:
    """The stored rate columns ``theta_dot_1..`` in order."""
    cols = [c for c in ticks.columns if re.fullmatch(r"theta_dot_\d+", c)]
    return sorted(cols, key=lambda c: int(c.rsplit("_", 1)[1]))


def _limit_lines(ax: Any, limits: np.ndarray, what: str) -> None:
    for v in ordered(float(x) for x in limits if np.isfinite(x)):
        label = f"limit ±{v:g} rad/s ({what})"
        tag(ax.axhline(v, ls="--", color="0.25", lw=0.9), label)
        tag(ax.axhline(-v, ls="--", color="0.25", lw=0.9), label)


def _rates(
    path: Path, scenario: Any, runs: pd.DataFrame, ticks: pd.DataFrame, models: SceneModels
) -> None:
    """Joint and wheel rates of each scheme's first run against the robot's rate limits."""
    robot = models.robot(scenario)
    n_arm = int(robot.n_arm)
    runs = _first_per_scheme(runs)
    cols = rate_columns(ticks)
    if len(cols) <= n_arm:
        raise ValueError("the ticks hold no wheel rates (theta_dot_*)")
    limits = np.asarray(getattr(robot, "rate_limits", np.full(len(cols), np.inf)), dtype=float)
    fig, axes = new_figure(len(runs), 2, (4.0, 2.2), title=True)
    for i, r in enumerate(runs.itertuples()):
        t = ticks[ticks["run_id"] == r.run_id]
        x = t["t"].to_numpy(dtype=float)
        for panel, (sel, what) in enumerate(
            ((range(n_arm), "joint"), (range(n_arm, len(cols)), "wheel"))
        ):
            ax = axes[i, panel]
            for k, j in enumerate(sel):
                xs, y = thin(x, t[cols[j]].to_numpy(dtype=float))
                c = CYCLE[k % len(CYCLE)]
                (line,) = ax.plot(xs, y, lw=1.0, color=c, **style(k, len(sel), y))
                tag(line, f"{what} {k + 1}")
            _limit_lines(ax, limits[list(sel)], f"{what}s")
            ax.set_title(f"{r.scheme} ({r.solver}): {what} rates", fontsize=9)
            ax.set_ylabel(f"{what} rate [rad/s]")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    legend(fig, list(axes.ravel()))
    fig.suptitle(f"{scenario.name}: joint and wheel rates against their limits")
    save_figure(fig, path)


#: vertical offset between the k-th and the (k+1)-th scheme's curve in the activity figure:
#: counts are integers, so equal counts of two schemes would hide each other
ACTIVITY_OFFSET = 0.08


def _activity(path: Path, scenario: Any, runs: pd.DataFrame, ticks: pd.DataFrame) -> None:
    """Active inequality rows and pairs within d2 against time, one curve per scheme."""
    runs = _first_per_scheme(runs)
    panels = [
        (c, label)
        for c, label in (
            ("active_rows", "active inequality rows"),
            ("pairs_within_d2", f"pairs within d2 = {scenario.avoidance.d2:g} m"),
        )
        if c in ticks.columns
    ]
    if not panels:
        raise ValueError("the ticks hold no active_rows column")
    fig, axes = new_figure(len(panels), 1, (6.0, 2.2))
    for ax, (column, label) in zip(axes[:, 0], panels, strict=True):
        for k, r in enumerate(runs.itertuples()):
            t = ticks[ticks["run_id"] == r.run_id]
            x, y = thin(t["t"].to_numpy(dtype=float), t[column].to_numpy(dtype=float))
            (line,) = ax.plot(
                x,
                y + k * ACTIVITY_OFFSET,
                lw=1.0,
                drawstyle="steps-post",
                color=colour(r.scheme, k),
                **style(k, len(runs), y),
            )
            tag(line, f"{r.scheme} ({r.solver})")
        ax.set_ylabel(f"{label} [count]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    legend(fig, list(axes[:, 0]), title="scheme")
    fig.suptitle(
        f"{scenario.name}: active rows and close pairs (curve k drawn {ACTIVITY_OFFSET:g} k "
        "higher, so that equal counts stay visible)",
        fontsize=9,
    )
    save_figure(fig, path)


# --- figures over every run ---------------------------------------------------------------------


def _solve_times(path: Path, summary: pd.DataFrame, ticks: pd.DataFrame) -> None:
    fig, axes = new_figure(1, 1, (5.0, 3.0), legend_in=2.3)
    ax = axes[0, 0]
    data = {}
    for solver in ordered(summary["solver"]):
        ids = set(summary[summary["solver"] == solver]["run_id"])
        v = ticks[ticks["run_id"].isin(ids)]["solve_us"].to_numpy(dtype=float)
        v = v[np.isfinite(v) & (v > 0)]
        if v.size:
            data[solver] = v
    if data:
        lo = min(v.min() for v in data.values())
        hi = max(v.max() for v in data.values())
        bins = np.geomspace(lo, hi * 1.0001, 60) if hi > lo else 10
        for k, (solver, v) in enumerate(data.items()):
            *_, patches = ax.hist(
                v,
                bins=bins,
                histtype="step",
                lw=1.3,
                color=CYCLE[k % len(CYCLE)],
                ls=LINESTYLES[k % len(LINESTYLES)],
            )
            tag(patches[0], f"{solver} (median {np.median(v):.1f} µs)")
        log_scale(ax, "x")
    ax.set_xlabel("solve time per tick [µs]")
    ax.set_ylabel("ticks [count]")
    ax.grid(alpha=0.3)
    legend(fig, [ax], title="solver")
    fig.suptitle("Solve-time distribution per solver")
    save_figure(fig, path)


def tick_times(summary: pd.DataFrame, ticks: pd.DataFrame) -> pd.DataFrame:
    """Solve times [µs] of every tick problem (rows: scenario, scheme, seed, repeat, tick) per
    solver (columns); NaN where the solver found no solution or its run stopped earlier."""
    keys = ["scenario", "scheme", "seed", "repeat"]
    found = ticks["found"] if "found" in ticks.columns else ticks["status"] == "solved"
    rows = ticks.loc[found.to_numpy(dtype=bool), ["run_id", "tick", "solve_us"]]
    runs = summary[["run_id", "solver", *keys]]
    df = rows.merge(runs, on="run_id")
    times = df.set_index([*keys, "tick", "solver"])["solve_us"].unstack("solver")
    # every tick a run of any solver was meant to reach is a problem
    expected = summary[summary["ticks"] > 0].groupby(keys, sort=False)["ticks"].max()
    index = pd.MultiIndex.from_tuples(
        [(*k, i) for k, n in expected.items() for i in range(int(n))], names=[*keys, "tick"]
    )
    solvers = ordered(summary["solver"])
    return times.reindex(index=index, columns=solvers)


def _tick_profile(path: Path, summary: pd.DataFrame, ticks: pd.DataFrame) -> None:
    profile_figure(path, tick_times(summary, ticks), "tick problems (k-th tick of a scene)")


def _obstacle_map(
    path: Path, summary: pd.DataFrame, manifest: dict[str, Any], models: SceneModels
) -> None:
    """Outcome of every run at its obstacle's (x, y), one panel per (solver, scheme)."""
    from voabench.reporting.manifest import scenario_config

    pos = obstacle_positions(manifest)
    df = summary[summary["scenario"].isin(list(pos))].copy()
    df = df[(df["seed"] == df["seed"].iloc[0]) & (df["repeat"] == df["repeat"].min())]
    schemes, solvers = ordered(df["scheme"]), ordered(df["solver"])
    fig, axes = new_figure(len(solvers), len(schemes), (3.2, 3.0), share=True, legend_in=1.4)
    first = scenario_config(manifest, df["scenario"].iloc[0])
    desired = models.path(first).position(np.linspace(0.0, first.duration, 400))
    xy = np.array([pos[s][:2] for s in df["scenario"]])
    for i, solver in enumerate(solvers):
        for j, scheme in enumerate(schemes):
            ax = axes[i, j]
            sel = ((df["solver"] == solver) & (df["scheme"] == scheme)).to_numpy()
            tag(ax.plot(desired[:, 0], desired[:, 1], color="0.6", lw=1.0)[0], "desired path")
            sub = df[sel]
            for outcome, c in OUTCOME_COLOURS.items():
                m = (sub["outcome"] == outcome).to_numpy()
                if m.any():
                    pts = xy[sel][m]
                    tag(ax.scatter(pts[:, 0], pts[:, 1], s=28, color=c), outcome)
            rate = float((sub["outcome"] == "success").mean()) if len(sub) else float("nan")
            ax.set_title(f"{scheme} / {solver}: {100 * rate:.0f}% success ({len(sub)})", fontsize=9)
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            if i == len(solvers) - 1:
                ax.set_xlabel("obstacle x [m]")
            if j == 0:
                ax.set_ylabel("obstacle y [m]")
    legend(fig, list(axes.ravel()), title="outcome")
    fig.suptitle("Outcome by obstacle position")
    save_figure(fig, path)


def figure_jobs(out: Path, models: SceneModels) -> list[FigureJob]:
    """The figures of ``out``, from its stored tables and manifest, to draw into ``figures/``
    (created; files there are replaced by name and nothing else is touched)."""
    from voabench.reporting.manifest import read_manifest, scenario_config
    from voabench.results.summary import read_summary

    summary = read_summary(str(out / "summary.csv"))
    manifest = read_manifest(out)
    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    jobs: list[FigureJob] = []
    if not stores_ticks(manifest):
        if has_obstacle_map(summary, manifest):
            jobs.append(
                FigureJob(_obstacle_map, fig_dir / "obstacle_map.png", (summary, manifest, models))
            )
        return jobs
    ticks = pd.read_parquet(out / "ticks.parquet", columns=_tick_columns(out))
    ticks["run_id"] = ticks["run_id"].astype(str)
    for scenario, slug in figure_scenarios(summary).items():
        runs = shown_runs(summary, scenario)
        if not len(runs):
            continue
        cfg = scenario_config(manifest, scenario)
        mine = ticks[ticks["run_id"].isin(set(runs["run_id"]))]
        d1, d2 = cfg.avoidance.d1, cfg.avoidance.d2
        tol = cfg.success_tolerance
        jobs += [
            FigureJob(_path3d, fig_dir / f"path3d_{slug}.png", (cfg, runs, mine, models)),
            FigureJob(
                _per_solver,
                fig_dir / f"min_distance_{slug}.png",
                (runs, mine, "min_distance_m", "min distance [m]",
                 f"{scenario}: smallest obstacle-link distance", False,
                 [(d1, "--", f"d1 = {d1:g} m"), (d2, ":", f"d2 = {d2:g} m")]),
            ),
            FigureJob(
                _per_solver,
                fig_dir / f"pos_error_{slug}.png",
                (runs, mine, "pos_err_m", "position error [m]",
                 f"{scenario}: end-effector position error", True,
                 [(tol, "--", f"tolerance {tol:g} m")]),
            ),
            FigureJob(_rates, fig_dir / f"rates_{slug}.png", (cfg, runs, mine, models)),
            FigureJob(_activity, fig_dir / f"activity_{slug}.png", (cfg, runs, mine)),
        ]  # fmt: skip
    if len(summary) and (summary["ticks"] > 0).any():
        jobs.append(FigureJob(_solve_times, fig_dir / "solve_time.png", (summary, ticks)))
        jobs.append(FigureJob(_tick_profile, fig_dir / "performance_profile.png", (summary, ticks)))
    if has_obstacle_map(summary, manifest):
        jobs.append(
            FigureJob(_obstacle_map, fig_dir / "obstacle_map.png", (summary, manifest, models))
        )
    return jobs


def _tick_columns(out: Path) -> list[str]:
    """The tick columns the figures read (not the ``d_<pair>`` ones: a scene of many listed
    obstacles stores thousands)."""
    import pyarrow.parquet as pq

    return [c for c in pq.read_schema(out / "ticks.parquet").names if not c.startswith("d_")]


def write_figures(out: Path, models: SceneModels) -> list[Path]:
    """(Re)draw every figure of ``out`` from its stored tables and manifest; return the PNG
    files written (each has its SVG beside it).

    ``models`` rebuilds each scenario's robot and path from its resolved config.
    """
    return start_drawing(figure_jobs(out, models)).wait()
