"""Velocity damper, the peer scheme of today's robotics libraries.

The form Robotics Toolbox's NEO and mink use: ``-u^T J_c theta_dot <= xi (d - d1)/(d2 - d1)``,
one row per pair. The allowed approach speed falls linearly from ``xi`` at ``d2`` to 0 at
``d1``; inside ``d1`` the right-hand side turns negative and the point is pushed away.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.schemes.base import Scheme
from voabench.schemes.voa import direction_row


@njit(cache=True)
def pair_rows(jc: np.ndarray, diff: np.ndarray, d: float, G: np.ndarray, r0: int) -> int:
    return direction_row(jc, diff, d, G, r0)


@njit(cache=True)
def pair_rhs(rates, S, d, d1, d2, xi, h, r0, k) -> None:
    h[r0] = xi * (d - d1) / (d2 - d1)


#: this scheme's tag in the compiled dispatch of :mod:`voabench.schemes.registry`
CODE = 4


class Damper(Scheme):
    name = "damper"
    code = CODE
    rows_per_pair = 1
    summary = "velocity damper: -u^T J_c theta_dot <= xi (d - d1)/(d2 - d1)"
