# The paper's circle driven by the compiled VOA and by VOA written in Python (voa_scheme.py, a
# plugin file beside this config): the two trajectories agree to 1e-9 m at every tick.
#   voabench run examples/plugins/voa_circle.yaml --out results/voa_circle
name: voa_circle
description: "Paper circle: the compiled VOA beside VOA as a Python scheme plugin, DAQP"
plugins: [./voa_scheme.py]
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
schemes: [voa, voa_py]
solvers: [daqp]
