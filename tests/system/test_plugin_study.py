"""A study of a plugin scheme and a plugin solver on a plugin path, from a config in a folder
outside the repository with ``plugins: [./my_plugins.py]``: the same summary on ``--jobs 1``,
``--jobs 2`` and a real Dask scheduler with two workers started in another folder (which has no
copy of the plugin: its text travels with the work). A pool whose workers lack an entry point
the client loaded fails the runs, naming it."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from repo_paths import REPO_ROOT

from voabench.results.summary import DETERMINISTIC_COLUMNS

#: the plugin file, one part per kind of plugin (a scheme's part and its name in SCHEMES are
#: all a PairScheme adds)
SOLVER_PART = """\
import qpsolvers

from voabench.plugins import solver


@solver("study_osqp", backend="osqp")
def study_osqp(problem, **options):
    \"\"\"OSQP through qpsolvers, cold, tight.\"\"\"
    return qpsolvers.solve_problem(
        problem, solver="osqp", **{"eps_abs": 1e-9, "eps_rel": 1e-9, **options}
    )
"""

PATH_PART = """\
import numpy as np

from voabench.plugins import Path, PathParams, Positive, Vec3, register_path


@register_path
class StudyArc(Path):
    \"\"\"An arc of a horizontal circle through ``start``, at ``speed`` m/s.\"\"\"

    name = "study_arc"

    class Params(PathParams):
        start: Vec3 = [0.0, -0.25, 0.7]
        radius: Positive = 0.3
        speed: Positive = 0.2

    def __init__(self, start, radius, speed):
        self.start, self.r, self.w = np.asarray(start, dtype=float), radius, speed / radius

    def position(self, t):
        a = self.w * np.asarray(t, dtype=float)
        offset = np.stack([self.r * np.sin(a), self.r * (1 - np.cos(a)), 0 * a], -1)
        return self.start + offset

    def velocity(self, t):
        a = self.w * np.asarray(t, dtype=float)
        v = self.r * self.w
        return np.stack([v * np.cos(a), v * np.sin(a), 0 * a], -1)
"""

SCHEME_PART = """\
import numpy as np

from voabench.plugins import PairScheme, register_scheme


@register_scheme
class StudyBarrier(PairScheme):
    \"\"\"A control barrier: -u^T (J_c theta_dot - v_o) <= gamma (d - d1).\"\"\"

    name = "study_cbf"
    rows_per_pair = 1
    params = {"gamma": 5.0}

    def rows(self, pair):
        g = -(pair.u @ pair.jacobian)
        h = pair.params["gamma"] * (pair.d - pair.d1) - float(pair.u @ pair.obstacle_velocity)
        return g.reshape(1, -1), np.array([h])
"""

PLUGIN = SOLVER_PART + "\n\n" + PATH_PART + "\n\n" + SCHEME_PART
SCHEMES = ["woa", "voa", {"study_cbf": {"gamma": 8.0}}]
#: the scheme column of each entry of SCHEMES
SCHEME_NAMES = ["woa", "voa", "study_cbf"]
SOLVERS = ["study_osqp", "daqp"]

STUDY = """\
name: plugin_study
plugins: [./my_plugins.py]
task: {{path: study_arc, start: [0.0, -0.25, 0.7], radius: 0.3, speed: 0.2, duration: 0.3}}
obstacles: [{{position: [0.05, -0.2, 0.55]}}]
schemes: {schemes}
solvers: {solvers}
ticks_every: 0
sample:
  n: 4
  seed: 7
  vars:
    obstacles.0.position: {{uniform: {{low: [0.0, -0.25, 0.5], high: [0.1, -0.15, 0.6]}}}}
"""


@pytest.fixture()
def study(tmp_path: Path) -> Path:
    folder = tmp_path / "study"
    folder.mkdir()
    (folder / "my_plugins.py").write_text(PLUGIN, encoding="utf-8")
    cfg = folder / "study.yaml"
    cfg.write_text(STUDY.format(schemes=SCHEMES, solvers=SOLVERS), encoding="utf-8")
    assert REPO_ROOT not in folder.resolve().parents
    return cfg


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO_ROOT)}


def _run(cfg: Path, out: Path, *args: str) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "voabench", "run", cfg.name, "--out", str(out), "--quiet", *args],
        cwd=cfg.parent,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask(args: list[str], cwd: Path, log: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", f"distributed.cli.dask_{args[0]}", *args[1:]],
        env=_env(),
        cwd=cwd,
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
    )


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _summary(out: Path) -> pd.DataFrame:
    table = pd.read_parquet(out / "summary.parquet")
    return table[[*DETERMINISTIC_COLUMNS, "sample_index", "obstacles.0.position.0"]]


def test_a_plugin_study_gives_one_summary_on_every_executor(study: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    one, two, dask = tmp_path / "one", tmp_path / "two", tmp_path / "dask"
    _run(study, one)
    _run(study, two, "--jobs", "2")

    elsewhere = tmp_path / "workers"  # the workers' folder: no plugin file in it
    elsewhere.mkdir()
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [
        _dask(
            ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            elsewhere,
            tmp_path / "scheduler.log",
        )
    ]
    try:
        for i in range(2):
            procs.append(
                _dask(
                    ["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                    elsewhere,
                    tmp_path / f"worker{i}.log",
                )
            )
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
        _run(study, dask, "--executor", "dask", "--scheduler", address, "--chunk", "2")
    finally:
        _stop(procs)

    a = _summary(one)
    assert len(a) == 4 * len(SCHEMES) * len(SOLVERS)
    assert (a["status"] == "ok").all(), a[["run_id", "status", "reason"]]
    assert set(a["solver"]) == set(SOLVERS) and set(a["scheme"]) == set(SCHEME_NAMES)
    # the plugin scheme's rows were live: some scene brings the link within d2 of the obstacle
    barrier = a[a["scheme"] == "study_cbf"]
    assert (barrier["min_distance_m"] < 0.1).any(), barrier["min_distance_m"]
    for other in (two, dask):
        pd.testing.assert_frame_equal(a, _summary(other))
        assert (other / "stats.csv").read_text() == (one / "stats.csv").read_text()
    # the plugin solver solves the plugin path's QPs as DAQP does
    by = a.set_index(["sample_index", "scheme", "solver"])["max_pos_err_m"].unstack("solver")
    assert (by["study_osqp"] - by["daqp"]).abs().max() < 1e-6


def test_a_pool_worker_without_an_entry_point_fails_the_runs_naming_it(
    study: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from voabench.config import load_experiment
    from voabench.config.plugins import ENTRY_POINT, Plugin
    from voabench.harness.runner import run_experiment

    monkeypatch.chdir(study.parent)
    experiment = load_experiment(study.name)
    ghost = Plugin("entry point ghost", ENTRY_POINT, "ghost_module", "entry point ghost-dist")
    experiment = replace(experiment, plugins=(*experiment.plugins, ghost))
    out = tmp_path / "ghost"
    run_experiment(experiment, out, jobs=2, progress=False)
    table = pd.read_parquet(out / "summary.parquet")
    assert len(table) == 4 * len(SCHEMES) * len(SOLVERS)
    assert (table["status"] == "failed").all()
    assert table["reason"].str.startswith("plugin entry point ghost of ghost-dist is not").all()
