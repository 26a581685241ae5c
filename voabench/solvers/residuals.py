"""How far a point is from satisfying a QP, and its duality gap: the one implementation that
the control loop's records, the replay tables and every adapter's acceptance checks use.

A QP ``minimize 1/2 x'Px + q'x  s.t.  A x = b, G x <= h, lb <= x <= ub`` in qpsolvers' convention;
``m`` / ``k`` are the rows of ``A`` / ``G`` in use (buffers may hold more).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray
from qpsolvers import Problem

EMPTY_1D = np.zeros(0)
EMPTY_2D = np.zeros((0, 0))


@njit(cache=True)
def qp_residuals(
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    m: int,
    G: NDArray[np.float64],
    h: NDArray[np.float64],
    k: int,
    lb: NDArray[np.float64],
    ub: NDArray[np.float64],
    x: NDArray[np.float64],
) -> tuple[float, float, float]:
    """``(|A x - b|_inf, max(G x - h)^+, max(lb - x, x - ub)^+)`` over the first m / k rows."""
    n = x.shape[0]
    eq = 0.0
    for r in range(m):
        s = -b[r]
        for j in range(n):
            s += A[r, j] * x[j]
        eq = max(eq, abs(s))
    ineq = 0.0
    for r in range(k):
        s = -h[r]
        for j in range(n):
            s += G[r, j] * x[j]
        ineq = max(ineq, s)
    bound = 0.0
    for j in range(n):
        bound = max(bound, lb[j] - x[j], x[j] - ub[j])
    return eq, ineq, bound


@njit(cache=True)
def primal_violation(
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    m: int,
    G: NDArray[np.float64],
    h: NDArray[np.float64],
    k: int,
    lb: NDArray[np.float64],
    ub: NDArray[np.float64],
    x: NDArray[np.float64],
) -> float:
    """The largest of :func:`qp_residuals`; ``inf`` if ``x`` has a non-finite entry."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return np.inf
    eq, ineq, bound = qp_residuals(A, b, m, G, h, k, lb, ub, x)
    return max(eq, ineq, bound)


@njit(cache=True)
def relative_gap(
    P: NDArray[np.float64],
    q: NDArray[np.float64],
    b: NDArray[np.float64],
    m: int,
    h: NDArray[np.float64],
    k: int,
    lb: NDArray[np.float64],
    ub: NDArray[np.float64],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    z: NDArray[np.float64],
    z_box: NDArray[np.float64],
) -> float:
    """qpsolvers' duality gap ``|x'Px + q'x + b'y + h'z + lb'z_box^- + ub'z_box^+|`` divided by
    ``1 +`` the largest of those terms' magnitudes (infinite bounds contribute nothing)."""
    n = x.shape[0]
    xpx = 0.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += P[i, j] * x[j]
        xpx += x[i] * s
    qx = 0.0
    for i in range(n):
        qx += q[i] * x[i]
    by = 0.0
    for a in range(m):
        by += b[a] * y[a]
    hz = 0.0
    for g in range(k):
        hz += h[g] * z[g]
    lz = 0.0
    uz = 0.0
    for i in range(n):
        if z_box[i] < 0.0 and np.isfinite(lb[i]):
            lz += lb[i] * z_box[i]
        elif z_box[i] > 0.0 and np.isfinite(ub[i]):
            uz += ub[i] * z_box[i]
    scale = max(abs(xpx), abs(qx), abs(by), abs(hz), abs(lz), abs(uz))
    return abs(xpx + qx + by + hz + lz + uz) / (1.0 + scale)


@njit(cache=True)
def solution_checks(
    P: NDArray[np.float64],
    q: NDArray[np.float64],
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    m: int,
    G: NDArray[np.float64],
    h: NDArray[np.float64],
    k: int,
    lb: NDArray[np.float64],
    ub: NDArray[np.float64],
    point: tuple,
) -> tuple[float, float]:
    """:func:`primal_violation` and :func:`relative_gap` of ``point = (x, y, z, z_box)`` together
    (the gap is only computed when ``x`` is finite)."""
    x, y, z, z_box = point
    viol = primal_violation(A, b, m, G, h, k, lb, ub, x)
    if not np.isfinite(viol):
        return viol, np.inf
    return viol, relative_gap(P, q, b, m, h, k, lb, ub, x, y, z, z_box)


def _rows(M: object, v: object) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    if M is None:
        return EMPTY_2D, EMPTY_1D, 0
    Md = np.ascontiguousarray(M, dtype=np.float64)
    return Md, np.ascontiguousarray(v, dtype=np.float64).reshape(-1), int(Md.shape[0])


def problem_residuals(problem: Problem, x: NDArray[np.float64]) -> tuple[float, float, float]:
    """:func:`qp_residuals` of ``x`` on a ``qpsolvers.Problem`` (dense blocks, missing bounds
    are none)."""
    xv = np.ascontiguousarray(x, dtype=np.float64)
    n = xv.shape[0]
    A, b, m = _rows(problem.A, problem.b)
    G, h, k = _rows(problem.G, problem.h)
    lb = np.full(n, -np.inf) if problem.lb is None else np.asarray(problem.lb, dtype=np.float64)
    ub = np.full(n, np.inf) if problem.ub is None else np.asarray(problem.ub, dtype=np.float64)
    return qp_residuals(A, b, m, G, h, k, np.ascontiguousarray(lb), np.ascontiguousarray(ub), xv)
