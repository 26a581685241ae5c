"""The pair stage of a tick: which (obstacle, link) pairs get rows, and their rows (docs/design.md).

Compiled, allocation-free. Links are capsules (segment plus radius), obstacles the shapes of
:mod:`voabench.obstacles`; ``d`` is surface to surface (:mod:`voabench.obstacles.distance`).

1. Every listed obstacle against every vulnerable link: distance, critical point and smoothing,
   recorded per pair (these are the per-pair distances of the tick table).
2. A static point cloud, through its grid: only the points within ``d2`` (plus both radii) of a
   link's bounding box are looked at; per link the nearest cloud point is recorded.
3. Per link, only the ``k`` nearest pairs with ``d < d2`` keep their rows (``k``:
   ``avoidance.max_pairs_per_link``); a dropped pair is counted, and counted apart when it lies
   inside ``d1``.
4. Rows of the kept pairs: the listed obstacles' pairs first, obstacle by obstacle and link by
   link (the order a single obstacle has always had), then each link's cloud pairs, nearest
   first.

A moving obstacle's rows constrain the critical point's velocity *relative to* the obstacle,
``J_c theta_dot - v_o``, when ``avoidance.obstacle_velocity`` is set. Every scheme's row is
``w^T J_c theta_dot`` for some direction ``w`` (``-u`` for VOA and the damper, ``-sgn ⋄`` for
TOA); the scheme's own ``pair_rows`` applied to the 3x1 "Jacobian" ``-v_o`` gives
``o = -w^T v_o``, so the relative row reads ``G theta_dot + o <= nu(rate + o)`` and
``h = nu - o``. With ``v_o = 0``, ``o = 0`` and the rows are bit for bit the static ones.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.kernel import view1, view2, view3
from voabench.kernel.tick import PairRec, Param, TickF, TickI
from voabench.obstacles.distance import link_obstacle_core, point_core
from voabench.obstacles.grid import points_near_segment
from voabench.obstacles.shapes import POINT, SPHERE
from voabench.schemes import record
from voabench.schemes.base import MIN_DIRECTION_NORM, smooth_factor
from voabench.schemes.registry import scheme_rhs, scheme_rows

#: ``TickF.STATS`` entries: pairs with d < d2, pairs dropped by the per-link cap, of them
#: inside d1
STAT_WITHIN_D2, STAT_PRUNED, STAT_PRUNED_INSIDE_D1 = 0, 1, 2


@njit(cache=True, inline="always")
def _keep(
    topd: np.ndarray,
    topi: np.ndarray,
    cnt: np.ndarray,
    li: int,
    d: float,
    ident: int,
    d1: float,
    stats: np.ndarray,
) -> None:
    """Insert pair ``ident`` at distance ``d`` into link ``li``'s sorted list of the k nearest."""
    k = topd.shape[1]
    c = cnt[li]
    if c < k:
        j = c
        cnt[li] = c + 1
    else:
        worst = topd[li, k - 1]
        stats[STAT_PRUNED] += 1
        if d >= worst:  # ties keep the pair met first
            if d < d1:
                stats[STAT_PRUNED_INSIDE_D1] += 1
            return
        if worst < d1:
            stats[STAT_PRUNED_INSIDE_D1] += 1
        j = k - 1
    while j > 0 and topd[li, j - 1] > d:
        topd[li, j] = topd[li, j - 1]
        topi[li, j] = topi[li, j - 1]
        j -= 1
    topd[li, j] = d
    topi[li, j] = ident


@njit(cache=True, inline="always")
def _emit(
    code: int,
    jac: np.ndarray,
    pts: np.ndarray,
    link: int,
    s: float,
    diff: np.ndarray,
    d: float,
    S: float,
    prm: np.ndarray,
    vel: np.ndarray,
    m: int,
    use_vel: bool,
    ref: np.ndarray,
    latch: bool,
    fresh: bool,
    latched_rates: np.ndarray,
    p: int,
    jc: np.ndarray,
    rates: np.ndarray,
    neg_vel: np.ndarray,
    term: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    row: int,
) -> int:
    """Rows of one kept pair, at parameter ``s`` of the link, with ``diff = C - O`` set."""
    n = jac.shape[2]
    dc = np.sqrt(diff[0] ** 2 + diff[1] ** 2 + diff[2] ** 2)
    if dc < MIN_DIRECTION_NORM:
        # the cores touch: no direction from O to C; use a fixed normal of the link
        # (link x z, or link x x when the link is vertical) so rows stay finite
        sx = pts[link, 0] - pts[link - 1, 0]
        sy = pts[link, 1] - pts[link - 1, 1]
        sz = pts[link, 2] - pts[link - 1, 2]
        nx, ny, nz = sy, -sx, 0.0
        if nx * nx + ny * ny < 1e-24:
            nx, ny, nz = 0.0, sz, -sy
        nn = np.sqrt(nx * nx + ny * ny + nz * nz)
        if nn < 1e-12:
            nx, ny, nz, nn = 0.0, 0.0, 1.0, 1.0
        diff[0], diff[1], diff[2] = nx / nn, ny / nn, nz / nn
        dc = 1.0
    for r in range(3):
        for j in range(n):
            jc[r, j] = (1.0 - s) * jac[link - 1, r, j] + s * jac[link, r, j]
    nrows = scheme_rows(code, jc, diff, dc, G, row)
    if nrows > rates.shape[0]:
        raise ValueError("a scheme wrote more rows than its rows_per_pair")
    if use_vel:
        neg_vel[0, 0], neg_vel[1, 0], neg_vel[2, 0] = -vel[m, 0], -vel[m, 1], -vel[m, 2]
        scheme_rows(code, neg_vel, diff, dc, term, 0)
    for r in range(nrows):
        acc = 0.0
        for j in range(n):
            acc += G[row + r, j] * ref[j]
        if use_vel:
            acc += term[r, 0]
        if latch:
            if fresh:
                latched_rates[p, r] = acc
            acc = latched_rates[p, r]
        rates[r] = acc
    scheme_rhs(code, rates, S, d, prm[Param.D1], prm[Param.D2], prm[Param.XI], h, row, nrows)
    if use_vel:
        for r in range(nrows):
            h[row + r] -= term[r, 0]
    return nrows


@njit(cache=True, inline="always")
def _record_pair(
    rec: np.ndarray,
    i: int,
    source: int,
    index: int,
    li: int,
    d: float,
    S: float,
    diff: np.ndarray,
    cx: float,
    cy: float,
    cz: float,
    ox: float,
    oy: float,
    oz: float,
    s: float,
    vel: np.ndarray,
    m: int,
    use_vel: bool,
    row: int,
) -> None:
    """Row ``i`` of ``TickF.PAIR_REC``: a kept pair as :func:`_emit` saw it (the recording
    pass of the Python schemes, :mod:`voabench.schemes.record`)."""
    # as _emit forms u: 1 / |C - O| times C - O (the substitute normal has norm 1)
    inv = 1.0 / np.sqrt(diff[0] ** 2 + diff[1] ** 2 + diff[2] ** 2)
    rec[i, PairRec.SOURCE] = source
    rec[i, PairRec.INDEX] = index
    rec[i, PairRec.LINK] = li
    rec[i, PairRec.D] = d
    rec[i, PairRec.SMOOTH] = S
    rec[i, PairRec.S] = s
    rec[i, PairRec.FIRST_ROW] = row
    c = (cx, cy, cz)
    o = (ox, oy, oz)
    for r in range(3):
        rec[i, PairRec.U + r] = diff[r] * inv
        rec[i, PairRec.POINT + r] = c[r]
        rec[i, PairRec.OBSTACLE_POINT + r] = o[r]
        rec[i, PairRec.VELOCITY + r] = vel[m, r] if use_vel else 0.0


@njit(cache=True)
def build_pairs_and_rows(
    code: int, fbuf: np.ndarray, flay: np.ndarray, ibuf: np.ndarray, ilay: np.ndarray
) -> int:
    """Pair records and rows of one tick; returns the row count.

    Reads the frame origins and Jacobians, the obstacles, the cloud and its grid, the reference
    rate and the avoidance parameters of the tick state; writes ``G``, ``H``, the pair records
    (listed pair ``p = obstacle * n_links + link index``, then with a cloud record
    ``n_listed + link index``, its link's nearest cloud point, whose rows are all that link's
    cloud rows) and ``STATS``, and updates ``WAS_ACTIVE`` (listed pairs) for latching.
    """
    pts = view2(fbuf, flay, TickF.POINTS)
    jac = view3(fbuf, flay, TickF.JACOBIANS)
    pos = view2(fbuf, flay, TickF.OBSTACLES)
    radii = view1(fbuf, flay, TickF.RADII)
    extra = view2(fbuf, flay, TickF.OBST_EXTRA)
    vel = view2(fbuf, flay, TickF.OBST_VEL)
    link_radii = view1(fbuf, flay, TickF.LINK_RADII)
    cloud = view2(fbuf, flay, TickF.CLOUD)
    prm = view1(fbuf, flay, TickF.PARAMS)
    ref = view1(fbuf, flay, TickF.REF)
    jc = view2(fbuf, flay, TickF.JC)
    diff = view1(fbuf, flay, TickF.DIFF)
    rates = view1(fbuf, flay, TickF.RATES)
    neg_vel = view2(fbuf, flay, TickF.NEG_VEL)
    term = view2(fbuf, flay, TickF.VEL_TERM)
    br = view1(fbuf, flay, TickF.BREAKS)
    topd = view2(fbuf, flay, TickF.TOPD)
    stats = view1(fbuf, flay, TickF.STATS)
    G = view2(fbuf, flay, TickF.G)
    h = view1(fbuf, flay, TickF.H)
    distance = view1(fbuf, flay, TickF.DISTANCE)
    s_param = view1(fbuf, flay, TickF.S)
    smooth = view1(fbuf, flay, TickF.SMOOTH)
    critical = view2(fbuf, flay, TickF.CRITICAL_POINT)
    latched_rates = view2(fbuf, flay, TickF.LATCHED)
    links = view1(ibuf, ilay, TickI.LINKS)
    kinds = view1(ibuf, ilay, TickI.KINDS)
    active_of = view1(ibuf, ilay, TickI.ACTIVE)
    first_row = view1(ibuf, ilay, TickI.FIRST_ROW)
    n_rows_of = view1(ibuf, ilay, TickI.N_ROWS)
    was_active = view1(ibuf, ilay, TickI.WAS_ACTIVE)
    topi = view2(ibuf, ilay, TickI.TOPI)
    cnt = view1(ibuf, ilay, TickI.CNT)
    kept = view1(ibuf, ilay, TickI.KEPT)
    pair_rec = view2(fbuf, flay, TickF.PAIR_REC)
    recording = code == record.CODE
    n_rec = 0
    d1, d2 = prm[Param.D1], prm[Param.D2]
    extended = prm[Param.EXTENDED_LINE] != 0.0
    latched = prm[Param.LATCHED] != 0.0
    use_vel = prm[Param.OBSTACLE_VELOCITY] != 0.0
    has_rows = rates.shape[0] > 0
    nl = links.shape[0]
    n_obst = kinds.shape[0]
    n_listed = n_obst * nl
    stats[0], stats[1], stats[2] = 0.0, 0.0, 0.0
    n_within = 0
    # link by link (each link's pairs met in obstacle order, as the k-nearest lists need), the
    # link's ends and radius held in locals: the tick buffers share one array, so values read
    # from it would be read again after every store
    for li in range(nl):
        cnt[li] = 0
        link = links[li]
        ax, ay, az = pts[link - 1, 0], pts[link - 1, 1], pts[link - 1, 2]
        bx, by, bz = pts[link, 0], pts[link, 1], pts[link, 2]
        r_link = link_radii[li]
        for m in range(n_obst):
            p = m * nl + li
            kind = kinds[m]
            if kind == POINT or kind == SPHERE:
                dc, s, cx, cy, cz = point_core(
                    ax, ay, az, bx, by, bz, pos[m, 0], pos[m, 1], pos[m, 2], extended
                )
            else:
                dc, s, cx, cy, cz, _, _, _ = link_obstacle_core(
                    pts, link - 1, kind, pos, extra, m, extended, br
                )
            d = dc - radii[m] - r_link
            distance[p], s_param[p] = d, s
            critical[p, 0], critical[p, 1], critical[p, 2] = cx, cy, cz
            first_row[p] = 0
            n_rows_of[p] = 0
            kept[p] = 0
            if d < d2:
                smooth[p] = smooth_factor(d, d1, d2)
                active_of[p] = 1
                n_within += 1
                if has_rows:
                    _keep(topd, topi, cnt, li, d, p, d1, stats)
            else:
                smooth[p] = 1.0  # smooth_factor beyond d2
                active_of[p] = 0
    stats[STAT_WITHIN_D2] += n_within
    n_cloud = cloud.shape[0]
    if n_cloud > 0:
        meta = view1(fbuf, flay, TickF.CLOUD_META)
        start = view1(ibuf, ilay, TickI.CLOUD_START)
        cand = view1(ibuf, ilay, TickI.CAND)
        cloud_radius = prm[Param.CLOUD_RADIUS]
        for li in range(nl):
            rec = n_listed + li
            link = links[li]
            ax, ay, az = pts[link - 1, 0], pts[link - 1, 1], pts[link - 1, 2]
            bx, by, bz = pts[link, 0], pts[link, 1], pts[link, 2]
            margin = d2 + link_radii[li] + cloud_radius
            total = points_near_segment(meta, start, ax, ay, az, bx, by, bz, margin, cand)
            best, best_s, bcx, bcy, bcz = np.inf, 0.0, 0.0, 0.0, 0.0
            for q in range(min(total, n_cloud)):
                idx = cand[q]
                dc, s, cx, cy, cz = point_core(
                    ax, ay, az, bx, by, bz, cloud[idx, 0], cloud[idx, 1], cloud[idx, 2], False
                )
                d = dc - cloud_radius - link_radii[li]
                if d < best:
                    best, best_s, bcx, bcy, bcz = d, s, cx, cy, cz
                if d < d2:
                    stats[STAT_WITHIN_D2] += 1
                    if has_rows:
                        _keep(topd, topi, cnt, li, d, n_listed + idx, d1, stats)
            distance[rec], s_param[rec], smooth[rec] = best, best_s, smooth_factor(best, d1, d2)
            critical[rec, 0], critical[rec, 1], critical[rec, 2] = bcx, bcy, bcz
            active_of[rec] = 1 if best < d2 else 0
            first_row[rec] = 0
            n_rows_of[rec] = 0
    if not has_rows:
        for p in range(n_listed):
            was_active[p] = active_of[p]
        return 0
    for li in range(nl):
        for j in range(cnt[li]):
            if topi[li, j] < n_listed:
                kept[topi[li, j]] = 1
    row = 0
    for m in range(n_obst):
        for li in range(nl):
            p = m * nl + li
            first_row[p] = row
            if kept[p] == 0:
                was_active[p] = 0
                continue
            link = links[li]
            dc, s, cx, cy, cz, ox, oy, oz = link_obstacle_core(
                pts, link - 1, kinds[m], pos, extra, m, extended, br
            )
            diff[0], diff[1], diff[2] = cx - ox, cy - oy, cz - oz
            nrows = _emit(
                code, jac, pts, link, s, diff, distance[p], smooth[p], prm, vel, m, use_vel,
                ref, latched, was_active[p] == 0, latched_rates, p, jc, rates, neg_vel, term,
                G, h, row,
            )  # fmt: skip
            if recording:
                _record_pair(
                    pair_rec, n_rec, 0, m, li, distance[p], smooth[p], diff, cx, cy, cz,
                    ox, oy, oz, s, vel, m, use_vel, row,
                )  # fmt: skip
                n_rec += 1
            n_rows_of[p] = nrows
            was_active[p] = 1
            row += nrows
    if n_cloud > 0:
        for li in range(nl):
            rec = n_listed + li
            first_row[rec] = row
            link = links[li]
            ax, ay, az = pts[link - 1, 0], pts[link - 1, 1], pts[link - 1, 2]
            bx, by, bz = pts[link, 0], pts[link, 1], pts[link, 2]
            for j in range(cnt[li]):
                ident = topi[li, j]
                if ident < n_listed:
                    continue
                q = ident - n_listed
                ox, oy, oz = cloud[q, 0], cloud[q, 1], cloud[q, 2]
                dc, s, cx, cy, cz = point_core(ax, ay, az, bx, by, bz, ox, oy, oz, False)
                diff[0], diff[1], diff[2] = cx - ox, cy - oy, cz - oz
                d = topd[li, j]
                S = smooth_factor(d, d1, d2)
                nrows = _emit(
                    code, jac, pts, link, s, diff, d, S, prm, vel, 0,
                    False, ref, False, False, latched_rates, 0, jc, rates, neg_vel, term,
                    G, h, row,
                )  # fmt: skip
                if recording:
                    _record_pair(
                        pair_rec, n_rec, 1, q, li, d, S, diff, cx, cy, cz, ox, oy, oz, s,
                        vel, 0, False, row,
                    )  # fmt: skip
                    n_rec += 1
                n_rows_of[rec] += nrows
                row += nrows
    return row
