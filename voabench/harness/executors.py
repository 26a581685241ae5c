"""Executors: where the chunks of a plan run. One interface, chosen per run.

- :class:`SerialExecutor`: in this process (``--jobs 1``);
- :class:`LocalExecutor`: a pool of ``--jobs`` worker processes on this machine (forked);
- :class:`DaskExecutor`: a Dask distributed cluster, an existing one (``--scheduler
  tcp://HOST:PORT``: ``dask scheduler`` / ``dask worker``, dask-jobqueue, Kubernetes ...) or a
  ``LocalCluster`` of ``--jobs`` worker processes.

Each executor takes the chunks of jobs lazily (a plan of a million runs is never held whole),
keeps a bounded number of chunks in flight, and hands every finished chunk's
:class:`~voabench.harness.store.ChunkResult` (summary rows and kept ticks as pandas frames:
no shared filesystem is assumed) to ``on_result`` in this process, which writes it. A chunk
whose worker died is retried (the pool: each job alone in a fresh process; Dask: its own
retries), and a chunk that still cannot finish is returned as failed runs with the reason.
Ctrl-C (KeyboardInterrupt) cancels the outstanding chunks and propagates; every chunk handed
to ``on_result`` stays written. The local pool first asks its workers to stop: each drops its
run and sends back the runs of its chunk it finished, which are written too.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import multiprocessing as mp
import os
import queue as queue_mod
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from itertools import islice
from multiprocessing.managers import SyncManager
from typing import Any, Protocol

from voabench._support.parent import can_fork
from voabench.config.plugins import Plugins, PluginUnavailable, load_in_worker, received, shipped
from voabench.errors import ClusterLost, describe
from voabench.harness.execute import (
    ChunkStopped,
    Progress,
    failed_run,
    freeze_after_warm_up,
    result_rows,
    run_chunk,
)
from voabench.harness.plan import Job
from voabench.harness.store import ChunkResult

#: ``on_result(chunk_jobs, result)``: a finished chunk, in this process
OnResult = Callable[[list[Job], ChunkResult], None]

EXECUTORS = ("local", "dask")

#: seconds between a worker's checks that the process that started it is still alive
PARENT_POLL_S = 0.5

#: chunks in flight per worker: enough to keep a worker busy while its result travels back
IN_FLIGHT_PER_WORKER = 2

#: seconds an interrupted pool waits for its workers to stop on their own (each drops the run
#: it is in at its next check, every 500 ticks, and sends back the runs it finished) before it
#: kills them: a worker is never killed while it may be sending a result
STOP_GRACE_S = 10.0


def failed_chunk(jobs: list[Job], reason: str) -> ChunkResult:
    """Every run of ``jobs`` recorded failed with ``reason``."""
    return result_rows(
        [(spec, *failed_run(spec, reason, 0.0)) for job in jobs for spec in job.runs]
    )


class Executor(Protocol):
    """Runs chunks of jobs and hands each finished chunk's result to ``on_result``."""

    workers: int

    def run(self, chunks: Iterable[list[Job]], on_result: OnResult) -> None: ...


# --- in this process -------------------------------------------------------------------------


class SerialExecutor:
    """Every chunk in this process, one after the other."""

    workers = 1

    def __init__(self, progress: Progress | None = None) -> None:
        self.progress = progress

    def run(self, chunks: Iterable[list[Job]], on_result: OnResult) -> None:
        for chunk in chunks:
            try:
                result = run_chunk(chunk, self.progress)
            except ChunkStopped as stopped:
                if stopped.finished is not None:
                    on_result(chunk, stopped.finished)
                raise KeyboardInterrupt from None
            on_result(chunk, result)


# --- a local process pool --------------------------------------------------------------------


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent:  # re-parented: the process that started us is gone
            os._exit(1)


#: set in a pool worker: the parent's request that the chunks stop (see :data:`STOP_GRACE_S`)
_stop_requested: Any = None
#: set in a pool worker whose plugins failed to load: every chunk fails with it
_plugin_error: PluginUnavailable | None = None


def worker_init(parent: int | None = None, stop: Any = None, plugins: Plugins = ()) -> None:
    """Initializer of a pool process: the client's ``plugins`` are loaded (a spawned process
    has none of its registrations), Ctrl-C and SIGTERM are the parent's to handle (it asks
    through ``stop``, a multiprocessing Event, and the worker stops at its next check), and the
    process exits when its parent dies (``kill -9`` of ``voabench run`` leaves no orphan)."""
    global _stop_requested, _plugin_error
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _stop_requested = stop
    try:
        load_in_worker(plugins)
    except PluginUnavailable as exc:  # told to the client with each chunk
        _plugin_error = exc
    # the modules imported so far (and the kernels each warm-up loads) live as long as the
    # process: keep them out of the garbage collector's full passes, which took ~0.2 s every
    # ~100 runs of the circle
    gc.freeze()
    freeze_after_warm_up()
    parent = os.getppid() if parent is None else parent
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _pool_chunk(work: list[Job] | bytes, progress_queue: Any, plugins: Plugins = ()) -> ChunkResult:
    if _plugin_error is not None:
        raise _plugin_error
    chunk: list[Job] = received(work, plugins)

    def report(index: int, done: int) -> None:
        if _stop_requested is not None and _stop_requested.is_set():
            raise KeyboardInterrupt
        if progress_queue is not None:
            progress_queue.put((index, done))

    return run_chunk(chunk, report)


def _processes(executor: ProcessPoolExecutor) -> list[Any]:
    """The pool's worker processes (its shutdown forgets them: take them before)."""
    return list((getattr(executor, "_processes", None) or {}).values())


def _stop(executor: ProcessPoolExecutor, processes: list[Any]) -> None:
    executor.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


def _finished_part(fut: Future[ChunkResult]) -> ChunkResult | None:
    """What a future that ended holds for the store: its result, the finished runs of a chunk
    that stopped, or None (cancelled, or its worker died)."""
    if fut.cancelled():
        return None
    exc = fut.exception()
    if exc is None:
        return fut.result()
    return exc.finished if isinstance(exc, ChunkStopped) else None


def _wind_down(
    executor: ProcessPoolExecutor,
    pending: dict[Future[ChunkResult], list[Job]],
    on_result: OnResult,
    stop: Any,
) -> None:
    """After an interrupt: ask the workers to stop, keep what they send back within
    :data:`STOP_GRACE_S`, then kill whatever still runs (a second Ctrl-C kills at once)."""
    stop.set()
    processes = _processes(executor)
    for fut in pending:  # chunks not yet handed to a worker never start
        fut.cancel()
    executor.shutdown(wait=False, cancel_futures=True)
    waiting = set(pending)
    deadline = time.monotonic() + STOP_GRACE_S
    try:
        while True:
            for fut in [f for f in waiting if f.done()]:  # a cancelled future counts as done
                waiting.discard(fut)
                part = _finished_part(fut)
                if part is not None:
                    try:
                        on_result(pending[fut], part)
                    except KeyboardInterrupt:  # written; the stop is already under way
                        pass
            if not waiting or time.monotonic() >= deadline:
                break
            # wait() does not return for a future cancelled after it started waiting: poll
            wait(waiting, timeout=0.1, return_when=FIRST_COMPLETED)
    except KeyboardInterrupt:
        waiting = waiting or set(pending)
    if waiting:
        _stop(executor, processes)
        return
    # the workers exit once the pool has sent them its stop; one still starting up reads
    # ``stop`` first, which must outlive it
    for p in processes:
        p.join(timeout=STOP_GRACE_S)
    _stop(executor, [p for p in processes if p.is_alive()])


#: whether a local pool forks its workers, which then have this process's modules, plugins and
#: kernels (a spawned one spends 1.5 s loading them)
forks = can_fork


class _Pool:
    """A started pool of workers (forked where :func:`forks`), its stop event and queue."""

    def __init__(self, workers: int, progress: bool, plugins: Plugins = ()) -> None:
        ctx = mp.get_context("fork" if forks() else "spawn")
        self.workers, self.plugins = workers, plugins
        self.manager: SyncManager | None = None
        if progress:
            self.manager = SyncManager(ctx=ctx)
            self.manager.start(worker_init, (os.getpid(),))
        self.queue = self.manager.Queue() if self.manager is not None else None
        self.stop = ctx.Event()
        self.executor = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=worker_init,
            initargs=(os.getpid(), self.stop, plugins),
        )

    def close(self) -> None:
        self.executor.shutdown(wait=True, cancel_futures=True)
        if self.manager is not None:
            self.manager.shutdown()


#: pools kept between runs inside :func:`keep_pools`, by their number of workers
_kept: dict[int, _Pool] = {}
_keeping = False


@contextlib.contextmanager
def keep_pools() -> Iterator[None]:
    """Keep each local pool started for the runs inside, so that a later run reuses its
    workers, started and with their kernels loaded (a study's worst runs, rerun after it, run
    as chunks on the study's workers); the pools are shut down on the way out."""
    global _keeping
    outer, _keeping = _keeping, True
    try:
        yield
    finally:
        _keeping = outer
        if not outer:
            while _kept:
                _kept.popitem()[1].close()


class LocalExecutor:
    """A pool of ``workers`` processes on this machine (``--jobs N``), forked where
    :func:`forks` (warmed first: :func:`~voabench.harness.compile.warm_first_runs`).

    A worker that dies (a backend that segfaults) breaks the pool: the unfinished chunks'
    jobs are then run one at a time, each in a fresh single-worker pool, and a job that kills
    its worker again is recorded as failed. Inside :func:`keep_pools` a pool that finished its
    chunks is kept for the next run with as many workers and the same plugins.
    """

    #: what each worker loads first (set by :func:`make_executor`)
    plugins: Plugins = ()

    def __init__(self, workers: int, ticks: Callable[[int, int], None] | None = None) -> None:
        self.workers = workers
        self.ticks = ticks

    def _submit(self, pool: ProcessPoolExecutor, chunk: list[Job], queue: Any) -> Future[Any]:
        payload, *plugins = shipped(chunk, self.plugins)
        return pool.submit(_pool_chunk, payload, queue, *plugins)

    def run(self, chunks: Iterable[list[Job]], on_result: OnResult) -> None:
        source = iter(chunks)
        left: list[list[Job]] = []
        while True:
            broken = self._pool(source, on_result)
            if broken is None:
                break
            left.extend(broken)
        for chunk in left:
            for job in chunk:
                self._isolated(job, on_result)

    def _pool(self, source: Iterator[list[Job]], on_result: OnResult) -> list[list[Job]] | None:
        """Run chunks from ``source`` until it is empty (None) or the pool breaks (the
        chunks left unfinished)."""
        pool = _kept.pop(self.workers, None)
        if pool is not None and pool.plugins != self.plugins:  # its workers loaded others
            pool.close()
            pool = None
        pool = pool or _Pool(self.workers, self.ticks is not None, self.plugins)
        progress_queue = pool.queue if self.ticks is not None else None
        executor, stop = pool.executor, pool.stop
        keep = False
        pending: dict[Future[ChunkResult], list[Job]] = {}
        broken: list[list[Job]] = []
        limit = IN_FLIGHT_PER_WORKER * self.workers

        def fill() -> None:
            for chunk in islice(source, max(0, limit - len(pending))):
                pending[self._submit(executor, chunk, progress_queue)] = chunk

        try:
            fill()
            while pending:
                done, _ = wait(list(pending), timeout=0.2, return_when=FIRST_COMPLETED)
                if progress_queue is not None and self.ticks is not None:
                    while True:
                        try:
                            self.ticks(*progress_queue.get_nowait())
                        except queue_mod.Empty:
                            break
                for fut in done:
                    chunk = pending.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        broken.append(chunk)
                        continue
                    except PluginUnavailable as exc:
                        result = failed_chunk(chunk, str(exc))
                    on_result(chunk, result)
                if broken:
                    broken.extend(pending.values())
                    pending.clear()
                    return broken
                fill()
            keep = _keeping
        except BaseException:
            _wind_down(executor, pending, on_result, stop)
            raise
        finally:
            if keep:
                _kept[self.workers] = pool
            else:
                pool.close()
        return None

    def _isolated(self, job: Job, on_result: OnResult) -> None:
        ctx = mp.get_context("spawn")
        stop = ctx.Event()
        init = (os.getpid(), stop, self.plugins)
        executor = ProcessPoolExecutor(
            max_workers=1, mp_context=ctx, initializer=worker_init, initargs=init
        )
        fut = self._submit(executor, [job], None)
        try:
            result = fut.result()
        except BrokenProcessPool:
            result = failed_chunk([job], "worker process died (the solver crashed the interpreter)")
        except PluginUnavailable as exc:
            result = failed_chunk([job], str(exc))
        except BaseException:
            _wind_down(executor, {fut: [job]}, on_result, stop)
            raise
        finally:
            executor.shutdown(wait=True, cancel_futures=True)
        on_result([job], result)


# --- Dask ------------------------------------------------------------------------------------

#: Dask retries of a chunk whose task raised (a worker that dies: the scheduler's own retries)
DASK_RETRIES = 2

#: seconds a study waits on a cluster without workers (``--worker-timeout``): long enough for
#: workers started beside the client to register, short enough to notice a forgotten cluster
WORKER_TIMEOUT_S = 60.0

#: seconds between the client's looks at a cluster while no chunk comes back
DASK_POLL_S = 1.0


def _dask_chunk(chunk: list[Job] | bytes, plugins: Plugins = ()) -> ChunkResult:
    return run_chunk(received(chunk, plugins))


def _lost(fut: Any, exc: BaseException) -> str | None:
    """Why the finished Dask future ``fut``, whose result raised ``exc``, was lost to the
    cluster (cancelled, its workers or its connection lost, its result not fetched), or None
    when its own task raised ``exc`` (a failure of its runs)."""
    from distributed import CancelledError
    from distributed.comm import CommClosedError
    from distributed.scheduler import KilledWorker

    lost = KilledWorker | CommClosedError | CancelledError
    if fut.status == "error" and not isinstance(exc, lost):
        return None
    return describe(exc)


class DaskExecutor:
    """Chunks as tasks of a Dask distributed cluster; results come back to this client.

    ``scheduler``: the address of an existing cluster (``tcp://HOST:PORT``); without it a
    ``LocalCluster`` of ``workers`` single-threaded worker processes is started and stopped.
    The workers need voabench installed (the same version as the client); the client's plugin
    files travel with each chunk, its modules and entry points must be installed on the workers
    (a worker that lacks one fails the chunk, naming it). A cluster without
    workers for ``worker_timeout`` seconds stops the study (:class:`ClusterLost`), and so does
    a lost scheduler; chunks lost to the cluster are not stored (see :class:`ClusterLost`).
    """

    #: what each task loads first (set by :func:`make_executor`)
    plugins: Plugins = ()

    def __init__(
        self, workers: int, scheduler: str | None = None, worker_timeout: float = WORKER_TIMEOUT_S
    ) -> None:
        self.workers = workers
        self.scheduler = scheduler
        self.worker_timeout = worker_timeout

    def run(self, chunks: Iterable[list[Job]], on_result: OnResult) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise RuntimeError("--executor dask needs Dask: pip install 'voabench[dask]'") from None

        # the client logs a lost scheduler with tracebacks from its event loop, on loggers
        # of its own (distributed.client has its handler): ClusterLost says it in one line
        loggers = [logging.getLogger("distributed")] + [
            lg
            for name, lg in logging.root.manager.loggerDict.items()
            if name.startswith("distributed.") and isinstance(lg, logging.Logger) and lg.level
        ]
        levels = [lg.level for lg in loggers]
        for lg in loggers:
            lg.setLevel(logging.CRITICAL)
        try:
            self._connect_and_run(Client, LocalCluster, chunks, on_result)
        finally:
            for lg, level in zip(loggers, levels, strict=True):
                lg.setLevel(level)

    def _connect_and_run(
        self, Client: Any, LocalCluster: Any, chunks: Iterable[list[Job]], on_result: OnResult
    ) -> None:
        cluster = None
        if self.scheduler is None:
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
        else:
            client = Client(self.scheduler, timeout="30s")
        try:
            self._run(client, chunks, on_result)
        finally:
            try:
                client.close(timeout=10)
            except Exception:  # a lost scheduler: nothing left to close
                pass
            if cluster is not None:
                cluster.close()

    def _workers(self, client: Any) -> int:
        """Workers of the cluster now; raises :class:`ClusterLost` if the scheduler is gone."""
        lost = ClusterLost(f"lost the Dask scheduler {self.scheduler or ''}".rstrip())
        if client.status != "running":
            raise lost
        try:
            return len(client.nthreads())
        except Exception:
            raise lost from None

    def _run(self, client: Any, chunks: Iterable[list[Job]], on_result: OnResult) -> None:
        from distributed import wait as dask_wait

        address = client.scheduler.address
        n = self._workers(client)
        if n == 0:
            print(
                f"scheduler {address} has no workers; waiting up to {self.worker_timeout:g} s "
                "(--worker-timeout)",
                file=sys.stderr,
                flush=True,
            )
            try:
                client.wait_for_workers(1, timeout=self.worker_timeout)
            except TimeoutError:
                raise ClusterLost(
                    f"scheduler {address} has no workers after {self.worker_timeout:g} s "
                    "(--worker-timeout)"
                ) from None
            n = self._workers(client)
        self.workers = n = max(1, n)
        source = iter(chunks)
        pending: dict[Any, list[Job]] = {}
        lost: list[str] = []
        idle_since: float | None = None

        def fill() -> None:
            for chunk in islice(source, max(0, IN_FLIGHT_PER_WORKER * n - len(pending))):
                args = shipped(chunk, self.plugins)
                fut = client.submit(_dask_chunk, *args, pure=False, retries=DASK_RETRIES)
                pending[fut] = chunk

        try:
            fill()
            while pending:
                try:
                    done, _ = dask_wait(
                        list(pending), timeout=DASK_POLL_S, return_when="FIRST_COMPLETED"
                    )
                except TimeoutError:
                    done = set()
                if not done:  # nothing came back: is there still a cluster to wait on?
                    if self._workers(client) > 0:
                        idle_since = None
                    elif idle_since is None:
                        idle_since = time.monotonic()
                    elif time.monotonic() - idle_since > self.worker_timeout:
                        raise ClusterLost(
                            f"scheduler {address} has had no workers for "
                            f"{self.worker_timeout:g} s (--worker-timeout)"
                        )
                    continue
                idle_since = None
                for fut in done:
                    chunk = pending.pop(fut)
                    try:
                        result = fut.result()
                    except Exception as exc:
                        why = _lost(fut, exc)
                        if why is not None:
                            lost.append(why)
                            continue
                        # the task raised, after its retries
                        reason = f"dask worker failed: {describe(exc)}"
                        result = failed_chunk(chunk, reason[:300])
                    on_result(chunk, result)
                    fut.release()
                if lost and client.status != "running":
                    raise ClusterLost(f"lost the Dask scheduler {address}")
                fill()
            if lost:
                why = lost[0][:200]
                raise ClusterLost(f"lost {len(lost)} chunk(s) to the Dask cluster ({why})")
        except BaseException as exc:
            alive = client.status == "running"
            if pending and alive:
                try:
                    client.cancel(list(pending), force=True)
                except Exception:  # the scheduler went away meanwhile
                    pass
            if not alive and isinstance(exc, Exception) and not isinstance(exc, ClusterLost):
                raise ClusterLost(f"lost the Dask scheduler {address}") from None
            raise


def make_executor(
    name: str,
    jobs: int,
    scheduler: str | None = None,
    ticks: Callable[[int, int], None] | None = None,
    worker_timeout: float = WORKER_TIMEOUT_S,
    plugins: Plugins = (),
) -> Executor:
    """The executor ``name`` (``local`` or ``dask``) with ``jobs`` workers, which load
    ``plugins`` (this process has loaded them already)."""
    if name not in EXECUTORS:
        raise ValueError(f"--executor: unknown executor {name!r} ({', '.join(EXECUTORS)})")
    if name == "local" and jobs <= 1:
        return SerialExecutor(ticks)
    if name == "dask":
        pool: DaskExecutor | LocalExecutor = DaskExecutor(jobs, scheduler, worker_timeout)
    else:
        pool = LocalExecutor(jobs, ticks)
    pool.plugins = plugins
    return pool
