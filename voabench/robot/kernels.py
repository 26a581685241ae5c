"""Compiled whole-body kinematics for the control-loop hot path.

Same mathematics as :mod:`voabench.robot.model`, written for numba: scalars and caller-owned
output arrays, no allocation per call; the problem builder owns the arrays (its tick state).
Compiled code is cached on disk (``cache=True``), so only the first process
on a machine pays the compile time.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


@njit(cache=True, fastmath=False)
def whole_body_kinematics(
    chain: NDArray[np.float64],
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
    """Fill ``pts`` (n+1, 3) world link points and ``jac`` (n+1, 3, n+2) their Jacobians.

    ``chain`` is :meth:`voabench.robot.chain.Chain.packed` (one row per joint), ``tool`` the
    end-effector point in the last joint frame. Point ``i < n`` is the origin of joint ``i``'s
    frame after its motion, point ``n`` the end effector. ``p_arm`` and ``z_arm`` are (n+1, 3)
    scratch arrays (arm-frame points and joint axes).
    """
    n = chain.shape[0]
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(n):
        row = chain[i]
        # fixed placement [M | t] in the previous joint frame
        tx, ty, tz = row[9], row[10], row[11]
        px += r00 * tx + r01 * ty + r02 * tz
        py += r10 * tx + r11 * ty + r12 * tz
        pz += r20 * tx + r21 * ty + r22 * tz
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = (
            row[0],
            row[1],
            row[2],
            row[3],
            row[4],
            row[5],
            row[6],
            row[7],
            row[8],
        )
        n00 = r00 * m00 + r01 * m10 + r02 * m20
        n01 = r00 * m01 + r01 * m11 + r02 * m21
        n02 = r00 * m02 + r01 * m12 + r02 * m22
        n10 = r10 * m00 + r11 * m10 + r12 * m20
        n11 = r10 * m01 + r11 * m11 + r12 * m21
        n12 = r10 * m02 + r11 * m12 + r12 * m22
        n20 = r20 * m00 + r21 * m10 + r22 * m20
        n21 = r20 * m01 + r21 * m11 + r22 * m21
        n22 = r20 * m02 + r21 * m12 + r22 * m22
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = n00, n01, n02, n10, n11, n12, n20, n21, n22
        ax, ay, az = row[12], row[13], row[14]
        wx = r00 * ax + r01 * ay + r02 * az
        wy = r10 * ax + r11 * ay + r12 * az
        wz = r20 * ax + r21 * ay + r22 * az
        z_arm[i, 0], z_arm[i, 1], z_arm[i, 2] = wx, wy, wz
        q = theta[i]
        if row[15] == 0.0:
            # Rot(a, q) = c I + s [a]x + (1 - c) a a^T
            c, s = np.cos(q), np.sin(q)
            v = 1.0 - c
            l00, l01, l02 = c + v * ax * ax, -s * az + v * ax * ay, s * ay + v * ax * az
            l10, l11, l12 = s * az + v * ay * ax, c + v * ay * ay, -s * ax + v * ay * az
            l20, l21, l22 = -s * ay + v * az * ax, s * ax + v * az * ay, c + v * az * az
            n00 = r00 * l00 + r01 * l10 + r02 * l20
            n01 = r00 * l01 + r01 * l11 + r02 * l21
            n02 = r00 * l02 + r01 * l12 + r02 * l22
            n10 = r10 * l00 + r11 * l10 + r12 * l20
            n11 = r10 * l01 + r11 * l11 + r12 * l21
            n12 = r10 * l02 + r11 * l12 + r12 * l22
            n20 = r20 * l00 + r21 * l10 + r22 * l20
            n21 = r20 * l01 + r21 * l11 + r22 * l21
            n22 = r20 * l02 + r21 * l12 + r22 * l22
            r00, r01, r02 = n00, n01, n02
            r10, r11, r12 = n10, n11, n12
            r20, r21, r22 = n20, n21, n22
        else:
            px += q * wx
            py += q * wy
            pz += q * wz
        p_arm[i, 0] = px
        p_arm[i, 1] = py
        p_arm[i, 2] = pz
    p_arm[n, 0] = px + r00 * tool[0] + r01 * tool[1] + r02 * tool[2]
    p_arm[n, 1] = py + r10 * tool[0] + r11 * tool[1] + r12 * tool[2]
    p_arm[n, 2] = pz + r20 * tool[0] + r21 * tool[1] + r22 * tool[2]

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
            zx, zy, zz = z_arm[j, 0], z_arm[j, 1], z_arm[j, 2]
            if chain[j, 15] != 0.0 and j <= m:
                # prismatic: every point from its own child frame on moves along the axis
                jx, jy, jz = zx, zy, zz
            elif j < m:
                dx, dy, dz = ax - p_arm[j, 0], ay - p_arm[j, 1], az - p_arm[j, 2]
                jx = zy * dz - zz * dy
                jy = zz * dx - zx * dz
                jz = zx * dy - zy * dx
            else:
                jx, jy, jz = 0.0, 0.0, 0.0
            jac[m, 0, j] = ch * jx - sh * jy
            jac[m, 1, j] = sh * jx + ch * jy
            jac[m, 2, j] = jz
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
