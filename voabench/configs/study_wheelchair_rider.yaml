# A study of wheelchair_rider.yaml over 500 random task placements: the point in front of the
# rider the end effector reaches (the path's middle waypoint) drawn uniformly over the box
# x in [0.28, 0.42] m, y in [-0.20, 0.20] m, z in [0.80, 1.00] m of the platform frame (0.23 to
# 0.37 m in front of the chest, across the rider's width, from the forearms' height to the
# chin's). Everything else is wheelchair_rider.yaml's (the rider, the mount, the start pose,
# the damper's 0.1 m/s). Every scheme runs on the same placements (a paired design), solved
# by DAQP. Success = d >= d1 from every rider body with every link throughout and max position
# error <= 1e-3 m. No ticks are stored (ticks_every: 0); rerun one placement alone, every tick
# stored, with `voabench run configs/study_wheelchair_rider.yaml --only sample-00042/voa/daqp`.
name: study_wheelchair_rider
description: "wheelchair_rider over 500 random front points: success rates with Wilson intervals, paired McNemar comparisons"
robot:
  preset: jaco2_wheelchair
  mount: [0.15, -0.43, auto]
initial:
  theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]
  heading: 0.0
  place_base: on_path_start
task:
  path: waypoints
  times: [0.0, 5.0, 10.0]
  points: [[0.1557, -0.6761, 0.7980], [0.35, -0.05, 0.90], [0.1557, -0.6761, 0.7980]]
  duration: 10.0
obstacles: []
rider: seated_adult
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false, damper_gain: 0.1}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa, damper]
solvers: [daqp]
accuracy: default
infeasible: relax
mode: closed_loop
ticks_every: 0
sample:
  n: 500
  seed: 11
  vars:
    task.points.1: {uniform: {low: [0.28, -0.20, 0.80], high: [0.42, 0.20, 1.00]}}
