"""What a replay shows of one run, recomputed from the stored tables alone.

A run's stored tick rows (``ticks.parquet``) hold its state — arm joint angles, platform pose,
end-effector and desired positions, the obstacle-link distances — and the manifest holds the
resolved config. From these the robot is rebuilt with the model and its link points, platform
footprint and critical points are recomputed at every shown frame; nothing is simulated again.

Frames: one per :data:`FRAME_INTERVAL` of robot time (at most 50 per second): each frame is the
first stored tick of its 20 ms bin, and the last bin shows the run's last stored tick instead, so
the replay ends on the final state. The 2-D curves use every stored tick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from voabench.errors import ViewError
from voabench.obstacles.distance import link_obstacle
from voabench.obstacles.reference import critical_points
from voabench.reporting.figures import SceneModels
from voabench.reporting.html.geometry import (
    cloud_nearest,
    link_radii,
    obstacle_track,
    platform_outline,
    vulnerable_links,
)
from voabench.reporting.manifest import scenario_config

#: robot time between frames [s]: at most 50 frames per second of robot time
FRAME_INTERVAL = 0.02

NO_TICKS_HINT = (
    "the replay needs stored ticks: run again with them kept (config key ticks_every, or "
    "voabench run --ticks-every N, which keeps one tick in N; 1 keeps every tick)"
)


@dataclass(frozen=True)
class Pair:
    """One (obstacle, vulnerable link) pair: ``link`` is the 1-based segment index;
    ``obstacle`` is a listed obstacle's index, or :data:`CLOUD` for the point cloud (its
    nearest point to the link)."""

    obstacle: int
    link: int

    @property
    def label(self) -> str:
        if self.obstacle == CLOUD:
            return f"cloud_l{self.link}"
        return f"o{self.obstacle}_l{self.link}"


#: ``Pair.obstacle`` of a (point cloud, link) pair
CLOUD = -1


@dataclass(frozen=True)
class RunReplay:
    """One run's replay data.

    Attributes:
        run_id, scenario, scheme, solver, outcome: from ``summary.csv``.
        d1, d2: the run's avoidance thresholds [m].
        t, min_distance, pos_err: every stored tick (the 2-D curves).
        frame_rows: stored-tick indices of the frames; frame_bin: their 20 ms bin numbers.
        links: ``(frames, n_arm + 1, 3)`` frame origins 0..n (0 = mount point, n = end effector).
        link_radii: ``(n_arm,)`` capsule radius of each segment (0: drawn as a line).
        pose: ``(frames, 3)`` platform pose ``(x_o, y_o, heading)``.
        ee, desired: ``(frames, 3)`` end-effector and desired positions.
        footprint: ``(frames, 5, 3)`` closed outline of the platform on the floor.
        wheels: ``(frames, 2, 2, 3)`` the two drive wheels as floor segments.
        obstacles: ``(frames, k, 3)`` obstacle reference points (a point's or sphere's centre,
            a capsule's first end, a box's centre); obstacle_radii: ``(k,)``;
            obstacle_kinds: ``point | sphere | capsule | box`` each; obstacle_extra: ``(k, 3)``
            a capsule's second end minus its first, a box's half extents (else 0).
        pairs: the (obstacle, link) pairs; pair_distance: ``(frames, pairs)`` d [m];
            critical: ``(frames, pairs, 3)`` critical points C on the links; nearest: the
            obstacle's core point nearest C (the other end of the drawn segment).
        cloud: ``(N, 3)`` the static point cloud (``point_cloud:``), each point of radius
            cloud_radius; its pairs (one per link) are the cloud's nearest point to the link.
        min_time, min_link: time [s] and segment of the smallest distance (nan / 0 if none).
        collision_time: first stored time with a distance below d1 (nan if none).
        collision_links: the segments that came closer than d1, in the order they did.
    """

    run_id: str
    scenario: str
    scheme: str
    solver: str
    outcome: str
    d1: float
    d2: float
    t: NDArray[np.float64]
    min_distance: NDArray[np.float64]
    pos_err: NDArray[np.float64]
    frame_rows: NDArray[np.int64]
    frame_bin: NDArray[np.int64]
    links: NDArray[np.float64]
    link_radii: NDArray[np.float64]
    pose: NDArray[np.float64]
    ee: NDArray[np.float64]
    desired: NDArray[np.float64]
    footprint: NDArray[np.float64]
    wheels: NDArray[np.float64]
    obstacles: NDArray[np.float64]
    obstacle_radii: NDArray[np.float64]
    pairs: tuple[Pair, ...]
    pair_distance: NDArray[np.float64]
    critical: NDArray[np.float64]
    min_time: float
    min_link: int
    collision_time: float
    collision_links: tuple[int, ...] = ()
    obstacle_kinds: tuple[str, ...] = ()
    obstacle_extra: NDArray[np.float64] | None = None
    nearest: NDArray[np.float64] | None = None
    cloud: NDArray[np.float64] | None = None
    cloud_radius: float = 0.0

    @property
    def frame_t(self) -> NDArray[np.float64]:
        return self.t[self.frame_rows]

    @property
    def title(self) -> str:
        """``SCHEME · solver: outcome`` with the moment that decided it."""
        text = f"{self.scheme.upper()} · {self.solver}: {self.outcome.replace('_', ' ')}"
        if not math.isnan(self.collision_time):
            links = ", ".join(str(k) for k in self.collision_links)
            word = "link" if len(self.collision_links) == 1 else "links"
            return f"{text} at t = {self.collision_time:.2f} s ({word} {links})"
        if self.outcome == "lost_path" and self.pos_err.size:
            i = int(np.nanargmax(self.pos_err))
            return f"{text} (error {self.pos_err[i]:.2g} m at t = {self.t[i]:.2f} s)"
        if self.min_link:
            return f"{text} (min d {np.nanmin(self.min_distance):.3f} m)"
        return text


def frame_rows(t: ArrayLike1D, interval: float = FRAME_INTERVAL) -> tuple[NDArray, NDArray]:
    """``(rows, bins)``: the stored ticks shown as frames and their bin numbers.

    Bin ``k`` covers robot time ``[k, k + 1) * interval``; a bin's frame is its first stored
    tick, except that the last bin shows the last stored tick.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    # a tick at exactly k * interval belongs to bin k despite rounding (1e-9 of a bin)
    bins = np.floor(t / interval + 1e-9).astype(np.int64)
    first = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    bins = bins[first]
    first[-1] = t.size - 1
    return first.astype(np.int64), bins


ArrayLike1D = Sequence[float] | NDArray[np.float64]


def _pair_distances(
    ticks: pd.DataFrame, rows: NDArray, pairs: Sequence[Pair], computed: NDArray
) -> NDArray:
    """Stored ``d_<pair>`` columns at the frame rows; the recomputed value where none is stored."""
    out = computed.copy()
    for j, pair in enumerate(pairs):
        col = f"d_{pair.label}"
        if col in ticks.columns:
            out[:, j] = ticks[col].to_numpy(dtype=float)[rows]
    return out


def build_replay(
    summary_row: pd.Series, ticks: pd.DataFrame, manifest: dict[str, Any], models: SceneModels
) -> RunReplay:
    """The replay of one run from its summary row, its stored tick rows and the manifest; the
    robot is rebuilt from the run's resolved config by ``models.robot``."""
    run_id = str(summary_row["run_id"])
    if not len(ticks):
        raise ViewError(f"run {run_id!r} has no stored ticks; {NO_TICKS_HINT}")
    scenario = scenario_config(manifest, str(summary_row["scenario"]))
    robot = models.robot(scenario)
    n = robot.n_arm
    ticks = ticks.sort_values("tick").reset_index(drop=True)
    t = ticks["t"].to_numpy(dtype=float)
    rows, bins = frame_rows(t)
    theta = ticks[[f"theta_{i}" for i in range(1, n + 1)]].to_numpy(dtype=float)[rows]
    pose = ticks[["x_o", "y_o", "heading"]].to_numpy(dtype=float)[rows]
    links = robot.link_points_many(theta, pose)
    track = obstacle_track(scenario, t[rows], pose)
    obstacles, obstacle_radii = track.centres, track.radii
    segments = vulnerable_links(scenario, n)
    pairs = tuple(Pair(k, link) for k in range(obstacles.shape[1]) for link in segments)
    if len(track.cloud):
        pairs += tuple(Pair(CLOUD, link) for link in segments)
    extended = bool(scenario.avoidance.extended_line)
    radii = link_radii(robot, scenario)
    critical = np.zeros((len(rows), len(pairs), 3))
    nearest = np.zeros((len(rows), len(pairs), 3))
    computed = np.zeros((len(rows), len(pairs)))
    out = np.zeros(7)
    looped = []
    for j, pair in enumerate(pairs):
        point = pair.obstacle != CLOUD and track.kinds[pair.obstacle] in ("point", "sphere")
        if point and not (track.attached and track.attached[pair.obstacle]):
            # a point or a sphere: every frame at once
            a, b = links[:, pair.link - 1], links[:, pair.link]
            o = obstacles[:, pair.obstacle]
            critical[:, j], core_all = critical_points(a, b, o, extended)
            nearest[:, j] = o
            computed[:, j] = core_all - obstacle_radii[pair.obstacle] - radii[pair.link - 1]
        else:
            looped.append(j)
    for f in range(len(rows)):
        for j in looped:
            pair = pairs[j]
            a, b = links[f, pair.link - 1], links[f, pair.link]
            if pair.obstacle == CLOUD:
                # only what can come within d2 matters to the drawing
                reach = float(scenario.avoidance.d2) + track.cloud_radius + radii[pair.link - 1]
                c, o, core = cloud_nearest(a, b, track.cloud, reach)
                critical[f, j], nearest[f, j] = c, o
                computed[f, j] = core - track.cloud_radius - radii[pair.link - 1]
                continue
            if track.attached and track.attached[pair.obstacle]:
                c, o, core = track.attached_nearest(pair.obstacle, pose[f], a, b, extended)
            else:
                core = link_obstacle(
                    a,
                    b,
                    int(track.codes[pair.obstacle]),
                    track.packed(f, pair.obstacle),
                    extended,
                    out,
                )
                c, o = out[1:4].copy(), out[4:7].copy()
            critical[f, j], nearest[f, j] = c, o
            computed[f, j] = core - obstacle_radii[pair.obstacle] - radii[pair.link - 1]
    pair_distance = _pair_distances(ticks, rows, pairs, computed)
    d1, d2 = float(scenario.avoidance.d1), float(scenario.avoidance.d2)
    min_distance = ticks["min_distance_m"].to_numpy(dtype=float)
    min_time, min_link, collision_time = math.nan, 0, math.nan
    collision_links: list[int] = []
    stored = [p for p in pairs if f"d_{p.label}" in ticks.columns]
    if stored:
        dist = ticks[[f"d_{p.label}" for p in stored]].to_numpy(dtype=float)
        i, j = np.unravel_index(int(np.nanargmin(dist)), dist.shape)
        min_time, min_link = float(t[i]), stored[j].link
        below = dist < d1
        hit = np.flatnonzero(below.any(axis=1))
        if hit.size:
            collision_time = float(t[hit[0]])
            first = np.where(below.any(axis=0), below.argmax(axis=0), len(t))
            for j in np.argsort(first, kind="stable"):
                if first[j] < len(t) and stored[j].link not in collision_links:
                    collision_links.append(stored[j].link)
    outline, wheels = platform_outline(robot, pose)
    return RunReplay(
        run_id=run_id,
        scenario=str(summary_row["scenario"]),
        scheme=str(summary_row["scheme"]),
        solver=str(summary_row["solver"]),
        outcome=str(summary_row["outcome"]),
        d1=d1,
        d2=d2,
        t=t,
        min_distance=min_distance,
        pos_err=ticks["pos_err_m"].to_numpy(dtype=float),
        frame_rows=rows,
        frame_bin=bins,
        links=links,
        link_radii=radii,
        pose=pose,
        ee=ticks[["r_x", "r_y", "r_z"]].to_numpy(dtype=float)[rows],
        desired=ticks[["rd_x", "rd_y", "rd_z"]].to_numpy(dtype=float)[rows],
        footprint=outline,
        wheels=wheels,
        obstacles=obstacles,
        obstacle_radii=obstacle_radii,
        pairs=pairs,
        pair_distance=pair_distance,
        critical=critical,
        min_time=min_time,
        min_link=int(min_link),
        collision_time=collision_time,
        collision_links=tuple(collision_links),
        obstacle_kinds=track.kinds,
        cloud=track.cloud,
        cloud_radius=track.cloud_radius,
        obstacle_extra=track.extra,
        nearest=nearest,
    )
