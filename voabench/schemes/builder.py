"""The problem builder: robot state + task + obstacles -> one QP per tick (docs/design.md).

Every scheme's QP is

    minimize ½ theta_dot^T theta_dot
    subject to J_W theta_dot = Rdot_W,   G theta_dot <= h,   eta- <= theta_dot <= eta+

with ``Rdot_W = rdot_d + k_p (r_d - r)`` (eq. 1 with position feedback), ``G, h`` the stacked
rows of every (obstacle, link) pair with ``d < d2`` (eqs. 7-9) and ``eta`` the physical-limit
bounds of eq. 11. One compiled call per tick computes the kinematics, every pair's critical
point, the rows, the equality and the bounds into the builder's tick state
(:mod:`voabench.kernel.tick`); :meth:`ProblemBuilder.problem` wraps them, without copying, in a
``qpsolvers.Problem``. Which scheme's rows a pair gets is dispatched by
:mod:`voabench.schemes.registry`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from qpsolvers import Problem

from voabench._validate import finite_vector, positive
from voabench.constants import RELAX_WEIGHT
from voabench.kernel import view1, view2, view3
from voabench.kernel.tick import Param, TickDims, TickF, TickI, TickState
from voabench.robot.kernels import whole_body_kinematics
from voabench.robot.model import WMRRM
from voabench.schemes.base import MIN_DIRECTION_NORM, AvoidanceSettings, smooth_factor
from voabench.schemes.registry import get_scheme, scheme_rhs, scheme_rows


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
    code: int, fbuf: np.ndarray, flay: np.ndarray, ibuf: np.ndarray, ilay: np.ndarray
) -> int:
    """Loop over (obstacle, link) pairs; write rows of active pairs; return the row count.

    Reads the frame origins and Jacobians, the obstacles, the reference rate and the avoidance
    parameters of the tick state; writes ``G``, ``h`` and the pair records, and updates
    ``WAS_ACTIVE`` to this tick's activity. Pair ``p = obstacle * n_links + link index``.
    """
    pts = view2(fbuf, flay, TickF.POINTS)
    jac = view3(fbuf, flay, TickF.JACOBIANS)
    obstacles = view2(fbuf, flay, TickF.OBSTACLES)
    radii = view1(fbuf, flay, TickF.RADII)
    prm = view1(fbuf, flay, TickF.PARAMS)
    theta_dot_ref = view1(fbuf, flay, TickF.REF)
    jc = view2(fbuf, flay, TickF.JC)
    diff = view1(fbuf, flay, TickF.DIFF)
    rates = view1(fbuf, flay, TickF.RATES)
    G = view2(fbuf, flay, TickF.G)
    h = view1(fbuf, flay, TickF.H)
    distance = view1(fbuf, flay, TickF.DISTANCE)
    s_param = view1(fbuf, flay, TickF.S)
    smooth = view1(fbuf, flay, TickF.SMOOTH)
    critical = view2(fbuf, flay, TickF.CRITICAL_POINT)
    latched_rates = view2(fbuf, flay, TickF.LATCHED)
    links = view1(ibuf, ilay, TickI.LINKS)
    active_of = view1(ibuf, ilay, TickI.ACTIVE)
    first_row = view1(ibuf, ilay, TickI.FIRST_ROW)
    n_rows_of = view1(ibuf, ilay, TickI.N_ROWS)
    was_active = view1(ibuf, ilay, TickI.WAS_ACTIVE)
    d1, d2, xi = prm[Param.D1], prm[Param.D2], prm[Param.XI]
    extended = prm[Param.EXTENDED_LINE] != 0.0
    latched = prm[Param.LATCHED] != 0.0
    per_pair = rates.shape[0]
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
            distance[p], s_param[p], smooth[p] = d, s, S
            critical[p, 0], critical[p, 1], critical[p, 2] = cx, cy, cz
            active = d < d2
            active_of[p] = 1 if active else 0
            first_row[p] = row
            n_rows_of[p] = 0
            if not active or per_pair == 0:
                was_active[p] = active
                continue
            if dc < MIN_DIRECTION_NORM:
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
            nrows = scheme_rows(code, jc, diff, dc, G, row)
            if nrows > per_pair:
                raise ValueError("a scheme wrote more rows than its rows_per_pair")
            for r in range(nrows):
                acc = 0.0
                for j in range(n):
                    acc += G[row + r, j] * theta_dot_ref[j]
                if latched:
                    if not was_active[p]:
                        latched_rates[p, r] = acc
                    acc = latched_rates[p, r]
                rates[r] = acc
            scheme_rhs(code, rates, S, d, d1, d2, xi, h, row, nrows)
            n_rows_of[p] = nrows
            was_active[p] = True
            row += nrows
    return row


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
    """:func:`build_tick` with the task point taken from row ``k`` of ``traj`` (T, 6)."""
    r_d = view1(fbuf, flay, TickF.R_D)
    rdot_d = view1(fbuf, flay, TickF.RDOT_D)
    for i in range(3):
        r_d[i] = traj[k, i]
        rdot_d[i] = traj[k, 3 + i]
    return build_tick(code, fbuf, flay, ibuf, ilay)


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

    Attributes:
        state: the compiled tick state (:class:`~voabench.kernel.tick.TickState`) the kernels
            read and write; ``theta``, ``pose``, ``wheels``, ``ref``, ``A``, ``b``, ``G_full``,
            ``h_full``, ``lb``, ``ub`` are views into it.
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
        per_pair = self.scheme.rows_per_pair
        # G, the rates and the latched rates are sized from this; the kernel stops a scheme
        # that writes more rows than it declares
        if not isinstance(per_pair, int) or per_pair < 0:
            raise ValueError(f"{self.scheme.name}: rows_per_pair must be an int >= 0")
        self.max_rows = self.n_pairs * per_pair
        self.state = TickState(TickDims(n_arm, len(obstacles), self.links.size, per_pair))
        f, i = self.state.f, self.state.i
        f[TickF.CHAIN][:] = robot.chain.packed()
        f[TickF.TOOL][:] = robot.tool_point
        f[TickF.MOUNT][:] = robot.mount
        f[TickF.ANGLE_LOWER][:] = robot.angle_lower
        f[TickF.ANGLE_UPPER][:] = robot.angle_upper
        f[TickF.RATE_LIMITS][:] = robot.rate_limits
        av = self.avoidance
        prm = f[TickF.PARAMS]
        prm[Param.WHEEL_RADIUS] = robot.wheel_radius
        prm[Param.HALF_TRACK] = robot.half_track
        prm[Param.P] = self.p
        prm[Param.FEEDBACK_GAIN] = self.feedback_gain
        prm[Param.D1], prm[Param.D2], prm[Param.XI] = av.d1, av.d2, av.damper_gain
        prm[Param.EXTENDED_LINE] = float(av.extended_line)
        prm[Param.LATCHED] = float(av.nu_mode == "latched")
        f[TickF.OBSTACLES][:] = obstacles.positions
        f[TickF.RADII][:] = obstacles.radii
        i[TickI.LINKS][:] = self.links
        #: state the kernel reads: arm angles, platform pose, wheel angles, reference rate
        self.theta, self.pose = f[TickF.THETA], f[TickF.POSE]
        self.wheels, self.ref = f[TickF.WHEELS], f[TickF.REF]
        self.points, self.jacobians = f[TickF.POINTS], f[TickF.JACOBIANS]
        # views handed to solvers
        self.P = np.eye(n)
        self.q = np.zeros(n)
        self.A, self.b = f[TickF.A], f[TickF.B]
        self.G_full, self.h_full = f[TickF.G], f[TickF.H]
        self.lb, self.ub = f[TickF.LB], f[TickF.UB]
        #: ``G`` / ``h`` views per row count (``None`` for no rows), for the problem's fields
        self.G_views = [self.G_full[:k] if k else None for k in range(self.max_rows + 1)]
        self.h_views = [self.h_full[:k] if k else None for k in range(self.max_rows + 1)]
        self._problem = Problem(self.P, self.q, None, None, self.A, self.b, self.lb, self.ub)
        self.n_rows = 0

    def reset(self) -> None:
        """Forget pair activity (and latched rates): call before a new run."""
        self.state.i[TickI.WAS_ACTIVE][:] = 0
        self.state.f[TickF.LATCHED][:] = 0.0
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
        self.state.f[TickF.R_D][:] = r_d
        self.state.f[TickF.RDOT_D][:] = rdot_d
        self.ref[:] = theta_dot_ref
        return self.build_current()

    def build_current(self) -> int:
        """Build from the state, task point and reference rate already in the buffer."""
        self.n_rows = build_tick(self.scheme.code, *self.state.args)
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
        f, i = self.state.f, self.state.i
        return PairInfo(
            obstacle=idx // n_links,
            link=self.links[idx % n_links],
            distance=f[TickF.DISTANCE].copy(),
            s=f[TickF.S].copy(),
            smooth=f[TickF.SMOOTH].copy(),
            critical_point=f[TickF.CRITICAL_POINT].copy(),
            active=i[TickI.ACTIVE].astype(bool),
            first_row=i[TickI.FIRST_ROW].copy(),
            n_rows=i[TickI.N_ROWS].copy(),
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
