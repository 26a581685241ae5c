"""A run's outcome: tick status codes, the tick table made from the record, the run result."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from qpsolvers import Problem

from voabench.kernel.record import RecordF, RecordLayout

#: Per-tick status codes and their names in the tick table.
SOLVED, RELAXED, HOLD, FAILED = 0, 1, 2, 3
STATUS_NAMES = ("solved", "relaxed", "hold", "failed")


class TickColumns:
    """A run's tick table as named 1-D columns (numpy arrays, or a ``pd.Categorical``) without
    the cost of a DataFrame: what :func:`~voabench.results.summary.summarize` reads of a table (its
    length, ``columns``, ``table[name]``). Columns given as functions are computed on first
    use. :meth:`frame` is the DataFrame."""

    def __init__(self, columns: dict[str, Any], n: int, lazy: dict[str, Any] | None = None):
        self._columns = columns
        self._lazy = dict(lazy or {})
        self._n = n

    def __len__(self) -> int:
        return self._n

    @property
    def columns(self) -> list[str]:
        return [*self._columns, *self._lazy]

    def __getitem__(self, name: str) -> Any:
        if name in self._lazy:
            self._columns[name] = self._lazy.pop(name)()
        return self._columns[name]

    def frame(self) -> pd.DataFrame:
        """The columns as a DataFrame (no copy of the arrays)."""
        return pd.DataFrame({name: self[name] for name in self.columns}, copy=False)


@dataclass
class RunResult:
    """One run's outcome: run status, per-tick table, per-pair distances, optional QPs.

    ``table`` is the tick table as the simulator made it (a DataFrame, or the cheaper
    :class:`TickColumns`, which :func:`~voabench.results.summary.summarize` reads
    directly); ``ticks`` is always the DataFrame, made on first use.
    """

    status: str
    reason: str
    table: pd.DataFrame | TickColumns
    pair_distances: NDArray[np.float64]
    pair_labels: list[str]
    qps: list[Problem] | None = None
    wall_s: float = 0.0
    loop: str = "python"

    @cached_property
    def ticks(self) -> pd.DataFrame:
        return self.table if isinstance(self.table, pd.DataFrame) else self.table.frame()

    @property
    def n_ticks(self) -> int:
        return len(self.table)


def pair_labels(builder: Any) -> list[str]:
    """The labels of a builder's pair records (``o{obstacle}_l{link}``, ``cloud_l{link}``,
    ``self_l{i}_l{j}``)."""
    listed = [f"o{k}_l{link}" for k in range(len(builder.obstacles)) for link in builder.links]
    cloud = [f"cloud_l{link}" for link in builder.links] if builder.obstacles.n_cloud else []
    pairs = getattr(builder, "self_pairs", ())
    own = [f"self_l{int(i)}_l{int(j)}" for i, j in pairs]
    return listed + cloud + own


def bare_status(status: str) -> str:
    """A guarded solve's status without the ``error: `` prefix of a backend failure."""
    return status[7:] if status.startswith("error: ") else status


def tick_columns(
    layout: RecordLayout, rec: NDArray[np.float64], solver_status: dict[int, str]
) -> TickColumns:
    """The tick table of a closed-loop run from its record (views of it, not copies)."""

    def ints(field: RecordF) -> NDArray[np.int64]:
        return rec[:, layout.offset(field)].astype(np.int64)

    data: dict[str, Any] = {"tick": np.arange(len(rec), dtype=np.int64)}
    data.update((name, rec[:, col]) for name, col in layout.float_columns())
    code = ints(RecordF.STATUS)
    data["active_rows"] = ints(RecordF.ACTIVE_ROWS)
    data["status"] = pd.Categorical.from_codes(code, categories=list(STATUS_NAMES))
    data["iterations"] = ints(RecordF.ITERATIONS)
    data["found"] = code == SOLVED
    data["build_us"] = ints(RecordF.BUILD_NS) / 1e3
    data["solve_us"] = ints(RecordF.SOLVE_NS) / 1e3
    data["pairs_within_d2"] = ints(RecordF.PAIRS_WITHIN_D2)
    data["pruned_pairs"] = ints(RecordF.PRUNED_PAIRS)
    data["pruned_inside_d1"] = ints(RecordF.PRUNED_INSIDE_D1)
    data["tick_us"] = ints(RecordF.TICK_NS) / 1e3
    n = len(rec)
    return TickColumns(data, n, lazy={"solver_status": lambda: _solver_status(solver_status, n)})


def _solver_status(statuses: dict[int, str], n: int) -> pd.Series:
    """The backends' status text per tick ("" where the QP was solved)."""
    text = np.full(n, "", dtype=object)
    for k, st in statuses.items():
        text[k] = st
    return pd.Series(text, dtype="string")
