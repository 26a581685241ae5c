# The two solvers of my_solvers.py beside the built-in DAQP on four seconds of the paper's
# circle, with the obstacle of the quick config (2 cm beside link 3 at t = 1.2 s).
#
#   voabench solvers --plugins my_solvers.py     # the table lists them, origin: this file
#   voabench run my_solvers.yaml --out results/my_solvers
name: my_solvers
description: "Plugin solvers (OSQP cold and warm, from my_solvers.py) beside DAQP on the circle"
plugins: [./my_solvers.py]
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 4.0}
obstacles: [[0.641, -0.062, 0.297]]
schemes: [woa, voa]
solvers:
  - daqp
  - osqp_cold
  - osqp_warm
  # a plugin solver takes options as a built-in one does; they are checked before any tick
  - {osqp_warm_loose: {solver: osqp_warm, eps_abs: 1.0e-5, eps_rel: 1.0e-5}}
