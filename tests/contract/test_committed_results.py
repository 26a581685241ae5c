"""The committed results (``results/``) are what the current code computes.

A change to the model, the schemes or a solver that moves a committed number must come with the
rerun of the committed results; these tests rerun a few of the paper's runs and compare.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from repo_paths import REPO_ROOT

from voabench.cli import main
from voabench.results.summary import DETERMINISTIC_COLUMNS, read_summary
from voabench.solvers import available_adapters

ROOT = REPO_ROOT
PAPER = ROOT / "results" / "paper"
ROBUSTNESS = ROOT / "results" / "robustness_circle"
CONFIGS = ROOT / "voabench" / "configs"


#: summary columns added after the committed results were written, and the value each has on
#: those runs (one obstacle never reaches the per-link cap; no committed task has orientation
#: rows and no run link-link pairs: NaN)
NEWER_COLUMNS = {
    "pruned_pairs": 0,
    "pruned_inside_d1_ticks": 0,
    "max_orientation_err_rad": np.nan,
    "rms_orientation_err_rad": np.nan,
    "orientation_tolerance": np.nan,
    "min_self_distance_m": np.nan,
}


def assert_newer_column(col: str, values: pd.Series) -> None:
    """``values`` of a column the committed results predate are what those runs give it."""
    expected = NEWER_COLUMNS[col]
    same = values.isna() if pd.isna(expected) else values == expected
    assert same.all(), col


def assert_same_study_rows(committed: pd.DataFrame, new: pd.DataFrame) -> None:
    """Every deterministic column of the rerun rows ``new`` equals the committed study's row
    (floats to 1e-6 relative); a column the committed study predates has its known value."""
    for col in DETERMINISTIC_COLUMNS:
        if col == "run_id":
            continue
        if col in NEWER_COLUMNS and col not in committed.columns:
            assert_newer_column(col, new[col])
            continue
        a, b = committed.loc[new.index, col], new[col]
        if pd.api.types.is_float_dtype(a) and pd.api.types.is_float_dtype(b):
            same = np.isclose(a, b, rtol=1e-6, atol=1e-12) | (a.isna() & b.isna())
        else:
            same = (a.astype(str) == b.astype(str)).to_numpy()
        assert same.all(), (col, list(a[~same]), list(b[~same]))


def assert_same_outcomes(committed: Path, out: Path, expected_runs: int) -> None:
    """Every deterministic summary column of the runs in ``out`` equals the committed one."""
    new = read_summary(str(out / "summary.csv")).set_index("run_id")
    old = read_summary(str(committed / "summary.csv")).set_index("run_id").loc[new.index]
    assert len(new) == expected_runs
    for col in set(NEWER_COLUMNS) - set(old.columns):
        assert_newer_column(col, new[col])
    for col in DETERMINISTIC_COLUMNS:
        if col == "run_id" or (col in NEWER_COLUMNS and col not in old.columns):
            continue
        a, b = old[col], new[col]
        if pd.api.types.is_float_dtype(a) and pd.api.types.is_float_dtype(b):
            same = np.isclose(a, b, rtol=1e-6, atol=1e-12) | (a.isna() & b.isna())
        else:
            same = (a.astype(str) == b.astype(str)).to_numpy()
        assert same.all(), (col, list(a[~same]), list(b[~same]))


@pytest.mark.skipif("daqp" not in available_adapters(), reason="daqp not installed")
def test_paper_daqp_runs_match_the_committed_summary(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    args = ["run", "paper", "--out", str(out), "--solvers", "daqp", "--quiet"]
    assert main(args) == 0
    assert_same_outcomes(PAPER, out, 6)


@pytest.mark.skipif("daqp" not in available_adapters(), reason="daqp not installed")
def test_robustness_placements_match_the_committed_summary(tmp_path: Path) -> None:
    """Two of the sweep's placements, rerun from the committed config with the sweep cut down
    (one where WOA collides and VOA loses the path, one where every scheme succeeds)."""
    text = (CONFIGS / "robustness_circle.yaml").read_text()
    start = text.index("sweep:")
    cut = text[:start] + (
        "sweep:\n  obstacles.0.position.0: [0.20, 0.45]\n  obstacles.0.position.1: [-0.25]\n"
    )
    cfg = tmp_path / "robustness_circle.yaml"
    cfg.write_text(cut)
    out = tmp_path / "rob"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert_same_outcomes(ROBUSTNESS, out, 8)


@pytest.mark.skipif("daqp" not in available_adapters(), reason="daqp not installed")
def test_tiago_circle_woa_collides_voa_avoids_as_committed(tmp_path: Path) -> None:
    """TIAGo from its URDF on the circle: WOA collides, TOA loses the path, VOA succeeds."""
    out = tmp_path / "tiago"
    args = ["run", "tiago_circle", "--out", str(out), "--solvers", "daqp", "--quiet"]
    assert main(args) == 0
    assert_same_outcomes(ROOT / "results" / "tiago_circle", out, 3)
    new = read_summary(str(out / "summary.csv")).set_index("scheme")
    assert new.loc["woa", "outcome"] == "collided" and new.loc["woa", "min_distance_m"] < 0.05
    assert new.loc["voa", "outcome"] == "success" and new.loc["voa", "min_distance_m"] > 0.09
    assert new.loc["voa", "max_pos_err_m"] < 1e-4


@pytest.mark.skipif("daqp" not in available_adapters(), reason="daqp not installed")
def test_moving_obstacle_relative_rows_avoid_static_rows_collide_as_committed(
    tmp_path: Path,
) -> None:
    """A sphere crossing the circle's path: WOA collides; VOA avoids it on the path with the
    obstacle's velocity in its rows and collides with the paper's static rows."""
    out = tmp_path / "moving"
    assert main(["run", "moving_obstacle", "--out", str(out), "--quiet"]) == 0
    assert_same_outcomes(ROOT / "results" / "moving_obstacle", out, 4)
    new = read_summary(str(out / "summary.csv")).set_index("run_id")
    for scenario in ("relative_rows", "static_rows"):
        assert new.loc[f"{scenario}/woa/daqp", "outcome"] == "collided"
    voa = new.loc["relative_rows/voa/daqp"]
    assert voa.outcome == "success" and voa.min_distance_m > 0.09 and voa.max_pos_err_m < 1e-4
    assert new.loc["static_rows/voa/daqp", "min_distance_m"] < 0.0


STUDY = ROOT / "results" / "study_circle_random"


@pytest.mark.skipif("daqp" not in available_adapters(), reason="daqp not installed")
def test_study_scenes_match_the_committed_study(tmp_path: Path) -> None:
    """Two scenes of the committed study rerun alone (--only) from the committed config: every
    deterministic summary column equals the committed summary.parquet's row."""
    committed = pd.read_parquet(STUDY / "summary.parquet").set_index("run_id")
    woa = committed[committed["scheme"] == "woa"]
    collided = woa[woa["outcome"] == "collided"].index[0].split("/")[0]
    fine = woa[woa["outcome"] == "success"].index[0].split("/")[0]
    ids = [f"{scene}/{scheme}/daqp" for scene in (collided, fine) for scheme in ("woa", "voa")]
    out = tmp_path / "study"
    cfg = CONFIGS / "study_circle_random.yaml"
    assert main(["run", str(cfg), "--only", *ids, "--out", str(out), "--quiet"]) == 0
    new = pd.read_parquet(out / "summary.parquet").set_index("run_id")
    assert sorted(new.index) == sorted(ids)
    assert_same_study_rows(committed, new)


def test_study_tables_are_what_its_stored_summary_gives(tmp_path: Path) -> None:
    """``voabench report`` on the committed study's summary and manifest alone rewrites its
    tables byte for byte, the paired effect sizes and paired_metrics.csv included."""
    out = tmp_path / "study"
    out.mkdir()
    for name in ("summary.parquet", "manifest.json"):
        shutil.copy(STUDY / name, out / name)
    assert main(["report", str(out)]) == 0
    for name in ("stats.csv", "paired.csv", "paired_metrics.csv", "worst_cases.csv"):
        assert (out / name).read_bytes() == (STUDY / name).read_bytes(), name
    pairs = pd.read_csv(STUDY / "paired.csv")
    assert {"diff", "diff_low", "diff_high", "p_holm"} <= set(pairs.columns)
    assert ((pairs["diff_low"] <= pairs["diff"]) & (pairs["diff"] <= pairs["diff_high"])).all()
    assert np.allclose(pairs["diff"], (pairs["only_a"] - pairs["only_b"]) / pairs["n"])
    metrics = pd.read_csv(STUDY / "paired_metrics.csv")
    wanted = {"metric", "median_diff", "diff_low", "diff_high", "p_wilcoxon", "p_holm"}
    assert wanted <= set(metrics.columns)
    assert set(metrics["metric"]) == {
        "min_distance_m",
        "max_pos_err_m",
        "rms_pos_err_m",
        "solve_us_median",
    }
    assert len(metrics) == 4 * len(pairs)


RIDER_STUDY = ROOT / "results" / "wheelchair_rider"


@pytest.mark.skipif("daqp" not in available_adapters(), reason="daqp not installed")
def test_wheelchair_rider_study_scenes_match_the_committed_study(tmp_path: Path) -> None:
    """Two placements of the committed rider study (one where WOA passes through the rider, one
    where it does not) rerun alone from the committed config, every scheme: every deterministic
    summary column equals the committed summary.parquet's row."""
    committed = pd.read_parquet(RIDER_STUDY / "summary.parquet").set_index("run_id")
    woa = committed[committed["scheme"] == "woa"]
    collided = woa[woa["outcome"] == "collided"].index[0].split("/")[0]
    fine = woa[woa["outcome"] != "collided"].index[0].split("/")[0]
    schemes = ("woa", "toa", "voa", "damper")
    ids = [f"{scene}/{scheme}/daqp" for scene in (collided, fine) for scheme in schemes]
    out = tmp_path / "rider"
    cfg = CONFIGS / "study_wheelchair_rider.yaml"
    assert main(["run", str(cfg), "--only", *ids, "--out", str(out), "--quiet"]) == 0
    new = pd.read_parquet(out / "summary.parquet").set_index("run_id")
    assert sorted(new.index) == sorted(ids)
    assert_same_study_rows(committed, new)
    assert new.loc[f"{collided}/woa/daqp", "min_distance_m"] < 0.05


def test_wheelchair_rider_study_has_wilson_intervals_and_its_tables_regenerate(
    tmp_path: Path,
) -> None:
    """The committed rider study: 500 placements per scheme, each outcome's rate inside its
    Wilson interval, and ``voabench report`` rewrites its tables byte for byte."""
    stats = pd.read_csv(RIDER_STUDY / "stats.csv")
    assert set(stats.scheme) == {"woa", "toa", "voa", "damper"} and (stats.n == 500).all()
    assert ((stats.rate_low <= stats.rate) & (stats.rate <= stats.rate_high)).all()
    summary = pd.read_parquet(RIDER_STUDY / "summary.parquet")
    counts = summary.groupby(["scheme", "outcome"]).size()
    for row in stats.itertuples():
        assert counts.get((row.scheme, row.outcome), 0) == row.count
    out = tmp_path / "study"
    out.mkdir()
    for name in ("summary.parquet", "manifest.json"):
        shutil.copy(RIDER_STUDY / name, out / name)
    assert main(["report", str(out)]) == 0
    for name in ("stats.csv", "paired.csv", "paired_metrics.csv", "worst_cases.csv"):
        assert (out / name).read_bytes() == (RIDER_STUDY / name).read_bytes(), name
