"""The replay's batched geometry equals the one-state functions it stands for."""

from __future__ import annotations

import numpy as np
import pytest

from voabench.config import load_experiment
from voabench.harness.scene import build_robot
from voabench.obstacles.reference import critical_point, critical_points


@pytest.mark.parametrize("config", ["paper_circle", "tiago_circle", "panda_circle"])
def test_link_points_of_many_states_are_those_of_each(config: str) -> None:
    robot = build_robot(load_experiment(config).scenarios[0])
    rng = np.random.default_rng(3)
    theta = rng.uniform(-3, 3, (40, robot.n_arm))
    pose = rng.uniform(-2, 2, (40, 3))
    many = robot.link_points_many(theta, pose)
    one = np.stack([robot.link_points(t, p) for t, p in zip(theta, pose, strict=True)])
    assert many.shape == (40, robot.n_arm + 1, 3)
    np.testing.assert_allclose(many, one, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="pose"):
        robot.link_points_many(theta, pose[:-1])
    with pytest.raises(ValueError, match="q: expected finite"):
        robot.link_points_many(np.full_like(theta, np.nan), pose)


@pytest.mark.parametrize("extended", [False, True])
def test_critical_points_of_many_segments_are_those_of_each(extended: bool) -> None:
    rng = np.random.default_rng(4)
    a, b, o = (rng.normal(size=(200, 3)) for _ in range(3))
    b[:5] = a[:5]  # zero-length segments: the start is the critical point
    c, d = critical_points(a, b, o, extended)
    for i in range(len(a)):
        ci, _, di = critical_point(a[i], b[i], o[i], extended)
        np.testing.assert_allclose(c[i], ci, rtol=0, atol=1e-14)
        assert d[i] == pytest.approx(di, abs=1e-14)
    np.testing.assert_array_equal(c[:5], a[:5])
