"""``voabench view`` of a run with bodies attached to the platform (the wheelchair's rider)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from voabench.cli import main
from voabench.obstacles.rider import seated_adult
from voabench.reporting.html import load_replays
from voabench.reporting.manifest import read_manifest
from voabench.results.summary import read_summary
from voabench.workflows.pipeline import SCENE_MODELS


@pytest.fixture(scope="module")
def rider_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rider") / "out"
    args = ["run", "wheelchair_rider", "--schemes", "woa", "--duration", "6", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    return out


def test_the_rider_is_drawn_with_the_platform_and_its_critical_points_are_the_stored_ones(
    rider_dir: Path,
) -> None:
    """The twelve bodies ride with the base, and each drawn critical point and obstacle point
    give the stored distance of its pair (every link with every body)."""
    summary = read_summary(str(rider_dir / "summary.csv"))
    (r,) = load_replays(rider_dir, summary, read_manifest(rider_dir), SCENE_MODELS)
    bodies = seated_adult()
    assert r.obstacles.shape[1] == len(bodies) == 12
    head = [b.name for b in bodies].index("head")
    for f in (0, len(r.frame_rows) - 1):
        x, y, h = r.pose[f]
        rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
        expected = np.r_[np.array([x, y]) + rot @ bodies[head].position[:2], 1.31]
        np.testing.assert_allclose(r.obstacles[f, head], expected, atol=1e-12)
    radii = {k: b.radius for k, b in enumerate(bodies)}
    checked = 0
    for f in range(0, len(r.frame_rows), 7):
        for j, pair in enumerate(r.pairs):
            gap = np.linalg.norm(r.critical[f, j] - r.nearest[f, j])
            if gap < 1e-9:
                continue  # a link inside a box: no gap to measure
            d = gap - radii[pair.obstacle] - r.link_radii[pair.link - 1]
            assert r.pair_distance[f, j] == pytest.approx(d, abs=1e-9)
            checked += 1
    assert checked > 1000


def test_view_writes_the_page(rider_dir: Path, tmp_path: Path) -> None:
    page = tmp_path / "view.html"
    assert main(["view", str(rider_dir), "--out", str(page)]) == 0
    assert '"n_obstacles":12' in page.read_text(encoding="utf-8")
