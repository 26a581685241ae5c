"""Critical-point geometry (paper Fig. 4): the point of a vulnerable link nearest an obstacle."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: A segment shorter than this is treated as a point (its direction is undefined).
MIN_SEGMENT_LENGTH = 1e-12


def critical_point(
    start: ArrayLike, end: ArrayLike, obstacle: ArrayLike, extended_line: bool = False
) -> tuple[NDArray[np.float64], float, float]:
    """Nearest point ``C`` to ``obstacle`` on the segment ``start -> end``.

    Returns ``(C, s, d)`` with ``C = start + s (end - start)`` and ``d = |C - obstacle|``.
    ``s`` is clamped to [0, 1] unless ``extended_line`` is true (the paper allows the link's
    extended line). A zero-length segment gives ``s = 0`` (``C = start``).
    """
    p0 = np.asarray(start, dtype=float)
    p1 = np.asarray(end, dtype=float)
    o = np.asarray(obstacle, dtype=float)
    seg = p1 - p0
    ll = float(seg @ seg)
    if ll < MIN_SEGMENT_LENGTH**2:
        s = 0.0
    else:
        s = float((o - p0) @ seg) / ll
        if not extended_line:
            s = min(1.0, max(0.0, s))
    c = p0 + s * seg
    return c, s, float(np.linalg.norm(c - o))


def critical_points(
    start: ArrayLike, end: ArrayLike, obstacle: ArrayLike, extended_line: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`critical_point` of many segments and obstacles at once (``(F, 3)`` each):
    ``(C (F, 3), d (F,))``."""
    p0 = np.asarray(start, dtype=float)
    seg = np.asarray(end, dtype=float) - p0
    o = np.asarray(obstacle, dtype=float)
    ll = np.einsum("fi,fi->f", seg, seg)
    short = ll < MIN_SEGMENT_LENGTH**2
    s = np.einsum("fi,fi->f", o - p0, seg) / np.where(short, 1.0, ll)
    if not extended_line:
        s = np.clip(s, 0.0, 1.0)
    s = np.where(short, 0.0, s)
    c = p0 + s[:, None] * seg
    return c, np.linalg.norm(c - o, axis=1)
