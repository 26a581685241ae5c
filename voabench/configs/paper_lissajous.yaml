# The paper's second experiment (§IV-B, Fig. 11): a Lissajous path in the plane z = 0.7 m,
# obstacle point (0.6, 0.3, 0.8) m, everything else as in the circle experiment.
#
# The paper gives neither the Lissajous formula nor where the path lies relative to the robot.
# Chosen here: the 1:2 figure-eight x = c_x + 0.5 sin(w t + pi/2), y = c_y + 0.3 sin(2 w t),
# w = 2 pi / 10 s, one period in 10 s. Its placement was found by search with
#
#     python scripts/calibrate_lissajous.py --samples 30
#
# which runs WOA without obstacle at headings 0.6, 1.2, 3.0 and 3.6 rad, puts a virtual obstacle
# 2 cm beside a link (not the end effector) where the link crosses z = 0.8 m, translates the
# whole setup so that point lands on (0.6, 0.3, 0.8), and keeps the placements where WOA then
# collides and VOA keeps d >= d1 with error <= 1e-3 m (21 of 44 candidates). The top-ranked one:
# heading 3.6 rad, path centre (0.1639, 0.6031), link 2 beside the obstacle at t = 8.62 s, base
# placed so the end effector starts on the path, i.e. P_o = (0.9124, 0.4513).
name: paper_lissajous
description: "Paper §IV-B: Lissajous 1:2 figure-eight at z = 0.7 m, obstacle (0.6, 0.3, 0.8), WOA / TOA / VOA"
robot:
  preset: jaco2_wheelchair
  wheel_radius: 0.10
  half_track: 0.25
  mount: [0.15, 0.0, auto]
  rate_limits: [1, 1, 1, 1, 1, 1, 5, 5]
initial:
  theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]
  heading: 3.6
  place_base: on_path_start
task:
  path: lissajous
  center: [0.1639, 0.6031, 0.7]
  amplitude: [0.5, 0.3]
  freq: [1, 2]
  phase: 1.5707963267948966
  period: 10.0
  duration: 10.0
obstacles: [[0.6, 0.3, 0.8]]
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa]
solvers:
  - lvi_pdnn
  - lvi_pdnn_continuous: {lam: 1.0e+4}
  - daqp
  - osqp
  - proxqp
  - piqp
  - clarabel
accuracy: mid
infeasible: relax
mode: closed_loop
