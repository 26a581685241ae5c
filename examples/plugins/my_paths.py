"""A reference path registered as a plugin: ``task: {path: figure_eight, ...}`` in a config that
lists this file under ``plugins:``.

A figure eight (a 1:2 Lissajous curve) in a horizontal plane, traced once per ``period``::

    r_d(t) = center + (a sin(w t), b sin(2 w t) / 2, 0),   w = 2 pi / period
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from voabench.plugins import Path, PathParams, Positive, Vec3, register_path


@register_path
class FigureEight(Path):
    """A horizontal figure eight through ``center``, starting there."""

    name = "figure_eight"

    class Params(PathParams):
        """A figure eight: half-widths ``a`` (along x) and ``b`` (along y), one loop per
        ``period``."""

        center: Vec3 = Field([0.0, -0.25, 0.7], description="centre and start point [m]")
        a: Positive = Field(0.08, description="half-width along x [m]")
        b: Positive = Field(0.08, description="half-width along y [m]")
        period: Positive = Field(8.0, description="time of one loop [s]")

    def __init__(self, center: list[float], a: float, b: float, period: float) -> None:
        self.center = np.asarray(center, dtype=float)
        self.a, self.b, self.w = a, b, 2.0 * np.pi / period

    def position(self, t: ArrayLike) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)
        offset = np.stack(
            [self.a * np.sin(self.w * t), 0.5 * self.b * np.sin(2 * self.w * t), 0.0 * t], -1
        )
        return self.center + offset

    def velocity(self, t: ArrayLike) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)
        w = self.w
        return np.stack([self.a * w * np.cos(w * t), self.b * w * np.cos(2 * w * t), 0.0 * t], -1)
