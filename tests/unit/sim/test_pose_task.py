"""Full-pose tasks (``task: {orientation: hold | follow}``): the 6-row QP, both loops, the record.

The orientation error is checked against scipy's ``Rotation`` applied to the recorded state
(the tool rotation recomputed by the Python model), the rows against the model's angular
Jacobian and a hand-written log map, the solvers against the closed-form minimum-norm
solution, and the compiled loop against the Python loop (every recorded column to 1e-12).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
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
    err = (Rotation.from_matrix(rd) * Rotation.from_matrix(robot.tool_rotation(theta, pose)).inv())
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
    rd = Rotation.from_rotvec([0.02, 0.01, -0.01]).as_matrix() @ sc.robot.tool_rotation(
        theta, pose
    )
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
