"""VOA, the paper's vector-based scheme (eq. 9), written as a Python scheme plugin.

The same rows as the built-in ``voa``, one per active pair:

    -u^T (J_c theta_dot - v_o) <= S(d) max(-u^T (J_c theta_dot_prev - v_o), 0)

with ``u`` the unit vector from the obstacle to the critical point C, ``J_c`` the Jacobian of C,
``v_o`` the obstacle's velocity (zero for a static one) and ``S(d)`` the smoothing factor of
eq. 8. The critical point may move anywhere on the obstacle's far side of the tangent plane, and
towards it only as fast as it did at the previous tick, scaled down by ``S(d)``.

Use it in a config with ``plugins: [./voa_scheme.py]`` and ``schemes: [voa, voa_py]``
(``voa_circle.yaml`` beside this file): it drives the robot along the same trajectory as the
compiled ``voa``, a Python call per active pair slower.
"""

from __future__ import annotations

import numpy as np

from voabench.plugins import Pair, PairScheme, register_scheme


class VOAPython(PairScheme):
    """VOA in Python: -u^T J_c theta_dot <= S(d) max(-u^T J_c theta_dot_prev, 0)."""

    name = "voa_py"
    rows_per_pair = 1
    params: dict = {}

    def rows(self, pair: Pair) -> tuple[np.ndarray, np.ndarray]:
        u = pair.u
        g = -(u @ pair.jacobian)  # -u^T J_c, (n,)
        moving = float(u @ pair.obstacle_velocity)  # the row applied to -v_o: 0 if static
        approach = float(g @ pair.rates_prev) + moving  # -u^T (J_c theta_dot_prev - v_o)
        h = pair.smooth * max(approach, 0.0) - moving
        return g.reshape(1, -1), np.array([h])


register_scheme(VOAPython)
