"""The problem builder: robot state + task + obstacles -> one QP per tick (docs/design.md).

Every scheme's QP is

    minimize ½ theta_dot^T theta_dot
    subject to J_W theta_dot = Rdot_W,   G theta_dot <= h,   eta- <= theta_dot <= eta+

with ``Rdot_W = rdot_d + k_p (r_d - r)`` (eq. 1 with position feedback; a full-pose task adds
three angular rows ``w J_w theta_dot = w (omega_d + k_o log(R_d R^T))``), ``G, h`` the stacked
rows of the (obstacle, link) pairs with ``d < d2``, at most the k nearest per link (eqs. 7-9;
:mod:`voabench.schemes.pairs`) and ``eta`` the physical-limit
bounds of eq. 11. One compiled call per tick computes the kinematics, every pair's critical
point, the rows, the equality and the bounds into the builder's tick state
(:mod:`voabench.kernel.tick`); :meth:`ProblemBuilder.problem` wraps them, without copying, in a
``qpsolvers.Problem``. Which scheme's rows a pair gets is dispatched by
:mod:`voabench.schemes.registry`.

A Python scheme (:class:`~voabench.schemes.plugin.PairScheme`) takes the same compiled call
with the recording pass of :mod:`voabench.schemes.record`, which selects the pairs and records
each kept one's geometry and ``J_c``; ``ProblemBuilder.python_rows``
(:class:`~voabench.schemes.python_rows.PythonRows`) then asks the scheme
for each pair's rows and writes them into ``G`` and ``h`` in the order the compiled rows have.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from qpsolvers import Problem

from voabench._support.checks import finite_vector, positive
from voabench._support.constants import RELAX_WEIGHT
from voabench.kernel.tick import Param, TickDims, TickF, TickI, TickState
from voabench.obstacles.grid import build_grid
from voabench.obstacles.shapes import ObstacleSet
from voabench.robot.model import WMRRM
from voabench.schemes import record
from voabench.schemes.base import AvoidanceSettings, Scheme
from voabench.schemes.plugin import PairScheme, check_scheme_class, is_python_scheme
from voabench.schemes.pose import (
    relaxed_summed_problem,
    tool_rotation,
)
from voabench.schemes.python_rows import PythonRows
from voabench.schemes.registry import get_scheme
from voabench.schemes.tick_kernel import TrajCol, build_tick, place_moving_obstacles
from voabench.tasks import Path
from voabench.tasks.orientation import OrientationTask

#: The obstacle set a builder takes (listed shapes and an optional point cloud).
Obstacles = ObstacleSet

#: Rows kept per link (see :class:`~voabench.schemes.base.AvoidanceSettings`).
DEFAULT_MAX_PAIRS_PER_LINK = AvoidanceSettings.max_pairs_per_link


@dataclass(frozen=True)
class PairInfo:
    """Which pair produced which rows, with its geometry (one tick).

    Listed obstacles first (``obstacle`` = its index); with a point cloud, one record per link
    for its nearest cloud point (``obstacle`` = the number of listed obstacles), whose rows are
    all that link's cloud rows; then one record per link-link pair (``obstacle`` = -1,
    ``other_link`` its second link, else -1). ``obstacle_point`` is O, the obstacle's (the
    other link's) point nearest the critical point; ``jacobian`` (pairs, 3, n) the Jacobian
    the pair's rows were made from on this tick (``J_c``, or the relative ``J_c - J_o`` of a
    body attached to the platform or of another link), valid where ``n_rows > 0`` (a cloud
    record's rows each have their own point: none is kept).
    """

    obstacle: NDArray[np.int64]
    link: NDArray[np.int64]
    distance: NDArray[np.float64]
    s: NDArray[np.float64]
    smooth: NDArray[np.float64]
    critical_point: NDArray[np.float64]
    active: NDArray[np.bool_]
    first_row: NDArray[np.int64]
    n_rows: NDArray[np.int64]
    other_link: NDArray[np.int64] | None = None
    obstacle_point: NDArray[np.float64] | None = None
    jacobian: NDArray[np.float64] | None = None


class ProblemBuilder:
    """Builds one scheme's QP per tick for a robot, a set of obstacles and vulnerable links.

    Args:
        robot: the whole-body model.
        scheme: ``"woa" | "toa1" | "toa" | "voa" | "damper"``, a registered Python scheme's
            name, or a :class:`~voabench.schemes.plugin.PairScheme` subclass itself.
        obstacles: listed obstacle shapes (some moving) and an optional static point cloud.
        links: vulnerable links, 1-based segment indices (segment ``link`` joins frame
            origins ``link - 1`` and ``link``); default all.
        link_radii: each vulnerable link's capsule radius [m], one number for all or one per
            link; default the robot's ``link_radii`` where it has them, else 0 (bare segments,
            the paper's links).
        avoidance: thresholds and options of the avoidance rows.
        p: the gain of eq. 11 turning angle limits into rate bounds (paper: "a positive number";
            2.0 by default, enough to stop a joint at 1 rad/s within half a radian).
        feedback_gain: k_p in ``Rdot_W = rdot_d + k_p (r_d - r)``.
        scheme_params: a Python scheme's parameters (its defaults updated with these); the
            compiled schemes take none.
        orientation: the tool's orientation task (6 equality rows), or None (the position
            task's 3 rows, the paper's).
        self_pairs: link-link pairs (self-collision), each two 1-based segment indices of the
            arm, not adjacent (default none).
        self_radii: the capsule radius of every arm segment for the link-link pairs [m] (one
            number, or one per segment; default the builder's radius where one number was
            given for every link, else the robot's ``link_radii``, else 0); each pair's
            distance is its segments' distance minus both radii.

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
        link_radii: ArrayLike | float | None = None,
        scheme_params: Mapping[str, Any] | None = None,
        orientation: OrientationTask | None = None,
        self_pairs: ArrayLike | None = None,
        self_radii: ArrayLike | float | None = None,
    ) -> None:
        self.robot = robot
        self.orientation = orientation
        if isinstance(scheme, type):
            check_scheme_class(scheme)
            self.scheme: type[Scheme] = scheme
        else:
            self.scheme = get_scheme(scheme)
        self.obstacles = obstacles
        self.avoidance = avoidance or AvoidanceSettings()
        #: the Python scheme's instance (None for a compiled scheme)
        self.python_scheme: PairScheme | None = None
        if is_python_scheme(self.scheme):
            if self.avoidance.nu_mode == "latched":
                # the latch is kept per compiled row, and a Python scheme's rows are its own
                raise ValueError(
                    f"avoidance.nu_mode 'latched' is not available with the Python scheme "
                    f"{self.scheme.name!r}"
                )
            self.python_scheme = self.scheme(scheme_params)
        elif scheme_params:
            raise ValueError(
                f"scheme {self.scheme.name!r} takes no parameters, got {sorted(scheme_params)}"
            )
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
        self.n, self.n_eq = n, 3 if orientation is None else 6
        self.link_radii = self._link_radii(link_radii)
        self._link_radius_arg = link_radii
        self.self_pairs = self._self_pairs(self_pairs)
        self.self_radii = self._self_radii(self_radii, link_radii)
        av = self.avoidance
        n_links, n_obst, n_cloud = self.links.size, len(obstacles), obstacles.n_cloud
        if n_cloud and av.nu_mode == "latched":
            raise ValueError("avoidance.nu_mode 'latched' is not available with a point cloud")
        per_pair = self.scheme.rows_per_pair
        # G, the rates and the latched rates are sized from this; the kernel stops a scheme
        # that writes more rows than it declares
        if not isinstance(per_pair, int) or per_pair < 0:
            raise ValueError(f"{self.scheme.name}: rows_per_pair must be an int >= 0")
        python = self.python_scheme is not None
        self._rows_per_pair = per_pair
        if python:  # the recording pass's J_c rows and then the scheme's rows share G
            per_pair = max(per_pair, record.ROWS)
        grid = build_grid(obstacles.cloud, av.d2)
        moving = np.array(obstacles.moving, dtype=np.int64)
        dims = TickDims(
            n_arm,
            n_obst,
            n_links,
            per_pair,
            k=av.max_pairs_per_link,
            n_cloud=n_cloud,
            n_cells=grid.start.size - 1,
            n_moving=moving.size,
            n_base=robot.n_base,
            record_pairs=python,
            n_eq=self.n_eq,
            n_self=len(self.self_pairs),
        )
        sizes = dims.as_dict()
        #: recorded pairs: every (listed obstacle, link), then each link's nearest cloud point
        self.n_listed, self.n_pairs, self.max_rows = (
            sizes["n_listed"],
            sizes["n_pairs"],
            sizes["rows"],
        )
        if python:
            self.max_rows = sizes["n_rec"] * self._rows_per_pair
        self.state = TickState(dims)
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
        prm[Param.OBSTACLE_VELOCITY] = float(av.obstacle_velocity)
        prm[Param.CLOUD_RADIUS] = obstacles.cloud_radius
        f[TickF.TOOL_ROT][:] = robot.chain.tool[:, :3].reshape(9)
        if orientation is not None:
            prm[Param.ORIENT_GAIN] = orientation.gain
            prm[Param.ORIENT_WEIGHT] = orientation.weight
        prm[Param.ATTACHED] = float(bool(obstacles.attached))
        f[TickF.OBSTACLES][:] = obstacles.positions
        f[TickF.RADII][:] = obstacles.radii
        f[TickF.OBST_EXTRA][:] = obstacles.extras
        f[TickF.OBST_START][:] = np.hstack([obstacles.positions, obstacles.extras])
        f[TickF.LINK_RADII][:] = self.link_radii
        f[TickF.CLOUD][:] = grid.points
        f[TickF.CLOUD_META][:] = grid.meta
        i[TickI.CLOUD_START][: grid.start.size] = grid.start
        i[TickI.KINDS][:] = obstacles.kinds()
        i[TickI.FRAMES][:] = obstacles.frames() if len(obstacles) else 0
        i[TickI.SELF_PAIRS][:] = self.self_pairs
        sp = self.self_pairs
        f[TickF.SELF_RADII][:] = self.self_radii[sp[:, 0] - 1] + self.self_radii[sp[:, 1] - 1]
        i[TickI.MOVING][:] = moving
        i[TickI.LINKS][:] = self.links
        #: cloud row of each grid-sorted point (the grid's order is not the input's)
        self.cloud_index = grid.index
        #: this tick's pair counts: within d2, dropped by the per-link cap, of them inside d1
        self.stats = f[TickF.STATS]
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
        #: the Python scheme's pass after the compiled call (None for a compiled scheme):
        #: ``python_rows(recorded rows) -> rows``
        self.python_rows: PythonRows | None = None
        if self.python_scheme is not None:
            self.python_rows = PythonRows(
                self.python_scheme,
                self.state,
                self.links,
                self.cloud_index,
                self.avoidance,
                self._rows_per_pair,
            )

    def safety_builder(self) -> ProblemBuilder | None:
        """A builder that only measures the obstacle distances of the links this one gives no
        rows (every link when the rows use the extended line), so that safety is judged on
        every link of the arm; ``None`` when the pair records already cover them all.

        Its links have the robot's collision radii, or this builder's radius when one number
        was given for every link (a list of radii names the guarded links only).
        """
        n_arm = self.robot.n_arm
        guarded = set(self.links.tolist()) if not self.avoidance.extended_line else set()
        links = [link for link in range(1, n_arm + 1) if link not in guarded]
        if not links:
            return None
        radius = self._link_radius_arg
        av = replace(self.avoidance, nu_mode="previous", extended_line=False)
        return ProblemBuilder(
            self.robot,
            "woa",
            self.obstacles,
            links,
            av,
            self.p,
            self.feedback_gain,
            radius if radius is not None and np.ndim(radius) == 0 else None,
        )

    def _self_pairs(self, pairs: ArrayLike | None) -> NDArray[np.int64]:
        n_arm = self.robot.n_arm
        if pairs is None:
            return np.zeros((0, 2), dtype=np.int64)
        sp = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        for i, j in sp.tolist():
            if not (1 <= i <= n_arm and 1 <= j <= n_arm) or abs(i - j) < 2:
                raise ValueError(
                    f"self-collision pairs must be two arm links in 1..{n_arm}, not adjacent, "
                    f"got {[i, j]}"
                )
        if len({tuple(sorted(q)) for q in sp.tolist()}) != len(sp):
            raise ValueError(f"self-collision pairs must not repeat, got {sp.tolist()}")
        return np.ascontiguousarray(sp)

    def _self_radii(
        self, self_radii: ArrayLike | float | None, link_radii: ArrayLike | float | None
    ) -> NDArray[np.float64]:
        n_arm = self.robot.n_arm
        if self_radii is None:
            if link_radii is not None and np.ndim(link_radii) == 0:
                self_radii = float(link_radii)  # type: ignore[arg-type]
            else:
                robot_radii = getattr(self.robot, "link_radii", None)
                self_radii = 0.0 if robot_radii is None else robot_radii
        r = np.asarray(self_radii, dtype=float).reshape(-1)
        if r.size == 1:
            r = np.full(n_arm, float(r[0]))
        if r.shape != (n_arm,) or not np.all(np.isfinite(r)) or np.any(r < 0):
            raise ValueError(
                f"self-collision radii must be one number >= 0 or one per arm link ({n_arm}), "
                f"got {np.asarray(self_radii).tolist()}"
            )
        return np.ascontiguousarray(r)

    def _link_radii(self, link_radii: ArrayLike | float | None) -> NDArray[np.float64]:
        n_links = self.links.size
        if link_radii is None:
            robot_radii = getattr(self.robot, "link_radii", None)
            if robot_radii is None:
                return np.zeros(n_links)
            link_radii = np.asarray(robot_radii, dtype=float).reshape(-1)[self.links - 1]
        r = np.asarray(link_radii, dtype=float).reshape(-1)
        if r.size == 1:
            r = np.full(n_links, float(r[0]))
        if r.shape != (n_links,) or not np.all(np.isfinite(r)) or np.any(r < 0):
            raise ValueError(
                f"link radii must be one number >= 0 or one per vulnerable link ({n_links}), "
                f"got {np.asarray(link_radii).tolist()}"
            )
        return np.ascontiguousarray(r)

    def reset(self) -> None:
        """Forget pair activity (and latched rates), put moving obstacles at their t = 0
        place: call before a new run."""
        f = self.state.f
        self.state.i[TickI.WAS_ACTIVE][:] = 0
        f[TickF.LATCHED][:] = 0.0
        f[TickF.OBSTACLES][:] = f[TickF.OBST_START][:, :3]
        f[TickF.OBST_EXTRA][:] = f[TickF.OBST_START][:, 3:]
        f[TickF.OBST_VEL][:] = 0.0
        self.n_rows = 0

    def tick_table(
        self, path_table: NDArray[np.float64], times: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``[r_d, rdot_d]`` rows (T, 6) extended by the moving obstacles' positions and
        velocities at ``times``: the columns :class:`TrajCol` (what :func:`build_tick_from`
        reads)."""
        motion = self.obstacles.motion_table(times)
        table = np.hstack([path_table, motion]) if motion.size else path_table
        return np.ascontiguousarray(table, dtype=float)

    def task_table(
        self,
        path: Path,
        times: NDArray[np.float64],
        theta: NDArray[np.float64],
        pose: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The tick table of a run along ``path`` starting at ``theta``, ``pose``: the path's
        :meth:`tick_table`, and for a 6-row task the orientation block
        (:class:`~voabench.schemes.pose.OrientCol`)."""
        table = self.tick_table(np.hstack([path.position(times), path.velocity(times)]), times)
        if self.orientation is None:
            return table
        rot, omega = self.orientation.targets(path, times, self.tool_rotation(theta, pose))
        block = np.hstack([rot.reshape(-1, 9), omega])
        return np.ascontiguousarray(np.hstack([table, block]), dtype=float)

    def tool_rotation(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """The tool frame's world rotation (3, 3) at ``theta``, ``pose`` (the kernel's)."""
        th = finite_vector("theta", theta, self.robot.n_arm)
        return tool_rotation(self.state.f, th, finite_vector("pose", pose, 3))

    def place_obstacles(self, t: float) -> None:
        """Moving obstacles to their place and velocity at time ``t`` (outside a run)."""
        table = self.tick_table(np.zeros((1, TrajCol.MOVING)), np.array([t]))
        if table.shape[1] > TrajCol.MOVING:
            place_moving_obstacles(*self.state.args, table, 0)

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
        n_rows = build_tick(self.scheme.code, *self.state.args)
        if self.python_rows is not None:
            n_rows = self.python_rows(n_rows)
        self.n_rows = n_rows
        return n_rows

    def build_checked(
        self,
        theta: ArrayLike,
        pose: ArrayLike,
        r_d: ArrayLike,
        rdot_d: ArrayLike,
        theta_dot_ref: ArrayLike | None = None,
        rotation_d: ArrayLike | None = None,
        omega_d: ArrayLike | None = None,
    ) -> Problem:
        """Validated :meth:`build` returning a fresh, independent ``qpsolvers.Problem``.

        A 6-row task also takes the task rotation ``rotation_d`` (3, 3; default the tool's
        own) and rate ``omega_d`` (default 0).
        """
        th = finite_vector("theta", theta, self.robot.n_arm)
        if self.n_eq > 3:
            rd = self.tool_rotation(th, pose) if rotation_d is None else rotation_d
            rd = finite_vector("rotation_d", np.asarray(rd, dtype=float).reshape(-1), 9)
            self.state.f[TickF.R_D_ROT][:] = rd
            w = np.zeros(3) if omega_d is None else omega_d
            self.state.f[TickF.OMEGA_D][:] = finite_vector("omega_d", w, 3)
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
        n_self = len(self.self_pairs)
        n_obst_rec = self.n_pairs - n_self
        idx = np.arange(n_obst_rec)
        f, i = self.state.f, self.state.i
        first_row, n_rows = i[TickI.FIRST_ROW].copy(), i[TickI.N_ROWS].copy()
        if self.python_scheme is not None:  # recorded as the recording pass's J_c rows
            first_row = first_row // record.ROWS * self._rows_per_pair
            n_rows = n_rows // record.ROWS * self._rows_per_pair
        sp = self.self_pairs
        return PairInfo(
            obstacle=np.concatenate(
                [np.minimum(idx // n_links, len(self.obstacles)), np.full(n_self, -1)]
            ).astype(np.int64),
            link=np.concatenate([self.links[idx % n_links], sp[:, 0]]).astype(np.int64),
            other_link=np.concatenate([np.full(n_obst_rec, -1), sp[:, 1]]).astype(np.int64),
            obstacle_point=f[TickF.OTHER_POINT].copy(),
            jacobian=f[TickF.PAIR_JC].copy(),
            distance=f[TickF.DISTANCE].copy(),
            s=f[TickF.S].copy(),
            smooth=f[TickF.SMOOTH].copy(),
            critical_point=f[TickF.CRITICAL_POINT].copy(),
            active=i[TickI.ACTIVE].astype(bool),
            first_row=first_row,
            n_rows=n_rows,
        )


def copy_problem(problem: Problem) -> Problem:
    """A ``Problem`` owning copies of all its arrays."""

    def c(x):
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
    if A.shape[0] > 3:
        return relaxed_summed_problem(problem, weight)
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
