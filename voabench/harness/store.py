"""Results on disk: a Parquet dataset written one chunk of runs at a time, compacted at the end.

Each finished chunk of runs is written to ``DIR/runs/`` as ``part-<first>-<last>.parquet`` (its
summary rows, with each run's plan index and fingerprint) and, when ticks are kept,
``ticks-<first>-<last>.parquet`` (its tick rows, one in ``ticks_every``), each under a temporary
name and then renamed, the ticks first: a chunk is complete when its summary part exists, so an
interrupted study loses no finished run, and ``--resume`` skips every run stored under the same
fingerprint. At the end the parts are compacted, in plan order and one part in memory at a
time, into ``summary.parquet`` (always), ``summary.csv`` (up to :data:`CSV_ROW_LIMIT` rows) and
``ticks.parquet`` (unless ``ticks_every: 0``).

Memory of the compaction: one part file (a chunk's rows, at most a few hundred) plus Arrow's
write buffers, whatever the run count; the resume index holds one (index, fingerprint) pair per
stored run (about 150 bytes each).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from voabench.results.summary import SUMMARY_COLUMNS, RunSummary
from voabench.sim import STATUS_NAMES

RUNS_DIR = "runs"
SUMMARY_FILE = "summary.csv"
SUMMARY_PARQUET = "summary.parquet"
TICKS_FILE = "ticks.parquet"
MANIFEST_FILE = "manifest.json"
REPORT_FILE = "report.md"
REPORT_HTML_FILE = "report.html"
FIGURES_DIR = "figures"

#: ``summary.csv`` is written beside ``summary.parquet`` up to this many runs (about 60 MB);
#: beyond, only the Parquet file (a spreadsheet would not open it anyway)
CSV_ROW_LIMIT = 100_000

#: columns of a summary part that are not summary columns
INDEX_COLUMN = "_index"
FINGERPRINT_COLUMN = "_fingerprint"

_PART = re.compile(r"part-(\d+)-(\d+)\.parquet")

#: a file being written, ``.<name>.tmp-<pid>``, renamed to ``<name>`` once whole; an interrupt
#: or a crash can leave one, so every command that writes into DIR removes them first
TEMPORARY = re.compile(r"\.[^/]+\.(?:csv|parquet|json|md|html|png|py)\.tmp-\d+")


def write_options(schema: pa.Schema) -> dict[str, object]:
    """How every table here is written (``pq.write_table`` / ``pq.ParquetWriter`` keywords):
    zstd; a dictionary for the text columns only (run ids, statuses: few distinct values),
    not for the numbers, whose trajectories hardly repeat a value (Arrow would build a
    dictionary for each before falling back to plain pages: time spent, nothing saved); the
    floats ``BYTE_STREAM_SPLIT`` (their bytes grouped by position, which zstd compresses: a
    stored run's ticks about a third smaller and written about three times faster than with
    Arrow's defaults; lossless, and read by every reader of Parquet format 2.8 or later)."""
    text = [
        f.name
        for f in schema
        if pa.types.is_string(f.type)
        or pa.types.is_large_string(f.type)
        or pa.types.is_dictionary(f.type)
    ]
    floats = {f.name: "BYTE_STREAM_SPLIT" for f in schema if pa.types.is_floating(f.type)}
    return {"compression": "zstd", "use_dictionary": text, "column_encoding": floats or None}


_ARROW_TYPES = {"str": pa.string(), "int": pa.int64(), "float": pa.float64(), "bool": pa.bool_()}
#: Arrow schema of the summary columns (from :class:`RunSummary`'s field types)
SUMMARY_SCHEMA = pa.schema(
    [pa.field(f.name, _ARROW_TYPES[str(f.type)]) for f in fields(RunSummary)]
)
#: the stored type of each summary column by name (the index too): a part is written per chunk
_PART_TYPES = {**{f.name: f.type for f in SUMMARY_SCHEMA}, INDEX_COLUMN: pa.int64()}


@dataclass(frozen=True)
class ChunkResult:
    """What a chunk of runs sends back: its summary rows and the tick rows kept (or None).

    ``summary`` has the columns ``_index``, ``_fingerprint``, the summary columns and any
    extra columns of the runs (a sampled scene's drawn values).
    """

    summary: pd.DataFrame
    ticks: pd.DataFrame | None

    @property
    def indices(self) -> list[int]:
        return [int(i) for i in self.summary[INDEX_COLUMN]]


def tick_frame(
    run_id: str, ticks: pd.DataFrame, pair_distances: np.ndarray | None, pair_labels: Sequence[str]
) -> pd.DataFrame:
    """A run's tick rows as stored: ``run_id`` first, then the simulator's columns, then one
    ``d_<pair>`` column of obstacle-link distance per pair."""
    df = ticks.reset_index(drop=True).copy()
    df.insert(0, "run_id", pd.Series([run_id] * len(df), dtype="string"))
    if pair_distances is not None and len(df) and len(pair_labels):
        dist = np.asarray(pair_distances)[: len(df), : len(pair_labels)]
        pairs = pd.DataFrame(dist, columns=[f"d_{label}" for label in pair_labels])
        df = pd.concat([df, pairs], axis=1)  # one block: hundreds of pairs, no fragmentation
    return df


def keep_every(ticks: pd.DataFrame, every: int) -> pd.DataFrame:
    """Every ``every``-th tick row of one run (ticks 0, every, 2 every, ...) and its last;
    none with ``every == 0``."""
    if every == 0:
        return ticks.iloc[:0]
    if every <= 1 or len(ticks) <= 1:
        return ticks
    keep = np.zeros(len(ticks), dtype=bool)
    keep[::every] = True
    keep[-1] = True
    return ticks[keep].reset_index(drop=True)


def summary_frame(rows: Sequence[dict[str, object]]) -> pd.DataFrame:
    """Summary rows -> a frame with the summary columns first, extra columns after."""
    df = pd.DataFrame(list(rows))
    lead = [INDEX_COLUMN, FINGERPRINT_COLUMN, *SUMMARY_COLUMNS]
    extra = [c for c in df.columns if c not in lead]
    return df.reindex(columns=[c for c in lead if c in df.columns or c in SUMMARY_COLUMNS] + extra)


def _atomic_table(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp, **write_options(table.schema))
    os.replace(tmp, path)


def _summary_table(df: pd.DataFrame) -> pa.Table:
    table = pa.Table.from_pandas(df, preserve_index=False)
    names = table.column_names
    typed = [
        col.cast(_PART_TYPES[name]) if name in _PART_TYPES else col
        for name, col in zip(names, table.columns, strict=True)
    ]
    return pa.Table.from_arrays(typed, names=names)


def write_chunk(out: Path, result: ChunkResult) -> Path:
    """Write one finished chunk atomically (ticks first, then the summary part)."""
    idx = result.indices
    first, last = min(idx), max(idx)
    runs = out / RUNS_DIR
    runs.mkdir(parents=True, exist_ok=True)
    if result.ticks is not None and len(result.ticks):
        ticks = pa.Table.from_pandas(result.ticks, preserve_index=False)
        _atomic_table(ticks, runs / f"ticks-{first:09d}-{last:09d}.parquet")
    path = runs / f"part-{first:09d}-{last:09d}.parquet"
    _atomic_table(_summary_table(result.summary), path)
    return path


def summary_parts(out: Path) -> list[tuple[int, int, Path]]:
    """``(first, last, path)`` of every summary part in ``out``, by first index."""
    runs = out / RUNS_DIR
    if not runs.is_dir():
        return []
    parts = []
    for p in runs.iterdir():
        m = _PART.fullmatch(p.name)
        if m:
            parts.append((int(m.group(1)), int(m.group(2)), p))
    return sorted(parts)


def ticks_part(summary_part: Path) -> Path:
    return summary_part.with_name(summary_part.name.replace("part-", "ticks-", 1))


def stored(out: Path) -> dict[int, str]:
    """Plan index -> fingerprint of every run stored in ``out``'s parts (unreadable: skipped)."""
    done: dict[int, str] = {}
    for _, _, path in summary_parts(out):
        try:
            t = pq.read_table(path, columns=[INDEX_COLUMN, FINGERPRINT_COLUMN])
        except (OSError, pa.ArrowException):
            continue
        for i, fp in zip(t.column(0).to_pylist(), t.column(1).to_pylist(), strict=True):
            done[int(i)] = str(fp)
    return done


def prune(out: Path, keep: set[int]) -> None:
    """Drop from the parts every run not in ``keep`` (a run whose config changed, or a
    run no longer in the plan); a part left empty is removed with its ticks."""
    for _, _, path in summary_parts(out):
        try:
            table = pq.read_table(path)
        except (OSError, pa.ArrowException):
            path.unlink()
            ticks_part(path).unlink(missing_ok=True)
            continue
        idx = np.asarray(table.column(INDEX_COLUMN).to_pylist(), dtype=np.int64)
        mask = np.isin(idx, np.fromiter(keep, dtype=np.int64, count=len(keep)))
        if mask.all():
            continue
        tp = ticks_part(path)
        if not mask.any():
            path.unlink()
            tp.unlink(missing_ok=True)
            continue
        ids = set(table.column("run_id").filter(pa.array(mask)).to_pylist())
        if tp.is_file():
            ticks = pq.read_table(tp)
            keep_t = pa.array([r in ids for r in ticks.column("run_id").to_pylist()])
            _atomic_table(ticks.filter(keep_t), tp)
        _atomic_table(table.filter(pa.array(mask)), path)


def remove_temporaries(out: Path) -> None:
    """Remove the temporary files (:data:`TEMPORARY`) the harness writes in ``out``,
    ``out/runs`` and ``out/figures``; nothing else, and nothing through a symbolic link."""
    for folder in (out, out / RUNS_DIR, out / FIGURES_DIR):
        if folder.is_symlink() or not folder.is_dir():
            continue
        for p in folder.iterdir():
            if TEMPORARY.fullmatch(p.name) and (p.is_symlink() or p.is_file()):
                p.unlink(missing_ok=True)


def _schema(paths: Iterable[Path]) -> pa.Schema:
    schemas = [pq.read_schema(p) for p in paths]
    return pa.unify_schemas(schemas, promote_options="permissive")


#: summary rows written per batch by :func:`compact`: parts are read and written together up to
#: this many rows (one Parquet row group, one CSV append), which bounds the memory of a large study
COMPACT_BATCH_ROWS = 50_000


def compact(out: Path, n_runs: int, ticks: bool = True) -> list[str]:
    """Write ``summary.parquet`` (and ``summary.csv``, ``ticks.parquet``) from the parts, in
    plan order; return the names written. Raises if the parts do not hold ``n_runs`` runs."""
    parts = summary_parts(out)
    for (_, last, _), (first, _, path) in zip(parts, parts[1:], strict=False):
        if first <= last:
            raise RuntimeError(f"overlapping result parts in {out / RUNS_DIR} ({path.name})")
    # each footer read once here, each file once more for its rows (no file is kept open: a
    # large study has more parts than a process may open)
    metas = [(p, pq.read_metadata(p)) for _, _, p in parts]
    count = sum(m.num_rows for _, m in metas)
    if count != n_runs:
        raise RuntimeError(f"{out / RUNS_DIR} holds {count} of the {n_runs} runs")
    written = [SUMMARY_PARQUET]
    schema = pa.unify_schemas(
        [m.schema.to_arrow_schema() for _, m in metas], promote_options="permissive"
    )
    drop = [INDEX_COLUMN, FINGERPRINT_COLUMN]
    out_schema = pa.schema([f for f in schema if f.name not in drop])
    csv = n_runs <= CSV_ROW_LIMIT
    tmp = out / f".{SUMMARY_PARQUET}.tmp-{os.getpid()}"
    tmp_csv = out / f".{SUMMARY_FILE}.tmp-{os.getpid()}"
    with pq.ParquetWriter(tmp, out_schema, **write_options(out_schema)) as writer:
        header = True
        for batch in _batches(metas, COMPACT_BATCH_ROWS):
            tables = [_conform(pq.read_table(p).drop_columns(drop), out_schema) for p in batch]
            table = pa.concat_tables(tables)
            writer.write_table(table)
            if csv:
                table.to_pandas().to_csv(tmp_csv, index=False, header=header, mode="a")
                header = False
    if csv:
        if header:  # no parts: an empty table with its columns
            pd.DataFrame(columns=out_schema.names).to_csv(tmp_csv, index=False)
        os.replace(tmp_csv, out / SUMMARY_FILE)
        written.append(SUMMARY_FILE)
    os.replace(tmp, out / SUMMARY_PARQUET)
    if ticks:
        _compact_ticks(out, [ticks_part(p) for _, _, p in parts])
        written.append(TICKS_FILE)
    return written


def _batches(metas: Sequence[tuple[Path, pq.FileMetaData]], rows: int) -> Iterator[list[Path]]:
    """Consecutive groups of the files of ``metas`` of at most ``rows`` rows (a larger file
    alone)."""
    batch: list[Path] = []
    size = 0
    for path, meta in metas:
        n = meta.num_rows
        if batch and size + n > rows:
            yield batch
            batch, size = [], 0
        batch.append(path)
        size += n
    if batch:
        yield batch


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """``table`` with the columns and types of ``schema`` (absent columns null), in one pass
    over the columns: a wide tick table has one column per obstacle-link pair."""
    if table.schema.equals(schema, check_metadata=False):
        return table
    index = {name: i for i, name in enumerate(table.column_names)}
    cols = [
        table.column(index[f.name]) if f.name in index else pa.nulls(len(table), f.type)
        for f in schema
    ]
    return pa.Table.from_arrays(cols, names=schema.names).cast(schema)


def _compact_ticks(out: Path, paths: Sequence[Path]) -> None:
    present = [p for p in paths if p.is_file()]
    tmp = out / f".{TICKS_FILE}.tmp-{os.getpid()}"
    status_type = pa.dictionary(pa.int32(), pa.string())
    if not present:
        pq.write_table(pa.table({"run_id": pa.array([], pa.string())}), tmp)
        os.replace(tmp, out / TICKS_FILE)
        return
    schema = _schema(present)
    if "status" in schema.names:
        schema = schema.set(schema.get_field_index("status"), pa.field("status", status_type))
    with pq.ParquetWriter(tmp, schema, **write_options(schema)) as writer:
        for p in present:
            table = pq.read_table(p)
            if "status" in table.column_names:
                status = pd.Categorical(
                    table.column("status").to_pandas().astype(str), categories=list(STATUS_NAMES)
                )
                table = table.set_column(
                    table.column_names.index("status"),
                    "status",
                    pa.DictionaryArray.from_pandas(status).cast(status_type),
                )
            writer.write_table(_conform(table, schema))
    os.replace(tmp, out / TICKS_FILE)


def read_summary_table(out: Path) -> pd.DataFrame:
    """The summary of ``out``: ``summary.parquet`` if present, else ``summary.csv``."""
    from voabench.results.summary import read_summary

    if (out / SUMMARY_PARQUET).is_file():
        return pd.read_parquet(out / SUMMARY_PARQUET)
    return read_summary(str(out / SUMMARY_FILE))


def manifest_outputs(out: Path) -> list[str] | None:
    """The files a voabench run wrote into ``out`` (from its manifest), or None if ``out``
    holds no readable voabench manifest."""
    path = out / MANIFEST_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or "voabench" not in data:
        return None
    outputs = data.get("outputs")
    if isinstance(outputs, list) and all(isinstance(o, str) for o in outputs):
        return outputs
    # a manifest from before the outputs list: only the tables it certainly wrote (its
    # figures cannot be told from a user's pictures; those of the new run replace them by name)
    return [SUMMARY_FILE, TICKS_FILE, REPORT_FILE, MANIFEST_FILE]
