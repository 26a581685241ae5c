"""The compiled tick of the problem builder: kinematics, pair rows, equality and bounds.

:func:`build_tick` is the one compiled call per tick that :class:`~voabench.schemes.builder.
ProblemBuilder` makes (and the compiled closed loop inlines); :func:`eta_bounds` the bounds of
the paper's eq. 11; :func:`place_moving_obstacles` puts the moving obstacles at their tick's
place. The column layouts of the builder's tick table are :class:`TrajCol` and
:class:`MovingCol`.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit

from voabench.kernel import view1, view2, view3
from voabench.kernel.tick import Param, TickF, TickI
from voabench.obstacles.shapes import CAPSULE
from voabench.robot.kernels import whole_body_kinematics
from voabench.schemes.pairs import build_pairs_and_rows
from voabench.schemes.pose import (
    orientation_rows,
    orientation_targets_from,
)


class TrajCol(IntEnum):
    """Columns of a row of :meth:`ProblemBuilder.tick_table` (one row per tick)."""

    R_D = 0  # task point r_d (3)
    RDOT_D = 3  # task velocity rdot_d (3)
    MOVING = 6  # then a block of MOVING_WIDTH per moving obstacle, laid out by MovingCol,
    # then, for a 6-row task, a block of ORIENT_WIDTH laid out by schemes.pose.OrientCol


class MovingCol(IntEnum):
    """Columns of a moving obstacle's block: the layout of ``ObstacleSet.motion_table``."""

    POS = 0  # reference point (3)
    VEL = 3  # velocity (3)


#: Columns of one moving obstacle's block in a tick-table row.
MOVING_WIDTH = 6


@njit(cache=True)
def eta_bounds(
    theta: np.ndarray,
    angle_lower: np.ndarray,
    angle_upper: np.ndarray,
    rate_limits: np.ndarray,
    p: float,
    lb: np.ndarray,
    ub: np.ndarray,
) -> None:
    """Eq. 11: ``eta- = max(p(theta- - theta), -rate)``, ``eta+ = min(p(theta+ - theta), rate)``.

    Wheels (the entries past ``theta``) have rate limits only. A joint outside its angle range
    would get ``eta- > eta+``; the box is then collapsed onto the bound that points back into
    the range, so it is never empty.
    """
    n_arm = theta.shape[0]
    for i in range(rate_limits.shape[0]):
        lo, hi = -rate_limits[i], rate_limits[i]
        if i < n_arm:
            lo = max(p * (angle_lower[i] - theta[i]), lo)
            hi = min(p * (angle_upper[i] - theta[i]), hi)
            if lo > hi:
                if theta[i] < angle_lower[i]:
                    hi = lo
                else:
                    lo = hi
        lb[i] = lo
        ub[i] = hi


@njit(cache=True)
def build_tick(
    code: int, fbuf: np.ndarray, flay: np.ndarray, ibuf: np.ndarray, ilay: np.ndarray
) -> int:
    """Kinematics, pair rows, equality and bounds for one tick; returns the inequality rows.

    Reads the state (``THETA``, ``POSE``), the task point (``R_D``, ``RDOT_D``) and ``REF``
    (the reference rate for ``nu``) from the tick state (:mod:`voabench.kernel.tick`); writes
    ``POINTS``, ``JACOBIANS``, the QP (``A``, ``B``, ``G``, ``H``, ``LB``, ``UB``) and the
    pair records.
    """
    chain = view2(fbuf, flay, TickF.CHAIN)
    prm = view1(fbuf, flay, TickF.PARAMS)
    theta = view1(fbuf, flay, TickF.THETA)
    pts = view2(fbuf, flay, TickF.POINTS)
    jac = view3(fbuf, flay, TickF.JACOBIANS)
    whole_body_kinematics(
        chain,
        view1(fbuf, flay, TickF.TOOL),
        view1(fbuf, flay, TickF.MOUNT),
        prm[Param.WHEEL_RADIUS],
        prm[Param.HALF_TRACK],
        theta,
        view1(fbuf, flay, TickF.POSE),
        view2(fbuf, flay, TickF.P_ARM),
        view2(fbuf, flay, TickF.Z_ARM),
        pts,
        jac,
    )
    A = view2(fbuf, flay, TickF.A)
    b = view1(fbuf, flay, TickF.B)
    r_d = view1(fbuf, flay, TickF.R_D)
    rdot_d = view1(fbuf, flay, TickF.RDOT_D)
    ee = pts.shape[0] - 1
    n = jac.shape[2]
    kp = prm[Param.FEEDBACK_GAIN]
    for r in range(3):
        for j in range(n):
            A[r, j] = jac[ee, r, j]
        b[r] = rdot_d[r] + kp * (r_d[r] - pts[ee, r])
    if A.shape[0] > 3:
        orientation_rows(fbuf, flay)
    eta_bounds(
        theta,
        view1(fbuf, flay, TickF.ANGLE_LOWER),
        view1(fbuf, flay, TickF.ANGLE_UPPER),
        view1(fbuf, flay, TickF.RATE_LIMITS),
        prm[Param.P],
        view1(fbuf, flay, TickF.LB),
        view1(fbuf, flay, TickF.UB),
    )
    return build_pairs_and_rows(code, fbuf, flay, ibuf, ilay)


@njit(cache=True)
def build_tick_from(
    code: int,
    fbuf: np.ndarray,
    flay: np.ndarray,
    ibuf: np.ndarray,
    ilay: np.ndarray,
    traj: np.ndarray,
    k: int,
) -> int:
    """:func:`build_tick` with the task point (and moving obstacles) from row ``k`` of ``traj``.

    ``traj``'s columns are :class:`TrajCol` (see :meth:`ProblemBuilder.tick_table`).
    """
    r_d = view1(fbuf, flay, TickF.R_D)
    rdot_d = view1(fbuf, flay, TickF.RDOT_D)
    for i in range(3):
        r_d[i] = traj[k, TrajCol.R_D + i]
        rdot_d[i] = traj[k, TrajCol.RDOT_D + i]
    if view1(fbuf, flay, TickF.B).shape[0] > 3:
        c = TrajCol.MOVING + MOVING_WIDTH * view1(ibuf, ilay, TickI.MOVING).shape[0]
        orientation_targets_from(fbuf, flay, traj, k, c)
    if traj.shape[1] > TrajCol.MOVING:
        place_moving_obstacles(fbuf, flay, ibuf, ilay, traj, k)
    return build_tick(code, fbuf, flay, ibuf, ilay)


@njit(cache=True)
def place_moving_obstacles(
    fbuf: np.ndarray, flay: np.ndarray, ibuf: np.ndarray, ilay: np.ndarray, traj: np.ndarray, k: int
) -> None:
    """Moving obstacles to row ``k`` of ``traj``: the j-th moving obstacle's reference point and
    velocity from its block of columns (:class:`TrajCol`, :class:`MovingCol`); a capsule's second
    end moves with it."""
    moving = view1(ibuf, ilay, TickI.MOVING)
    kinds = view1(ibuf, ilay, TickI.KINDS)
    pos = view2(fbuf, flay, TickF.OBSTACLES)
    extra = view2(fbuf, flay, TickF.OBST_EXTRA)
    start = view2(fbuf, flay, TickF.OBST_START)
    vel = view2(fbuf, flay, TickF.OBST_VEL)
    for j in range(moving.shape[0]):
        m = moving[j]
        c = TrajCol.MOVING + MOVING_WIDTH * j
        for i in range(3):
            pos[m, i] = traj[k, c + MovingCol.POS + i]
            vel[m, i] = traj[k, c + MovingCol.VEL + i]
            if kinds[m] == CAPSULE:
                extra[m, i] = start[m, 3 + i] + (pos[m, i] - start[m, i])
