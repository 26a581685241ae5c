"""Closed-loop mode: one scheme and one solver drive their own robot (docs/design.md, section 8).

The loop keeps Python work per tick to a handful of calls: the builder fills its arrays in one
compiled call, the solver is called on views of them, and one more compiled call
(:func:`~voabench.sim.step.finish_tick`) checks the solution against the QP, integrates the
state and writes the tick's record row.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from qpsolvers import Problem, Solution

from voabench._support.checks import finite_vector
from voabench.kernel.record import RecordF, RecordLayout
from voabench.kernel.tick import TickF
from voabench.schemes.builder import ProblemBuilder, copy_problem, relaxed_problem
from voabench.schemes.plugin import SchemeRowsError
from voabench.schemes.tick_kernel import build_tick_from
from voabench.sim.record import (
    FAILED,
    HOLD,
    RELAXED,
    SOLVED,
    RunResult,
    bare_status,
    pair_labels,
    tick_columns,
)
from voabench.sim.settings import ControlSettings, InitialState
from voabench.sim.step import finish_tick
from voabench.solvers.base import SolverAdapter
from voabench.solvers.guard import Guarded, guard
from voabench.tasks import Path


def as_adapter(solver: SolverAdapter | Callable[[Problem], Solution]) -> Guarded:
    """``solver`` (an adapter or a ``Problem -> Solution`` callable) behind a solve that never
    raises (:class:`~voabench.solvers.guard.Guarded`)."""
    return guard(solver)


def run_closed_loop(
    builder: ProblemBuilder,
    path: Path,
    solver: SolverAdapter | Callable[[Problem], Solution],
    initial: InitialState,
    control: ControlSettings | None = None,
    record_qps: bool = False,
    progress: Callable[[int], None] | None = None,
) -> RunResult:
    """Drive the robot with ``builder``'s scheme and ``solver`` along ``path``.

    ``progress`` is called with the number of ticks done, every 500 ticks. ``control.loop``
    chooses the loop: this one, or the compiled one of :mod:`voabench.sim.compiled` (same
    trajectory and record) where the run allows it.
    """
    control = control or ControlSettings()
    adapter = as_adapter(solver)
    if control.loop != "python":
        from voabench.sim import compiled

        why = compiled.why_not_compiled(builder, adapter, control, record_qps)
        if why is None:
            result = compiled.run_compiled(builder, path, adapter, initial, control, progress)
            if result is not None:
                return result
        elif control.loop == "compiled":
            raise ValueError(f"control.loop is compiled, but this run cannot be: {why}")
    robot = builder.robot
    n, n_arm = builder.n, robot.n_arm
    theta = finite_vector("initial.theta", initial.theta, n_arm)
    pose = finite_vector("initial.pose", initial.pose, 3)
    wheels = finite_vector("initial.wheels", initial.wheels, 2)
    n_ticks = control.n_ticks
    dt = control.dt
    times = np.arange(n_ticks) * dt
    traj = builder.task_table(path, times, theta, pose)

    builder.reset()
    builder.theta[:] = theta
    builder.pose[:] = pose
    builder.wheels[:] = wheels
    builder.ref[:] = 0.0
    adapter.setup(n, builder.n_eq, builder.max_rows, dt)
    relax_adapter: Guarded | None = None
    layout = RecordLayout(
        n_arm, n, builder.n_pairs, n_orient=int(builder.n_eq > 3), n_self=len(builder.self_pairs)
    )
    rlay = layout.lay
    rec = np.full((n_ticks, layout.width), np.nan)
    tick_ns = np.zeros(n_ticks)
    solver_status: dict[int, str] = {}
    qps: list[Problem] | None = [] if record_qps else None

    zero = np.zeros(n)
    policy = control.infeasible
    warm = control.warm_start
    solve = adapter.unguarded()
    fbuf, flay, ibuf, ilay = builder.state.args
    code_scheme = builder.scheme.code
    # a Python scheme: its rows after the compiled call (which records the pairs)
    python_rows = builder.python_rows
    # safety is judged on every link: a second builder measures the links without rows
    shadow = builder.safety_builder()
    unguarded = np.inf
    if shadow is not None:
        shadow.reset()
        s_code, s_args = shadow.scheme.code, shadow.state.args
        s_theta, s_pose = shadow.theta, shadow.pose
        s_distance = shadow.state.f[TickF.DISTANCE]
    problem = builder.problem()
    G_views, h_views = builder.G_views, builder.h_views
    perf = time.perf_counter_ns
    status, reason = ("failed", adapter.crash) if adapter.crash is not None else ("ok", "")
    done = 0
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        t0 = perf()
        n_rows = build_tick_from(code_scheme, fbuf, flay, ibuf, ilay, traj, k)
        if python_rows is not None:
            try:
                n_rows = python_rows(n_rows)
            except SchemeRowsError as exc:
                status, reason = "failed", f"scheme rows at tick {k} (t={times[k]:.4f} s): {exc}"
                break
        t1 = perf()
        if shadow is not None:
            s_theta[:] = builder.theta
            s_pose[:] = builder.pose
            build_tick_from(s_code, *s_args, traj, k)
            unguarded = float(s_distance.min()) if s_distance.size else np.inf
        problem.G, problem.h = G_views[n_rows], h_views[n_rows]
        try:
            res = solve(problem, warm)
        except Exception as exc:  # adapters report backend failures; one that raises is broken
            res = adapter.crashed(k, exc, problem)
            status = "failed"
            reason = f"solver crashed at tick {k} (t={times[k]:.4f} s): {adapter.crash_detail}"
        solve_ns = res.solve_ns
        x = res.x
        if x is not None:
            code = SOLVED
        else:
            solver_status[k] = res.status
            if status == "failed":
                x, code = zero, FAILED
            elif res.error:  # the backend failed, it did not judge the QP: no policy applies
                x, code = zero, FAILED
                status = "failed"
                reason = f"solver error at tick {k} (t={times[k]:.4f} s): {bare_status(res.status)}"
            elif policy == "fail":
                x, code = zero, FAILED
                status = "failed"
                reason = f"infeasible QP at tick {k} (t={times[k]:.4f} s): {res.status}"
            elif policy == "relax":
                if relax_adapter is None:
                    relax_adapter = adapter.fresh()
                    relax_adapter.setup(n, 0, builder.max_rows, dt)
                rres = relax_adapter.solve(relaxed_problem(problem, control.relax_weight), warm)
                solve_ns += rres.solve_ns
                if rres.found:
                    x, code = rres.solution.x, RELAXED
                elif rres.error:
                    x, code = zero, FAILED
                    status = "failed"
                    reason = (
                        f"solver error at tick {k} (t={times[k]:.4f} s), relaxed problem: "
                        f"{bare_status(rres.status)}"
                    )
                else:
                    x, code = zero, HOLD
            else:
                x, code = zero, HOLD
        if qps is not None:
            qps.append(copy_problem(problem))
        ok = finish_tick(
            fbuf,
            flay,
            k,
            x,
            n_rows,
            dt,
            rec,
            rlay,
            code,
            res.iterations,
            t1 - t0,
            solve_ns,
            unguarded,
        )
        tick_ns[k] = perf() - t0
        done = k + 1
        if code == FAILED:
            break
        if not ok:
            status, reason = "failed", f"non-finite state after tick {k} (t={times[k]:.4f} s)"
            break
        if progress is not None and done % 500 == 0:
            progress(done)
    wall = time.perf_counter() - wall0
    rec[:, layout.offset(RecordF.TICK_NS)] = tick_ns
    ticks = tick_columns(layout, rec[:done], solver_status)
    pair_distances = rec[:done, layout.span(RecordF.DISTANCE)]
    return RunResult(status, reason, ticks, pair_distances, pair_labels(builder), qps, wall)
