# Franka's Panda from a URDF, as a user brings their own arm: no Python, only the robot: keys.
# The URDF is read from the installed example-robot-data package (pip install
# example-robot-data); a path relative to this file works the same (robot: {urdf: my_arm.urdf}).
#
#   voabench run panda.yaml --out results/panda
name: panda
description: "Franka Panda (URDF from example-robot-data, fixed base) on a circle, WOA / VOA"
robot:
  urdf: example-robot-data:panda_description/urdf/panda.urdf
  # the joints the QP drives, base to tip; every other joint is held at 0 (or at locked:)
  arm_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
  # the tool point: the frame between the fingertips
  tip: panda_hand_tcp
  # bolted to the floor: no base rates in the QP
  base: {type: fixed}
  # the fingers, closed
  locked: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}
initial:
  # Franka's "ready" pose; the tool point is then at (0.306891, 0, 0.486882)
  theta: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
  heading: 0.0
  base: [0.0, 0.0]
# a circle of radius 0.15 m starting at the tool point (polar angle pi), one turn in 10 s
task: {path: circle, center: [0.456891, 0.0, 0.486882], radius: 0.15, start_angle: 3.141592653589793, period: 10.0, duration: 10.0}
# a point 2 cm beside the forearm at t = 4 s (configs/panda_circle.yaml says how it was found)
obstacles: [[0.2245, -0.0535, 0.654]]
links: all
schemes: [woa, voa]
solvers: [daqp]
