"""The obstacle set of a scene: listed shapes (some of them moving) and a static point cloud.

Listed obstacles are points, spheres, capsules or axis-aligned boxes, each optionally moving
(:mod:`voabench.obstacles.motion`); they are few, and every (obstacle, link) pair is evaluated
and recorded each tick. A point cloud is an ``(N, 3)`` array of points sharing one radius, read
from a ``.npy`` or ``.parquet`` file or given directly; it is static, indexed once by a uniform
grid (:mod:`voabench.obstacles.grid`), and only its points near a link are looked at.

The compiled builder reads the packed form: ``kind (N,)`` shape codes and ``geom (N, 7)`` rows
``[x, y, z, radius, x1, y1, z1]`` (``x1..z1``: a capsule's second end, a box's half extents).
"""

from __future__ import annotations

import functools
import hashlib
import io
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from voabench.obstacles.motion import Motion

#: Shape codes of the packed obstacle table, as the compiled distances read them.
POINT, SPHERE, CAPSULE, BOX = 0, 1, 2, 3
SHAPE_CODES = {"point": POINT, "sphere": SPHERE, "capsule": CAPSULE, "box": BOX}

#: Frame codes: a shape given in the world, or attached to the platform (its geometry in the
#: platform frame O: origin the axle midpoint P_o on the floor, x forward, z up).
WORLD, PLATFORM = 0, 1
FRAME_CODES = {"world": WORLD, "platform": PLATFORM}


@dataclass(frozen=True)
class Shape:
    """One listed obstacle.

    Attributes:
        kind: ``point | sphere | capsule | box``.
        position: a point's or sphere's centre, a capsule's first end, a box's centre [m].
        radius: sphere or capsule radius [m] (0 for points and boxes).
        end: a capsule's second end [m] (moves with ``position``).
        half_extents: a box's half sizes along x, y, z [m] (of the frame it is given in).
        motion: how ``position`` moves (None: static).
        frame: ``world``, or ``platform``: the geometry is in the platform frame and moves
            with the base (a body attached to the robot: the seat, the rider).
        name: a label for views and reports ("" for none).
    """

    kind: str
    position: NDArray[np.float64]
    radius: float = 0.0
    end: NDArray[np.float64] | None = None
    half_extents: NDArray[np.float64] | None = None
    motion: Motion | None = None
    frame: str = "world"
    name: str = ""

    def __post_init__(self) -> None:
        if self.frame not in FRAME_CODES:
            raise ValueError(
                f"obstacle frame must be one of {sorted(FRAME_CODES)}, got {self.frame!r}"
            )
        if self.frame == "platform" and self.motion is not None:
            raise ValueError("an obstacle attached to the platform has no motion of its own")
        if self.kind not in SHAPE_CODES:
            raise ValueError(
                f"obstacle shape must be one of {sorted(SHAPE_CODES)}, got {self.kind!r}"
            )
        pos = np.asarray(self.position, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"obstacles must be finite, got position {pos.tolist()}")
        object.__setattr__(self, "position", pos)
        if not (np.isfinite(self.radius) and self.radius >= 0):
            raise ValueError(f"obstacle radius must be a number >= 0, got {self.radius!r}")
        if self.kind == "capsule":
            if self.end is None:
                raise ValueError("a capsule obstacle needs its second end ('end')")
            object.__setattr__(self, "end", np.asarray(self.end, dtype=float).reshape(3))
        if self.kind == "box":
            if self.half_extents is None:
                raise ValueError("a box obstacle needs its half_extents")
            half = np.asarray(self.half_extents, dtype=float).reshape(3)
            if not (np.all(np.isfinite(half)) and np.all(half >= 0)):
                raise ValueError(f"box half_extents must be >= 0, got {half.tolist()}")
            object.__setattr__(self, "half_extents", half)
        if self.kind in ("point", "box") and self.radius != 0.0:
            raise ValueError(f"a {self.kind} obstacle has no radius (got {self.radius})")

    @property
    def code(self) -> int:
        return SHAPE_CODES[self.kind]

    def packed(self) -> NDArray[np.float64]:
        """``[x, y, z, radius, x1, y1, z1]`` at t = 0."""
        g = np.zeros(7)
        g[0:3] = self.position
        g[3] = self.radius
        if self.end is not None:
            g[4:7] = self.end
        if self.half_extents is not None:
            g[4:7] = self.half_extents
        return g


#: The cloud's grid (:mod:`voabench.obstacles.grid`) computes cell numbers in float64 and casts
#: them to int64, when it is built and when a link queries it: a coordinate counted in cells of
#: the finest size the grid uses (the scenario's d2) must be an exact float64 integer.
MAX_CELL_NUMBER = 2.0**53


def check_extent(lo: NDArray[np.float64], hi: NDArray[np.float64], cell: float) -> None:
    """ValueError if a cloud within the bounds ``lo``..``hi`` [m] is too far out to index in
    cells of ``cell`` (see :data:`MAX_CELL_NUMBER`)."""
    reach = float(max(np.max(np.abs(lo)), np.max(np.abs(hi))))
    if not reach / cell < MAX_CELL_NUMBER:
        raise ValueError(
            f"extent too large for the grid: a point {reach:.3g} m from the origin is "
            f"{reach / cell:.3g} cells of {cell:g} m (avoidance.d2) out; the grid's cell "
            f"numbers are exact below 2**53 ({MAX_CELL_NUMBER * cell:.3g} m)"
        )


def _real(dtype: np.dtype, what: str) -> None:
    # bool, complex, strings and objects would be cast to metres silently (or lose a part)
    if dtype.kind not in "iuf":
        raise ValueError(f"{what}: coordinates must be real numbers, got dtype {dtype}")


def _read_points(p: FsPath, source: Any) -> NDArray[np.float64]:
    """The points of the file ``p`` (its name picks the format), read from ``source``."""
    if p.suffix == ".npy":
        pts = np.load(source, allow_pickle=False)
        _real(pts.dtype, f"point cloud {str(p)!r}")
    elif p.suffix == ".parquet":
        import pandas as pd

        df = pd.read_parquet(source)
        missing = [c for c in ("x", "y", "z") if c not in df.columns]
        if missing:
            raise ValueError(f"point cloud {str(p)!r}: no column(s) {missing} (need x, y, z)")
        for c in ("x", "y", "z"):
            kind = df[c].dtype
            if pd.api.types.is_bool_dtype(kind) or not (
                pd.api.types.is_integer_dtype(kind) or pd.api.types.is_float_dtype(kind)
            ):
                raise ValueError(
                    f"point cloud {str(p)!r}, column {c}: coordinates must be real numbers, "
                    f"got dtype {kind}"
                )
        pts = df[["x", "y", "z"]].to_numpy(dtype=float)
    else:
        raise ValueError(f"point cloud {str(p)!r}: expected a .npy or .parquet file")
    return check_points(pts, f"point cloud {str(p)!r}")


def load_points(path: str | FsPath) -> NDArray[np.float64]:
    """An ``(N, 3)`` point array from ``.npy`` or ``.parquet`` (columns x, y, z) [m]."""
    p = FsPath(path)
    if not p.is_file():
        raise ValueError(f"point cloud file {str(p)!r} does not exist")
    return _read_points(p, p)


@dataclass(frozen=True)
class CloudFile:
    """What a config needs of a point-cloud file without keeping its points: the SHA-256 of
    its bytes, its point count and its bounds [m]."""

    sha256: str
    n: int
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]


def cloud_file(path: str | FsPath) -> CloudFile:
    """The :class:`CloudFile` of a valid point-cloud file (ValueError as :func:`load_points`),
    read once per process while its path, size and modification time stay the same."""
    p = FsPath(path)
    try:
        st = p.stat()
    except OSError:
        st = None
    if st is None or not p.is_file():
        raise ValueError(f"point cloud file {str(p)!r} does not exist")
    return _cloud_file(str(p.resolve()), str(p), st.st_size, st.st_mtime_ns, st.st_ino)


@functools.lru_cache(maxsize=64)
def _cloud_file(resolved: str, shown: str, size: int, mtime_ns: int, inode: int) -> CloudFile:
    data = FsPath(resolved).read_bytes()
    pts = _read_points(FsPath(shown), io.BytesIO(data))
    lo = pts.min(axis=0) if len(pts) else np.zeros(3)
    hi = pts.max(axis=0) if len(pts) else np.zeros(3)
    return CloudFile(hashlib.sha256(data).hexdigest(), len(pts), lo, hi)


def check_points(points: ArrayLike, what: str = "point cloud") -> NDArray[np.float64]:
    raw = np.asarray(points)
    _real(raw.dtype, what)
    pts = raw.astype(float, copy=False)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{what}: expected an (N, 3) array, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{what}: contains non-finite coordinates")
    return np.ascontiguousarray(pts)


@dataclass(frozen=True)
class ObstacleSet:
    """Listed shapes plus an optional static point cloud (all points share ``cloud_radius``)."""

    shapes: tuple[Shape, ...] = ()
    cloud: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    cloud_radius: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "shapes", tuple(self.shapes))
        object.__setattr__(self, "cloud", check_points(np.reshape(self.cloud, (-1, 3))))
        if not (np.isfinite(self.cloud_radius) and self.cloud_radius >= 0):
            raise ValueError(f"cloud radius must be a number >= 0, got {self.cloud_radius!r}")

    def __len__(self) -> int:
        """Listed shapes (the pairs recorded per tick); the cloud is counted apart."""
        return len(self.shapes)

    @property
    def positions(self) -> NDArray[np.float64]:
        """``(len, 3)`` reference points of the listed shapes at t = 0."""
        return np.array([s.position for s in self.shapes], dtype=float).reshape(-1, 3)

    @property
    def radii(self) -> NDArray[np.float64]:
        return np.array([s.radius for s in self.shapes], dtype=float)

    @property
    def extras(self) -> NDArray[np.float64]:
        """``(len, 3)``: a capsule's second end, a box's half extents (else 0)."""
        return self.packed()[:, 4:7]

    @property
    def n_cloud(self) -> int:
        return int(self.cloud.shape[0])

    @property
    def n_total(self) -> int:
        return len(self.shapes) + self.n_cloud

    @property
    def moving(self) -> list[int]:
        return [i for i, s in enumerate(self.shapes) if s.motion is not None]

    @property
    def attached(self) -> list[int]:
        """The shapes attached to the platform (their geometry in the platform frame)."""
        return [i for i, s in enumerate(self.shapes) if s.frame == "platform"]

    def frames(self) -> NDArray[np.int64]:
        return np.array([FRAME_CODES[s.frame] for s in self.shapes], dtype=np.int64)

    def kinds(self) -> NDArray[np.int64]:
        return np.array([s.code for s in self.shapes], dtype=np.int64)

    def packed(self) -> NDArray[np.float64]:
        return np.array([s.packed() for s in self.shapes], dtype=float).reshape(-1, 7)

    def motion_table(self, times: ArrayLike) -> NDArray[np.float64]:
        """``(T, 6 M)``: position and velocity of each moving shape's reference point."""
        t = np.asarray(times, dtype=float).reshape(-1)
        cols = []
        for i in self.moving:
            shape = self.shapes[i]
            assert shape.motion is not None
            p, v = shape.motion.sample(t, shape.position)
            cols += [p, v]
        return np.hstack(cols) if cols else np.zeros((t.size, 0))

    @classmethod
    def from_points(cls, points: ArrayLike, radii: ArrayLike | None = None) -> ObstacleSet:
        """Points (radius 0) or spheres, as listed shapes."""
        pos = (
            np.asarray(points, dtype=float).reshape(-1, 3) if np.size(points) else np.zeros((0, 3))
        )
        rad = np.zeros(len(pos)) if radii is None else np.asarray(radii, dtype=float).reshape(-1)
        if rad.shape != (len(pos),):
            raise ValueError(f"obstacle radii must be {len(pos)} numbers, got {rad.tolist()}")
        return cls(
            tuple(
                Shape("sphere" if r > 0 else "point", p, float(r))
                for p, r in zip(pos, rad, strict=True)
            )
        )
