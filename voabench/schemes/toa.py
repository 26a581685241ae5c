"""TOA-II, the traditional scheme II and the paper's comparison "TOA" (paper eq. 8).

Rows as TOA-I, ``J_o = -sgn(C - O) ⋄ J_c``; right-hand side
``nu = S(d) max(J_o theta_dot_ref, 0)`` row by row, where ``theta_dot_ref`` is the previous
tick's solution (or the rate latched at the ``d2`` crossing).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.schemes.base import Scheme
from voabench.schemes.toa1 import sign_rows


@njit(cache=True)
def pair_rows(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    return sign_rows(jc, diff, G, r0)


@njit(cache=True)
def smoothed_rate_rhs(rates, S, h, r0, k) -> None:
    """``h = S(d) max(rate, 0)`` for each of the pair's rows."""
    for i in range(k):
        h[r0 + i] = S * max(rates[i], 0.0)


@njit(cache=True)
def pair_rhs(rates, S, d, d1, d2, xi, h, r0, k) -> None:
    smoothed_rate_rhs(rates, S, h, r0, k)


#: this scheme's tag in the compiled dispatch of :mod:`voabench.schemes.registry`
CODE = 2


class TOA(Scheme):
    name = "toa"
    code = CODE
    rows_per_pair = 3
    summary = "traditional scheme II: -sgn(C-O) ⋄ J_c theta_dot <= S(d) max(J_o theta_dot_prev, 0)"
