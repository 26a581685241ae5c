"""The whole-body model of a wheeled mobile redundant robot manipulator (WMRRM).

State: arm joint variables ``theta`` (n_arm,) and platform ``pose = (x_o, y_o, heading)``
of the platform's origin ``P_o`` (at z = 0; the axle midpoint of a differential drive) in the
world frame W. The arm's base frame C sits at the mount point ``P_c = P_o + Rz(heading) mount``
with the platform's orientation, so a point with arm-frame position ``p`` lies at
``P_c + Rz(heading) p`` in W.

The decision variable of every QP is ``theta_dot = [arm joint rates, base rates]``; the base
rates depend on the base (:data:`BASE_RATES`): ``phidot_l, phidot_r`` for a differential drive
(the paper's wheelchair), ``v_x, v_y, omega`` for an omnidirectional base, none for a fixed one.
Every point's Jacobian is ``[Rz(heading) J_arm | J_base]``; for the differential drive
``J_base = V_c + (z x Rz(heading) p) [-w_r/2b, w_r/2b]`` (``V_c`` from eq. 4).

This module is the readable reference implementation; :mod:`voabench.robot.kernels` holds the
compiled, allocation-free version used on the control-loop hot path, tested to agree to 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from voabench._support.checks import finite_vector, positive
from voabench.robot import platform
from voabench.robot.chain import PRISMATIC, Chain
from voabench.robot.dh import DHTable

#: the base rates of each kind of base, in decision-variable order after the arm's joints
BASE_RATES: dict[str, tuple[str, ...]] = {
    "fixed": (),
    "differential": ("phidot_l", "phidot_r"),
    "omnidirectional": ("v_x", "v_y", "omega"),
}


@dataclass(frozen=True, eq=False, kw_only=True)
class WMRRM:
    """A platform (differential drive, omnidirectional or fixed) carrying a serial arm.

    The arm is a :class:`~voabench.robot.chain.Chain`; give either ``chain`` or a D-H table
    ``dh`` (which is turned into its chain).

    Attributes:
        dh: the arm's D-H table (``None`` for an arm described otherwise, e.g. by a URDF).
        chain: the arm's joint placements and axes, in the arm base frame C.
        base: the kind of platform, a key of :data:`BASE_RATES` (default the paper's
            differential drive).
        wheel_radius: w_r [m] (a differential drive's only).
        half_track: b, distance from ``P_o`` to each driving wheel [m] (a differential
            drive's only).
        mount: ``(x_oc, y_oc, z_oc)`` of the arm base ``P_c`` in the platform frame O [m]
            (frame C has the platform's orientation; any fixed rotation of the arm's base is
            part of the chain's first placement).
        tool: end-effector point in the end-effector frame (the last D-H frame) [m].
        rate_limits: ``(n_arm + n_base,)`` symmetric joint and base rate limits [rad/s; an
            omnidirectional base's v_x, v_y in m/s].
        angle_lower, angle_upper: ``(n_arm,)`` joint-variable limits [rad] (may be infinite).
        collision_radii: ``(n_arm,)`` radius of each link segment's volume [m] where the robot's
            description gives one (NaN where it does not).
        name: a label for reports.
    """

    dh: DHTable | None = None
    chain: Chain | None = None
    base: str = "differential"
    wheel_radius: float | None = None
    half_track: float | None = None
    mount: NDArray[np.float64]
    tool: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    rate_limits: NDArray[np.float64] | None = None
    angle_lower: NDArray[np.float64] | None = None
    angle_upper: NDArray[np.float64] | None = None
    collision_radii: NDArray[np.float64] | None = None
    name: str = "wmrrm"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.dh is not None and not isinstance(self.dh, DHTable):
            set_(self, "dh", DHTable.from_rows(self.dh))
        if (self.dh is None) == (self.chain is None) and not (
            self.dh is not None and self.chain is not None and _same_arm(self.dh, self.chain)
        ):
            raise ValueError("robot: give the arm as exactly one of dh or chain")
        if self.chain is None:
            set_(self, "chain", Chain.from_dh(self.dh))
        elif not isinstance(self.chain, Chain):
            raise ValueError(f"robot: chain must be a Chain, got {type(self.chain).__name__}")
        n_arm = self.chain.n
        if self.base not in BASE_RATES:
            raise ValueError(f"base must be one of {', '.join(BASE_RATES)}, got {self.base!r}")
        if self.base == "differential":
            for key in ("wheel_radius", "half_track"):
                if getattr(self, key) is None:
                    raise ValueError(f"{key}: a differential drive needs one")
            set_(self, "wheel_radius", positive("wheel_radius", self.wheel_radius))
            set_(self, "half_track", positive("half_track", self.half_track))
        else:
            for key in ("wheel_radius", "half_track"):
                if getattr(self, key) is not None:
                    raise ValueError(f"{key}: a {self.base} base has no drive wheels")
        set_(self, "mount", finite_vector("mount", self.mount, 3))
        set_(self, "tool", finite_vector("tool", self.tool, 3))
        n = n_arm + len(BASE_RATES[self.base])
        rl = np.full(n, np.inf) if self.rate_limits is None else self.rate_limits
        rl = np.asarray(rl, dtype=float)
        if rl.shape != (n,):
            raise ValueError(f"rate_limits must have {n} entries, got {rl.shape}")
        if np.any(np.isnan(rl)) or np.any(rl <= 0):
            raise ValueError(f"rate_limits must be positive, got {rl.tolist()}")
        set_(self, "rate_limits", rl)
        lo = np.full(n_arm, -np.inf) if self.angle_lower is None else self.angle_lower
        hi = np.full(n_arm, np.inf) if self.angle_upper is None else self.angle_upper
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        for name, arr in (("angle_lower", lo), ("angle_upper", hi)):
            if arr.shape != (n_arm,) or np.any(np.isnan(arr)):
                raise ValueError(
                    f"{name} must be {n_arm} numbers (inf allowed), got {arr.tolist()}"
                )
        if np.any(lo >= hi):
            raise ValueError(
                f"angle_lower must be below angle_upper, got {lo.tolist()} / {hi.tolist()}"
            )
        set_(self, "angle_lower", lo)
        set_(self, "angle_upper", hi)
        radii = np.full(n_arm, np.nan) if self.collision_radii is None else self.collision_radii
        radii = np.array(radii, dtype=float)
        if radii.shape != (n_arm,) or np.any(radii[~np.isnan(radii)] < 0):
            raise ValueError(
                f"collision_radii must be {n_arm} numbers >= 0 (nan: none), got {radii.tolist()}"
            )
        set_(self, "collision_radii", radii)
        tool_point = self.chain.tool_point(self.tool)
        set_(self, "_tool_point", tool_point)
        for arr in (self.mount, self.tool, rl, lo, hi, radii, tool_point):
            arr.setflags(write=False)

    # -- sizes -------------------------------------------------------------------------------
    @property
    def n_arm(self) -> int:
        return self.chain.n

    @property
    def n_base(self) -> int:
        """Base rates in the decision variable: 2 wheels, 3 planar rates, or none."""
        return len(BASE_RATES[self.base])

    @property
    def n_joints(self) -> int:
        """Decision-variable size: arm joints plus the base rates."""
        return self.chain.n + self.n_base

    @property
    def n_points(self) -> int:
        """Link points 0..n_arm: joint frame origins, then the end effector.

        Point 0 is the mount point ``P_c`` when the first joint sits at the arm base's origin
        (every preset); segment ``k`` joins points ``k - 1`` and ``k``.
        """
        return self.chain.n + 1

    @property
    def link_radii(self) -> NDArray[np.float64] | None:
        """Every segment's collision radius, or ``None`` unless the description gives them all.

        What ``avoidance.link_radius: robot`` uses; a partial set (TIAGo's URDF has cylinders
        only at the wrist) is in :attr:`collision_radii` and needs configured radii.
        """
        radii = self.collision_radii
        return None if np.any(np.isnan(radii)) else radii

    @property
    def tool_point(self) -> NDArray[np.float64]:
        """The end-effector point in the last joint frame (what the compiled kernel reads)."""
        return self._tool_point  # type: ignore[attr-defined]

    # -- input checks -------------------------------------------------------------------------
    def check_theta(self, theta: ArrayLike) -> NDArray[np.float64]:
        return finite_vector("theta", theta, self.n_arm)

    @staticmethod
    def check_pose(pose: ArrayLike) -> NDArray[np.float64]:
        return finite_vector("pose", pose, 3)

    # -- arm-frame kinematics -------------------------------------------------------------------
    def arm_points(self, theta: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Link points ``(n+1, 3)`` and joint axes ``(n, 3)`` in frame C.

        Point ``i < n`` is joint ``i``'s frame origin after its motion; point ``n`` the tool
        point in the end-effector frame.
        """
        frames, ee = self.chain.frames(self.check_theta(theta))
        pts = np.vstack([frames[:, :3, 3], ee[:3, :3] @ self.tool + ee[:3, 3]])
        axes = np.einsum("kij,kj->ki", frames[:, :3, :3], self.chain.axes)
        return pts, axes

    def arm_jacobians(self, theta: ArrayLike) -> NDArray[np.float64]:
        """``(n+1, 3, n_arm)`` arm-frame Jacobians of the link points w.r.t. arm joint rates.

        A revolute joint ``j`` turns point ``k > j`` by ``axis_j x (p_k - p_j)``; a prismatic
        joint moves every point ``k >= j`` along ``axis_j``.
        """
        pts, axes = self.arm_points(theta)
        n = self.n_arm
        jac = np.zeros((n + 1, 3, n))
        for k in range(n + 1):
            for j in range(n):
                if self.chain.kinds[j] == PRISMATIC:
                    if j <= k:
                        jac[k, :, j] = axes[j]
                elif j < k:
                    jac[k, :, j] = np.cross(axes[j], pts[k] - pts[j])
        return jac

    # -- whole body -------------------------------------------------------------------------
    def mount_position(self, pose: ArrayLike) -> NDArray[np.float64]:
        """World position of ``P_c``."""
        pose = self.check_pose(pose)
        return np.array([pose[0], pose[1], 0.0]) + platform.rot_z(pose[2]) @ self.mount

    def link_points(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """``(n+1, 3)`` world positions of frame origins 0..n (0 = ``P_c``, n = end effector)."""
        pose = self.check_pose(pose)
        pts, _ = self.arm_points(theta)
        return self.mount_position(pose) + pts @ platform.rot_z(pose[2]).T

    def link_points_many(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """:meth:`link_points` of ``F`` states at once: ``theta`` ``(F, n)`` and ``pose``
        ``(F, 3)`` give ``(F, n + 1, 3)``."""
        pose = np.asarray(pose, dtype=float)
        pts = self.chain.origins(theta, self.tool_point)
        if pts[:, -1].shape != pose.shape or not np.isfinite(pose).all():
            raise ValueError(f"pose: expected finite ({len(pts)}, 3) poses")
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        rz = np.zeros((len(pose), 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
        base = np.column_stack([pose[:, 0], pose[:, 1], np.zeros(len(pose))])
        mount = base + rz @ self.mount
        return mount[:, None, :] + pts @ rz.transpose(0, 2, 1)

    def link_jacobians(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """``(n+1, 3, n_joints)`` world Jacobians of the frame origins w.r.t. ``theta_dot``."""
        pose = self.check_pose(pose)
        rz = platform.rot_z(pose[2])
        pts, _ = self.arm_points(theta)
        jac_arm = self.arm_jacobians(theta)
        out = np.empty((self.n_points, 3, self.n_joints))
        for k in range(self.n_points):
            out[k, :, : self.n_arm] = rz @ jac_arm[k]
        if self.base == "differential":
            v_c = platform.mount_velocity_matrix(
                self.wheel_radius, self.half_track, self.mount, pose[2]
            )
            w_row = platform.heading_row(self.wheel_radius, self.half_track)
            for k in range(self.n_points):
                p_w = rz @ pts[k]
                out[k, :, self.n_arm :] = v_c + np.outer(np.cross([0.0, 0.0, 1.0], p_w), w_row)
        elif self.base == "omnidirectional":
            for k in range(self.n_points):
                offset = rz @ (self.mount + pts[k])
                out[k, :, self.n_arm :] = platform.omni_point_columns(pose[2], offset)
        return out

    def tool_rotation(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """``(3, 3)`` world rotation of the end-effector frame: ``Rz(heading) R_ee(theta)``."""
        pose = self.check_pose(pose)
        _, ee = self.chain.frames(self.check_theta(theta))
        return platform.rot_z(pose[2]) @ ee[:3, :3]

    def angular_jacobian(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """``(3, n_joints)`` world-frame angular Jacobian of the end-effector frame.

        A revolute joint turns the tool about its world axis, a prismatic one does not turn
        it; the base turns it about z at its yaw rate (eq. 3 for a differential drive).
        """
        pose = self.check_pose(pose)
        _, axes = self.arm_points(theta)
        out = np.zeros((3, self.n_joints))
        revolute = self.chain.kinds != PRISMATIC
        out[:, : self.n_arm] = platform.rot_z(pose[2]) @ (axes * revolute[:, None]).T
        if self.base == "differential":
            out[2, self.n_arm :] = platform.heading_row(self.wheel_radius, self.half_track)
        elif self.base == "omnidirectional":
            out[2, self.n_arm + 2] = 1.0
        return out

    def ee_position(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        return self.link_points(theta, pose)[-1]

    def ee_jacobian(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        return self.link_jacobians(theta, pose)[-1]

    def point_jacobian(
        self, theta: ArrayLike, pose: ArrayLike, link: int, s: float
    ) -> NDArray[np.float64]:
        """Jacobian of the point at parameter ``s`` on segment ``link`` (origin link-1 -> link).

        The point is taken as fixed on the link: ``(1 - s) J_{link-1} + s J_link``.
        """
        if not 1 <= int(link) <= self.n_arm:
            raise ValueError(f"link must be in 1..{self.n_arm}, got {link}")
        if not np.isfinite(s):
            raise ValueError(f"s must be finite, got {s}")
        jac = self.link_jacobians(theta, pose)
        return (1.0 - s) * jac[link - 1] + s * jac[link]

    def pose_rates(self, pose: ArrayLike, base_rates: ArrayLike) -> NDArray[np.float64]:
        """``(xdot_o, ydot_o, headingdot)`` for the base rates: wheel rates ``[left, right]``
        (eq. 3), ``[v_x, v_y, omega]`` of an omnidirectional base, none of a fixed one."""
        pose = self.check_pose(pose)
        w = finite_vector("base_rates", base_rates, self.n_base)
        if self.base == "differential":
            return platform.pose_rates(self.wheel_radius, self.half_track, pose, w)
        if self.base == "omnidirectional":
            return platform.omni_pose_rates(pose, w)
        return np.zeros(3)

    def with_mount_height_for(self, theta: ArrayLike, ee_height: float) -> WMRRM:
        """A copy whose mount height puts the end effector at ``ee_height`` for ``theta``."""
        pts, _ = self.arm_points(theta)
        mount = self.mount.copy()
        mount[2] = float(ee_height) - pts[-1, 2]
        return replace(self, mount=mount)


def _same_arm(dh: DHTable, chain: Chain) -> bool:
    """Whether ``chain`` is ``dh``'s own chain (what :func:`dataclasses.replace` passes back)."""
    ref = Chain.from_dh(dh)
    return chain.n == ref.n and all(
        np.array_equal(getattr(chain, k), getattr(ref, k))
        for k in ("rotations", "translations", "axes", "kinds", "tool")
    )
