"""Plugin solvers and the conformance kit: :func:`voabench.testing.check_solver` passes the
package's own adapters, catches a wrong solution and a dishonest status, and its QPs' optima
hold against an independent solver (SciPy)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import qpsolvers
from qpsolvers import Problem, Solution
from scipy.optimize import Bounds, minimize

from voabench.plugins import SolverAdapter, SolveResult, register_adapter, solver
from voabench.solvers import available_adapters, make_adapter
from voabench.solvers.plugins import PLUGIN_ADAPTERS
from voabench.testing import ConformanceError, check_solver, known_qps


@pytest.fixture(autouse=True)
def clean_registry() -> Iterator[None]:
    saved = dict(PLUGIN_ADAPTERS)
    yield
    PLUGIN_ADAPTERS.clear()
    PLUGIN_ADAPTERS.update(saved)


def _scipy_optimum(p: Problem) -> np.ndarray:
    """The QP solved by SciPy's SLSQP (an SQP method unrelated to the adapters)."""
    n = p.q.shape[0]
    cons = []
    if p.A is not None:
        cons.append({"type": "eq", "fun": lambda x: p.A @ x - p.b, "jac": lambda x: p.A})
    if p.G is not None:
        cons.append({"type": "ineq", "fun": lambda x: p.h - p.G @ x, "jac": lambda x: -p.G})
    lb = p.lb if p.lb is not None else np.full(n, -np.inf)
    ub = p.ub if p.ub is not None else np.full(n, np.inf)
    res = minimize(
        lambda x: 0.5 * x @ p.P @ x + p.q @ x,
        np.zeros(n),
        jac=lambda x: p.P @ x + p.q,
        bounds=Bounds(lb, ub),
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 1000},
    )
    return np.asarray(res.x)


@pytest.mark.parametrize("qp", [q for q in known_qps() if q.x is not None], ids=lambda q: q.name)
def test_the_known_optima_are_optima(qp) -> None:
    assert np.max(np.abs(_scipy_optimum(qp.problem) - qp.x)) < 1e-6


def test_the_infeasible_qp_is_infeasible() -> None:
    (qp,) = [q for q in known_qps() if q.x is None]
    # x1 + x2 <= 2 on the box, the equality asks for 3
    p = qp.problem
    assert p.b[0] > np.sum(np.abs(p.A[0]) * np.maximum(np.abs(p.lb), np.abs(p.ub)))


@pytest.mark.parametrize("name", available_adapters())
def test_every_adapter_of_the_package_passes_the_check(name: str) -> None:
    passed = check_solver(name)
    assert len(passed) == 2 * (len(known_qps()) - 1) + 1


def test_a_plugin_solver_that_returns_a_wrong_x_is_caught() -> None:
    @solver("tp_wrong")
    def wrong(problem: Problem, **options: object) -> Solution:
        # feasible for the bounds-only QP, but not its optimum; no multipliers to check
        sol = Solution(problem)
        sol.found, sol.x = True, np.zeros(problem.q.shape[0])
        return sol

    with pytest.raises(ConformanceError) as err:
        check_solver("tp_wrong")
    assert "tp_wrong: bounds only: x is 1 from the known optimum [1.0, -0.5]" in str(err.value)

    @solver("tp_right")
    def right(problem: Problem, **options: object) -> Solution:
        return qpsolvers.solve_problem(problem, solver="osqp", eps_abs=1e-9, eps_rel=1e-9)

    assert len(check_solver("tp_right")) == 13


def test_an_adapter_that_claims_an_infeasible_qp_solved_is_caught() -> None:
    @register_adapter
    class Dishonest(SolverAdapter):
        """Solves with OSQP, and calls whatever OSQP returns a solution."""

        name = "tp_dishonest"
        backend = "osqp"
        supports_warm_start = False
        persistent = False

        def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
            sol = qpsolvers.solve_problem(problem, solver="osqp", eps_abs=1e-9, eps_rel=1e-9)
            if sol.x is None:
                sol.x = np.zeros(problem.q.shape[0])
            sol.found = True
            return SolveResult(sol, "solved", 1, 0)

    with pytest.raises(ConformanceError, match=r"tp_dishonest: infeasible: reported solved"):
        check_solver("tp_dishonest")


def test_wrong_multipliers_are_caught() -> None:
    # a function solver's multipliers are checked in every tick (a wrong sign fails the
    # duality-gap check); an adapter does its own checks, and the kit checks them
    @register_adapter
    class BadDuals(SolverAdapter):
        """OSQP's solution with the multipliers of G x <= h of the wrong sign."""

        name = "tp_bad_duals"
        backend = "osqp"
        supports_warm_start = False
        persistent = False

        def solve(self, problem: Problem, warm_start: bool = True) -> SolveResult:
            sol = qpsolvers.solve_problem(problem, solver="osqp", eps_abs=1e-9, eps_rel=1e-9)
            if sol.found and sol.z is not None and sol.z.size:
                sol.z = -sol.z - 1.0
            return SolveResult(sol, "solved" if sol.found else "infeasible", 1, 0)

    with pytest.raises(ConformanceError, match="one inequality: .*negative"):
        check_solver("tp_bad_duals")


def test_registration_refuses_what_is_not_a_solver() -> None:
    with pytest.raises(ValueError, match="not a subclass of voabench.solvers.base"):
        register_adapter(int)  # type: ignore[arg-type]

    class NoSolve(SolverAdapter):
        name = "tp_nosolve"
        backend = "none"
        supports_warm_start = False
        persistent = False

    with pytest.raises(ValueError, match="'tp_nosolve' .* does not define solve"):
        register_adapter(NoSolve)
    with pytest.raises(ValueError, match="qpsolvers' backends"):
        solver("qpsolvers:mine")
    with pytest.raises(ValueError, match="clashes with the built-in solver 'daqp'"):
        solver("daqp")(lambda problem: None)
    assert "tp_nosolve" not in available_adapters()


def test_a_plugin_solver_runs_like_a_generic_call() -> None:
    seen: list[dict[str, object]] = []

    @solver("tp_seen")
    def seen_solve(problem: Problem, **options: object) -> Solution:
        seen.append(dict(options))
        if "boom" in options:
            raise RuntimeError("backend exploded")
        return qpsolvers.solve_problem(problem, solver="osqp", eps_abs=1e-9, eps_rel=1e-9)

    adapter = make_adapter("tp_seen", "mid", gap_sanity_tol=1.0, scale=2)
    assert seen[-1] == {"scale": 2}  # the probe call, with the options
    qp = known_qps()[0]
    res = adapter.solve(qp.problem)
    assert res.found and np.allclose(res.x, qp.x, atol=1e-6)
    # a solver that raises is refused when made, and a failed tick (a backend error) in a run
    with pytest.raises(ValueError, match="option boom=1 rejected by tp_seen: RuntimeError"):
        make_adapter("tp_seen", boom=1)
    res = PLUGIN_ADAPTERS["tp_seen"](boom=1).solve(qp.problem)
    assert not res.found and res.error
    assert res.status == "error: RuntimeError: backend exploded"
