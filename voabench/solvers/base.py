"""The adapter contract: a QP in (``qpsolvers.Problem``), a result out, nothing about robots.

Every adapter is created once per run (``make_adapter(name, accuracy=...)``), told the problem
sizes once (:meth:`SolverAdapter.setup`), then called once per control tick
(:meth:`SolverAdapter.solve`). Problems arrive dense: ``P (n, n)``, ``q (n,)``, ``A (n_eq, n)``,
``b (n_eq,)``, ``G (k, n)`` and ``h (k,)`` with ``0 <= k <= max_ineq`` (``G`` and ``h`` are
``None`` when ``k = 0``), ``lb``/``ub`` ``(n,)`` (entries may be infinite). ``A``/``b`` may be
``None`` (the relaxed problem of the infeasibility policy has no equality). Adapters that keep a
solver object alive pad ``G`` to ``max_ineq`` rows with inert rows, or (PIQP, an interior-point
method that pays for every row) keep one solver object per row layout.

Duals follow qpsolvers' convention: ``y`` for equalities, ``z >= 0`` for ``G x <= h``,
``z_box`` negative at an active lower bound and positive at an active upper bound.

An adapter never raises out of :meth:`solve` for a solver failure: it returns a result with
``found = False`` and the reason in ``status``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from qpsolvers import Problem, Solution

from voabench.constants import ACCURACY_PROFILES

__all__ = ["ACCURACY_PROFILES", "SolveResult", "SolverAdapter"]


class SolveResult:
    """One tick's outcome (slotted: it is built once per tick).

    Attributes:
        solution: qpsolvers ``Solution`` (x, y, z, z_box, found, obj).
        status: the solver's own status text, or ``"error: <reason>"``.
        iterations: solver iterations (-1 when the backend does not report them).
        solve_ns: wall time of the solver call itself, ``time.perf_counter_ns`` [ns].

    :meth:`packed` builds a successful result whose ``Solution`` is only assembled when
    ``solution`` is first read, which keeps it off a control loop that needs ``x`` alone.
    """

    __slots__ = ("_solution", "_packed", "status", "iterations", "solve_ns")

    def __init__(self, solution: Solution, status: str, iterations: int, solve_ns: int) -> None:
        self._solution: Solution | None = solution
        self._packed: tuple | None = None
        self.status = status
        self.iterations = iterations
        self.solve_ns = solve_ns

    @classmethod
    def packed(
        cls,
        problem: Problem,
        x: NDArray[np.float64],
        obj: float,
        lam: NDArray[np.float64],
        rows: tuple[int, int, int, int],
        status: str,
        iterations: int,
        solve_ns: int,
    ) -> SolveResult:
        """A found solution with all multipliers in one vector ``lam``.

        ``rows = (n, k, eq0, m)``: ``lam[:n]`` are the bound multipliers (``z_box``),
        ``lam[n:n + k]`` those of ``G x <= h`` (``z``) and ``lam[eq0:eq0 + m]`` those of
        ``A x = b`` (``y``). ``x`` and ``lam`` must not be written to afterwards.
        """
        res = cls.__new__(cls)
        res._solution = None
        res._packed = (problem, x, obj, lam, rows)
        res.status = status
        res.iterations = iterations
        res.solve_ns = solve_ns
        return res

    @property
    def solution(self) -> Solution:
        sol = self._solution
        if sol is None:
            problem, x, obj, lam, (n, k, eq0, m) = self._packed  # type: ignore[misc]
            sol = self._solution = Solution(
                problem, found=True, obj=obj, x=x, y=lam[eq0 : eq0 + m], z=lam[n : n + k],
                z_box=lam[:n],
            )
        return sol

    @property
    def x(self) -> NDArray[np.float64] | None:
        """The primal solution when one was found, else ``None``."""
        sol = self._solution
        if sol is None:
            return self._packed[1]  # type: ignore[index]
        return sol.x if sol.found else None

    @property
    def found(self) -> bool:
        sol = self._solution
        if sol is None:
            return True
        return bool(sol.found) and sol.x is not None

    def __repr__(self) -> str:
        return (
            f"SolveResult(status={self.status!r}, found={self.found}, "
            f"iterations={self.iterations}, solve_ns={self.solve_ns})"
        )


class SolverAdapter(ABC):
    """Base of every adapter. Subclasses set the class attributes and implement ``solve``."""

    #: registry name, e.g. ``"osqp"`` or ``"qpsolvers:osqp"``
    name: ClassVar[str]
    #: the Python package that provides the backend (for versions in manifests)
    backend: ClassVar[str]
    #: whether the adapter reuses the previous tick's solution when ``warm_start`` is true
    supports_warm_start: ClassVar[bool]
    #: whether the adapter keeps a solver object across ticks
    persistent: ClassVar[bool]

    def __init__(self, accuracy: str = "default", **options: object) -> None:
        if accuracy not in ACCURACY_PROFILES:
            raise ValueError(
                f"accuracy must be one of {sorted(ACCURACY_PROFILES)}, got {accuracy!r}"
            )
        self.accuracy = accuracy
        self.options = dict(options)
        self.n = self.n_eq = self.max_ineq = 0
        self.dt = 0.0

    def setup(self, n: int, n_eq: int, max_ineq: int, dt: float = 0.0) -> None:
        """Called once per run with the problem sizes and the control period ``dt`` [s]."""
        self.n, self.n_eq, self.max_ineq, self.dt = n, n_eq, max_ineq, dt
        self.reset()

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget warm-start state (a new run, or a solve that failed)."""

    @abstractmethod
    def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
        """Solve one QP; never raise for a solver failure."""
