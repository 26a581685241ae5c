"""The voabench command line: commands, --help, exit codes, bad input, qpbenchmark export."""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from cli_helpers import one_line_error, write

from voabench.cli import main
from voabench.solvers import available_adapters

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
VOABENCH = [sys.executable, "-m", "voabench.cli"]


@pytest.mark.parametrize("command", ["run", "report", "solvers", "validate", "export-qps"])
def test_help_on_every_command(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([command, "--help"]) == 0
    assert "usage: voabench " + command in capsys.readouterr().out


def test_top_level_help_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("run", "report", "solvers", "validate", "export-qps", "bench"):
        assert command in out


GOOD = f"task: {{duration: 0.05}}\nschemes: [voa]\nsolvers: [{DAQP}]\n"
SHORT = "task: {duration: 0.05}\n"
VOA = f"schemes: [voa]\nsolvers: [{DAQP}]\n"

BAD_CONFIGS = {
    "yaml syntax": ("task: {duration: 0.05\nschemes: [voa]\n", "YAML error at line"),
    "unknown key": (GOOD + "robot: {wheel_raduis: 0.1}\n", "unknown key 'robot.wheel_raduis'"),
    "wrong type": (
        GOOD + "avoidance: {d1: near}\n",
        "avoidance.d1: input should be a valid number",
    ),
    "unknown scheme": (
        SHORT + f"solvers: [{DAQP}]\nschemes: [voa, zoa]\n",
        "schemes: unknown scheme 'zoa'",
    ),
    "unknown solver": (
        SHORT + "solvers: [nosuchsolver]\n",
        "solvers: solver 'nosuchsolver' is unknown",
    ),
    "not installed": (
        SHORT + "solvers: ['qpsolvers:gurobi']\n",
        "solvers: solver 'qpsolvers:gurobi' is not installed",
    ),
    "d1 >= d2": (
        GOOD + "avoidance: {d1: 0.2, d2: 0.1}\n",
        "avoidance.d1 must be below avoidance.d2 (0.2 >= 0.1)",
    ),
    "dt <= 0": (GOOD + "control: {dt: 0}\n", "control.dt: input should be greater than 0"),
    "duration <= 0": (
        VOA + "task: {duration: -2}\n",
        "task.duration: input should be greater than 0",
    ),
    "nan in a vector": (
        GOOD + "obstacles: [[0.4, .nan, 0.8]]\n",
        "obstacles[0].position: must be finite",
    ),
    "wrong length": (
        GOOD + "initial: {theta_pi: [1, 2, 3]}\n",
        "initial.theta_pi: must have 6 entries",
    ),
    "short vector": (
        VOA + "task: {center: [0, 0.7], duration: 0.05}\n",
        "task.center: must have 3 entries, got 2",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_exits_2_with_one_line_and_writes_nothing(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, expected = BAD_CONFIGS[case]
    cfg = write(tmp_path, text)
    out = tmp_path / "out"
    for command in (
        ["run", cfg, "--out", str(out), "--quiet"],
        ["validate", cfg],
        ["export-qps", cfg, "--out", str(out)],
    ):
        assert main(command) == 2
        line = one_line_error(capsys)
        assert line.startswith("config error: ") and expected in line, line
        assert not out.exists()


def test_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "nope.yaml"), "--out", str(out)]) == 2
    line = one_line_error(capsys)
    assert "nope.yaml: no such file" in line and "embedded: " in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["run", "quick", "--jobs", "0"], "--jobs: must be at least 1"),
        (["run", "quick", "--duration", "-1"], "--duration: must be a positive number"),
        (["run", "quick", "--duration", "nan"], "--duration: must be a positive number"),
        (["run", "quick", "--colour", "red"], "unrecognized arguments: --colour red"),
        (["run"], "the following arguments are required: CONFIG"),
        (
            ["run", "quick", "--schemes", "voa,zoa", "--solvers", DAQP],
            "schemes: unknown scheme 'zoa'",
        ),
        (["run", "quick", "--solvers", "gurobi"], "solvers: solver 'gurobi' is unknown"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (["export-qps", "quick"], "the following arguments are required: --out"),
    ],
)
def test_bad_arguments_exit_2(
    args: list[str],
    expected: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    line = one_line_error(capsys)
    assert expected in line, line
    assert not (tmp_path / "results").exists()


def test_report_on_a_missing_directory_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["report", str(tmp_path / "none")]) == 2
    assert "no such directory" in one_line_error(capsys)
    assert main(["report", str(tmp_path)]) == 2
    assert "no summary.csv" in one_line_error(capsys)


def test_exit_codes_in_a_real_process(tmp_path: Path) -> None:
    cfg = write(tmp_path, "task: {duration: 0.05\n")
    res = subprocess.run(
        [*VOABENCH, "run", cfg, "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
    assert res.stderr.startswith(f"config error: {cfg}: YAML error at line")
    assert not (tmp_path / "o").exists()


def test_solvers_lists_backends(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solvers"]) == 0
    out = capsys.readouterr().out
    header = out.splitlines()[0].split()
    assert header[:3] == ["name", "backend", "version"] and "installed" in header
    for name in ("lvi_pdnn", "osqp", "clarabel", "piqp", "proxqp", "daqp", "reference"):
        assert any(line.split()[0] == name for line in out.splitlines()[1:] if line.strip())
    assert "accuracy profiles:" in out


def test_validate_shows_the_matrix_and_dumps_yaml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = write(tmp_path, GOOD + "sweep: {avoidance.d2: [0.08, 0.1]}\n")
    assert main(["validate", cfg, "--schemes", "woa", "voa", "--dump"]) == 0
    out = capsys.readouterr().out
    assert "4 run(s)" in out and "scenario 'avoidance.d2=0.08'" in out
    dumped = yaml.safe_load(out[out.index("name:") :])
    assert [s["schemes"] for s in dumped["scenarios"]] == [["woa", "voa"]] * 2


def test_bench_forwards_its_arguments(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[list[str]] = []
    fake = types.ModuleType("voabench.workflows.bench")
    fake.main = lambda argv: seen.append(argv) or 0  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "voabench.workflows.bench", fake)
    assert main(["bench", "cfg.yaml", "--out", "x", "--help"]) == 0
    assert seen == [["cfg.yaml", "--out", "x", "--help"]]


def test_bench_without_the_module_exits_1(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "voabench.workflows.bench", None)
    assert main(["bench"]) == 1
    assert "voabench.workflows.bench is not available" in one_line_error(capsys)


def test_bench_tables_on_a_short_run(tmp_path: Path) -> None:
    """The benchmark's tables, end to end on 50 ticks (its figures are not checked: timings)."""
    from voabench.workflows.bench import main as bench_main

    solvers = [s for s in ("daqp", "piqp") if s in available_adapters()]
    args = [
        "--duration",
        "0.05",
        "--schemes",
        "voa",
        "--solvers",
        *solvers,
        "--repeat",
        "1",
        "--skip",
        "compile",
        "study",
        "--out",
        str(tmp_path),
    ]
    assert bench_main(args) == 0
    table = pd.read_csv(tmp_path / "closed_loop.csv")
    # the scene with bodies (the rider, self-collision) is timed with DAQP beside the circle
    bodies = table[table["scene"] != "paper_circle/base"]
    assert set(bodies.scene) == {"wheelchair_rider/base+self_collision"}
    assert list(bodies.loop) == ["python", "compiled"] and (bodies.solver == "daqp").all()
    loop = table[table["scene"] == "paper_circle/base"]
    assert list(loop[loop["loop"] == "python"].solver) == solvers and (loop["ticks"] == 50).all()
    # DAQP also with the compiled loop, on the same scene, its tick as a fraction of Python's
    compiled = loop[loop["loop"] == "compiled"]
    assert list(compiled.solver) == [s for s in solvers if s == "daqp"]
    assert (compiled.tick_vs_python > 0).all() and loop.tick_vs_python.isna().sum() == len(solvers)
    assert (loop["unsolved_ticks"] == 0).all() and (loop["tick_us_median"] > 0).all()
    nvg = pd.read_csv(tmp_path / "native_vs_generic.csv").set_index("solver")
    assert (nvg["max_dev_native_generic"] <= 1e-4).all()
    if "piqp" in nvg.index:  # PIQP reports its own time; DAQP does not
        assert nvg.loc["piqp", "backend_us_median"] > 0
        assert np.isfinite(nvg.loc["piqp", "speedup_bound"])
    if "daqp" in nvg.index:
        assert np.isnan(nvg.loc["daqp", "backend_us_median"])
    lvi = pd.read_csv(tmp_path / "lvi_pdnn.csv")
    assert lvi.loc[0, "max_dev_reference"] <= 1e-6


def test_bench_study_table_counts_every_run_with_each_executor() -> None:
    import gc

    from voabench.workflows.bench import study_table

    df = study_table(8, duration=0.05)
    assert list(df["workers"]) == [1, 1, 2, 2, 1, 2] and (df["runs"] == 8).all()
    assert df.loc[0, "executor"] == "this process, warm"
    assert np.isnan(df.loc[0, "parallel_efficiency"])
    assert df.loc[1, "parallel_efficiency"] == pytest.approx(1.0)
    assert df.loc[4, "parallel_efficiency"] == pytest.approx(1.0)
    assert (df["runs_per_s"] > 0).all() and (df["overhead_ms_per_run"][:4] > 0).all()
    # the whole processes: launch to exit, longer than the same runs inside this process
    assert df["executor"][4:].str.contains("launch to exit").all()
    assert (df["fixed_s"][4:] > 0).all() and df["fixed_s"][:4].isna().all()
    assert gc.get_freeze_count() == 0  # the warm row leaves this process's collector as it was
    rate = df["runs"] / df["wall_s"]
    assert list(rate) == pytest.approx(list(df["runs_per_s"]))
