"""The ``closed_loop`` table: tick, solve and build times of every (scheme, solver) in the loop.

Each (scheme, solver) runs with the Python loop and, where the run allows it, the compiled loop
(:mod:`voabench.sim.compiled`): one row per loop (column ``loop``), their timed runs interleaved
so that a change in the machine's load reaches both alike. The compiled row's ``tick_vs_python``
is its median tick over the Python row's, and is printed with the two ticks. Column ``scene``
names the case; run on the default case (the paper circle), the table also times the scene with
bodies (:func:`~voabench.workflows.bench.case.bodies_case`: the rider's twelve platform bodies
and the arm's link-link pairs) with DAQP, the solver of its target tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import pandas as pd

from voabench.sim import RunResult
from voabench.workflows.bench.case import BenchCase, BenchSettings, bodies_case, run_case

#: the loops a row may be timed with, in row order
LOOPS = ("python", "compiled")
_CONTROL = {"python": "python", "compiled": "auto"}


def _row(scene: str, scheme: str, solver: str, loop: str, runs: list[RunResult]) -> dict:
    tick = [r.ticks.tick_us.to_numpy() for r in runs]
    walls = np.array([r.wall_s for r in runs])
    last = runs[-1].ticks
    return {
        "scene": scene,
        "scheme": scheme,
        "solver": solver,
        "loop": loop,
        "ticks": len(last),
        "tick_us_median": float(np.median([np.median(t) for t in tick])),
        "tick_us_p95": float(np.median([np.percentile(t, 95) for t in tick])),
        "solve_us_median": float(np.median([np.median(r.ticks.solve_us) for r in runs])),
        "build_us_median": float(np.median([np.median(r.ticks.build_us) for r in runs])),
        "ticks_per_s": float(len(last) / np.median(walls)),
        "wall_s": float(np.median(walls)),
        "wall_s_min": float(walls.min()),
        "max_pos_err_m": float(last.pos_err_m.max()),
        "min_distance_m": float(last.min_distance_m.min()),
        "unsolved_ticks": int((last.status != "solved").sum()),
        "tick_vs_python": np.nan,
    }


def _max_deviation(a: RunResult, b: RunResult) -> float:
    """Largest difference of the two runs' joint angles, pose and rates over their ticks."""
    cols = [c for c in a.ticks.columns if c.startswith(("theta", "x_o", "y_o", "heading"))]
    if len(a.ticks) != len(b.ticks):
        return np.inf
    return float(np.max(np.abs(a.ticks[cols].to_numpy() - b.ticks[cols].to_numpy())))


def closed_loop_table(
    case: BenchCase,
    schemes: Sequence[str],
    solvers: Sequence[str],
    repeat: int,
    accuracy: str,
    loops: Sequence[str] = ("python",),
) -> pd.DataFrame:
    """Per (scheme, solver, loop), medians over ``repeat`` timed runs after one warm-up run
    (``loops``: of :data:`LOOPS`)."""
    rows = []
    for scheme in schemes:
        for solver in solvers:
            # auto for the compiled row: a run it cannot take falls back to Python, and is left out
            cases = {
                loop: replace(case, control=replace(case.control, loop=_CONTROL[loop]))
                for loop in loops
            }
            warm = {loop: run_case(c, scheme, solver, accuracy) for loop, c in cases.items()}
            todo = [loop for loop in loops if warm[loop].loop == loop]
            runs: dict[str, list[RunResult]] = {loop: [] for loop in todo}
            for _ in range(repeat):
                for loop in todo:
                    runs[loop].append(run_case(cases[loop], scheme, solver, accuracy))
            found = {loop: _row(case.name, scheme, solver, loop, runs[loop]) for loop in todo}
            if "python" in found and "compiled" in found:
                py, co = found["python"], found["compiled"]
                co["tick_vs_python"] = co["tick_us_median"] / py["tick_us_median"]
                dev = _max_deviation(runs["python"][-1], runs["compiled"][-1])
                print(
                    f"closed_loop {case.name} {scheme}/{solver}: "
                    f"compiled tick {co['tick_us_median']:.2f} us"
                    f" = {co['tick_vs_python']:.2f} x python {py['tick_us_median']:.2f} us"
                    f" (trajectories within {dev:.1e})",
                    flush=True,
                )
            rows.extend(found.values())
    return pd.DataFrame(rows)


def table(case: BenchCase, settings: BenchSettings) -> pd.DataFrame:
    """The ``closed_loop`` table of the command line's schemes and solvers; on the default case
    (the paper circle) also the scene with bodies, with DAQP."""
    frame = closed_loop_table(
        case, settings.schemes, settings.solvers, settings.repeat, settings.accuracy, LOOPS
    )
    if case.name != DEFAULT_SCENE or "daqp" not in settings.solvers:
        return frame
    bodies = closed_loop_table(
        bodies_case(settings.duration),
        settings.schemes,
        ["daqp"],
        settings.repeat,
        settings.accuracy,
        LOOPS,
    )
    return pd.concat([frame, bodies], ignore_index=True)


#: the name of :func:`~voabench.workflows.bench.case.default_case`'s case
DEFAULT_SCENE = "paper_circle/base"
