"""A scenario's objects: robot, path, obstacles, initial state and control settings.

:func:`build_scene` turns a validated :class:`~voabench.config.Scenario` (plus a seed) into
the values :mod:`voabench.sim` takes. Anything the schema cannot check (a robot the model
rejects, a base placement that fails) raises here, at run time, and is recorded with the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from voabench.config import Scenario
from voabench.config.schema import UrdfRobotSection
from voabench.obstacles.rider import RIDERS
from voabench.robot import PRESETS, WMRRM
from voabench.robot.dh import DHTable
from voabench.robot.presets import AUTO_MOUNT_HEIGHT
from voabench.schemes import AvoidanceSettings, Obstacles, ProblemBuilder
from voabench.sim import ControlSettings, InitialState
from voabench.tasks import Path


@dataclass(frozen=True)
class Scene:
    """Everything one run needs except the solver."""

    robot: WMRRM
    path: Path
    builder: ProblemBuilder
    initial: InitialState
    control: ControlSettings


def build_path(s: Scenario) -> Path:
    """The scenario's reference path (its task model knows which)."""
    return s.task.to_path(s.duration)


def build_robot(s: Scenario, path: Path | None = None) -> WMRRM:
    """The preset with the config's overrides (None: the preset's value), or the URDF robot the
    config describes; ``mount`` z = auto is resolved against the path's start point."""
    section = s.robot
    if isinstance(section, UrdfRobotSection):
        robot = section.to_robot()
        mount = section.mount
        if mount is not None and mount[2] == "auto":
            xy = [float(mount[0]), float(mount[1])]
            robot = section.to_robot(mount=np.array([*xy, robot.mount[2]]))
            path = path or build_path(s)
            robot = robot.with_mount_height_for(s.initial.theta_rad(), float(path.position(0.0)[2]))
        return robot
    factory = PRESETS[section.preset]
    overrides: dict[str, object] = {}
    if section.limits is not None:
        overrides["limits"] = section.limits
    for key in ("wheel_radius", "half_track", "tool", "rate_limits", "angle_lower", "angle_upper"):
        value = getattr(section, key)
        if value is not None:
            overrides[key] = np.asarray(value, dtype=float)
    if section.dh is not None:
        dh = section.dh
        overrides["dh"] = DHTable(dh.a, dh.alpha, dh.d, dh.offset, dh.sign)
    if section.torso_lift is not None:
        overrides["torso_lift"] = float(section.torso_lift)
    mount = section.mount
    auto = mount[2] == "auto" if mount is not None else section.preset in AUTO_MOUNT_HEIGHT
    if mount is not None and not auto:
        overrides["mount"] = np.asarray(mount, dtype=float)
    robot = factory(**overrides)
    if mount is not None and auto:
        robot = factory(
            **overrides, mount=np.array([float(mount[0]), float(mount[1]), robot.mount[2]])
        )
    if auto:
        path = path or build_path(s)
        robot = robot.with_mount_height_for(s.initial.theta_rad(), float(path.position(0.0)[2]))
    return robot


def build_obstacles(s: Scenario) -> Obstacles:
    """The listed obstacles, then the rider's bodies (attached to the platform), and the cloud."""
    shapes = tuple(o.to_shape() for o in s.obstacles)
    if s.rider is not None:
        shapes = shapes + RIDERS[s.rider]()
    pc = s.point_cloud
    if pc is None:
        return Obstacles(shapes)
    return Obstacles(shapes, pc.points(), pc.radius)


def segment_radii(s: Scenario, robot: WMRRM) -> NDArray[np.float64]:
    """Every arm segment's capsule radius as the obstacle pairs see it (``avoidance.link_radius``:
    one number for all, the robot's, or one per vulnerable link, 0 for the others)."""
    radius = s.avoidance.link_radius
    n_arm = robot.n_arm
    if radius == "robot":
        return np.asarray(robot.link_radii, dtype=float).reshape(n_arm)
    r = np.asarray(radius, dtype=float).reshape(-1)
    if r.size == 1:
        return np.full(n_arm, float(r[0]))
    out = np.zeros(n_arm)
    links = np.arange(1, n_arm + 1) if s.links == "all" else np.asarray(s.links)
    out[links - 1] = r
    return out


def self_pairs(s: Scenario, robot: WMRRM, radii: NDArray[np.float64]) -> NDArray[np.int64] | None:
    """The scenario's link-link pairs (None: no self-collision).

    ``auto``: every two arm segments i < j - 1 whose chain between them (segments i + 1 .. j - 1,
    measured at the initial angles) is longer than d2 plus both radii: two segments joined by a
    shorter chain are never farther apart than it, so their rows would never switch off, and
    inside d1 they would always collide (the JACO2's 9.8 mm segment 3 joins 2 and 4).
    """
    sc = s.self_collision
    if sc is None:
        return None
    if sc.pairs != "auto":
        return np.array(sc.pairs, dtype=np.int64).reshape(-1, 2)
    theta = s.initial.theta_rad()
    pts = robot.link_points(theta, [0.0, 0.0, 0.0])
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    n_arm = robot.n_arm
    r = radii + sc.margin
    pairs = [
        (i, j)
        for i in range(1, n_arm + 1)
        for j in range(i + 2, n_arm + 1)
        if float(lengths[i : j - 1].sum()) > s.avoidance.d2 + r[i - 1] + r[j - 1]
    ]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def build_builder(s: Scenario, robot: WMRRM, scheme: str) -> ProblemBuilder:
    """The problem builder of the scheme labelled ``scheme`` (its parameters from the config)."""
    spec = s.scheme_spec(scheme)
    av = s.avoidance
    if av.link_radius == "robot" and getattr(robot, "link_radii", None) is None:
        raise ValueError(
            f"avoidance.link_radius: robot {s.robot.preset!r} has no link collision radii"
        )
    own: dict[str, object] = {}
    if s.self_collision is not None:
        radii = segment_radii(s, robot)
        own = {
            "self_pairs": self_pairs(s, robot, radii),
            "self_radii": radii + s.self_collision.margin,
        }
    return ProblemBuilder(
        robot,
        spec.scheme,
        build_obstacles(s),
        links=None if s.links == "all" else s.links,
        avoidance=AvoidanceSettings(
            av.d1,
            av.d2,
            av.nu_mode,
            av.extended_line,
            av.damper_gain,
            av.obstacle_velocity,
            av.max_pairs_per_link,
        ),
        p=s.limits.p,
        feedback_gain=s.control.feedback_gain,
        link_radii=None if av.link_radius == "robot" else av.link_radius,
        scheme_params=spec.params,
        orientation=s.task.orientation_task(s.control.feedback_gain),
        **own,
    )


def build_control(s: Scenario) -> ControlSettings:
    return ControlSettings(
        dt=s.control.dt,
        duration=s.duration,
        infeasible=s.infeasible,
        relax_weight=s.control.relax_weight,
        warm_start=s.warm_start,
        loop=s.control.loop,
    )


def place_base_on_path(
    builder: ProblemBuilder, theta: ArrayLike, heading: float, target: ArrayLike
) -> NDArray[np.float64]:
    """Pose ``(x_o, y_o, heading)`` putting the end effector over ``target`` (x, y) at ``theta``."""
    ee = builder.robot.link_points(theta, [0.0, 0.0, heading])[-1]
    tgt = np.asarray(target, dtype=float)
    return np.array([tgt[0] - ee[0], tgt[1] - ee[1], float(heading)])


def build_initial(s: Scenario, builder: ProblemBuilder, path: Path, seed: int) -> InitialState:
    """Initial state, perturbed by ``initial.jitter`` drawn from ``seed`` (after placement)."""
    init = s.initial
    theta = init.theta_rad()
    if init.base is not None:
        pose = np.array([init.base[0], init.base[1], init.heading], dtype=float)
    else:
        pose = place_base_on_path(builder, theta, init.heading, path.position(0.0))
    jit = init.jitter
    if jit.theta or jit.base or jit.heading:
        rng = np.random.default_rng(seed)
        theta = theta + rng.normal(0.0, 1.0, theta.shape) * jit.theta
        pose = pose + np.concatenate(
            [rng.normal(0.0, 1.0, 2) * jit.base, rng.normal(0.0, 1.0, 1) * jit.heading]
        )
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(pose))):
        raise ValueError(
            f"initial state is not finite: theta={theta.tolist()}, pose={pose.tolist()}"
        )
    return InitialState(theta, pose, np.asarray(init.wheels, dtype=float))


def build_scene(s: Scenario, scheme: str, seed: int) -> Scene:
    path = build_path(s)
    robot = build_robot(s, path)
    builder = build_builder(s, robot, scheme)
    return Scene(robot, path, builder, build_initial(s, builder, path, seed), build_control(s))
