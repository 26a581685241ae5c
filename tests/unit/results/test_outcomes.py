"""A run's outcome says what happened: a solver option the backend rejects is a config error, a
backend failure is a failed run (never an infeasible QP), and a run that needed the
infeasibility policy is not a success."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_helpers import one_line_error, write
from qpsolvers import Problem, Solution

from voabench import solvers as registry
from voabench.cli import main
from voabench.harness.scene import build_scene
from voabench.results.summary import read_summary
from voabench.sim import run_closed_loop
from voabench.solvers import available_adapters, make_adapter
from voabench.solvers.base import SolverAdapter, SolveResult

DAQP = "daqp" if "daqp" in available_adapters() else "qpsolvers:daqp"
#: the quick config's scene for a fraction of a second
SHORT = (
    "task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 0.3}\n"
    "obstacles: [[0.641, -0.062, 0.297]]\n"
)


# --- options the backend rejects: exit 2 before any tick -----------------------------------------

#: (adapter, option, value, text of the backend's own reason)
BAD_OPTIONS = [
    ("osqp", "bogus_option", 3, "Unrecognized settings"),
    ("osqp", "eps_abs", -1, "eps_abs must be nonnegative"),
    ("piqp", "eps_abs", -1, "INVALID_SETTINGS"),
    ("piqp", "bogus_option", 3, "no setting 'bogus_option'"),
    ("proxqp", "eps_abs", -1, "unsolved"),
    ("proxqp", "bogus_option", 3, "no setting 'bogus_option'"),
    ("daqp", "iter_limit", -5, "iteration limit"),
    ("daqp", "bogus_option", 3, "no setting 'bogus_option'"),
    ("clarabel", "max_iter", -3, "out of range"),
    ("clarabel", "bogus_option", 3, "no setting 'bogus_option'"),
    ("lvi_pdnn", "max_iter", -3, "max_iter must be"),
    ("lvi_pdnn", "bogus_option", 3, "unknown option"),
    ("reference", "bogus_option", 3, "unrecognized solver setting 'bogus_option'"),
    ("qpsolvers:scs", "not_an_option", 1, "invalid keyword argument"),
    ("qpsolvers:osqp", "eps_abs", -1, "eps_abs must be nonnegative"),
]


def _installed(name: str) -> bool:
    return name in available_adapters()


@pytest.mark.parametrize(("adapter", "key", "value", "why"), BAD_OPTIONS)
def test_make_adapter_rejects_an_option_its_backend_rejects(
    adapter: str, key: str, value: object, why: str
) -> None:
    if not _installed(adapter):
        pytest.skip(f"{adapter} not installed")
    with pytest.raises(ValueError, match=f"option {key}={value!r} rejected by {adapter}") as info:
        make_adapter(adapter, **{key: value})
    assert why in str(info.value)


@pytest.mark.parametrize(
    ("adapter", "options"),
    [
        ("osqp", {"eps_abs": 1e-5, "max_iter": 200}),
        ("piqp", {"max_iter": 50}),
        ("proxqp", {"eps_abs": 1e-6, "warm_max_iter": 50}),
        ("daqp", {"iter_limit": 100}),
        ("clarabel", {"max_iter": 50}),
        ("lvi_pdnn", {"mode": "continuous"}),
        ("reference", {"polish": False}),
    ],
)
def test_make_adapter_accepts_good_options(adapter: str, options: dict) -> None:
    if not _installed(adapter):
        pytest.skip(f"{adapter} not installed")
    assert make_adapter(adapter, **options).options == options


def test_of_several_options_the_rejected_one_is_named() -> None:
    with pytest.raises(ValueError, match="option max_iter=-1 rejected by osqp"):
        make_adapter("osqp", eps_abs=1e-5, max_iter=-1, polishing=False)


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize(
    ("entry", "key"),
    [
        ("{osqp: {bogus_option: 3}}", "bogus_option"),
        ("{osqp: {eps_abs: -1}}", "eps_abs"),
        ("{piqp: {eps_abs: -1}}", "eps_abs"),
        ("{proxqp: {eps_abs: -1}}", "eps_abs"),
        ("{daqp: {iter_limit: -5}}", "iter_limit"),
        ("{clarabel: {max_iter: -3}}", "max_iter"),
        ("{'qpsolvers:scs': {not_an_option: 1}}", "not_an_option"),
    ],
)
def test_a_rejected_solver_option_exits_2_naming_solver_and_option(
    command: str, entry: str, key: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    label = entry[1:].split(": {")[0].strip("'")
    if not _installed(label):
        pytest.skip(f"{label} not installed")
    cfg = write(tmp_path, SHORT + f"schemes: [voa]\nsolvers: [{entry}]\n")
    out = tmp_path / "out"
    args = [command, cfg] + (["--out", str(out), "--quiet"] if command == "run" else [])
    assert main(args) == 2
    line = one_line_error(capsys)
    assert f"solvers.{label}" in line and f"option {key}=" in line
    assert not out.exists()


# --- a backend error at run time is a failed run ---


@pytest.mark.parametrize(
    ("adapter", "options", "why"),
    [
        ("osqp", {"bogus_option": 3}, "Unrecognized settings"),
        ("proxqp", {"bogus_option": 3}, "no setting 'bogus_option'"),
        ("piqp", {"eps_abs": -1.0}, "INVALID_SETTINGS"),
        ("clarabel", {"max_iter": -3}, "out of range"),
    ],
)
def test_a_backend_error_at_run_time_fails_the_run_with_its_message(
    adapter: str, options: dict, why: str
) -> None:
    """The adapter is built directly (no option check), so the backend's refusal comes at the
    first tick: the run stops there as failed, the infeasibility policy never runs."""
    if not _installed(adapter):
        pytest.skip(f"{adapter} not installed")
    from voabench.config import load_experiment

    scenario = load_experiment("quick", {"task.duration": 0.3}).scenarios[0]
    scene = build_scene(scenario, "voa", 0)
    solver = registry.ADAPTERS[adapter](**options)
    result = run_closed_loop(scene.builder, scene.path, solver, scene.initial, scene.control)
    assert result.status == "failed"
    assert "solver error at tick 0" in result.reason and why in result.reason
    assert result.n_ticks == 1
    assert (result.ticks["status"] != "relaxed").all()


class _Refusing(SolverAdapter):
    """A backend that solves 20 ticks with DAQP and then reports invalid settings."""

    name = "test_refusing"
    backend = "test"
    supports_warm_start = False
    persistent = False

    def reset(self) -> None:
        self.k = 0

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        self.k = getattr(self, "k", 0) + 1
        if self.k > 20:
            sol = Solution(problem)
            sol.found = False
            return SolveResult(sol, "INVALID_SETTINGS: rho must be positive", -1, 0, error=True)
        import qpsolvers

        return SolveResult(qpsolvers.solve_problem(problem, solver="daqp"), "solved", -1, 1000)


@pytest.mark.parametrize("mode", ["closed_loop", "replay"])
def test_a_run_time_solver_error_is_the_outcome_failed_with_the_reason(
    mode: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(registry.ADAPTERS, "test_refusing", _Refusing)
    extra = f"mode: replay\nreference: {DAQP}\n" if mode == "replay" else ""
    cfg = write(tmp_path, SHORT + "schemes: [voa]\nsolvers: [test_refusing]\n" + extra)
    out = tmp_path / "out"
    code = main(["run", cfg, "--out", str(out), "--quiet"])
    row = read_summary(str(out / "summary.csv")).iloc[0]
    assert row["outcome"] == "failed", row.to_dict()
    assert "rho must be positive" in row["reason"] and "tick 20" in row["reason"]
    assert code == 1  # every run failed


# --- success needs every tick solved (up to infeasible_tolerance) and none held ---


def test_a_robot_that_never_moves_is_not_a_success(tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        SHORT + f"robot: {{rate_limits: [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6]}}\n"
        f"schemes: [voa]\nsolvers: [{DAQP}]\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet", "--duration", "0.003"]) == 0
    row = read_summary(str(out / "summary.csv")).iloc[0]
    assert row["max_pos_err_m"] < row["success_tolerance"]  # the error has no time to grow
    assert row["infeasible_ticks"] == 3
    assert row["outcome"] == "unsolved"
    assert "3 of 3 ticks without a solution" in row["reason"]


def test_a_loose_success_tolerance_does_not_hide_infeasible_ticks(tmp_path: Path) -> None:
    cfg = write(
        tmp_path,
        SHORT + "success_tolerance: 1.0\nrobot: {rate_limits: [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, "
        f"1e-6, 1e-6, 1e-6]}}\nschemes: [voa]\nsolvers: [{DAQP}]\n",
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    row = read_summary(str(out / "summary.csv")).iloc[0]
    assert row["infeasible_ticks"] == row["ticks"] == 300
    assert row["outcome"] == "unsolved"


def test_infeasible_tolerance_is_the_allowed_fraction(tmp_path: Path) -> None:
    """The quick TOA run with a loose position tolerance: about a sixth of its ticks are
    relaxed; it succeeds only when the allowed fraction covers them."""
    outcomes = {}
    for fraction in (0.0, 0.1, 0.5):
        cfg = write(
            tmp_path,
            "success_tolerance: 1.0\nschemes: [toa]\n"
            f"solvers: [{DAQP}]\ninfeasible_tolerance: {fraction}\n"
            "obstacles: [[0.641, -0.062, 0.297]]\n"
            "task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, "
            "duration: 2.0}\n",
            name=f"f{fraction}.yaml",
        )
        out = tmp_path / f"out{fraction}"
        assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
        row = read_summary(str(out / "summary.csv")).iloc[0]
        frac = row["infeasible_ticks"] / row["ticks"]
        outcomes[fraction] = (row["outcome"], frac)
    frac = outcomes[0.0][1]
    assert 0.1 < frac < 0.5
    assert outcomes[0.0][0] == "unsolved" and outcomes[0.1][0] == "unsolved"
    assert outcomes[0.5][0] == "success"


class _NeverSolves(SolverAdapter):
    name = "test_never"
    backend = "test"
    supports_warm_start = False
    persistent = False

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        sol = Solution(problem)
        sol.found = False
        return SolveResult(sol, "max_iter", -1, 0)


def test_a_held_tick_is_not_a_success(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry.ADAPTERS, "test_never", _NeverSolves)
    cfg = write(
        tmp_path, SHORT + "schemes: [voa]\nsolvers: [test_never]\ninfeasible_tolerance: 1.0\n"
    )
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet", "--duration", "0.002"]) == 0
    row = read_summary(str(out / "summary.csv")).iloc[0]
    assert row["hold_ticks"] == 2 and row["max_pos_err_m"] < 1e-3
    assert row["outcome"] == "unsolved" and "2 of 2 ticks held" in row["reason"]


def test_outcome_rules_by_hand() -> None:
    from voabench.results.summary import outcome_of, unsolved_reason

    assert unsolved_reason(100, 0, 0, 0.0) == ""
    assert "1 of 100 ticks" in unsolved_reason(100, 1, 0, 0.0)
    assert unsolved_reason(100, 1, 0, 0.01) == ""
    assert "held" in unsolved_reason(100, 1, 1, 1.0)
    args = ("ok", 100, 0.2, 0.05, 1e-5, 1e-3, "closed_loop", np.nan, 1e-4)
    assert outcome_of(*args) == "success"
    assert outcome_of(*args, unsolved="1 of 100") == "unsolved"
    # a collision and a lost path outrank unsolved ticks
    assert outcome_of("ok", 100, 0.01, 0.05, 1e-5, 1e-3, "closed_loop", 0, 1, "x") == "collided"
    assert outcome_of("ok", 100, 0.2, 0.05, 1.0, 1e-3, "closed_loop", 0, 1, "x") == "lost_path"


# --- a run that cannot fit in memory is refused before it starts ---


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("task: {duration: 1.0e12}\n", "task.duration"),
        ("control: {dt: 1.0e-12}\ntask: {duration: 1}\n", "control.dt 1e-12"),
        ("control: {duration: 1.0e9}\n", "control.duration"),
        ("task: {duration: 100}\nmemory_limit_gb: 0.1\n", "key memory_limit_gb"),
    ],
)
@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_run_too_large_for_memory_exits_2_naming_the_key(
    text: str, key: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = write(tmp_path, text + f"schemes: [voa]\nsolvers: [{DAQP}]\n")
    out = tmp_path / "out"
    args = [command, cfg] + (["--out", str(out), "--quiet"] if command == "run" else [])
    assert main(args) == 2
    line = one_line_error(capsys)
    assert key in line and "memory" in line
    assert not out.exists()


def test_the_assembled_tick_table_must_fit_too(capsys: pytest.CaptureFixture[str]) -> None:
    """Six runs of 1001 stored ticks are 6006 x 2.5 KB = 15 MB: over a 10 MB limit; one tick in
    ten stored fits."""
    from voabench.config import ConfigError, expand

    raw = {"task": {"duration": 1.0}, "seeds": [0, 1], "memory_limit_gb": 0.01}
    with pytest.raises(ConfigError, match="ticks_every: the runs store 6.01e\\+03 ticks"):
        expand(raw, "m")
    assert expand({**raw, "ticks_every": 10}, "m").n_runs == 6


# --- safety is judged on every link ---


def _segment_distances(points: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
    """Distance from ``obstacle`` to each segment ``points[i] -> points[i + 1]`` (numpy)."""
    a, b = points[:-1], points[1:]
    ab = b - a
    s = np.clip(np.einsum("ij,ij->i", obstacle - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    return np.linalg.norm(a + s[:, None] * ab - obstacle, axis=1)


@pytest.mark.parametrize(
    ("links", "extended", "link_radius"),
    [("[1]", "false", 0.0), ("[1, 5, 6]", "false", 0.01), ("all", "true", 0.0)],
)
def test_collisions_are_judged_on_every_link(
    links: str, extended: str, link_radius: float, tmp_path: Path
) -> None:
    """The quick scene with avoidance rows on some links only: the summary's distance is the
    smallest over every link (recomputed here from the stored joint angles with the robot
    model and a numpy point-segment distance), the guarded links' own minimum has its own
    column, and a pass of an unguarded link inside d1 is a collision."""
    import pandas as pd

    from voabench.config import load_experiment
    from voabench.harness.scene import build_scene

    text = (
        "task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, "
        f"duration: 2.0}}\nobstacles: [[0.641, -0.062, 0.297]]\nlinks: {links}\n"
        f"avoidance: {{extended_line: {extended}, link_radius: {link_radius}}}\n"
        f"schemes: [woa, voa]\nsolvers: [{DAQP}]\n"
    )
    cfg = write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["run", cfg, "--out", str(out), "--quiet"]) == 0
    summary = read_summary(str(out / "summary.csv")).set_index("scheme")
    ticks = pd.read_parquet(out / "ticks.parquet")
    scenario = load_experiment(cfg).scenarios[0]
    robot = build_scene(scenario, "woa", 0).builder.robot
    guarded = (
        np.arange(1, 7)
        if links == "all"
        else np.array([int(x) for x in links.strip("[]").split(",")])
    )
    obstacle = np.array([0.641, -0.062, 0.297])
    for scheme in ("woa", "voa"):
        t = ticks[ticks["run_id"] == summary.loc[scheme, "run_id"]]
        th = t[[f"theta_{i}" for i in range(1, 7)]].to_numpy()
        pose = t[["x_o", "y_o", "heading"]].to_numpy()
        d = (
            np.array(
                [
                    _segment_distances(robot.link_points(a, b), obstacle)
                    for a, b in zip(th, pose, strict=True)
                ]
            )
            - link_radius
        )
        np.testing.assert_allclose(t["min_distance_m"], d.min(axis=1), rtol=1e-9, atol=1e-12)
        row = summary.loc[scheme]
        assert row["min_distance_m"] == pytest.approx(d.min(), rel=1e-9)
        if extended == "false":
            assert row["guarded_min_distance_m"] == pytest.approx(d[:, guarded - 1].min(), rel=1e-9)
        assert bool(row["collided"]) == (d.min() < 0.05)
    if links == "[1]":
        # the scene of the report: links 2-4 pass 8.6 mm from the obstacle, link 1 keeps 0.16 m
        for scheme in ("woa", "voa"):
            row = summary.loc[scheme]
            assert row["outcome"] == "collided" and row["min_distance_m"] < 0.01
            assert row["guarded_min_distance_m"] > 0.15


# --- full-pose tasks: the orientation error counts where the task has orientation rows -----------


def _pose_ticks(orientation_err: list[float] | None):
    import pandas as pd

    n = 4
    data = {
        "pos_err_m": [1e-5, 2e-5, 3e-5, 1e-5],
        "min_distance_m": [0.2] * n,
        "found": [True] * n,
        "status": ["solved"] * n,
    }
    if orientation_err is not None:
        data["orientation_err_rad"] = orientation_err
    return pd.DataFrame(data)


def _coords(orientation_tolerance: float):
    from voabench.results.summary import RunCoordinates

    return RunCoordinates(
        run_id="s/voa/daqp",
        scenario="s",
        scheme="voa",
        solver="daqp",
        adapter="daqp",
        accuracy="default",
        mode="closed_loop",
        reference="",
        seed=0,
        repeat=0,
        expected_ticks=4,
        d1=0.05,
        d2=0.1,
        success_tolerance=1e-3,
        agreement_tolerance=1e-4,
        orientation_tolerance=orientation_tolerance,
    )


def test_an_orientation_error_above_its_tolerance_loses_the_path() -> None:
    from voabench.results.summary import summarize

    err = [0.0, 3e-4, 2e-3, 1e-4]
    row = summarize(_coords(1e-3), _pose_ticks(err), "ok", "", 1.0)
    assert row.outcome == "lost_path"
    assert row.max_orientation_err_rad == 2e-3
    assert row.rms_orientation_err_rad == pytest.approx(np.sqrt(np.mean(np.square(err))))
    assert row.orientation_tolerance == 1e-3
    ok = summarize(_coords(5e-3), _pose_ticks(err), "ok", "", 1.0)
    assert ok.outcome == "success"


def test_a_position_only_run_has_no_orientation_error() -> None:
    from voabench.results.summary import SUMMARY_COLUMNS, summarize

    row = summarize(_coords(float("nan")), _pose_ticks(None), "ok", "", 1.0)
    assert row.outcome == "success"
    assert np.isnan(row.max_orientation_err_rad) and np.isnan(row.rms_orientation_err_rad)
    assert np.isnan(row.orientation_tolerance)
    i = SUMMARY_COLUMNS.index("final_pos_err_m")
    assert SUMMARY_COLUMNS[i + 1 : i + 3] == ("max_orientation_err_rad", "rms_orientation_err_rad")
