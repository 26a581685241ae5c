"""The shipped configs with bodies on the platform and link-link pairs, and their config errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from cli_helpers import one_line_error, write

from voabench.cli import main
from voabench.config.expand import expand
from voabench.harness.scene import build_scene
from voabench.obstacles.rider import seated_adult
from voabench.results.summary import read_summary

D1 = 0.05


def _run(config: str, tmp_path: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    out = tmp_path / config
    assert main(["run", config, "--out", str(out), "--quiet"]) == 0
    summary = read_summary(str(out / "summary.csv")).set_index("scheme")
    return summary, pd.read_parquet(out / "ticks.parquet")


def test_wheelchair_rider_woa_passes_through_the_rider_voa_and_the_damper_keep_d1(
    tmp_path: Path,
) -> None:
    """WOA's wrist passes through the rider's forearm (a negative surface distance); VOA and
    the damper keep d1 from every rider body with every link, and their path."""
    summary, ticks = _run("wheelchair_rider", tmp_path)
    bodies = [s.name for s in seated_adult()]
    pair_cols = [c for c in ticks.columns if c.startswith("d_o")]
    assert len(pair_cols) == len(bodies) * 6
    woa = summary.loc["woa"]
    assert woa.outcome == "collided" and woa.min_distance_m < 0.0
    forearm = bodies.index("forearm_right")
    woa_ticks = ticks[ticks.run_id == woa.run_id]
    assert woa_ticks[[f"d_o{forearm}_l{link}" for link in range(1, 7)]].min().min() < 0.0
    for scheme in ("voa", "damper"):
        row = summary.loc[scheme]
        assert row.outcome == "success", scheme
        assert row.max_pos_err_m < 1e-4, scheme
        mine = ticks[ticks.run_id == row.run_id]
        assert mine[pair_cols].to_numpy().min() >= D1, scheme


def test_self_collision_woa_folds_into_itself_voa_keeps_d1(tmp_path: Path) -> None:
    """WOA's wrist folds into its upper arm; VOA keeps d1 on every link-link pair."""
    summary, ticks = _run("self_collision", tmp_path)
    self_cols = [c for c in ticks.columns if c.startswith("d_self_")]
    assert self_cols == [
        f"d_self_l{i}_l{j}"
        for i, j in ((1, 3), (1, 4), (1, 5), (1, 6), (2, 5), (2, 6), (3, 5), (3, 6))
    ]
    woa = summary.loc["woa"]
    assert woa.outcome == "collided" and woa.min_self_distance_m < D1
    woa_ticks = ticks[ticks.run_id == woa.run_id]
    assert woa_ticks["min_self_distance_m"].min() == pytest.approx(woa.min_self_distance_m)
    np.testing.assert_allclose(
        woa_ticks["min_self_distance_m"], woa_ticks[self_cols].min(axis=1), rtol=0, atol=0
    )
    voa = summary.loc["voa"]
    assert voa.outcome == "success" and voa.min_self_distance_m >= D1
    assert voa.max_pos_err_m < 1e-4
    assert ticks[ticks.run_id == voa.run_id][self_cols].to_numpy().min() >= D1


def test_auto_pairs_skip_links_joined_by_less_than_d2() -> None:
    """The JACO2's 9.8 mm segment 3 joins links 2 and 4, its 86 mm segment 5 links 4 and 6:
    those pairs are never farther apart than d2, so auto leaves them out."""
    (s,) = expand({"self_collision": {"pairs": "auto"}, "obstacles": []}, "t").scenarios
    pairs = build_scene(s, "voa", 0).builder.self_pairs.tolist()
    assert [2, 4] not in pairs and [4, 6] not in pairs
    assert pairs == [[1, 3], [1, 4], [1, 5], [1, 6], [2, 5], [2, 6], [3, 5], [3, 6]]


def test_a_world_obstacle_keeps_its_resolved_config_and_hash() -> None:
    """frame: world, self_collision and rider at their defaults are left out of the resolved
    config: hashes and fingerprints of older configs stay."""
    plain = expand({"obstacles": [[0.45, -0.05, 0.85]]}, "t")
    world = expand({"obstacles": [{"position": [0.45, -0.05, 0.85], "frame": "world"}]}, "t")
    assert plain.hash == world.hash
    dumped = plain.resolved()["scenarios"][0]
    assert "self_collision" not in dumped and "rider" not in dumped
    assert "frame" not in dumped["obstacles"][0]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            "obstacles: [{position: [0.3, 0, 0.5], frame: chair}]",
            "obstacles[0].frame",
        ),
        (
            "obstacles: [{position: [0.3, 0, 0.5], frame: platform, velocity: [0.1, 0, 0]}]",
            "moves with the base only",
        ),
        ("self_collision: {pairs: [[1, 7]]}", "self_collision.pairs: [1, 7] must be arm links"),
        ("self_collision: {pairs: [[2, 3]]}", "self_collision.pairs: [2, 3] are adjacent"),
        ("self_collision: {pairs: [[4, 4]]}", "self_collision.pairs: [4, 4] are the same link"),
        ("self_collision: {pairs: [[1, 3], [3, 1]]}", "self_collision.pairs: [3, 1] listed twice"),
        ("self_collision: {pairs: [[1, 3, 5]]}", "self_collision.pairs"),
        ("self_collision: {margin: -0.01}", "self_collision.margin"),
        ("rider: standing_adult", "rider: unknown body set 'standing_adult'"),
    ],
)
def test_config_errors_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: str, message: str
) -> None:
    cfg = write(tmp_path, f"name: t\n{extra}\n")
    assert main(["validate", cfg]) == 2
    assert message in one_line_error(capsys)


def test_a_rider_needs_the_wheelchair(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (
        "name: t\nrider: seated_adult\nrobot: {preset: tiago}\n"
        "initial: {theta: [0, 0, 0, 0, 0, 0, 0]}\n"
    )
    cfg = write(tmp_path, text)
    assert main(["validate", cfg]) == 2
    assert "rider: seated_adult sits on the jaco2_wheelchair platform, not on robot 'tiago'" in (
        one_line_error(capsys)
    )
