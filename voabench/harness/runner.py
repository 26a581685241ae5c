"""Running an experiment into an output directory with an executor: resumable, locked, crash-safe.

What the run may do to the output directory is :mod:`~voabench.harness.outdir`'s.

:func:`run_experiment` generates the plan's jobs lazily, skips those already stored (with
``resume``), sends the rest in chunks to the executor (this process, a local process pool, or
a Dask cluster: :mod:`~voabench.harness.executors`), writes every chunk's results as they come
back, compacts them into the tables, then writes ``manifest.json``, ``report.md`` and the
figures. Progress bars show the runs done and, in a local pool, each running run's ticks.

What happens to the output directory (``DIR``):

- every command that writes there holds :func:`output_lock` for as long as it writes (the
  file ``DIR/.voabench.lock``, :mod:`~voabench.harness.lock`): a second writer is refused
  (:class:`OutputRefused`, exit 2, naming the owner's pid and host);
- empty or absent: the run writes there;
- holding an earlier voabench result, without ``resume``: the new result is written beside it
  (in ``DIR/.voabench-staging``) and swapped in only when complete; the swap removes only the
  files the earlier result's manifest lists. An interrupted rerun leaves the earlier result as
  it was, and ``--resume`` continues the staged one;
- the swap is journaled (:func:`swap_in`): the new files synced, ``DIR/.voabench-swap.json``
  written, the earlier files moved aside to ``DIR/.voabench-old``, the new ones moved in (the
  manifest last), the earlier ones removed. After a crash at any point (kill -9, power loss)
  the next command's :func:`recover` rolls the swap forward; a complete staged result that no
  swap has begun on is swapped in, never deleted;
- with ``resume``: finished runs stored under the same fingerprint are kept;
- not empty and not a voabench result: refused unless ``force``; with ``force`` the run writes
  into it and still removes nothing it did not write;
- every path removed, moved or created stays below ``DIR`` through real folders: a symbolic
  link on the way is refused before anything is written, never followed;
- the harness's temporary files (:data:`~voabench.harness.store.TEMPORARY`) are removed on
  the way out and, after a hard crash, by the next command.

An interrupt (Ctrl-C, SIGTERM) cancels the outstanding work and raises :class:`Interrupted`;
the finished chunks stay stored for ``--resume``.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path

from tqdm import tqdm

from voabench._support import interrupt
from voabench.config import ConfigError, Experiment, Scenario
from voabench.config.expand import SampledScenarios
from voabench.config.sample import NAME_PREFIX
from voabench.errors import Interrupted
from voabench.harness.chunks import chunked, guided
from voabench.harness.compile import warm_first_runs
from voabench.harness.executors import WORKER_TIMEOUT_S, ClusterLost, forks, make_executor

# what the commands use of the output directory, beside running into it
from voabench.harness.outdir import check_folders as check_folders
from voabench.harness.outdir import contents as contents
from voabench.harness.outdir import finish as finish
from voabench.harness.outdir import mark
from voabench.harness.outdir import output_lock as output_lock
from voabench.harness.outdir import recover as recover
from voabench.harness.outdir import work_dir as work_dir
from voabench.harness.plan import Job, RunSpec, iter_jobs
from voabench.harness.store import (
    RUNS_DIR,
    ChunkResult,
    compact,
    prune,
    remove_temporaries,
    stored,
    write_chunk,
)

#: no tqdm monitor thread: a second thread rules out forking, and the figures are drawn in
#: forked processes (:mod:`voabench.reporting.drawing`)
tqdm.monitor_interval = 0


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
        if self.enabled:
            for s in specs:
                self.specs[s.index] = s

    def ticks(self, index: int, done: int) -> None:
        if not self.enabled:
            return
        bar = self.per_run.get(index)
        if bar is None:
            spec = self.specs.get(index)
            if spec is None:
                return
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
            self.specs.pop(s.index, None)
            bar = self.per_run.pop(s.index, None)
            if bar is not None:
                bar.close()
        self.overall.update(len(specs))

    def close(self) -> None:
        for bar in self.per_run.values():
            bar.close()
        self.overall.close()


# --- running ---------------------------------------------------------------------------------


def _select(experiment: Experiment, only: Sequence[str] | None) -> Iterator[Job]:
    jobs = iter_jobs(experiment)
    if not only:
        yield from jobs
        return
    wanted = set(only)
    for job in jobs:
        if any(r.run_id in wanted for r in job.runs):
            yield job


#: a sampled scene's name: ``sample-<i>``, or ``<template>:sample-<i>`` beside a sweep or a
#: ``scenarios:`` list
_SCENE_NAME = re.compile(rf"(?:(.*):)?{re.escape(NAME_PREFIX)}(\d+)")


def _scene(experiment: Experiment, name: str) -> tuple[int, Scenario] | None:
    """``(position in the plan, scenario)`` of the scenario ``name``, or None; a sampled scene
    is found from the index its name holds and built alone, not searched for."""
    scenarios = experiment.scenarios
    if not isinstance(scenarios, SampledScenarios):
        return next(((k, s) for k, s in enumerate(scenarios) if s.name == name), None)
    m = _SCENE_NAME.fullmatch(name)
    if m is None:
        return None
    prefix, digits = m.groups()
    templates = [s.name for s in scenarios.templates]
    t = 0 if prefix is None else (templates.index(prefix) if prefix in templates else None)
    n = scenarios.sample.n
    if t is None or int(digits) >= n or scenarios.name(t * n + int(digits)) != name:
        return None
    k = t * n + int(digits)
    try:
        return k, scenarios.build(k)
    except ConfigError as exc:
        raise ConfigError(f"--only: scene {name!r} cannot run: {exc}") from None


def restrict(experiment: Experiment, only: Sequence[str]) -> Experiment:
    """``experiment`` reduced to the scenarios of the runs ``only`` names, in plan order (a
    sampled scene becomes an ordinary scenario, so its report has the per-run figures);
    ConfigError if a run id is not in the plan. The cost does not grow with the plan: a run
    id names its scenario, and only that scenario's runs are generated."""
    found: dict[str, tuple[int, Scenario]] = {}
    for rid in dict.fromkeys(only):
        name = rid.split("/", 1)[0]
        hit = found.get(name) or _scene(experiment, name)
        alone = replace(experiment, scenarios=(hit[1],)) if hit is not None else None
        if alone is None or not any(rid == r.run_id for j in iter_jobs(alone) for r in j.runs):
            raise ConfigError(f"--only: no run {rid!r} in this config")
        found[name] = hit
    in_order = sorted(found.values(), key=lambda hit: hit[0])
    return replace(experiment, scenarios=tuple(s for _, s in in_order))


def _count(experiment: Experiment, only: Sequence[str] | None) -> int:
    if not only:
        return experiment.n_runs
    wanted = set(only)
    return sum(len(job.runs) for job in _select(experiment, wanted))


def interrupt_message(work: Path, n_runs: int) -> str:
    """What an interrupt leaves: the runs whose results are on disk, counted from the parts."""
    n_stored = len(stored(work))
    if n_stored == 0:
        return f"interrupted before any of the {n_runs} run(s) finished; nothing was kept"
    return (
        f"interrupted: {n_stored} of {n_runs} run(s) are kept in {work / RUNS_DIR} "
        "(rerun with --resume)"
    )


def kept_message(work: Path, n_runs: int) -> str:
    """The runs a stopped run leaves on disk, counted from the parts."""
    n_stored = len(stored(work))
    if n_stored == 0:
        return f"none of the {n_runs} run(s) was kept"
    return f"{n_stored} of {n_runs} run(s) kept in {work / RUNS_DIR} (rerun with --resume)"


def execute_runs(
    experiment: Experiment,
    work: Path,
    jobs: int = 1,
    resume: bool = False,
    progress: bool = True,
    executor: str = "local",
    scheduler: str | None = None,
    chunk: int | None = None,
    only: Sequence[str] | None = None,
    worker_timeout: float = WORKER_TIMEOUT_S,
) -> int:
    """Run every job not yet stored in ``work``; return the number of runs of the plan.
    ``work`` is created, and marked, with the first chunk stored: a run that stores nothing
    (a cluster that cannot be reached) leaves nothing behind."""
    if only:
        experiment = restrict(experiment, only)
    n_runs = _count(experiment, only)
    done: dict[int, str] = {}
    if resume:
        remove_temporaries(work)
        done = stored(work)
    study = experiment.sample is not None and not only
    kept: set[int] = set()

    def todo() -> Iterator[Job]:
        for job in _select(experiment, only):
            if all(done.get(r.index) == r.fingerprint for r in job.runs):
                kept.update(r.index for r in job.runs)
                continue
            yield job

    if resume:  # a first pass finds the runs to keep, so that stale parts go before new ones
        for _ in todo():
            pass
        prune(work, kept)
    n_todo = n_runs - len(kept)
    size = chunk or guided(n_todo, jobs, study)
    bars = _Bars(n_runs, len(kept), progress)

    def on_result(chunk_jobs: list[Job], result: ChunkResult) -> None:
        mark(work)
        write_chunk(work, result)
        bars.finished([r for j in chunk_jobs for r in j.runs])
        # a Ctrl-C swallowed on its way (see voabench._support.interrupt) stops here
        interrupt.check()

    def chunks() -> Iterator[list[Job]]:
        for c in chunked(todo(), size):
            for job in c:
                bars.expect(job.runs)
            yield c

    ticks = bars.ticks if progress else None
    if executor == "local" and jobs > 1 and n_todo and forks():
        warm_first_runs(experiment)  # once here, for every forked worker
    runner = make_executor(executor, jobs, scheduler, ticks, worker_timeout, experiment.plugins)
    try:
        runner.run(chunks(), on_result)
    except KeyboardInterrupt:
        raise Interrupted(interrupt_message(work, n_runs)) from None
    except ClusterLost as exc:
        raise Interrupted(f"{exc}: {kept_message(work, n_runs)}") from None
    except Exception:
        if interrupt.requested():  # the KeyboardInterrupt, wrapped by a library on its way
            raise Interrupted(interrupt_message(work, n_runs)) from None
        raise
    finally:
        bars.close()
    mark(work)
    remove_temporaries(work)
    return n_runs


def run_experiment(
    experiment: Experiment,
    work: Path,
    jobs: int = 1,
    resume: bool = False,
    progress: bool = True,
    executor: str = "local",
    scheduler: str | None = None,
    chunk: int | None = None,
    only: Sequence[str] | None = None,
    worker_timeout: float = WORKER_TIMEOUT_S,
) -> list[str]:
    """Run every job of ``experiment`` not yet stored in ``work``, then compact the parts into
    the tables; return the names of the tables written.

    ``work`` comes from :func:`work_dir`. With ``resume``, runs already stored under the same
    fingerprint are skipped. ``only`` restricts the run to those run ids.
    """
    n_runs = execute_runs(
        experiment, work, jobs, resume, progress, executor, scheduler, chunk, only, worker_timeout
    )
    return compact(work, n_runs, ticks=True)
