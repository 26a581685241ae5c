"""Two solvers wrapping OSQP, registered as a plugin: a config lists this file under
``plugins:`` and its ``solvers:`` may then name ``osqp_cold`` and ``osqp_warm``.

- ``osqp_cold``: a function, one cold ``qpsolvers.solve_problem`` call per tick (what
  ``@solver`` is for: any QP solver reachable from Python in a few lines);
- ``osqp_warm``: an adapter class that keeps one OSQP object for the whole run, updates its
  data in place each tick and starts from the previous tick's solution (what
  ``register_adapter`` is for: a persistent, warm-started solver).

Check them as voabench checks its own: ``voabench.testing.check_solver("osqp_warm")``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import qpsolvers
import scipy.sparse as spa
from qpsolvers import Problem, Solution

from voabench.plugins import SolverAdapter, SolveResult, register_adapter, solver

#: OSQP's tolerances unless the config gives others: tight enough for the accuracy checks
#: (voabench.testing.check_solver asks for 1e-6; OSQP's own default is 1e-3)
TOLERANCES = {"eps_abs": 1e-8, "eps_rel": 1e-8}


@solver("osqp_cold", backend="osqp")
def osqp_cold(problem: Problem, **options: Any) -> Solution:
    """OSQP through qpsolvers, a fresh solver every tick."""
    return qpsolvers.solve_problem(problem, solver="osqp", **{**TOLERANCES, **options})


@register_adapter
class WarmOSQP(SolverAdapter):
    """One OSQP object per run: ``l <= [A; G; I] x <= u``, ``G`` padded to ``max_ineq`` rows
    (a padded row is ``-inf <= 0 x <= inf``), every matrix entry stored so that the sparsity
    pattern never changes and each tick is an in-place update."""

    name = "osqp_warm"
    backend = "osqp"
    supports_warm_start = True
    persistent = True

    def __init__(self, accuracy: str = "default", **options: Any) -> None:
        super().__init__(accuracy, **options)
        import osqp

        self._osqp = osqp
        self.settings = {**TOLERANCES, "verbose": False, **self.options}
        self._solver: Any = None

    def check_backend(self) -> None:
        """OSQP raises for a setting it does not know: try them on a one-variable problem."""
        probe = self._osqp.OSQP()
        try:
            probe.setup(
                spa.csc_matrix([[1.0]]), np.zeros(1), spa.csc_matrix([[1.0]]), [-1.0], [1.0],
                **self.settings,
            )  # fmt: skip
        except Exception as exc:
            raise ValueError(str(exc).strip().splitlines()[0]) from None

    def reset(self) -> None:
        self._solver = None  # the next tick builds a fresh, cold solver

    def _stacked(self, problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = problem.q.shape[0]
        rows = [np.zeros((self.n_eq, n)), np.zeros((self.max_ineq, n)), np.eye(n)]
        low = [np.zeros(self.n_eq), np.full(self.max_ineq, -np.inf), np.full(n, -np.inf)]
        up = [np.zeros(self.n_eq), np.full(self.max_ineq, np.inf), np.full(n, np.inf)]
        if problem.A is not None:
            m = problem.A.shape[0]
            rows[0][:m], low[0][:m], up[0][:m] = problem.A, problem.b, problem.b
        if problem.G is not None:
            k = problem.G.shape[0]
            rows[1][:k], up[1][:k] = problem.G, problem.h
        if problem.lb is not None:
            low[2] = np.asarray(problem.lb, dtype=float)
        if problem.ub is not None:
            up[2] = np.asarray(problem.ub, dtype=float)
        return np.vstack(rows), np.concatenate(low), np.concatenate(up)

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        n = problem.q.shape[0]
        m = 0 if problem.A is None else problem.A.shape[0]
        k = 0 if problem.G is None else problem.G.shape[0]
        t0 = time.perf_counter_ns()
        try:
            if m > self.n_eq or k > self.max_ineq or n != self.n:
                self.setup(n, max(m, self.n_eq), max(k, self.max_ineq), self.dt)
            M, low, up = self._stacked(problem)
            # every entry stored (zeros too), column by column: the pattern never changes
            r, c = np.tril_indices(n)
            Px = np.asarray(problem.P, dtype=float)[c, r]  # upper triangle, column-major
            Ax = M.T.reshape(-1)
            if self._solver is None:
                self._solver = self._osqp.OSQP()
                full_P = spa.triu(spa.csc_matrix(np.ones((n, n))), format="csc")
                full_P.sort_indices()
                full_P.data[:] = Px
                full_A = spa.csc_matrix(np.ones(M.shape))
                full_A.data[:] = Ax
                self._solver.setup(full_P, problem.q, full_A, low, up, **self.settings)
            else:
                self._solver.update(q=problem.q, l=low, u=up, Px=Px, Ax=Ax)
                if not warm_start:
                    self._solver.warm_start(x=np.zeros(n), y=np.zeros(M.shape[0]))
            res = self._solver.solve()
        except Exception as exc:  # a backend failure is a failed tick, never an escape
            self.reset()
            sol = Solution(problem, found=False)
            return SolveResult(sol, f"error: {exc}", -1, time.perf_counter_ns() - t0, error=True)
        solve_ns = time.perf_counter_ns() - t0
        status = str(res.info.status)
        found = status == "solved" and np.all(np.isfinite(res.x))
        sol = Solution(problem, found=bool(found))
        if found:
            y = np.asarray(res.y, dtype=float)
            sol.x = np.asarray(res.x, dtype=float)
            sol.y = y[:m]
            sol.z = y[self.n_eq : self.n_eq + k]
            sol.z_box = y[self.n_eq + self.max_ineq :]
            sol.obj = float(res.info.obj_val)
        else:
            self.reset()
        return SolveResult(sol, status, int(res.info.iter), solve_ns)
