# A first look: two seconds of the paper's circle with WOA, TOA and VOA, solved by DAQP.
# Everything not given here is the paper's circle experiment (see `voabench validate quick --dump`).
name: quick
description: Two seconds of the paper's circle experiment, WOA / TOA / VOA with DAQP
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 2.0}
obstacles: [[0.45, -0.05, 0.85]]
schemes: [woa, toa, voa]
solvers: [daqp]
