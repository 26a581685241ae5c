"""Scene geometry of a replay: link radii, obstacle tracks, the platform outline, cloud points."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from voabench.obstacles.distance import link_obstacle
from voabench.obstacles.rider import RIDERS

# Drawing only (no computation uses them; the paper gives no chassis size): the footprint is a
# rectangle 0.6 m long, a compact powered wheelchair, spanning the drive wheels plus 5 cm a side,
# from 0.2 m behind the axle to 0.4 m ahead of it (the arm is mounted ahead of the axle).
FOOTPRINT_BACK, FOOTPRINT_FRONT, FOOTPRINT_SIDE_MARGIN = 0.2, 0.4, 0.05
# A fixed base is drawn as a square plate 0.2 m wide around P_o (a bench-top arm's foot), an
# omnidirectional one as the wheelchair's rectangle 0.6 m square (drawing only).
FIXED_BASE_PLATE = 0.1


def cloud_nearest(
    a: NDArray[np.float64], b: NDArray[np.float64], cloud: NDArray[np.float64], reach: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``(C, O, |C - O|)``: the cloud point ``O`` nearest the segment ``a -> b`` and ``C`` on the
    segment nearest it, among the points within ``reach`` of the segment's bounding box
    (``inf`` distance if none)."""
    lo, hi = np.minimum(a, b) - reach, np.maximum(a, b) + reach
    near = cloud[np.all((cloud >= lo) & (cloud <= hi), axis=1)]
    if not len(near):
        return a.copy(), a.copy(), math.inf
    seg = b - a
    ll = float(seg @ seg)
    s = np.clip((near - a) @ seg / ll, 0.0, 1.0) if ll > 0 else np.zeros(len(near))
    c = a + s[:, None] * seg
    d = np.linalg.norm(near - c, axis=1)
    i = int(np.argmin(d))
    return c[i], near[i].copy(), float(d[i])


def vulnerable_links(scenario: Any, n_arm: int) -> list[int]:
    """The 1-based arm segments the avoidance watches (``links: all`` or those listed)."""
    return (
        list(range(1, n_arm + 1)) if scenario.links == "all" else [int(k) for k in scenario.links]
    )


def link_radii(robot: Any, scenario: Any) -> NDArray[np.float64]:
    """Capsule radius of each arm segment as the avoidance used it: the config's
    ``avoidance.link_radius`` (a number, or ``robot`` for the model's collision radii); 0 (a bare
    segment, the paper's links) where neither gives one."""
    value = getattr(scenario.avoidance, "link_radius", 0.0)
    if value == "robot":
        value = getattr(robot, "link_radii", None)
        if value is None:
            value = getattr(robot, "collision_radii", None)
    radii = np.broadcast_to(np.asarray(0.0 if value is None else value, dtype=float), robot.n_arm)
    return np.nan_to_num(radii.astype(float), nan=0.0)


@dataclass(frozen=True)
class ObstacleTrack:
    """A scenario's listed obstacles over the frames (see :class:`RunReplay`)."""

    centres: NDArray[np.float64]
    radii: NDArray[np.float64]
    kinds: tuple[str, ...]
    extra: NDArray[np.float64]
    codes: NDArray[np.int64]
    cloud: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    cloud_radius: float = 0.0
    #: per obstacle: attached to the platform (its ``local`` geometry in the platform frame)
    attached: tuple[bool, ...] = ()
    local: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 7)))

    def attached_nearest(
        self, k: int, pose: NDArray[np.float64], a: NDArray, b: NDArray, extended: bool
    ) -> tuple[NDArray, NDArray, float]:
        """``(C, O, core distance)`` of link ``a -> b`` and attached body ``k`` at ``pose``,
        measured in the platform frame as the control loop measures it."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        origin = np.array([pose[0], pose[1], 0.0])
        out = np.zeros(7)
        core = link_obstacle(
            rot.T @ (a - origin), rot.T @ (b - origin), int(self.codes[k]), self.local[k],
            extended, out,
        )  # fmt: skip
        return a + out[0] * (b - a), origin + rot @ out[4:7], core

    def packed(self, frame: int, k: int) -> NDArray[np.float64]:
        """``[x, y, z, radius, x1, y1, z1]`` of obstacle ``k`` at ``frame``, the compiled
        distances' row (a capsule's second end moves with its first)."""
        g = np.zeros(7)
        g[0:3] = self.centres[frame, k]
        g[3] = self.radii[k]
        g[4:7] = self.extra[k] + (self.centres[frame, k] if self.kinds[k] == "capsule" else 0.0)
        return g


def obstacle_track(
    scenario: Any, t: NDArray[np.float64], pose: NDArray[np.float64] | None = None
) -> ObstacleTrack:
    """The scenario's listed obstacles (and its rider's bodies) at times ``t``: shapes from the
    config, moving ones placed by their motion (sampled analytically, as the control loop
    samples them), attached ones by the platform's ``pose`` at each time. An attached capsule
    or box is drawn with the first frame's heading (the drawn boxes are axis-aligned: a
    rotated box is drawn as its bounding box)."""
    shapes = [o.to_shape() for o in scenario.obstacles]
    rider = getattr(scenario, "rider", None)
    if rider is not None:
        shapes += list(RIDERS[rider]())
    centres = np.zeros((len(t), len(shapes), 3))
    extra = np.zeros((len(shapes), 3))
    attached = tuple(s.frame == "platform" for s in shapes)
    for k, shape in enumerate(shapes):
        if attached[k] and pose is not None:
            c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
            x, y, z = shape.position
            centres[:, k] = np.column_stack([pose[:, 0] + c * x - s * y,
                                             pose[:, 1] + s * x + c * y,
                                             np.full(len(pose), z)])  # fmt: skip
            rot = np.array([[c[0], -s[0], 0.0], [s[0], c[0], 0.0], [0.0, 0.0, 1.0]])
            if shape.kind == "capsule":
                extra[k] = rot @ (shape.end - shape.position)
            elif shape.kind == "box":
                extra[k] = np.abs(rot) @ shape.half_extents
            continue
        if shape.motion is None:
            centres[:, k] = shape.position
        else:
            centres[:, k] = shape.motion.sample(t, shape.position)[0]
        if shape.kind == "capsule":
            extra[k] = shape.end - shape.position
        elif shape.kind == "box":
            extra[k] = shape.half_extents
    cloud = getattr(scenario, "point_cloud", None)
    return ObstacleTrack(
        centres,
        np.array([s.radius for s in shapes], dtype=float),
        tuple(s.kind for s in shapes),
        extra,
        np.array([s.code for s in shapes], dtype=np.int64),
        np.zeros((0, 3)) if cloud is None else np.asarray(cloud.points(), dtype=float),
        0.0 if cloud is None else float(cloud.radius),
        attached,
        np.array([sh.packed() for sh in shapes], dtype=float).reshape(-1, 7),
    )


def platform_outline(robot: Any, pose: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Floor outline ``(n, 5, 3)`` (closed) and drive wheels ``(n, 2, 2, 3)`` at each pose (a
    base without drive wheels has them as points at ``P_o``; a fixed one, a base plate)."""
    back, front = FOOTPRINT_BACK, FOOTPRINT_FRONT
    if getattr(robot, "base", "differential") == "differential":
        b, w_r = float(robot.half_track), float(robot.wheel_radius)
    else:
        b, w_r = 0.0, 0.0
        if robot.base == "fixed":
            back = front = FIXED_BASE_PLATE
    side = b + FOOTPRINT_SIDE_MARGIN if b else (front + back) / 2
    corners = np.array(
        [
            [-back, -side],
            [front, -side],
            [front, side],
            [-back, side],
            [-back, -side],
        ]
    )
    wheels = np.array([[[-w_r, -b], [w_r, -b]], [[-w_r, b], [w_r, b]]])
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])

    def place(local: NDArray) -> NDArray:
        x = (
            pose[:, 0, None]
            + c[:, None] * local[..., 0].ravel()
            - s[:, None] * local[..., 1].ravel()
        )
        y = (
            pose[:, 1, None]
            + s[:, None] * local[..., 0].ravel()
            + c[:, None] * local[..., 1].ravel()
        )
        pts = np.stack([x, y, np.zeros_like(x)], axis=-1)
        return pts.reshape(len(pose), *local.shape[:-1], 3)

    return place(corners), place(wheels)
