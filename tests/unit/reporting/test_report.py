"""report.md and figures, regenerated from the stored tables (voabench.reporting.markdown,
voabench.reporting.figures)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from qpbenchmark.shgeom import shgeom

from voabench.cli import main
from voabench.reporting.document import table
from voabench.reporting.markdown import render
from voabench.results.summary import read_summary, shifted_geometric_mean
from voabench.solvers import available_adapters

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
OSQP = "osqp" if "osqp" in available_adapters() else "qpsolvers:osqp"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("report")
    cfg = root / "cfg.yaml"
    cfg.write_text(
        "name: two-circles\ndescription: A report test\ntask: {duration: 2.0}\n"
        f"schemes: [woa, toa, voa]\nsolvers: [{DAQP}, {OSQP}]\n"
        "obstacles: [[0.641, -0.062, 0.297]]\n"
        "scenarios: [{name: near}, {name: far, obstacles: [[0.45, -0.05, 0.85]]}]\n",
        encoding="utf-8",
    )
    out = root / "out"
    assert main(["run", str(cfg), "--out", str(out), "--quiet"]) == 0
    return out


def test_report_command_reproduces_report_md_byte_for_byte(run_dir: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    original = (copy / "report.md").read_bytes()
    shutil.rmtree(copy / "runs")
    shutil.rmtree(copy / "figures")
    (copy / "report.md").unlink()
    assert main(["report", str(copy)]) == 0
    assert (copy / "report.md").read_bytes() == original
    res = subprocess.run(
        [sys.executable, "-m", "voabench.cli", "report", str(copy)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert (copy / "report.md").read_bytes() == original
    names = sorted(p.name for p in (copy / "figures").glob("*.png"))
    assert names == sorted(p.name for p in (run_dir / "figures").glob("*.png"))
    assert names == sorted(
        [
            f"{kind}_{s}.png"
            for kind in ("path3d", "min_distance", "pos_error", "rates", "activity")
            for s in ("near", "far")
        ]
        # near and far place the obstacle apart
        + ["solve_time.png", "performance_profile.png", "obstacle_map.png"]
    )
    for name in names:
        assert (copy / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_header_and_tables(run_dir: Path) -> None:
    text = (run_dir / "report.md").read_text(encoding="utf-8")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert text.startswith("# voabench report: two-circles\n\nA report test\n")
    assert f"| Config hash | `{manifest['config']['hash'][:16]}` |" in text
    assert f"| numpy | {manifest['packages']['numpy']} |" in text
    assert f"| Python | {manifest['machine']['python']}" in text
    for section in (
        "## Settings",
        "## Results by scheme",
        "## Results by solver",
        "## Runs",
        "## Versions",
        "## Figures",
    ):
        assert section in text
    by_scheme = text.split("## Results by scheme")[1].split("## Results by solver")[0]
    rows = [
        ln.split("|")[1].strip()
        for ln in by_scheme.splitlines()
        if ln.startswith("| ") and "Scheme" not in ln
    ]
    assert rows == ["woa", "toa", "voa"]
    assert "| `near/voa/" in text and "| `far/woa/" in text


def test_solver_table_holds_the_shifted_geometric_mean_of_tick_times(run_dir: Path) -> None:
    text = (run_dir / "report.md").read_text(encoding="utf-8")
    summary = read_summary(str(run_dir / "summary.csv"))
    ticks = pd.read_parquet(run_dir / "ticks.parquet")
    section = text.split("## Results by solver")[1].split("## Runs")[0]
    header = next(ln for ln in section.splitlines() if ln.startswith("| Solver"))
    cols = [c.strip() for c in header.split("|")[1:-1]]
    for solver in (DAQP, OSQP):
        ids = set(summary[summary["solver"] == solver]["run_id"])
        solve = ticks[ticks["run_id"].isin(ids)]["solve_us"].to_numpy()
        line = next(ln for ln in section.splitlines() if ln.startswith(f"| {solver} |"))
        cells = dict(zip(cols, [c.strip() for c in line.split("|")[1:-1]], strict=True))
        assert cells["Solve shgeom [µs]"] == f"{shgeom(solve, 10.0):.1f}"
        assert cells["Solve p95 [µs]"] == f"{np.percentile(solve, 95):.1f}"
        assert cells["Runs"] == "6"


def test_shifted_geometric_mean_matches_qpbenchmark() -> None:
    rng = np.random.default_rng(3)
    v = rng.lognormal(3.0, 1.0, 1000)
    assert shifted_geometric_mean(v) == pytest.approx(shgeom(v, 10.0), rel=1e-12)
    assert shifted_geometric_mean(np.array([5.0, 5.0])) == pytest.approx(5.0)
    assert np.isnan(shifted_geometric_mean(np.array([])))
    with pytest.raises(ValueError):
        shifted_geometric_mean(np.array([-1.0]))


def test_render_is_a_pure_function_of_the_tables(run_dir: Path) -> None:
    summary = read_summary(str(run_dir / "summary.csv"))
    ticks = pd.read_parquet(run_dir / "ticks.parquet")
    manifest = json.loads((run_dir / "manifest.json").read_text())
    shuffled = ticks.sample(frac=1.0, random_state=0)
    assert render(summary, shuffled, manifest) == render(summary, ticks, manifest)
    assert render(summary, ticks, manifest) == (run_dir / "report.md").read_text(encoding="utf-8")


def test_markdown_table_escapes_pipes() -> None:
    assert table(["a", "b"], [("x|y", 1)]) == "| a | b |\n|:--|--:|\n| x\\|y | 1 |\n"


def test_repetitions_give_the_table_i_wall_time_section(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    argv = ["run", "quick", "--duration", "0.2", "--schemes", "voa", "--repeat", "3"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    summary = read_summary(str(out / "summary.csv"))
    assert sorted(summary["repeat"]) == [0, 1, 2]
    text = (out / "report.md").read_text()
    assert "## Wall time over repetitions" in text
    w = summary["wall_s"].to_numpy(dtype=float)
    row = f"| base | voa | {summary['solver'].iloc[0]} | 3 | {w.mean():.4f} | {w.std(ddof=1):.4f} |"
    assert row in text
