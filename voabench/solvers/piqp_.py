"""PIQP (proximal interior point), dense backend, persistent.

One ``piqp.DenseSolver`` per run: ``setup`` on the first tick, then ``update`` in place
(``P`` only when it changed). Matrices are kept in Fortran-ordered buffers, the layout PIQP's
dense interface takes without copying. Padded ``G`` rows are ``0 x <= 1`` (PIQP warns about rows
with both bounds infinite); missing equality rows are ``0 x = 0``.

**Warm start:** no (an interior-point method restarts from its own initial point; the adapter
keeps the solver object and its factorization structure, not the iterate). What persistence
saves is the setup and, by default, the Ruiz equilibration: ``preconditioner_reuse_on_update``
is on, because successive ticks' QPs have the same structure and nearly the same scale; the
bounds ``h_l`` (all ``-inf``) are never resent, and ``c`` and ``P`` only when they changed.

Options that matter: the profile's ``eps_abs``/``eps_rel`` and duality-gap tolerances (PIQP's own
defaults are ``eps_abs = 1e-8``, ``eps_rel = 1e-9``); any PIQP setting (``max_iter``, ...) may be
passed as a keyword option.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import piqp
from qpsolvers import Problem

from voabench.solvers._common import DenseQP, PersistentAdapter, failed, make_result
from voabench.solvers.base import SolveResult
from voabench.solvers.profiles import solver_options

#: adapter defaults that differ from PIQP's own (each overridable as a keyword option)
DEFAULT_SETTINGS: dict[str, Any] = {
    # one tick's QP has the scale of the last: re-equilibrating on every update buys nothing
    "preconditioner_reuse_on_update": True,
}


class PIQPAdapter(PersistentAdapter):
    """PIQP dense with one solver object per run, updated in place each tick."""

    name = "piqp"
    backend = "piqp"
    supports_warm_start = False

    def __init__(self, accuracy: str = "default", **options: Any) -> None:
        super().__init__(accuracy, **options)
        self.settings: dict[str, Any] = {
            **DEFAULT_SETTINGS, **solver_options("piqp", accuracy), **self.backend_options
        }
        self._solver: Any = None

    def _fill(self, buf: DenseQP) -> None:
        if buf.P_changed:
            self._P[:] = buf.P
        self._A[:] = buf.A
        self._G[:] = buf.G
        k = buf.k
        self._hu[:k] = buf.h[:k]
        self._hu[k:] = 1.0

    def _build(self, buf: DenseQP) -> None:
        n, n_eq, mi = buf.n, buf.n_eq, buf.max_ineq
        self._P = np.zeros((n, n), order="F")
        self._A = np.zeros((n_eq, n), order="F")
        self._G = np.zeros((mi, n), order="F")
        self._hl = np.full(mi, -np.inf)
        self._hu = np.empty(mi)
        buf.P_changed = True
        self._fill(buf)
        solver = piqp.DenseSolver()
        solver.settings.verbose = False
        for key, value in self.settings.items():
            if not hasattr(solver.settings, key):
                raise ValueError(f"piqp has no setting {key!r}")
            setattr(solver.settings, key, value)
        solver.setup(self._P, buf.q, self._A, buf.b, self._G, self._hl, self._hu, buf.lb, buf.ub)
        self._solver = solver
        self._fresh = True

    def _solve_loaded(self, problem: Problem, buf: DenseQP, warm_start: bool) -> SolveResult:
        solver = self._solver
        fresh = self._fresh
        self._fresh = False
        if not fresh:
            self._fill(buf)
        t0 = time.perf_counter_ns()
        if not fresh:
            solver.update(
                P=self._P if buf.P_changed else None, c=buf.q if buf.q_changed else None,
                A=self._A, b=buf.b, G=self._G, h_u=self._hu, x_l=buf.lb, x_u=buf.ub,
            )
        status = solver.solve()
        solve_ns = time.perf_counter_ns() - t0
        res = solver.result
        text = str(status).rsplit(".", 1)[-1]
        iters = int(res.info.iter)
        if status != piqp.PIQP_SOLVED:
            return failed(problem, text, solve_ns, iters)
        return make_result(
            problem,
            x=np.array(res.x),
            y=np.array(res.y)[: buf.m],
            z=np.array(res.z_u)[: buf.k],
            z_box=np.array(res.z_bu) - np.array(res.z_bl),
            status=text,
            iterations=iters,
            solve_ns=solve_ns,
            obj=float(res.info.primal_obj),
        )
