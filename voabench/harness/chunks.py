"""How a plan's jobs are cut into chunks for the executors: consecutive runs, guided sizes."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

from voabench.harness.plan import Job


def chunked(jobs: Iterable[Job], size: int | Callable[[int], int]) -> Iterator[list[Job]]:
    """``jobs`` in chunks of at most ``size`` runs of consecutive plan indices (a chunk never
    spans a run that is not in ``jobs``, so the stored parts stay in plan order). ``size`` may be
    a function of the number of runs already chunked (see :func:`guided`)."""
    sizer = size if callable(size) else (lambda done: size)
    chunk: list[Job] = []
    runs = 0
    done = 0
    limit = sizer(0)
    last = -2
    for job in jobs:
        first = job.runs[0].index
        if chunk and (runs + len(job.runs) > limit or first != last + 1):
            yield chunk
            done += runs
            chunk, runs = [], 0
            limit = sizer(done)
        chunk.append(job)
        runs += len(job.runs)
        last = job.runs[-1].index
    if chunk:
        yield chunk


def chunk_size(n_runs: int, workers: int, study: bool) -> int:
    """Runs per chunk at the start of a plan of ``n_runs``: 1 for an ordinary experiment (each
    finished run is stored at once); for a study, enough to amortize the round trip (about
    eight chunks per worker), at most :data:`MAX_CHUNK` so that an interrupt loses little."""
    if not study:
        return 1
    return max(1, min(MAX_CHUNK, n_runs // (8 * max(1, workers))))


def guided(n_runs: int, workers: int, study: bool) -> Callable[[int], int]:
    """Chunk sizes that shrink as the plan runs out (guided self-scheduling): the size for the
    runs left is :func:`chunk_size` of them, so the last chunks are small and no worker sits
    idle while another finishes a large one."""
    return lambda done: chunk_size(max(0, n_runs - done), workers, study)


#: most runs in one chunk of a study (about 10 s of circle runs)
MAX_CHUNK = 50
