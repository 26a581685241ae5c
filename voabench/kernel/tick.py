"""The per-tick compiled state: what the problem builder and the control loop share.

One float buffer (:class:`TickF`) and one integer buffer (:class:`TickI`) hold the robot
model, the state, the task point, the obstacles, the QP the builder writes and the pair
records. The builder fills them in one compiled call per tick (``schemes.tick_kernel.build_tick``),
solvers read the QP through views, and the loop's compiled ``sim.finish_tick`` reads the same
buffers to record the tick and step the state. Scalars live in the ``PARAMS`` field, indexed
by :class:`Param`.

Dimensions (sizes given when a :class:`TickState` is made): ``n_arm`` arm joints; ``n`` decision
variables (arm joints and ``n_base`` base rates: two wheels, three planar rates or none);
``n_pts`` frame origins (``n_arm + 1``); ``n_eq`` equality rows (3, the end-effector position;
6 with the tool's orientation);
``n_obstacles`` listed obstacles; ``n_links`` vulnerable links; ``n_listed`` (listed obstacle,
link) pairs, ``p = obstacle * n_links + link index``; ``n_pairs`` recorded pairs (the listed
ones, then with a point cloud one per link for its nearest cloud point); ``per_pair`` rows a
pair may add (the scheme's ``rows_per_pair``); ``k`` pairs kept per link; ``rows`` capacity of
``G`` (``(min(k, n_obstacles + n_cloud) * n_links + n_self) * per_pair``); ``n_cloud`` cloud
points, ``n_cells`` cells of their grid; ``n_moving`` moving obstacles; ``n_self`` link-link
pairs (self-collision), recorded after the obstacle pairs (``n_pairs`` counts them); ``n_rec``
kept pairs recorded for a Python scheme (the most kept pairs, obstacle and link-link; 0 unless
``record_pairs``), ``pair_rec`` the width of such a record (:class:`PairRec`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, auto

import numpy as np
from numpy.typing import NDArray

from voabench.kernel.layout import Field, Packed


class TickF(Field):
    """Fields of the float buffer."""

    CHAIN = ("n_arm", 16)  # the arm's joints, a row each: Chain.packed() (robot.chain)
    TOOL = 3  # end-effector point in the last joint frame [m]
    MOUNT = 3  # arm mount point P_c in the platform frame [m]
    ANGLE_LOWER = "n_arm"  # joint angle limits [rad]
    ANGLE_UPPER = "n_arm"
    RATE_LIMITS = "n"  # joint and base rate limits [rad/s]
    PARAMS = "n_params"  # scalars, indexed by Param
    THETA = "n_arm"  # arm joint angles (state)
    POSE = 3  # platform pose x_o, y_o, heading (state)
    WHEELS = 2  # wheel angles (state; a differential drive's only)
    R_D = 3  # task point r_d(t)
    RDOT_D = 3  # task velocity rdot_d(t)
    REF = "n"  # reference rate for nu: the previous tick's solution
    OBSTACLES = ("n_obstacles", 3)  # obstacle reference points (now; moving ones move)
    RADII = "n_obstacles"  # obstacle sphere / capsule radii, subtracted from d
    OBST_EXTRA = ("n_obstacles", 3)  # a capsule's second end, a box's half extents
    OBST_START = ("n_obstacles", 6)  # OBSTACLES and OBST_EXTRA at t = 0
    OBST_VEL = ("n_obstacles_1", 3)  # obstacle velocities (now)
    LINK_RADII = "n_links"  # capsule radius of each vulnerable link, subtracted from d
    CLOUD = ("n_cloud", 3)  # point-cloud points, sorted by grid cell
    CLOUD_META = 7  # grid origin, cell size, cells along x, y, z
    P_ARM = ("n_pts", 3)  # scratch: arm-frame origins
    Z_ARM = ("n_pts", 3)  # scratch: arm-frame joint axes
    JC = (3, "n")  # scratch: the current pair's J_c
    DIFF = 3  # scratch: the current pair's C - O (or its substitute normal)
    RATES = "per_pair"  # scratch: the current pair's rows times the reference rate
    NEG_VEL = (3, 1)  # scratch: -v_o as a one-column "Jacobian"
    VEL_TERM = ("per_pair", 1)  # scratch: each row's obstacle-velocity term
    BREAKS = 8  # scratch: breakpoints of a segment-box distance
    TOPD = ("n_links", "k")  # scratch: each link's k nearest distances, sorted
    STATS = 3  # pairs within d2, pairs the per-link cap dropped, of them inside d1
    POINTS = ("n_pts", 3)  # frame origins in the world
    JACOBIANS = ("n_pts", 3, "n")  # whole-body Jacobians of the frame origins
    A = ("n_eq", "n")  # QP: equality J_W theta_dot = Rdot_W
    B = "n_eq"
    G = ("rows", "n")  # QP: inequality rows (the first n_rows are this tick's)
    H = "rows"
    LB = "n"  # QP: bounds eta-, eta+ (eq. 11)
    UB = "n"
    DISTANCE = "n_pairs"  # pair records: d (minus the obstacle radius)
    S = "n_pairs"  # critical point parameter on the link
    SMOOTH = "n_pairs"  # S(d)
    CRITICAL_POINT = ("n_pairs", 3)  # C
    LATCHED = ("n_pairs_1", "per_pair")  # rates latched at the d2 crossing
    PAIR_REC = ("n_rec", "pair_rec")  # kept pairs for a Python scheme, a row each (PairRec)
    TOOL_ROT = 9  # end-effector frame's rotation in the last joint frame, row-major
    EE_ROT = 9  # the end-effector frame's rotation in the world, row-major (6-row tasks)
    JW = (3, "n")  # its world-frame angular Jacobian (6-row tasks)
    R_D_ROT = 9  # task rotation R_d(t), row-major (6-row tasks)
    OMEGA_D = 3  # task angular rate omega_d(t), world frame (6-row tasks)
    OTHER_POINT = ("n_pairs", 3)  # O: the obstacle's (the other link's) point nearest C
    PAIR_JC = ("n_pairs", 3, "n")  # the Jacobian the pair's rows use (relative: J_c - J_o)
    SELF_RADII = "n_self"  # a link-link pair's two capsule radii (and margins), summed


class TickI(Field):
    """Fields of the integer buffer."""

    LINKS = "n_links"  # vulnerable links, 1-based segment indices
    ACTIVE = "n_pairs"  # 1 if the pair has rows this tick (d < d2)
    FIRST_ROW = "n_pairs"  # its first row in G
    N_ROWS = "n_pairs"  # its row count
    WAS_ACTIVE = "n_pairs"  # activity of the previous tick (for latching)
    KINDS = "n_obstacles"  # shape code of each listed obstacle (voabench.obstacles.shapes)
    MOVING = "n_moving"  # the moving obstacles' indices
    CLOUD_START = "n_cells_1"  # cell c's cloud points: CLOUD[CLOUD_START[c]:CLOUD_START[c + 1]]
    CAND = "n_cloud_1"  # scratch: cloud points near the current link
    TOPI = ("n_links", "k")  # scratch: the pairs of TOPD
    CNT = "n_links"  # scratch: how many pairs each link keeps
    KEPT = "n_pairs"  # scratch: 1 if the listed pair keeps its rows
    FRAMES = "n_obstacles"  # frame code of each listed obstacle (0 world, 1 platform)
    SELF_PAIRS = ("n_self", 2)  # link-link pairs, 1-based segment indices


class Param(IntEnum):
    """Entries of ``TickF.PARAMS``."""

    @staticmethod
    def _generate_next_value_(name: str, start: int, count: int, last_values: list) -> int:
        return count

    WHEEL_RADIUS = auto()  # w_r [m] (NaN without a differential drive)
    HALF_TRACK = auto()  # b [m] (NaN without a differential drive)
    P = auto()  # gain of eq. 11
    FEEDBACK_GAIN = auto()  # k_p
    D1 = auto()  # inner threshold [m]
    D2 = auto()  # outer threshold [m]
    XI = auto()  # damper gain [m/s]
    EXTENDED_LINE = auto()  # 1.0: critical point on the extended line
    LATCHED = auto()  # 1.0: nu from the rate latched at the d2 crossing
    OBSTACLE_VELOCITY = auto()  # 1.0: rows on the velocity relative to a moving obstacle
    CLOUD_RADIUS = auto()  # radius of every cloud point [m]
    ORIENT_GAIN = auto()  # k_o of the orientation feedback (6-row tasks)
    ORIENT_WEIGHT = auto()  # w scaling the angular rows (6-row tasks)
    ATTACHED = auto()  # 1.0: some listed obstacle is attached to the platform


class PairRec(IntEnum):
    """Columns of a ``TickF.PAIR_REC`` row: one kept pair, as the compiled rows saw it."""

    SOURCE = 0  # 0: a listed obstacle, 1: a cloud point
    INDEX = 1  # the listed obstacle's index, or the cloud point's row in grid order
    LINK = 2  # index into TickI.LINKS
    D = 3  # surface distance d
    SMOOTH = 4  # S(d)
    U = 5  # unit vector from the obstacle towards the critical point (3)
    POINT = 8  # critical point C (3)
    OBSTACLE_POINT = 11  # the obstacle's point nearest to C (3)
    S = 14  # the critical point's parameter on the link
    VELOCITY = 15  # obstacle velocity the rows use (3; zero when static or not used)
    FIRST_ROW = 18  # the pair's first row in the recording pass


#: Width of a ``TickF.PAIR_REC`` row.
PAIR_REC_WIDTH = 19


@dataclass(frozen=True)
class TickDims:
    """Sizes of one tick state."""

    n_arm: int
    n_obstacles: int
    n_links: int
    per_pair: int
    k: int = 8
    n_cloud: int = 0
    n_cells: int = 1
    n_moving: int = 0
    #: base rates in the decision variable (2: the paper's differential drive)
    n_base: int = 2
    #: keep a record of every kept pair (``TickF.PAIR_REC``): the Python schemes' pass
    record_pairs: bool = False
    #: equality rows: 3 (the end-effector position) or 6 (and the tool's orientation)
    n_eq: int = 3
    #: link-link pairs (self-collision)
    n_self: int = 0

    def as_dict(self) -> dict[str, int]:
        n_listed = self.n_obstacles * self.n_links
        n_pairs = n_listed + (self.n_links if self.n_cloud else 0) + self.n_self
        kept = min(self.k, self.n_obstacles + self.n_cloud) * self.n_links + self.n_self
        return {
            "n_arm": self.n_arm,
            "n": self.n_arm + self.n_base,
            "n_pts": self.n_arm + 1,
            "n_eq": self.n_eq,
            "n_obstacles": self.n_obstacles,
            "n_obstacles_1": max(self.n_obstacles, 1),
            "n_links": self.n_links,
            "n_listed": n_listed,
            "n_pairs": n_pairs,
            "n_pairs_1": max(n_pairs, 1),
            "per_pair": self.per_pair,
            "k": self.k,
            "rows": kept * self.per_pair,
            "n_rec": kept if self.record_pairs else 0,
            "pair_rec": PAIR_REC_WIDTH,
            "n_params": len(Param),
            "n_cloud": self.n_cloud,
            "n_cloud_1": max(self.n_cloud, 1),
            "n_cells_1": self.n_cells + 1,
            "n_moving": self.n_moving,
            "n_self": self.n_self,
        }


class TickState:
    """The two buffers of one builder: ``f[TickF.X]`` / ``i[TickI.X]`` are the field views.

    Compiled kernels take :attr:`args` = ``(fbuf, flay, ibuf, ilay)``.
    """

    def __init__(self, dims: TickDims) -> None:
        self.dims = dims
        sizes = dims.as_dict()
        self.f = Packed(TickF, sizes, np.float64)
        self.i = Packed(TickI, sizes, np.int64)
        self.args: tuple[
            NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]
        ] = (self.f.buf, self.f.lay, self.i.buf, self.i.lay)

    @property
    def params(self) -> NDArray[np.float64]:
        return self.f[TickF.PARAMS]
