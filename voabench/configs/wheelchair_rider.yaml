# The arm reaching across in front of its rider: the JACO2 on the paper's wheelchair, mounted on
# the right side rail, with the wheelchair's seat, backrest and armrests and a seated
# 50th-percentile man (rider: seated_adult, voabench/obstacles/rider.py: twelve boxes, capsules
# and a sphere in the platform frame, moving with the base). The end effector goes from the
# arm's side to a point in front of the rider's chest and back. Without avoidance the wrist
# passes through the rider's right forearm (a negative surface distance) and into the seat;
# VOA and the damper keep d1 from every rider body with every link, and their path.
#
# Chosen here, not in the paper:
# - the mount (0.15, -0.43, auto): on the right side rail, 12 cm outside the armrest (the
#   arm's base column stays beyond d2 of the chair and the rider); its height puts the end
#   effector at the path's start
# - the paper's theta(0) (the arm folded beside the chair), heading 0, the base placed so that
#   the end effector starts on the path
# - the path: waypoints from the start to (0.35, -0.05, 0.90) in 5 s and back in 5 s: 0.30 m in
#   front of the chest, at its height (a clamped spline: at rest at both ends); the point was
#   picked from a 3 x 3 x 3 grid of front points (x 0.25-0.35, y -0.05-0.15, z 0.8-1.0) as one
#   where WOA collides and VOA and the damper both succeed
# - damper_gain 0.1 m/s: near a person the damper may approach at 0.1 m/s at d2 (NEO's 1 m/s is
#   for obstacles); with 1 m/s its discrete steps end 1.2e-6 m inside d1
name: wheelchair_rider
description: "JACO2 on the wheelchair reaching across in front of its seated rider (12 attached bodies): WOA / TOA / VOA / damper"
robot:
  preset: jaco2_wheelchair
  mount: [0.15, -0.43, auto]
initial:
  theta_pi: [-1.46, 1.44, 0.48, 1.27, 0.58, 0.77]
  heading: 0.0
  place_base: on_path_start
task:
  path: waypoints
  times: [0.0, 5.0, 10.0]
  points: [[0.1557, -0.6761, 0.7980], [0.35, -0.05, 0.90], [0.1557, -0.6761, 0.7980]]
  duration: 10.0
obstacles: []
rider: seated_adult
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false, damper_gain: 0.1}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa, damper]
solvers: [daqp]
accuracy: default
infeasible: relax
mode: closed_loop
