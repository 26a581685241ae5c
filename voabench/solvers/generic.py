"""``qpsolvers:<name>``: one cold ``qpsolvers.solve_problem`` call per tick.

This is the baseline most users have: qpsolvers builds a fresh solver from the problem on every
call (converting dense matrices to sparse for sparse-only backends) and returns its solution.
Nothing persists between ticks.

**Warm start:** no (cold by design; ``warm_start`` is ignored).

A reported success is checked like the native adapters' (primal residual and relative duality
gap against the profile's sanity limits, :mod:`voabench.solvers.profiles`) and turned into a
failed tick if it does not hold. Options that matter: the accuracy profile, mapped by
:mod:`voabench.solvers.profiles` to the backend's own names (``default`` passes none, so each
backend runs with its own defaults as qpsolvers sets them), and any keyword option, forwarded to
``solve_problem``. Solver output is
silenced (``verbose=False``), and so are qpsolvers' warnings (dense-to-sparse conversion, "solver
exited with status ...") and HiGHS's once-per-process banner (C-level stdout is sent to
``/dev/null`` around the first HiGHS call).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from qpsolvers import Problem, Solution

from voabench._support import lazy_qpsolvers
from voabench.errors import describe
from voabench.solvers._common import (
    ADAPTER_KEYS,
    captured_c_output,
    dense,
    error_result,
    failed,
    make_result,
    sanity_limits,
)
from voabench.solvers.base import SolverAdapter, SolveResult
from voabench.solvers.profiles import solver_options
from voabench.solvers.residuals import EMPTY_1D, EMPTY_2D, primal_violation, relative_gap

#: qpsolvers solver name -> the Python package that provides it (for versions)
PACKAGES: dict[str, str] = {
    "clarabel": "clarabel",
    "cvxopt": "cvxopt",
    "daqp": "daqp",
    "ecos": "ecos",
    "gurobi": "gurobipy",
    "highs": "highspy",
    "hpipm": "hpipm_python",
    "jaxopt_osqp": "jaxopt",
    "kvxopt": "kvxopt",
    "mosek": "mosek",
    "osqp": "osqp",
    "piqp": "piqp",
    "proxqp": "proxsuite",
    "qpalm": "qpalm",
    "qpax": "qpax",
    "qpoases": "qpoases",
    "qpswift": "qpSWIFT",
    "quadprog": "quadprog",
    "scs": "scs",
    "sip": "sip_python",
}


#: backends that print a banner to the C-level stdout the first time they are used in a process
_BANNER_ONCE = {"highs"}
_bannered: set[str] = set()


@contextlib.contextmanager
def _quiet_fd_stdout() -> Iterator[None]:
    """Send file descriptor 1 (C-level stdout) to /dev/null for the duration."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def qpsolvers_names() -> list[str]:
    """``qpsolvers.available_solvers`` (the installed backends qpsolvers can call)."""
    return lazy_qpsolvers.available_solvers()


def solve_problem(problem: Problem, backend: Callable[..., Solution], **kwargs: Any) -> Solution:
    """What ``qpsolvers.solve_problem(problem, solver=<name>, **kwargs)`` does, given that
    backend's function (:func:`~voabench._support.lazy_qpsolvers.solve_function`: only its
    module is imported, where qpsolvers' own call imports every installed backend)."""
    problem.check_constraints()
    return backend(problem, **kwargs)


def _status(sol: Solution) -> tuple[str, int]:
    """Best-effort status text and iteration count from a backend's ``extras``."""
    info = sol.extras.get("info") if isinstance(sol.extras, dict) else None
    status = getattr(info, "status", None) if info is not None else None
    if status is None and isinstance(sol.extras, dict):
        status = sol.extras.get("status")
    iters = -1
    for key in ("iter", "iterations", "iter_count", "simplex_iteration_count"):
        v = getattr(info, key, None) if info is not None else None
        if isinstance(v, int | np.integer):
            iters = int(v)
            break
    text = str(status) if status is not None else ("found" if sol.found else "not found")
    return text, iters


def _checks(problem: Problem, sol: Solution) -> tuple[float, float]:
    """``(primal violation, relative duality gap)`` of a backend's solution; the gap is 0 where
    the backend gave no duals (nothing to check)."""
    P = np.ascontiguousarray(dense(problem.P), dtype=float)
    q = np.ascontiguousarray(problem.q, dtype=float)
    n = q.shape[0]
    A, b, m = (
        (EMPTY_2D, EMPTY_1D, 0)
        if problem.A is None
        else (
            np.ascontiguousarray(dense(problem.A), dtype=float),
            np.ascontiguousarray(problem.b, dtype=float).reshape(-1),
            problem.A.shape[0],
        )
    )
    G, h, k = (
        (EMPTY_2D, EMPTY_1D, 0)
        if problem.G is None
        else (
            np.ascontiguousarray(dense(problem.G), dtype=float),
            np.ascontiguousarray(problem.h, dtype=float).reshape(-1),
            problem.G.shape[0],
        )
    )
    lb = np.full(n, -np.inf) if problem.lb is None else np.asarray(problem.lb, dtype=float)
    ub = np.full(n, np.inf) if problem.ub is None else np.asarray(problem.ub, dtype=float)
    x = np.ascontiguousarray(sol.x, dtype=float)
    viol = primal_violation(A, b, m, G, h, k, lb, ub, x)
    if not np.isfinite(viol) or sol.y.size != m or sol.z.size != k:
        return viol, 0.0
    c = np.ascontiguousarray
    return viol, relative_gap(P, q, b, m, h, k, c(lb), c(ub), x, c(sol.y), c(sol.z), c(sol.z_box))


class GenericAdapter(SolverAdapter):
    """Cold ``qpsolvers.solve_problem(problem, solver=<name>)`` per tick."""

    name = "qpsolvers:?"
    backend = "qpsolvers"
    supports_warm_start = False
    persistent = False
    solver = ""

    def __init__(self, accuracy: str = "default", **options: Any) -> None:
        super().__init__(accuracy, **options)
        self._sanity, self._gap_sanity = sanity_limits(accuracy, self.options)
        backend = {k: v for k, v in self.options.items() if k not in ADAPTER_KEYS}
        self.kwargs: dict[str, Any] = {**solver_options(self.solver, accuracy), **backend}
        self._backend = lazy_qpsolvers.solve_function(self.solver)

    def check_backend(self) -> None:
        """One ``solve_problem`` call on the probe QP with the options: qpsolvers (or the
        backend) raises for an option it does not take; what a backend prints instead of a
        message is kept."""
        from voabench.solvers.base import probe_problem

        error: Exception | None = None
        with captured_c_output() as lines, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                solve_problem(probe_problem(), self._backend, verbose=False, **self.kwargs)
            except Exception as exc:
                error = exc
        if error is not None:
            said = [ln for ln in lines if "error" in ln.lower()]
            raise ValueError("; ".join([describe(error), *said]))

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        t0 = time.perf_counter_ns()
        try:
            quiet = self.solver in _BANNER_ONCE and self.solver not in _bannered
            fd_quiet = _quiet_fd_stdout() if quiet else contextlib.nullcontext()
            with warnings.catch_warnings(), fd_quiet:
                warnings.simplefilter("ignore")
                sol = solve_problem(problem, self._backend, verbose=False, **self.kwargs)
            _bannered.add(self.solver)
            solve_ns = time.perf_counter_ns() - t0
        except Exception as exc:
            return error_result(problem, exc, time.perf_counter_ns() - t0)
        try:
            return self._result(problem, sol, solve_ns)
        except Exception as exc:  # a malformed solution is a failed tick too
            return error_result(problem, exc, solve_ns)

    def _result(self, problem: Problem, sol: Solution, solve_ns: int) -> SolveResult:
        status, iters = _status(sol)
        extras = {"build_time": sol.build_time, "backend_solve_time": sol.solve_time}
        if not sol.found or sol.x is None:
            return failed(problem, status, solve_ns, iters, extras)
        n = np.shape(problem.q)[0]
        sol.x = np.asarray(sol.x, dtype=float)
        sol.y = np.asarray(sol.y if sol.y is not None else np.zeros(0), dtype=float).reshape(-1)
        sol.z = np.asarray(sol.z if sol.z is not None else np.zeros(0), dtype=float).reshape(-1)
        sol.z_box = np.asarray(
            sol.z_box if sol.z_box is not None else np.zeros(n), dtype=float
        ).reshape(-1)
        x = sol.x
        viol, gap = _checks(problem, sol)
        why = ""
        if not viol <= self._sanity:
            why = f"primal residual {viol:.3g} > {self._sanity:.3g}"
        else:
            if not gap <= self._gap_sanity:
                why = f"relative duality gap {gap:.3g} > {self._gap_sanity:.3g}"
        if why:
            return failed(problem, f"{status}: rejected, {why}", solve_ns, iters, extras)
        return make_result(
            problem,
            x=x,
            y=sol.y,
            z=sol.z,
            z_box=sol.z_box,
            status=status,
            iterations=iters,
            solve_ns=solve_ns,
            obj=sol.obj,
            extras=extras,
        )


def generic_adapter(solver: str) -> type[GenericAdapter]:
    """The adapter class ``qpsolvers:<solver>``."""
    return type(
        f"Qpsolvers_{solver}_Adapter",
        (GenericAdapter,),
        {
            "name": f"qpsolvers:{solver}",
            "backend": PACKAGES.get(solver, solver),
            "solver": solver,
            "__doc__": f"Cold qpsolvers.solve_problem(problem, solver={solver!r}) per tick.",
        },
    )
