"""TOA-I, the traditional sign-based scheme I (paper eq. 7).

``J_o = -sgn(C - O) ⋄ J_c``: each row of ``J_c`` times the sign of the matching component of
``C - O``, negated; ``J_o theta_dot <= 0`` (3 rows per pair). Its feasible set for the critical
point's velocity is one octant (paper Fig. 5).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.schemes.base import Scheme


@njit(cache=True)
def sign_rows(jc: np.ndarray, diff: np.ndarray, G: np.ndarray, r0: int) -> int:
    """Write ``-sgn(diff_i) * jc[i]`` for i = 0, 1, 2 (``sgn(0) = 0``)."""
    n = jc.shape[1]
    for i in range(3):
        sg = 1.0 if diff[i] > 0.0 else (-1.0 if diff[i] < 0.0 else 0.0)
        for j in range(n):
            G[r0 + i, j] = -sg * jc[i, j]
    return 3


@njit(cache=True)
def pair_rows(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    return sign_rows(jc, diff, G, r0)


@njit(cache=True)
def pair_rhs(rates, S, d, d1, d2, xi, h, r0, k) -> None:
    for i in range(k):
        h[r0 + i] = 0.0


#: this scheme's tag in the compiled dispatch of :mod:`voabench.schemes.registry`
CODE = 1


class TOA1(Scheme):
    name = "toa1"
    code = CODE
    rows_per_pair = 3
    summary = "traditional scheme I: -sgn(C-O) ⋄ J_c theta_dot <= 0"
