"""The ``study`` table: runs per second of a study sample with each executor."""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from voabench.workflows.bench.case import BenchCase, BenchSettings


def study_table(n_runs: int = 400, duration: float | None = None) -> pd.DataFrame:
    """Runs per second of a study sample with each executor (see ``voabench bench --help``)."""
    from voabench.config import expand, parse_yaml, read_text
    from voabench.harness.runner import run_experiment

    text, source, stem = read_text("study_circle_random")
    raw = parse_yaml(text, source)
    schemes = len(raw["schemes"])
    raw["sample"]["n"] = max(1, n_runs // schemes)
    overrides = {} if duration is None else {"task.duration": duration, "control.duration": None}
    experiment = expand(raw, stem, source, overrides)
    rows = [_warm_process_row(experiment)]
    base = None
    in_process: dict[int, float] = {}
    for label, executor, workers in (
        ("local, 1 worker", "local", 1),
        ("local, 2 workers", "local", 2),
        ("dask LocalCluster, 2 workers", "dask", 2),
    ):
        with tempfile.TemporaryDirectory(prefix="voabench-study-") as tmp:
            t0 = time.perf_counter()
            run_experiment(experiment, FsPath(tmp), jobs=workers, progress=False, executor=executor)
            wall = time.perf_counter() - t0
            summary = pd.read_parquet(FsPath(tmp) / "summary.parquet")
        rate = len(summary) / wall
        base = rate if base is None else base
        loop = float(summary["wall_s"].sum())
        if executor == "local":
            in_process[workers] = wall
        rows.append(
            {
                "executor": label,
                "workers": workers,
                "runs": len(summary),
                "wall_s": wall,
                "runs_per_s": rate,
                "parallel_efficiency": rate / (workers * base),
                "overhead_ms_per_run": 1e3 * (wall * workers - loop) / len(summary),
            }
        )
    if duration is not None:  # the overrides, in the config the processes read
        raw = {**raw, "task": {**raw["task"], "duration": duration}}
        raw["control"] = {**raw.get("control", {}), "duration": None}
    rows += _whole_process_rows(raw, in_process)
    return pd.DataFrame(rows)


def _whole_process_rows(raw: dict[str, Any], in_process: dict[int, float]) -> list[dict]:
    """``voabench run`` of the same study with 1 and 2 local workers, launch to exit (imports,
    runs, worst reruns, reports and figures), each in a fresh process; its parallel efficiency
    against the 1-worker process, and ``fixed_s``: its wall time less the same runs' wall time
    in this process (:func:`study_table`'s local rows), what the study costs outside its runs."""
    import yaml

    from voabench.workflows.bench.startup import wall_time

    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="voabench-study-") as tmp:
        config = FsPath(tmp) / "study.yaml"
        config.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
        base = None
        for workers in (1, 2):
            out = FsPath(tmp) / f"out-{workers}"
            argv = [sys.executable, "-m", "voabench", "run", str(config), "--out", str(out)]
            wall = wall_time([*argv, "--jobs", str(workers), "--quiet"])
            runs = len(pd.read_parquet(out / "summary.parquet", columns=["run_id"]))
            rate = runs / wall
            base = rate if base is None else base
            rows.append(
                {
                    "executor": f"voabench run, local, launch to exit, {workers} worker(s)",
                    "workers": workers,
                    "runs": runs,
                    "wall_s": wall,
                    "runs_per_s": rate,
                    "parallel_efficiency": rate / (workers * base),
                    "overhead_ms_per_run": np.nan,
                    "fixed_s": wall - in_process.get(workers, np.nan),
                }
            )
    return rows


def _warm_process_row(experiment: Any) -> dict[str, Any]:
    """The study's runs in this process after a warm-up run of each scheme, with the garbage
    collector set as in a pool worker: the per-run cost outside the simulation loop."""
    import gc

    from voabench.harness.execute import freeze_after_warm_up, run_chunk
    from voabench.harness.plan import iter_jobs

    jobs = list(iter_jobs(experiment))
    schemes = len({j.scheme for j in jobs})
    gc.freeze()
    freeze_after_warm_up()
    try:
        run_chunk(jobs[:schemes])
        t0 = time.perf_counter()
        result = run_chunk(jobs)
        wall = time.perf_counter() - t0
    finally:
        freeze_after_warm_up(False)
        gc.unfreeze()
    loop = float(result.summary["wall_s"].sum())
    n = len(result.summary)
    return {
        "executor": "this process, warm",
        "workers": 1,
        "runs": n,
        "wall_s": wall,
        "runs_per_s": n / wall,
        "parallel_efficiency": np.nan,
        "overhead_ms_per_run": 1e3 * (wall - loop) / n,
    }


def table(case: BenchCase, settings: BenchSettings) -> pd.DataFrame:
    """The ``study`` table of ``--study-runs`` runs (its own study: not the case)."""
    return study_table(settings.study_runs, settings.duration)
