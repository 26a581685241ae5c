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

Relative pairs (docs/design.md, section 5.1). A body attached to the platform (``frame:
platform``) is measured in the platform frame (a box stays axis-aligned there) and its point
``O`` moves with the base rates, which are decision variables: its rows use
``J_c - J_o`` in place of ``J_c`` (``J_o``: the platform point's Jacobian, base columns only).
A link-link pair (self-collision) has critical points ``C`` on link i and ``O`` on link j
from the exact segment-segment distance, and its rows use ``J_c(i) - J_c(j)``. These pairs
are recorded after the obstacle pairs, are not subject to the per-link cap, and their rows
come last. ``PAIR_JC`` records the Jacobian each kept pair's rows were made from (the
relative one where the pair is relative).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.kernel import view1, view2, view3
from voabench.kernel.tick import PairRec, Param, TickF, TickI
from voabench.obstacles.distance import (
    link_obstacle_core,
    point_core,
    segment_pair_core,
    shape_core,
)
from voabench.obstacles.grid import points_near_segment
from voabench.obstacles.shapes import PLATFORM, POINT, SPHERE
from voabench.schemes import record
from voabench.schemes.base import MIN_DIRECTION_NORM, smooth_factor
from voabench.schemes.registry import scheme_rhs, scheme_rows

#: ``TickF.STATS`` entries: pairs with d < d2, pairs dropped by the per-link cap, of them
#: inside d1
STAT_WITHIN_D2, STAT_PRUNED, STAT_PRUNED_INSIDE_D1 = 0, 1, 2

#: how a pair's rows relate the critical point's motion: to a world point (``J_c``), to a
#: point fixed on the platform (``J_c - J_o``), to a point of another link (``J_c(i) - J_c(j)``)
REL_NONE, REL_PLATFORM, REL_LINK = 0, 1, 2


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
    rel: int,
    geo: tuple[float, float, float, float, float],
    link2: int,
    pair_jc: np.ndarray,
) -> int:
    """Rows of one kept pair, at parameter ``s`` of the link, with ``diff = C - O`` set.

    ``rel`` (:data:`REL_NONE` ...) says what ``O`` is; ``geo = (rx, ry, ch, sh, t)``: for a
    platform point its horizontal offset ``rx, ry`` from P_o and the heading's cosine and
    sine, for a point of link ``link2`` its parameter ``t`` there. ``p >= 0``: the pair record
    whose ``PAIR_JC`` receives the Jacobian the rows use. (At most 30 arguments: CPython
    passes more as one tuple, which numba cannot inline.)
    """
    rx, ry, ch, sh, t = geo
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
    if rel == REL_PLATFORM:
        # O is fixed on the platform: it moves with the base rates (section 3's columns of a
        # point at offset r from P_o); the arm's rates do not move it
        na = pts.shape[0] - 1
        nb = n - na
        if nb == 2:
            k = prm[Param.WHEEL_RADIUS] / (2.0 * prm[Param.HALF_TRACK])
            half = 0.5 * prm[Param.WHEEL_RADIUS]
            vx, vy = ch * half, sh * half
            jc[0, na] -= vx + k * ry
            jc[1, na] -= vy - k * rx
            jc[0, na + 1] -= vx - k * ry
            jc[1, na + 1] -= vy + k * rx
        elif nb == 3:
            jc[0, na] -= ch
            jc[1, na] -= sh
            jc[0, na + 1] += sh
            jc[1, na + 1] -= ch
            jc[0, na + 2] += ry
            jc[1, na + 2] -= rx
    elif rel == REL_LINK:
        for r in range(3):
            for j in range(n):
                jc[r, j] -= (1.0 - t) * jac[link2 - 1, r, j] + t * jac[link2, r, j]
    if p >= 0:
        for r in range(3):
            for j in range(n):
                pair_jc[p, r, j] = jc[r, j]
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

    Reads the frame origins and Jacobians, the obstacles, the cloud and its grid, the
    link-link pairs, the reference rate and the avoidance parameters of the tick state;
    writes ``G``, ``H``, the pair records (listed pair ``p = obstacle * n_links + link
    index``, then with a cloud record ``n_listed + link index``, its link's nearest cloud
    point, whose rows are all that link's cloud rows, then one record per link-link pair) and
    ``STATS``, and updates ``WAS_ACTIVE`` (listed and link-link pairs) for latching.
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
    other = view2(fbuf, flay, TickF.OTHER_POINT)
    pair_jc = view3(fbuf, flay, TickF.PAIR_JC)
    latched_rates = view2(fbuf, flay, TickF.LATCHED)
    self_radii = view1(fbuf, flay, TickF.SELF_RADII)
    links = view1(ibuf, ilay, TickI.LINKS)
    kinds = view1(ibuf, ilay, TickI.KINDS)
    frames = view1(ibuf, ilay, TickI.FRAMES)
    self_pairs = view2(ibuf, ilay, TickI.SELF_PAIRS)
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
    attached = prm[Param.ATTACHED] != 0.0
    has_rows = rates.shape[0] > 0
    nl = links.shape[0]
    n_obst = kinds.shape[0]
    n_listed = n_obst * nl
    n_cloud = cloud.shape[0]
    n_self = self_pairs.shape[0]
    self_base = n_listed + (nl if n_cloud > 0 else 0)
    # the platform frame: where P_o stands and which way it faces (attached bodies only)
    x_o, y_o, ch, sh = 0.0, 0.0, 1.0, 0.0
    if attached:
        pose = view1(fbuf, flay, TickF.POSE)
        x_o, y_o, ch, sh = pose[0], pose[1], np.cos(pose[2]), np.sin(pose[2])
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
        # the link in the platform frame, where attached bodies are given
        pax, pay, pbx, pby = 0.0, 0.0, 0.0, 0.0
        if attached:
            pax = ch * (ax - x_o) + sh * (ay - y_o)
            pay = -sh * (ax - x_o) + ch * (ay - y_o)
            pbx = ch * (bx - x_o) + sh * (by - y_o)
            pby = -sh * (bx - x_o) + ch * (by - y_o)
        for m in range(n_obst):
            p = m * nl + li
            kind = kinds[m]
            if attached and frames[m] == PLATFORM:
                dc, s, _, _, _, qx, qy, oz = shape_core(
                    pax, pay, az, pbx, pby, bz, kind, pos, extra, m, extended, br
                )
                cx, cy, cz = ax + s * (bx - ax), ay + s * (by - ay), az + s * (bz - az)
                ox, oy = x_o + ch * qx - sh * qy, y_o + sh * qx + ch * qy
            elif kind == POINT or kind == SPHERE:
                dc, s, cx, cy, cz = point_core(
                    ax, ay, az, bx, by, bz, pos[m, 0], pos[m, 1], pos[m, 2], extended
                )
                ox, oy, oz = pos[m, 0], pos[m, 1], pos[m, 2]
            else:
                dc, s, cx, cy, cz, ox, oy, oz = link_obstacle_core(
                    pts, link - 1, kind, pos, extra, m, extended, br
                )
            d = dc - radii[m] - r_link
            distance[p], s_param[p] = d, s
            critical[p, 0], critical[p, 1], critical[p, 2] = cx, cy, cz
            other[p, 0], other[p, 1], other[p, 2] = ox, oy, oz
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
            box, boy, boz = 0.0, 0.0, 0.0
            for q in range(min(total, n_cloud)):
                idx = cand[q]
                dc, s, cx, cy, cz = point_core(
                    ax, ay, az, bx, by, bz, cloud[idx, 0], cloud[idx, 1], cloud[idx, 2], False
                )
                d = dc - cloud_radius - link_radii[li]
                if d < best:
                    best, best_s, bcx, bcy, bcz = d, s, cx, cy, cz
                    box, boy, boz = cloud[idx, 0], cloud[idx, 1], cloud[idx, 2]
                if d < d2:
                    stats[STAT_WITHIN_D2] += 1
                    if has_rows:
                        _keep(topd, topi, cnt, li, d, n_listed + idx, d1, stats)
            distance[rec], s_param[rec], smooth[rec] = best, best_s, smooth_factor(best, d1, d2)
            critical[rec, 0], critical[rec, 1], critical[rec, 2] = bcx, bcy, bcz
            other[rec, 0], other[rec, 1], other[rec, 2] = box, boy, boz
            active_of[rec] = 1 if best < d2 else 0
            first_row[rec] = 0
            n_rows_of[rec] = 0
    for q in range(n_self):
        rec = self_base + q
        i, j = self_pairs[q, 0], self_pairs[q, 1]
        dc, s, _, cx, cy, cz, ox, oy, oz = segment_pair_core(
            pts[i - 1, 0], pts[i - 1, 1], pts[i - 1, 2], pts[i, 0], pts[i, 1], pts[i, 2],
            pts[j - 1, 0], pts[j - 1, 1], pts[j - 1, 2], pts[j, 0], pts[j, 1], pts[j, 2],
        )  # fmt: skip
        d = dc - self_radii[q]
        distance[rec], s_param[rec] = d, s
        critical[rec, 0], critical[rec, 1], critical[rec, 2] = cx, cy, cz
        other[rec, 0], other[rec, 1], other[rec, 2] = ox, oy, oz
        first_row[rec] = 0
        n_rows_of[rec] = 0
        if d < d2:
            smooth[rec] = smooth_factor(d, d1, d2)
            active_of[rec] = 1
            stats[STAT_WITHIN_D2] += 1
        else:
            smooth[rec] = 1.0
            active_of[rec] = 0
    if not has_rows:
        for p in range(n_listed):
            was_active[p] = active_of[p]
        for q in range(n_self):
            was_active[self_base + q] = active_of[self_base + q]
        return 0
    for li in range(nl):
        for j in range(cnt[li]):
            if topi[li, j] < n_listed:
                kept[topi[li, j]] = 1
    row = 0
    for m in range(n_obst):
        on_platform = attached and frames[m] == PLATFORM
        rel = REL_PLATFORM if on_platform else REL_NONE
        # an attached body has no motion of its own: its point's velocity is in J_o
        vel_m = use_vel and not on_platform
        for li in range(nl):
            p = m * nl + li
            first_row[p] = row
            if kept[p] == 0:
                was_active[p] = 0
                continue
            link = links[li]
            ox, oy = other[p, 0], other[p, 1]
            diff[0] = critical[p, 0] - ox
            diff[1] = critical[p, 1] - oy
            diff[2] = critical[p, 2] - other[p, 2]
            nrows = _emit(
                code, jac, pts, link, s_param[p], diff, distance[p], smooth[p], prm, vel, m,
                vel_m, ref, latched, was_active[p] == 0, latched_rates,
                p, jc, rates, neg_vel, term, G, h, row, rel, (ox - x_o, oy - y_o, ch, sh, 0.0), 0,
                pair_jc,
            )  # fmt: skip
            if recording:
                _record_pair(
                    pair_rec, n_rec, 0, m, li, distance[p], smooth[p], diff,
                    critical[p, 0], critical[p, 1], critical[p, 2], ox, oy, other[p, 2],
                    s_param[p], vel, m, vel_m, row,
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
                    False, ref, False, False, latched_rates, -1, jc, rates, neg_vel, term,
                    G, h, row, REL_NONE, (0.0, 0.0, ch, sh, 0.0), 0, pair_jc,
                )  # fmt: skip
                if recording:
                    _record_pair(
                        pair_rec, n_rec, 1, q, li, d, S, diff, cx, cy, cz, ox, oy, oz, s,
                        vel, 0, False, row,
                    )  # fmt: skip
                    n_rec += 1
                n_rows_of[rec] += nrows
                row += nrows
    for q in range(n_self):
        rec = self_base + q
        first_row[rec] = row
        if active_of[rec] == 0:
            was_active[rec] = 0
            continue
        i, j = self_pairs[q, 0], self_pairs[q, 1]
        _, s, t, cx, cy, cz, ox, oy, oz = segment_pair_core(
            pts[i - 1, 0], pts[i - 1, 1], pts[i - 1, 2], pts[i, 0], pts[i, 1], pts[i, 2],
            pts[j - 1, 0], pts[j - 1, 1], pts[j - 1, 2], pts[j, 0], pts[j, 1], pts[j, 2],
        )  # fmt: skip
        diff[0], diff[1], diff[2] = cx - ox, cy - oy, cz - oz
        nrows = _emit(
            code, jac, pts, i, s, diff, distance[rec], smooth[rec], prm, vel, 0, False, ref,
            latched, was_active[rec] == 0, latched_rates, rec, jc, rates, neg_vel, term, G, h,
            row, REL_LINK, (0.0, 0.0, ch, sh, t), j, pair_jc,
        )  # fmt: skip
        if recording:
            # a link-link pair: source 2, the other link's segment number as its index, and
            # this link's segment number (not an index into TickI.LINKS) as its link
            _record_pair(
                pair_rec, n_rec, 2, j, i, distance[rec], smooth[rec], diff, cx, cy, cz,
                ox, oy, oz, s, vel, 0, False, row,
            )  # fmt: skip
            n_rec += 1
        n_rows_of[rec] = nrows
        was_active[rec] = 1
        row += nrows
    return row
