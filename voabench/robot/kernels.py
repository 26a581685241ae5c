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

from voabench.robot.chain import REVOLUTE, ChainCol


@njit(inline="always")
def mat3_mul(a: tuple, b: tuple) -> tuple:
    """The product ``a b`` of two 3x3 matrices, each a row-major 9-tuple."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (
        a00 * b00 + a01 * b10 + a02 * b20,
        a00 * b01 + a01 * b11 + a02 * b21,
        a00 * b02 + a01 * b12 + a02 * b22,
        a10 * b00 + a11 * b10 + a12 * b20,
        a10 * b01 + a11 * b11 + a12 * b21,
        a10 * b02 + a11 * b12 + a12 * b22,
        a20 * b00 + a21 * b10 + a22 * b20,
        a20 * b01 + a21 * b11 + a22 * b21,
        a20 * b02 + a21 * b12 + a22 * b22,
    )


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
    """Fill ``pts`` (n+1, 3) world link points and ``jac`` (n+1, 3, n + n_base) their Jacobians.

    ``chain`` is :meth:`voabench.robot.chain.Chain.packed` (one row per joint, columns
    :class:`~voabench.robot.chain.ChainCol`), ``tool`` the end-effector point in the last joint
    frame. Point ``i < n`` is the origin of joint ``i``'s frame after its motion, point ``n``
    the end effector. ``p_arm`` and ``z_arm`` are (n+1, 3) scratch arrays (arm-frame points
    and joint axes). ``jac``'s width says the base (:data:`voabench.robot.model.BASE_RATES`):
    n + 2 a differential drive (``wheel_radius``, ``half_track`` used), n + 3 an
    omnidirectional base, n a fixed one.
    """
    n = chain.shape[0]
    # the joint frame's rotation in the arm frame, row-major
    r = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    px, py, pz = 0.0, 0.0, 0.0
    for i in range(n):
        row = chain[i]
        # fixed placement [M | t] in the previous joint frame
        o = ChainCol.T
        tx, ty, tz = row[o], row[o + 1], row[o + 2]
        px += r[0] * tx + r[1] * ty + r[2] * tz
        py += r[3] * tx + r[4] * ty + r[5] * tz
        pz += r[6] * tx + r[7] * ty + r[8] * tz
        o = ChainCol.ROT
        placement = (
            row[o],
            row[o + 1],
            row[o + 2],
            row[o + 3],
            row[o + 4],
            row[o + 5],
            row[o + 6],
            row[o + 7],
            row[o + 8],
        )
        r = mat3_mul(r, placement)
        o = ChainCol.AXIS
        ax, ay, az = row[o], row[o + 1], row[o + 2]
        wx = r[0] * ax + r[1] * ay + r[2] * az
        wy = r[3] * ax + r[4] * ay + r[5] * az
        wz = r[6] * ax + r[7] * ay + r[8] * az
        z_arm[i, 0], z_arm[i, 1], z_arm[i, 2] = wx, wy, wz
        q = theta[i]
        if row[ChainCol.KIND] == REVOLUTE:
            # Rot(a, q) = c I + s [a]x + (1 - c) a a^T
            c, s = np.cos(q), np.sin(q)
            v = 1.0 - c
            motion = (
                c + v * ax * ax,
                -s * az + v * ax * ay,
                s * ay + v * ax * az,
                s * az + v * ay * ax,
                c + v * ay * ay,
                -s * ax + v * ay * az,
                -s * ay + v * az * ax,
                s * ax + v * az * ay,
                c + v * az * az,
            )
            r = mat3_mul(r, motion)
        else:
            px += q * wx
            py += q * wy
            pz += q * wz
        p_arm[i, 0] = px
        p_arm[i, 1] = py
        p_arm[i, 2] = pz
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    p_arm[n, 0] = px + r00 * tool[0] + r01 * tool[1] + r02 * tool[2]
    p_arm[n, 1] = py + r10 * tool[0] + r11 * tool[1] + r12 * tool[2]
    p_arm[n, 2] = pz + r20 * tool[0] + r21 * tool[1] + r22 * tool[2]

    ch, sh = np.cos(pose[2]), np.sin(pose[2])
    cx = pose[0] + ch * mount[0] - sh * mount[1]
    cy = pose[1] + sh * mount[0] + ch * mount[1]
    cz = mount[2]
    n_base = jac.shape[2] - n
    # the mount's offset from P_o in W (an omnidirectional base turns points about P_o)
    mx, my = ch * mount[0] - sh * mount[1], sh * mount[0] + ch * mount[1]
    k = wheel_radius / (2.0 * half_track) if n_base == 2 else 0.0
    half = wheel_radius / 2.0 if n_base == 2 else 0.0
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
            if chain[j, ChainCol.KIND] != REVOLUTE and j <= m:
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
        if n_base == 2:
            # z x (Rz p) = (-wy, wx, 0), times [-k, k]
            jac[m, 0, n] = vcl_x + wy * k
            jac[m, 1, n] = vcl_y - wx * k
            jac[m, 2, n] = 0.0
            jac[m, 0, n + 1] = vcr_x - wy * k
            jac[m, 1, n + 1] = vcr_y + wx * k
            jac[m, 2, n + 1] = 0.0
        elif n_base == 3:
            # v_x, v_y along the platform's axes; omega: z x (point - P_o)
            jac[m, 0, n], jac[m, 1, n], jac[m, 2, n] = ch, sh, 0.0
            jac[m, 0, n + 1], jac[m, 1, n + 1], jac[m, 2, n + 1] = -sh, ch, 0.0
            jac[m, 0, n + 2] = -(my + wy)
            jac[m, 1, n + 2] = mx + wx
            jac[m, 2, n + 2] = 0.0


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
    """One explicit Euler step of arm angles, wheel angles and platform pose, in place.

    ``theta_dot``'s length says the base, as in :func:`whole_body_kinematics`: a differential
    drive's wheels turn and move the pose (eq. 3); an omnidirectional base's ``v_x, v_y``
    (platform frame) and ``omega`` move the pose; a fixed base stays.
    """
    n = theta.shape[0]
    for i in range(n):
        theta[i] += dt * theta_dot[i]
    n_base = theta_dot.shape[0] - n
    if n_base == 3:
        vx, vy = theta_dot[n], theta_dot[n + 1]
        heading = pose[2]
        c, s = np.cos(heading), np.sin(heading)
        pose[0] += dt * (c * vx - s * vy)
        pose[1] += dt * (s * vx + c * vy)
        pose[2] += dt * theta_dot[n + 2]
        return
    if n_base != 2:
        return
    wl, wr_ = theta_dot[n], theta_dot[n + 1]
    wheels[0] += dt * wl
    wheels[1] += dt * wr_
    v = 0.5 * wheel_radius * (wl + wr_)
    heading = pose[2]
    pose[0] += dt * v * np.cos(heading)
    pose[1] += dt * v * np.sin(heading)
    pose[2] += dt * wheel_radius / (2.0 * half_track) * (wr_ - wl)


@njit(cache=True, fastmath=False)
def tool_frame(
    chain: NDArray[np.float64],
    tool_rot: NDArray[np.float64],
    wheel_radius: float,
    half_track: float,
    theta: NDArray[np.float64],
    pose: NDArray[np.float64],
    rot: NDArray[np.float64],
    jw: NDArray[np.float64],
) -> None:
    """Fill ``rot`` (9,) with the tool frame's world rotation (row-major) and ``jw`` (3, n +
    n_base) with its world-frame angular Jacobian (``omega = jw theta_dot``).

    ``tool_rot`` is the rotation of the end-effector frame in the last joint frame, row-major
    (:attr:`voabench.robot.chain.Chain.tool`). The tool frame is ``Rz(heading) R_C(theta)
    tool_rot``, ``R_C`` the last joint frame in the arm base frame C. A revolute joint turns
    the tool about its axis in W, a prismatic one does not turn it; a differential drive turns
    it about z at ``w_r / 2b (phidot_r - phidot_l)`` (eq. 3), an omnidirectional base at
    ``omega``; ``jw``'s width says the base as in :func:`whole_body_kinematics`.
    """
    n = chain.shape[0]
    ch, sh = np.cos(pose[2]), np.sin(pose[2])
    r = (ch, -sh, 0.0, sh, ch, 0.0, 0.0, 0.0, 1.0)
    for i in range(n):
        row = chain[i]
        o = ChainCol.ROT
        placement = (
            row[o],
            row[o + 1],
            row[o + 2],
            row[o + 3],
            row[o + 4],
            row[o + 5],
            row[o + 6],
            row[o + 7],
            row[o + 8],
        )
        r = mat3_mul(r, placement)
        o = ChainCol.AXIS
        ax, ay, az = row[o], row[o + 1], row[o + 2]
        if row[ChainCol.KIND] == REVOLUTE:
            jw[0, i] = r[0] * ax + r[1] * ay + r[2] * az
            jw[1, i] = r[3] * ax + r[4] * ay + r[5] * az
            jw[2, i] = r[6] * ax + r[7] * ay + r[8] * az
            c, s = np.cos(theta[i]), np.sin(theta[i])
            v = 1.0 - c
            motion = (
                c + v * ax * ax,
                -s * az + v * ax * ay,
                s * ay + v * ax * az,
                s * az + v * ay * ax,
                c + v * ay * ay,
                -s * ax + v * ay * az,
                -s * ay + v * az * ax,
                s * ax + v * az * ay,
                c + v * az * az,
            )
            r = mat3_mul(r, motion)
        else:
            jw[0, i], jw[1, i], jw[2, i] = 0.0, 0.0, 0.0
    t = (
        tool_rot[0],
        tool_rot[1],
        tool_rot[2],
        tool_rot[3],
        tool_rot[4],
        tool_rot[5],
        tool_rot[6],
        tool_rot[7],
        tool_rot[8],
    )
    r = mat3_mul(r, t)
    for k in range(9):
        rot[k] = r[k]
    n_base = jw.shape[1] - n
    for j in range(n, n + n_base):
        jw[0, j], jw[1, j], jw[2, j] = 0.0, 0.0, 0.0
    if n_base == 2:
        k = wheel_radius / (2.0 * half_track)
        jw[2, n], jw[2, n + 1] = -k, k
    elif n_base == 3:
        jw[2, n + 2] = 1.0


@njit(inline="always")
def mat3_mul_t(a: tuple, b: tuple) -> tuple:
    """The product ``a b^T`` of two 3x3 matrices, each a row-major 9-tuple."""
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return mat3_mul(a, (b00, b10, b20, b01, b11, b21, b02, b12, b22))


@njit(cache=True)
def rotation_log(r: tuple) -> tuple[float, float, float]:
    """The rotation vector ``log(R)`` (axis times angle in [0, pi]) of a row-major 9-tuple.

    Near ``pi`` the antisymmetric part vanishes, so the axis is read from the symmetric part
    there (``R + R^T = 2 cos(a) I + 2 (1 - cos(a)) u u^T``), its sign from the antisymmetric
    part.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01
    s = 0.5 * np.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    angle = np.arctan2(s, c)
    if c > -0.9:
        # angle / sin(angle), 1 at angle 0 (s = 0 exactly only there on this branch)
        f = 0.5 * (angle / s if s > 0.0 else 1.0)
        return f * vx, f * vy, f * vz
    d0, d1, d2 = r00 - c, r11 - c, r22 - c  # (1 - c) u_i^2
    if d0 >= d1 and d0 >= d2:
        ux, uy, uz = d0, 0.5 * (r01 + r10), 0.5 * (r02 + r20)
    elif d1 >= d2:
        ux, uy, uz = 0.5 * (r01 + r10), d1, 0.5 * (r12 + r21)
    else:
        ux, uy, uz = 0.5 * (r02 + r20), 0.5 * (r12 + r21), d2
    norm = np.sqrt(ux * ux + uy * uy + uz * uz)
    if ux * vx + uy * vy + uz * vz < 0.0:
        norm = -norm
    return angle * ux / norm, angle * uy / norm, angle * uz / norm


@njit(cache=True)
def rotation_angle(r: tuple) -> float:
    """The angle in [0, pi] of a rotation, a row-major 9-tuple (``atan2``: exact near 0)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    vx, vy, vz = r21 - r12, r02 - r20, r10 - r01
    s = 0.5 * np.sqrt(vx * vx + vy * vy + vz * vz)
    return np.arctan2(s, 0.5 * (r00 + r11 + r22 - 1.0))
