"""The ``python_scheme`` table: a scheme written in Python beside the compiled one it twins.

VOA's Python twin (:class:`~voabench.schemes.twins.VOATwin`, the rows of
``examples/plugins/voa_scheme.py``) runs the Python loop, as every Python scheme does; the
compiled ``voa`` runs the Python loop and, where the solver allows it, the compiled loop; their
timed runs are interleaved. Per row: the median and p95 tick, the median tick and build of the
ticks that have rows (where the Python scheme is called), and the largest difference of the
trajectory from the compiled VOA's in the Python loop (0 where the rows agree bit for bit).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from voabench.schemes.plugin import register_scheme, unregister_scheme
from voabench.schemes.registry import SCHEMES
from voabench.schemes.twins import VOATwin
from voabench.sim import RunResult
from voabench.workflows.bench.case import BenchCase, BenchSettings, run_case

#: (scheme, loop) rows of the table, in order
ROWS = (("voa", "compiled"), ("voa", "python"), (VOATwin.name, "python"))
_CONTROL = {"python": "python", "compiled": "auto"}


def _positions(run: RunResult) -> np.ndarray:
    return run.ticks[["r_x", "r_y", "r_z"]].to_numpy()


def _row(scheme: str, solver: str, loop: str, runs: list[RunResult], ref: RunResult) -> dict:
    tick = [r.ticks.tick_us.to_numpy() for r in runs]
    with_rows = [r.ticks.active_rows.to_numpy() > 0 for r in runs]
    last = runs[-1]
    dev = (
        float(np.max(np.abs(_positions(last) - _positions(ref))))
        if len(last.ticks) == len(ref.ticks)
        else np.inf
    )
    return {
        "scheme": scheme,
        "solver": solver,
        "loop": loop,
        "ticks": len(last.ticks),
        "ticks_with_rows": int(with_rows[-1].sum()),
        "tick_us_median": float(np.median([np.median(t) for t in tick])),
        "tick_us_p95": float(np.median([np.percentile(t, 95) for t in tick])),
        "tick_us_median_with_rows": float(
            np.median(
                [
                    np.median(t[m]) if m.any() else np.nan
                    for t, m in zip(tick, with_rows, strict=True)
                ]
            )
        ),
        "build_us_median_with_rows": float(
            np.median(
                [
                    np.median(r.ticks.build_us.to_numpy()[m]) if m.any() else np.nan
                    for r, m in zip(runs, with_rows, strict=True)
                ]
            )
        ),
        "max_dev_from_compiled_voa_m": dev,
    }


def python_scheme_table(case: BenchCase, solver: str, repeat: int, accuracy: str) -> pd.DataFrame:
    """Medians over ``repeat`` interleaved timed runs of each row of :data:`ROWS`, after one
    warm-up run each."""
    own = VOATwin.name not in SCHEMES
    if own:  # a bench case builds schemes by name
        register_scheme(VOATwin)
    try:
        cases = {
            loop: replace(case, control=replace(case.control, loop=_CONTROL[loop]))
            for _, loop in ROWS
        }
        warm = {key: run_case(cases[key[1]], key[0], solver, accuracy) for key in ROWS}
        todo = [key for key in ROWS if warm[key].loop == key[1]]
        runs: dict[tuple[str, str], list[RunResult]] = {key: [] for key in todo}
        for _ in range(repeat):
            for key in todo:
                runs[key].append(run_case(cases[key[1]], key[0], solver, accuracy))
    finally:
        if own:
            unregister_scheme(VOATwin.name)
    ref = runs[("voa", "python")][-1]
    rows = [_row(scheme, solver, loop, runs[(scheme, loop)], ref) for scheme, loop in todo]
    by = {(r["scheme"], r["loop"]): r for r in rows}
    py, twin = by[("voa", "python")], by[(VOATwin.name, "python")]
    compiled = by.get(("voa", "compiled"))
    beside = f", compiled loop {compiled['tick_us_median']:.2f} us" if compiled else ""
    print(
        f"python_scheme {VOATwin.name}/{solver}: median tick {twin['tick_us_median']:.2f} us "
        f"({twin['tick_us_median_with_rows']:.2f} us on the {twin['ticks_with_rows']} ticks "
        f"with rows) beside the compiled voa's {py['tick_us_median']:.2f} us "
        f"({py['tick_us_median_with_rows']:.2f} us) in the Python loop{beside}; trajectory "
        f"within {twin['max_dev_from_compiled_voa_m']:.1e} m",
        flush=True,
    )
    return pd.DataFrame(rows)


def table(case: BenchCase, settings: BenchSettings) -> pd.DataFrame:
    """The ``python_scheme`` table with DAQP (or the first of the command line's solvers)."""
    solvers = list(settings.solvers)
    solver = "daqp" if "daqp" in solvers or not solvers else solvers[0]
    return python_scheme_table(case, solver, settings.repeat, settings.accuracy)
