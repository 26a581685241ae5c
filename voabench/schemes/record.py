"""The recording pass of the Python schemes: a compiled scheme whose rows are each pair's J_c.

A Python scheme (:class:`~voabench.schemes.plugin.PairScheme`) gets its pairs from the very
tick the compiled schemes run: :func:`~voabench.schemes.tick_kernel.build_tick` with this code
selects the pairs (the ``d2`` rule, the per-link cap, moving obstacles, the point cloud) and
computes their kinematics as for any compiled scheme, writes each kept pair's ``J_c`` as its
three rows of ``G`` and records the pair's geometry in ``TickF.PAIR_REC``
(:class:`~voabench.kernel.tick.PairRec`); the builder then fills ``G`` and ``h`` in Python
from those records. Not a scheme of the registry: no config names it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: this pass's tag in the compiled dispatch of :mod:`voabench.schemes.registry`
CODE = 99

#: rows each pair gets in the recording pass (the three rows of J_c)
ROWS = 3


@njit(cache=True)
def pair_rows(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    """Copy ``J_c`` into rows ``r0 .. r0 + 2`` (a one-column ``jc`` too: the obstacle term)."""
    n = jc.shape[1]
    for r in range(ROWS):
        for j in range(n):
            G[r0 + r, j] = jc[r, j]
    return ROWS


@njit(cache=True)
def pair_rhs(rates, S, d, d1, d2, xi, h, r0, k) -> None:
    for i in range(k):
        h[r0 + i] = 0.0
