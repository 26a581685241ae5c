# The paper's circle experiment with the solver line-up of DESIGN.md §9 (this is its example
# config). `voabench run paper` runs it; `voabench validate paper --dump` shows every value.
name: paper-circle
description: "The paper's circle experiment: WOA / TOA / VOA, one revolution in 10 s, every native solver"
robot:
  preset: jaco2_wheelchair
  wheel_radius: 0.10
  half_track: 0.25
  mount: [0.15, 0.0, auto]        # auto: height that puts the end effector on the path at t = 0
  rate_limits: [1, 1, 1, 1, 1, 1, 5, 5]
initial:
  theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]   # or theta: [...] in rad
  heading: 5.4
  place_base: on_path_start       # or base: [x, y] of P_o
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 10.0}
obstacles: [[0.45, -0.05, 0.85]]
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa]
solvers: [lvi_pdnn, osqp, clarabel, piqp, proxqp, daqp]   # native adapters; qpsolvers:<name> for the cold generic call
accuracy: default                 # low | mid | high | default
infeasible: relax                 # relax | hold | fail
mode: closed_loop                 # or replay
reference: reference              # replay mode: the adapter that drives the robot (CVXPY + Clarabel, high accuracy)
