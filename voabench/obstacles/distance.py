"""Exact distances between a link axis (a segment) and an obstacle's core, compiled.

Every shape here is a *core* swept by a radius: a link is a capsule (its segment plus the link
radius), an obstacle is a point, a sphere (point plus radius), a capsule (segment plus radius) or
an axis-aligned box (radius 0). The surface-to-surface distance is the core-to-core distance
minus both radii, and the critical point ``C`` is the point of the link's segment nearest the
obstacle's core; ``O`` is the obstacle's core point nearest ``C``. For a rigid link, the point
of the capsule's surface nearest the obstacle, ``C - r u``, moves along ``u = (C - O)/|C - O|``
exactly as fast as ``C`` (``u . (omega x u) = 0``), so the avoidance rows may use ``J_c`` of the
axis point, as for bare segments.

The compiled ``*_core`` functions take and return scalars (no array views, no allocation: in
a numba loop each view costs reference counting); the Python-level functions of the same
names write ``out = [s, Cx, Cy, Cz, Ox, Oy, Oz]`` (``C = a0 + s (a1 - a0)``) and return the
core distance.

- :func:`point_core` / :func:`segment_point`: the paper's critical point (Fig. 4), optionally
  on the extended line; the very arithmetic the point-obstacle rows have always used.
- :func:`segment_core` / :func:`segment_segment`: Ericson, *Real-Time Collision Detection*,
  §5.1.9 (clamped closest points of two segments; degenerate segments handled);
  :func:`segment_pair_core` also gives the second segment's parameter (a link-link pair's
  second critical point).
- :func:`box_core` / :func:`segment_box`: the squared distance from ``a0 + s e`` to a box is a
  convex, piecewise quadratic function of ``s`` whose pieces end where a coordinate crosses a
  face plane; each
  piece's quadratic is minimised in closed form, so the result is exact, not iterated.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.obstacles.shapes import BOX, CAPSULE, POINT, SPHERE

__all__ = [
    "BOX",
    "CAPSULE",
    "POINT",
    "SPHERE",
    "box_core",
    "link_obstacle",
    "link_obstacle_core",
    "point_core",
    "segment_box",
    "segment_core",
    "segment_pair_core",
    "segment_point",
    "segment_segment",
    "shape_core",
]

#: Segments shorter than this are treated as points (their direction is undefined).
MIN_SEGMENT_LENGTH_SQ = 1e-24


@njit(cache=True)
def point_core(
    ax: float,
    ay: float,
    az: float,
    bx: float,
    by: float,
    bz: float,
    ox: float,
    oy: float,
    oz: float,
    extended: bool,
) -> tuple[float, float, float, float, float]:
    """``(dist, s, Cx, Cy, Cz)`` from point ``o`` to segment ``a -> b`` (scalars in, out)."""
    sx, sy, sz = bx - ax, by - ay, bz - az
    ll = sx * sx + sy * sy + sz * sz
    if ll < MIN_SEGMENT_LENGTH_SQ:
        s = 0.0
    else:
        s = ((ox - ax) * sx + (oy - ay) * sy + (oz - az) * sz) / ll
        if not extended:
            s = min(1.0, max(0.0, s))
    cx, cy, cz = ax + s * sx, ay + s * sy, az + s * sz
    dx, dy, dz = cx - ox, cy - oy, cz - oz
    return np.sqrt(dx**2 + dy**2 + dz**2), s, cx, cy, cz


@njit(cache=True, inline="always")
def segment_pair_core(
    ax: float,
    ay: float,
    az: float,
    bx: float,
    by: float,
    bz: float,
    px: float,
    py: float,
    pz: float,
    qx: float,
    qy: float,
    qz: float,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """``(dist, s, t, Cx, Cy, Cz, Ox, Oy, Oz)`` between segments ``a -> b`` and ``p -> q``:
    ``C = a + s (b - a)``, ``O = p + t (q - p)``, the closest pair."""
    d1x, d1y, d1z = bx - ax, by - ay, bz - az
    d2x, d2y, d2z = qx - px, qy - py, qz - pz
    rx, ry, rz = ax - px, ay - py, az - pz
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a < MIN_SEGMENT_LENGTH_SQ and e < MIN_SEGMENT_LENGTH_SQ:
        s, t = 0.0, 0.0
    elif a < MIN_SEGMENT_LENGTH_SQ:
        s = 0.0
        t = min(1.0, max(0.0, f / e))
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e < MIN_SEGMENT_LENGTH_SQ:
            t = 0.0
            s = min(1.0, max(0.0, -c / a))
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            # parallel segments (denom 0): any s gives a closest pair; take s = 0
            s = min(1.0, max(0.0, (b * f - c * e) / denom)) if denom > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(1.0, max(0.0, -c / a))
            elif t > 1.0:
                t = 1.0
                s = min(1.0, max(0.0, (b - c) / a))
    cx, cy, cz = ax + s * d1x, ay + s * d1y, az + s * d1z
    ox, oy, oz = px + t * d2x, py + t * d2y, pz + t * d2z
    dx, dy, dz = cx - ox, cy - oy, cz - oz
    return np.sqrt(dx * dx + dy * dy + dz * dz), s, t, cx, cy, cz, ox, oy, oz


@njit(cache=True)
def segment_core(
    ax: float,
    ay: float,
    az: float,
    bx: float,
    by: float,
    bz: float,
    px: float,
    py: float,
    pz: float,
    qx: float,
    qy: float,
    qz: float,
) -> tuple[float, float, float, float, float, float, float, float]:
    """``(dist, s, Cx, Cy, Cz, Ox, Oy, Oz)`` between segments ``a -> b`` and ``p -> q``."""
    d, s, _, cx, cy, cz, ox, oy, oz = segment_pair_core(
        ax, ay, az, bx, by, bz, px, py, pz, qx, qy, qz
    )
    return d, s, cx, cy, cz, ox, oy, oz


@njit(cache=True)
def _gap(p: float, lo: float, hi: float) -> float:
    if p < lo:
        return lo - p
    if p > hi:
        return p - hi
    return 0.0


@njit(cache=True)
def _bound(p: float, lo: float, hi: float) -> float:
    """The face plane a coordinate outside ``[lo, hi]`` is nearest to (NaN: inside)."""
    if p < lo:
        return lo
    if p > hi:
        return hi
    return np.nan


@njit(cache=True)
def box_core(
    ax: float,
    ay: float,
    az: float,
    bx: float,
    by: float,
    bz: float,
    cx: float,
    cy: float,
    cz: float,
    hx: float,
    hy: float,
    hz: float,
    br: np.ndarray,
) -> tuple[float, float, float, float, float, float, float, float]:
    """``(dist, s, Cx, Cy, Cz, Ox, Oy, Oz)`` from segment ``a -> b`` to the box ``c +- h``.

    ``br`` is scratch for the (at most 8) breakpoints. 0 when the segment meets the box.
    """
    ex, ey, ez = bx - ax, by - ay, bz - az
    lox, loy, loz, hix, hiy, hiz = cx - hx, cy - hy, cz - hz, cx + hx, cy + hy, cz + hz
    nb = 0
    br[nb] = 0.0
    nb += 1
    for a0, e, lo, hi in ((ax, ex, lox, hix), (ay, ey, loy, hiy), (az, ez, loz, hiz)):
        if e != 0.0:
            for t in ((lo - a0) / e, (hi - a0) / e):
                if 0.0 < t < 1.0:
                    br[nb] = t
                    nb += 1
    br[nb] = 1.0
    nb += 1
    for i in range(1, nb):  # insertion sort of at most 8 values
        v = br[i]
        j = i - 1
        while j >= 0 and br[j] > v:
            br[j + 1] = br[j]
            j -= 1
        br[j + 1] = v
    best_s = 0.0
    best = _gap(ax, lox, hix) ** 2 + _gap(ay, loy, hiy) ** 2 + _gap(az, loz, hiz) ** 2
    for k in range(nb - 1):
        lo_s, hi_s = br[k], br[k + 1]
        if hi_s <= lo_s:
            continue
        mid = 0.5 * (lo_s + hi_s)
        # on this piece each coordinate stays below, inside or above the box:
        # gap^2(s) = sum over the outside coordinates of (a_i + s e_i - bound_i)^2
        qa, qb = 0.0, 0.0
        for a0, e, lo, hi in ((ax, ex, lox, hix), (ay, ey, loy, hiy), (az, ez, loz, hiz)):
            bound = _bound(a0 + mid * e, lo, hi)
            if not np.isnan(bound):
                qa += e * e
                qb += e * (a0 - bound)
        s = lo_s if qa <= 0.0 else min(hi_s, max(lo_s, -qb / qa))
        for cand in (s, hi_s):
            g = (
                _gap(ax + cand * ex, lox, hix) ** 2
                + _gap(ay + cand * ey, loy, hiy) ** 2
                + _gap(az + cand * ez, loz, hiz) ** 2
            )
            if g < best:
                best, best_s = g, cand
    s = best_s
    px, py, pz = ax + s * ex, ay + s * ey, az + s * ez
    ox, oy, oz = min(hix, max(lox, px)), min(hiy, max(loy, py)), min(hiz, max(loz, pz))
    return np.sqrt(best), s, px, py, pz, ox, oy, oz


@njit(cache=True, inline="always")
def shape_core(
    ax: float,
    ay: float,
    az: float,
    bx: float,
    by: float,
    bz: float,
    kind: int,
    pos: np.ndarray,
    extra: np.ndarray,
    m: int,
    extended: bool,
    br: np.ndarray,
) -> tuple[float, float, float, float, float, float, float, float]:
    """``(dist, s, C, O)`` from the segment ``a -> b`` to obstacle ``m`` (scalars in).

    ``pos[m]`` is the obstacle's reference point, ``extra[m]`` a capsule's second end or a
    box's half extents. ``extended`` (the critical point on the link's whole line) applies to
    point and sphere obstacles only.
    """
    gx, gy, gz = pos[m, 0], pos[m, 1], pos[m, 2]
    if kind == CAPSULE:
        return segment_core(
            ax, ay, az, bx, by, bz, gx, gy, gz, extra[m, 0], extra[m, 1], extra[m, 2]
        )
    if kind == BOX:
        return box_core(
            ax, ay, az, bx, by, bz, gx, gy, gz, extra[m, 0], extra[m, 1], extra[m, 2], br
        )
    d, s, cx, cy, cz = point_core(ax, ay, az, bx, by, bz, gx, gy, gz, extended)
    return d, s, cx, cy, cz, gx, gy, gz


@njit(cache=True, inline="always")
def link_obstacle_core(
    pts: np.ndarray,
    i0: int,
    kind: int,
    pos: np.ndarray,
    extra: np.ndarray,
    m: int,
    extended: bool,
    br: np.ndarray,
) -> tuple[float, float, float, float, float, float, float, float]:
    """``(dist, s, C, O)`` from link segment ``pts[i0] -> pts[i0 + 1]`` to obstacle ``m``
    (:func:`shape_core`). Reads scalars only: no array views in the pair loop."""
    return shape_core(
        pts[i0, 0],
        pts[i0, 1],
        pts[i0, 2],
        pts[i0 + 1, 0],
        pts[i0 + 1, 1],
        pts[i0 + 1, 2],
        kind,
        pos,
        extra,
        m,
        extended,
        br,
    )


def _store(out: np.ndarray, r: tuple) -> float:
    out[:7] = r[1:8]
    return float(r[0])


def segment_point(
    a0: np.ndarray, a1: np.ndarray, o: np.ndarray, extended: bool, out: np.ndarray
) -> float:
    """Distance from point ``o`` to the segment ``a0 -> a1`` (or its line if ``extended``)."""
    d, s, cx, cy, cz = point_core(*a0, *a1, *o, extended)
    return _store(out, (d, s, cx, cy, cz, *o))


def segment_segment(
    a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray, out: np.ndarray
) -> float:
    """Distance between segments ``a0 -> a1`` and ``b0 -> b1``; ``O`` lies on the second."""
    return _store(out, segment_core(*a0, *a1, *b0, *b1))


def segment_box(
    a0: np.ndarray, a1: np.ndarray, center: np.ndarray, half: np.ndarray, out: np.ndarray
) -> float:
    """Distance from segment ``a0 -> a1`` to the axis-aligned box ``center +- half``."""
    return _store(out, box_core(*a0, *a1, *center, *half, np.empty(8)))


def link_obstacle(
    a0: np.ndarray, a1: np.ndarray, kind: int, geom: np.ndarray, extended: bool, out: np.ndarray
) -> float:
    """Core distance from link segment ``a0 -> a1`` to one packed obstacle ``geom`` (7,)."""
    pts = np.ascontiguousarray(np.stack([a0, a1]), dtype=float)
    g = np.asarray(geom, dtype=float)
    pos, extra = g[None, 0:3].copy(), g[None, 4:7].copy()
    return _store(out, link_obstacle_core(pts, 0, kind, pos, extra, 0, extended, np.empty(8)))
