"""Small dense linear algebra for the LVI-PDNN kernels: Cholesky and LU, in place, no allocation."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True)
def cholesky_lower(S: NDArray[np.float64], n: int, L: NDArray[np.float64]) -> bool:
    """``S[:n, :n] = L L^T`` (lower ``L``); False if ``S`` is not numerically positive definite."""
    scale = 0.0
    for i in range(n):
        scale = max(scale, abs(S[i, i]))
    for j in range(n):
        s = S[j, j]
        for c in range(j):
            s -= L[j, c] * L[j, c]
        if not s > 1e-12 * scale or scale == 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = S[i, j]
            for c in range(j):
                t -= L[i, c] * L[j, c]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True)
def lu_factor(W: NDArray[np.float64], N: int, piv: NDArray[np.int64]) -> bool:
    """In-place LU with partial pivoting of ``W[:N, :N]``; False if (numerically) singular."""
    scale = 0.0
    for i in range(N):
        for j in range(N):
            scale = max(scale, abs(W[i, j]))
    if scale == 0.0:
        return False
    for c in range(N):
        p = c
        big = abs(W[c, c])
        for i in range(c + 1, N):
            if abs(W[i, c]) > big:
                big = abs(W[i, c])
                p = i
        piv[c] = p
        if big <= 1e-13 * scale:
            return False
        if p != c:
            for j in range(N):
                t = W[c, j]
                W[c, j] = W[p, j]
                W[p, j] = t
        inv = 1.0 / W[c, c]
        for i in range(c + 1, N):
            f = W[i, c] * inv
            W[i, c] = f
            if f != 0.0:
                for j in range(c + 1, N):
                    W[i, j] -= f * W[c, j]
    return True


@njit(cache=True)
def lu_solve(
    W: NDArray[np.float64], N: int, piv: NDArray[np.int64], x: NDArray[np.float64]
) -> None:
    """Solve ``W x = rhs`` in place (``x`` holds ``rhs``) with the factors of :func:`lu_factor`."""
    for c in range(N):
        p = piv[c]
        if p != c:
            t = x[c]
            x[c] = x[p]
            x[p] = t
    for i in range(N):
        s = x[i]
        for j in range(i):
            s -= W[i, j] * x[j]
        x[i] = s
    for i in range(N - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, N):
            s -= W[i, j] * x[j]
        x[i] = s / W[i, i]
