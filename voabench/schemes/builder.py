"""The problem builder: robot state + task + obstacles -> one QP per tick (docs/design.md).

Every scheme's QP is

    minimize ½ theta_dot^T theta_dot
    subject to J_W theta_dot = Rdot_W,   G theta_dot <= h,   eta- <= theta_dot <= eta+

with ``Rdot_W = rdot_d + k_p (r_d - r)`` (eq. 1 with position feedback), ``G, h`` the stacked
rows of every (obstacle, link) pair with ``d < d2`` (eqs. 7-9) and ``eta`` the physical-limit
bounds of eq. 11. One compiled call per tick computes the kinematics, every pair's critical
point, the rows, the equality and the bounds into preallocated arrays;
:meth:`ProblemBuilder.problem` wraps them, without copying, in a ``qpsolvers.Problem``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from qpsolvers import Problem

from voabench._validate import finite_vector, positive
from voabench.constants import RELAX_WEIGHT
from voabench.robot.kernels import whole_body_kinematics
from voabench.robot.model import WMRRM
from voabench.schemes import damper, toa, toa1, voa, woa
from voabench.schemes.base import AvoidanceSettings, Scheme, smooth_factor

SCHEMES: dict[str, type[Scheme]] = {
    cls.name: cls for cls in (woa.WOA, toa1.TOA1, toa.TOA, voa.VOA, damper.Damper)
}

def get_scheme(name: str) -> type[Scheme]:
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown scheme {name!r}; known: {sorted(SCHEMES)}") from None


@dataclass(frozen=True)
class Obstacles:
    """Obstacle points ``(k, 3)`` [m] with optional sphere radii ``(k,)`` subtracted from d."""

    positions: NDArray[np.float64]
    radii: NDArray[np.float64]

    @classmethod
    def from_points(cls, points: ArrayLike, radii: ArrayLike | None = None) -> Obstacles:
        pos = (
            np.asarray(points, dtype=float).reshape(-1, 3) if np.size(points) else np.zeros((0, 3))
        )
        if not np.all(np.isfinite(pos)):
            raise ValueError(f"obstacles must be finite, got {pos.tolist()}")
        rad = (
            np.zeros(pos.shape[0]) if radii is None else np.asarray(radii, dtype=float).reshape(-1)
        )
        if rad.shape != (pos.shape[0],) or np.any(~np.isfinite(rad)) or np.any(rad < 0):
            raise ValueError(
                f"obstacle radii must be {pos.shape[0]} numbers >= 0, got {rad.tolist()}"
            )
        return cls(np.ascontiguousarray(pos), np.ascontiguousarray(rad))

    def __len__(self) -> int:
        return int(self.positions.shape[0])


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
def build_pairs_and_rows(
    code: int,
    pts: np.ndarray,
    jac: np.ndarray,
    links: np.ndarray,
    obstacles: np.ndarray,
    radii: np.ndarray,
    settings: np.ndarray,
    theta_dot_ref: np.ndarray,
    was_active: np.ndarray,
    latched_rates: np.ndarray,
    work: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    pair_f: np.ndarray,
    pair_i: np.ndarray,
) -> int:
    """Loop over (obstacle, link) pairs; write rows of active pairs; return the row count.

    ``settings = [d1, d2, xi, extended_line, latched]``. Per pair ``p = obstacle * L + link``:
    ``pair_f[p] = [d, s, S, Cx, Cy, Cz]`` and ``pair_i[p] = [active, first row, row count]``.
    ``was_active`` is updated to this tick's activity. ``work`` is (5, n) scratch: rows 0-2
    receive a pair's J_c, row 3 holds ``C - O`` and row 4 the pair's rates.
    """
    jc = work[:3]
    diff = work[3, :3]
    rates = work[4, :3]
    d1, d2, xi = settings[0], settings[1], settings[2]
    extended = settings[3] != 0.0
    latched = settings[4] != 0.0
    n = jac.shape[2]
    n_links = links.shape[0]
    row = 0
    for k in range(obstacles.shape[0]):
        ox, oy, oz = obstacles[k, 0], obstacles[k, 1], obstacles[k, 2]
        for li in range(n_links):
            p = k * n_links + li
            link = links[li]
            a0, a1 = pts[link - 1], pts[link]
            sx, sy, sz = a1[0] - a0[0], a1[1] - a0[1], a1[2] - a0[2]
            ll = sx * sx + sy * sy + sz * sz
            if ll < 1e-24:
                s = 0.0
            else:
                s = ((ox - a0[0]) * sx + (oy - a0[1]) * sy + (oz - a0[2]) * sz) / ll
                if not extended:
                    s = min(1.0, max(0.0, s))
            cx, cy, cz = a0[0] + s * sx, a0[1] + s * sy, a0[2] + s * sz
            diff[0], diff[1], diff[2] = cx - ox, cy - oy, cz - oz
            dc = np.sqrt(diff[0] ** 2 + diff[1] ** 2 + diff[2] ** 2)
            d = dc - radii[k]
            S = smooth_factor(d, d1, d2)
            pair_f[p, 0], pair_f[p, 1], pair_f[p, 2] = d, s, S
            pair_f[p, 3], pair_f[p, 4], pair_f[p, 5] = cx, cy, cz
            active = d < d2
            pair_i[p, 0] = 1 if active else 0
            pair_i[p, 1] = row
            pair_i[p, 2] = 0
            if not active or code == 0:
                was_active[p] = active
                continue
            if dc < 1e-12:
                # obstacle on the link: no direction from C to O; use a fixed normal of the
                # link (link x z, or link x x when the link is vertical) so rows stay finite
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
            if code == 1:
                nrows = toa1.pair_rows(jc, diff, dc, G, row)
            elif code == 2:
                nrows = toa.pair_rows(jc, diff, dc, G, row)
            elif code == 3:
                nrows = voa.pair_rows(jc, diff, dc, G, row)
            else:
                nrows = damper.pair_rows(jc, diff, dc, G, row)
            for r in range(nrows):
                acc = 0.0
                for j in range(n):
                    acc += G[row + r, j] * theta_dot_ref[j]
                if latched:
                    if not was_active[p]:
                        latched_rates[p, r] = acc
                    acc = latched_rates[p, r]
                rates[r] = acc
            if code == 1:
                toa1.pair_rhs(rates, S, d, d1, d2, xi, h, row, nrows)
            elif code == 2:
                toa.pair_rhs(rates, S, d, d1, d2, xi, h, row, nrows)
            elif code == 3:
                voa.pair_rhs(rates, S, d, d1, d2, xi, h, row, nrows)
            else:
                damper.pair_rhs(rates, S, d, d1, d2, xi, h, row, nrows)
            pair_i[p, 2] = nrows
            was_active[p] = True
            row += nrows
    return row


# Fields of the builder's one float buffer, in layout order, with their number of dimensions.
# Packing every array into one buffer keeps a tick to a single compiled call with four
# arguments (unboxing each array argument costs about 75 ns).
F_FIELDS = (
    ("dh", 2),
    ("geom", 1),
    ("limits", 2),
    ("theta", 1),
    ("pose", 1),
    ("wheels", 1),
    ("task", 1),
    ("ref", 1),
    ("obstacles", 2),
    ("radii", 1),
    ("settings", 1),
    ("scratch", 2),
    ("points", 2),
    ("jacobians", 3),
    ("eq", 2),
    ("G", 2),
    ("bounds", 2),
    ("pair_f", 2),
    ("latched", 2),
)
I_FIELDS = (("links", 1), ("pair_i", 2), ("was_active", 1))
F_DH, F_GEOM, F_LIMITS, F_THETA, F_POSE, F_WHEELS, F_TASK, F_REF = range(8)
F_OBST, F_RADII, F_SETTINGS, F_SCRATCH, F_PTS, F_JAC, F_EQ, F_G = range(8, 16)
F_BOUNDS, F_PAIR_F, F_LATCHED = range(16, 19)
I_LINKS, I_PAIR_I, I_WAS_ACTIVE = range(3)


@njit(cache=True)
def view1(buf: np.ndarray, lay: np.ndarray, i: int) -> np.ndarray:
    o = lay[i, 0]
    return buf[o : o + lay[i, 1]]


@njit(cache=True)
def view2(buf: np.ndarray, lay: np.ndarray, i: int) -> np.ndarray:
    o = lay[i, 0]
    return buf[o : o + lay[i, 1] * lay[i, 2]].reshape((lay[i, 1], lay[i, 2]))


@njit(cache=True)
def view3(buf: np.ndarray, lay: np.ndarray, i: int) -> np.ndarray:
    o = lay[i, 0]
    n0, n1, n2 = lay[i, 1], lay[i, 2], lay[i, 3]
    return buf[o : o + n0 * n1 * n2].reshape((n0, n1, n2))


@njit(cache=True)
def build_tick(
    code: int, fbuf: np.ndarray, flay: np.ndarray, ibuf: np.ndarray, ilay: np.ndarray
) -> int:
    """Kinematics, pair rows, equality and bounds for one tick; returns the inequality rows.

    Reads ``theta``, ``pose``, ``task = [r_d, rdot_d, k_p]`` and ``ref`` (the reference rate
    for ``nu``) from the buffer; writes ``points``, ``jacobians``, ``eq = [A | b]``,
    ``G = [G | h]`` (max_rows, n + 1), ``bounds = [lb; ub]`` and the pair records.
    """
    dh = view2(fbuf, flay, F_DH)
    geom = view1(fbuf, flay, F_GEOM)
    limits = view2(fbuf, flay, F_LIMITS)
    theta = view1(fbuf, flay, F_THETA)
    pose = view1(fbuf, flay, F_POSE)
    task = view1(fbuf, flay, F_TASK)
    scratch = view2(fbuf, flay, F_SCRATCH)
    pts = view2(fbuf, flay, F_PTS)
    jac = view3(fbuf, flay, F_JAC)
    eq = view2(fbuf, flay, F_EQ)
    G = view2(fbuf, flay, F_G)
    bounds = view2(fbuf, flay, F_BOUNDS)
    n_arm = theta.shape[0]
    n = n_arm + 2
    whole_body_kinematics(
        dh[0],
        dh[1],
        dh[2],
        geom[0:3],
        geom[3:6],
        geom[6],
        geom[7],
        theta,
        pose,
        scratch[0 : n_arm + 1],
        scratch[n_arm + 1 : 2 * n_arm + 2],
        pts,
        jac,
    )
    ee = pts.shape[0] - 1
    kp = task[6]
    for r in range(3):
        for j in range(n):
            eq[r, j] = jac[ee, r, j]
        eq[r, n] = task[3 + r] + kp * (task[r] - pts[ee, r])
    eta_bounds(theta, limits[0], limits[1], limits[2], limits[3, 0], bounds[0], bounds[1])
    return build_pairs_and_rows(
        code,
        pts,
        jac,
        view1(ibuf, ilay, I_LINKS),
        view2(fbuf, flay, F_OBST),
        view1(fbuf, flay, F_RADII),
        view1(fbuf, flay, F_SETTINGS),
        view1(fbuf, flay, F_REF),
        view1(ibuf, ilay, I_WAS_ACTIVE),
        view2(fbuf, flay, F_LATCHED),
        scratch[2 * n_arm + 2 : 2 * n_arm + 7, :n],
        G[:, :n],
        G[:, n],
        view2(fbuf, flay, F_PAIR_F),
        view2(ibuf, ilay, I_PAIR_I),
    )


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
    """:func:`build_tick` with the task point taken from row ``k`` of ``traj`` (T, 6)."""
    task = view1(fbuf, flay, F_TASK)
    for i in range(6):
        task[i] = traj[k, i]
    return build_tick(code, fbuf, flay, ibuf, ilay)


def _pack(fields, shapes: dict[str, tuple[int, ...]], dtype):  # noqa: ANN001, ANN202
    """One buffer holding every field, its layout table and a dict of named views."""
    lay = np.zeros((len(fields), 4), dtype=np.int64)
    off = 0
    for i, (name, ndim) in enumerate(fields):
        shape = shapes[name]
        assert len(shape) == ndim, name
        lay[i, 0] = off
        lay[i, 1 : 1 + ndim] = shape
        off += int(np.prod(shape))
    buf = np.zeros(max(off, 1), dtype=dtype)
    views = {}
    for i, (name, _) in enumerate(fields):
        shape = shapes[name]
        size = int(np.prod(shape))
        views[name] = buf[lay[i, 0] : lay[i, 0] + size].reshape(shape)
    return buf, lay, views


@dataclass(frozen=True)
class PairInfo:
    """Which pair produced which rows, with its geometry (one tick)."""

    obstacle: NDArray[np.int64]
    link: NDArray[np.int64]
    distance: NDArray[np.float64]
    s: NDArray[np.float64]
    smooth: NDArray[np.float64]
    critical_point: NDArray[np.float64]
    active: NDArray[np.bool_]
    first_row: NDArray[np.int64]
    n_rows: NDArray[np.int64]


class ProblemBuilder:
    """Builds one scheme's QP per tick for a robot, a set of obstacles and vulnerable links.

    Args:
        robot: the whole-body model.
        scheme: ``"woa" | "toa1" | "toa" | "voa" | "damper"``.
        obstacles: obstacle points (and radii).
        links: vulnerable links, 1-based segment indices (segment ``link`` joins frame
            origins ``link - 1`` and ``link``); default all.
        avoidance: thresholds and options of the avoidance rows.
        p: the gain of eq. 11 turning angle limits into rate bounds (paper: "a positive number";
            2.0 by default, enough to stop a joint at 1 rad/s within half a radian).
        feedback_gain: k_p in ``Rdot_W = rdot_d + k_p (r_d - r)``.
    """

    def __init__(
        self,
        robot: WMRRM,
        scheme: str,
        obstacles: Obstacles,
        links: ArrayLike | None = None,
        avoidance: AvoidanceSettings | None = None,
        p: float = 2.0,
        feedback_gain: float = 5.0,
    ) -> None:
        self.robot = robot
        self.scheme = get_scheme(scheme)
        self.obstacles = obstacles
        self.avoidance = avoidance or AvoidanceSettings()
        n_arm, n = robot.n_arm, robot.n_joints
        if links is None:
            links = np.arange(1, n_arm + 1)
        self.links = np.ascontiguousarray(np.asarray(links, dtype=np.int64).reshape(-1))
        if self.links.size == 0 or self.links.min() < 1 or self.links.max() > n_arm:
            raise ValueError(
                f"links must be 1-based link indices in 1..{n_arm}, got {self.links.tolist()}"
            )
        if len(set(self.links.tolist())) != self.links.size:
            raise ValueError(f"links must not repeat, got {self.links.tolist()}")
        self.p = positive("p", p)
        if not np.isfinite(feedback_gain) or feedback_gain < 0:
            raise ValueError(f"feedback_gain must be a finite number >= 0, got {feedback_gain!r}")
        self.feedback_gain = float(feedback_gain)
        self.n, self.n_eq = n, 3
        self.n_pairs = len(obstacles) * self.links.size
        self.max_rows = self.n_pairs * self.scheme.rows_per_pair

        n_pts, n_pairs, rows = n_arm + 1, self.n_pairs, max(self.max_rows, 1)
        fshapes = {
            "dh": (3, n_arm),
            "geom": (8,),
            "limits": (4, n),
            "theta": (n_arm,),
            "pose": (3,),
            "wheels": (2,),
            "task": (7,),
            "ref": (n,),
            "obstacles": (len(obstacles), 3),
            "radii": (len(obstacles),),
            "settings": (5,),
            "scratch": (2 * n_arm + 7, max(3, n)),
            "points": (n_pts, 3),
            "jacobians": (n_pts, 3, n),
            "eq": (3, n + 1),
            "G": (rows, n + 1),
            "bounds": (2, n),
            "pair_f": (n_pairs, 6),
            "latched": (n_pairs, 3),
        }
        ishapes = {"links": (self.links.size,), "pair_i": (n_pairs, 3), "was_active": (n_pairs,)}
        self._fbuf, self._flay, f = _pack(F_FIELDS, fshapes, np.float64)
        self._ibuf, self._ilay, i = _pack(I_FIELDS, ishapes, np.int64)
        self.f, self.i = f, i
        f["dh"][:] = np.stack([robot.dh.a, robot.dh.alpha, robot.dh.d])
        f["geom"][:] = np.concatenate(
            [robot.tool, robot.mount, [robot.wheel_radius, robot.half_track]]
        )
        f["limits"][0, :n_arm] = robot.angle_lower
        f["limits"][1, :n_arm] = robot.angle_upper
        f["limits"][2] = robot.rate_limits
        f["limits"][3, 0] = self.p
        av = self.avoidance
        f["settings"][:] = [
            av.d1,
            av.d2,
            av.damper_gain,
            float(av.extended_line),
            float(av.nu_mode == "latched"),
        ]
        f["obstacles"][:] = obstacles.positions
        f["radii"][:] = obstacles.radii
        f["task"][6] = self.feedback_gain
        i["links"][:] = self.links
        #: state the kernel reads: arm angles, platform pose, wheel angles, reference rate
        self.theta, self.pose, self.wheels, self.ref = f["theta"], f["pose"], f["wheels"], f["ref"]
        self.task = f["task"]
        self.points, self.jacobians = f["points"], f["jacobians"]
        self.pair_f, self.pair_i = f["pair_f"], i["pair_i"]
        # views handed to solvers
        self.P = np.eye(n)
        self.q = np.zeros(n)
        self.A = f["eq"][:, :n]
        self.b = f["eq"][:, n]
        self.G_full = f["G"][:, :n]
        self.h_full = f["G"][:, n]
        self.lb = f["bounds"][0]
        self.ub = f["bounds"][1]
        #: ``G`` / ``h`` views per row count (``None`` for no rows), for the problem's fields
        self.G_views = [self.G_full[:k] if k else None for k in range(self.max_rows + 1)]
        self.h_views = [self.h_full[:k] if k else None for k in range(self.max_rows + 1)]
        self._problem = Problem(self.P, self.q, None, None, self.A, self.b, self.lb, self.ub)
        self.n_rows = 0

    def reset(self) -> None:
        """Forget pair activity (and latched rates): call before a new run."""
        self.i["was_active"][:] = 0
        self.f["latched"][:] = 0.0
        self.n_rows = 0

    def build(
        self,
        theta: NDArray[np.float64],
        pose: NDArray[np.float64],
        r_d: NDArray[np.float64],
        rdot_d: NDArray[np.float64],
        theta_dot_ref: NDArray[np.float64],
    ) -> int:
        """Fill the QP for this state and task point; return the number of inequality rows.

        No argument checks (hot path); use :meth:`build_checked` from outside a control loop.
        """
        self.theta[:] = theta
        self.pose[:] = pose
        self.task[0:3] = r_d
        self.task[3:6] = rdot_d
        self.ref[:] = theta_dot_ref
        return self.build_current()

    def build_current(self) -> int:
        """Build from the state, task point and reference rate already in the buffer."""
        self.n_rows = build_tick(self.scheme.code, self._fbuf, self._flay, self._ibuf, self._ilay)
        return self.n_rows

    def build_checked(
        self,
        theta: ArrayLike,
        pose: ArrayLike,
        r_d: ArrayLike,
        rdot_d: ArrayLike,
        theta_dot_ref: ArrayLike | None = None,
    ) -> Problem:
        """Validated :meth:`build` returning a fresh, independent ``qpsolvers.Problem``."""
        th = finite_vector("theta", theta, self.robot.n_arm)
        ps = finite_vector("pose", pose, 3)
        ref = (
            np.zeros(self.n)
            if theta_dot_ref is None
            else finite_vector("theta_dot_ref", theta_dot_ref, self.n)
        )
        self.build(th, ps, finite_vector("r_d", r_d, 3), finite_vector("rdot_d", rdot_d, 3), ref)
        return copy_problem(self.problem())

    def problem(self) -> Problem:
        """The current tick's QP as views into the builder's buffer.

        The same ``Problem`` object is returned at every tick, its arrays updated in place:
        valid until the next build; use :func:`copy_problem` to keep one.
        """
        prob = self._problem
        prob.G, prob.h = self.G_views[self.n_rows], self.h_views[self.n_rows]
        return prob

    def pairs(self) -> PairInfo:
        """Pair records of the current tick (copies)."""
        n_links = self.links.size
        idx = np.arange(self.n_pairs)
        return PairInfo(
            obstacle=idx // n_links,
            link=self.links[idx % n_links],
            distance=self.pair_f[:, 0].copy(),
            s=self.pair_f[:, 1].copy(),
            smooth=self.pair_f[:, 2].copy(),
            critical_point=self.pair_f[:, 3:6].copy(),
            active=self.pair_i[:, 0].astype(bool),
            first_row=self.pair_i[:, 1].copy(),
            n_rows=self.pair_i[:, 2].copy(),
        )


def copy_problem(problem: Problem) -> Problem:
    """A ``Problem`` owning copies of all its arrays."""

    def c(x):  # noqa: ANN001, ANN202
        return None if x is None else np.array(x, dtype=float, copy=True)

    return Problem(
        c(problem.P),
        c(problem.q),
        c(problem.G),
        c(problem.h),
        c(problem.A),
        c(problem.b),
        c(problem.lb),
        c(problem.ub),
    )


def relaxed_problem(problem: Problem, weight: float = RELAX_WEIGHT) -> Problem:
    """The ``relax`` policy's problem: the equality becomes a penalty.

    ``min ½|x|² + (w/2)|A x - b|²`` subject to the same inequalities and bounds, i.e.
    ``P = P + w A^T A``, ``q = q - w A^T b``. Feasible whenever ``x = 0`` is, which holds for
    every scheme with ``h >= 0`` and bounds with ``lb <= 0 <= ub``.
    """
    A, b = problem.A, problem.b
    return Problem(
        problem.P + weight * A.T @ A,
        problem.q - weight * A.T @ b,
        problem.G,
        problem.h,
        None,
        None,
        problem.lb,
        problem.ub,
    )
