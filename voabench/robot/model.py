"""The whole-body model of a wheeled mobile redundant robot manipulator (WMRRM).

State: arm D-H joint variables ``theta`` (n_arm,) and platform ``pose = (x_o, y_o, heading)``
of the axle midpoint ``P_o`` (at z = 0) in the world frame W. The arm's base frame C sits at the
mount point ``P_c = P_o + Rz(heading) mount`` with the platform's orientation, so a point with
arm-frame position ``p`` lies at ``P_c + Rz(heading) p`` in W.

The decision variable of every QP is ``theta_dot = [arm joint rates, phidot_l, phidot_r]``.
Every point's Jacobian is ``[Rz(heading) J_arm | J_wheels]`` with
``J_wheels = V_c + (z x Rz(heading) p) [-w_r/2b, w_r/2b]`` (``V_c`` from eq. 4).

This module is the readable reference implementation; :mod:`voabench.robot.kernels` holds the
compiled, allocation-free version used on the control-loop hot path, tested to agree to 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from voabench._validate import finite_vector, positive
from voabench.robot import platform
from voabench.robot.dh import DHTable

N_WHEELS = 2


@dataclass(frozen=True, eq=False)
class WMRRM:
    """A differential-drive platform carrying a serial arm described by a D-H table.

    Attributes:
        dh: the arm's D-H table.
        wheel_radius: w_r [m].
        half_track: b, distance from ``P_o`` to each driving wheel [m].
        mount: ``(x_oc, y_oc, z_oc)`` of the arm base ``P_c`` in the platform frame O [m].
        tool: end-effector point in the last D-H frame [m].
        rate_limits: ``(n_arm + 2,)`` symmetric joint and wheel rate limits [rad/s].
        angle_lower, angle_upper: ``(n_arm,)`` D-H joint-angle limits [rad] (may be infinite).
        name: a label for reports.
    """

    dh: DHTable
    wheel_radius: float
    half_track: float
    mount: NDArray[np.float64]
    tool: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    rate_limits: NDArray[np.float64] | None = None
    angle_lower: NDArray[np.float64] | None = None
    angle_upper: NDArray[np.float64] | None = None
    name: str = "wmrrm"

    def __post_init__(self) -> None:
        if not isinstance(self.dh, DHTable):
            object.__setattr__(self, "dh", DHTable.from_rows(self.dh))
        n_arm = self.dh.n
        set_ = object.__setattr__
        set_(self, "wheel_radius", positive("wheel_radius", self.wheel_radius))
        set_(self, "half_track", positive("half_track", self.half_track))
        set_(self, "mount", finite_vector("mount", self.mount, 3))
        set_(self, "tool", finite_vector("tool", self.tool, 3))
        rl = np.full(n_arm + N_WHEELS, np.inf) if self.rate_limits is None else self.rate_limits
        rl = np.asarray(rl, dtype=float)
        if rl.shape != (n_arm + N_WHEELS,):
            raise ValueError(f"rate_limits must have {n_arm + N_WHEELS} entries, got {rl.shape}")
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
        for arr in (self.mount, self.tool, rl, lo, hi):
            arr.setflags(write=False)

    # -- sizes -------------------------------------------------------------------------------
    @property
    def n_arm(self) -> int:
        return self.dh.n

    @property
    def n_joints(self) -> int:
        """Decision-variable size: arm joints plus the two driving wheels."""
        return self.dh.n + N_WHEELS

    @property
    def n_points(self) -> int:
        """Frame origins 0..n_arm: 0 is the mount point ``P_c``, the last the end effector."""
        return self.dh.n + 1

    # -- input checks -------------------------------------------------------------------------
    def check_theta(self, theta: ArrayLike) -> NDArray[np.float64]:
        return finite_vector("theta", theta, self.n_arm)

    @staticmethod
    def check_pose(pose: ArrayLike) -> NDArray[np.float64]:
        return finite_vector("pose", pose, 3)

    # -- arm-frame kinematics -------------------------------------------------------------------
    def arm_points(self, theta: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Frame origins ``(n+1, 3)`` and joint axes ``z_0..z_n`` ``(n+1, 3)`` in frame C.

        The last origin is replaced by the tool point.
        """
        frames = self.dh.frames(self.check_theta(theta))
        pts = frames[:, :3, 3].copy()
        pts[-1] = pts[-1] + frames[-1, :3, :3] @ self.tool
        return pts, frames[:, :3, 2].copy()

    def arm_jacobians(self, theta: ArrayLike) -> NDArray[np.float64]:
        """``(n+1, 3, n_arm)`` arm-frame Jacobians of the frame origins w.r.t. arm joint rates.

        Joint ``j`` (0-based) turns about ``z_j``; origin ``k`` moves with joints ``j < k`` by
        ``z_j x (p_k - p_j)``.
        """
        pts, axes = self.arm_points(theta)
        n = self.n_arm
        jac = np.zeros((n + 1, 3, n))
        for k in range(1, n + 1):
            for j in range(k):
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

    def link_jacobians(self, theta: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
        """``(n+1, 3, n_arm + 2)`` world Jacobians of the frame origins w.r.t. ``theta_dot``."""
        pose = self.check_pose(pose)
        rz = platform.rot_z(pose[2])
        pts, _ = self.arm_points(theta)
        jac_arm = self.arm_jacobians(theta)
        v_c = platform.mount_velocity_matrix(
            self.wheel_radius, self.half_track, self.mount, pose[2]
        )
        w_row = platform.heading_row(self.wheel_radius, self.half_track)
        out = np.empty((self.n_points, 3, self.n_joints))
        for k in range(self.n_points):
            out[k, :, : self.n_arm] = rz @ jac_arm[k]
            p_w = rz @ pts[k]
            out[k, :, self.n_arm :] = v_c + np.outer(np.cross([0.0, 0.0, 1.0], p_w), w_row)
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

    def pose_rates(self, pose: ArrayLike, wheel_rates: ArrayLike) -> NDArray[np.float64]:
        """``(xdot_o, ydot_o, headingdot)`` for the wheel rates ``[left, right]`` (eq. 3)."""
        pose = self.check_pose(pose)
        w = finite_vector("wheel_rates", wheel_rates, N_WHEELS)
        return platform.pose_rates(self.wheel_radius, self.half_track, pose, w)

    def with_mount_height_for(self, theta: ArrayLike, ee_height: float) -> WMRRM:
        """A copy whose mount height puts the end effector at ``ee_height`` for ``theta``."""
        pts, _ = self.arm_points(theta)
        mount = self.mount.copy()
        mount[2] = float(ee_height) - pts[-1, 2]
        return replace(self, mount=mount)
