"""Conformance checks a plugin author runs in their own tests, and the package on its own
registries: :func:`check_solver` for a registered solver, :func:`check_scheme` for a
:class:`~voabench.plugins.PairScheme` (from :mod:`voabench.schemes.conformance`).

:func:`check_solver` solves QPs whose optimum is known by construction (each is built from a
chosen solution, active set and multipliers, so it is checked against numbers, not against
another solver), the shapes of the control loop's QPs among them (eight variables, one block
of equalities, inequality rows, bounds on every variable), then a QP that has no solution. It
checks, with NumPy alone:

- the solution is found, finite and of the right size, and equals the known optimum;
- where the solver returns multipliers, they have the right sizes and signs, and the KKT
  conditions hold (stationarity, complementarity);
- solving the same QP again (warm-started) and a changed one gives their optima;
- the QP without a solution is reported unsolved, not solved.

Any failure raises :class:`ConformanceError` naming the QP and what was wrong::

    from voabench.testing import check_solver

    def test_my_solver():
        import my_plugin  # registers "my_osqp"
        check_solver("my_osqp")
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from qpsolvers import Problem

from voabench.errors import ConformanceError

if TYPE_CHECKING:
    from voabench.schemes.conformance import check_scheme

__all__ = ["ConformanceError", "KnownQP", "check_scheme", "check_solver", "known_qps"]

#: the accuracy profile the check runs under by default: ``mid`` asks every built-in adapter
#: for 1e-6, so :data:`X_TOLERANCE` leaves a margin of 100 (``default`` would leave each
#: backend at its own tolerance, OSQP's 1e-3, too loose to tell a wrong solution)
ACCURACY = "mid"
#: largest accepted distance of a solution from the known optimum, relative to the optimum's
#: size (at least 1)
X_TOLERANCE = 1e-4
#: largest accepted KKT residual (stationarity, complementarity) where multipliers are given,
#: relative to the size of ``q`` (at least 1)
KKT_TOLERANCE = 1e-4


@dataclass(frozen=True)
class KnownQP:
    """A QP and its optimum ``x`` (``None``: the QP has no solution)."""

    name: str
    problem: Problem
    x: NDArray[np.float64] | None


def _designed(
    name: str,
    n: int,
    n_eq: int,
    k: int,
    seed: int,
    active_rows: int,
    active_bounds: int,
) -> KnownQP:
    """A strictly convex QP whose optimum, active set and multipliers are chosen first.

    ``x*`` is drawn inside the box; the first ``active_rows`` inequality rows are made tight
    at ``x*`` with positive multipliers, the others slack; the first ``active_bounds``
    variables sit at their upper bound with a positive multiplier; then ``q`` is set so that
    ``P x* + q + A'y* + G'z* + z_box* = 0``. Those are the KKT conditions of a strictly convex
    QP, so ``x*`` is its unique optimum.
    """
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    P = M @ M.T + n * np.eye(n)
    x = rng.uniform(-0.5, 0.5, size=n)
    lb, ub = -np.ones(n), np.ones(n)
    ub[:active_bounds] = x[:active_bounds]
    z_box = np.zeros(n)
    z_box[:active_bounds] = rng.uniform(0.5, 1.5, size=active_bounds)
    A = rng.normal(size=(n_eq, n)) if n_eq else None
    y = rng.normal(size=n_eq)
    G = rng.normal(size=(k, n)) if k else None
    z = np.zeros(k)
    h = np.zeros(k)
    if k:
        assert G is not None
        z[:active_rows] = rng.uniform(0.5, 1.5, size=active_rows)
        h = G @ x + np.where(np.arange(k) < active_rows, 0.0, rng.uniform(0.2, 1.0, size=k))
    grad = P @ x + z_box
    if A is not None:
        grad += A.T @ y
    if G is not None:
        grad += G.T @ z
    problem = Problem(
        P,
        -grad,
        G,
        h if k else None,
        A,
        (A @ x) if A is not None else None,
        lb,
        ub,
    )
    return KnownQP(name, problem, x)


def known_qps() -> list[KnownQP]:
    """The QPs :func:`check_solver` solves, in order (the last has no solution)."""
    box = KnownQP(
        "bounds only",
        # min 1/2 |x|^2 - 3 x1 + 0.5 x2, -1 <= x <= 1: x1 stops at its upper bound
        Problem(np.eye(2), np.array([-3.0, 0.5]), lb=-np.ones(2), ub=np.ones(2)),
        np.array([1.0, -0.5]),
    )
    eq = KnownQP(
        "one equality",
        # min 1/2 |x|^2 s.t. x1 + x2 = 1: the point of the line nearest the origin
        Problem(np.eye(2), np.zeros(2), A=np.array([[1.0, 1.0]]), b=np.array([1.0])),
        np.array([0.5, 0.5]),
    )
    ineq = KnownQP(
        "one inequality",
        # min 1/2 |x - (1, 1)|^2 s.t. x1 + x2 <= 1: (1, 1) projected on the half-plane
        Problem(np.eye(2), -np.ones(2), G=np.array([[1.0, 1.0]]), h=np.array([1.0])),
        np.array([0.5, 0.5]),
    )
    infeasible = KnownQP(
        "infeasible",
        # x1 + x2 = 3 cannot hold with -1 <= x <= 1
        Problem(
            np.eye(2),
            np.zeros(2),
            A=np.array([[1.0, 1.0]]),
            b=np.array([3.0]),
            lb=-np.ones(2),
            ub=np.ones(2),
        ),
        None,
    )
    return [
        box,
        eq,
        ineq,
        # the control loop's shape: 8 rates, 3 task equalities, avoidance rows, rate bounds
        _designed("tick-shaped (8 variables, 3 equalities, 4 rows)", 8, 3, 4, 1, 2, 1),
        _designed("tick-shaped, changed (same sizes, other data)", 8, 3, 4, 2, 1, 2),
        _designed("no active constraint", 8, 3, 4, 3, 0, 0),
        infeasible,
    ]


def _vector(value: Any, size: int) -> NDArray[np.float64] | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float).reshape(-1)
    return arr if arr.size == size else None


def _kkt_failures(problem: Problem, sol: Any, x: NDArray[np.float64]) -> list[str]:
    """What is wrong with the multipliers a solver returned (none returned: nothing)."""
    n = x.size
    m = 0 if problem.A is None else problem.A.shape[0]
    k = 0 if problem.G is None else problem.G.shape[0]
    given = [v for v in (sol.y, sol.z, sol.z_box) if v is not None and np.size(v)]
    if not given:
        return []
    # rows the QP does not have need no multipliers (qpsolvers leaves them empty)
    y = np.zeros(0) if m == 0 else _vector(sol.y, m)
    z = np.zeros(0) if k == 0 else _vector(sol.z, k)
    bounded = problem.lb is not None or problem.ub is not None
    z_box = _vector(sol.z_box, n) if bounded or np.size(sol.z_box) else np.zeros(n)
    wrong = [
        what
        for what, v, size in (("y", y, m), ("z", z, k), ("z_box", z_box, n))
        if v is None and np.size(getattr(sol, what)) not in (0, size)
    ]
    if wrong:
        return [f"multipliers {', '.join(wrong)} of the wrong size"]
    if y is None or z is None or z_box is None:  # some not given: nothing to check them by
        return []
    if not all(np.all(np.isfinite(v)) for v in (y, z, z_box)):
        return ["multipliers are not finite"]
    out: list[str] = []
    P = np.asarray(problem.P, dtype=float)
    grad = P @ x + np.asarray(problem.q, dtype=float) + z_box
    if m:
        grad = grad + np.asarray(problem.A, dtype=float).T @ y
    if k:
        grad = grad + np.asarray(problem.G, dtype=float).T @ z
    scale = 1.0 + float(np.max(np.abs(problem.q)))
    if np.max(np.abs(grad)) > KKT_TOLERANCE * scale:
        out.append(f"stationarity residual {np.max(np.abs(grad)):.3g}")
    if k:
        slack = np.asarray(problem.h, dtype=float) - np.asarray(problem.G, dtype=float) @ x
        if np.min(z) < -KKT_TOLERANCE:
            out.append(f"a multiplier of G x <= h is negative ({np.min(z):.3g})")
        if np.max(np.abs(z * slack)) > KKT_TOLERANCE * scale:
            out.append(f"complementarity of G x <= h {np.max(np.abs(z * slack)):.3g}")
    return out


def _check_result(qp: KnownQP, res: Any) -> list[str]:
    """What is wrong with ``res`` (a SolveResult) for ``qp``."""
    if qp.x is None:
        return [f"reported solved ({res.status!r})"] if res.found else []
    if not res.found:
        return [f"not solved ({res.status!r})"]
    x = _vector(res.x, qp.x.size)
    if x is None:
        return [f"x has {np.size(res.x)} entries, not {qp.x.size}"]
    if not np.all(np.isfinite(x)):
        return ["x is not finite"]
    err = float(np.max(np.abs(x - qp.x)))
    out = []
    if err > X_TOLERANCE * max(1.0, float(np.max(np.abs(qp.x)))):
        out.append(f"x is {err:.3g} from the known optimum {np.round(qp.x, 4).tolist()}")
    return out + _kkt_failures(qp.problem, res.solution, x)


def check_solver(
    name: str, accuracy: str = ACCURACY, make: Callable[..., Any] | None = None, **options: Any
) -> list[str]:
    """Check the registered solver ``name`` (with ``options``, under ``accuracy``) on
    :func:`known_qps`; the names of the QPs it passed, or :class:`ConformanceError` listing
    every failure. ``make`` builds the adapter (default :func:`voabench.solvers.make_adapter`).

    A function solver gets the config's options only, not the accuracy profile: it should
    solve to about 1e-6 with the options it is checked with (its own defaults, or ``options``).
    """
    if make is None:
        from voabench.solvers import make_adapter

        make = make_adapter
    try:
        adapter = make(name, accuracy, **options)
    except Exception as exc:
        raise ConformanceError(f"{name}: cannot be made: {type(exc).__name__}: {exc}") from None
    failures: list[str] = []
    passed: list[str] = []
    previous: tuple[int, int, int] | None = None
    for qp in known_qps():
        p = qp.problem
        sizes = (
            p.q.shape[0],
            0 if p.A is None else p.A.shape[0],
            0 if p.G is None else p.G.shape[0],
        )
        # QPs of the same sizes follow each other as the ticks of one run do (warm-started
        # from the one before); new sizes start a new, cold run
        warm = sizes == previous
        if not warm:
            adapter.setup(*sizes, 1e-3)
        previous = sizes
        attempts = [("", warm)] + ([(" (solved again, warm)", True)] if qp.x is not None else [])
        for label, warm_start in attempts:
            try:
                res = adapter.solve(p, warm_start=warm_start)
            except Exception as exc:
                failures.append(f"{qp.name}{label}: solve raised {type(exc).__name__}: {exc}")
                continue
            wrong = _check_result(qp, res)
            if wrong:
                failures.append(f"{qp.name}{label}: {', '.join(wrong)}")
            else:
                passed.append(f"{qp.name}{label}")
    if failures:
        raise ConformanceError(f"{name}: " + "; ".join(failures))
    return passed


_LAZY = {"check_scheme": "voabench.schemes.conformance"}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'voabench.testing' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
