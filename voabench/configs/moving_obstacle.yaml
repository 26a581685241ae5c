# A moving obstacle on the paper's circle: a sphere of radius 0.04 m crosses the circle's path at
# 0.2 m/s, aimed at the upper arm (link 2). Without avoidance the link runs into it; VOA with the
# obstacle's velocity in its rows (the critical point's velocity relative to the obstacle) keeps
# its distance and its path; the paper's static rows, which see the obstacle only where it is
# now, let it hit the link.
#
# Chosen here, not in the paper:
# - robot, initial state, circle, thresholds and gains: the paper's circle experiment
#   (configs/paper_circle.yaml and the choices listed there)
# - the sphere, by scripts/calibrate_moving_obstacle.py: run WOA once, take the midpoint of
#   link 2 at t = 2 s and the link's horizontal velocity there; the sphere moves horizontally,
#   perpendicular to that velocity, at 0.2 m/s, and is on the midpoint at t = 2 s. From its start
#   outside the circle it crosses the path, passes the base and leaves it again.
# - two scenarios: obstacle_velocity true (the rows this project adds) and false (the paper's
#   static rows at the obstacle's current place), each with WOA and VOA on DAQP
name: moving_obstacle
description: "Circle r = 0.5 m at z = 0.7 m, a sphere crossing the path at 0.2 m/s: WOA / VOA, rows with and without its velocity"
robot:
  preset: jaco2_wheelchair
  mount: [0.15, 0.0, auto]
initial:
  theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]
  heading: 5.4
  place_base: on_path_start
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, period: 10.0, duration: 10.0}
obstacles:
  - {shape: sphere, position: [0.9179, 0.1847, 0.5185], radius: 0.04, velocity: [-0.1741, -0.0984, 0.0]}
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, voa]
solvers: [daqp]
accuracy: mid
infeasible: relax
mode: closed_loop
scenarios:
  - {name: relative_rows, avoidance: {obstacle_velocity: true}}
  - {name: static_rows, avoidance: {obstacle_velocity: false}}
