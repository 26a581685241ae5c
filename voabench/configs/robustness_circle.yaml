# Beyond the paper's single placement: the circle experiment (paper_circle.yaml) with the
# obstacle moved over a 10 x 10 grid of positions, 5 cm apart, at the paper's obstacle height
# z = 0.85 m, covering x in [0.05, 0.50] m and y in [-0.40, 0.05] m: the quarter of the circle
# where the paper put its obstacle, inside the path, where the arm sweeps (about a third of these
# placements make WOA collide). 100 placements x 4 schemes, solved by DAQP (exact active set,
# the fastest backend here). Success = no collision (d >= d1 throughout) and max position
# error <= 1e-3 m.
name: robustness_circle
description: "Circle experiment, obstacle on a 10 x 10 grid around the paper's placement: success rate per scheme"
robot:
  preset: jaco2_wheelchair
  wheel_radius: 0.10
  half_track: 0.25
  mount: [0.15, 0.0, auto]
  rate_limits: [1, 1, 1, 1, 1, 1, 5, 5]
initial:
  theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]
  heading: 5.4
  place_base: on_path_start
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, period: 10.0, duration: 10.0}
obstacles: [{position: [0.45, -0.05, 0.85]}]
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa, damper]
solvers: [daqp]
accuracy: default
infeasible: relax
mode: closed_loop
sweep:
  obstacles.0.position.0: [0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50]
  obstacles.0.position.1: [-0.40, -0.35, -0.30, -0.25, -0.20, -0.15, -0.10, -0.05, 0.00, 0.05]
