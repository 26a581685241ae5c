"""Compiled whole-body kinematics for the control-loop hot path.

Same mathematics as :mod:`voabench.robot.model`, written for numba: scalars and caller-owned
output arrays, no allocation per call. :class:`KinematicsWorkspace` owns the arrays and exposes
one call per tick. Compiled code is cached on disk (``cache=True``), so only the first process
on a machine pays the compile time.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from voabench.robot.model import WMRRM


@njit(cache=True, fastmath=False)
def whole_body_kinematics(
    a: NDArray[np.float64],
    alpha: NDArray[np.float64],
    d: NDArray[np.float64],
    tool: NDArray[np.float64],
    mount: NDArray[np.float64],
    wheel_radius: float,
    half_track: float,
    theta: NDArray[np.float64],
    pose: NDArray[np.float64],
    p_arm: NDArray[np.float64],
    z_arm: NDArray[np.float64],
    pts: NDArray[np.float64],
    jac: NDArray[np.float64],
) -> None:
    """Fill ``pts`` (n+1, 3) world frame origins and ``jac`` (n+1, 3, n+2) their Jacobians.

    ``p_arm`` and ``z_arm`` are (n+1, 3) scratch arrays (arm-frame origins and joint axes).
    """
    n = a.shape[0]
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    p_arm[0, 0] = 0.0
    p_arm[0, 1] = 0.0
    p_arm[0, 2] = 0.0
    z_arm[0, 0] = 0.0
    z_arm[0, 1] = 0.0
    z_arm[0, 2] = 1.0
    for i in range(n):
        ct, st = np.cos(theta[i]), np.sin(theta[i])
        ca, sa = np.cos(alpha[i]), np.sin(alpha[i])
        # local rotation Rz(theta) Rx(alpha) and translation [a ct, a st, d]
        l00, l01, l02 = ct, -st * ca, st * sa
        l10, l11, l12 = st, ct * ca, -ct * sa
        l20, l21, l22 = 0.0, sa, ca
        tx, ty, tz = a[i] * ct, a[i] * st, d[i]
        px += r00 * tx + r01 * ty + r02 * tz
        py += r10 * tx + r11 * ty + r12 * tz
        pz += r20 * tx + r21 * ty + r22 * tz
        n00 = r00 * l00 + r01 * l10 + r02 * l20
        n01 = r00 * l01 + r01 * l11 + r02 * l21
        n02 = r00 * l02 + r01 * l12 + r02 * l22
        n10 = r10 * l00 + r11 * l10 + r12 * l20
        n11 = r10 * l01 + r11 * l11 + r12 * l21
        n12 = r10 * l02 + r11 * l12 + r12 * l22
        n20 = r20 * l00 + r21 * l10 + r22 * l20
        n21 = r20 * l01 + r21 * l11 + r22 * l21
        n22 = r20 * l02 + r21 * l12 + r22 * l22
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
        p_arm[i + 1, 0] = px
        p_arm[i + 1, 1] = py
        p_arm[i + 1, 2] = pz
        z_arm[i + 1, 0] = r02
        z_arm[i + 1, 1] = r12
        z_arm[i + 1, 2] = r22
    p_arm[n, 0] += r00 * tool[0] + r01 * tool[1] + r02 * tool[2]
    p_arm[n, 1] += r10 * tool[0] + r11 * tool[1] + r12 * tool[2]
    p_arm[n, 2] += r20 * tool[0] + r21 * tool[1] + r22 * tool[2]

    ch, sh = np.cos(pose[2]), np.sin(pose[2])
    cx = pose[0] + ch * mount[0] - sh * mount[1]
    cy = pose[1] + sh * mount[0] + ch * mount[1]
    cz = mount[2]
    k = wheel_radius / (2.0 * half_track)
    half = wheel_radius / 2.0
    # eq. 4 in O, then rotated into W
    vl_x, vl_y = half + k * mount[1], -k * mount[0]
    vr_x, vr_y = half - k * mount[1], k * mount[0]
    vcl_x, vcl_y = ch * vl_x - sh * vl_y, sh * vl_x + ch * vl_y
    vcr_x, vcr_y = ch * vr_x - sh * vr_y, sh * vr_x + ch * vr_y
    for m in range(n + 1):
        ax, ay, az = p_arm[m, 0], p_arm[m, 1], p_arm[m, 2]
        wx, wy = ch * ax - sh * ay, sh * ax + ch * ay
        pts[m, 0] = cx + wx
        pts[m, 1] = cy + wy
        pts[m, 2] = cz + az
        for j in range(n):
            if j < m:
                zx, zy, zz = z_arm[j, 0], z_arm[j, 1], z_arm[j, 2]
                dx, dy, dz = ax - p_arm[j, 0], ay - p_arm[j, 1], az - p_arm[j, 2]
                jx = zy * dz - zz * dy
                jy = zz * dx - zx * dz
                jz = zx * dy - zy * dx
                jac[m, 0, j] = ch * jx - sh * jy
                jac[m, 1, j] = sh * jx + ch * jy
                jac[m, 2, j] = jz
            else:
                jac[m, 0, j] = 0.0
                jac[m, 1, j] = 0.0
                jac[m, 2, j] = 0.0
        # z x (Rz p) = (-wy, wx, 0), times [-k, k]
        jac[m, 0, n] = vcl_x + wy * k
        jac[m, 1, n] = vcl_y - wx * k
        jac[m, 2, n] = 0.0
        jac[m, 0, n + 1] = vcr_x - wy * k
        jac[m, 1, n + 1] = vcr_y + wx * k
        jac[m, 2, n + 1] = 0.0


@njit(cache=True)
def integrate_state(
    theta: NDArray[np.float64],
    wheels: NDArray[np.float64],
    pose: NDArray[np.float64],
    theta_dot: NDArray[np.float64],
    wheel_radius: float,
    half_track: float,
    dt: float,
) -> None:
    """One explicit Euler step of arm angles, wheel angles and platform pose, in place."""
    n = theta.shape[0]
    for i in range(n):
        theta[i] += dt * theta_dot[i]
    wl, wr_ = theta_dot[n], theta_dot[n + 1]
    wheels[0] += dt * wl
    wheels[1] += dt * wr_
    v = 0.5 * wheel_radius * (wl + wr_)
    heading = pose[2]
    pose[0] += dt * v * np.cos(heading)
    pose[1] += dt * v * np.sin(heading)
    pose[2] += dt * wheel_radius / (2.0 * half_track) * (wr_ - wl)


class KinematicsWorkspace:
    """Preallocated arrays and one compiled call per tick for a given :class:`WMRRM`."""

    def __init__(self, robot: WMRRM) -> None:
        self.robot = robot
        n = robot.n_arm
        self._a = np.ascontiguousarray(robot.dh.a)
        self._alpha = np.ascontiguousarray(robot.dh.alpha)
        self._d = np.ascontiguousarray(robot.dh.d)
        self._tool = np.ascontiguousarray(robot.tool)
        self._mount = np.ascontiguousarray(robot.mount)
        self._wr = float(robot.wheel_radius)
        self._b = float(robot.half_track)
        self._p_arm = np.zeros((n + 1, 3))
        self._z_arm = np.zeros((n + 1, 3))
        self.points = np.zeros((n + 1, 3))
        self.jacobians = np.zeros((n + 1, 3, n + 2))

    def update(self, theta: NDArray[np.float64], pose: NDArray[np.float64]) -> None:
        """Recompute :attr:`points` and :attr:`jacobians` (no checks, no allocation)."""
        whole_body_kinematics(
            self._a,
            self._alpha,
            self._d,
            self._tool,
            self._mount,
            self._wr,
            self._b,
            theta,
            pose,
            self._p_arm,
            self._z_arm,
            self.points,
            self.jacobians,
        )
