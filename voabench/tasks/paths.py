"""The built-in analytic paths: the paper's circle and Lissajous figure, and a straight line.

Each is a frozen dataclass with ``position(t)`` and ``velocity(t)``; both accept a scalar or an
array of times (the trailing axis holds x, y, z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from voabench._support.checks import finite_vector, positive
from voabench._support.constants import CIRCLE_START_ANGLE
from voabench.tasks.base import Path, PathParams
from voabench.tasks.params import Finite, Positive, Vec2, Vec3


@dataclass(frozen=True, eq=False)
class Circle(Path):
    """Circle in the plane ``z = center[2]``: angle ``start_angle + direction * 2 pi t / period``.

    ``direction`` +1 runs counter-clockwise seen from +z (the paper's Fig. 7), -1 clockwise.
    The default start angle is the paper circle's
    (:data:`voabench._support.constants.CIRCLE_START_ANGLE`).
    """

    name: ClassVar[str] = "circle"

    class Params(PathParams):
        """Circle in a horizontal plane (the paper's first experiment)."""

        center: Vec3 = Field(
            [0.0, 0.0, 0.7], description="centre [m] (paper: plane z = 0.7; x, y are ours)"
        )
        radius: Positive = Field(0.5, description="radius [m] (paper)")
        start_angle: Finite = Field(
            CIRCLE_START_ANGLE,
            description=(
                "polar angle of r_d(0) [rad] (ours: reproduces the paper's circle result, "
                "docs/design.md)"
            ),
        )
        period: Positive = Field(10.0, description="time of one revolution [s] (paper: 10 s)")
        direction: Literal[1, -1] = Field(
            1, description="+1 counter-clockwise seen from +z (the paper's Fig. 7), -1 clockwise"
        )

    @classmethod
    def describe(cls, params: Any) -> str:
        return f"circle r={params.radius} m, T={params.period} s"

    center: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 0.7]))
    radius: float = 0.5
    start_angle: float = CIRCLE_START_ANGLE
    period: float = 10.0
    direction: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", finite_vector("center", self.center, 3))
        object.__setattr__(self, "radius", positive("radius", self.radius))
        object.__setattr__(self, "period", positive("period", self.period))
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {self.direction}")

    @property
    def omega(self) -> float:
        return self.direction * 2.0 * np.pi / self.period

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        ang = self.start_angle + self.omega * np.asarray(t, dtype=float)
        c = self.center
        return np.stack(
            [
                c[0] + self.radius * np.cos(ang),
                c[1] + self.radius * np.sin(ang),
                np.full_like(ang, c[2]),
            ],
            axis=-1,
        )

    def velocity(self, t: ArrayLike) -> NDArray[np.float64]:
        ang = self.start_angle + self.omega * np.asarray(t, dtype=float)
        w = self.omega * self.radius
        return np.stack([-w * np.sin(ang), w * np.cos(ang), np.zeros_like(ang)], axis=-1)

    def acceleration(self, t: ArrayLike) -> NDArray[np.float64]:
        ang = self.start_angle + self.omega * np.asarray(t, dtype=float)
        w2 = self.omega**2 * self.radius
        return np.stack([-w2 * np.cos(ang), -w2 * np.sin(ang), np.zeros_like(ang)], axis=-1)


@dataclass(frozen=True, eq=False)
class Lissajous(Path):
    """Lissajous figure in the plane ``z = center[2]``.

    ``x = c_x + A_x sin(a w t + delta)``, ``y = c_y + A_y sin(b w t)``, ``w = 2 pi / period``.
    """

    name: ClassVar[str] = "lissajous"

    class Params(PathParams):
        """Lissajous figure x = c_x + A_x sin(a w t + phase), y = c_y + A_y sin(b w t)."""

        center: Vec3 = Field(
            [0.0, 0.0, 0.7], description="centre [m] (paper: plane z = 0.7; x, y are ours)"
        )
        amplitude: Vec2 = Field(
            [0.5, 0.3],
            description="[A_x, A_y] [m] (ours: a calibration found them workable, docs/design.md)",
        )
        freq: Vec2 = Field([1.0, 2.0], description="[a, b] (a 1:2 figure)")
        phase: Finite = Field(math.pi / 2, description="delta [rad] (pi/2 gives the figure-eight)")
        period: Positive = Field(10.0, description="2 pi / w [s] (10 s, as the circle)")

    @classmethod
    def describe(cls, params: Any) -> str:
        return f"lissajous A={params.amplitude} m, f={params.freq}, T={params.period} s"

    center: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 0.7]))
    amplitude: NDArray[np.float64] = field(default_factory=lambda: np.array([0.5, 0.3]))
    freq: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 2.0]))
    phase: float = np.pi / 2
    period: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", finite_vector("center", self.center, 3))
        object.__setattr__(self, "amplitude", finite_vector("amplitude", self.amplitude, 2))
        object.__setattr__(self, "freq", finite_vector("freq", self.freq, 2))
        object.__setattr__(self, "period", positive("period", self.period))
        if not np.isfinite(self.phase):
            raise ValueError(f"phase must be finite, got {self.phase}")

    def _args(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        w = 2.0 * np.pi / self.period
        tt = np.asarray(t, dtype=float)
        return self.freq[0] * w * tt + self.phase, self.freq[1] * w * tt, w

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        ax, ay, _ = self._args(t)
        c, amp = self.center, self.amplitude
        return np.stack(
            [c[0] + amp[0] * np.sin(ax), c[1] + amp[1] * np.sin(ay), np.full_like(ax, c[2])],
            axis=-1,
        )

    def velocity(self, t: ArrayLike) -> NDArray[np.float64]:
        ax, ay, w = self._args(t)
        amp, f = self.amplitude, self.freq
        return np.stack(
            [amp[0] * f[0] * w * np.cos(ax), amp[1] * f[1] * w * np.cos(ay), np.zeros_like(ax)],
            axis=-1,
        )

    def acceleration(self, t: ArrayLike) -> NDArray[np.float64]:
        ax, ay, w = self._args(t)
        amp, f = self.amplitude, self.freq
        return np.stack(
            [
                -amp[0] * (f[0] * w) ** 2 * np.sin(ax),
                -amp[1] * (f[1] * w) ** 2 * np.sin(ay),
                np.zeros_like(ax),
            ],
            axis=-1,
        )


@dataclass(frozen=True, eq=False)
class Line(Path):
    """Point-to-point straight line from ``start`` to ``end`` over ``duration``.

    ``profile='linear'`` moves at constant speed; ``'smooth'`` uses the quintic time scaling
    ``s = 10 u^3 - 15 u^4 + 6 u^5`` (zero velocity and acceleration at both ends). The point
    stays at ``end`` after ``duration``.
    """

    name: ClassVar[str] = "line"

    class Params(PathParams):
        """Point-to-point straight line."""

        start: Vec3 = Field(description="start point [m]")
        end: Vec3 = Field(description="end point [m]")
        travel_time: Positive | None = Field(
            None, description="time from start to end [s]; default the duration"
        )
        profile: Literal["linear", "smooth"] = Field(
            "smooth", description="time scaling (smooth: quintic, starts and ends at rest)"
        )

    @classmethod
    def from_params(cls, params: Any, duration: float) -> Line:
        travel = params.travel_time if params.travel_time is not None else duration
        return cls(params.start, params.end, travel, params.profile)

    @classmethod
    def describe(cls, params: Any) -> str:
        return f"line {params.start} -> {params.end} ({params.profile})"

    start: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    end: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    duration: float = 10.0
    profile: str = "smooth"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", finite_vector("start", self.start, 3))
        object.__setattr__(self, "end", finite_vector("end", self.end, 3))
        object.__setattr__(self, "duration", positive("duration", self.duration))
        if self.profile not in ("linear", "smooth"):
            raise ValueError(f"profile must be 'linear' or 'smooth', got {self.profile!r}")

    def _scale(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        u = np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)
        inside = (np.asarray(t, dtype=float) >= 0.0) & (np.asarray(t, dtype=float) <= self.duration)
        if self.profile == "linear":
            return u, np.where(inside, 1.0 / self.duration, 0.0)
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / self.duration
        return s, np.where(inside, ds, 0.0)

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        s, _ = self._scale(t)
        return self.start + s[..., None] * (self.end - self.start)

    def velocity(self, t: ArrayLike) -> NDArray[np.float64]:
        _, ds = self._scale(t)
        return ds[..., None] * (self.end - self.start)
