"""A path through given points at given times: a recorded demonstration replayed as a task.

The points are joined by a cubic spline (``scipy.interpolate.CubicSpline``, one per
coordinate) that is C2: position, velocity and acceleration are continuous at every knot. Its
boundary condition is ``clamped``: zero velocity at the first and the last point, so the task
starts at rest (as the robot does) and comes to rest at its end. Before the first time the
point waits at the first point, after the last time at the last one.

The points come from the config (``times`` and ``points``) or from a CSV file with columns
``t, x, y, z`` (a header row naming them; other columns are ignored), e.g. a recorded
end-effector trajectory.

A tool rotation may be given per waypoint (``rotations``: world-frame rotation vectors, or the
CSV columns ``rx, ry, rz``), for ``task: {orientation: follow}``: the rotation between two
waypoints is their spherical linear interpolation in time (``scipy.spatial.transform.Slerp``),
turning at a constant world rate over each interval; before the first time it is the first
rotation, after the last the last one, at rest.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Annotated, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field, ValidationInfo, field_validator, model_validator

from voabench.errors import first_line, short
from voabench.tasks.base import Path, PathParams
from voabench.tasks.params import Finite, Vec3

#: the spline's end conditions (see the module docstring: the task starts and ends at rest)
BOUNDARY = "clamped"
#: the columns a waypoint CSV file must have
CSV_COLUMNS = ("t", "x", "y", "z")
#: the columns of a waypoint CSV file's rotations (optional: all three or none)
ROTATION_COLUMNS = ("rx", "ry", "rz")


def check_waypoints(
    times: ArrayLike, points: ArrayLike, what: str = "waypoints"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``times`` (N,) and ``points`` (N, 3) as float arrays; ValueError unless N >= 2, every
    value is finite and the times strictly increase."""
    t = np.asarray(times, dtype=float)
    p = np.asarray(points, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{what}: needs at least 2 times, got {t.size}")
    if p.shape != (t.size, 3):
        raise ValueError(
            f"{what}: needs one [x, y, z] point per time ({t.size} times, points of shape "
            f"{p.shape})"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise ValueError(f"{what}: times and points must be finite numbers")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ValueError(
            f"{what}: times must increase, got {t[k]:g} then {t[k + 1]:g} (rows {k}, {k + 1})"
        )
    return t, p


def read_waypoints(path: str | FsPath) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Times and points of a waypoint CSV file (columns ``t, x, y, z``); ValueError naming
    the file if it is missing, unreadable or its rows are not waypoints."""
    p = FsPath(path)
    try:
        st = p.stat()
    except OSError:
        st = None
    if st is None or not p.is_file():
        raise ValueError(f"no such file {str(p)!r}")
    return _read(str(p.resolve()), p.name, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _read(
    resolved: str, shown: str, size: int, mtime_ns: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    import pandas as pd

    try:
        table = pd.read_csv(resolved)
    except (ValueError, OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise ValueError(f"{shown}: not a readable CSV file ({first_line(exc)})") from None
    missing = [c for c in CSV_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(
            f"{shown}: no column {missing[0]!r} (needs columns t, x, y, z; has "
            f"{short([str(c) for c in table.columns])})"
        )
    cols = table[list(CSV_COLUMNS)]
    bad = [c for c in CSV_COLUMNS if not pd.api.types.is_numeric_dtype(cols[c])]
    if bad:
        raise ValueError(f"{shown}: column {bad[0]!r} holds values that are not numbers")
    values = cols.to_numpy(dtype=float)
    t, pts = check_waypoints(values[:, 0], values[:, 1:], shown)
    t.setflags(write=False)
    pts.setflags(write=False)
    return t, pts


def read_waypoint_rotations(path: str | FsPath) -> NDArray[np.float64] | None:
    """The rotation vectors (N, 3) of a waypoint CSV file's ``rx, ry, rz`` columns, or None if
    it has none; ValueError naming the file and column if they are incomplete or not finite."""
    import pandas as pd

    p = FsPath(path)
    read_waypoints(p)
    table = pd.read_csv(p)
    have = [c for c in ROTATION_COLUMNS if c in table.columns]
    if not have:
        return None
    if len(have) != len(ROTATION_COLUMNS):
        missing = next(c for c in ROTATION_COLUMNS if c not in have)
        raise ValueError(f"{p.name}: no column {missing!r} (rotations need rx, ry, rz)")
    cols = table[list(ROTATION_COLUMNS)]
    for c in ROTATION_COLUMNS:
        if not pd.api.types.is_numeric_dtype(cols[c]) or not np.all(np.isfinite(cols[c])):
            raise ValueError(f"{p.name}: column {c!r} holds values that are not finite numbers")
    return cols.to_numpy(dtype=float)


@dataclass(frozen=True, eq=False)
class Waypoints(Path):
    """A clamped cubic spline through ``points`` (N, 3) reached at ``times`` (N,) [s]."""

    name: ClassVar[str] = "waypoints"
    file_keys: ClassVar[tuple[str, ...]] = ("file",)

    class Params(PathParams):
        """Through given points at given times: ``times`` and ``points``, or a CSV ``file``."""

        times: Annotated[list[Finite], Field(min_length=2)] | None = Field(
            None, description="increasing times [s] of the points (or give file)"
        )
        points: list[Vec3] | None = Field(None, description="one [x, y, z] per time [m]")
        file: str | None = Field(
            None,
            description=(
                "CSV file with columns t, x, y, z (a header row; relative to the config "
                "file's folder), instead of times and points; columns rx, ry, rz give rotations"
            ),
        )
        rotations: list[Vec3] | None = Field(
            None,
            description=(
                "one tool rotation per time, a world-frame rotation vector [rad] (for "
                "orientation: follow; slerp between them)"
            ),
        )

        @field_validator("times")
        @classmethod
        def _increasing(cls, v: list[float] | None) -> list[float] | None:
            if v is not None and any(b <= a for a, b in zip(v, v[1:], strict=False)):
                raise ValueError(f"must increase, got {short(v)}")
            return v

        @field_validator("points")
        @classmethod
        def _one_per_time(cls, v: list[list[float]] | None, info: ValidationInfo) -> Any:
            times = info.data.get("times")
            if v is not None and times is not None and len(v) != len(times):
                raise ValueError(f"needs one point per time ({len(times)} times, {len(v)} points)")
            return v

        @field_validator("rotations")
        @classmethod
        def _one_rotation_per_time(cls, v: list[list[float]] | None, info: ValidationInfo) -> Any:
            times = info.data.get("times")
            if v is not None and times is not None and len(v) != len(times):
                raise ValueError(
                    f"needs one rotation per time ({len(times)} times, {len(v)} rotations)"
                )
            return v

        @field_validator("file")
        @classmethod
        def _readable(cls, v: str | None) -> str | None:
            if v is not None:
                read_waypoints(v)  # read and checked once while the file stays the same
            return v

        @model_validator(mode="after")
        def _one_source(self) -> Any:
            given = self.times is not None or self.points is not None
            if self.file is not None and given:
                raise ValueError("give times and points, or a file, not both")
            if self.file is None and (self.times is None or self.points is None):
                raise ValueError("needs times and points, or a file")
            if self.file is not None and self.rotations is not None:
                raise ValueError("give rotations in the file (columns rx, ry, rz), not beside it")
            if self.file is not None:
                read_waypoint_rotations(self.file)
            return self

    times: NDArray[np.float64]
    points: NDArray[np.float64]
    #: (N, 3) world-frame rotation vectors, one per time, or None
    rotations: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        t, p = check_waypoints(self.times, self.points)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)
        # a quarter of a second to import scipy's interpolate and spatial: only where used
        from scipy.interpolate import CubicSpline
        from scipy.spatial.transform import Rotation, Slerp

        object.__setattr__(self, "_spline", CubicSpline(t, p, axis=0, bc_type=BOUNDARY))
        if self.rotations is not None:
            rv = np.asarray(self.rotations, dtype=float)
            if rv.shape != p.shape or not np.all(np.isfinite(rv)):
                raise ValueError(
                    f"waypoints: rotations must be one finite [rx, ry, rz] per time, "
                    f"got shape {rv.shape}"
                )
            rot = Rotation.from_rotvec(rv)
            object.__setattr__(self, "rotations", rv)
            object.__setattr__(self, "_slerp", Slerp(t, rot))
            # world rate over each interval: log(R_{i+1} R_i^T) / dt_i
            rates = (rot[1:] * rot[:-1].inv()).as_rotvec() / np.diff(t)[:, None]
            object.__setattr__(self, "_rates", rates)

    @classmethod
    def from_params(cls, params: Any, duration: float) -> Waypoints:
        if params.file is not None:
            return cls(*read_waypoints(params.file), read_waypoint_rotations(params.file))
        rot = None if params.rotations is None else np.asarray(params.rotations, dtype=float)
        return cls(
            np.asarray(params.times, dtype=float), np.asarray(params.points, dtype=float), rot
        )

    @classmethod
    def describe(cls, params: Any) -> str:
        if params.file is not None:
            return f"waypoints from {FsPath(params.file).name}"
        return (
            f"waypoints {len(params.times)} points, t = {params.times[0]:g}..{params.times[-1]:g} s"
        )

    def _clipped(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        tt = np.asarray(t, dtype=float)
        inside = (tt >= self.times[0]) & (tt <= self.times[-1])
        return np.clip(tt, self.times[0], self.times[-1]), inside

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        tt, _ = self._clipped(t)
        return np.asarray(self._spline(tt), dtype=float)  # type: ignore[attr-defined]

    def velocity(self, t: ArrayLike) -> NDArray[np.float64]:
        tt, inside = self._clipped(t)
        v = np.asarray(self._spline(tt, 1), dtype=float)  # type: ignore[attr-defined]
        return np.where(inside[..., None], v, 0.0)

    def acceleration(self, t: ArrayLike) -> NDArray[np.float64]:
        tt, inside = self._clipped(t)
        a = np.asarray(self._spline(tt, 2), dtype=float)  # type: ignore[attr-defined]
        return np.where(inside[..., None], a, 0.0)

    def rotation(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        if self.rotations is None:
            return None
        tt, inside = self._clipped(np.asarray(t, dtype=float).reshape(-1))
        rot = self._slerp(tt).as_matrix()  # type: ignore[attr-defined]
        seg = np.clip(np.searchsorted(self.times, tt, side="right") - 1, 0, self.times.size - 2)
        omega = np.where(inside[:, None], self._rates[seg], 0.0)  # type: ignore[attr-defined]
        return rot, omega
