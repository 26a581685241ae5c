"""The ``obstacles`` and ``point_cloud`` sections: shapes, their motions and a static cloud."""

from __future__ import annotations

import functools
import math
import operator
from typing import Annotated, Any, Literal, get_args

import numpy as np
from pydantic import (
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
    model_validator,
)

from voabench.config.errors import short
from voabench.config.schema._types import Finite, NonNegative, Positive, Section, Vec3
from voabench.obstacles.motion import Circular, Linear, Waypoints
from voabench.obstacles.motion import Motion as ObstacleMotion
from voabench.obstacles.shapes import Shape as ObstacleShape
from voabench.obstacles.shapes import cloud_file, load_points

#: The paper's circle-experiment obstacle [m].
PAPER_OBSTACLE = (0.45, -0.05, 0.85)


class LinearMotion(Section):
    """Constant velocity from the obstacle's position."""

    type: Literal["linear"] = Field(description="motion kind")
    velocity: Vec3 = Field(description="[vx, vy, vz] [m/s]")

    def to_motion(self) -> ObstacleMotion:
        return Linear(np.asarray(self.velocity, dtype=float))


class CircularMotion(Section):
    """A horizontal circle; the obstacle starts at angle ``phase``."""

    type: Literal["circular"] = Field(description="motion kind")
    center: Vec3 = Field(description="centre of the circle [m]")
    radius: Positive = Field(description="radius [m]")
    period: Positive = Field(description="time of one turn [s]")
    phase: Finite = Field(0.0, description="angle at t = 0 [rad]")
    direction: Literal[1, -1] = Field(1, description="1: counter-clockwise seen from +z")

    def to_motion(self) -> ObstacleMotion:
        c = np.asarray(self.center, dtype=float)
        return Circular(c, self.radius, self.period, self.phase, self.direction)


class WaypointMotion(Section):
    """Straight legs between points reached at the given times; waits before and after."""

    type: Literal["waypoints"] = Field(description="motion kind")
    times: Annotated[list[Finite], Field(min_length=2)] = Field(description="increasing [s]")
    points: list[Vec3] = Field(description="one [x, y, z] per time [m]")

    @model_validator(mode="after")
    def _consistent(self) -> WaypointMotion:
        if len(self.points) != len(self.times):
            raise ValueError(
                f"needs one point per time ({len(self.times)} times, {len(self.points)} points)"
            )
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ValueError(f"times must increase, got {short(self.times)}")
        return self

    def to_motion(self) -> ObstacleMotion:
        return Waypoints(np.asarray(self.times, dtype=float), np.asarray(self.points, dtype=float))


#: every obstacle motion, one model each (tag: ``type``); each builds its
#: :class:`voabench.obstacles.motion.Motion` with ``to_motion``
MOTION_MODELS = (LinearMotion, CircularMotion, WaypointMotion)
MOTION_TAGS: tuple[str, ...] = tuple(
    str(get_args(m.model_fields["type"].annotation)[0]) for m in MOTION_MODELS
)
Motion = Annotated[functools.reduce(operator.or_, MOTION_MODELS), Field(discriminator="type")]


class ObstacleSection(Section):
    """An obstacle: a point, sphere, capsule or axis-aligned box, optionally moving.

    ``[x, y, z]`` is a point; ``{position, radius}`` a sphere when radius > 0. ``velocity`` is
    short for a linear motion. A circular or waypoint motion gives the position at t = 0.
    """

    shape: Literal["point", "sphere", "capsule", "box"] | None = Field(
        None, description="default: sphere if radius > 0, else point"
    )
    position: Vec3 = Field(
        description="[x, y, z] [m]: centre (point, sphere, box) or first end (capsule)"
    )
    radius: NonNegative = Field(
        0.0, description="sphere or capsule radius subtracted from d [m] (paper: a point)"
    )
    end: Vec3 | None = Field(None, description="capsule: second end of its segment [m]")
    half_extents: Vec3 | None = Field(None, description="box: half sizes along x, y, z [m]")
    velocity: Vec3 | None = Field(None, description="constant velocity [m/s] (a linear motion)")
    motion: Motion | None = Field(None, description="linear | circular | waypoints")
    frame: Literal["world", "platform"] = Field(
        "world",
        description=(
            "world, or platform: the geometry is given in the platform frame (origin the axle "
            "midpoint on the floor, x forward) and moves with the base (a body on the robot)"
        ),
    )

    @model_validator(mode="before")
    @classmethod
    def _start_from_motion(cls, v: Any) -> Any:
        if isinstance(v, dict) and "position" not in v and isinstance(v.get("motion"), dict):
            m = v["motion"]
            try:
                if m.get("type") == "circular":
                    ang = float(m.get("phase", 0.0))
                    c, r = m["center"], float(m["radius"])
                    start = [c[0] + r * math.cos(ang), c[1] + r * math.sin(ang), c[2]]
                    v = {**v, "position": start}
                elif m.get("type") == "waypoints":
                    v = {**v, "position": list(m["points"][0])}
            except (KeyError, TypeError, IndexError, ValueError):
                pass  # the motion's own validation names the problem
        return v

    @model_validator(mode="after")
    def _shape_keys(self) -> ObstacleSection:
        kind = self.kind
        if kind == "capsule" and self.end is None:
            raise ValueError("a capsule needs 'end' (its segment's second end)")
        if kind == "box" and self.half_extents is None:
            raise ValueError("a box needs 'half_extents'")
        if kind != "capsule" and self.end is not None:
            raise ValueError(f"'end' is for capsules, not a {kind}")
        if kind != "box" and self.half_extents is not None:
            raise ValueError(f"'half_extents' is for boxes, not a {kind}")
        if kind in ("point", "box") and self.radius > 0:
            raise ValueError(f"a {kind} has no radius (got {self.radius})")
        if self.velocity is not None and self.motion is not None:
            raise ValueError("give either 'velocity' or 'motion', not both")
        if self.frame == "platform" and (self.velocity is not None or self.motion is not None):
            raise ValueError("a body on the platform (frame: platform) moves with the base only")
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # the world frame is left out of the resolved config, so config hashes and run
        # fingerprints stay those of configs from before the key
        out = handler(self)
        if out.get("frame") == "world":
            del out["frame"]
        return out

    def motion_start(self) -> list[float] | None:
        """Where a circular or waypoint motion puts the obstacle at t = 0 (None: no such
        motion; a linear one starts from ``position``)."""
        m = self.motion
        if isinstance(m, CircularMotion):
            c = m.center
            return [
                c[0] + m.radius * math.cos(m.phase),
                c[1] + m.radius * math.sin(m.phase),
                c[2],
            ]
        if isinstance(m, WaypointMotion):
            return list(m.points[0])
        return None

    @property
    def kind(self) -> str:
        if self.shape is not None:
            return self.shape
        return "sphere" if self.radius > 0 else "point"

    def to_shape(self) -> ObstacleShape:
        """The obstacle as :class:`voabench.obstacles.shapes.Shape` (with its motion)."""

        def arr(v: list[float] | None) -> np.ndarray | None:
            return None if v is None else np.asarray(v, dtype=float)

        motion = self.motion.to_motion() if self.motion is not None else None
        if self.velocity is not None:
            motion = Linear(np.asarray(self.velocity, dtype=float))
        return ObstacleShape(
            self.kind,
            np.asarray(self.position, dtype=float),
            self.radius,
            end=arr(self.end),
            half_extents=arr(self.half_extents),
            motion=motion,
            frame=self.frame,
        )


class PointCloudSection(Section):
    """A static point cloud from an (N, 3) ``.npy`` file or a ``.parquet`` file with x, y, z."""

    file: str = Field(description="path of the points file (relative to the working directory)")
    radius: NonNegative = Field(0.0, description="radius of every point [m] (0: bare points)")

    @field_validator("file")
    @classmethod
    def _loadable(cls, v: str) -> str:
        cloud_file(v)  # read and checked once per process while the file stays the same
        return v

    def sha256(self) -> str:
        """SHA-256 of the file's bytes (what a run's fingerprint records of it)."""
        return cloud_file(self.file).sha256

    def points(self) -> np.ndarray:
        return load_points(self.file)


def obstacle_entries(v: Any) -> Any:
    """The obstacles key with each bare ``[x, y, z]`` as ``{position: [x, y, z]}``."""
    if isinstance(v, list):
        return [{"position": o} if isinstance(o, list) else o for o in v]
    return v
