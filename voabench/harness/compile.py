"""The first run's compilation of the kernels: said, shown and done once, before the runs.

With an empty numba cache (a fresh install, or the cache dropped after an edit of compiled code,
:mod:`voabench._support.numba_cache`) every kernel a run calls is compiled on its first call, a
minute or more of silence. :func:`compile_kernels` does it up front instead, in this process:
the untimed warm-up of each (scheme, solver) of the experiment's first scenario
(:func:`~voabench.harness.execute.warm_up`), one bar step each. The kernels land in the cache,
from which the runs (and a pool's workers, which would otherwise each compile them again)
load them.
"""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Iterable, Iterator
from typing import Any, TextIO

from numba.core import event
from tqdm import tqdm

from voabench._support import collector, numba_cache
from voabench.config import Experiment
from voabench.harness.execute import is_warm, warm_up
from voabench.harness.plan import RunSpec, iter_jobs
from voabench.harness.scene import build_scene

tqdm.monitor_interval = 0  # no monitor thread, as in :mod:`voabench.harness.runner`

#: seconds the kernels of ``voabench run quick`` took to compile on an empty cache (2-core
#: x86_64 VM, Python 3.11, load average 1): the estimate until this install has compiled once
FIRST_COMPILE_S = 76.0

#: where the last compilation's duration is kept, beside the cache's stamp: the next estimate
DURATION_FILE = "compile-seconds.txt"


def estimate_s() -> float:
    """How long compiling is likely to take: the last compilation's time, else the measured
    :data:`FIRST_COMPILE_S`."""
    try:
        return float(
            (numba_cache.PACKAGE / "__pycache__" / DURATION_FILE).read_text(encoding="ascii")
        )
    except (OSError, ValueError):
        return FIRST_COMPILE_S


def first_runs(experiment: Experiment) -> list[RunSpec]:
    """One closed-loop run per (scheme, solver, options) of the experiment's first scenario."""
    seen: dict[tuple[str, str, str], RunSpec] = {}
    first = None
    for job in iter_jobs(experiment):
        spec = job.runs[0]
        first = spec.coords.scenario if first is None else first
        if spec.coords.scenario != first:
            break
        if spec.scenario.mode != "closed_loop" or spec.setup_error:
            continue
        options = repr(sorted(spec.solver.options.items()))
        seen.setdefault((spec.coords.scheme, spec.solver.solver, options), spec)
    return list(seen.values())


def warm_first_runs(experiment: Experiment, steps: Iterable[RunSpec] | None = None) -> None:
    """The untimed warm-up of each of :func:`first_runs` (or of ``steps``), in this process:
    the kernels are loaded (compiled, with an empty cache) and each (scheme, solver) is warm."""
    for spec in first_runs(experiment) if steps is None else steps:
        if is_warm(spec):
            continue
        try:
            scene = build_scene(spec.scenario, spec.coords.scheme, spec.coords.seed)
        except Exception:  # the run records its own setup error
            continue
        warm_up(spec, scene)


class _CompileNote(event.Listener):
    """Says once, on ``stream``, that numba starts compiling: its ``numba:compile`` event
    comes only for a kernel the cache lacks (a cached one loads without it)."""

    def __init__(self, stream: TextIO) -> None:
        self.stream, self.since = stream, None

    def on_start(self, ev: event.Event) -> None:
        if self.since is None:
            self.since = time.perf_counter()
            print(
                f"compiling kernels the cache lacks (once, at most about {estimate_s():.0f} s)",
                file=self.stream,
                flush=True,
            )

    def on_end(self, ev: event.Event) -> None:
        pass


def compile_kernels(
    experiment: Experiment,
    show: bool = True,
    bar: bool = True,
    stream: TextIO | None = None,
    warm_here: bool = False,
) -> float | None:
    """With an empty numba cache, compile the kernels the experiment's runs call, saying so on
    ``stream`` (stderr) when ``show``, with a bar when ``bar``; the seconds it took, or None
    when the cache is not empty. With a filled cache and ``warm_here`` (the runs use this
    process's warm-up: one worker here, or workers forked from here), warm up now, and say
    so if a kernel the cache lacks has to be compiled (a solver or scheme not run before)."""
    stream = sys.stderr if stream is None else stream
    if not numba_cache.is_empty():
        if warm_here:
            note = _CompileNote(stream)
            listening = event.install_listener("numba:compile", note)
            # loading cached kernels makes what lives on (numba's registries, mostly): no
            # collection (a compile from an empty cache, below, makes garbage cycles: with the
            # collector off it took half as much memory again)
            with collector.paused(), listening if show else contextlib.nullcontext():
                warm_first_runs(experiment)
            if note.since is not None:
                took = time.perf_counter() - note.since
                print(f"compiled the kernels in {took:.0f} s", file=stream, flush=True)
        return None
    specs = first_runs(experiment)
    if not specs:
        return None
    if show:
        print(f"compiling the kernels (once, about {estimate_s():.0f} s)", file=stream, flush=True)
    t0 = time.perf_counter()
    steps = tqdm(specs, file=stream, disable=not (show and bar), unit="scheme", leave=False)
    warm_first_runs(experiment, _described(steps))
    took = time.perf_counter() - t0
    if show:
        print(f"compiled the kernels in {took:.0f} s", file=stream, flush=True)
    try:
        (numba_cache.PACKAGE / "__pycache__" / DURATION_FILE).write_text(
            f"{took:.1f}\n", encoding="ascii"
        )
    except OSError:  # a read-only install keeps the measured estimate
        pass
    return took


def _described(steps: Any) -> Iterator[RunSpec]:
    """The specs of the bar ``steps``, each named on the bar as it starts."""
    for spec in steps:
        steps.set_description(f"{spec.coords.scheme}/{spec.coords.solver}")
        yield spec
