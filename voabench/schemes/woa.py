"""WOA: without obstacle avoidance (paper §IV, scheme 1). No inequality rows."""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.schemes.base import Scheme


@njit(cache=True)
def pair_rows(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    return 0


@njit(cache=True)
def pair_rhs(rates, S, d, d1, d2, xi, h, r0, k) -> None:
    return None


#: this scheme's tag in the compiled dispatch of :mod:`voabench.schemes.registry`
CODE = 0


class WOA(Scheme):
    name = "woa"
    code = CODE
    rows_per_pair = 0
    summary = "no obstacle avoidance (equality and bounds only)"
