"""The tool frame's rotation and angular Jacobian (the 6-row task's) against independent code.

pinocchio reads the TIAGo and Panda URDFs itself (TIAGo on a planar root joint, whose velocity
in the base frame is the wheels' rolling map; the Panda bolted to the world, or on a planar
joint as an omnidirectional base); the JACO2's D-H chain is checked against central finite
differences of its own tool rotation, moved by the compiled Euler step. The SO(3) log map and
angle the orientation rows use are checked against scipy's ``Rotation``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from voabench.robot import jaco2_wheelchair
from voabench.robot.kernels import integrate_state, rotation_angle, rotation_log, tool_frame
from voabench.robot.model import WMRRM
from voabench.robot.tiago import TIAGO_ARM_JOINTS, TIAGO_URDF, tiago
from voabench.robot.urdf import BaseSpec, example_robot_data_file, urdf_robot

PANDA = "panda_description/urdf/panda.urdf"
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
PANDA_TIP = "panda_hand_tcp"


def compiled_frame(robot: WMRRM, theta, pose) -> tuple[np.ndarray, np.ndarray]:
    """The compiled kernel's tool rotation (3, 3) and angular Jacobian (3, n)."""
    rot, jw = np.empty(9), np.full((3, robot.n_joints), np.nan)
    wr = robot.wheel_radius if robot.wheel_radius is not None else np.nan
    b = robot.half_track if robot.half_track is not None else np.nan
    tool = np.ascontiguousarray(robot.chain.tool[:, :3].reshape(9))
    tool_frame(robot.chain.packed(), tool, wr, b, np.asarray(theta, float), pose, rot, jw)
    return rot.reshape(3, 3), jw


def set_joint(model, q, name, value):
    joint = model.joints[model.getJointId(name)]
    if joint.nq == 2:  # continuous: cos, sin
        q[joint.idx_q : joint.idx_q + 2] = [np.cos(value), np.sin(value)]
    else:
        q[joint.idx_q] = value


def pin_tool(model, q, tip, arm_joints, base_map):
    """pinocchio's world rotation of ``tip`` and its angular Jacobian ``[arm | base]``
    (``base_map``: the planar root joint's columns times the base rates' map, or None)."""
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId(tip)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[3:]
    arm = [model.joints[model.getJointId(n)].idx_v for n in arm_joints]
    cols = [jac[:, arm]] + ([] if base_map is None else [jac[:, 0:3] @ base_map])
    return data.oMf[fid].rotation.copy(), np.hstack(cols)


def assert_frames_agree(robot, theta, pose, r_ref, jw_ref, tol_j=1e-9) -> None:
    r_c, jw_c = compiled_frame(robot, theta, pose)
    for rot, jw in (
        (robot.tool_rotation(theta, pose), robot.angular_jacobian(theta, pose)),
        (r_c, jw_c),
    ):
        np.testing.assert_allclose(rot, r_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jw, jw_ref, rtol=0, atol=tol_j)


def test_tiago_angular_jacobian_matches_pinocchio() -> None:
    """Random arm angles, torso lifts and poses: arm and wheel columns to 1e-9 (the wheel
    columns through the rolling map of the planar root joint's rates)."""
    model = pin.buildModelFromUrdf(str(example_robot_data_file(TIAGO_URDF)), pin.JointModelPlanar())
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    left = data.oMi[model.getJointId("wheel_left_joint")].translation
    right = data.oMi[model.getJointId("wheel_right_joint")].translation
    wr, b = left[2], 0.5 * (left[1] - right[1])
    wheel_map = np.array([[wr / 2, wr / 2], [0.0, 0.0], [-wr / (2 * b), wr / (2 * b)]])
    rng = np.random.default_rng(21)
    for _ in range(20):
        torso = rng.uniform(0.0, 0.35)
        robot = tiago(torso_lift=torso)
        theta = rng.uniform(-np.pi, np.pi, 7)
        pose = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
        q = pin.neutral(model)
        q[0:4] = [pose[0], pose[1], np.cos(pose[2]), np.sin(pose[2])]
        for name, value in zip(TIAGO_ARM_JOINTS, theta, strict=True):
            set_joint(model, q, name, value)
        set_joint(model, q, "torso_lift_joint", torso)
        r_ref, jw_ref = pin_tool(model, q, "arm_tool_link", TIAGO_ARM_JOINTS, wheel_map)
        assert_frames_agree(robot, theta, pose, r_ref, jw_ref)


@pytest.mark.parametrize("base", ["fixed", "omnidirectional"])
def test_panda_angular_jacobian_matches_pinocchio(base: str) -> None:
    """Fixed: the URDF bolted at the pose; omnidirectional: on a planar root joint, whose
    rates in the base frame are the model's ``v_x, v_y, omega``."""
    path = str(example_robot_data_file(PANDA))
    model = (
        pin.buildModelFromUrdf(path)
        if base == "fixed"
        else pin.buildModelFromUrdf(path, pin.JointModelPlanar())
    )
    robot = urdf_robot(f"example-robot-data:{PANDA}", PANDA_JOINTS, PANDA_TIP, BaseSpec(base))
    rng = np.random.default_rng(4)
    for _ in range(20):
        theta = rng.uniform(-2.5, 2.5, 7)
        pose = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
        q = pin.neutral(model)
        if base == "fixed":
            pose[:] = 0.0  # the URDF's root is the world: the fixed base sits at the origin
        else:
            q[0:4] = [pose[0], pose[1], np.cos(pose[2]), np.sin(pose[2])]
        for name, value in zip(PANDA_JOINTS, theta, strict=True):
            set_joint(model, q, name, value)
        base_map = None if base == "fixed" else np.eye(3)
        r_ref, jw_ref = pin_tool(model, q, PANDA_TIP, PANDA_JOINTS, base_map)
        assert_frames_agree(robot, theta, pose, r_ref, jw_ref)


def test_panda_fixed_base_turns_with_the_heading() -> None:
    """A fixed base placed at a heading turns the tool by Rz(heading), Jacobian included."""
    robot = urdf_robot(f"example-robot-data:{PANDA}", PANDA_JOINTS, PANDA_TIP, BaseSpec("fixed"))
    theta = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.4, 0.6])
    rz = Rotation.from_rotvec([0.0, 0.0, 0.8]).as_matrix()
    r0, j0 = robot.tool_rotation(theta, [0, 0, 0]), robot.angular_jacobian(theta, [0, 0, 0])
    assert_frames_agree(robot, theta, np.array([1.0, -2.0, 0.8]), rz @ r0, rz @ j0, 1e-12)


def fd_angular_jacobian(robot: WMRRM, theta, pose, h: float = 1e-6) -> np.ndarray:
    """Central differences of the tool rotation along each unit rate, the state moved by the
    compiled Euler step (wheels: the heading changes as eq. 3 says)."""
    n = robot.n_joints
    out = np.empty((3, n))
    wr = robot.wheel_radius if robot.wheel_radius is not None else np.nan
    b = robot.half_track if robot.half_track is not None else np.nan

    def moved(rate: np.ndarray, dt: float) -> np.ndarray:
        th, ps = np.array(theta, float), np.array(pose, float)
        integrate_state(th, np.zeros(2), ps, rate, wr, b, dt)
        return robot.tool_rotation(th, ps)

    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        delta = moved(e, h) @ moved(e, -h).T
        out[:, j] = Rotation.from_matrix(delta).as_rotvec() / (2 * h)
    return out


def test_jaco2_angular_jacobian_matches_finite_differences() -> None:
    robot = jaco2_wheelchair()
    rng = np.random.default_rng(7)
    for _ in range(20):
        theta = rng.uniform(-np.pi, np.pi, 6)
        pose = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-np.pi, np.pi)])
        ref = fd_angular_jacobian(robot, theta, pose)
        r_c, jw_c = compiled_frame(robot, theta, pose)
        np.testing.assert_allclose(robot.angular_jacobian(theta, pose), ref, rtol=0, atol=1e-8)
        np.testing.assert_allclose(jw_c, ref, rtol=0, atol=1e-8)
        np.testing.assert_allclose(r_c, robot.tool_rotation(theta, pose), rtol=0, atol=1e-14)


def test_jaco2_tool_rotation_is_the_dh_frame_6() -> None:
    """The tool frame is D-H frame 6 turned by the heading (the D-H table's own product)."""
    robot = jaco2_wheelchair()
    theta = np.array([0.4, 2.1, 1.3, -0.7, 2.2, 0.9])
    frames = robot.dh.frames(theta)
    rz = Rotation.from_rotvec([0.0, 0.0, 1.1]).as_matrix()
    np.testing.assert_allclose(
        robot.tool_rotation(theta, [0.3, 0.2, 1.1]), rz @ frames[-1][:3, :3], atol=1e-14
    )


def test_tiago_wheel_columns_match_finite_differences() -> None:
    robot = tiago()
    theta = np.array([0.6, 0.1, -1.3, 1.7, 0.0, 0.05, 0.2])
    pose = np.array([0.2, -0.1, 1.57])
    np.testing.assert_allclose(
        robot.angular_jacobian(theta, pose), fd_angular_jacobian(robot, theta, pose), atol=1e-8
    )


# --- the SO(3) log map and angle ----------------------------------------------------------


def as_tuple(r: np.ndarray) -> tuple:
    return tuple(float(x) for x in np.asarray(r).reshape(9))


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-6, 0.3, 1.5, 2.6, 2.7, 3.0, np.pi - 1e-7])
def test_log_map_and_angle_match_scipy(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 1e3) + 1)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rot = Rotation.from_rotvec(angle * axis)
        r = rot.as_matrix()
        np.testing.assert_allclose(rotation_log(as_tuple(r)), rot.as_rotvec(), rtol=0, atol=1e-9)
        assert abs(rotation_angle(as_tuple(r)) - rot.magnitude()) <= 1e-12


def test_log_map_of_random_rotations_matches_scipy() -> None:
    for rot in Rotation.random(200, random_state=3):
        np.testing.assert_allclose(
            rotation_log(as_tuple(rot.as_matrix())), rot.as_rotvec(), rtol=0, atol=1e-9
        )


def test_log_map_at_half_turn_gives_the_axis_up_to_sign() -> None:
    axis = np.array([0.36, -0.48, 0.8])
    r = Rotation.from_rotvec(np.pi * axis).as_matrix()
    v = np.array(rotation_log(as_tuple(r)))
    assert abs(np.linalg.norm(v) - np.pi) < 1e-12
    np.testing.assert_allclose(np.abs(v / np.pi), np.abs(axis), atol=1e-9)
