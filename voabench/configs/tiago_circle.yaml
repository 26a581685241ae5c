# TIAGo (PAL Robotics, URDF from the example-robot-data package) on the circle experiment: the
# paper's circle task for a second, 7-DoF robot with joint limits, one obstacle point beside
# its elbow. WOA drives the forearm through the obstacle; VOA keeps its distance on the path.
#
# Chosen here, not in any paper:
# - torso lift 0.15 m (held fixed): a mid-height arm; everything else from the URDF (wheels at
#   +-0.2022 m of radius 0.0985 m, arm mount, joint angle and rate limits)
# - theta(0): the arm to the robot's right with the elbow out, end effector 0.65 m ahead of and
#   0.1 m right of the axle midpoint at z = 0.8 (solved for that point, well inside every joint
#   limit); heading pi/2; the base placed so the end effector starts on the path
# - circle of radius 0.5 m in the plane z = 0.8 m (the end effector's start height), start angle
#   0, one revolution counter-clockwise in 10 s
# - obstacle: the method of docs/design.md (section 3): run WOA once, take the forearm segment
#   (link 4, arm_4 -> arm_5 joint) at t = 5.5 s, put the point 2 cm below its midpoint
# - as the paper's circle: d1 = 0.05 m, d2 = 0.10 m, p = 2, k_p = 5 /s, dt = 1 ms
name: tiago_circle
description: "TIAGo (URDF) on a circle r = 0.5 m at z = 0.8 m, obstacle beside the forearm, WOA / TOA / VOA"
robot:
  preset: tiago
  torso_lift: 0.15
initial:
  theta: [0.63328, 0.119381, -1.320433, 1.693148, -0.004893, 0.048718, 0.0]
  heading: 1.57
  place_base: on_path_start
task: {path: circle, center: [0, 0, 0.8], radius: 0.5, start_angle: 0.0, period: 10.0, duration: 10.0}
obstacles: [[-0.218, -0.056, 0.803]]
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa]
solvers: [daqp, clarabel]
accuracy: mid
infeasible: relax
mode: closed_loop
