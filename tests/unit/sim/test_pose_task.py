"""Full-pose tasks (``task: {orientation: hold | follow}``): the 6-row QP, both loops, the record.

The orientation error is checked against scipy's ``Rotation`` applied to the recorded state
(the tool rotation recomputed by the Python model), the rows against the model's angular
Jacobian and a hand-written log map, the solvers against the closed-form minimum-norm
solution, and the compiled loop against the Python loop (every recorded column to 1e-12).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from voabench.config import load_experiment
from voabench.harness.scene import build_scene
from voabench.sim import RunResult, run_closed_loop
from voabench.solvers import available_adapters, make_adapter

#: the tick table's timing columns: measured, so never equal between two runs
TIMING = ("build_us", "solve_us", "tick_us")


def scene(config: str, scheme: str = "voa", **overrides):
    experiment = load_experiment(config, overrides)
    s = experiment.scenarios[0]
    return build_scene(s, scheme, s.seeds[0])


def run(sc, solver: str, loop: str) -> RunResult:
    return run_closed_loop(
        sc.builder, sc.path, make_adapter(solver), sc.initial, replace(sc.control, loop=loop)
    )


def assert_same_run(py: RunResult, co: RunResult) -> None:
    assert (py.loop, co.loop) == ("python", "compiled")
    assert (co.status, co.reason) == (py.status, py.reason)
    tp, tc = py.ticks, co.ticks
    assert list(tc.columns) == list(tp.columns) and len(tc) == len(tp)
    for col in tp.columns:
        if col in TIMING:
            continue
        a, b = tp[col].to_numpy(), tc[col].to_numpy()
        if a.dtype.kind == "f":
            np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=col)
            assert np.nanmax(np.abs(a - b), initial=0.0) <= 1e-12, col
        else:
            assert (a == b).all(), col


def recorded_orientation_errors(sc, ticks, targets) -> np.ndarray:
    """The angle of R_d^T R per tick, R from the Python model at the recorded state."""
    robot = sc.robot
    theta = ticks[[f"theta_{i}" for i in range(1, robot.n_arm + 1)]].to_numpy()
    pose = ticks[["x_o", "y_o", "heading"]].to_numpy()
    out = np.empty(len(ticks))
    for k in range(len(ticks)):
        r = robot.tool_rotation(theta[k], pose[k])
        out[k] = (Rotation.from_matrix(targets[k]).inv() * Rotation.from_matrix(r)).magnitude()
    return out


@pytest.mark.parametrize(
    ("config", "overrides", "solver"),
    [
        ("tiago_circle", {"task.orientation": "hold"}, "daqp"),
        ("tiago_circle", {"task.orientation": "follow"}, "lvi_pdnn"),
        ("paper_circle", {"task.orientation": "hold"}, "daqp"),
        ("panda_circle", {"task.orientation": "follow"}, "daqp"),
    ],
)
def test_six_row_runs_agree_between_the_python_and_compiled_loops(config, overrides, solver):
    sc = scene(config, **overrides, **{"task.duration": 1.0})
    assert sc.builder.n_eq == 6
    py, co = run(sc, solver, "python"), run(sc, solver, "compiled")
    assert_same_run(py, co)
    assert "orientation_err_rad" in py.ticks.columns


def test_hold_keeps_the_start_orientation_and_records_its_error() -> None:
    sc = scene("tiago_circle", **{"task.orientation": "hold", "task.duration": 2.0})
    res = run(sc, "daqp", "auto")
    assert res.loop == "compiled" and res.status == "ok"
    r0 = sc.robot.tool_rotation(sc.initial.theta, sc.initial.pose)
    ref = recorded_orientation_errors(sc, res.ticks, np.broadcast_to(r0, (len(res.ticks), 3, 3)))
    np.testing.assert_allclose(res.ticks["orientation_err_rad"], ref, rtol=0, atol=1e-12)
    assert ref.max() < 1e-4 and res.ticks["eq_residual"].max() < 1e-9


def test_follow_on_the_circle_turns_the_tool_with_the_path() -> None:
    """On the paper's circle the path frame turns about z at 2 pi / T: the tool's rotation at
    t is Rz(2 pi t / T) times its rotation at the start (recorded error from scipy)."""
    sc = scene("paper_circle", **{"task.orientation": "follow", "task.duration": 2.0})
    res = run(sc, "daqp", "auto")
    t = res.ticks["t"].to_numpy()
    r0 = sc.robot.tool_rotation(sc.initial.theta, sc.initial.pose)
    turn = Rotation.from_rotvec(np.outer(2 * np.pi * t / 10.0, [0.0, 0.0, 1.0])).as_matrix()
    ref = recorded_orientation_errors(sc, res.ticks, turn @ r0)
    np.testing.assert_allclose(res.ticks["orientation_err_rad"], ref, rtol=0, atol=1e-9)
    assert ref.max() < 1e-3
    # the tool turned by 2 pi t / T about z: its error against holding grows as the path turns
    held = recorded_orientation_errors(sc, res.ticks, np.broadcast_to(r0, turn.shape))
    np.testing.assert_allclose(held[-1], 2 * np.pi * t[-1] / 10.0, atol=2e-3)


def test_the_orientation_rows_are_the_angular_jacobian_and_the_log_map() -> None:
    sc = scene("tiago_circle", **{"task.orientation": "hold", "task.orientation_weight": 2.5})
    b, robot = sc.builder, sc.robot
    theta, pose = sc.initial.theta, sc.initial.pose
    rd = Rotation.from_rotvec([0.01, -0.02, 0.015]).as_matrix() @ robot.tool_rotation(theta, pose)
    omega_d = np.array([0.1, -0.2, 0.3])
    p = b.build_checked(
        theta, pose, [0.3, 0.2, 0.8], [0.0, 0.1, 0.0], rotation_d=rd, omega_d=omega_d
    )
    k_o = 5.0  # the default: control.feedback_gain
    err = Rotation.from_matrix(rd) * Rotation.from_matrix(robot.tool_rotation(theta, pose)).inv()
    np.testing.assert_allclose(p.A[3:], 2.5 * robot.angular_jacobian(theta, pose), atol=1e-14)
    np.testing.assert_allclose(p.b[3:], 2.5 * (omega_d + k_o * err.as_rotvec()), atol=1e-12)
    np.testing.assert_allclose(p.A[:3], robot.ee_jacobian(theta, pose), atol=1e-14)


def test_a_position_only_task_keeps_three_rows_and_no_orientation_column() -> None:
    sc = scene("tiago_circle", **{"task.duration": 0.05})
    assert sc.builder.n_eq == 3 and sc.builder.orientation is None
    res = run(sc, "daqp", "auto")
    assert "orientation_err_rad" not in res.ticks.columns
    assert res.ticks.columns[list(res.ticks.columns).index("pos_err_m") + 1] == "min_distance_m"


SOLVERS = ("daqp", "osqp", "clarabel", "piqp", "proxqp", "lvi_pdnn", "reference", "qpsolvers:scs")


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_solves_a_six_row_qp(solver: str) -> None:
    """No inequality rows, bounds inactive: the solution is the minimum-norm A^+ b."""
    assert solver in available_adapters()
    sc = scene("tiago_circle", **{"task.orientation": "hold"})
    theta, pose = sc.initial.theta, sc.initial.pose
    rd = Rotation.from_rotvec([0.02, 0.01, -0.01]).as_matrix() @ sc.robot.tool_rotation(theta, pose)
    p = sc.builder.build_checked(
        theta, pose, sc.path.position(0.0), sc.path.velocity(0.0), rotation_d=rd
    )
    assert p.A.shape == (6, 9) and p.G is None
    x_ref = np.linalg.lstsq(p.A, p.b, rcond=None)[0]
    assert np.all(x_ref < p.ub) and np.all(x_ref > p.lb)
    adapter = make_adapter(solver, accuracy="high")
    adapter.setup(9, 6, sc.builder.max_rows, 1e-3)
    res = adapter.solve(p)
    assert res.found, res.status
    np.testing.assert_allclose(res.solution.x, x_ref, rtol=0, atol=1e-6)


def test_tiago_circle_holding_its_tool_keeps_the_position_results(tmp_path) -> None:
    """VOA on tiago_circle with task: {orientation: hold}: the orientation error stays under
    its 1e-3 rad tolerance, and the position results are those of the position-only run to
    within the success tolerance (1e-3 m): the tool's orientation takes three of TIAGo's nine
    rates and leaves the position rows and the avoidance rows what they were."""
    from repo_paths import REPO_ROOT

    from voabench.cli import main
    from voabench.results.summary import read_summary

    text = (REPO_ROOT / "voabench" / "configs" / "tiago_circle.yaml").read_text()
    task = "period: 10.0, duration: 10.0}"
    assert text.count(task) == 1
    held = tmp_path / "held.yaml"
    held.write_text(text.replace(task, task[:-1] + ", orientation: hold}"))
    plain = tmp_path / "plain.yaml"
    plain.write_text(text)
    out = {}
    for name, cfg in (("held", held), ("plain", plain)):
        args = ["run", str(cfg), "--out", str(tmp_path / name), "--schemes", "voa"]
        assert main([*args, "--solvers", "daqp", "--quiet"]) == 0
        out[name] = (
            read_summary(str(tmp_path / name / "summary.csv")).iloc[0],
            pd.read_parquet(tmp_path / name / "ticks.parquet"),
        )
    (h, h_ticks), (p, p_ticks) = out["held"], out["plain"]
    assert h.outcome == "success" and p.outcome == "success"
    assert h.max_orientation_err_rad <= 1e-3 and h.orientation_tolerance == 1e-3
    assert np.isnan(p.max_orientation_err_rad)
    tol = p.success_tolerance
    assert abs(h.max_pos_err_m - p.max_pos_err_m) <= tol and h.max_pos_err_m <= tol
    r = ["r_x", "r_y", "r_z"]
    assert np.abs(h_ticks[r].to_numpy() - p_ticks[r].to_numpy()).max() <= tol
    assert abs(h.min_distance_m - p.min_distance_m) <= tol
    assert h.min_distance_m > h.d1 and h.infeasible_ticks == 0
    # report.md's runs table shows the orientation error of full-pose runs only
    assert "Max orient. error [rad]" in (tmp_path / "held" / "report.md").read_text()
    assert "orient." not in (tmp_path / "plain" / "report.md").read_text()


def test_export_qps_writes_six_row_qps_a_second_solver_agrees_with(tmp_path) -> None:
    import qpsolvers

    from voabench.cli import main
    from voabench.workflows.export_qps.qpset import read_problem_list

    cfg = tmp_path / "pose.yaml"
    cfg.write_text(
        "name: pose\nrobot: {preset: tiago, torso_lift: 0.15}\n"
        "initial: {theta: [0.63328, 0.119381, -1.320433, 1.693148, -0.004893, 0.048718, 0.0], "
        "heading: 1.57}\n"
        "task: {path: circle, center: [0, 0, 0.8], radius: 0.5, start_angle: 0.0, "
        "duration: 0.2, orientation: follow}\n"
        "obstacles: [[-0.218, -0.056, 0.803]]\nschemes: [voa]\nsolvers: [daqp]\n",
        encoding="utf-8",
    )
    out = tmp_path / "qps"
    assert main(["export-qps", str(cfg), "--out", str(out), "--every", "20"]) == 0
    frame = pd.read_parquet(out / "qps_pose.parquet").set_index("name")
    problems = dict(read_problem_list(out / "qps_pose.parquet"))
    assert len(problems) == 10 and frame["found"].all()
    for name, problem in problems.items():
        assert problem.A.shape == (6, 9) and problem.b.shape == (6,)
        sol = qpsolvers.solve_problem(
            problem, solver="clarabel", tol_feas=1e-10, tol_gap_abs=1e-10, tol_gap_rel=1e-10
        )
        np.testing.assert_allclose(np.asarray(frame.loc[name, "x"]), sol.x, atol=1e-6)
