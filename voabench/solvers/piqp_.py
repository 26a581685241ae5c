"""PIQP (proximal interior point), dense backend, persistent.

One ``piqp.DenseSolver`` per row layout ``(k, m)`` met in a run, created with ``setup`` the first
time the layout occurs and updated in place (``update``) whenever it recurs. The solvers see
each tick's real rows only: an interior-point method pays for every row it is given, inert or
not, so padding to ``max_ineq`` rows (what a single solver object would need) costs a third of
the solve on the paper's circle, where most ticks have no obstacle row. Matrices are kept in
Fortran-ordered buffers, the layout PIQP's dense interface takes without copying.

**Warm start:** no (an interior-point method restarts from its own initial point; the adapter
keeps the solver objects and their factorization structure, not the iterate). What persistence
saves is the setup and, by default, the Ruiz equilibration: ``preconditioner_reuse_on_update``
is on, because successive ticks' QPs have the same structure and nearly the same scale. The
lower bounds of ``G x`` (all ``-inf``) are never sent, and ``P`` and ``c`` only when they
changed since that solver last saw them.

Options that matter: the profile's ``eps_abs``/``eps_rel`` and duality-gap tolerances (PIQP's own
defaults are ``eps_abs = 1e-8``, ``eps_rel = 1e-9``); any PIQP setting (``max_iter``, ...) may be
passed as a keyword option. With ``compute_timings=True`` each solution's ``extras`` has
``backend_us``, PIQP's own time for the setup or update and the solve.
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


class _Layout:
    """One solver object and its Fortran-ordered buffers for ``k`` rows of ``G``, ``m`` of ``A``."""

    __slots__ = ("solver", "A", "G", "P_version", "q_version")

    def __init__(self, n: int, k: int, m: int) -> None:
        self.solver: Any = None
        self.A = np.zeros((m, n), order="F") if m else None
        self.G = np.zeros((k, n), order="F") if k else None
        self.P_version = self.q_version = -1


class PIQPAdapter(PersistentAdapter):
    """PIQP dense with one solver object per row layout, updated in place when it recurs."""

    name = "piqp"
    backend = "piqp"
    supports_warm_start = False

    def __init__(self, accuracy: str = "default", **options: Any) -> None:
        super().__init__(accuracy, **options)
        self.settings: dict[str, Any] = {
            **DEFAULT_SETTINGS,
            **solver_options("piqp", accuracy),
            **self.backend_options,
        }
        self._layouts: dict[tuple[int, int], _Layout] = {}
        self._P = np.zeros((0, 0), order="F")
        self._P_version = self._q_version = 0

    def _new_solver(self) -> Any:
        solver = piqp.DenseSolver()
        solver.settings.verbose = False
        for key, value in self.settings.items():
            if not hasattr(solver.settings, key):
                raise ValueError(f"piqp has no setting {key!r}")
            setattr(solver.settings, key, value)
        return solver

    def check_backend(self) -> None:
        self._new_solver()  # an unknown name or a value of the wrong type

    def _build(self, buf: DenseQP) -> None:
        self._layouts = {}
        self._P = np.asfortranarray(buf.P, dtype=float).copy(order="F")
        self._P_version = self._q_version = 0
        buf.P_changed = buf.q_changed = False  # every new solver is set up from buf itself
        self._new_solver()  # unknown settings fail here, at the first tick

    def _solve_loaded(self, problem: Problem, buf: DenseQP, warm_start: bool) -> SolveResult:
        k, m = buf.k, buf.m
        layout = self._layouts.get((k, m))
        if layout is None:
            layout = self._layouts[(k, m)] = _Layout(buf.n, k, m)
        if buf.P_changed:
            self._P[:] = buf.P
            self._P_version += 1
        self._q_version += buf.q_changed
        A, G = layout.A, layout.G
        if m:
            A[:] = buf.A[:m]
        if k:
            G[:] = buf.G[:k]
        b = buf.b[:m] if m else None
        h = buf.h[:k] if k else None
        solver = layout.solver
        fresh_layout = solver is None
        t0 = time.perf_counter_ns()
        if solver is None:
            solver = self._new_solver()
            solver.setup(self._P, buf.q, A, b, G, None, h, buf.lb, buf.ub)
            layout.solver = solver
        else:
            solver.update(
                P=self._P if layout.P_version != self._P_version else None,
                c=buf.q if layout.q_version != self._q_version else None,
                A=A,
                b=b,
                G=G,
                h_u=h,
                x_l=buf.lb,
                x_u=buf.ub,
            )
        layout.P_version, layout.q_version = self._P_version, self._q_version
        status = solver.solve()
        solve_ns = time.perf_counter_ns() - t0
        res = solver.result
        text = str(status).rsplit(".", 1)[-1]
        iters = int(res.info.iter)
        if status != piqp.PIQP_SOLVED:
            return failed(
                problem, text, solve_ns, iters, error=status == piqp.PIQP_INVALID_SETTINGS
            )
        extras = None
        if self.settings.get("compute_timings"):
            info = res.info
            load = info.setup_time if fresh_layout else info.update_time
            extras = {"backend_us": 1e6 * (load + info.solve_time)}
        return make_result(
            problem,
            x=np.array(res.x),
            y=np.array(res.y),
            z=np.array(res.z_u),
            z_box=np.array(res.z_bu) - np.array(res.z_bl),
            status=text,
            iterations=iters,
            solve_ns=solve_ns,
            obj=float(res.info.primal_obj),
            extras=extras,
        )
