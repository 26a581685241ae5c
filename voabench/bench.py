"""``voabench bench``: what a control tick costs, measured on a closed-loop experiment.

Four tables, each printed and written as CSV under ``--out``:

- ``closed_loop``: per (scheme, solver), the median and p95 tick time, the median solve and
  build times, ticks per second and the wall time of the whole experiment (the simulation
  loop alone, tables excluded); median over ``--repeat`` runs after one warm-up run.
- ``native_vs_generic``: each native adapter beside its ``qpsolvers:<name>`` generic call on
  the same recorded QP sequence, warm and cold, with the speed-up; for a backend that reports
  its own time (PIQP), that time and the speed-up it bounds (generic call over backend time:
  what an adapter with no overhead at all would reach).
- ``lvi_pdnn``: the compiled discrete LVI-PDNN, warm-started, driving the loop, and its
  agreement with the reference solver on the same QP sequence.
- ``compile``: first-call compile time of the compiled kernels in a fresh process, with an
  empty numba cache and again with the cache the first process left.

Timings are wall-clock medians on a shared machine: compare rows of one run, not across runs.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from voabench.constants import ACCURACIES
from voabench.schemes import ProblemBuilder
from voabench.sim import ControlSettings, InitialState, run_closed_loop
from voabench.solvers import NATIVE, available_adapters, make_adapter
from voabench.tasks import Path


@dataclass(frozen=True)
class BenchCase:
    """One experiment to time: a builder per scheme, the path, the start and the loop settings."""

    name: str
    make_builder: Callable[[str], ProblemBuilder]
    path: Path
    initial: InitialState
    control: ControlSettings


def _run(case: BenchCase, scheme: str, solver: str, accuracy: str, **options: object):
    builder = case.make_builder(scheme)
    adapter = make_adapter(solver, accuracy=accuracy, **options)
    return run_closed_loop(builder, case.path, adapter, case.initial, case.control)


def closed_loop_table(
    case: BenchCase, schemes: Sequence[str], solvers: Sequence[str], repeat: int, accuracy: str
) -> pd.DataFrame:
    rows = []
    for scheme in schemes:
        for solver in solvers:
            _run(case, scheme, solver, accuracy)  # warm-up: compile, caches, first allocations
            runs = [_run(case, scheme, solver, accuracy) for _ in range(repeat)]
            tick = [r.ticks.tick_us.to_numpy() for r in runs]
            walls = np.array([r.wall_s for r in runs])
            last = runs[-1].ticks
            rows.append(
                {
                    "scheme": scheme,
                    "solver": solver,
                    "ticks": len(last),
                    "tick_us_median": float(np.median([np.median(t) for t in tick])),
                    "tick_us_p95": float(np.median([np.percentile(t, 95) for t in tick])),
                    "solve_us_median": float(
                        np.median([np.median(r.ticks.solve_us) for r in runs])
                    ),
                    "build_us_median": float(
                        np.median([np.median(r.ticks.build_us) for r in runs])
                    ),
                    "ticks_per_s": float(len(last) / np.median(walls)),
                    "wall_s": float(np.median(walls)),
                    "wall_s_min": float(walls.min()),
                    "max_pos_err_m": float(last.pos_err_m.max()),
                    "min_distance_m": float(last.min_distance_m.min()),
                    "unsolved_ticks": int((last.status != "solved").sum()),
                }
            )
    return pd.DataFrame(rows)


def _record(case: BenchCase, scheme: str) -> list:
    run = run_closed_loop(
        case.make_builder(scheme),
        case.path,
        make_adapter("daqp"),
        case.initial,
        case.control,
        record_qps=True,
    )
    assert run.qps is not None
    return run.qps


#: options under which a native adapter reports its backend's own time (``extras["backend_us"]``)
BACKEND_TIMING_OPTIONS: dict[str, dict[str, object]] = {"piqp": {"compute_timings": True}}


def _adapter_for(name: str, qps: list, accuracy: str, **options: object):
    """Adapter ``name``, set up for the sizes of the QP sequence ``qps``."""
    adapter = make_adapter(name, accuracy=accuracy, **options)
    n_eq = 0 if qps[0].A is None else qps[0].A.shape[0]
    max_ineq = max(0 if p.G is None else p.G.shape[0] for p in qps)
    adapter.setup(qps[0].P.shape[0], n_eq, max_ineq, 0.0)
    return adapter


def _backend_times(name: str, qps: list, accuracy: str) -> np.ndarray:
    """The backend's own update-and-solve times [µs] on ``qps`` (empty if it reports none)."""
    options = BACKEND_TIMING_OPTIONS.get(name)
    if options is None:
        return np.zeros(0)
    adapter = _adapter_for(name, qps, accuracy, **options)
    out = [adapter.solve(p, True) for p in qps]
    return np.array([r.solution.extras["backend_us"] for r in out if r.found])


def _solve_times(name: str, qps: list, accuracy: str, warm: bool) -> tuple[np.ndarray, np.ndarray]:
    adapter = _adapter_for(name, qps, accuracy)
    n = qps[0].P.shape[0]
    times = np.empty(len(qps))
    xs = np.full((len(qps), n), np.nan)
    for k, p in enumerate(qps):
        res = adapter.solve(p, warm)
        times[k] = res.solve_ns / 1e3
        if res.found:
            xs[k] = res.solution.x
    return times, xs


def native_vs_generic_table(
    case: BenchCase, scheme: str, solvers: Sequence[str], accuracy: str
) -> pd.DataFrame:
    qps = _record(case, scheme)
    available = set(available_adapters())
    rows = []
    for name in solvers:
        generic = f"qpsolvers:{name}"
        if name not in available or generic not in available:
            continue
        _solve_times(name, qps[:200], accuracy, True)  # warm-up
        warm, x_warm = _solve_times(name, qps, accuracy, True)
        cold, _ = _solve_times(name, qps, accuracy, False)
        gen, x_gen = _solve_times(generic, qps, accuracy, False)
        own = _backend_times(name, qps, accuracy)
        own_median = float(np.median(own)) if own.size else float("nan")
        rows.append(
            {
                "scheme": scheme,
                "solver": name,
                "qps": len(qps),
                "native_warm_us_median": float(np.median(warm)),
                "native_warm_us_p95": float(np.percentile(warm, 95)),
                "native_cold_us_median": float(np.median(cold)),
                "generic_us_median": float(np.median(gen)),
                "generic_us_p95": float(np.percentile(gen, 95)),
                "speedup_median": float(np.median(gen) / np.median(warm)),
                "backend_us_median": own_median,
                "speedup_bound": float(np.median(gen) / own_median),
                "max_dev_native_generic": float(np.nanmax(np.abs(x_warm - x_gen))),
            }
        )
    return pd.DataFrame(rows)


def lvi_pdnn_table(case: BenchCase, schemes: Sequence[str], repeat: int) -> pd.DataFrame:
    rows = []
    for scheme in schemes:
        table = closed_loop_table(case, [scheme], ["lvi_pdnn"], repeat, "high")
        qps = _record(case, scheme)
        _, x_ref = _solve_times("reference", qps, "high", False)
        lvi_t, x_lvi = _solve_times("lvi_pdnn", qps, "high", True)
        adapter = make_adapter("lvi_pdnn", accuracy="high")
        row = table.iloc[0].to_dict()
        row.update(
            {
                "replay_solve_us_median": float(np.median(lvi_t)),
                "max_dev_reference": float(np.nanmax(np.abs(x_lvi - x_ref))),
                "options": repr(adapter.options),
            }
        )
        rows.append(row)
    return pd.DataFrame(rows)


_COMPILE_PROBE = """
import time
t0 = time.perf_counter()
from voabench.bench import default_case
from voabench.sim import run_closed_loop
from voabench.solvers import make_adapter
t1 = time.perf_counter()
case = default_case(duration=0.01)
for scheme in ("woa", "toa", "voa", "damper"):
    builder = case.make_builder(scheme)
    run_closed_loop(builder, case.path, make_adapter("daqp"), case.initial, case.control)
t2 = time.perf_counter()
builder = case.make_builder("voa")
run_closed_loop(builder, case.path, make_adapter("lvi_pdnn"), case.initial, case.control)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def compile_table() -> pd.DataFrame:
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("empty cache", "cache from the first process"):
            t0 = time.perf_counter()
            out = subprocess.run(
                [sys.executable, "-c", _COMPILE_PROBE],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            ).stdout.split()
            total = time.perf_counter() - t0
            imp, loop, lvi = map(float, out[-3:])
            rows.append(
                {
                    "numba_cache": label,
                    "import_s": imp,
                    "first_ticks_all_schemes_s": loop,
                    "first_lvi_pdnn_tick_s": lvi,
                    "process_s": total,
                }
            )
    return pd.DataFrame(rows)


def case_from_config(
    config: str, scenario: str | None = None, duration: float | None = None
) -> BenchCase:
    """A bench case from a config file or embedded name (its first or named scenario)."""
    from voabench.config.load import load_experiment
    from voabench.harness.scene import build_scene

    overrides = (
        {"task.duration": duration, "control.duration": None} if duration is not None else None
    )
    experiment = load_experiment(config, overrides)
    scenarios = {s.name: s for s in experiment.scenarios}
    if scenario is not None and scenario not in scenarios:
        raise ValueError(f"scenario {scenario!r} not in {config}; known: {', '.join(scenarios)}")
    s = scenarios[scenario] if scenario is not None else experiment.scenarios[0]
    scene = build_scene(s, "woa", s.seeds[0])

    def make_builder(scheme: str) -> ProblemBuilder:
        return build_scene(s, scheme, s.seeds[0]).builder

    return BenchCase(
        f"{experiment.name}/{s.name}", make_builder, scene.path, scene.initial, scene.control
    )


def default_case(duration: float | None = None) -> BenchCase:
    """The paper's circle experiment (the embedded ``paper_circle`` config)."""
    return case_from_config("paper_circle", duration=duration)


def _print(title: str, df: pd.DataFrame) -> None:
    print(f"\n## {title}\n")
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="voabench bench",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "config",
        nargs="?",
        default=None,
        help="config file or embedded name (default: the paper circle)",
    )
    ap.add_argument("--scenario", default=None, help="scenario of CONFIG (default: the first)")
    ap.add_argument("--out", default="results/bench", help="folder for the CSV tables")
    ap.add_argument("--schemes", nargs="+", default=["woa", "toa", "voa", "damper"])
    ap.add_argument("--solvers", nargs="+", default=list(NATIVE))
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per (scheme, solver)")
    ap.add_argument("--accuracy", default="default", choices=list(ACCURACIES))
    ap.add_argument("--duration", type=float, default=None, help="override the run length [s]")
    ap.add_argument(
        "--skip",
        nargs="*",
        default=[],
        choices=["closed_loop", "native_vs_generic", "lvi_pdnn", "compile"],
    )
    args = ap.parse_args(argv)
    schemes = [s for part in args.schemes for s in part.split(",") if s]
    solvers = [s for part in args.solvers for s in part.split(",") if s]
    case = (
        default_case(args.duration)
        if args.config is None
        else case_from_config(args.config, args.scenario, args.duration)
    )
    out = FsPath(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ticks, dt_ms = case.control.n_ticks, case.control.dt * 1e3
    print(f"# voabench bench: {case.name}, {ticks} ticks of {dt_ms:g} ms")
    load = ""
    if hasattr(os, "getloadavg"):  # the machine may be shared: say how busy it was
        load = ", load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(
        f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}{load}"
    )
    tables: dict[str, pd.DataFrame] = {}
    if "closed_loop" not in args.skip:
        tables["closed_loop"] = closed_loop_table(
            case, schemes, solvers, args.repeat, args.accuracy
        )
    if "native_vs_generic" not in args.skip:
        tables["native_vs_generic"] = native_vs_generic_table(case, "voa", solvers, args.accuracy)
    if "lvi_pdnn" not in args.skip:
        tables["lvi_pdnn"] = lvi_pdnn_table(case, ["voa"], args.repeat)
    if "compile" not in args.skip:
        tables["compile"] = compile_table()
    for name, df in tables.items():
        _print(name, df)
        df.to_csv(out / f"{name}.csv", index=False)
    print(f"\nwrote {', '.join(f'{n}.csv' for n in tables)} to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
