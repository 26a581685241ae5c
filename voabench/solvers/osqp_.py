"""OSQP (operator-splitting ADMM, sparse), persistent.

The solver object is set up once per run with a fixed CSC pattern: ``P`` as its full upper
triangle and the stacked constraint matrix ``[A; G padded to max_ineq; I]`` as fully dense
columns, with explicit zeros kept, so that every tick is an in-place ``update(q, l, u, Px, Ax)``
(``Px`` only when ``P`` changed). Padded ``G`` rows and missing equality rows get ``l = -inf,
u = +inf``.

**Warm start:** yes — OSQP starts from the previous tick's ``x``/``y`` (its own
``warm_starting``); ``warm_start=False`` resets them to zero first, and a warm solve that fails
is retried once from zero.

Options that matter: the profile's ``eps_abs``/``eps_rel``/``max_iter``; ``polishing`` is on by
default here (after ADMM stops, OSQP solves the KKT system of the guessed active set, which gives
the exact solution when the guess is right; ``polishing=False`` gives plain ADMM accuracy).
Any other OSQP setting may be passed as a keyword option.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import osqp
import scipy.sparse as spa
from qpsolvers import Problem

from voabench.solvers._common import (
    DenseQP,
    PersistentAdapter,
    captured_c_output,
    failed,
    make_result,
)
from voabench.solvers.base import SolveResult
from voabench.solvers.profiles import solver_options


class OSQPAdapter(PersistentAdapter):
    """OSQP with one solver object per run, updated in place each tick."""

    name = "osqp"
    backend = "osqp"
    supports_warm_start = True

    def __init__(self, accuracy: str = "default", **options: Any) -> None:
        super().__init__(accuracy, **options)
        self.settings: dict[str, Any] = {
            "verbose": False,
            "polishing": True,
            "warm_starting": True,
            **solver_options("osqp", accuracy),
            **self.backend_options,
        }
        self._solver: osqp.OSQP | None = None
        self._cold = True

    def reset(self) -> None:
        self._cold = True

    def check_backend(self) -> None:
        """OSQP's own settings validation (``setup`` on a one-variable QP), with the reason it
        prints instead of raising."""
        one = spa.csc_matrix(np.eye(1))
        error: Exception | None = None
        with captured_c_output() as lines:
            try:
                osqp.OSQP().setup(one, np.zeros(1), one, -np.ones(1), np.ones(1), **self.settings)
            except Exception as exc:  # OSQP raises ValueError or a bare exit code
                error = exc
        if error is not None:
            said = [ln.split(":", 1)[1].strip() for ln in lines if "validate_settings" in ln]
            raise ValueError("; ".join(said) or str(error) or type(error).__name__)

    def _build(self, buf: DenseQP) -> None:
        n, n_eq, mi = buf.n, buf.n_eq, buf.max_ineq
        self._rows = n_eq + mi + n
        # P: upper triangle by columns (row r <= column c), all entries kept
        cols, rows = np.tril_indices(n)
        self._p_rows, self._p_cols = rows, cols
        p_indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))]).astype(np.int64)
        self._Px = np.ascontiguousarray(buf.P[rows, cols])
        P = spa.csc_matrix((self._Px.copy(), rows.astype(np.int64), p_indptr), shape=(n, n))
        # constraints: column j holds A[:, j], G[:, j] (dense) and the bound row n_eq + mi + j
        per_col = n_eq + mi + 1
        a_idx = np.empty((n, per_col), dtype=np.int64)
        a_idx[:, : n_eq + mi] = np.arange(n_eq + mi)
        a_idx[:, -1] = n_eq + mi + np.arange(n)
        a_indptr = np.arange(0, n * per_col + 1, per_col, dtype=np.int64)
        self._Ax2d = np.zeros((n, per_col))
        self._Ax2d[:, -1] = 1.0
        self._Ax = self._Ax2d.reshape(-1)
        self._l = np.empty(self._rows)
        self._u = np.empty(self._rows)
        self._fill(buf)
        A = spa.csc_matrix((self._Ax.copy(), a_idx.reshape(-1), a_indptr), shape=(self._rows, n))
        solver = osqp.OSQP()
        solver.setup(P, buf.q.copy(), A, self._l.copy(), self._u.copy(), **self.settings)
        self._solver = solver
        self._fresh = True
        self._cold = True
        self._zx = np.zeros(n)
        self._zy = np.zeros(self._rows)

    def _fill(self, buf: DenseQP) -> None:
        n_eq, mi, m, k = buf.n_eq, buf.max_ineq, buf.m, buf.k
        self._Ax2d[:, :n_eq] = buf.A.T
        self._Ax2d[:, n_eq : n_eq + mi] = buf.G.T
        l, u = self._l, self._u
        l[:m] = buf.b[:m]
        u[:m] = buf.b[:m]
        l[m:n_eq] = -np.inf
        u[m:n_eq] = np.inf
        l[n_eq : n_eq + mi] = -np.inf
        u[n_eq : n_eq + k] = buf.h[:k]
        u[n_eq + k : n_eq + mi] = np.inf
        l[n_eq + mi :] = buf.lb
        u[n_eq + mi :] = buf.ub

    def _solve_loaded(self, problem: Problem, buf: DenseQP, warm_start: bool) -> SolveResult:
        solver = self._solver
        assert solver is not None
        fresh = self._fresh
        self._fresh = False
        if not fresh:
            self._fill(buf)
        if buf.P_changed and not fresh:
            self._Px[:] = buf.P[self._p_rows, self._p_cols]
        t0 = time.perf_counter_ns()
        if not fresh:
            if buf.P_changed:
                solver.update(q=buf.q, l=self._l, u=self._u, Px=self._Px, Ax=self._Ax)
            else:
                solver.update(q=buf.q, l=self._l, u=self._u, Ax=self._Ax)
        cold = self._cold or not warm_start
        if cold:
            solver.warm_start(x=self._zx, y=self._zy)
        res = solver.solve(raise_error=False)
        iters = int(res.info.iter)
        if res.info.status_val != osqp.SolverStatus.OSQP_SOLVED and not cold:
            solver.warm_start(x=self._zx, y=self._zy)  # retry once from zero
            res = solver.solve(raise_error=False)
            iters += int(res.info.iter)
        solve_ns = time.perf_counter_ns() - t0
        info = res.info
        status = str(info.status)
        if info.status_val != osqp.SolverStatus.OSQP_SOLVED:
            return failed(problem, status, solve_ns, iters)
        self._cold = False
        n_eq, mi = buf.n_eq, buf.max_ineq
        y = np.array(res.y)
        return make_result(
            problem,
            x=np.array(res.x),
            y=y[: buf.m],
            z=y[n_eq : n_eq + buf.k],
            z_box=y[n_eq + mi :],
            status=status,
            iterations=iters,
            solve_ns=solve_ns,
            obj=float(info.obj_val),
        )
