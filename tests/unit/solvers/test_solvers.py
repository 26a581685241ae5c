"""Solver adapters on hand-made QPs: known solutions, failures, padding, warm starts, registry."""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest
from qpsolvers import Problem

import voabench.solvers as solvers
from voabench.solvers import (
    ADAPTERS,
    available_adapters,
    backend_table,
    make_adapter,
)
from voabench.solvers.base import ACCURACY_PROFILES, SolverAdapter
from voabench.solvers.profiles import solver_options, tolerance

#: every installed adapter that solves a QP per call (continuous LVI-PDNN has its own tests)
ALL = available_adapters()
NATIVE = list(solvers.NATIVE)
PERSISTENT = ["lvi_pdnn", *NATIVE]


def box_projection() -> tuple[Problem, np.ndarray, np.ndarray]:
    """``min 1/2 |x - c|^2`` over ``[-1, 1]^3``: ``x = clip(c)``, ``z_box = c - x``."""
    c = np.array([2.0, -3.0, 0.5])
    problem = Problem(np.eye(3), -c, None, None, None, None, -np.ones(3), np.ones(3))
    x = np.clip(c, -1.0, 1.0)
    return problem, x, c - x


def halfspace_projection() -> tuple[Problem, np.ndarray, float]:
    """``min 1/2 |x - c|^2`` s.t. ``a'x <= beta``: ``x = c - t a``, ``t = (a'c - beta)/|a|^2``."""
    c = np.array([1.0, 2.0, -0.5, 0.3])
    a = np.array([1.0, 1.0, 0.0, 2.0])
    beta = 1.0
    t = (a @ c - beta) / (a @ a)
    problem = Problem(
        np.eye(4), -c, a[None, :], np.array([beta]), None, None, -10 * np.ones(4), 10 * np.ones(4)
    )
    return problem, c - t * a, t


def equality_and_row() -> Problem:
    """``min 1/2 |x|^2`` s.t. ``x1 + x2 = 1``, ``x1 <= 0.2``: ``x = (0.2, 0.8)``, ``y = -0.8``,
    ``z = 0.6``."""
    return Problem(
        np.eye(2),
        np.zeros(2),
        np.array([[1.0, 0.0]]),
        np.array([0.2]),
        np.array([[1.0, 1.0]]),
        np.array([1.0]),
        -np.ones(2),
        np.ones(2),
    )


def solve(name: str, problem: Problem, **kw: object):
    adapter = make_adapter(name, accuracy="high", **kw)
    return adapter.solve(problem)


# -- known solutions -------------------------------------------------------------------------
@pytest.mark.parametrize("name", ALL)
def test_box_projection(name: str) -> None:
    problem, x, zb = box_projection()
    adapter = make_adapter(name, accuracy="high")
    for scale in (1.0, 0.7, 1.5):  # the same adapter again: the update path, no rows at all
        p = Problem(problem.P, scale * problem.q, None, None, None, None, problem.lb, problem.ub)
        xs = np.clip(-p.q, -1.0, 1.0)
        res = adapter.solve(p)
        assert res.found, res.status
        assert np.max(np.abs(res.solution.x - xs)) <= 1e-6
        assert np.max(np.abs(res.solution.z_box - (-p.q - xs))) <= 1e-5
        assert res.solve_ns > 0
    assert np.max(np.abs(x - np.clip(-problem.q, -1, 1))) == 0 and zb.shape == (3,)


#: interior-point backends: ``x`` is only as accurate as the square root of their gap
INTERIOR_POINT = {"piqp", "clarabel", "qpsolvers:piqp", "qpsolvers:clarabel"}


@pytest.mark.parametrize("name", ALL)
def test_weakly_active_bound(name: str) -> None:
    """``c_0 = 1`` sits on the bound with a zero multiplier (strict complementarity fails).

    Exact methods (active set, the LVI-PDNN's PLPE, polished ADMM) land on ``x_0 = 1``; an
    interior point stops at a gap ``g`` with ``x_0`` about ``sqrt(g)`` inside, and strong
    convexity bounds its error by ``sqrt(2 g)`` (``P = I``): about 4.5e-5 at ``g = 1e-9``.
    """
    c = np.array([1.0, -1.5, 0.25])
    problem = Problem(np.eye(3), -c, None, None, None, None, -np.ones(3), np.ones(3))
    res = solve(name, problem)
    assert res.found, res.status
    err = np.max(np.abs(res.solution.x - np.clip(c, -1, 1)))
    assert err <= (np.sqrt(2 * 1e-9) if name in INTERIOR_POINT else 1e-6)


@pytest.mark.parametrize("name", ALL)
def test_halfspace_projection(name: str) -> None:
    problem, x, t = halfspace_projection()
    res = solve(name, problem)
    assert res.found, res.status
    sol = res.solution
    assert np.max(np.abs(sol.x - x)) <= 1e-6
    assert sol.z[0] == pytest.approx(t, abs=1e-5)
    assert sol.primal_residual() <= 1e-7
    assert sol.dual_residual() <= 1e-6


@pytest.mark.parametrize("name", ALL)
def test_equality_with_active_row(name: str) -> None:
    res = solve(name, equality_and_row())
    assert res.found, res.status
    sol = res.solution
    assert np.max(np.abs(sol.x - [0.2, 0.8])) <= 1e-6
    assert sol.y[0] == pytest.approx(-0.8, abs=1e-5)
    assert sol.z[0] == pytest.approx(0.6, abs=1e-5)
    assert max(sol.primal_residual(), sol.dual_residual(), sol.duality_gap()) <= 1e-6


# -- failures --------------------------------------------------------------------------------
INFEASIBLE = {
    "equality beyond the bounds": Problem(
        np.eye(2),
        np.zeros(2),
        None,
        None,
        np.array([[1.0, 1.0]]),
        np.array([3.0]),
        -np.ones(2),
        np.ones(2),
    ),
    "row beyond the bounds": Problem(
        np.eye(2),
        np.zeros(2),
        np.array([[1.0, 0.0]]),
        np.array([-2.0]),
        None,
        None,
        -np.ones(2),
        np.ones(2),
    ),
}
UNBOUNDED = Problem(
    np.diag([1.0, 0.0]),
    np.array([0.0, -1.0]),
    None,
    None,
    None,
    None,
    np.array([-1.0, -np.inf]),
    np.array([1.0, np.inf]),
)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("case", sorted(INFEASIBLE))
def test_infeasible_is_not_found(name: str, case: str) -> None:
    res = solve(name, INFEASIBLE[case])
    assert not res.found
    assert res.solution.x is None
    assert res.status


@pytest.mark.parametrize("name", ALL)
def test_unbounded_is_not_found(name: str) -> None:
    kw = {"max_iter": 5000} if name == "lvi_pdnn" else {}
    res = solve(name, UNBOUNDED, **kw)
    assert not res.found
    assert res.solution.x is None
    assert res.status


class _Boom:
    """Stands in for a backend object: every attribute raises."""

    def __getattr__(self, item: str) -> object:
        raise RuntimeError(f"backend exploded in {item}")


_BACKEND_ATTR = {"osqp": "_solver", "proxqp": "_qp", "clarabel": "_solver", "daqp": "_model"}


def _explode(adapter: SolverAdapter, name: str) -> None:
    """Replace the adapter's backend object(s) by one that raises on any use."""
    if name == "piqp":  # one solver object per row layout
        assert adapter._layouts
        for layout in adapter._layouts.values():
            layout.solver = _Boom()
    else:
        setattr(adapter, _BACKEND_ATTR[name], _Boom())


@pytest.mark.parametrize("name", NATIVE)
def test_native_backend_that_raises_is_a_failed_tick(name: str) -> None:
    problem, x, _ = box_projection()
    adapter = make_adapter(name, accuracy="high")
    assert adapter.solve(problem).found
    _explode(adapter, name)
    res = adapter.solve(problem)
    assert not res.found
    assert res.status.startswith("error: RuntimeError: backend exploded")
    again = adapter.solve(problem)  # the adapter rebuilds its backend on the next tick
    assert again.found, again.status
    assert np.max(np.abs(again.solution.x - x)) <= 1e-6


def test_generic_backend_that_raises_is_a_failed_tick(monkeypatch: pytest.MonkeyPatch) -> None:
    import qpsolvers.solvers.daqp_

    def boom(*args: object, **kwargs: object) -> None:
        raise ValueError("bad problem")

    # the backend's own function, which the adapter looks up when it is made
    monkeypatch.setattr(qpsolvers.solvers.daqp_, "daqp_solve_problem", boom)
    res = make_adapter("qpsolvers:daqp").solve(box_projection()[0])
    assert not res.found and res.status == "error: ValueError: bad problem"


def test_lvi_kernel_that_raises_is_a_failed_tick(monkeypatch: pytest.MonkeyPatch) -> None:
    from voabench.solvers import lvi_pdnn

    def boom(*args: object) -> None:
        raise FloatingPointError("overflow")

    monkeypatch.setattr(lvi_pdnn.K, "solve_discrete", boom)
    res = make_adapter("lvi_pdnn").solve(box_projection()[0])
    assert not res.found and res.status == "error: FloatingPointError: overflow"


def test_reference_backend_that_raises_is_a_failed_tick(monkeypatch: pytest.MonkeyPatch) -> None:
    import cvxpy as cp

    def boom(self: object, *args: object, **kwargs: object) -> None:
        raise cp.error.SolverError("Clarabel failed")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    res = make_adapter("reference").solve(box_projection()[0])
    assert not res.found and res.status.startswith("error: SolverError")


def test_non_finite_solution_is_rejected() -> None:
    """A backend reporting success with a NaN ``x`` is a failed tick, not a silent wrong x."""
    problem, _, _ = box_projection()
    adapter = make_adapter("daqp")
    assert adapter.solve(problem).found
    real = adapter._model

    class NaNModel:
        def update(self, **kw: object) -> int:
            return real.update(**kw)

        def solve(self):
            x, f, flag, info = real.solve()
            return np.full_like(x, np.nan), f, flag, info

    adapter._model = NaNModel()
    res = adapter.solve(problem)
    assert not res.found and "rejected" in res.status


# -- padding: varying row counts on one persistent adapter -------------------------------------
def _sequence(rng: np.random.Generator) -> list[Problem]:
    """QPs of one size (n = 5) whose inequality count goes 0, 2, 4, 1, 0, 3, 6 (beyond the
    ``max_ineq = 4`` given to setup) and whose equality comes and goes."""
    out = []
    for k, with_eq in (
        (0, True),
        (2, True),
        (4, True),
        (1, False),
        (0, True),
        (3, False),
        (6, True),
        (2, True),
    ):
        c = rng.normal(size=5)
        G = rng.normal(size=(k, 5)) if k else None
        h = np.abs(rng.normal(size=k)) * 0.2 if k else None
        A = rng.normal(size=(2, 5)) * 0.5 if with_eq else None
        b = rng.normal(size=2) * 0.1 if with_eq else None
        out.append(Problem(np.eye(5), -c, G, h, A, b, -np.ones(5), np.ones(5)))
    return out


@pytest.mark.parametrize("name", PERSISTENT)
def test_varying_rows_on_one_adapter(name: str, rng: np.random.Generator) -> None:
    ref = make_adapter("reference")
    adapter = make_adapter(name, accuracy="high")
    adapter.setup(5, 2, 4)
    for problem in _sequence(rng):
        expect = ref.solve(problem)
        res = adapter.solve(problem)
        assert res.found == expect.found, (res.status, expect.status)
        if expect.found:
            k = 0 if problem.G is None else problem.G.shape[0]
            assert res.solution.z.shape == (k,)
            assert res.solution.y.shape == ((2,) if problem.A is not None else (0,))
            assert np.max(np.abs(res.solution.x - expect.solution.x)) <= 1e-6
            assert res.solution.dual_residual() <= 1e-6


# -- warm start on slowly varying QPs -------------------------------------------------------------
def _slow_sequence(n_ticks: int = 40) -> list[Problem]:
    """A point moving slowly past a box corner and a halfspace: the active set changes."""
    a = np.array([1.0, 1.0, 0.5])
    out = []
    for t in np.linspace(0.0, 1.0, n_ticks):
        c = np.array([0.5 + t, -0.2 + 1.5 * t, np.sin(3 * t)])
        out.append(
            Problem(
                np.eye(3),
                -c,
                a[None, :],
                np.array([1.2]),
                np.array([[0.0, 0.0, 1.0]]),
                np.array([0.2 * t]),
                -np.ones(3),
                np.ones(3),
            )
        )
    return out


@pytest.mark.parametrize("name", PERSISTENT)
def test_warm_start_on_slowly_varying_qps(name: str) -> None:
    seq = _slow_sequence()
    ref = make_adapter("reference")
    expected = [ref.solve(p).solution.x for p in seq]
    cls = ADAPTERS[name]
    iters = {}
    for warm in (True, False):
        adapter = make_adapter(name, accuracy="high")
        adapter.setup(3, 1, 1)
        total = 0
        for problem, x in zip(seq, expected, strict=True):
            res = adapter.solve(problem, warm_start=warm)
            assert res.found, res.status
            assert np.max(np.abs(res.solution.x - x)) <= 1e-6
            total += res.iterations
        iters[warm] = total
    if cls.supports_warm_start:
        assert iters[True] <= iters[False], iters


# -- registry, profiles, silence ----------------------------------------------------------------
def test_registry_lists_native_generic_and_reference() -> None:
    names = available_adapters()
    for name in ("lvi_pdnn", "osqp", "proxqp", "piqp", "clarabel", "daqp", "reference"):
        assert name in names
    import qpsolvers

    for solver in qpsolvers.available_solvers:
        assert f"qpsolvers:{solver}" in names
    for name, cls in ADAPTERS.items():
        assert issubclass(cls, SolverAdapter) and cls.name == name


def test_make_adapter_rejects_unknown_names_and_profiles() -> None:
    with pytest.raises(ValueError, match="'nope' is unknown; available: lvi_pdnn"):
        make_adapter("nope")
    with pytest.raises(ValueError, match="qpsolvers:gurobi' is not installed"):
        make_adapter("qpsolvers:gurobi")
    with pytest.raises(ValueError, match="accuracy must be one of"):
        make_adapter("osqp", accuracy="ultra")
    with pytest.raises(ValueError, match="unknown option"):
        make_adapter("lvi_pdnn", tolerance=1e-3)


def test_backend_table_covers_every_known_adapter() -> None:
    rows = {r["name"]: r for r in backend_table()}
    for k in solvers.KNOWN:
        assert k.name in rows
    for name in available_adapters():
        row = rows[name]
        assert row["installed"] is True
        assert set(row) >= {
            "name",
            "backend",
            "version",
            "supports_warm_start",
            "persistent",
            "installed",
        }
    assert rows["osqp"]["version"] is not None and rows["osqp"]["persistent"] is True
    assert rows["qpsolvers:osqp"]["persistent"] is False
    assert rows["piqp"]["supports_warm_start"] is False


def test_missing_backend_is_absent_not_an_import_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "piqp", None)  # "import piqp" now raises ImportError
    monkeypatch.delitem(sys.modules, "voabench.solvers.piqp_", raising=False)
    try:
        mod = importlib.reload(solvers)
        assert "piqp" not in mod.ADAPTERS
        row = {r["name"]: r for r in mod.backend_table()}["piqp"]
        assert row["installed"] is False and row["version"] is None
        with pytest.raises(ValueError, match="'piqp' is not installed"):
            mod.make_adapter("piqp")
    finally:
        monkeypatch.undo()
        importlib.reload(solvers)
    assert "piqp" in solvers.ADAPTERS


def test_profiles_map_to_each_solver_option_names() -> None:
    assert tolerance("default") is None and tolerance("high") == 1e-9
    assert solver_options("osqp", "default") == {}
    assert solver_options("osqp", "mid")["eps_abs"] == 1e-6
    assert solver_options("clarabel", "high")["tol_gap_abs"] == 1e-9
    assert solver_options("piqp", "low")["eps_duality_gap_abs"] == 1e-3
    assert solver_options("daqp", "high") == {"primal_tol": 1e-9, "dual_tol": 1e-9}
    assert solver_options("quadprog", "high") == {}
    assert make_adapter("osqp", accuracy="mid").settings["eps_abs"] == 1e-6
    assert make_adapter("lvi_pdnn", accuracy="low").tol == 1e-3
    assert make_adapter("qpsolvers:scs", accuracy="high").kwargs["eps_abs"] == 1e-9
    with pytest.raises(ValueError):
        tolerance("ultra")
    assert set(ACCURACY_PROFILES) == {"default", "low", "mid", "high"}


@pytest.mark.parametrize("name", ALL)
def test_adapters_print_nothing(name: str, capfd: pytest.CaptureFixture[str]) -> None:
    problem = equality_and_row()
    for accuracy in ("default", "high"):
        adapter = make_adapter(name, accuracy=accuracy)
        adapter.solve(problem)
        adapter.solve(problem)
        adapter.solve(INFEASIBLE["row beyond the bounds"])
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.skipif("daqp" not in ADAPTERS, reason="daqp not installed")
def test_daqp_fast_path_matches_the_general_path(rng: np.random.Generator) -> None:
    """Warm ticks take the compiled fast path and a lazily assembled Solution; cold ticks take
    the general path. Both must give the same primal and dual solution on every tick."""
    P, q = np.diag([1.0, 2.0, 1.0, 3.0, 1.0]), rng.normal(size=5)  # the fast path's case
    seq = []
    for k in (0, 2, 4, 4, 6, 2, 3, 3, 0, 5):
        G = rng.normal(size=(k, 5)) if k else None
        h = np.abs(rng.normal(size=k)) * 0.2 if k else None
        A, b = rng.normal(size=(2, 5)) * 0.5, rng.normal(size=2) * 0.1
        seq.append(Problem(P, q, G, h, A, b, -np.ones(5), np.full(5, 0.5)))
    fast, general = make_adapter("daqp", accuracy="high"), make_adapter("daqp", accuracy="high")
    fast.setup(5, 2, 6)
    general.setup(5, 2, 6)
    took_fast = 0
    for problem in seq:
        a, b = fast.solve(problem, warm_start=True), general.solve(problem, warm_start=False)
        assert a.found and b.found, (a.status, b.status)
        took_fast += a._packed is not None  # a fast-path result (its Solution built lazily)
        assert a.x is a.solution.x
        for field in ("x", "y", "z", "z_box"):
            got, want = getattr(a.solution, field), getattr(b.solution, field)
            assert got.shape == want.shape, field
            assert np.max(np.abs(got - want), initial=0.0) <= 1e-9, field
        assert a.solution.dual_residual() <= 1e-9
    assert took_fast >= len(seq) - 2


@pytest.mark.parametrize("name", PERSISTENT)
def test_cost_changes_reach_a_layout_that_recurs(name: str, rng: np.random.Generator) -> None:
    """``P`` and ``q`` change while the row layout alternates: a backend object kept for one
    layout must see the cost changes made while another layout was in use."""
    ref = make_adapter("reference")
    adapter = make_adapter(name, accuracy="high")
    adapter.setup(4, 1, 3)
    A, b = np.array([[1.0, 1.0, 0.0, 0.0]]), np.array([0.3])
    for t in range(8):
        k = (0, 2)[t % 2]
        P = np.diag([1.0 + (t // 2), 2.0, 1.0, 1.0 + 0.5 * (t // 3)])
        q = np.array([0.2, -0.1, 0.3 * (t // 2), 0.1])
        G = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]])[:k] if k else None
        h = np.array([0.05, -0.2])[:k] if k else None
        problem = Problem(P, q, G, h, A, b, -np.ones(4), np.ones(4))
        want = ref.solve(problem)
        got = adapter.solve(problem)
        assert got.found and want.found, (t, got.status)
        assert np.max(np.abs(got.solution.x - want.solution.x)) <= 1e-6, t


@pytest.mark.skipif("piqp" not in ADAPTERS, reason="piqp not installed")
def test_piqp_reports_its_own_time_within_the_call() -> None:
    problem, x, _ = box_projection()
    adapter = make_adapter("piqp", accuracy="high", compute_timings=True)
    for _ in range(3):  # setup, then updates
        res = adapter.solve(problem)
        assert res.found and np.max(np.abs(res.solution.x - x)) <= 1e-6
        own = res.solution.extras["backend_us"]
        assert 0.0 < own <= res.solve_ns / 1e3
    assert not make_adapter("piqp").solve(problem).solution.extras


def test_qp_residuals_match_numpy(rng: np.random.Generator) -> None:
    from voabench.solvers.residuals import primal_violation, problem_residuals

    for _ in range(20):
        n, m, k = 5, 2, 3
        A, G = rng.normal(size=(m, n)), rng.normal(size=(k, n))
        b, h, x = rng.normal(size=m), rng.normal(size=k), rng.normal(size=n)
        lb, ub = -np.abs(rng.normal(size=n)), np.abs(rng.normal(size=n))
        p = Problem(np.eye(n), np.zeros(n), G, h, A, b, lb, ub)
        eq, ineq, bound = problem_residuals(p, x)
        assert eq == pytest.approx(np.max(np.abs(A @ x - b)), abs=1e-14)
        assert ineq == pytest.approx(max(np.max(G @ x - h), 0.0), abs=1e-14)
        assert bound == pytest.approx(max(np.max(lb - x), np.max(x - ub), 0.0), abs=1e-14)
        assert primal_violation(A, b, m, G, h, k, lb, ub, x) == max(eq, ineq, bound)
    x[0] = np.nan
    assert primal_violation(A, b, m, G, h, k, lb, ub, x) == np.inf
    assert problem_residuals(Problem(np.eye(n), np.zeros(n)), np.ones(n)) == (0.0, 0.0, 0.0)


def test_guarded_never_raises() -> None:
    from qpsolvers import Solution

    from voabench.solvers.guard import Guarded

    p = Problem(np.eye(2), np.zeros(2))

    class Exploding(SolverAdapter):
        name, backend, supports_warm_start, persistent = "exploding", "none", False, False

        def solve(self, problem: Problem, warm_start: bool = True):
            raise RuntimeError("backend exploded\nsecond line")

    g = Guarded(Exploding())
    g.setup(2, 0, 0)
    first, second = g.solve(p), g.solve(p)
    assert not first.found and first.status == "error: RuntimeError: backend exploded"
    assert g.crash == "solver crashed at tick 0: RuntimeError: backend exploded"
    assert not second.found and second.status == "error: crashed earlier"

    def flaky(problem: Problem) -> Solution:
        raise ValueError("no luck")

    c = Guarded(flaky)
    assert c.solve(p).status == "error: ValueError: no luck" and c.crash is None

    def non_finite(problem: Problem) -> Solution:
        return Solution(problem, found=True, x=np.array([np.nan, 0.0]))

    res = Guarded(non_finite).solve(p)
    assert not res.found and res.status == "error: non-finite solution"
