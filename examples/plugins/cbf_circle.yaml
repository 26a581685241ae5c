# The paper's circle (voabench's embedded paper_circle) with a control-barrier-function scheme
# from a plugin file beside this config, against VOA and the velocity damper:
#   voabench run examples/plugins/cbf_circle.yaml --out results/cbf_circle
# cbf_scheme.py registers the scheme "cbf"; its parameter gamma [1/s] is given here as a
# solver's options are.
name: cbf_circle
description: "Paper circle: VOA, the velocity damper and a CBF scheme (plugin), DAQP"
plugins: [./cbf_scheme.py]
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
avoidance: {d1: 0.05, d2: 0.10}
schemes: [voa, damper, {cbf: {gamma: 5.0}}]
solvers: [daqp]
