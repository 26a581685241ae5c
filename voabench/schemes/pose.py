"""The rows a full-pose task adds to the equality, and the relaxed cost of a 6-row task.

A task with orientation rows (``task: {orientation: hold | follow}``, docs/design.md section 4)
has the three angular rows ``w J_w theta_dot = w (omega_d + k_o log(R_d R^T))`` under the
position rows; :func:`orientation_rows` writes them into the builder's tick state, reading the
task rotation and rate that :func:`~voabench.schemes.tick_kernel.build_tick_from` copies from the
orientation block of the run's tick table (:class:`OrientCol`).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit
from numpy.typing import NDArray
from qpsolvers import Problem

from voabench.kernel import view1, view2
from voabench.kernel.layout import Packed
from voabench.kernel.tick import Param, TickF
from voabench.robot.kernels import mat3_mul_t, rotation_log, tool_frame


class OrientCol(IntEnum):
    """Columns of a 6-row task's orientation block, after the moving obstacles' blocks."""

    ROT = 0  # R_d, row-major (9)
    OMEGA = 9  # omega_d, world frame (3)


#: Columns of the orientation block of a tick-table row.
ORIENT_WIDTH = 12


@njit(cache=True)
def orientation_rows(fbuf: np.ndarray, flay: np.ndarray) -> None:
    """Rows 3..5 of the equality: ``w J_w theta_dot = w (omega_d + k_o log(R_d R^T))``.

    ``J_w`` is the tool frame's world-frame angular Jacobian, so the error is the world-frame
    rotation vector taking the tool's rotation ``R`` to ``R_d`` (``log(R_d R^T) = -R_d
    log(R_d^T R)``, the body-frame error of the same angle); writes ``EE_ROT`` and ``JW``.
    """
    prm = view1(fbuf, flay, TickF.PARAMS)
    rot = view1(fbuf, flay, TickF.EE_ROT)
    jw = view2(fbuf, flay, TickF.JW)
    tool_frame(
        view2(fbuf, flay, TickF.CHAIN),
        view1(fbuf, flay, TickF.TOOL_ROT),
        prm[Param.WHEEL_RADIUS],
        prm[Param.HALF_TRACK],
        view1(fbuf, flay, TickF.THETA),
        view1(fbuf, flay, TickF.POSE),
        rot,
        jw,
    )
    rd = view1(fbuf, flay, TickF.R_D_ROT)
    omega_d = view1(fbuf, flay, TickF.OMEGA_D)
    A = view2(fbuf, flay, TickF.A)
    b = view1(fbuf, flay, TickF.B)
    err = rotation_log(
        mat3_mul_t(
            (rd[0], rd[1], rd[2], rd[3], rd[4], rd[5], rd[6], rd[7], rd[8]),
            (rot[0], rot[1], rot[2], rot[3], rot[4], rot[5], rot[6], rot[7], rot[8]),
        )
    )
    w, ko = prm[Param.ORIENT_WEIGHT], prm[Param.ORIENT_GAIN]
    for r in range(3):
        for j in range(A.shape[1]):
            A[3 + r, j] = w * jw[r, j]
        b[3 + r] = w * (omega_d[r] + ko * err[r])


@njit(cache=True)
def relaxed_cost_summed(
    P: np.ndarray, q: np.ndarray, A: np.ndarray, b: np.ndarray, weight: float
) -> tuple[np.ndarray, np.ndarray]:
    """``P + w A^T A`` and ``q - w A^T b`` summed row by row in a fixed order.

    The relaxed cost of a 6-row task: numpy's BLAS and the one numba calls give different
    bits for ``A^T A`` with six rows (not with three), so both loops use this one sum there.
    """
    n, m = q.shape[0], A.shape[0]
    Pr = np.empty((n, n))
    qr = np.empty(n)
    for i in range(n):
        for j in range(n):
            s = 0.0
            for r in range(m):
                s += (weight * A[r, i]) * A[r, j]
            Pr[i, j] = P[i, j] + s
        s = 0.0
        for r in range(m):
            s += (weight * A[r, i]) * b[r]
        qr[i] = q[i] - s
    return Pr, qr


def relaxed_summed_problem(problem: Problem, weight: float) -> Problem:
    """:func:`~voabench.schemes.builder.relaxed_problem` of a 6-row task, its cost from
    :func:`relaxed_cost_summed`."""
    P, q = relaxed_cost_summed(
        np.ascontiguousarray(problem.P, dtype=float),
        np.ascontiguousarray(problem.q, dtype=float),
        np.ascontiguousarray(problem.A, dtype=float),
        np.ascontiguousarray(problem.b, dtype=float),
        float(weight),
    )
    return Problem(P, q, problem.G, problem.h, None, None, problem.lb, problem.ub)


@njit(cache=True)
def orientation_targets_from(
    fbuf: np.ndarray, flay: np.ndarray, traj: np.ndarray, k: int, c: int
) -> None:
    """``R_D_ROT`` and ``OMEGA_D`` from row ``k`` of ``traj``, its orientation block at ``c``."""
    rd = view1(fbuf, flay, TickF.R_D_ROT)
    omega_d = view1(fbuf, flay, TickF.OMEGA_D)
    for i in range(9):
        rd[i] = traj[k, c + OrientCol.ROT + i]
    for i in range(3):
        omega_d[i] = traj[k, c + OrientCol.OMEGA + i]


def tool_rotation(f: Packed, theta: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray:
    """The tool frame's world rotation (3, 3) for a tick state's robot (its float fields
    ``f``) at ``theta``, ``pose``, by the kernel the rows use."""
    n = f[TickF.RATE_LIMITS].shape[0]
    rot, jw = np.empty(9), np.empty((3, n))
    prm = f[TickF.PARAMS]
    tool_frame(
        f[TickF.CHAIN],
        f[TickF.TOOL_ROT],
        prm[Param.WHEEL_RADIUS],
        prm[Param.HALF_TRACK],
        theta,
        pose,
        rot,
        jw,
    )
    return rot.reshape(3, 3)
