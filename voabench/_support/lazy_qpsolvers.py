"""qpsolvers without importing every installed backend: each is imported when it is called.

``import qpsolvers`` imports every QP backend it finds installed (OSQP, HiGHS, ProxSuite, SCS,
... and CVXPY where installed), a third of a second or more, although a run calls one or two of
them and most of voabench needs only ``qpsolvers.Problem``. qpsolvers has no option for this, so
:func:`install` puts the ``qpsolvers`` package (and its ``qpsolvers.solvers``) in
``sys.modules`` without running their ``__init__``: their submodules import as usual
(``Problem``, ``Solution`` and the exceptions come from theirs alone), :func:`solve_function`
imports the one backend module a generic call needs, and the first access to any other name
(``qpsolvers.solve_problem``, ``available_solvers``, ``from qpsolvers import *``) runs the real
``__init__`` into the same module objects, so from then on the package is exactly what a plain
import makes. A process that imported qpsolvers before voabench keeps its plain import.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Any

PACKAGE = "qpsolvers"
SOLVERS = "qpsolvers.solvers"

#: names the package's ``__init__`` re-exports from one light submodule (no backend behind it)
LIGHT = {
    "Problem": "problem",
    "Solution": "solution",
    "ActiveSet": "active_set",
    **{
        name: "exceptions"
        for name in (
            "NoSolverSelected",
            "ParamError",
            "ProblemError",
            "QPError",
            "SolverError",
            "SolverNotFound",
        )
    },
}


def _deferred(module: ModuleType, spec: ModuleSpec, light: dict[str, str]) -> Callable[[str], Any]:
    """The ``__getattr__`` of a package whose ``__init__`` has not run yet."""

    def __getattr__(name: str) -> Any:
        sub = light.get(name)
        if sub is not None:
            value = getattr(importlib.import_module(f"{spec.name}.{sub}"), name)
            setattr(module, name, value)
            return value
        # any other name, a submodule's too (``solve_problem`` is both: the ``__init__`` binds
        # the function over the module), is what the real package has
        _complete(module, spec)
        try:
            return module.__dict__[name]
        except KeyError:
            raise AttributeError(f"module {spec.name!r} has no attribute {name!r}") from None

    return __getattr__


def _complete(module: ModuleType, spec: ModuleSpec) -> None:
    """Run the package's real ``__init__`` into ``module`` (once)."""
    if module.__dict__.pop("__getattr__", None) is None or spec.loader is None:
        return
    spec.loader.exec_module(module)


def _defer(name: str, light: dict[str, str]) -> None:
    spec = importlib.util.find_spec(name)
    if spec is None or spec.loader is None or spec.submodule_search_locations is None:
        return  # not installed (or not a package): a plain import gives the usual error
    module = importlib.util.module_from_spec(spec)
    module.__getattr__ = _deferred(module, spec, light)  # type: ignore[method-assign]
    sys.modules[name] = module
    if "." in name:
        parent, _, child = name.rpartition(".")
        setattr(sys.modules[parent], child, module)


def install() -> None:
    """Make ``qpsolvers`` import its backends on demand (nothing if it is imported already)."""
    if PACKAGE in sys.modules:
        return
    _defer(PACKAGE, LIGHT)
    if PACKAGE in sys.modules:
        _defer(SOLVERS, {})


def solve_function(solver: str) -> Callable[..., Any]:
    """qpsolvers' ``<solver>_solve_problem``, importing that backend's module alone.

    Raises ImportError when the backend (or qpsolvers' module for it) is not installed.
    """
    if not solver.isidentifier():
        raise ImportError(f"no qpsolvers backend {solver!r}")
    try:
        module = importlib.import_module(f"{SOLVERS}.{solver}_")
    except ModuleNotFoundError as exc:
        raise ImportError(f"qpsolvers backend {solver!r} is not installed: {exc}") from None
    try:
        return getattr(module, f"{solver}_solve_problem")
    except AttributeError:
        raise ImportError(f"no qpsolvers backend {solver!r}") from None


def available_solvers() -> list[str]:
    """``qpsolvers.available_solvers``: every installed backend, each imported to know it."""
    qpsolvers = importlib.import_module(PACKAGE)
    return list(qpsolvers.available_solvers)
