"""The Python scheme's part of a tick: its rows from the recording pass's pairs.

:class:`PythonRows` is what :class:`~voabench.schemes.builder.ProblemBuilder` calls after the
compiled tick of a :class:`~voabench.schemes.plugin.PairScheme` (the recording pass of
:mod:`voabench.schemes.record`): one :class:`~voabench.schemes.plugin.Pair` per kept pair,
in the order the compiled rows have, and the scheme's rows written into the tick's ``G`` and
``h``, checked for shape and finiteness.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from voabench.kernel.tick import PairRec, TickF, TickState
from voabench.schemes import record
from voabench.schemes.base import AvoidanceSettings
from voabench.schemes.plugin import (
    Pair,
    PairScheme,
    SchemeRowsError,
    check_rows,
    describe_pair,
)


@njit(cache=True)
def all_finite(G: np.ndarray, h: np.ndarray, rows: int) -> bool:
    """Whether the first ``rows`` rows of ``G`` and entries of ``h`` are finite."""
    for r in range(rows):
        if not np.isfinite(h[r]):
            return False
        for j in range(G.shape[1]):
            if not np.isfinite(G[r, j]):
                return False
    return True


class PythonRows:
    """``G``, ``h`` of a Python scheme in a builder's tick state: ``rows(recorded) -> rows``."""

    def __init__(
        self,
        scheme: PairScheme,
        state: TickState,
        links: NDArray[np.int64],
        cloud_index: NDArray[np.int64],
        avoidance: AvoidanceSettings,
        rows_per_pair: int,
    ) -> None:
        f = state.f
        self.scheme, self.rows_per_pair = scheme, rows_per_pair
        self.G, self.h, self.ref, self.pair_rec = (
            f[TickF.G],
            f[TickF.H],
            f[TickF.REF],
            f[TickF.PAIR_REC],
        )
        self.n = self.G.shape[1]
        self.d1, self.d2 = avoidance.d1, avoidance.d2
        self.link_numbers = links.tolist()
        self.cloud_index = cloud_index
        r = rows_per_pair
        self.slices = [slice(k * r, (k + 1) * r) for k in range(self.pair_rec.shape[0])]

    def __call__(self, recorded: int) -> int:
        """The rows of the pairs the recording pass kept (``recorded`` rows of their J_c); the
        row count. A bad ``rows`` result raises
        :class:`~voabench.schemes.plugin.SchemeRowsError`."""
        m = recorded // record.ROWS
        if m == 0:
            return 0
        n, r = self.n, self.rows_per_pair
        G, h = self.G, self.h
        jcs = G[:recorded].reshape(m, record.ROWS, n).copy()
        rec = self.pair_rec[:m].copy()
        ref = self.ref.copy()
        for a in (jcs, rec, ref):  # a scheme reads its pair; it cannot change the tick
            a.flags.writeable = False
        scheme = self.scheme
        rows, params, slices = scheme.rows, scheme.params, self.slices
        d1, d2 = self.d1, self.d2
        link_numbers, cloud_index = self.link_numbers, self.cloud_index
        # the scalars as Python numbers in one call, the vectors as views of the copies
        values = rec.tolist()
        us = rec[:, PairRec.U : PairRec.U + 3]
        points = rec[:, PairRec.POINT : PairRec.POINT + 3]
        near = rec[:, PairRec.OBSTACLE_POINT : PairRec.OBSTACLE_POINT + 3]
        vels = rec[:, PairRec.VELOCITY : PairRec.VELOCITY + 3]
        shape_g, shape_h, f64 = (r, n), (r,), np.float64
        for i in range(m):
            v = values[i]
            index = int(v[PairRec.INDEX])
            source = v[PairRec.SOURCE]
            cloud = source == 1.0
            own = source == 2.0  # a link-link pair: INDEX and LINK are segment numbers
            pair = Pair(
                v[PairRec.D],
                d1,
                d2,
                v[PairRec.SMOOTH],
                us[i],
                points[i],
                near[i],
                jcs[i],
                ref,
                vels[i],
                params,
                int(v[PairRec.LINK]) if own else link_numbers[int(v[PairRec.LINK])],
                -1 if cloud or own else index,
                int(cloud_index[index]) if cloud else -1,
                v[PairRec.S],
                index if own else -1,
            )
            try:
                out = rows(pair)
            except Exception as exc:
                text = str(exc).strip().splitlines()
                raise SchemeRowsError(
                    f"scheme {scheme.name!r}, rows for {describe_pair(pair)}: raised "
                    f"{type(exc).__name__}{': ' + text[0] if text else ''}"
                ) from None
            gi, hi = out if type(out) is tuple and len(out) == 2 else (None, None)
            if not (
                type(gi) is np.ndarray
                and gi.shape == shape_g
                and gi.dtype == f64
                and type(hi) is np.ndarray
                and hi.shape == shape_h
                and hi.dtype == f64
            ):
                gi, hi = check_rows(scheme, pair, out, n)
            sl = slices[i]
            G[sl] = gi
            h[sl] = hi
        total = m * r
        if not all_finite(G, h, total):
            for i in range(m):  # name the first pair at fault
                if not all_finite(G[i * r :], h[i * r :], r):
                    break
            raise SchemeRowsError(
                f"scheme {scheme.name!r}, rows for the kept pair {i + 1} of {m} "
                f"(link {_link_of(rec[i], link_numbers)}, "
                f"d = {rec[i, PairRec.D]:.4g} m): G or h is not finite (NaN or inf)"
            )
        return total


def _link_of(rec: np.ndarray, link_numbers: list[int]) -> int:
    """The 1-based link of a recorded pair (a link-link pair records its segment number)."""
    if rec[PairRec.SOURCE] == 2.0:
        return int(rec[PairRec.LINK])
    return link_numbers[int(rec[PairRec.LINK])]
