"""Machinery shared by the adapters: fixed-size dense buffers, results, failure handling.

:class:`DenseQP` holds one tick's problem in arrays whose shapes never change during a run
(``G`` padded to ``max_ineq`` rows, ``A`` to ``n_eq`` rows), which is what the persistent adapters
hand to their backends. :class:`PersistentAdapter` owns those buffers, grows them when a problem
outgrows the sizes given to ``setup`` (the backend is then rebuilt), and turns any exception into a
failed tick.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import sys
import tempfile
import time
from abc import abstractmethod
from collections.abc import Iterator

import numpy as np
import scipy.sparse as spa
from numba import njit
from numpy.typing import NDArray
from qpsolvers import Problem, Solution

from voabench.solvers.base import SolverAdapter, SolveResult
from voabench.solvers.guard import describe
from voabench.solvers.profiles import gap_sanity_tolerance, sanity_tolerance
from voabench.solvers.residuals import (
    EMPTY_1D,
    EMPTY_2D,
    primal_violation,
    relative_gap,
    solution_checks,
)

#: options every checked adapter takes for itself rather than for its backend
ADAPTER_KEYS = frozenset({"sanity_tol", "gap_sanity_tol"})


def dense(M: object) -> NDArray[np.float64] | None:
    """A dense float64 array of ``M`` (``None`` stays ``None``; sparse input is densified)."""
    if M is None:
        return None
    if type(M) is np.ndarray and M.dtype == np.float64:
        return M
    if spa.issparse(M):
        return np.asarray(M.toarray(), dtype=float)  # type: ignore[union-attr]
    return np.asarray(M, dtype=float)


def problem_sizes(problem: Problem) -> tuple[int, int, int]:
    """``(n, n_eq, k)`` of a problem."""
    n = int(np.shape(problem.q)[0])
    n_eq = 0 if problem.A is None else int(problem.A.shape[0])
    k = 0 if problem.G is None else int(problem.G.shape[0])
    return n, n_eq, k


def sanity_limits(accuracy: str, options: dict) -> tuple[float, float]:
    """``(largest primal residual, largest relative duality gap)`` accepted behind a success:
    the options ``sanity_tol``/``gap_sanity_tol`` or the profile's defaults."""
    return (
        float(options.get("sanity_tol", sanity_tolerance(accuracy))),
        float(options.get("gap_sanity_tol", gap_sanity_tolerance(accuracy))),
    )


def failed(
    problem: Problem,
    status: str,
    solve_ns: int = 0,
    iterations: int = -1,
    extras: dict | None = None,
    error: bool = False,
) -> SolveResult:
    """A failed tick: ``found = False``, no ``x``, the reason in ``status`` (``error``: the
    backend failed, e.g. rejected its settings, rather than judged the problem)."""
    sol = Solution(problem)
    sol.found = False
    if extras:
        sol.extras = dict(extras)
    return SolveResult(
        solution=sol, status=status, iterations=iterations, solve_ns=int(solve_ns), error=error
    )


def error_result(problem: Problem, exc: BaseException, solve_ns: int = 0) -> SolveResult:
    """A failed tick for a backend (or adapter) that raised: a solver error."""
    return failed(problem, f"error: {describe(exc)}", solve_ns=solve_ns, error=True)


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to flush (not a POSIX build)
        pass


@contextlib.contextmanager
def captured_c_output() -> Iterator[list[str]]:
    """Collect what C code writes to file descriptors 1 and 2 (the lines appear in the yielded
    list when the block ends); used where a backend explains a refusal only by printing it."""
    lines: list[str] = []
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    py_out = io.StringIO()  # some backends print through Python's sys.stdout
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            with contextlib.redirect_stdout(py_out), contextlib.redirect_stderr(py_out):
                yield lines
        finally:
            _flush_c_stdio()  # C's stdout is block-buffered when it is not a terminal
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            text = tmp.read().decode(errors="replace") + "\n" + py_out.getvalue()
            lines.extend(line.strip() for line in text.splitlines() if line.strip())


@njit(cache=True)
def load_dense(
    P,
    q,
    A,
    b,
    m,
    G,
    h,
    k,
    lb,
    ub,
    loaded,
    m_prev,
    k_prev,
    bP,
    bq,
    bA,
    bb,
    bG,
    bh,
    blb,
    bub,
):  # pragma: no cover - documented in DenseQP.load
    """Copy a problem into :class:`DenseQP`'s buffers (zeroing rows past ``m``/``k`` that were
    in use; empty ``lb``/``ub`` mean none). Returns ``1`` if ``P`` changed plus ``2`` if ``q``
    changed (both count as changed on the first load)."""
    n = q.shape[0]
    P_changed = not loaded
    q_changed = not loaded
    for i in range(n):
        for j in range(n):
            if bP[i, j] != P[i, j]:
                P_changed = True
                bP[i, j] = P[i, j]
        if bq[i] != q[i]:
            q_changed = True
            bq[i] = q[i]
        blb[i] = lb[i] if lb.shape[0] else -np.inf
        bub[i] = ub[i] if ub.shape[0] else np.inf
    for a in range(max(m, m_prev)):
        for j in range(n):
            bA[a, j] = A[a, j] if a < m else 0.0
        bb[a] = b[a] if a < m else 0.0
    for g in range(max(k, k_prev)):
        for j in range(n):
            bG[g, j] = G[g, j] if g < k else 0.0
        bh[g] = h[g] if g < k else 0.0
    return (1 if P_changed else 0) + (2 if q_changed else 0)


class DenseQP:
    """One tick's QP in fixed-size dense buffers.

    ``G``/``h`` hold ``max_ineq`` rows of which the first ``k`` are real; ``A``/``b`` hold ``n_eq``
    rows of which the first ``m`` are real (``m = 0`` for a problem without equality). Rows past
    ``k`` and ``m`` are zero: each adapter marks them inert in its own way. ``lb``/``ub`` are
    always full (``-inf``/``+inf`` where the problem has none).
    """

    def __init__(self, n: int, n_eq: int, max_ineq: int) -> None:
        self.n, self.n_eq, self.max_ineq = n, n_eq, max_ineq
        self.P = np.zeros((n, n))
        self.q = np.zeros(n)
        self.A = np.zeros((n_eq, n))
        self.b = np.zeros(n_eq)
        self.G = np.zeros((max_ineq, n))
        self.h = np.zeros(max_ineq)
        self.lb = np.full(n, -np.inf)
        self.ub = np.full(n, np.inf)
        self.m = 0
        self.k = 0
        self.P_changed = True
        self.q_changed = True
        self.loaded = False

    def fits(self, problem: Problem) -> bool:
        n, n_eq, k = problem_sizes(problem)
        return n == self.n and n_eq <= self.n_eq and k <= self.max_ineq

    def load(self, problem: Problem) -> None:
        """Copy ``problem`` in; sets :attr:`P_changed` / :attr:`q_changed` when ``P`` / ``q``
        differ from the last tick's."""
        A, G = problem.A, problem.G
        m = 0 if A is None else A.shape[0]
        k = 0 if G is None else G.shape[0]
        changed = int(
            load_dense(
                _f64(dense(problem.P)),
                _f64(problem.q),
                EMPTY_2D if not m else _f64(dense(A)),
                EMPTY_1D if not m else _f64(problem.b),
                m,
                EMPTY_2D if not k else _f64(dense(G)),
                EMPTY_1D if not k else _f64(problem.h),
                k,
                EMPTY_1D if problem.lb is None else _f64(problem.lb),
                EMPTY_1D if problem.ub is None else _f64(problem.ub),
                self.loaded,
                self.m,
                self.k,
                self.P,
                self.q,
                self.A,
                self.b,
                self.G,
                self.h,
                self.lb,
                self.ub,
            )
        )
        self.P_changed, self.q_changed = bool(changed & 1), bool(changed & 2)
        self.m, self.k = m, k
        self.loaded = True

    def violation(self, x: NDArray[np.float64]) -> float:
        return primal_violation(self.A, self.b, self.m, self.G, self.h, self.k, self.lb, self.ub, x)

    def gap(
        self,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        z: NDArray[np.float64],
        z_box: NDArray[np.float64],
    ) -> float:
        return relative_gap(
            self.P,
            self.q,
            self.b,
            self.m,
            self.h,
            self.k,
            self.lb,
            self.ub,
            x,
            _f64(y),
            _f64(z),
            _f64(z_box),
        )

    def checks(
        self,
        x: NDArray[np.float64],
        y: NDArray[np.float64],
        z: NDArray[np.float64],
        z_box: NDArray[np.float64],
    ) -> tuple[float, float]:
        """``(primal violation, relative duality gap)`` of a solution, in one compiled call."""
        return solution_checks(
            self.P,
            self.q,
            self.A,
            self.b,
            self.m,
            self.G,
            self.h,
            self.k,
            self.lb,
            self.ub,
            (_f64(x), _f64(y), _f64(z), _f64(z_box)),
        )


def _f64(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.ascontiguousarray(a, dtype=np.float64)


def make_result(
    problem: Problem,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    z: NDArray[np.float64],
    z_box: NDArray[np.float64],
    status: str,
    iterations: int,
    solve_ns: int,
    obj: float | None = None,
    extras: dict | None = None,
) -> SolveResult:
    """A successful tick; ``y``/``z``/``z_box`` are trimmed to the problem's own rows."""
    sol = Solution(problem)
    sol.found = True
    sol.x = x
    sol.y = y if problem.A is not None else np.empty(0)
    sol.z = z if problem.G is not None else np.empty(0)
    sol.z_box = z_box if (problem.lb is not None or problem.ub is not None) else np.empty(0)
    sol.obj = obj
    if extras:
        sol.extras = extras
    return SolveResult(
        solution=sol, status=status, iterations=int(iterations), solve_ns=int(solve_ns)
    )


class PersistentAdapter(SolverAdapter):
    """Base of the adapters that keep a backend object across ticks.

    Subclasses implement :meth:`_build` (create the backend from the loaded buffers, first tick of
    a run or after the sizes grew) and :meth:`_solve_loaded` (update the backend in place and
    solve). :meth:`solve` wraps both so that nothing raises out of it; after any failure the
    warm-start state is dropped.
    """

    persistent = True

    def __init__(self, accuracy: str = "default", **options: object) -> None:
        super().__init__(accuracy, **options)
        self._buf: DenseQP | None = None
        self._built = False
        self._sanity, self._gap_sanity = sanity_limits(accuracy, self.options)
        #: the options meant for the backend (``self.options`` keeps them all, for copies)
        self.backend_options = {k: v for k, v in self.options.items() if k not in ADAPTER_KEYS}

    def setup(self, n: int, n_eq: int, max_ineq: int, dt: float = 0.0) -> None:
        super().setup(n, n_eq, max_ineq, dt)
        self._buf = DenseQP(n, n_eq, max_ineq)
        self._built = False

    def _ensure_sizes(self, problem: Problem) -> DenseQP:
        buf = self._buf
        if buf is None or not buf.fits(problem):
            n, n_eq, k = problem_sizes(problem)
            same_n = buf is not None and buf.n == n
            self.setup(
                n,
                max(n_eq, self.n_eq if same_n else 0),
                max(k, self.max_ineq if same_n else 0),
                self.dt,
            )
            buf = self._buf
        assert buf is not None
        return buf

    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        t0 = 0
        try:
            buf = self._ensure_sizes(problem)
            buf.load(problem)
            if not self._built:
                self._build(buf)
                self._built = True
                warm_start = False
            t0 = time.perf_counter_ns()
            result = self._solve_loaded(problem, buf, warm_start)
        except Exception as exc:  # a backend that raises is a failed tick, never an escape
            self._built = False
            self.reset()
            return error_result(problem, exc, time.perf_counter_ns() - t0 if t0 else 0)
        if result.found:
            sol = result.solution
            n = buf.n
            y = sol.y if sol.y is not None and sol.y.size == buf.m else np.zeros(buf.m)
            z = sol.z if sol.z is not None and sol.z.size == buf.k else np.zeros(buf.k)
            zb = sol.z_box if sol.z_box is not None and sol.z_box.size == n else np.zeros(n)
            viol, gap = buf.checks(sol.x, y, z, zb)
            why = ""
            if not viol <= self._sanity:
                why = f"primal residual {viol:.3g} > {self._sanity:.3g}"
            elif not gap <= self._gap_sanity:
                why = f"relative duality gap {gap:.3g} > {self._gap_sanity:.3g}"
            if why:
                self.reset()
                return failed(
                    problem,
                    f"{result.status}: rejected, {why}",
                    result.solve_ns,
                    result.iterations,
                )
        else:
            self.reset()
        return result

    @abstractmethod
    def _build(self, buf: DenseQP) -> None:
        """Create the backend object from the loaded buffers."""

    @abstractmethod
    def _solve_loaded(self, problem: Problem, buf: DenseQP, warm_start: bool) -> SolveResult:
        """Push the loaded buffers into the backend, solve, and read the result."""
