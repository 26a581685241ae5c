# The figure_eight path of my_paths.py, driven by the JACO2 wheelchair (the base is placed so
# that the end effector starts on the path, as for every path), with WOA and VOA.
#
#   voabench run my_paths.yaml --out results/my_paths
name: my_paths
description: "A plugin path (figure_eight, from my_paths.py) on the JACO2 wheelchair"
plugins: [./my_paths.py]
task: {path: figure_eight, center: [0.0, -0.25, 0.7], a: 0.1, b: 0.1, period: 8.0, duration: 8.0}
obstacles: []
schemes: [woa, voa]
solvers: [daqp]
