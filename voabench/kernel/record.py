"""The layout of a tick's record row: what the control loop's compiled step writes per tick.

A run's record is one float row per tick (``sim.step.finish_tick`` fills it), laid out by
:class:`RecordF` over the dimensions ``n_arm`` (arm joints), ``n`` (decision variables) and
``n_pairs`` (recorded pairs, see :mod:`voabench.kernel.tick`) and ``n_orient`` (1 for a task
with orientation rows, else 0: a position-only run has no orientation column, and its row the
layout it had before the field). The float fields become the tick
table's columns of the names in :data:`FLOAT_COLUMNS`; the integer fields (stored as floats)
are converted by the simulator; the last field is every pair's distance.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from voabench.kernel.layout import Field, Packed


class RecordF(Field):
    """Fields of a record row, in column order."""

    T = 1  # time [s]
    THETA = "n_arm"  # arm joint angles, before the step
    POSE = 3  # platform pose x_o, y_o, heading
    EE = 3  # end-effector position r
    R_D = 3  # task point r_d
    POS_ERR = 1  # |r - r_d| [m]
    ORIENT_ERR = "n_orient"  # angle of R_d^T R [rad] (6-row tasks)
    MIN_DISTANCE = 1  # smallest distance over every link [m]
    GUARDED_MIN_DISTANCE = 1  # smallest distance over the obstacle pair records [m]
    MIN_SELF_DISTANCE = 1  # smallest distance over the link-link pairs [m] (inf: none)
    THETA_DOT = "n"  # the rates applied in the step
    EQ_RESIDUAL = 1  # QP residuals of those rates
    INEQ_VIOLATION = 1
    BOUND_VIOLATION = 1
    OBJECTIVE = 1
    ACTIVE_ROWS = 1  # integers from here on: the QP's inequality rows
    STATUS = 1  # tick status code (sim.record.STATUS_NAMES)
    ITERATIONS = 1
    BUILD_NS = 1
    SOLVE_NS = 1
    PAIRS_WITHIN_D2 = 1
    PRUNED_PAIRS = 1  # pairs the per-link cap dropped
    PRUNED_INSIDE_D1 = 1  # of them inside d1
    TICK_NS = 1  # the loop's, written after the tick
    DISTANCE = "n_pairs"  # every pair's distance [m]


#: the float fields' table columns: one name per entry, or a pattern numbered from 1
FLOAT_COLUMNS: dict[RecordF, tuple[str, ...] | str] = {
    RecordF.T: ("t",),
    RecordF.THETA: "theta_{}",
    RecordF.POSE: ("x_o", "y_o", "heading"),
    RecordF.EE: ("r_x", "r_y", "r_z"),
    RecordF.R_D: ("rd_x", "rd_y", "rd_z"),
    RecordF.POS_ERR: ("pos_err_m",),
    RecordF.ORIENT_ERR: ("orientation_err_rad",),
    RecordF.MIN_DISTANCE: ("min_distance_m",),
    RecordF.GUARDED_MIN_DISTANCE: ("guarded_min_distance_m",),
    RecordF.MIN_SELF_DISTANCE: ("min_self_distance_m",),
    RecordF.THETA_DOT: "theta_dot_{}",
    RecordF.EQ_RESIDUAL: ("eq_residual",),
    RecordF.INEQ_VIOLATION: ("ineq_violation",),
    RecordF.BOUND_VIOLATION: ("bound_violation",),
    RecordF.OBJECTIVE: ("objective",),
}


class RecordLayout:
    """Where each field of a record row sits, for one robot and pair count."""

    def __init__(
        self, n_arm: int, n: int, n_pairs: int, n_orient: int = 0, n_self: int = 0
    ) -> None:
        dims = {"n_arm": n_arm, "n": n, "n_pairs": n_pairs, "n_orient": n_orient}
        packed = Packed(RecordF, dims, np.float64)
        #: link-link pairs among the records: without any, the table has no
        #: ``min_self_distance_m`` column (the tables of runs without self-collision stay as
        #: they were)
        self.n_self = n_self
        #: the layout table the compiled step takes (see :mod:`voabench.kernel.layout`)
        self.lay: NDArray[np.int64] = packed.lay
        #: the row's length
        self.width = int(self.lay[-1, 0] + self.lay[-1, 1])

    def offset(self, field: RecordF) -> int:
        """The row index of ``field``'s first entry."""
        return int(self.lay[field, 0])

    def span(self, field: RecordF) -> slice:
        """The row indices of ``field``."""
        start = self.offset(field)
        return slice(start, start + int(self.lay[field, 1]))

    def float_columns(self) -> list[tuple[str, int]]:
        """Every float field's table columns, as ``(name, row index)`` in row order."""
        out: list[tuple[str, int]] = []
        for field, names in FLOAT_COLUMNS.items():
            if field == RecordF.MIN_SELF_DISTANCE and not self.n_self:
                continue
            cols = range(self.span(field).start, self.span(field).stop)
            if not cols:
                continue
            labels = (
                [names.format(i) for i in range(1, len(cols) + 1)]
                if isinstance(names, str)
                else names
            )
            out.extend(zip(labels, cols, strict=True))
        return out
