"""The orientation half of a full-pose task: the tool's desired rotation R_d(t) and rate omega_d(t).

``task: {orientation: none | hold | follow}`` (docs/design.md, section 4):

- ``none``: the position task alone (3 equality rows, the paper's);
- ``hold``: ``R_d(t) = R(0)``, the tool's orientation at the start, ``omega_d = 0``;
- ``follow``: the rotations the path gives (:meth:`Path.rotation`: a waypoints path with
  ``rotations``), or else the path's own frame ``F(t) = [tangent, normal, binormal]`` carrying
  the tool's starting orientation along: ``R_d(t) = F(t) F(0)^T R(0)`` (the tool keeps, in the
  path's frame, the orientation it starts with), ``omega_d`` the frame's rate.

Rotations are world-frame matrices; ``omega_d`` is in the world frame, as the angular Jacobian.
The frame is Frenet's, from the path's velocity and acceleration (``Path.acceleration``; finite
differences of the velocity for a path that has no analytic one) and, for its rate, the
central difference of the acceleration (the jerk). The normal keeps its sign from tick to tick
(the Frenet normal flips at an inflection point: the flip is undone, which leaves the frame
continuous where the curvature crosses zero). Where the frame is undefined (the path at rest,
or straight: no normal) the last defined frame is held (the first defined one before it), with
``omega_d = 0``; a path with no defined frame anywhere (a straight line) gives ``hold``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from voabench._support.checks import positive
from voabench.tasks.base import Path

OrientationMode = Literal["none", "hold", "follow"]
#: the ``task.orientation`` values
ORIENTATION_MODES: tuple[str, ...] = ("none", "hold", "follow")

#: the default ``task.orientation_tolerance`` [rad] (the issue's: a tenth of a degree, 1 mm at
#: the end of a 1 m lever, as the position's 1e-3 m)
ORIENTATION_TOLERANCE = 1e-3
#: the default ``task.orientation_weight`` [m/rad]: a rad/s of rate error weighs as a m/s of
#: velocity error (mink's and Pink's frame tasks with equal position and orientation costs)
ORIENTATION_WEIGHT = 1.0

#: speed below which the path is at rest (no tangent) [m/s]
REST_SPEED = 1e-9
#: normal acceleration below which the path is straight (no normal) [m/s^2]
STRAIGHT_ACCELERATION = 1e-9
#: time step of the central difference giving the jerk [s]
JERK_STEP = 1e-5


@dataclass(frozen=True)
class OrientationTask:
    """The orientation rows of a task.

    Attributes:
        mode: ``hold`` or ``follow`` (``none`` has no orientation task).
        weight: w, scaling the three angular rows of the equality (see docs/design.md).
        gain: k_o of the feedback ``omega_d + k_o log(R_d R^T)`` [1/s].
        tolerance: the largest orientation error of a successful run [rad].
    """

    mode: OrientationMode
    weight: float = ORIENTATION_WEIGHT
    gain: float = 5.0
    tolerance: float = ORIENTATION_TOLERANCE

    def __post_init__(self) -> None:
        if self.mode not in ("hold", "follow"):
            raise ValueError(f"orientation: must be hold or follow, got {self.mode!r}")
        positive("orientation_weight", self.weight)
        positive("orientation_tolerance", self.tolerance)
        if not np.isfinite(self.gain) or self.gain < 0:
            raise ValueError(f"orientation_gain: must be a finite number >= 0, got {self.gain!r}")

    def targets(
        self, path: Path, times: NDArray[np.float64], start: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``R_d`` (T, 3, 3) and ``omega_d`` (T, 3) at ``times``; ``start`` is the tool's
        world rotation at t = 0."""
        t = np.asarray(times, dtype=float)
        r0 = np.asarray(start, dtype=float)
        if self.mode == "hold":
            return np.broadcast_to(r0, (t.size, 3, 3)).copy(), np.zeros((t.size, 3))
        given = path.rotation(t)
        if given is not None:
            rot, omega = given
            return np.asarray(rot, dtype=float), np.asarray(omega, dtype=float)
        # F(0) from the same sequence, so that it has the sign and fill of the frames after it
        frames, omega = path_frames(path, np.concatenate([[0.0], t]))
        return frames[1:] @ (frames[0].T @ r0), omega[1:]


def _unit(v: NDArray[np.float64], norm: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / norm[:, None]


def path_frames(
    path: Path, times: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The path's frames ``[tangent, normal, binormal]`` as columns (T, 3, 3) and their world
    rates (T, 3) at ``times`` (the module docstring says how undefined frames are filled).

    The rate is the Darboux vector ``|v| (tau T + kappa B)``: with ``c = v x a``,
    ``kappa |v| = |c| / |v|^2`` and ``tau |v| = |v| (c . j) / |c|^2``.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    v = np.asarray(path.velocity(t), dtype=float).reshape(-1, 3)
    a = np.asarray(path.acceleration(t), dtype=float).reshape(-1, 3)
    h = JERK_STEP
    jerk = (
        np.asarray(path.acceleration(t + h), dtype=float).reshape(-1, 3)
        - np.asarray(path.acceleration(t - h), dtype=float).reshape(-1, 3)
    ) / (2.0 * h)
    speed = np.linalg.norm(v, axis=1)
    c = np.cross(v, a)
    cn = np.linalg.norm(c, axis=1)
    defined = (speed > REST_SPEED) & (cn > STRAIGHT_ACCELERATION * speed)
    tangent = _unit(v, speed)
    binormal = _unit(c, cn)
    normal = np.cross(binormal, tangent)
    frames = np.stack([tangent, normal, binormal], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        omega = (speed * np.einsum("ij,ij->i", c, jerk) / cn**2)[:, None] * tangent + (
            cn / speed**2
        )[:, None] * binormal
    if not defined.any():
        return np.broadcast_to(np.eye(3), (t.size, 3, 3)).copy(), np.zeros((t.size, 3))
    idx = np.flatnonzero(defined)
    # the nearest defined frame at or before each time (the first one before it)
    held = np.maximum.accumulate(np.where(defined, np.arange(t.size), -1))
    held[held < 0] = idx[0]
    frames = frames[held]
    # undo the normal's flips between consecutive defined frames
    nrm = frames[:, :, 1]
    flip = np.einsum("ij,ij->i", nrm[1:], nrm[:-1]) < 0.0
    sign = np.concatenate([[1.0], np.cumprod(np.where(flip, -1.0, 1.0))])
    frames[:, :, 1:] *= sign[:, None, None]
    omega = np.where(defined[:, None], omega, 0.0)
    return frames, omega
