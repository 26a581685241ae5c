"""The compiled end of a tick: check the solution against the QP, record the tick, Euler-step."""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.kernel import view1, view2
from voabench.kernel.record import RecordF
from voabench.kernel.tick import Param, TickF
from voabench.robot.kernels import integrate_state, mat3_mul_t, rotation_angle
from voabench.solvers.residuals import qp_residuals


@njit(cache=True)
def finish_tick(
    fbuf: np.ndarray,
    flay: np.ndarray,
    k: int,
    x: np.ndarray,
    n_rows: int,
    dt: float,
    rec: np.ndarray,
    rlay: np.ndarray,
    code: int,
    iterations: int,
    build_ns: int,
    solve_ns: int,
    unguarded: float,
) -> bool:
    """Record tick ``k`` (state before the step, QP residuals of ``x``), then Euler-step.

    Row ``k`` of ``rec`` receives the fields of :class:`~voabench.kernel.record.RecordF` (laid
    out by ``rlay``) but ``TICK_NS``, the caller's. ``unguarded`` is the smallest distance of
    the links without pair records (``inf`` if none; every link when the rows use the extended
    line): ``min_distance_m`` is over every link, ``guarded_min_distance_m`` over the obstacle
    pair records, ``min_self_distance_m`` over the link-link pairs (``inf`` if none). ``x``
    also becomes the builder's reference rate for the next tick. Returns False
    if the new state is not finite.
    """
    theta = view1(fbuf, flay, TickF.THETA)
    pose = view1(fbuf, flay, TickF.POSE)
    wheels = view1(fbuf, flay, TickF.WHEELS)
    ref = view1(fbuf, flay, TickF.REF)
    pts = view2(fbuf, flay, TickF.POINTS)
    r_d = view1(fbuf, flay, TickF.R_D)
    A = view2(fbuf, flay, TickF.A)
    b = view1(fbuf, flay, TickF.B)
    G = view2(fbuf, flay, TickF.G)
    h = view1(fbuf, flay, TickF.H)
    lb = view1(fbuf, flay, TickF.LB)
    ub = view1(fbuf, flay, TickF.UB)
    distance = view1(fbuf, flay, TickF.DISTANCE)
    prm = view1(fbuf, flay, TickF.PARAMS)
    stats = view1(fbuf, flay, TickF.STATS)
    n_arm = theta.shape[0]
    n = x.shape[0]
    ee = pts.shape[0] - 1
    row = rec[k]
    view1(row, rlay, RecordF.T)[0] = k * dt
    rec_theta = view1(row, rlay, RecordF.THETA)
    for i in range(n_arm):
        rec_theta[i] = theta[i]
    rec_pose = view1(row, rlay, RecordF.POSE)
    rec_ee = view1(row, rlay, RecordF.EE)
    rec_rd = view1(row, rlay, RecordF.R_D)
    err = 0.0
    for i in range(3):
        rec_pose[i] = pose[i]
        rec_ee[i] = pts[ee, i]
        rec_rd[i] = r_d[i]
        err += (pts[ee, i] - r_d[i]) ** 2
    view1(row, rlay, RecordF.POS_ERR)[0] = np.sqrt(err)
    if b.shape[0] > 3:
        rot = view1(fbuf, flay, TickF.EE_ROT)
        rd = view1(fbuf, flay, TickF.R_D_ROT)
        # the angle of R_d R^T, that of R_d^T R
        view1(row, rlay, RecordF.ORIENT_ERR)[0] = rotation_angle(
            mat3_mul_t(
                (rd[0], rd[1], rd[2], rd[3], rd[4], rd[5], rd[6], rd[7], rd[8]),
                (rot[0], rot[1], rot[2], rot[3], rot[4], rot[5], rot[6], rot[7], rot[8]),
            )
        )
    # the link-link pairs' records come last
    n_obst_rec = distance.shape[0] - view1(fbuf, flay, TickF.SELF_RADII).shape[0]
    dmin = np.inf
    for p in range(n_obst_rec):
        dmin = min(dmin, distance[p])
    dself = np.inf
    for p in range(n_obst_rec, distance.shape[0]):
        dself = min(dself, distance[p])
    everywhere = min(unguarded, np.inf if prm[Param.EXTENDED_LINE] != 0.0 else dmin)
    view1(row, rlay, RecordF.MIN_DISTANCE)[0] = everywhere
    view1(row, rlay, RecordF.GUARDED_MIN_DISTANCE)[0] = dmin
    view1(row, rlay, RecordF.MIN_SELF_DISTANCE)[0] = dself
    rec_x = view1(row, rlay, RecordF.THETA_DOT)
    for i in range(n):
        rec_x[i] = x[i]
        ref[i] = x[i]
    eq_res, ineq, bnd = qp_residuals(A, b, A.shape[0], G, h, n_rows, lb, ub, x)
    obj = 0.0
    for j in range(n):
        obj += 0.5 * x[j] * x[j]
    view1(row, rlay, RecordF.EQ_RESIDUAL)[0] = eq_res
    view1(row, rlay, RecordF.INEQ_VIOLATION)[0] = ineq
    view1(row, rlay, RecordF.BOUND_VIOLATION)[0] = bnd
    view1(row, rlay, RecordF.OBJECTIVE)[0] = obj
    view1(row, rlay, RecordF.ACTIVE_ROWS)[0] = n_rows
    view1(row, rlay, RecordF.STATUS)[0] = code
    view1(row, rlay, RecordF.ITERATIONS)[0] = iterations
    view1(row, rlay, RecordF.BUILD_NS)[0] = build_ns
    view1(row, rlay, RecordF.SOLVE_NS)[0] = solve_ns
    view1(row, rlay, RecordF.PAIRS_WITHIN_D2)[0] = stats[0]
    view1(row, rlay, RecordF.PRUNED_PAIRS)[0] = stats[1]
    view1(row, rlay, RecordF.PRUNED_INSIDE_D1)[0] = stats[2]
    rec_d = view1(row, rlay, RecordF.DISTANCE)
    for p in range(distance.shape[0]):
        rec_d[p] = distance[p]
    integrate_state(theta, wheels, pose, x, prm[Param.WHEEL_RADIUS], prm[Param.HALF_TRACK], dt)
    ok = True
    for i in range(n_arm):
        ok = ok and np.isfinite(theta[i])
    for i in range(3):
        ok = ok and np.isfinite(pose[i])
    return ok
