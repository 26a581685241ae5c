# The paper's first experiment (§IV-A, Figs. 7-10, Table I): a circle of radius 0.5 m in the
# plane z = 0.7 m, obstacle point (0.45, -0.05, 0.85) m, d1 = 0.05 m, d2 = 0.10 m, theta(0) as
# published, LVI-PDNN with lambda = 1e4, compared with every native QP backend.
#
# Not in the paper, chosen here (docs/design.md, sections 3-4):
# - platform: w_r = 0.10 m, b = 0.25 m, arm mounted 0.15 m ahead of the axle (the preset's
#   values, a typical powered wheelchair); mount height auto = the end effector starts at z = 0.7
# - rate limits 1 rad/s (arm) and 5 rad/s (wheels); no joint-angle limits; p = 2. Kinova's own
#   limits (robot.limits: kinova) are lower (0.628 / 0.838 rad/s) and exclude the paper's
#   theta(0); with them no link nears the obstacle, or the QPs are infeasible from the start
# - heading 5.4 rad and start angle 5.6 rad: the placement, found in a prototype, in which the
#   circle's path takes a link through the obstacle's zone; the base is placed so the end
#   effector starts on the path; one revolution counter-clockwise in 10 s
# - k_p = 5 /s of position feedback; dt = 1 ms, explicit Euler
name: paper_circle
description: "Paper §IV-A: circle r = 0.5 m at z = 0.7 m, obstacle (0.45, -0.05, 0.85), WOA / TOA / VOA"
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
obstacles: [[0.45, -0.05, 0.85]]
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
