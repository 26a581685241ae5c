"""Executing one job: build the scene, make the solvers, run the simulator, summarise, store.

Nothing a run does is fatal to the sweep. A setup error (a robot the model rejects, a base that
cannot be placed), a solver that cannot be built, a solver that raises, a state that turns
non-finite: each is recorded as a failed run with its reason, and the job returns normally.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import replace

import pandas as pd

from voabench.harness.plan import Job, RunSpec
from voabench.harness.scene import Scene, build_scene
from voabench.harness.store import (
    FINGERPRINT_COLUMN,
    INDEX_COLUMN,
    ChunkResult,
    keep_every,
    summary_frame,
    tick_frame,
)
from voabench.results.summary import RunSummary, summarize
from voabench.sim import run_closed_loop, run_replay
from voabench.solvers import make_adapter
from voabench.solvers.base import SolverAdapter
from voabench.solvers.guard import Guarded, describe

#: ``progress(run_index, ticks_done)``
Progress = Callable[[int, int], None]


def failed_run(spec: RunSpec, reason: str, wall_s: float) -> tuple[RunSummary, pd.DataFrame]:
    ticks = tick_frame(spec.run_id, pd.DataFrame(), None, [])
    return summarize(spec.coords, ticks, "failed", reason, wall_s), ticks


def _adapter(spec: RunSpec) -> SolverAdapter:
    return make_adapter(spec.solver.solver, spec.coords.accuracy, **spec.solver.options)


#: (scheme, adapter, options) already run once in this process: compiled and cached
_WARM: set[tuple[str, str, str]] = set()
#: ticks of the untimed warm-up run before a process's first run of a (scheme, solver)
WARMUP_TICKS = 20
#: whether a warm-up ends with :func:`gc.freeze` (set in the pool's worker processes, which
#: belong to voabench: what the warm-up loaded lives as long as they do)
_freeze_after_warm_up = False


def freeze_after_warm_up(on: bool = True) -> None:
    """Have each warm-up move what it loaded out of the garbage collector's full passes (or,
    ``on=False``, no longer)."""
    global _freeze_after_warm_up
    _freeze_after_warm_up = on


def _warm_key(spec: RunSpec) -> tuple[str, str, str]:
    return (spec.coords.scheme, spec.solver.solver, repr(sorted(spec.solver.options.items())))


def is_warm(spec: RunSpec) -> bool:
    """Whether this process has warmed up ``spec``'s (scheme, solver, options)."""
    return _warm_key(spec) in _WARM


def warm_up(spec: RunSpec, scene: Scene) -> None:
    """Run a few untimed ticks so a run's wall time excludes compilation and first calls."""
    key = _warm_key(spec)
    if key in _WARM:
        return
    _WARM.add(key)
    control = replace(scene.control, duration=WARMUP_TICKS * scene.control.dt)
    try:
        run_closed_loop(scene.builder, scene.path, _adapter(spec), scene.initial, control)
    except Exception:  # the timed run meets and records the same problem
        pass
    if _freeze_after_warm_up:
        gc.freeze()


def closed_loop(spec: RunSpec, progress: Progress | None = None) -> tuple[RunSummary, pd.DataFrame]:
    """One closed-loop run: the run's solver drives its own robot.

    A process's first run of each (scheme, solver) is preceded by a short untimed warm-up, so
    ``wall_s`` and the tick times measure the control loop, not numba's compilation. With
    ``ticks_every: 0`` the summary is computed from the simulator's table directly and no
    tick rows are returned.
    """
    t0 = time.perf_counter()
    if spec.setup_error:
        return failed_run(spec, spec.setup_error, 0.0)
    try:
        scene: Scene = build_scene(spec.scenario, spec.coords.scheme, spec.coords.seed)
    except Exception as exc:  # an invalid setup is a recorded failure, not a crash
        return failed_run(spec, f"setup: {describe(exc)}", time.perf_counter() - t0)
    try:
        adapter = _adapter(spec)
    except Exception as exc:
        return failed_run(spec, f"solver setup: {describe(exc)}", time.perf_counter() - t0)
    warm_up(spec, scene)
    report = None if progress is None else (lambda done: progress(spec.index, done))
    if report is not None:
        report(0)
    try:
        result = run_closed_loop(
            scene.builder, scene.path, adapter, scene.initial, scene.control, progress=report
        )
    except Exception as exc:
        return failed_run(spec, f"solver crashed: {describe(exc)}", time.perf_counter() - t0)
    if spec.scenario.ticks_every == 0:  # no tick rows kept: no DataFrame made
        summary = summarize(spec.coords, result.table, result.status, result.reason, result.wall_s)
        return summary, pd.DataFrame()
    ticks = tick_frame(spec.run_id, result.ticks, result.pair_distances, result.pair_labels)
    return summarize(spec.coords, ticks, result.status, result.reason, result.wall_s), ticks


def replay(job: Job) -> list[tuple[RunSpec, RunSummary, pd.DataFrame]]:
    """A replay group: the reference drives once, every solver solves the same QPs."""
    t0 = time.perf_counter()
    s = job.scenario
    out: list[tuple[RunSpec, RunSummary, pd.DataFrame]] = []
    if job.runs[0].setup_error:
        return [(spec, *failed_run(spec, spec.setup_error, 0.0)) for spec in job.runs]
    try:
        scene = build_scene(s, job.scheme, job.seed)
        reference = make_adapter(
            s.reference.solver, s.solver_accuracy(s.reference), **s.reference.options
        )
    except Exception as exc:
        reason = f"setup: {describe(exc)}"
        return [(spec, *failed_run(spec, reason, time.perf_counter() - t0)) for spec in job.runs]
    guarded: dict[str, Guarded] = {}
    for spec in job.runs:
        try:
            guarded[spec.solver.name] = Guarded(_adapter(spec))
        except Exception as exc:
            out.append((spec, *failed_run(spec, f"solver setup: {describe(exc)}", 0.0)))
    try:
        results = (
            run_replay(scene.builder, scene.path, reference, guarded, scene.initial, scene.control)
            if guarded
            else {}
        )
    except Exception as exc:
        reason = f"reference crashed: {describe(exc)}"
        return [(spec, *failed_run(spec, reason, time.perf_counter() - t0)) for spec in job.runs]
    for spec in job.runs:
        if spec.solver.name not in results:
            continue
        res = results[spec.solver.name]
        ticks = tick_frame(spec.run_id, res.ticks, res.pair_distances, res.pair_labels)
        crash = guarded[spec.solver.name].crash
        status, reason = ("failed", crash) if crash else (res.status, res.reason)
        wall = float(ticks["solve_us"].sum() / 1e6) if len(ticks) else 0.0
        out.append((spec, summarize(spec.coords, ticks, status, reason, wall), ticks))
    order = {spec.index: i for i, spec in enumerate(job.runs)}
    return sorted(out, key=lambda r: order[r[0].index])


def run_job(
    job: Job, progress: Progress | None = None
) -> list[tuple[RunSpec, RunSummary, pd.DataFrame]]:
    """Run ``job``: ``(spec, summary, ticks kept)`` per run, in the job's order."""
    if job.scenario.mode == "replay":
        records = replay(job)
    else:
        spec = job.runs[0]
        records = [(spec, *closed_loop(spec, progress))]
    return [(spec, s, keep_every(t, spec.scenario.ticks_every)) for spec, s, t in records]


def result_rows(records: list[tuple[RunSpec, RunSummary, pd.DataFrame]]) -> ChunkResult:
    """Finished runs -> the chunk result sent to the writer (summary rows, ticks kept)."""
    rows = [
        {
            INDEX_COLUMN: spec.index,
            FINGERPRINT_COLUMN: spec.fingerprint,
            **s.row(),
            **dict(spec.columns),
        }
        for spec, s, _ in records
    ]
    if all(spec.scenario.ticks_every == 0 for spec, _, _ in records):
        return ChunkResult(summary_frame(rows), None)
    frames = [t for _, _, t in records if len(t)]
    ticks = pd.concat(frames, ignore_index=True) if frames else None
    return ChunkResult(summary_frame(rows), ticks)


class ChunkStopped(KeyboardInterrupt):
    """A chunk interrupted before its end; ``args[0]``: the :class:`ChunkResult` of the runs
    it finished (None if none), which the process that writes results keeps."""

    @property
    def finished(self) -> ChunkResult | None:
        return self.args[0] if self.args else None


def run_chunk(jobs: list[Job], progress: Progress | None = None) -> ChunkResult:
    """Run a chunk of jobs one after the other; their results as one :class:`ChunkResult`.

    Interrupted (KeyboardInterrupt, from a signal or raised by ``progress``), it raises
    :class:`ChunkStopped` with the runs finished so far: the run in progress is dropped.
    """
    records: list[tuple[RunSpec, RunSummary, pd.DataFrame]] = []
    try:
        for job in jobs:
            records.extend(run_job(job, progress))
    except KeyboardInterrupt:
        raise ChunkStopped(result_rows(records) if records else None) from None
    return result_rows(records)
