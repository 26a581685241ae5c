"""Serial chains as joint placements and axes: the one description the kinematics kernel reads.

Joint ``i`` (0-based) sits at a fixed placement ``M_i = [R_i | t_i]`` in the frame of joint
``i - 1`` (joint 0: in the arm's base frame C) and moves about (revolute) or along (prismatic)
a unit ``axis_i`` given in its own frame, so the chain's frames compose as

    T_i = T_{i-1} M_i X_i(q_i),    X_i = Rot(axis_i, q_i)  or  Trans(q_i axis_i),

the convention of URDF and pinocchio (placement, then joint motion). The end-effector frame
sits at the fixed placement ``tool`` in the last joint's frame. Fixed joints never appear:
whatever lies between two moving joints is folded into the next placement.

A classic D-H table is one way to write such a chain (:meth:`Chain.from_dh`), a URDF another
(:mod:`voabench.robot.urdf`). The kinematics see only the arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from voabench._support.checks import finite_vector
from voabench.robot.dh import DHTable

REVOLUTE, PRISMATIC = 0, 1


class ChainCol(IntEnum):
    """Where each part of a joint's row in :meth:`Chain.packed` starts."""

    ROT = 0  # R_i, row-major (9)
    T = 9  # t_i (3)
    AXIS = 12  # axis_i (3)
    KIND = 15  # REVOLUTE or PRISMATIC (1)


#: Width of one joint's row in :meth:`Chain.packed`.
PACKED_WIDTH = ChainCol.KIND + 1


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain of revolute and prismatic joints.

    Attributes:
        rotations: ``(n, 3, 3)`` rotation of each joint's placement in the previous joint frame.
        translations: ``(n, 3)`` translation of each placement [m].
        axes: ``(n, 3)`` unit joint axes, each in its own joint frame.
        kinds: ``(n,)`` :data:`REVOLUTE` or :data:`PRISMATIC`.
        tool: ``(3, 4)`` placement ``[R | t]`` of the end-effector frame in the last joint frame.
        joint_names: one label per joint.
    """

    rotations: NDArray[np.float64]
    translations: NDArray[np.float64]
    axes: NDArray[np.float64]
    kinds: NDArray[np.int64]
    tool: NDArray[np.float64] = field(
        default_factory=lambda: np.hstack([np.eye(3), np.zeros((3, 1))])
    )
    joint_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        rot = np.array(self.rotations, dtype=float)
        if rot.ndim != 3 or rot.shape[1:] != (3, 3) or rot.shape[0] == 0:
            raise ValueError(f"chain: rotations must have shape (n, 3, 3), got {rot.shape}")
        n = rot.shape[0]
        trans = np.array(self.translations, dtype=float)
        axes = np.array(self.axes, dtype=float)
        kinds = np.array(self.kinds, dtype=np.int64)
        tool = np.array(self.tool, dtype=float)
        for name, arr, shape in (
            ("translations", trans, (n, 3)),
            ("axes", axes, (n, 3)),
            ("kinds", kinds, (n,)),
            ("tool", tool, (3, 4)),
        ):
            if arr.shape != shape:
                raise ValueError(f"chain: {name} must have shape {shape}, got {arr.shape}")
        for name, arr in (
            ("rotations", rot),
            ("translations", trans),
            ("axes", axes),
            ("tool", tool),
        ):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"chain: {name} must be finite")
        for name, r in [*(("rotations", r) for r in rot), ("tool", tool[:, :3])]:
            if np.max(np.abs(r @ r.T - np.eye(3))) > 1e-9 or np.linalg.det(r) < 0:
                raise ValueError(f"chain: {name} must hold proper rotations")
        if np.max(np.abs(np.linalg.norm(axes, axis=1) - 1.0)) > 1e-9:
            raise ValueError(f"chain: axes must be unit vectors, got {axes.tolist()}")
        if not np.all(np.isin(kinds, (REVOLUTE, PRISMATIC))):
            raise ValueError(
                f"chain: kinds must be {REVOLUTE} (revolute) or {PRISMATIC}, got {kinds}"
            )
        names = tuple(self.joint_names) or tuple(f"joint_{i + 1}" for i in range(n))
        if len(names) != n:
            raise ValueError(f"chain: {n} joint names needed, got {len(names)}")
        for name, arr in (
            ("rotations", rot),
            ("translations", trans),
            ("axes", axes),
            ("kinds", kinds),
            ("tool", tool),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "joint_names", names)

    @classmethod
    def from_dh(cls, dh: DHTable) -> Chain:
        """The chain of a classic D-H table: every joint revolute about its frame's z axis.

        ``A_i = Rz(theta_i) F_i`` with ``F_i = Tz(d_i) Tx(a_i) Rx(alpha_i)``, so joint ``i``'s
        placement is ``F_{i-1}`` (the identity for the first joint) and the end-effector frame
        (D-H frame n) sits at ``F_n`` in the last joint frame.
        """
        n = dh.n
        f = [_dh_fixed(dh.a[i], dh.alpha[i], dh.d[i]) for i in range(n)]
        place = [np.hstack([np.eye(3), np.zeros((3, 1))]), *f[:-1]]
        return cls(
            rotations=np.stack([p[:, :3] for p in place]),
            translations=np.stack([p[:, 3] for p in place]),
            axes=np.tile([0.0, 0.0, 1.0], (n, 1)),
            kinds=np.full(n, REVOLUTE),
            tool=f[-1],
            joint_names=tuple(f"joint_{i + 1}" for i in range(n)),
        )

    @property
    def n(self) -> int:
        return int(self.kinds.shape[0])

    def tool_point(self, point: ArrayLike) -> NDArray[np.float64]:
        """A point given in the end-effector frame, expressed in the last joint frame."""
        p = finite_vector("tool", point, 3)
        return self.tool[:, :3] @ p + self.tool[:, 3]

    def packed(self) -> NDArray[np.float64]:
        """``(n, 16)`` rows ``[R_i (row-major), t_i, axis_i, kind_i]`` for the compiled kernel."""
        out = np.empty((self.n, PACKED_WIDTH))
        out[:, ChainCol.ROT : ChainCol.ROT + 9] = self.rotations.reshape(self.n, 9)
        out[:, ChainCol.T : ChainCol.T + 3] = self.translations
        out[:, ChainCol.AXIS : ChainCol.AXIS + 3] = self.axes
        out[:, ChainCol.KIND] = self.kinds
        return out

    def frames(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Joint frames after their motion ``(n, 4, 4)`` and the end-effector frame ``(4, 4)``.

        Everything in the chain's base frame.
        """
        q = finite_vector("q", q, self.n)
        out = np.empty((self.n, 4, 4))
        t = np.eye(4)
        for i in range(self.n):
            m = np.eye(4)
            m[:3, :3], m[:3, 3] = self.rotations[i], self.translations[i]
            t = t @ m @ joint_motion(self.axes[i], int(self.kinds[i]), q[i])
            out[i] = t
        tool = np.eye(4)
        tool[:3, :] = self.tool
        return out, t @ tool

    def origins(self, q: ArrayLike, point: ArrayLike) -> NDArray[np.float64]:
        """Joint frame origins after their motion, then ``point`` (given in the last joint
        frame, :meth:`tool_point`), for many configurations at once: ``q`` ``(F, n)`` gives
        ``(F, n + 1, 3)``, as :meth:`frames` gives them one configuration at a time (the
        replay's frames, in one pass per joint)."""
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.n or not np.isfinite(q).all():
            raise ValueError(f"q: expected finite ({len(q)}, {self.n}) configurations")
        f = q.shape[0]
        out = np.empty((f, self.n + 1, 3))
        rot = np.broadcast_to(np.eye(3), (f, 3, 3))
        pos = np.zeros((f, 3))
        for i in range(self.n):
            pos = pos + rot @ self.translations[i]
            rot = rot @ self.rotations[i]
            a = self.axes[i]
            if int(self.kinds[i]) == PRISMATIC:
                pos = pos + (rot @ a) * q[:, i, None]
            else:
                c, s = np.cos(q[:, i])[:, None, None], np.sin(q[:, i])[:, None, None]
                k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
                rot = rot @ (c * np.eye(3) + s * k + (1.0 - c) * np.outer(a, a))
            out[:, i] = pos
        out[:, self.n] = pos + rot @ finite_vector("point", point, 3)
        return out


def joint_motion(axis: ArrayLike, kind: int, q: float) -> NDArray[np.float64]:
    """The 4x4 motion of one joint: rotation about ``axis`` by q, or translation q along it."""
    a = np.asarray(axis, dtype=float)
    out = np.eye(4)
    if kind == PRISMATIC:
        out[:3, 3] = q * a
        return out
    c, s = np.cos(q), np.sin(q)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    out[:3, :3] = c * np.eye(3) + s * k + (1.0 - c) * np.outer(a, a)
    return out


def _dh_fixed(a: float, alpha: float, d: float) -> NDArray[np.float64]:
    """``Tz(d) Tx(a) Rx(alpha)`` as a ``(3, 4)`` placement."""
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d]])
