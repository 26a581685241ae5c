"""Values shared by the configuration schema and the compiled core, in a module that imports
nothing: the schema's defaults come from here, so validating a config loads no compiled code."""

#: Weight w of the task penalty in the relaxed problem: the task residual outweighs the ½|x|²
#: regularisation by four orders, so a relaxed step tracks as closely as the constraints allow;
#: cond(P) grows like w, and 1e6 left interior-point and first-order solvers ill-conditioned
#: (same trajectories on the paper's runs at 1e4 and 1e6).
RELAX_WEIGHT = 1e4
