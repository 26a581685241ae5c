"""Every example of ``examples/plugins/`` run as a user would: the folder copied outside the
repository, each config validated and run there with ``python -m voabench`` (short runs), and
the example solvers checked with the conformance kit from a test file of the user's own."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from repo_paths import REPO_ROOT

EXAMPLES = REPO_ROOT / "examples" / "plugins"
CONFIGS = sorted(p.name for p in EXAMPLES.glob("*.yaml"))

#: seconds of each example run: a few hundred ticks show that it runs and avoids nothing yet
DURATION = "0.3"

USER_TEST = """\
from voabench.testing import check_solver

import my_solvers  # registers osqp_cold and osqp_warm


def test_my_solvers():
    for name in ("osqp_cold", "osqp_warm"):
        check_solver(name)
"""


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("user") / "plugins"
    shutil.copytree(EXAMPLES, folder, ignore=shutil.ignore_patterns("__pycache__"))
    assert REPO_ROOT not in folder.resolve().parents
    return folder


def _voabench(folder: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "voabench", *args],
        cwd=folder,
        env={**os.environ, "PYTHONPATH": str(REPO_ROOT)},  # voabench "installed", nothing else
        capture_output=True,
        text=True,
        timeout=900,
    )


def test_the_examples_include_a_solver_a_path_a_waypoint_task_and_a_robot() -> None:
    assert {"my_solvers.yaml", "my_paths.yaml", "waypoints_task.yaml", "panda.yaml"} <= set(CONFIGS)


@pytest.mark.parametrize("config", CONFIGS)
def test_an_example_config_validates_and_runs_outside_the_repository(
    user_folder: Path, config: str
) -> None:
    done = _voabench(user_folder, "validate", config)
    assert done.returncode == 0, done.stderr
    assert "valid" in done.stdout
    out = user_folder.parent / f"out_{Path(config).stem}"
    done = _voabench(
        user_folder, "run", config, "--out", str(out), "--quiet", "--duration", DURATION
    )
    assert done.returncode == 0, done.stderr
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) > 0
    assert (summary["status"] == "ok").all(), summary[["run_id", "status", "reason"]]
    assert (summary["ticks"] == summary["expected_ticks"]).all()


def test_the_example_solvers_pass_the_kit_in_a_users_own_test(user_folder: Path) -> None:
    (user_folder / "test_my_solvers.py").write_text(USER_TEST, encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_my_solvers.py"],
        cwd=user_folder,
        env={**os.environ, "PYTHONPATH": f"{REPO_ROOT}{os.pathsep}{user_folder}"},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 passed" in done.stdout


def test_voabench_solvers_lists_the_example_solvers_with_their_file(user_folder: Path) -> None:
    done = _voabench(user_folder, "solvers", "--plugins", "my_solvers.py")
    assert done.returncode == 0, done.stderr
    rows = {line.split()[0]: line.split() for line in done.stdout.splitlines() if line.strip()}
    origin = str((user_folder / "my_solvers.py").resolve())
    assert rows["osqp_cold"][-1] == origin and rows["osqp_warm"][-1] == origin
    assert rows["osqp_warm"][3:5] == ["yes", "yes"]  # warm start, persistent
    assert rows["daqp"][-1] == "built-in"
