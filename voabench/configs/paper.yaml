# Both of the paper's experiments (§IV): the circle (§IV-A) and the Lissajous path (§IV-B),
# WOA / TOA / VOA with LVI-PDNN (discrete and the paper-faithful continuous network) and every
# native QP backend. `make demo` runs this config; results/paper/ holds its committed output.
name: paper
description: "Paper §IV: circle and Lissajous experiments, WOA / TOA / VOA, LVI-PDNN and native backends"
include: [paper_circle.yaml, paper_lissajous.yaml]
