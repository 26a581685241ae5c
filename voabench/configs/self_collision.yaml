# The arm folding onto itself: the JACO2 on the paper's wheelchair, no obstacle, its end
# effector sent from an open pose towards the arm's own base column and back, which folds the
# forearm and wrist onto the upper arm and the column. Link-link pairs (self_collision: auto)
# are measured on every tick; VOA and the other schemes give them the rows they give obstacle
# pairs, with the relative Jacobian of the two critical points. WOA folds the wrist into the
# upper arm (min_self_distance_m 0.0098 m, below d1); VOA keeps d1 and its path.
#
# Chosen here, not in the paper:
# - the links are bare segments (the paper's links: link_radius 0), so d1 = 0.05 m holds
#   between link axes; auto pairs every two links not joined by less than d2 of chain
#   (the JACO2's 9.8 mm segment 3 makes links 2 and 4 as good as adjacent, the 86 mm
#   segment 5 links 4 and 6): eight pairs
# - the start pose: drawn at random around the paper's theta(0) (normal, 0.6 rad per joint,
#   seed 3) among poses with every link-link pair above 0.13 m and the end effector between
#   0.45 and 0.85 m high and at least 0.35 m from the base column; the first that met them
# - the path: waypoints, out to 0.12 m from the base column (horizontally, towards the start)
#   and 5 cm up in 5 s, and back in 5 s (a clamped spline: at rest at both ends)
name: self_collision
description: "JACO2 folding onto itself (end effector sent to its own base column and back): self-collision pairs, WOA / TOA / VOA / damper"
robot:
  preset: jaco2_wheelchair
  mount: [0.15, 0.0, auto]
initial:
  theta: [-4.755, 4.123, 0.875, 3.755, 2.111, 2.276]
  heading: 0.0
  place_base: on_path_start
task:
  path: waypoints
  times: [0.0, 5.0, 10.0]
  points: [[0.1489, -0.4623, 0.7839], [0.1497, -0.12, 0.8339], [0.1489, -0.4623, 0.7839]]
  duration: 10.0
obstacles: []
self_collision: {pairs: auto}
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa, damper]
solvers: [daqp]
accuracy: default
infeasible: relax
mode: closed_loop
