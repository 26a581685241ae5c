"""Bodies attached to the platform and link-link pairs: distances against coal, relative
Jacobians against finite differences of the critical points, and the rows they give."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from voabench.obstacles.rider import seated_adult
from voabench.obstacles.shapes import ObstacleSet, Shape
from voabench.robot import PRESETS
from voabench.schemes import AvoidanceSettings, ProblemBuilder

coal = pytest.importorskip("coal")

THETA0 = np.array([-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]) * np.pi
#: every two JACO2 links that are not adjacent
ALL_PAIRS = [(i, j) for i in range(1, 7) for j in range(i + 2, 7)]
LINK_RADIUS = 0.03


def _robot(base: str = "differential"):
    robot = PRESETS["jaco2_wheelchair"](mount=np.array([0.15, -0.43, 0.52]))
    if base == "omnidirectional":
        robot = replace(
            robot, base=base, wheel_radius=None, half_track=None, rate_limits=np.ones(9)
        )
    return robot


def _bodies() -> ObstacleSet:
    """The rider's twelve bodies (platform frame) and one world box, capsule and sphere."""
    world = (
        Shape("box", np.array([0.5, -0.2, 0.6]), half_extents=np.array([0.05, 0.1, 0.2])),
        Shape("capsule", np.array([0.3, -0.7, 0.4]), 0.04, end=np.array([0.4, -0.5, 0.9])),
        Shape("sphere", np.array([0.2, -0.3, 1.0]), 0.06),
    )
    return ObstacleSet(seated_adult() + world)


def _builder(robot, scheme: str = "woa", d2: float = 0.10) -> ProblemBuilder:
    av = AvoidanceSettings(d1=min(0.05, d2 / 2), d2=d2, max_pairs_per_link=32)
    return ProblemBuilder(
        robot,
        scheme,
        _bodies(),
        avoidance=av,
        link_radii=LINK_RADIUS,
        self_pairs=ALL_PAIRS,
    )


def _states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        theta = THETA0 + rng.normal(0.0, 1.0, 6)
        pose = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)])
        yield theta, pose


def _rz(h: float) -> np.ndarray:
    c, s = np.cos(h), np.sin(h)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _capsule(a: np.ndarray, b: np.ndarray, radius: float):
    """A coal capsule from ``a`` to ``b`` (coal's lies along its frame's z, centred, and takes
    its full length)."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(z, x), z])
    return coal.Capsule(radius, length), coal.Transform3s(rot, (a + b) / 2)


def _coal_body(shape: Shape, pose: np.ndarray):
    """The shape as a coal geometry and its placement in the world."""
    if shape.frame == "platform":
        rot, origin = _rz(pose[2]), np.array([pose[0], pose[1], 0.0])
    else:
        rot, origin = np.eye(3), np.zeros(3)
    p = origin + rot @ shape.position
    if shape.kind == "box":
        return coal.Box(*(2 * shape.half_extents)), coal.Transform3s(rot, p)
    if shape.kind == "sphere":
        return coal.Sphere(shape.radius), coal.Transform3s(np.eye(3), p)
    assert shape.kind == "capsule"
    return _capsule(p, origin + rot @ shape.end, shape.radius)


def _coal_distance(g1, t1, g2, t2) -> float:
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-14
    req.gjk_max_iterations = 1000
    return float(coal.distance(g1, t1, g2, t2, req, coal.DistanceResult()))


def test_link_link_and_link_body_distances_match_coal() -> None:
    """Every pair record's surface distance on random configurations and platform poses:
    link capsules against the rider's platform-frame boxes, capsules and sphere, world
    shapes, and the other links, as coal computes them (separated pairs: coal's penetration
    depth is another measure)."""
    robot = _robot()
    builder = _builder(robot)
    shapes = builder.obstacles.shapes
    checked = {"platform": 0, "world": 0, "self": 0}
    for theta, pose in _states(25, seed=5):
        builder.theta[:] = theta
        builder.pose[:] = pose
        builder.build_current()
        info = builder.pairs()
        pts = robot.link_points(theta, pose)
        for p in range(builder.n_pairs):
            link = int(info.link[p])
            g1, t1 = _capsule(pts[link - 1], pts[link], LINK_RADIUS)
            if info.obstacle[p] < 0:
                other = int(info.other_link[p])
                g2, t2 = _capsule(pts[other - 1], pts[other], LINK_RADIUS)
                kind = "self"
            else:
                shape = shapes[int(info.obstacle[p])]
                g2, t2 = _coal_body(shape, pose)
                kind = shape.frame
            expected = _coal_distance(g1, t1, g2, t2)
            if expected <= 1e-6:
                continue
            assert info.distance[p] == pytest.approx(expected, abs=1e-9), (kind, p)
            checked[kind] += 1
    assert min(checked.values()) > 100, checked


def _moved(robot, theta, pose, j: int, eps: float):
    """Link points after moving the state by ``eps`` along decision variable ``j`` (eq. 3's
    base motion for a base rate), and the new pose."""
    theta, pose = theta.copy(), pose.copy()
    n_arm = robot.n_arm
    if j < n_arm:
        theta[j] += eps
    elif robot.base == "differential":
        wr, b = robot.wheel_radius, robot.half_track
        rates = np.zeros(2)
        rates[j - n_arm] = eps
        v, w = wr / 2 * rates.sum(), wr / (2 * b) * (rates[1] - rates[0])
        pose += [v * np.cos(pose[2]), v * np.sin(pose[2]), w]
    else:
        rates = np.zeros(3)
        rates[j - n_arm] = eps
        pose[:2] += _rz(pose[2])[:2, :2] @ rates[:2]
        pose[2] += rates[2]
    return robot.link_points(theta, pose), pose


@pytest.mark.parametrize("base", ["differential", "omnidirectional"])
def test_relative_jacobians_are_finite_differences_of_the_critical_points(base: str) -> None:
    """The Jacobian each kept pair's rows use is d(C - O)/d(theta_dot): C held at its
    parameter on its link; O held on its body: fixed in the platform frame (J_c - J_o), fixed
    in the world (J_c), or at its parameter on the other link (J_c(i) - J_c(j))."""
    robot = _robot(base)
    builder = _builder(robot, "voa", d2=5.0)  # every pair within d2: every pair has rows
    shapes = builder.obstacles.shapes
    eps = 1e-6
    kinds = set()
    for theta, pose in _states(6, seed=9):
        builder.theta[:] = theta
        builder.pose[:] = pose
        builder.ref[:] = 0.0
        builder.build_current()
        info = builder.pairs()
        pts = robot.link_points(theta, pose)
        rot = _rz(pose[2])
        for p in np.flatnonzero(info.n_rows > 0):
            link, s = int(info.link[p]), float(info.s[p])
            o = info.obstacle_point[p]
            if info.obstacle[p] < 0:
                other = int(info.other_link[p])
                seg = pts[other] - pts[other - 1]
                t = float((o - pts[other - 1]) @ seg / (seg @ seg))
                kinds.add("self")
            else:
                frame = shapes[int(info.obstacle[p])].frame
                o_platform = rot.T @ (o - [pose[0], pose[1], 0.0])
                kinds.add(frame)
            fd = np.empty((3, builder.n))
            for j in range(builder.n):
                ends = []
                for sign in (1.0, -1.0):
                    q, qpose = _moved(robot, theta, pose, j, sign * eps)
                    c = (1 - s) * q[link - 1] + s * q[link]
                    if info.obstacle[p] < 0:
                        oo = (1 - t) * q[other - 1] + t * q[other]
                    elif frame == "platform":
                        oo = np.array([qpose[0], qpose[1], 0.0]) + _rz(qpose[2]) @ o_platform
                    else:
                        oo = o
                    ends.append(c - oo)
                fd[:, j] = (ends[0] - ends[1]) / (2 * eps)
            np.testing.assert_allclose(info.jacobian[p], fd, atol=1e-7, rtol=0)
    assert kinds == {"self", "platform", "world"}


def test_voa_rows_of_relative_pairs_are_minus_u_times_the_relative_jacobian() -> None:
    """A kept relative pair's VOA row is -u^T (J_c - J_o), u = (C - O)/|C - O| (the design's
    rows), and its right-hand side S(d) max(row . theta_dot_prev, 0)."""
    robot = _robot()
    builder = _builder(robot, "voa", d2=5.0)
    rng = np.random.default_rng(2)
    theta, pose = next(_states(1, seed=1))
    builder.theta[:] = theta
    builder.pose[:] = pose
    builder.ref[:] = ref = rng.normal(0.0, 1.0, builder.n)
    n_rows = builder.build_current()
    info = builder.pairs()
    G, h = builder.G_full[:n_rows], builder.h_full[:n_rows]
    seen = 0
    for p in np.flatnonzero(info.n_rows > 0):
        u = info.critical_point[p] - info.obstacle_point[p]
        if np.linalg.norm(u) < 1e-9:
            continue  # a link inside a box: the rows use a fixed normal instead of u
        u /= np.linalg.norm(u)
        row = -u @ info.jacobian[p]
        r = info.first_row[p]
        np.testing.assert_allclose(G[r], row, atol=1e-12)
        assert h[r] == pytest.approx(info.smooth[p] * max(row @ ref, 0.0), abs=1e-12)
        seen += 1
    assert seen > 0.9 * builder.n_pairs
