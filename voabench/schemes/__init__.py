"""Obstacle-avoidance schemes: WOA, TOA-I, TOA-II ("toa"), VOA and the velocity damper."""

from voabench.schemes.base import AvoidanceSettings, Scheme, smooth_factor
from voabench.schemes.builder import (
    RELAX_WEIGHT,
    Obstacles,
    PairInfo,
    ProblemBuilder,
    copy_problem,
    relaxed_problem,
)
from voabench.schemes.registry import SCHEMES, get_scheme
from voabench.schemes.tick_kernel import eta_bounds

__all__ = [
    "AvoidanceSettings",
    "Obstacles",
    "PairInfo",
    "ProblemBuilder",
    "RELAX_WEIGHT",
    "SCHEMES",
    "Scheme",
    "copy_problem",
    "eta_bounds",
    "get_scheme",
    "relaxed_problem",
    "smooth_factor",
]
