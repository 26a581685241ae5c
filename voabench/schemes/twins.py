"""Python twins of the compiled schemes, as :class:`~voabench.schemes.plugin.PairScheme`\\ s.

Each twin writes its scheme's rows from the formulas of docs/design.md (section 5) in NumPy,
relative to a moving obstacle as the compiled rows are (:mod:`voabench.schemes.pairs`): the
reference the compiled schemes are tested against, and what ``voabench bench`` times as "a
Python scheme". Not registered: pass a class to
:class:`~voabench.schemes.builder.ProblemBuilder`, or register it under its name.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from voabench.schemes.plugin import Pair, PairScheme

Rows = tuple[NDArray[np.float64], NDArray[np.float64]]


def sign_rows(pair: Pair) -> Rows:
    """``-sgn(C - O) ⋄ J_c`` and those rows applied to ``-v_o``."""
    sg = np.sign(pair.u)
    return -sg[:, None] * pair.jacobian, sg * pair.obstacle_velocity


def direction_row(pair: Pair) -> tuple[NDArray[np.float64], float]:
    """``-u^T J_c`` (n,) and the row applied to ``-v_o``."""
    u = pair.u
    return -(u @ pair.jacobian), float(u @ pair.obstacle_velocity)


class VOATwin(PairScheme):
    """VOA: -u^T (J_c theta_dot - v_o) <= S(d) max(-u^T (J_c theta_dot_prev - v_o), 0)."""

    name = "voa_twin"

    def rows(self, pair: Pair) -> Rows:
        g, moving = direction_row(pair)
        h = pair.smooth * max(float(g @ pair.rates_prev) + moving, 0.0) - moving
        return g.reshape(1, -1), np.array([h])


class DamperTwin(PairScheme):
    """Velocity damper: -u^T (J_c theta_dot - v_o) <= xi (d - d1)/(d2 - d1)."""

    name = "damper_twin"
    #: xi [m/s]: avoidance.damper_gain's default, which the compiled damper reads
    params = {"xi": 1.0}

    def rows(self, pair: Pair) -> Rows:
        g, moving = direction_row(pair)
        h = pair.params["xi"] * (pair.d - pair.d1) / (pair.d2 - pair.d1) - moving
        return g.reshape(1, -1), np.array([h])


class TOA1Twin(PairScheme):
    """TOA-I: -sgn(C - O) ⋄ (J_c theta_dot - v_o) <= 0."""

    name = "toa1_twin"
    rows_per_pair = 3

    def rows(self, pair: Pair) -> Rows:
        G, moving = sign_rows(pair)
        return G, -moving


class TOATwin(PairScheme):
    """TOA-II: the TOA-I rows <= S(d) max(their rate at theta_dot_prev, 0)."""

    name = "toa_twin"
    rows_per_pair = 3

    def rows(self, pair: Pair) -> Rows:
        G, moving = sign_rows(pair)
        return G, pair.smooth * np.maximum(G @ pair.rates_prev + moving, 0.0) - moving


#: the twin of each compiled scheme with rows (WOA has none)
TWINS: dict[str, type[PairScheme]] = {
    "voa": VOATwin,
    "damper": DamperTwin,
    "toa1": TOA1Twin,
    "toa": TOATwin,
}
