# A study of the circle experiment (paper_circle.yaml) over 2,000 random scenes: the obstacle
# drawn uniformly over the box x in [0.0, 0.45] m, y in [-0.45, 0.0] m, z in [0.82, 0.88] m
# (the quarter of the circle where the paper put its obstacle, inside the path, where the arm
# sweeps, around the paper's obstacle height 0.85 m), the base heading drawn in [5.35, 5.45] rad
# around the paper's 5.4, and the circle's radius drawn from N(0.5 m, 0.01 m). The box is the
# part of robustness_circle's grid where WOA collides about as often as not: 43 of a 100-scene
# pilot of this config collided under WOA. Every scheme runs on the same scenes (a paired
# design), solved by DAQP (exact active set, the fastest backend here). Success = no collision
# (d >= d1 throughout) and max position error <= 1e-3 m. No ticks are stored (ticks_every: 0):
# the study's tables come from the per-run summaries; rerun one scene alone, every tick stored,
# with `voabench run configs/study_circle_random.yaml --only sample-00042/voa/daqp`.
name: study_circle_random
description: "Circle experiment, 2000 random scenes (obstacle position, heading, radius): success rates with Wilson intervals, paired McNemar comparisons"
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
obstacles: [{position: [0.45, -0.05, 0.85]}]
links: all
avoidance: {d1: 0.05, d2: 0.10, nu_mode: previous, extended_line: false}
limits: {p: 2.0}
control: {dt: 0.001, feedback_gain: 5.0}
schemes: [woa, toa, voa, damper]
solvers: [daqp]
accuracy: default
infeasible: relax
mode: closed_loop
ticks_every: 0
sample:
  n: 2000
  seed: 7
  vars:
    obstacles.0.position: {uniform: {low: [0.0, -0.45, 0.82], high: [0.45, 0.0, 0.88]}}
    initial.heading: {uniform: {low: 5.35, high: 5.45}}
    task.radius: {normal: {mean: 0.5, std: 0.01}}
