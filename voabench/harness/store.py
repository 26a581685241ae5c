"""Results on disk: one part file per finished run, assembled into the output tables at the end.

Each run is written to ``DIR/runs/<key>.parquet`` (its tick rows, with the summary row and the
run's fingerprint in the file's metadata) under a temporary name, then renamed: a part file is
either complete or absent, so an interrupted sweep loses no finished run, and ``--resume``
skips every run whose part file carries the same fingerprint. ``summary.csv`` and
``ticks.parquet`` are assembled from the part files, in plan order, once all runs are done.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from voabench.harness.plan import RunSpec
from voabench.results import SUMMARY_COLUMNS, RunSummary
from voabench.sim import STATUS_NAMES

RUNS_DIR = "runs"
SUMMARY_FILE = "summary.csv"
TICKS_FILE = "ticks.parquet"
MANIFEST_FILE = "manifest.json"
REPORT_FILE = "report.md"
REPORT_HTML_FILE = "report.html"
FIGURES_DIR = "figures"

_META_SUMMARY = b"voabench.summary"
_META_FINGERPRINT = b"voabench.fingerprint"


def part_path(out: Path, spec: RunSpec) -> Path:
    return out / RUNS_DIR / f"{spec.key}.parquet"


def tick_frame(
    run_id: str, ticks: pd.DataFrame, pair_distances: np.ndarray | None, pair_labels: Sequence[str]
) -> pd.DataFrame:
    """A run's tick rows as stored: ``run_id`` first, then the simulator's columns, then one
    ``d_<pair>`` column of obstacle-link distance per pair."""
    df = ticks.reset_index(drop=True).copy()
    df.insert(0, "run_id", pd.Series([run_id] * len(df), dtype="string"))
    if pair_distances is not None and len(df):
        dist = np.asarray(pair_distances)[: len(df)]
        for j, label in enumerate(pair_labels):
            df[f"d_{label}"] = dist[:, j]
    return df


def keep_every(ticks: pd.DataFrame, every: int) -> pd.DataFrame:
    """Every ``every``-th tick row of one run (ticks 0, every, 2 every, ...) and its last."""
    if every <= 1 or len(ticks) <= 1:
        return ticks
    keep = np.zeros(len(ticks), dtype=bool)
    keep[::every] = True
    keep[-1] = True
    return ticks[keep].reset_index(drop=True)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_part(out: Path, spec: RunSpec, summary: RunSummary, ticks: pd.DataFrame) -> Path:
    """Write one finished run atomically (temporary name, then rename)."""
    path = part_path(out, spec)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(ticks, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[_META_SUMMARY] = json.dumps(summary.row()).encode()
    meta[_META_FINGERPRINT] = spec.fingerprint.encode()
    table = table.replace_schema_metadata(meta)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp, compression="zstd")
    os.replace(tmp, path)
    return path


def read_part_meta(path: Path) -> tuple[str, dict[str, object]] | None:
    """``(fingerprint, summary row)`` of a part file, or None if it is unreadable."""
    try:
        meta = pq.read_schema(path).metadata or {}
        return meta[_META_FINGERPRINT].decode(), json.loads(meta[_META_SUMMARY])
    except (OSError, KeyError, ValueError, pa.ArrowException):
        return None


def finished(out: Path, specs: Iterable[RunSpec]) -> set[int]:
    """Indices of the runs whose part file exists and matches the run's fingerprint."""
    done: set[int] = set()
    for spec in specs:
        path = part_path(out, spec)
        if path.is_file():
            meta = read_part_meta(path)
            if meta is not None and meta[0] == spec.fingerprint:
                done.add(spec.index)
    return done


def clear(out: Path) -> None:
    """Remove the part files and assembled outputs of an earlier run in ``out``."""
    runs = out / RUNS_DIR
    if runs.is_dir():
        for p in runs.iterdir():
            if p.suffix == ".parquet" or ".tmp-" in p.name:
                p.unlink()
    for name in (SUMMARY_FILE, TICKS_FILE, REPORT_FILE, REPORT_HTML_FILE, MANIFEST_FILE):
        if (out / name).is_file():
            (out / name).unlink()
    figures = out / FIGURES_DIR
    if figures.is_dir():
        for p in figures.glob("*.png"):
            p.unlink()


def remove_temporaries(out: Path) -> None:
    runs = out / RUNS_DIR
    if runs.is_dir():
        for p in runs.iterdir():
            if ".tmp-" in p.name:
                p.unlink(missing_ok=True)


def assemble(out: Path, specs: Sequence[RunSpec]) -> pd.DataFrame:
    """Write ``summary.csv`` and ``ticks.parquet`` from the part files, in plan order."""
    rows: list[dict[str, object]] = []
    frames: list[pd.DataFrame] = []
    for spec in sorted(specs, key=lambda s: s.index):
        path = part_path(out, spec)
        meta = read_part_meta(path)
        if meta is None:
            raise RuntimeError(f"run {spec.run_id!r} has no readable result file ({path})")
        rows.append(meta[1])
        frames.append(pd.read_parquet(path))
    summary = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    tmp = out / f".{SUMMARY_FILE}.tmp-{os.getpid()}"
    summary.to_csv(tmp, index=False)
    os.replace(tmp, out / SUMMARY_FILE)
    nonempty = [f for f in frames if len(f)]
    ticks = (
        pd.concat(nonempty, ignore_index=True)
        if nonempty
        else pd.DataFrame({"run_id": pd.Series([], dtype="string")})
    )
    if "status" in ticks.columns:
        ticks["status"] = pd.Categorical(ticks["status"].astype(str), categories=list(STATUS_NAMES))
    tmp = out / f".{TICKS_FILE}.tmp-{os.getpid()}"
    ticks.to_parquet(tmp, index=False, compression="zstd")
    os.replace(tmp, out / TICKS_FILE)
    return summary
