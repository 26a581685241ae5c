"""The closed loop as one compiled function: build, solve, infeasibility policy, step, record.

:func:`~voabench.sim.closed_loop.run_closed_loop` hands a run here when it is eligible (see
:func:`why_not_compiled`): a built-in scheme (a Python scheme's rows are Python calls), and
DAQP (through its C entry points, :mod:`voabench.solvers.daqp_c`) or the discrete LVI-PDNN
(already compiled) as the solver.
Every tick then runs without a Python call: :func:`~voabench.schemes.tick_kernel.build_tick_from`,
the safety builder's distances, the solve (the adapter's compiled twin, with its warm start
and checks), the infeasibility policy, :func:`~voabench.sim.step.finish_tick`. The Python loop
is the reference: same state, same QPs, same solver calls in the same order, so the same
trajectory and record (``tests/unit/sim/test_compiled_loop.py``).

The loop runs in segments of :data:`SEGMENT` ticks (the kernels of
:mod:`voabench.sim.segments`); between two, Python calls ``progress``, as the Python loop does
every 500 ticks, and runs the handler of any signal that arrived meanwhile (Ctrl-C, SIGTERM:
:mod:`voabench._support.interrupt`), which the Python loop runs between two of its bytecodes:
a stop request ends a compiled run within one segment, a few milliseconds. The tick's timing
columns are measured inside with the monotonic clock of ``time.perf_counter_ns``
(:mod:`voabench.solvers._clock`), at the same points as the Python loop: ``build_us`` around
the build, ``solve_us`` around the solver's own calls (the relaxed solve added), ``tick_us``
from the build's start to the record written.

Where the Python adapter would raise (DAQP's setup failing, an exception in a kernel) the
compiled run is dropped and the Python loop runs the whole run instead, so a failure is
recorded exactly as the Python loop records it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from voabench._support.checks import finite_vector
from voabench.kernel.record import RecordF, RecordLayout
from voabench.schemes.builder import ProblemBuilder
from voabench.schemes.plugin import is_python_scheme
from voabench.schemes.registry import BUILTIN
from voabench.sim.record import RunResult, pair_labels, tick_columns
from voabench.sim.segments import (
    POLICY_CODES,
    RUNNING,
    STOP_FAILED,
    STOP_NONFINITE,
    STOP_RAISED,
    daqp_segment,
    lvi_segment,
)
from voabench.sim.settings import ControlSettings, InitialState
from voabench.solvers._clock import clock_scratch
from voabench.solvers._lvi import INFEASIBLE, MAX_ITER, Workspace
from voabench.solvers.daqp_c import binding_problem, settings_image
from voabench.solvers.daqp_compiled import DaqpSession, status_text
from voabench.solvers.guard import Guarded
from voabench.tasks import Path

#: ticks per compiled call: the Python loop's progress interval
SEGMENT = 500


def _adapter_class(module: str, name: str) -> type | None:
    """An adapter class if its module is imported (an adapter of it exists only then)."""
    return getattr(sys.modules.get(module), name, None)


def why_not_compiled(
    builder: ProblemBuilder, adapter: Guarded, control: ControlSettings, record_qps: bool
) -> str | None:
    """Why this run cannot take the compiled loop (None: it can)."""
    if control.loop == "python":
        return "control.loop is python"
    if record_qps:
        return "the run records its QPs"
    if type(builder) is not ProblemBuilder:
        return f"the builder is a {type(builder).__name__}, not a ProblemBuilder"
    if is_python_scheme(builder.scheme):
        return f"scheme {builder.scheme.name!r} is a Python scheme (its rows are Python calls)"
    if BUILTIN.get(builder.scheme.name) is not builder.scheme:
        return f"scheme {builder.scheme.name!r} is not a built-in scheme"
    if adapter.crash is not None:
        return "the solver crashed"
    inner = adapter.inner
    if type(inner) is _adapter_class("voabench.solvers.daqp_", "DAQPAdapter"):
        why = binding_problem()
        if why is not None:
            return why
        try:
            settings_image(inner.settings)
        except ValueError as exc:
            return str(exc)
        return None
    if type(inner) is _adapter_class("voabench.solvers.lvi_pdnn", "LVIPDNNAdapter"):
        if inner.mode != "discrete":
            return "lvi_pdnn runs in continuous mode"
        if inner.step is not None:
            return "lvi_pdnn has a fixed step"
        return None
    name = getattr(inner, "name", type(inner).__name__)
    return f"solver {name!r} has no compiled loop (daqp and the discrete lvi_pdnn have one)"


def _daqp_text(sanity: float, gap_sanity: float) -> Callable[[np.ndarray], str]:
    return lambda row: status_text(int(row[1]), int(row[0]), float(row[2]), sanity, gap_sanity)


def _lvi_text(row: np.ndarray) -> str:
    """:class:`~voabench.solvers.lvi_pdnn.LVIPDNNAdapter`'s status of an unsolved tick."""
    code, it, emax = int(row[0]), int(row[1]), float(row[2])
    if code == MAX_ITER:
        return f"max_iter ({it} updates, ||e||_inf = {emax:.3g})"
    if code == INFEASIBLE:
        return f"primal infeasible (Farkas certificate after {it} updates)"
    return "non-finite state"


class _Solver:
    """What a segment needs of one solver kind: its compiled function, its arguments, the
    status text of an unsolved tick, and what to release afterwards."""

    def __init__(
        self,
        segment: Any,
        args: tuple,
        text: Callable[[np.ndarray], str],
        release: Callable[[], None] = lambda: None,
    ) -> None:
        self.segment, self.args, self.text, self.release = segment, args, text, release


def _daqp_solver(builder: ProblemBuilder, adapter: Any) -> _Solver:
    sizes = (builder.n, builder.n_eq, builder.max_rows)
    limits = adapter.sanity_limits
    main = DaqpSession(*sizes, adapter.settings, *limits)
    # the relax policy's adapter is a fresh one of the same kind and options, without equality
    fresh = type(adapter)(accuracy=adapter.accuracy, **adapter.options)
    relax = DaqpSession(builder.n, 0, builder.max_rows, fresh.settings, *limits)

    def release() -> None:
        main.free()
        relax.free()

    return _Solver(daqp_segment, (main.args, relax.args), _daqp_text(*limits), release)


def _lvi_solver(builder: ProblemBuilder, adapter: Any) -> _Solver:
    opts = (
        adapter.precondition,
        adapter.gamma,
        0.0,
        adapter.tol,
        adapter.max_iter,
        adapter.newton_every,
        adapter.varpi,
    )
    # the workspaces the adapter's setup makes, and the relax policy's adapter's (no equality)
    ws = Workspace(builder.n, builder.n_eq, builder.max_rows)
    relax_ws = Workspace(builder.n, 0, builder.max_rows)
    return _Solver(lvi_segment, (opts, ws.args, relax_ws.args), _lvi_text)


def run_compiled(
    builder: ProblemBuilder,
    path: Path,
    adapter: Guarded,
    initial: InitialState,
    control: ControlSettings,
    progress: Callable[[int], None] | None = None,
) -> RunResult | None:
    """The closed-loop run of :func:`~voabench.sim.closed_loop.run_closed_loop` in compiled
    segments; None where the Python adapter would have raised (the caller then runs the
    Python loop). The run must be eligible (:func:`why_not_compiled`)."""
    robot = builder.robot
    n, n_arm = builder.n, robot.n_arm
    theta = finite_vector("initial.theta", initial.theta, n_arm)
    pose = finite_vector("initial.pose", initial.pose, 3)
    wheels = finite_vector("initial.wheels", initial.wheels, 2)
    n_ticks, dt = control.n_ticks, control.dt
    times = np.arange(n_ticks) * dt
    traj = builder.task_table(path, times, theta, pose)

    builder.reset()
    builder.theta[:] = theta
    builder.pose[:] = pose
    builder.wheels[:] = wheels
    builder.ref[:] = 0.0
    adapter.setup(n, builder.n_eq, builder.max_rows, dt)
    if adapter.crash is not None:
        return None
    inner = adapter.inner
    solver = (
        _lvi_solver(builder, inner)
        if getattr(inner, "name", "") == "lvi_pdnn"
        else _daqp_solver(builder, inner)
    )
    layout = RecordLayout(
        n_arm, n, builder.n_pairs, n_orient=int(builder.n_eq > 3), n_self=len(builder.self_pairs)
    )
    rec = np.full((n_ticks, layout.width), np.nan)
    tick_ns = np.zeros(n_ticks)
    fails = np.full((n_ticks, 4), np.nan)
    shadow_builder = builder.safety_builder()
    if shadow_builder is not None:
        shadow_builder.reset()
        shadow = (shadow_builder.scheme.code, *shadow_builder.state.args)
    else:
        shadow = (builder.scheme.code, *builder.state.args)
    qp = (builder.P, builder.q, builder.A, builder.b) + (builder.G_full, builder.h_full)
    qp = qp + (builder.lb, builder.ub)
    common = (builder.scheme.code, builder.state.args, shadow, shadow_builder is not None, traj)
    tail = (
        POLICY_CODES[control.infeasible],
        control.warm_start,
        control.relax_weight,
        dt,
        rec,
        layout.lay,
        tick_ns,
        fails,
        clock_scratch(),
    )
    done, stop = 0, RUNNING
    wall0 = time.perf_counter()
    try:
        while done < n_ticks:
            end = min(n_ticks, done - done % SEGMENT + SEGMENT)
            done, stop = solver.segment(done, end, *common, qp, *solver.args, *tail)
            if stop == STOP_RAISED:
                return None
            if stop != RUNNING:
                break
            if progress is not None and done % SEGMENT == 0:
                progress(done)
    except Exception:  # a kernel that raised: the Python loop records it as it does
        return None
    finally:
        solver.release()
    wall = time.perf_counter() - wall0
    status, reason = "ok", ""
    last = done - 1
    if stop == STOP_FAILED:
        status = "failed"
        reason = f"infeasible QP at tick {last} (t={times[last]:.4f} s): {solver.text(fails[last])}"
    elif stop == STOP_NONFINITE:
        status, reason = "failed", f"non-finite state after tick {last} (t={times[last]:.4f} s)"
    solver_status = {
        int(k): solver.text(fails[k]) for k in np.flatnonzero(~np.isnan(fails[:done, 0]))
    }
    rec[:, layout.offset(RecordF.TICK_NS)] = tick_ns
    ticks = tick_columns(layout, rec[:done], solver_status)
    pair_distances = rec[:done, layout.span(RecordF.DISTANCE)]
    labels = pair_labels(builder)
    return RunResult(status, reason, ticks, pair_distances, labels, None, wall, "compiled")


__all__ = ["SEGMENT", "run_compiled", "why_not_compiled"]
