"""Solvers that plugins register: a function ``solve(problem, **options) -> Solution`` or an
adapter class, by a name that no built-in adapter and no other plugin holds.

A function solver runs like a ``qpsolvers:<name>`` generic call (:mod:`voabench.solvers.generic`):
cold, once per tick, its reported success checked against the accuracy profile's sanity limits
(primal residual, relative duality gap where it returns duals), its exceptions a failed tick.
The config's options are passed to the function as keyword arguments (``sanity_tol`` and
``gap_sanity_tol`` excepted: they set the checks); the accuracy profile reaches it only through
those limits, since only the plugin knows its own tolerance names. Options are checked when a
run is made, as every adapter's are (:func:`~voabench.solvers.base.rejected_option`): the
function is called once on the probe QP with them, so a keyword it does not take is an error
naming the option.
"""

from __future__ import annotations

import importlib.metadata
import re
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import qpsolvers
from qpsolvers import Problem

from voabench._support.origin import BUILT_IN, origin_of
from voabench.errors import describe
from voabench.solvers._common import ADAPTER_KEYS, error_result, sanity_limits
from voabench.solvers.base import SolverAdapter, SolveResult, probe_problem
from voabench.solvers.generic import GenericAdapter

#: a plugin solver's name: what a config's ``solvers:`` lists
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_.+-]*")
#: the prefix of the generic adapters, reserved for qpsolvers' backends
RESERVED_PREFIX = "qpsolvers:"

#: plugin adapters by name, in the order they were registered
PLUGIN_ADAPTERS: dict[str, type[SolverAdapter]] = {}

SolveFunction = Callable[..., qpsolvers.Solution]


class FunctionAdapter(GenericAdapter):
    """A plugin's ``solve(problem, **options)`` per tick, checked like a generic call."""

    name = "plugin:?"
    backend = "plugin"
    supports_warm_start = False
    persistent = False

    def __init__(self, accuracy: str = "default", **options: Any) -> None:
        SolverAdapter.__init__(self, accuracy, **options)
        self._sanity, self._gap_sanity = sanity_limits(accuracy, self.options)
        self.kwargs = {k: v for k, v in self.options.items() if k not in ADAPTER_KEYS}

    @staticmethod
    def function(problem: Problem, **options: Any) -> qpsolvers.Solution:
        raise NotImplementedError  # replaced by each registered function's class

    def check_backend(self) -> None:
        """One call on the probe QP with the options: a keyword the function does not take,
        or a value it refuses, raises here (the message names it)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                type(self).function(probe_problem(), **self.kwargs)
            except TypeError as exc:  # an unexpected keyword: the function's own words
                raise ValueError(describe(exc)) from None

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        t0 = time.perf_counter_ns()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = type(self).function(problem, **self.kwargs)
            solve_ns = time.perf_counter_ns() - t0
        except Exception as exc:
            return error_result(problem, exc, time.perf_counter_ns() - t0)
        try:
            if not isinstance(sol, qpsolvers.Solution):
                raise TypeError(f"{self.name} returned {type(sol).__name__}, not a Solution")
            return self._result(problem, sol, solve_ns)
        except Exception as exc:  # a malformed solution is a failed tick too
            return error_result(problem, exc, solve_ns)


def builtin_names() -> set[str]:
    """Every name the package's own adapters hold, installed or not."""
    # the package this module belongs to is loaded before it, and imports it: read, not import
    registry = sys.modules["voabench.solvers"]
    # the known names hold every built-in adapter but the generic ones, whose prefix is refused
    # apart: listing ADAPTERS would import every backend
    return {k.name for k in registry.KNOWN}


def _check_name(name: object, what: str) -> str:
    if isinstance(name, str) and name.startswith(RESERVED_PREFIX):
        raise ValueError(f"{what}: the prefix {RESERVED_PREFIX!r} is qpsolvers' backends'")
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ValueError(
            f"{what}: a solver name is letters, digits and '_ . + -', starting with a letter, "
            f"got {name!r}"
        )
    return name


def _register(name: str, cls: type[SolverAdapter]) -> None:
    here = origin_of(cls)
    if name in builtin_names():
        raise ValueError(f"solver {name!r} of {here} clashes with the {BUILT_IN} solver {name!r}")
    old = PLUGIN_ADAPTERS.get(name)
    if old is not None and old is not cls and origin_of(old) != here:
        raise ValueError(
            f"solver {name!r} of {here} clashes with the solver {name!r} of {origin_of(old)}"
        )
    # the same origin registering again (an edited plugin file loaded anew) replaces it
    PLUGIN_ADAPTERS[name] = cls


def solver(name: str, backend: str = "plugin") -> Callable[[SolveFunction], SolveFunction]:
    """Register ``solve(problem: qpsolvers.Problem, **options) -> qpsolvers.Solution`` as the
    solver ``name`` (a decorator; the function is returned unchanged). ``backend``: the Python
    package it wraps, whose version manifests then record."""
    _check_name(name, "solver")

    def register(fn: SolveFunction) -> SolveFunction:
        if not callable(fn):
            raise ValueError(f"solver {name!r}: {fn!r} is not a function")
        cls = type(
            f"{name}_FunctionAdapter",
            (FunctionAdapter,),
            {
                "name": name,
                "backend": backend,
                "function": staticmethod(fn),
                "note": (fn.__doc__ or "").strip().splitlines()[0] if fn.__doc__ else "",
                "__module__": getattr(fn, "__module__", None) or __name__,
                "__doc__": fn.__doc__,
            },
        )
        _register(name, cls)
        return fn

    return register


def register_adapter(cls: type[SolverAdapter]) -> type[SolverAdapter]:
    """Register a :class:`~voabench.solvers.base.SolverAdapter` subclass under ``cls.name``
    (usable as a class decorator); ValueError if it is incomplete or its name is taken."""
    if not isinstance(cls, type) or not issubclass(cls, SolverAdapter):
        raise ValueError(
            f"register_adapter: {cls!r} is not a subclass of voabench.solvers.base.SolverAdapter"
        )
    where = f"{cls.__qualname__} of {origin_of(cls)}"
    name = _check_name(getattr(cls, "name", None), f"adapter {where}: name")
    if getattr(cls, "__abstractmethods__", None):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise ValueError(f"adapter {name!r} ({where}) does not define {missing}")
    for attr, kind in (
        ("backend", str),
        ("supports_warm_start", bool),
        ("persistent", bool),
    ):
        if not isinstance(getattr(cls, attr, None), kind):
            raise ValueError(f"adapter {name!r} ({where}): {attr} must be a {kind.__name__}")
    _register(name, cls)
    return cls


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return None


def plugin_rows() -> list[dict[str, Any]]:
    """One :func:`~voabench.solvers.backend_table` row per plugin solver."""
    return [
        {
            "name": name,
            "backend": cls.backend,
            "version": _version(cls.backend),
            "supports_warm_start": cls.supports_warm_start,
            "persistent": cls.persistent,
            "installed": True,
            "note": getattr(cls, "note", "") or "",
            "origin": origin_of(cls),
        }
        for name, cls in PLUGIN_ADAPTERS.items()
    ]
