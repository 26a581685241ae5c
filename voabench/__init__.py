"""voabench: QP-based obstacle avoidance for a wheeled mobile redundant manipulator.

One problem builder emits the WOA, TOA-I, TOA-II, VOA and velocity-damper QPs at every
control tick; pluggable solver adapters (the paper's LVI-PDNN, OSQP, Clarabel, PIQP, ProxQP,
DAQP, any qpsolvers backend, a CVXPY reference) solve them under a config-driven harness.

The public API is importable from here and loaded on first use, so ``import voabench`` costs
nothing::

    from voabench import load_experiment, run_and_report
    run_and_report(load_experiment("quick"), Path("results/quick"))
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

from voabench._support.lazy import lazy_names as _lazy_names  # noqa: E402
from voabench._support.lazy_qpsolvers import install as _lazy_qpsolvers  # noqa: E402
from voabench._support.numba_cache import ensure_fresh as _ensure_fresh_cache  # noqa: E402

# before any kernel loads from numba's cache: drop it if the compiled sources changed
_ensure_fresh_cache()
# before anything imports qpsolvers: its backends are imported when a solver is called
_lazy_qpsolvers()

#: public name -> the module that defines it
_API = {
    "load_experiment": "voabench.config.load",
    "run_and_report": "voabench.workflows.pipeline",
    "make_adapter": "voabench.solvers",
    "available_adapters": "voabench.solvers",
    "ProblemBuilder": "voabench.schemes.builder",
    "Scheme": "voabench.schemes.base",
    "SolverAdapter": "voabench.solvers.base",
    "run_closed_loop": "voabench.sim",
    "VoabenchError": "voabench.errors",
    "ConfigError": "voabench.errors",
}

__all__ = [
    "ConfigError",
    "ProblemBuilder",
    "Scheme",
    "SolverAdapter",
    "VoabenchError",
    "__version__",
    "available_adapters",
    "load_experiment",
    "make_adapter",
    "run_and_report",
    "run_closed_loop",
]

if TYPE_CHECKING:
    from voabench.config.load import load_experiment
    from voabench.errors import ConfigError, VoabenchError
    from voabench.schemes.base import Scheme
    from voabench.schemes.builder import ProblemBuilder
    from voabench.sim import run_closed_loop
    from voabench.solvers import available_adapters, make_adapter
    from voabench.solvers.base import SolverAdapter
    from voabench.workflows.pipeline import run_and_report


__getattr__ = _lazy_names("voabench", _API, globals())


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
