"""Values shared by the configuration schema and the compiled core, in a module that imports
nothing: the schema's defaults come from here, so validating a config loads no compiled code."""

from typing import Literal, get_args

#: Weight w of the task penalty in the relaxed problem: the task residual outweighs the ½|x|²
#: regularisation by four orders, so a relaxed step tracks as closely as the constraints allow;
#: cond(P) grows like w, and 1e6 left interior-point and first-order solvers ill-conditioned
#: (same trajectories on the paper's runs at 1e4 and 1e6).
RELAX_WEIGHT = 1e4

#: Accuracy profiles: the absolute tolerance each maps to in every solver's own option names
#: (``default``: each solver's own defaults).
ACCURACY_PROFILES: dict[str, float | None] = {
    "default": None,
    "low": 1e-3,
    "mid": 1e-6,
    "high": 1e-9,
}
ACCURACIES = tuple(ACCURACY_PROFILES)
Accuracy = Literal["default", "low", "mid", "high"]
assert get_args(Accuracy) == ACCURACIES

#: What the control loop does on a tick without a solution: solve the relaxed problem, hold
#: still, or stop the run.
INFEASIBLE_POLICIES = ("relax", "hold", "fail")
InfeasiblePolicy = Literal["relax", "hold", "fail"]
assert get_args(InfeasiblePolicy) == INFEASIBLE_POLICIES

#: Which control loop runs a closed-loop run: the compiled one where the run is eligible
#: (``auto``), always the Python one, or the compiled one and an error where it cannot run.
CONTROL_LOOPS = ("auto", "python", "compiled")
ControlLoop = Literal["auto", "python", "compiled"]
assert get_args(ControlLoop) == CONTROL_LOOPS

#: The paper's initial arm configuration (D-H variables) in units of pi.
PAPER_THETA0_PI = (-1.46, 1.44, 0.48, 1.27, 0.58, 0.77)

#: Polar angle [rad] of the circle task's start r_d(0), the default of the task model and of
#: the config alike (the paper gives none; this one, with the paper circle's base heading 5.4
#: rad, reproduces the paper's circle result: docs/design.md).
CIRCLE_START_ANGLE = 5.6

#: The built-in schemes' names, in registry order: a config's schemes are checked against them
#: without importing the schemes' compiled kernels (the registry asserts it holds the same).
BUILTIN_SCHEMES = ("woa", "toa1", "toa", "voa", "damper")
