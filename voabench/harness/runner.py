"""Running an experiment into an output directory: serial or in a process pool, resumable.

:func:`run_experiment` plans the jobs, skips those already stored (with ``resume``), executes
the rest (in this process, or in a pool of ``jobs`` spawned worker processes), then assembles
``summary.csv`` and ``ticks.parquet``. Progress bars show the runs done and, per running run,
its ticks. The manifest, report and figures are written above the harness
(:func:`voabench.pipeline.run_and_report`).

A worker process that dies (a backend that segfaults, say) takes down the pool: its unfinished
jobs are retried one at a time, each in a fresh single-worker pool, and a job that kills its
worker again is recorded as failed. An interrupt (Ctrl-C, SIGTERM) stops the workers and raises
:class:`Interrupted`; the finished runs stay on disk for ``--resume``.
"""

from __future__ import annotations

import multiprocessing as mp
import queue as queue_mod
import signal
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.managers import SyncManager
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from voabench.config import Experiment
from voabench.harness.execute import execute_job, failed_run
from voabench.harness.plan import Job, RunSpec, plan
from voabench.harness.store import assemble, clear, finished, remove_temporaries, write_part


class Interrupted(RuntimeError):
    """The sweep was interrupted; finished runs are kept."""


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker(job: Job, out: str, progress_queue: Any) -> list[int]:
    report = None
    if progress_queue is not None:

        def report(index: int, done: int) -> None:
            progress_queue.put((index, done))

    execute_job(job, Path(out), report)
    return [r.index for r in job.runs]


class _Bars:
    """The overall bar (runs) and one bar per running run (ticks)."""

    def __init__(self, total: int, initial: int, enabled: bool) -> None:
        self.enabled = enabled
        self.overall = tqdm(
            total=total,
            initial=initial,
            desc="runs",
            unit="run",
            disable=not enabled,
            dynamic_ncols=True,
        )
        self.per_run: dict[int, tqdm] = {}
        self.specs: dict[int, RunSpec] = {}

    def expect(self, specs: Sequence[RunSpec]) -> None:
        for s in specs:
            self.specs[s.index] = s

    def ticks(self, index: int, done: int) -> None:
        if not self.enabled:
            return
        bar = self.per_run.get(index)
        if bar is None:
            spec = self.specs[index]
            bar = tqdm(
                total=spec.coords.expected_ticks,
                desc=spec.run_id,
                unit="tick",
                leave=False,
                position=1 + len(self.per_run),
                dynamic_ncols=True,
            )
            self.per_run[index] = bar
        bar.update(done - bar.n)

    def finished(self, specs: Sequence[RunSpec]) -> None:
        for s in specs:
            bar = self.per_run.pop(s.index, None)
            if bar is not None:
                bar.close()
        self.overall.update(len(specs))

    def close(self) -> None:
        for bar in self.per_run.values():
            bar.close()
        self.overall.close()


def _stop(executor: ProcessPoolExecutor) -> None:
    processes = list(getattr(executor, "_processes", {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


def _run_pool(todo: list[Job], out: Path, n_workers: int, bars: _Bars) -> list[Job]:
    """Run ``todo`` in a pool; return the jobs left unfinished by a broken pool."""
    ctx = mp.get_context("spawn")
    manager = None
    if bars.enabled:
        manager = SyncManager(ctx=ctx)
        manager.start(_ignore_sigint)
    progress_queue = manager.Queue() if manager is not None else None
    executor = ProcessPoolExecutor(
        max_workers=n_workers, mp_context=ctx, initializer=_ignore_sigint
    )
    pending: dict[Future[list[int]], Job] = {}
    left: list[Job] = []
    try:
        for job in todo:
            pending[executor.submit(_worker, job, str(out), progress_queue)] = job
        while pending:
            done, _ = wait(list(pending), timeout=0.2, return_when=FIRST_COMPLETED)
            if progress_queue is not None:
                while True:
                    try:
                        bars.ticks(*progress_queue.get_nowait())
                    except queue_mod.Empty:
                        break
            for fut in done:
                job = pending.pop(fut)
                try:
                    fut.result()
                except BrokenProcessPool:
                    left.append(job)
                    continue
                bars.finished(job.runs)
            if left:
                left.extend(pending.values())
                pending.clear()
    except BaseException:
        _stop(executor)
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
        if manager is not None:
            manager.shutdown()
    return left


def _isolated(job: Job, out: Path) -> bool:
    """Run one job alone in a fresh worker; False if the worker died."""
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_ignore_sigint) as ex:
        try:
            ex.submit(_worker, job, str(out), None).result()
        except BrokenProcessPool:
            return False
    return True


def execute(todo: list[Job], out: Path, n_workers: int, bars: _Bars) -> None:
    if n_workers <= 1 or len(todo) <= 1:
        for job in todo:
            bars.expect(job.runs)
            execute_job(job, out, bars.ticks)
            bars.finished(job.runs)
        return
    for job in todo:
        bars.expect(job.runs)
    left = _run_pool(todo, out, n_workers, bars)
    for job in left:
        if not _isolated(job, out):
            for spec in job.runs:
                summary, ticks = failed_run(
                    spec, "worker process died (the solver crashed the interpreter)", 0.0
                )
                write_part(out, spec, summary, ticks)
        bars.finished(job.runs)


def run_experiment(
    experiment: Experiment,
    out: Path,
    jobs: int = 1,
    resume: bool = False,
    progress: bool = True,
) -> pd.DataFrame:
    """Run every job of ``experiment`` into ``out``; write the two tables, return the summary.

    With ``resume``, runs already stored under the same fingerprint are skipped; without it,
    earlier results in ``out`` are removed first.
    """
    all_jobs = plan(experiment)
    specs = [r for j in all_jobs for r in j.runs]
    out.mkdir(parents=True, exist_ok=True)
    if resume:
        remove_temporaries(out)
        done = finished(out, specs)
    else:
        clear(out)
        done = set()
    todo = [j for j in all_jobs if not all(r.index in done for r in j.runs)]
    bars = _Bars(len(specs), len(specs) - sum(len(j.runs) for j in todo), progress)
    try:
        execute(todo, out, jobs, bars)
    except KeyboardInterrupt:
        raise Interrupted(
            f"interrupted; finished runs are kept in {out / 'runs'} (rerun with --resume)"
        ) from None
    finally:
        bars.close()
    remove_temporaries(out)
    return assemble(out, specs)
