"""What a plugin imports to register its own solvers, schemes and paths with voabench.

A plugin is a module (a ``.py`` file a config lists under ``plugins:``, an importable module, or
an installed entry point of the group ``voabench.plugins``) that registers what it defines when
it is imported; ``docs/extending.md`` shows one of each kind::

    import qpsolvers
    from voabench.plugins import solver

    @solver("my_osqp")
    def solve(problem: qpsolvers.Problem, **options) -> qpsolvers.Solution:
        return qpsolvers.solve_problem(problem, solver="osqp", **options)

- :func:`solver`: a function ``solve(problem, **options) -> Solution``, run cold once per tick
  like a ``qpsolvers:`` generic call;
- :func:`register_adapter`: a :class:`~voabench.solvers.base.SolverAdapter` subclass, for a
  persistent, warm-started solver;
- :class:`Path` and :func:`register_path`: a reference path, ``task: {path: NAME}``, its
  parameters a :class:`PathParams` model (``Vec3``, ``Positive``, ... are checked types that
  keep a stored config readable: a run's resolved config is JSON, where a tuple is a list);
- :class:`PairScheme` and :func:`register_scheme`: an avoidance scheme written in Python.

A name already held by a built-in or by another plugin is refused, naming both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from voabench._support.lazy import lazy_names
from voabench.solvers.base import SolverAdapter, SolveResult
from voabench.solvers.plugins import register_adapter, solver
from voabench.tasks.base import Path, PathParams, register_path
from voabench.tasks.params import Finite, Positive, Vec2, Vec3

#: names resolved on first use from the scheme layer (it loads the compiled builder)
_LAZY = {
    "Pair": "voabench.schemes.plugin",
    "PairScheme": "voabench.schemes.plugin",
    "register_scheme": "voabench.schemes.plugin",
}

if TYPE_CHECKING:
    from voabench.schemes.plugin import Pair, PairScheme, register_scheme

__all__ = [
    "Finite",
    "Pair",
    "PairScheme",
    "Path",
    "PathParams",
    "Positive",
    "SolveResult",
    "SolverAdapter",
    "register_adapter",
    "register_path",
    "register_scheme",
    "solver",
    "Vec2",
    "Vec3",
]


__getattr__ = lazy_names(__name__, _LAZY, globals())


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
