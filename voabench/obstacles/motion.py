"""Obstacle motions: constant velocity, a horizontal circle, or waypoints with times.

Each motion gives an obstacle's reference point and its velocity at any time, analytically
(no differencing). The control loop samples a motion once per run, at the tick times, so the
compiled tick reads positions and velocities from a table instead of calling back into Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _vec3(name: str, v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 3 finite numbers, got {np.asarray(v).tolist()}")
    return a


class Motion:
    """Reference point ``p(t)`` [m] and velocity ``v(t)`` [m/s] of a moving obstacle."""

    def sample(
        self, times: ArrayLike, origin: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(p, v)``, each (T, 3), at ``times`` for an obstacle placed at ``origin`` at t = 0."""
        raise NotImplementedError


@dataclass(frozen=True)
class Linear(Motion):
    """``p(t) = origin + velocity t``."""

    velocity: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", _vec3("motion.velocity", self.velocity))

    def sample(self, times, origin):
        t = np.asarray(times, dtype=float).reshape(-1, 1)
        p = np.asarray(origin, dtype=float) + t * self.velocity
        return p, np.broadcast_to(self.velocity, p.shape).copy()


@dataclass(frozen=True)
class Circular(Motion):
    """A circle in the horizontal plane through ``center``: angle ``phase + 2 pi t / period``.

    ``direction`` +1 runs counter-clockwise seen from +z, -1 clockwise. The obstacle's origin is
    the circle's point at t = 0 (``origin`` is ignored).
    """

    center: NDArray[np.float64]
    radius: float
    period: float
    phase: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3("motion.center", self.center))
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"motion.radius must be a number > 0, got {self.radius!r}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ValueError(f"motion.period must be a number > 0, got {self.period!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"motion.direction must be 1 or -1, got {self.direction!r}")

    def sample(self, times, origin=None):
        t = np.asarray(times, dtype=float).reshape(-1)
        w = self.direction * 2.0 * np.pi / self.period
        ang = self.phase + w * t
        p = np.empty((t.size, 3))
        v = np.zeros((t.size, 3))
        p[:, 0] = self.center[0] + self.radius * np.cos(ang)
        p[:, 1] = self.center[1] + self.radius * np.sin(ang)
        p[:, 2] = self.center[2]
        v[:, 0] = -self.radius * w * np.sin(ang)
        v[:, 1] = self.radius * w * np.cos(ang)
        return p, v


@dataclass(frozen=True)
class Waypoints(Motion):
    """Straight legs between ``points`` reached at ``times`` (increasing) [s].

    Before the first time the obstacle waits at the first point, after the last at the last
    (velocity 0). At a waypoint's time the velocity is that of the leg starting there.
    """

    times: NDArray[np.float64]
    points: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float).reshape(-1)
        p = np.asarray(self.points, dtype=float)
        if t.size < 2 or p.shape != (t.size, 3):
            raise ValueError(
                f"motion.points must be one [x, y, z] per time (at least 2), got {p.shape} "
                f"for {t.size} times"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise ValueError("motion.times and motion.points must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"motion.times must increase, got {t.tolist()}")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)

    def sample(self, times, origin=None):
        t = np.asarray(times, dtype=float).reshape(-1)
        tw, pw = self.times, self.points
        leg = np.clip(np.searchsorted(tw, t, side="right") - 1, 0, tw.size - 2)
        rate = (pw[leg + 1] - pw[leg]) / (tw[leg + 1] - tw[leg])[:, None]
        inside = (t >= tw[0]) & (t < tw[-1])
        tc = np.clip(t, tw[0], tw[-1])
        p = pw[leg] + (tc - tw[leg])[:, None] * rate
        v = np.where(inside[:, None], rate, 0.0)
        return p, v
