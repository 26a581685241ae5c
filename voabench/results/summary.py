"""The tidy results table: one :class:`RunSummary` row per run, computed from its tick rows.

Every report and figure is computed from two stored tables: ``summary.csv`` (these rows) and
``ticks.parquet`` (the tick rows they summarise). The columns are those of docs/design.md
(section 10) and more; their order is the field order of :class:`RunSummary`.

Outcome of a run, in this order of precedence:

- ``failed``: the run stopped early (solver crash, non-finite state, ``infeasible: fail``, a
  setup error) or recorded no tick;
- ``collided``: ``min_distance_m < d1``, or ``min_self_distance_m < d1`` (self-collision);
- ``lost_path``: ``max_pos_err_m > success_tolerance``, or, for a task with orientation rows,
  ``max_orientation_err_rad > orientation_tolerance``;
- ``unsolved``: a tick was held (no solution, not even relaxed), or more than the fraction
  ``infeasible_tolerance`` of the ticks had no solution of their own QP (``infeasible_ticks``);
  ``reason`` says which;
- ``disagrees`` (replay mode only): ``max_dev_ref > agreement_tolerance``;
- ``success`` otherwise.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Protocol

import numpy as np
import pandas as pd
from numpy.typing import NDArray

OUTCOMES = ("success", "collided", "lost_path", "unsolved", "disagrees", "failed")

#: shift of the shifted geometric mean of times [µs] (qpbenchmark's 10 µs convention)
SHGEOM_SHIFT_US = 10.0


@dataclass(frozen=True)
class RunSummary:
    """One run of the matrix scenario x scheme x solver x seed x repeat.

    Attributes:
        run_id: ``scenario/scheme/solver`` (plus ``/seed<k>`` and ``/rep<k>`` when those vary).
        scenario, scheme, solver: the run's coordinates (solver is the config's label).
        adapter: registry name of the solver's adapter; accuracy: its profile.
        mode: ``closed_loop`` or ``replay``; reference: replay's driving solver ("" otherwise).
        seed, repeat: the seed and the timing-repetition index.
        ticks: tick rows recorded; expected_ticks: the duration's tick count.
        status: ``ok`` or ``failed`` (the simulator's run status); outcome: see the module.
        reason: why a run failed ("" if it did not).
        max_pos_err_m, rms_pos_err_m, final_pos_err_m: end-effector position error [m].
        max_orientation_err_rad, rms_orientation_err_rad: the tool's orientation error, the
            angle of ``R_d^T R`` per tick [rad]; NaN for a position-only task (no orientation
            rows, no orientation error recorded).
        min_distance_m: smallest obstacle distance of any link of the arm over the run [m]
            (safety is judged on every link, whichever ``links`` get avoidance rows);
        guarded_min_distance_m: the same over the links with avoidance rows only [m];
        min_self_distance_m: smallest link-link distance over the run, surface to surface
            [m] (NaN: the run has no self-collision pairs);
        d1, d2: thresholds.
        collided: ``min_distance_m < d1`` or ``min_self_distance_m < d1``.
        infeasible_ticks: ticks whose QP the solver did not solve (``found`` false).
        relaxed_ticks, hold_ticks: ticks the infeasibility policy relaxed or held.
        pruned_pairs: pairs within d2 whose rows the per-link cap dropped, summed over ticks;
            pruned_inside_d1_ticks: ticks on which a dropped pair lay inside d1.
        max_eq_residual, max_ineq_violation, max_bound_violation: worst violation of the
            applied velocity against the tick's QP.
        iterations_median: median solver iterations (-1 when the backend does not report them).
        solve_us_*: solver-call time per tick [µs]; build_us_median: QP build time;
            tick_us_*: the whole tick.
        wall_s: wall time of the control loop [s] (replay: the solver's total solve time).
        max_dev_ref: replay only, max over ticks of ``|x - x_ref|_inf``; max_primal_residual,
            max_dual_residual, max_duality_gap: replay only, qpsolvers' KKT residuals.
        success_tolerance, agreement_tolerance, infeasible_tolerance: the thresholds the
            outcome used; orientation_tolerance: the largest orientation error of a success
            [rad] (NaN for a position-only task, which has none).
    """

    run_id: str
    scenario: str
    scheme: str
    solver: str
    adapter: str
    accuracy: str
    mode: str
    reference: str
    seed: int
    repeat: int
    ticks: int
    expected_ticks: int
    status: str
    outcome: str
    reason: str
    max_pos_err_m: float
    rms_pos_err_m: float
    final_pos_err_m: float
    max_orientation_err_rad: float
    rms_orientation_err_rad: float
    min_distance_m: float
    guarded_min_distance_m: float
    min_self_distance_m: float
    d1: float
    d2: float
    collided: bool
    infeasible_ticks: int
    relaxed_ticks: int
    hold_ticks: int
    pruned_pairs: int
    pruned_inside_d1_ticks: int
    max_eq_residual: float
    max_ineq_violation: float
    max_bound_violation: float
    iterations_median: float
    solve_us_median: float
    solve_us_p95: float
    solve_us_max: float
    build_us_median: float
    tick_us_median: float
    tick_us_p95: float
    tick_us_max: float
    wall_s: float
    max_dev_ref: float
    max_primal_residual: float
    max_dual_residual: float
    max_duality_gap: float
    success_tolerance: float
    agreement_tolerance: float
    infeasible_tolerance: float
    orientation_tolerance: float

    def row(self) -> dict[str, object]:
        return asdict(self)


SUMMARY_COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(RunSummary))

#: columns that do not depend on timing: equal between two runs of the same config
DETERMINISTIC_COLUMNS: tuple[str, ...] = tuple(
    c
    for c in SUMMARY_COLUMNS
    if not (c.startswith(("solve_us", "tick_us", "build_us")) or c == "wall_s")
)


@dataclass(frozen=True)
class RunCoordinates:
    """What identifies a run, before it has results."""

    run_id: str
    scenario: str
    scheme: str
    solver: str
    adapter: str
    accuracy: str
    mode: str
    reference: str
    seed: int
    repeat: int
    expected_ticks: int
    d1: float
    d2: float
    success_tolerance: float
    agreement_tolerance: float
    infeasible_tolerance: float = 0.0
    #: NaN: the task has no orientation rows
    orientation_tolerance: float = math.nan


class TickTable(Protocol):
    """What :func:`summarize` reads of a run's tick table: a DataFrame, or anything with its
    length, ``columns`` and ``table[name]`` (one column, array-like), such as the simulator's
    :class:`~voabench.sim.TickColumns`."""

    @property
    def columns(self) -> Any: ...

    def __len__(self) -> int: ...

    def __getitem__(self, name: str) -> Any: ...


def _values(ticks: TickTable, name: str) -> NDArray[np.float64]:
    return np.asarray(ticks[name], dtype=float)


def _max(vals: NDArray[np.float64]) -> float:
    vals = vals[~np.isnan(vals)]
    return float(vals.max()) if vals.size else math.nan


def _spread(vals: NDArray[np.float64]) -> tuple[float, float, float]:
    """Median, 95th percentile and maximum of the non-NaN values (NaN if none)."""
    vals = vals[~np.isnan(vals)]
    if not vals.size:
        return math.nan, math.nan, math.nan
    median, p95, top = np.percentile(vals, [50, 95, 100])
    return float(median), float(p95), float(top)


def unsolved_reason(
    n_ticks: int, infeasible_ticks: int, hold_ticks: int, infeasible_tolerance: float
) -> str:
    """Why a run's ticks keep it from success ("" if they do not): held ticks, or more
    unsolved ticks than the fraction ``infeasible_tolerance`` of ``n_ticks``."""
    if hold_ticks > 0:
        return f"{hold_ticks} of {n_ticks} ticks held (no solution, not even relaxed)"
    if infeasible_ticks > infeasible_tolerance * n_ticks:
        return (
            f"{infeasible_ticks} of {n_ticks} ticks without a solution of their QP "
            f"({100 * infeasible_ticks / n_ticks:.3g} % > infeasible_tolerance "
            f"{100 * infeasible_tolerance:g} %)"
        )
    return ""


def outcome_of(
    status: str,
    n_ticks: int,
    min_distance: float,
    d1: float,
    max_err: float,
    success_tolerance: float,
    mode: str,
    max_dev_ref: float,
    agreement_tolerance: float,
    unsolved: str = "",
    max_orientation_err: float = math.nan,
    orientation_tolerance: float = math.nan,
) -> str:
    """The outcome (module docstring); ``unsolved`` is :func:`unsolved_reason`'s text; the
    orientation error counts where ``orientation_tolerance`` is not NaN (a task with
    orientation rows)."""
    if status != "ok" or n_ticks == 0:
        return "failed"
    if min_distance < d1:
        return "collided"
    if not max_err <= success_tolerance:
        return "lost_path"
    if not math.isnan(orientation_tolerance) and not max_orientation_err <= orientation_tolerance:
        return "lost_path"
    if unsolved:
        return "unsolved"
    if mode == "replay" and not (max_dev_ref <= agreement_tolerance):
        return "disagrees"
    return "success"


def summarize(
    coords: RunCoordinates, ticks: TickTable, status: str, reason: str, wall_s: float
) -> RunSummary:
    """The summary row of one run from its tick rows (a DataFrame or another :class:`TickTable`)."""
    n = len(ticks)
    names = set(ticks.columns) if n else set()

    def col(name: str) -> NDArray[np.float64]:
        return _values(ticks, name) if name in names else np.zeros(0)

    def col_max(name: str) -> float:
        return _max(col(name)) if name in names else math.nan

    err = col("pos_err_m")
    max_err = _max(err)
    rms = float(np.sqrt(np.mean(err**2))) if n else math.nan
    final = float(err[-1]) if n else math.nan
    orient = col("orientation_err_rad")
    max_orient = _max(orient) if orient.size else math.nan
    rms_orient = float(np.sqrt(np.mean(orient**2))) if orient.size else math.nan
    min_d = float(np.min(col("min_distance_m"))) if n else math.nan
    guarded = (
        float(np.min(col("guarded_min_distance_m")))
        if "guarded_min_distance_m" in names
        else math.nan
    )
    min_self = (
        float(np.min(col("min_self_distance_m"))) if "min_self_distance_m" in names else math.nan
    )
    # the closest the arm came to anything: an obstacle, an attached body or itself
    closest = min(min_d, min_self) if not math.isnan(min_self) else min_d
    found = np.asarray(ticks["found"], dtype=bool) if n else np.zeros(0, dtype=bool)

    def status_count(name: str) -> int:
        return int(np.asarray(ticks["status"] == name).sum()) if n else 0

    max_dev = col_max("dev_ref")
    it = col("iterations")
    infeasible = int((~found).sum())
    held = status_count("hold")
    unsolved = unsolved_reason(n, infeasible, held, coords.infeasible_tolerance) if n else ""
    solve_us, tick_us = _spread(col("solve_us")), _spread(col("tick_us"))
    outcome = outcome_of(
        status,
        n,
        closest,
        coords.d1,
        max_err,
        coords.success_tolerance,
        coords.mode,
        max_dev,
        coords.agreement_tolerance,
        unsolved,
        max_orient,
        coords.orientation_tolerance,
    )
    return RunSummary(
        **asdict(coords),
        ticks=n,
        status=status,
        outcome=outcome,
        reason=unsolved if outcome == "unsolved" and not reason else reason,
        max_pos_err_m=max_err,
        rms_pos_err_m=rms,
        final_pos_err_m=final,
        max_orientation_err_rad=max_orient,
        rms_orientation_err_rad=rms_orient,
        min_distance_m=min_d,
        guarded_min_distance_m=guarded,
        min_self_distance_m=min_self,
        collided=bool(n and closest < coords.d1),
        infeasible_ticks=infeasible,
        relaxed_ticks=status_count("relaxed"),
        hold_ticks=held,
        pruned_pairs=int(col("pruned_pairs").sum()),
        pruned_inside_d1_ticks=int((col("pruned_inside_d1") > 0).sum()),
        max_eq_residual=col_max("eq_residual"),
        max_ineq_violation=col_max("ineq_violation"),
        max_bound_violation=col_max("bound_violation"),
        iterations_median=float(np.median(it)) if it.size else math.nan,
        solve_us_median=solve_us[0],
        solve_us_p95=solve_us[1],
        solve_us_max=solve_us[2],
        build_us_median=_spread(col("build_us"))[0],
        tick_us_median=tick_us[0],
        tick_us_p95=tick_us[1],
        tick_us_max=tick_us[2],
        wall_s=float(wall_s),
        max_dev_ref=max_dev,
        max_primal_residual=col_max("primal_residual"),
        max_dual_residual=col_max("dual_residual"),
        max_duality_gap=col_max("duality_gap"),
    )


def shifted_geometric_mean(values: np.ndarray, shift: float = SHGEOM_SHIFT_US) -> float:
    """``exp(mean(log(v + shift))) - shift`` of non-negative values (qpbenchmark's shgeom)."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return math.nan
    if np.any(v < 0):
        raise ValueError("shifted geometric mean of negative values")
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


#: the summary's text columns (every other column but ``collided`` is a number)
TEXT_COLUMNS: tuple[str, ...] = (
    "run_id",
    "scenario",
    "scheme",
    "solver",
    "adapter",
    "accuracy",
    "mode",
    "reference",
    "status",
    "outcome",
    "reason",
)


def read_summary(path: str) -> pd.DataFrame:
    """``summary.csv`` with its string columns kept as strings (empty reason stays "")."""
    text_cols = list(TEXT_COLUMNS)
    df = pd.read_csv(
        path,
        dtype={c: str for c in text_cols},
        keep_default_na=False,
        na_values={c: ["", "nan", "NaN"] for c in SUMMARY_COLUMNS if c not in text_cols},
    )
    return df
