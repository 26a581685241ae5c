"""The orientation targets of a full-pose task and the task keys that select them.

The path frame of the circle is checked against its hand computation (tangent, inward normal,
binormal +z turning at 2 pi / T), the Lissajous figure's against finite differences of its own
frames, a waypoint path's rotations against the interpolation written out by hand; bad keys
exit 2 with one line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_helpers import one_line_error, write
from scipy.spatial.transform import Rotation

from voabench.cli import main
from voabench.config import load_experiment
from voabench.tasks import Circle, Line, Lissajous, Waypoints
from voabench.tasks.orientation import OrientationTask, path_frames

T = np.linspace(0.0, 10.0, 1001)


@pytest.mark.parametrize("direction", [1, -1])
def test_the_circle_frame_is_tangent_inward_normal_and_binormal(direction: int) -> None:
    circle = Circle(center=[0.1, -0.2, 0.7], radius=0.5, start_angle=0.3, direction=direction)
    frames, omega = path_frames(circle, T)
    phi = 0.3 + direction * 2 * np.pi * T / 10.0
    s, c = np.sin(phi), np.cos(phi)
    tangent = direction * np.stack([-s, c, 0 * s], axis=1)
    normal = np.stack([-c, -s, 0 * s], axis=1)  # towards the centre, either way round
    binormal = np.cross(tangent, normal)
    np.testing.assert_allclose(binormal, [[0, 0, direction]] * T.size, atol=1e-15)
    np.testing.assert_allclose(frames[:, :, 0], tangent, atol=1e-12)
    np.testing.assert_allclose(frames[:, :, 1], normal, atol=1e-12)
    np.testing.assert_allclose(frames[:, :, 2], binormal, atol=1e-12)
    np.testing.assert_allclose(
        omega, [[0.0, 0.0, direction * 2 * np.pi / 10.0]] * T.size, atol=1e-9
    )


def test_follow_on_the_circle_turns_the_start_rotation_about_z() -> None:
    circle = Circle()
    r0 = Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix()
    rot, omega = OrientationTask("follow").targets(circle, T, r0)
    turn = Rotation.from_rotvec(np.outer(2 * np.pi * T / 10.0, [0, 0, 1])).as_matrix()
    np.testing.assert_allclose(rot, turn @ r0, atol=1e-12)
    np.testing.assert_allclose(omega[:, 2], 2 * np.pi / 10.0, atol=1e-9)


def test_hold_keeps_the_start_rotation_at_rest() -> None:
    r0 = Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix()
    rot, omega = OrientationTask("hold").targets(Circle(), T, r0)
    np.testing.assert_array_equal(rot, np.broadcast_to(r0, rot.shape))
    np.testing.assert_array_equal(omega, 0.0)


def test_the_lissajous_frame_is_continuous_and_its_rate_its_derivative() -> None:
    """The figure-eight has inflection points (the Frenet normal flips there): the frames stay
    continuous, and omega is the finite-difference rate of the frames themselves."""
    path = Lissajous()
    t = np.arange(0.0, 10.0, 1e-3)
    frames, omega = path_frames(path, t)
    step = Rotation.from_matrix(frames[1:]) * Rotation.from_matrix(frames[:-1]).inv()
    rate = step.as_rotvec() / 1e-3
    assert np.abs(step.magnitude()).max() < 0.01  # no flip by pi anywhere
    mid = 0.5 * (omega[1:] + omega[:-1])
    # away from the inflection points, where the frame is held for a tick
    smooth = np.linalg.norm(rate - mid, axis=1)
    assert np.percentile(smooth, 99) < 1e-4, np.percentile(smooth, 99)
    # the binormal stays on the z axis, with one sign throughout
    np.testing.assert_allclose(np.abs(frames[:, 2, 2]), 1.0, atol=1e-12)
    assert len(set(np.sign(frames[:, 2, 2]))) == 1


def test_a_straight_line_has_no_frame_to_follow_and_holds() -> None:
    line = Line(start=[0.3, 0.0, 0.7], end=[0.5, 0.2, 0.8], duration=2.0)
    r0 = Rotation.from_rotvec([0.2, 0.1, -0.3]).as_matrix()
    rot, omega = OrientationTask("follow").targets(line, np.linspace(0, 3, 301), r0)
    np.testing.assert_allclose(rot, np.broadcast_to(r0, rot.shape), atol=1e-15)
    np.testing.assert_array_equal(omega, 0.0)


def test_waypoint_rotations_are_interpolated_at_a_constant_rate() -> None:
    """Rotations 0, 1 rad about z, then 1 rad about z and 0.5 about x: by hand, halfway
    through the first interval the tool has turned 0.5 rad about z at 1 rad / (1 s)."""
    times = np.array([0.0, 1.0, 3.0])
    points = np.array([[0.3, 0.0, 0.7], [0.3, 0.1, 0.7], [0.3, 0.2, 0.75]])
    r1 = Rotation.from_rotvec([0, 0, 1.0])
    r2 = Rotation.from_rotvec([0.5, 0, 0]) * r1  # a further 0.5 rad about world x
    rotations = np.array([[0, 0, 0], r1.as_rotvec(), r2.as_rotvec()])
    path = Waypoints(times, points, rotations)
    t = np.array([-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0])
    rot, omega = OrientationTask("follow").targets(path, t, np.eye(3))
    want = [
        np.eye(3),
        np.eye(3),
        Rotation.from_rotvec([0, 0, 0.5]).as_matrix(),
        r1.as_matrix(),
        Rotation.from_rotvec([0.25, 0, 0]).as_matrix() @ r1.as_matrix(),
        r2.as_matrix(),
        r2.as_matrix(),
    ]
    np.testing.assert_allclose(rot, np.array(want), atol=1e-12)
    np.testing.assert_allclose(
        omega,
        [[0, 0, 0], [0, 0, 1], [0, 0, 1], [0.25, 0, 0], [0.25, 0, 0], [0.25, 0, 0], [0, 0, 0]],
        atol=1e-12,
    )


def test_waypoint_rotations_from_a_csv_file(tmp_path: Path) -> None:
    (tmp_path / "demo.csv").write_text("t,x,y,z,rx,ry,rz\n0,0.3,0,0.7,0,0,0\n2,0.3,0.1,0.7,0,0,1\n")
    cfg = write(tmp_path, "task: {path: waypoints, file: demo.csv, duration: 2.0}\n")
    s = load_experiment(str(cfg)).scenarios[0]
    path = s.task.to_path(s.duration)
    rot, omega = path.rotation(np.array([1.0]))
    np.testing.assert_allclose(rot[0], Rotation.from_rotvec([0, 0, 0.5]).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(omega[0], [0, 0, 0.5], atol=1e-12)


def test_the_task_keys_make_the_orientation_task() -> None:
    s = load_experiment(
        "tiago_circle",
        {"task.orientation": "follow", "task.orientation_weight": 0.2, "task.orientation_gain": 3},
    ).scenarios[0]
    task = s.task.orientation_task(s.control.feedback_gain)
    assert task == OrientationTask("follow", 0.2, 3.0, 1e-3)
    held = load_experiment("tiago_circle", {"task.orientation": "hold"}).scenarios[0]
    assert held.task.orientation_task(5.0) == OrientationTask("hold", 1.0, 5.0, 1e-3)
    plain = load_experiment("tiago_circle").scenarios[0]
    assert plain.task.orientation_task(5.0) is None
    # a position-only task's resolved config has no orientation key (hashes stay)
    assert "orientation" not in plain.task.model_dump()
    assert held.task.model_dump()["orientation"] == "hold"


@pytest.mark.parametrize(
    ("keys", "match"),
    [
        ("orientation: sideways", "task.orientation: input should be 'none', 'hold' or 'follow'"),
        ("orientation: hold, orientation_weight: -1", "task.orientation_weight: input should be"),
        ("orientation: hold, orientation_weight: 0", "task.orientation_weight: input should be"),
        ("orientation: hold, orientation_tolerance: -1e-3", "task.orientation_tolerance: input"),
        ("orientation: hold, orientation_gain: -2", "task.orientation_gain: input should be"),
        ("orientation: follow, orientation_tolerance: .nan", "task.orientation_tolerance: input"),
    ],
)
def test_bad_orientation_keys_exit_2_with_one_line(tmp_path, capsys, keys: str, match: str):
    cfg = write(tmp_path, f"task: {{path: circle, {keys}}}\n")
    assert main(["validate", str(cfg)]) == 2
    assert match in one_line_error(capsys)
    assert not list(tmp_path.glob("*/summary.csv"))


def test_waypoint_rotations_must_be_one_per_time(tmp_path, capsys) -> None:
    cfg = write(
        tmp_path,
        "task: {path: waypoints, times: [0, 1], points: [[0.3, 0, 0.7], [0.3, 0.1, 0.7]], "
        "rotations: [[0, 0, 0]], orientation: follow}\n",
    )
    assert main(["validate", str(cfg)]) == 2
    assert "task.rotations: needs one rotation per time (2 times, 1 rotations)" in one_line_error(
        capsys
    )


@pytest.mark.parametrize(
    ("columns", "rows", "match"),
    [
        ("rx,ry", ["0,0", "0,1"], "demo.csv: no column 'rz' (rotations need rx, ry, rz)"),
        ("rx,ry,rz", ["0,0,0", "0,x,1"], "demo.csv: column 'ry' holds values that are not"),
    ],
)
def test_a_waypoint_file_with_bad_rotation_columns_exits_2(tmp_path, capsys, columns, rows, match):
    lines = [f"t,x,y,z,{columns}", f"0,0.3,0,0.7,{rows[0]}", f"2,0.3,0.1,0.7,{rows[1]}"]
    (tmp_path / "demo.csv").write_text("\n".join(lines) + "\n")
    cfg = write(tmp_path, "task: {path: waypoints, file: demo.csv, orientation: follow}\n")
    assert main(["validate", str(cfg)]) == 2
    assert match in one_line_error(capsys)
