"""The harness: runs, outputs, failure recording, resume, process pool (voabench.harness)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import qpsolvers
from cli_helpers import write
from qpsolvers import Problem, Solution
from repo_paths import REPO_ROOT

import voabench.solvers as registry
from voabench.cli import main
from voabench.harness.store import stored
from voabench.results.summary import DETERMINISTIC_COLUMNS, SUMMARY_COLUMNS, read_summary
from voabench.solvers.base import SolverAdapter, SolveResult

DAQP = "daqp" if "daqp" in registry.available_adapters() else "qpsolvers:daqp"
OSQP = "osqp" if "osqp" in registry.available_adapters() else "qpsolvers:osqp"
#: the quick config's obstacle: beside link 3 at t = 1.2 s of the paper's circle
NEAR = "[[0.641, -0.062, 0.297]]"

DESIGN = REPO_ROOT / "docs" / "design.md"


def documented_tick_columns(n_arm: int) -> list[str]:
    """The ``ticks.parquet`` columns docs/design.md promises (section 10) for ``n_arm`` joints:
    ``name_1..name_n`` and ``name_1..name_n+2`` spelt out."""
    text = " ".join(DESIGN.read_text(encoding="utf-8").split())
    listed = text.split("`ticks.parquet` columns (at least): ", 1)[1].split(". ", 1)[0]
    out: list[str] = []
    for item in listed.split(", "):
        ranged = re.fullmatch(r"(\w+)_1\.\.\1_n(?:\+(\d+))?", item)
        if ranged is None:
            out.append(item)
        else:
            last = n_arm + int(ranged.group(2) or 0)
            out.extend(f"{ranged.group(1)}_{i}" for i in range(1, last + 1))
    return out


#: the summary columns docs/design.md promises (section 10)
CONTRACT_SUMMARY_COLUMNS = [
    "run_id",
    "scenario",
    "scheme",
    "solver",
    "mode",
    "ticks",
    "status",
    "max_pos_err_m",
    "rms_pos_err_m",
    "final_pos_err_m",
    "min_distance_m",
    "collided",
    "infeasible_ticks",
    "max_eq_residual",
    "max_ineq_violation",
    "max_bound_violation",
    "solve_us_median",
    "solve_us_p95",
    "tick_us_median",
    "wall_s",
    "max_dev_ref",
]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("quick") / "out"
    assert main(["run", "quick", "--solvers", DAQP, "--out", str(out), "--quiet"]) == 0
    return out


def test_run_writes_all_five_outputs(quick_run: Path) -> None:
    for name in ("summary.csv", "ticks.parquet", "report.md", "manifest.json"):
        assert (quick_run / name).is_file() and (quick_run / name).stat().st_size > 0
    figures = sorted(p.name for p in (quick_run / "figures").glob("*.png"))
    assert figures == [
        "activity_base.png",
        "min_distance_base.png",
        "path3d_base.png",
        "performance_profile.png",
        "pos_error_base.png",
        "rates_base.png",
        "solve_time.png",
    ]
    svgs = sorted(p.name for p in (quick_run / "figures").glob("*.svg"))
    assert svgs == [f.replace(".png", ".svg") for f in figures]
    summary = read_summary(str(quick_run / "summary.csv"))
    assert list(summary.columns) == list(SUMMARY_COLUMNS)
    assert set(CONTRACT_SUMMARY_COLUMNS) <= set(summary.columns)
    ticks = pd.read_parquet(quick_run / "ticks.parquet")
    documented = documented_tick_columns(6)
    assert "theta_6" in documented and "theta_dot_8" in documented and "tick_us" in documented
    assert set(documented) <= set(ticks.columns)
    assert [c for c in ticks.columns if c.startswith("d_o0_l")] == [
        f"d_o0_l{k}" for k in range(1, 7)
    ]
    assert len(ticks) == 3 * 2000 and list(summary["ticks"]) == [2000] * 3
    manifest = json.loads((quick_run / "manifest.json").read_text())
    assert manifest["config"]["name"] == "quick" and len(manifest["config"]["hash"]) == 64
    assert manifest["packages"]["numpy"] and manifest["machine"]["python"]
    assert [s["name"] for s in manifest["solvers"]] == [DAQP]


def test_quick_config_reproduces_the_papers_qualitative_result(quick_run: Path) -> None:
    summary = read_summary(str(quick_run / "summary.csv")).set_index("scheme")
    assert (
        summary.loc["woa", "outcome"] == "collided" and summary.loc["woa", "min_distance_m"] < 0.05
    )
    assert (
        summary.loc["toa", "outcome"] == "lost_path"
        and summary.loc["toa", "infeasible_ticks"] > 100
    )
    assert summary.loc["voa", "outcome"] == "success"
    assert (
        summary.loc["voa", "min_distance_m"] >= 0.05 and summary.loc["voa", "max_pos_err_m"] < 1e-4
    )
    assert summary.loc["voa", "infeasible_ticks"] == 0


def test_summary_is_recomputed_from_the_tick_rows(quick_run: Path) -> None:
    summary = read_summary(str(quick_run / "summary.csv")).set_index("run_id")
    ticks = pd.read_parquet(quick_run / "ticks.parquet")
    assert list(ticks["run_id"].unique()) == list(summary.index)
    for run_id, t in ticks.groupby("run_id", sort=False):
        row = summary.loc[run_id]
        err = t["pos_err_m"].to_numpy()
        assert row["ticks"] == len(t) and list(t["tick"]) == list(range(len(t)))
        assert row["max_pos_err_m"] == pytest.approx(max(err), rel=1e-12)
        assert row["rms_pos_err_m"] == pytest.approx(float(np.sqrt(np.mean(err * err))), rel=1e-12)
        assert row["final_pos_err_m"] == pytest.approx(err[-1], rel=1e-12)
        pair = t[[c for c in t.columns if c.startswith("d_o")]].to_numpy()
        np.testing.assert_allclose(t["min_distance_m"], pair.min(axis=1), rtol=0, atol=0)
        assert row["min_distance_m"] == pytest.approx(pair.min(), rel=1e-12)
        assert bool(row["collided"]) == (pair.min() < row["d1"])
        assert row["infeasible_ticks"] == int((~t["found"]).sum())
        assert row["relaxed_ticks"] == int((t["status"] == "relaxed").sum())
        assert row["max_eq_residual"] == pytest.approx(t["eq_residual"].max(), rel=1e-12)
        assert row["solve_us_median"] == pytest.approx(float(np.median(t["solve_us"])), rel=1e-12)
        assert row["tick_us_median"] == pytest.approx(float(np.median(t["tick_us"])), rel=1e-12)
        np.testing.assert_allclose(
            t["pos_err_m"],
            np.linalg.norm(
                t[["r_x", "r_y", "r_z"]].to_numpy() - t[["rd_x", "rd_y", "rd_z"]].to_numpy(), axis=1
            ),
            atol=1e-15,
        )


# --- failures are recorded, the sweep goes on ---------------------------------------------------


class _DaqpThen(SolverAdapter):
    """DAQP for the first ``good`` ticks, then the subclass's misbehaviour."""

    backend = "test"
    supports_warm_start = False
    persistent = False
    good = 50

    def reset(self) -> None:
        self.k = 0

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        self.k = getattr(self, "k", 0) + 1
        if self.k > self.good:
            return self.misbehave(problem)
        return SolveResult(qpsolvers.solve_problem(problem, solver="daqp"), "solved", -1, 1000)

    def misbehave(self, problem: Problem) -> SolveResult:
        raise NotImplementedError


class CrashingAdapter(_DaqpThen):
    name = "test_crash"

    def misbehave(self, problem: Problem) -> SolveResult:
        raise RuntimeError("backend exploded")


class NaNAdapter(_DaqpThen):
    name = "test_nan"

    def misbehave(self, problem: Problem) -> SolveResult:
        sol = Solution(problem)
        sol.x, sol.found = np.full(8, np.nan), True
        return SolveResult(sol, "solved", -1, 1000)


@pytest.fixture
def misbehaving(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.ADAPTERS, "test_crash", CrashingAdapter)
    monkeypatch.setitem(registry.ADAPTERS, "test_nan", NaNAdapter)


def test_a_crash_or_a_nonfinite_state_fails_only_its_run(misbehaving: None, tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        f"task: {{duration: 0.2}}\nschemes: [woa, voa]\nsolvers: [test_crash, test_nan, {DAQP}]\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    s = read_summary(str(out / "summary.csv")).set_index("run_id")
    assert len(s) == 6
    for scheme in ("woa", "voa"):
        crash, nan, ok = (s.loc[f"base/{scheme}/{n}"] for n in ("test_crash", "test_nan", DAQP))
        assert crash["status"] == "failed" and crash["outcome"] == "failed"
        assert "solver crashed at tick 50" in crash["reason"]
        assert "RuntimeError: backend exploded" in crash["reason"]
        assert crash["ticks"] == 51
        assert nan["status"] == "failed" and "non-finite state after tick 50" in nan["reason"]
        assert nan["ticks"] == 51
        assert ok["status"] == "ok" and ok["outcome"] == "success" and ok["ticks"] == 200
    report = (out / "report.md").read_text()
    assert "### Failures" in report and "backend exploded" in report


def test_a_crash_in_replay_fails_only_that_solver(misbehaving: None, tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        f"task: {{duration: 0.2}}\nschemes: [voa]\nmode: replay\nreference: {DAQP}\n"
        f"solvers: [test_crash, {DAQP}, {OSQP}]\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    s = read_summary(str(out / "summary.csv")).set_index("solver")
    assert s.loc["test_crash", "status"] == "failed"
    assert (
        "solver crashed at tick 50: RuntimeError: backend exploded" in s.loc["test_crash", "reason"]
    )
    assert s.loc[DAQP, "status"] == "ok" and s.loc[DAQP, "max_dev_ref"] < 1e-9
    assert s.loc[OSQP, "status"] == "ok" and np.isfinite(s.loc[OSQP, "max_dev_ref"])
    assert set(s["mode"]) == {"replay"} and set(s["reference"]) == {DAQP}
    ticks = pd.read_parquet(out / "ticks.parquet")
    assert {"dev_ref", "obj_gap", "primal_residual"} <= set(ticks.columns)


def test_a_setup_error_at_run_time_is_recorded(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import voabench.harness.execute as execute

    real = execute.build_scene

    def build(s, scheme, seed):
        if s.name == "unreachable":
            raise ValueError("the start point is out of reach")
        return real(s, scheme, seed)

    monkeypatch.setattr(execute, "build_scene", build)
    cfg = write(
        tmp_path,
        f"task: {{duration: 0.1}}\nschemes: [voa]\nsolvers: [{DAQP}]\n"
        "scenarios: [{name: unreachable}, {name: fine}]\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    s = read_summary(str(out / "summary.csv")).set_index("scenario")
    assert s.loc["unreachable", "reason"] == "setup: ValueError: the start point is out of reach"
    assert s.loc["unreachable", "ticks"] == 0 and s.loc["fine", "outcome"] == "success"


# --- resume, interruption, the process pool --------------------------------------------------


def test_resume_skips_finished_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = write(tmp_path, f"task: {{duration: 0.1}}\nschemes: [woa, voa]\nsolvers: [{DAQP}]\n")
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    first = (out / "summary.csv").read_text()
    import voabench.harness.executors as executors

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a finished run was executed again")

    monkeypatch.setattr(executors, "run_chunk", refuse)
    assert main(["run", cfg, "--out", str(out), "--quiet", "--resume"]) == 0
    assert (out / "summary.csv").read_text() == first
    # a changed config invalidates the stored runs it changes
    monkeypatch.undo()
    assert (
        main(["run", cfg, "--out", str(out), "--quiet", "--resume", "--schemes", "voa", "toa"]) == 0
    )
    assert list(read_summary(str(out / "summary.csv"))["scheme"]) == ["voa", "toa"]


SWEEP = (
    f"name: kill\ntask: {{duration: 4.0}}\nschemes: [voa]\nsolvers: [{DAQP}]\nobstacles: {NEAR}\n"
    "sweep: {avoidance.d2: [0.08, 0.085, 0.09, 0.095, 0.1, 0.105, 0.11, 0.115, 0.12, 0.125]}\n"
)


def _wait_for_parts(
    runs: Path, n: int, proc: subprocess.Popen, timeout: float = 120.0, pattern: str = "*.parquet"
) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if runs.is_dir() and len(list(runs.glob(pattern))) >= n:
            return
        if proc.poll() is not None:
            raise AssertionError(
                f"the sweep ended before it could be interrupted: {proc.stderr.read()}"
            )
        time.sleep(0.01)
    raise AssertionError("no run finished in time")


def test_killed_pool_sweep_resumes_to_the_same_summary(tmp_path: Path) -> None:
    cfg = write(tmp_path, SWEEP)
    whole = tmp_path / "whole"
    assert main(["run", cfg, "--out", str(whole), "--quiet"]) == 0
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "voabench.cli",
            "run",
            cfg,
            "--out",
            str(killed),
            "--jobs",
            "2",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_for_parts(killed / "runs", 2, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    kept = {p.name: p.stat().st_mtime_ns for p in (killed / "runs").glob("*.parquet")}
    assert 2 <= len(kept) < 10, "the sweep was not interrupted midway"
    assert not (killed / "summary.csv").exists()
    assert main(["run", cfg, "--out", str(killed), "--jobs", "2", "--quiet", "--resume"]) == 0
    for name, mtime in kept.items():
        assert (killed / "runs" / name).stat().st_mtime_ns == mtime
    assert not [p for p in (killed / "runs").iterdir() if ".tmp-" in p.name]
    a = read_summary(str(whole / "summary.csv"))[list(DETERMINISTIC_COLUMNS)]
    b = read_summary(str(killed / "summary.csv"))[list(DETERMINISTIC_COLUMNS)]
    pd.testing.assert_frame_equal(a, b)
    ta = pd.read_parquet(whole / "ticks.parquet").drop(columns=["build_us", "solve_us", "tick_us"])
    tb = pd.read_parquet(killed / "ticks.parquet").drop(columns=["build_us", "solve_us", "tick_us"])
    pd.testing.assert_frame_equal(ta, tb)


def test_sigterm_stops_a_pool_sweep_and_keeps_finished_runs(tmp_path: Path) -> None:
    cfg = write(tmp_path, SWEEP)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "voabench.cli",
            "run",
            cfg,
            "--out",
            str(out),
            "--jobs",
            "2",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for_parts(out / "runs", 1, proc, pattern="part-*.parquet")  # a run is stored
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:  # never leave the sweep running past the test
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    # the message counts the runs that are really stored, no more
    n_stored = len(stored(out))
    assert n_stored >= 1, (err, sorted(p.name for p in (out / "runs").iterdir()))
    assert f"interrupted: {n_stored} of 10 run(s) are kept in {out / 'runs'}" in err, err
    assert list((out / "runs").glob("*.parquet")) and not (out / "summary.csv").exists()


class _InterruptAfter:
    """An executor that delivers the first ``n`` chunks, then meets Ctrl-C."""

    def __init__(self, n: int) -> None:
        self.n = n

    def run(self, chunks, on_result) -> None:  # type: ignore[no-untyped-def]
        from voabench.harness.execute import run_chunk

        for k, chunk in enumerate(chunks):
            if k == self.n:
                raise KeyboardInterrupt
            on_result(chunk, run_chunk(chunk))


@pytest.mark.parametrize("delivered", [0, 1])
def test_an_interrupt_says_how_many_runs_are_kept(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    delivered: int,
) -> None:
    import voabench.harness.runner as runner

    monkeypatch.setattr(runner, "make_executor", lambda *a, **k: _InterruptAfter(delivered))
    cfg = write(tmp_path, SWEEP)
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet", "--duration", "0.02"]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    n_stored = len(stored(out)) if (out / "runs").is_dir() else 0
    assert n_stored == delivered  # chunks of one run each here
    if delivered == 0:
        assert "interrupted before any of the 10 run(s) finished; nothing was kept" in err, err
    else:
        assert f"interrupted: 1 of 10 run(s) are kept in {out / 'runs'}" in err, err


# --- scenario features -------------------------------------------------------------------------


def test_seeds_jitter_and_repeats(tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        f"task: {{duration: 0.05}}\nschemes: [voa]\nsolvers: [{DAQP}]\n"
        "initial: {jitter: {theta: 0.01}}\nseeds: [1, 2]\nrepeat: 2\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    s = read_summary(str(out / "summary.csv"))
    assert list(s["run_id"]) == [
        "base/voa/" + DAQP + suffix
        for suffix in ("/seed1/rep0", "/seed1/rep1", "/seed2/rep0", "/seed2/rep1")
    ]
    ticks = pd.read_parquet(out / "ticks.parquet")
    first = ticks[ticks["tick"] == 0].set_index("run_id")["theta_1"]
    assert first.iloc[0] == first.iloc[1] != first.iloc[2] == first.iloc[3]
    det = [c for c in DETERMINISTIC_COLUMNS if c not in ("run_id", "repeat")]
    pd.testing.assert_series_equal(s.loc[0, det], s.loc[1, det], check_names=False)


def test_mount_auto_starts_the_end_effector_on_the_path(tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        f"task: {{duration: 0.01, center: [0.2, 0.1, 0.55]}}\nschemes: [woa]\n"
        f"solvers: [{DAQP}]\nrobot: {{mount: [0.1, 0.05, auto]}}\nobstacles: []\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    ticks = pd.read_parquet(out / "ticks.parquet")
    assert ticks["pos_err_m"].iloc[0] < 1e-12 and ticks["r_z"].iloc[0] == pytest.approx(0.55)
    s = read_summary(str(out / "summary.csv"))
    assert s.loc[0, "min_distance_m"] == np.inf and not s.loc[0, "collided"]


def test_ticks_every_stores_a_sample_and_keeps_the_full_summary(tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        f"task: {{duration: 0.205}}\nschemes: [woa, voa]\nsolvers: [{DAQP}]\nobstacles: {NEAR}\n",
    )
    full, thin = tmp_path / "full", tmp_path / "thin"
    assert main(["run", cfg, "--out", str(full), "--quiet"]) == 0
    assert main(["run", cfg, "--out", str(thin), "--quiet", "--ticks-every", "50"]) == 0
    t_full = pd.read_parquet(full / "ticks.parquet")
    t_thin = pd.read_parquet(thin / "ticks.parquet")
    for run_id, t in t_thin.groupby("run_id", sort=False):
        assert list(t["tick"]) == [0, 50, 100, 150, 200, 204]
        want = t_full[(t_full["run_id"] == run_id) & t_full["tick"].isin(t["tick"])]
        cols = [c for c in t.columns if not c.endswith("_us")]  # timings differ run to run
        pd.testing.assert_frame_equal(
            t[cols].reset_index(drop=True), want[cols].reset_index(drop=True)
        )
    s_full = read_summary(str(full / "summary.csv"))
    s_thin = read_summary(str(thin / "summary.csv"))
    pd.testing.assert_frame_equal(
        s_full[list(DETERMINISTIC_COLUMNS)], s_thin[list(DETERMINISTIC_COLUMNS)]
    )
    assert "one tick in 50" in (thin / "report.md").read_text()
    none = tmp_path / "none"
    assert main(["run", cfg, "--out", str(none), "--quiet", "--ticks-every", "0"]) == 0
    assert len(pd.read_parquet(none / "ticks.parquet")) == 0
    s_none = read_summary(str(none / "summary.csv"))
    pd.testing.assert_frame_equal(
        s_full[list(DETERMINISTIC_COLUMNS)], s_none[list(DETERMINISTIC_COLUMNS)]
    )
    assert main(["run", cfg, "--out", str(tmp_path / "bad"), "--quiet", "--ticks-every", "-1"]) == 2
    bad = write(tmp_path, "ticks_every: -1\n", "bad.yaml")
    assert main(["validate", bad]) == 2
