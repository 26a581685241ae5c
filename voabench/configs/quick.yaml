# A first look in seconds: two seconds of the paper's circle with WOA, TOA and VOA, solved by DAQP.
# Everything not given here is the paper's circle experiment (`voabench validate quick --dump`).
#
# The paper's obstacle is only approached late in the revolution, so this config moves it: WOA
# was run for 2 s without obstacles, and the obstacle placed 2 cm beside link 3 at t = 1.2 s.
# Result: WOA passes within 1 cm (collides), TOA keeps d >= d1 but loses the path (errors of a
# few cm, hundreds of infeasible ticks), VOA keeps d >= d1 and tracks to about 5e-5 m.
name: quick
description: "Two seconds of the paper's circle, obstacle beside link 3: WOA / TOA / VOA with DAQP"
task: {path: circle, center: [0, 0, 0.7], radius: 0.5, start_angle: 5.6, duration: 2.0}
obstacles: [[0.641, -0.062, 0.297]]
schemes: [woa, toa, voa]
solvers: [daqp]
