"""A control-barrier-function scheme: a Python scheme plugin with one parameter, ``gamma``.

The barrier of an active pair is its distance beyond the inner threshold, ``b = d - d1``; the
critical point C moves away from the obstacle at the rate ``db/dt = u^T (J_c theta_dot - v_o)``
(``u`` the unit vector from the obstacle to C, ``J_c`` the Jacobian of C, ``v_o`` the obstacle's
velocity). The CBF condition ``db/dt >= -gamma b`` is one row per pair:

    -u^T J_c theta_dot <= gamma (d - d1) - u^T v_o

so ``b`` decays no faster than ``exp(-gamma t)`` and never crosses zero while the QP is
feasible; inside ``d1`` the right-hand side turns negative and C is pushed back out. ``gamma``
[1/s] (default 5: the barrier may halve in about 0.14 s, gentler than the velocity damper's
slope of xi / (d2 - d1) = 20 /s at its defaults; with ``gamma = 20`` the rows are the damper's).

Use it in a config with ``plugins: [./cbf_scheme.py]`` and
``schemes: [voa, damper, {cbf: {gamma: 5.0}}]`` (``cbf_circle.yaml`` beside this file).
"""

from __future__ import annotations

import numpy as np

from voabench.plugins import Pair, PairScheme, register_scheme


class CBF(PairScheme):
    """Control barrier function: -u^T (J_c theta_dot - v_o) <= gamma (d - d1)."""

    name = "cbf"
    rows_per_pair = 1
    params = {"gamma": 5.0}

    def rows(self, pair: Pair) -> tuple[np.ndarray, np.ndarray]:
        u = pair.u
        g = -(u @ pair.jacobian)  # -u^T J_c, (n,)
        h = pair.params["gamma"] * (pair.d - pair.d1) - float(u @ pair.obstacle_velocity)
        return g.reshape(1, -1), np.array([h])


register_scheme(CBF)
