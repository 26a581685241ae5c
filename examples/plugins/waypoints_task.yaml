# A recorded end-effector demonstration replayed as a task: the JACO2 wheelchair follows the
# built-in waypoints path, a clamped C2 spline through the points of demo_waypoints.csv
# (columns t, x, y, z; read from this file's folder), starting and ending at rest; no
# obstacle (add one under obstacles: as in any config).
#
#   voabench run waypoints_task.yaml --out results/waypoints_task
name: waypoints_task
description: "A recorded demonstration (demo_waypoints.csv) replayed by the JACO2 wheelchair"
task: {path: waypoints, file: demo_waypoints.csv, duration: 6.0}
obstacles: []
schemes: [woa, voa]
solvers: [daqp]
