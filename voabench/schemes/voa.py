"""VOA, the paper's vector-based scheme (paper eq. 9).

One row per pair, ``J~_o = -u^T J_c`` with ``u = (C - O)/|C - O|``: the critical point may move
anywhere on the obstacle's far side of the tangent plane (paper Fig. 5), and towards it only at
``nu~ = S(d) max(J~_o theta_dot_ref, 0)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.schemes.base import Scheme
from voabench.schemes.toa import smoothed_rate_rhs


@njit(cache=True)
def direction_row(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    """Write ``-u^T J_c`` with ``u = diff / d``."""
    n = jc.shape[1]
    inv = 1.0 / d
    ux, uy, uz = diff[0] * inv, diff[1] * inv, diff[2] * inv
    for j in range(n):
        G[r0, j] = -(ux * jc[0, j] + uy * jc[1, j] + uz * jc[2, j])
    return 1


@njit(cache=True)
def pair_rows(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    return direction_row(jc, diff, d, G, r0)


@njit(cache=True)
def pair_rhs(rates, S, d, d1, d2, xi, h, r0, k) -> None:
    smoothed_rate_rhs(rates, S, h, r0, k)


#: this scheme's tag in the compiled dispatch of :mod:`voabench.schemes.registry`
CODE = 3


class VOA(Scheme):
    name = "voa"
    code = CODE
    rows_per_pair = 1
    summary = "vector-based: -u^T J_c theta_dot <= S(d) max(-u^T J_c theta_dot_prev, 0)"
