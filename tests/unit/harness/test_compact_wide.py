"""Compacting wide tick tables (one ``d_<pair>`` column per obstacle-link pair): the output
equals the parts read back and stacked, and a part already in the table's schema is written
as it is, with no work per column (the scaling itself: benchmarks/bench_compact.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import voabench.harness.store as store
from voabench.harness.store import (
    FINGERPRINT_COLUMN,
    INDEX_COLUMN,
    ChunkResult,
    compact,
    tick_frame,
    write_chunk,
)

N_PAIRS = 2000


def _labels(n: int) -> list[str]:
    return [f"o{o}_l{k}" for o in range(n // 4) for k in range(1, 5)]


def _part(out: Path, index: int, labels: list[str], n_ticks: int, seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    sim = pd.DataFrame(
        {
            "tick": np.arange(n_ticks),
            "t": np.arange(n_ticks) * 1e-3,
            "pos_err_m": rng.random(n_ticks),
            "status": pd.Categorical(
                ["solved", "relaxed"] * (n_ticks // 2),
                categories=["solved", "relaxed", "hold", "failed"],
            ),
        }
    )
    run_id = f"sample-{index:05d}/voa/daqp"
    ticks = tick_frame(run_id, sim, rng.random((n_ticks, len(labels))), labels)
    summary = pd.DataFrame({INDEX_COLUMN: [index], FINGERPRINT_COLUMN: ["x"], "run_id": [run_id]})
    write_chunk(out, ChunkResult(summary, ticks))
    return ticks


def test_a_wide_tick_table_compacts_to_the_parts_stacked(tmp_path: Path) -> None:
    labels = _labels(400)
    a = _part(tmp_path, 0, labels, 6, seed=1)
    b = _part(tmp_path, 1, labels, 4, seed=2)
    c = _part(tmp_path, 2, labels[:8], 2, seed=3)  # fewer pairs: the others are null
    compact(tmp_path, 3, ticks=True)
    got = pd.read_parquet(tmp_path / "ticks.parquet")
    assert list(got.columns) == [
        "run_id",
        "tick",
        "t",
        "pos_err_m",
        "status",
        *(f"d_{x}" for x in labels),
    ]
    assert len(got) == 12 and list(got["run_id"].iloc[[0, 6, 10]]) == [
        "sample-00000/voa/daqp",
        "sample-00001/voa/daqp",
        "sample-00002/voa/daqp",
    ]
    pairs = [f"d_{x}" for x in labels]
    np.testing.assert_array_equal(got[pairs].to_numpy()[:6], a[pairs].to_numpy())
    np.testing.assert_array_equal(got[pairs].to_numpy()[6:10], b[pairs].to_numpy())
    np.testing.assert_array_equal(got[pairs[:8]].to_numpy()[10:], c[pairs[:8]].to_numpy())
    assert got[pairs[8:]].iloc[10:].isna().all().all()
    assert list(got["status"].astype(str)) == ["solved", "relaxed"] * 6
    status = pq.read_schema(tmp_path / "ticks.parquet").field("status").type
    assert status == pa.dictionary(pa.int32(), pa.string())


def test_a_part_already_in_the_tables_schema_is_not_conformed_column_by_column(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    labels = _labels(N_PAIRS)
    for i in range(3):
        _part(tmp_path, i, labels, 4, seed=i)
    real = store._conform
    untouched: list[bool] = []

    def spy(table: pa.Table, schema: pa.Schema) -> pa.Table:
        result = real(table, schema)
        untouched.append(result is table)
        return result

    monkeypatch.setattr(store, "_conform", spy)
    compact(tmp_path, 3, ticks=True)
    # 3 summary parts, 3 tick parts: every one already in the compacted table's schema
    assert untouched == [True] * 6


def _encodings(path: Path) -> dict[str, set[str]]:
    meta = pq.read_metadata(path)
    found: dict[str, set[str]] = {}
    for g in range(meta.num_row_groups):
        for c in range(meta.num_columns):
            column = meta.row_group(g).column(c)
            found.setdefault(column.path_in_schema, set()).update(column.encodings)
    return found


def test_parts_and_tables_store_floats_byte_split_and_only_text_in_dictionaries(
    tmp_path: Path,
) -> None:
    labels = _labels(8)
    ticks = _part(tmp_path, 0, labels, 500, seed=4)
    part = next((tmp_path / "runs").glob("ticks-*.parquet"))
    written = [_encodings(part)]  # a worker's part, then the compacted table
    compact(tmp_path, 1, ticks=True)
    written.append(_encodings(tmp_path / "ticks.parquet"))
    for enc in written:
        for name in ("t", "pos_err_m", *(f"d_{x}" for x in labels)):
            assert "BYTE_STREAM_SPLIT" in enc[name] and "RLE_DICTIONARY" not in enc[name], name
        assert "RLE_DICTIONARY" in enc["run_id"] and "RLE_DICTIONARY" in enc["status"]
        assert "RLE_DICTIONARY" not in enc["tick"]
    got = pd.read_parquet(tmp_path / "ticks.parquet")
    for name in ("t", "pos_err_m", *(f"d_{x}" for x in labels)):  # bit for bit
        np.testing.assert_array_equal(got[name].to_numpy(), ticks[name].to_numpy())
    summary = _encodings(tmp_path / "summary.parquet")
    assert "RLE_DICTIONARY" in summary["run_id"]
