"""The compiled closed loop's kernels: a segment of ticks with DAQP or with the LVI-PDNN.

Each segment function runs ticks ``k0 .. k1 - 1`` of a closed-loop run as
:func:`~voabench.sim.closed_loop.run_closed_loop` runs them: build
(:func:`~voabench.schemes.tick_kernel.build_tick_from`), the safety builder's distances, the solve,
the infeasibility policy, :func:`~voabench.sim.step.finish_tick`, timing each tick with the
monotonic clock at the Python loop's points. :mod:`voabench.sim.compiled` drives them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from voabench.kernel import view1
from voabench.kernel.tick import TickF
from voabench.schemes.pose import relaxed_cost_summed
from voabench.schemes.tick_kernel import build_tick_from
from voabench.sim.record import FAILED, HOLD, RELAXED, SOLVED
from voabench.sim.step import finish_tick
from voabench.solvers._clock import now_ns
from voabench.solvers._lvi import CONVERGED, solve_discrete
from voabench.solvers.daqp_compiled import FOUND, RAISED, session_solve

#: how a segment ended: its last tick done, the run failed (policy ``fail``), a non-finite
#: state, or a tick where the Python adapter would have raised
RUNNING, STOP_FAILED, STOP_NONFINITE, STOP_RAISED = 0, 1, 2, 3

#: ``ControlSettings.infeasible`` as a code
POLICY_CODES = {"relax": 0, "hold": 1, "fail": 2}
_RELAX, _HOLD, _FAIL = 0, 1, 2


@njit(cache=True)
def relaxed_qp(
    P: np.ndarray, q: np.ndarray, A: np.ndarray, b: np.ndarray, weight: float
) -> tuple[np.ndarray, np.ndarray]:
    """``P + w A^T A`` and ``q - w A^T b`` of :func:`~voabench.schemes.builder.relaxed_problem`,
    evaluated as numpy evaluates that function's expressions (``(w A^T) @ A`` by BLAS, ``(w
    A^T) @ b`` summed in row order), so that both give the same bits; a 6-row task's by
    :func:`~voabench.schemes.pose.relaxed_cost_summed`, as there."""
    if A.shape[0] > 3:
        return relaxed_cost_summed(P, q, A, b, weight)
    wAt = (weight * A).T
    Pr = P + wAt @ A
    qr = np.empty(q.shape[0])
    for i in range(q.shape[0]):
        s = 0.0
        for r in range(A.shape[0]):
            s += wAt[i, r] * b[r]
        qr[i] = q[i] - s
    return Pr, qr


@njit(cache=True)
def _unguarded(shadow: tuple, state: tuple, traj: np.ndarray, k: int) -> float:
    """The safety builder's smallest distance at tick ``k``, from the main builder's state."""
    s_code, s_fbuf, s_flay, s_ibuf, s_ilay = shadow
    fbuf, flay = state[0], state[1]
    view1(s_fbuf, s_flay, TickF.THETA)[:] = view1(fbuf, flay, TickF.THETA)
    view1(s_fbuf, s_flay, TickF.POSE)[:] = view1(fbuf, flay, TickF.POSE)
    build_tick_from(s_code, s_fbuf, s_flay, s_ibuf, s_ilay, traj, k)
    distance = view1(s_fbuf, s_flay, TickF.DISTANCE)
    if distance.shape[0] == 0:
        return np.inf
    low = distance[0]
    for p in range(1, distance.shape[0]):
        d = distance[p]
        if np.isnan(d) or d < low:  # ndarray.min: a NaN wins
            low = d
            if np.isnan(d):
                break
    return low


@njit(cache=True)
def daqp_segment(
    k0: int,
    k1: int,
    scheme: int,
    state: tuple,
    shadow: tuple,
    has_shadow: bool,
    traj: np.ndarray,
    qp: tuple,
    main: tuple,
    relax: tuple,
    policy: int,
    warm: bool,
    weight: float,
    dt: float,
    rec: np.ndarray,
    rlay: np.ndarray,
    tick_ns: np.ndarray,
    fails: np.ndarray,
    clock: np.ndarray,
) -> tuple[int, int]:
    """Ticks ``k0 .. k1 - 1`` with DAQP; ``(ticks done, how the segment ended)``.

    ``state``/``shadow``: the builders' tick states; ``qp = (P, q, A, b, G, h, lb, ub)``
    (views of the main builder's buffers); ``main``/``relax``: the sessions of the adapter and
    of the relax policy's adapter (:class:`~voabench.solvers.daqp_compiled.DaqpSession`). Row ``k``
    of ``fails`` gets ``(why, exit flag, value, -)`` of a tick the solver did not solve.
    """
    fbuf, flay, ibuf, ilay = state
    P, q, A, b, G, h, lb, ub = qp
    n = q.shape[0]
    zero = np.zeros(n)
    none2 = np.zeros((0, n))
    none1 = np.zeros(0)
    unguarded = np.inf
    for k in range(k0, k1):
        t0 = now_ns(clock)
        n_rows = build_tick_from(scheme, fbuf, flay, ibuf, ilay, traj, k)
        t1 = now_ns(clock)
        if has_shadow:
            unguarded = _unguarded(shadow, state, traj, k)
        out, flag, iters, solve_ns, why, value = session_solve(
            main, P, q, A, b, True, G, h, n_rows, lb, ub, warm, clock
        )
        if out == RAISED:
            return k, STOP_RAISED
        x = main[14]
        code = SOLVED
        if out != FOUND:
            fails[k, 0], fails[k, 1], fails[k, 2] = why, flag, value
            if policy == _FAIL:
                x, code = zero, FAILED
            elif policy == _RELAX:
                Pr, qr = relaxed_qp(P, q, A, b, weight)
                r_out, _, _, r_ns, _, _ = session_solve(
                    relax, Pr, qr, none2, none1, False, G, h, n_rows, lb, ub, warm, clock
                )
                if r_out == RAISED:
                    return k, STOP_RAISED
                solve_ns += r_ns
                if r_out == FOUND:
                    x, code = relax[14], RELAXED
                else:
                    x, code = zero, HOLD
            else:
                x, code = zero, HOLD
        ok = finish_tick(
            fbuf, flay, k, x, n_rows, dt, rec, rlay, code, iters, t1 - t0, solve_ns, unguarded
        )
        tick_ns[k] = now_ns(clock) - t0
        if code == FAILED:
            return k + 1, STOP_FAILED
        if not ok:
            return k + 1, STOP_NONFINITE
    return k1, RUNNING


@njit(cache=True)
def lvi_segment(
    k0: int,
    k1: int,
    scheme: int,
    state: tuple,
    shadow: tuple,
    has_shadow: bool,
    traj: np.ndarray,
    qp: tuple,
    opts: tuple,
    ws: tuple,
    relax_ws: tuple,
    policy: int,
    warm: bool,
    weight: float,
    dt: float,
    rec: np.ndarray,
    rlay: np.ndarray,
    tick_ns: np.ndarray,
    fails: np.ndarray,
    clock: np.ndarray,
) -> tuple[int, int]:
    """Ticks ``k0 .. k1 - 1`` with the discrete LVI-PDNN, as :func:`daqp_segment`.

    ``opts``: the adapter's options tuple of :func:`~voabench.solvers._lvi.solve_discrete`;
    ``ws``/``relax_ws``: the workspaces' ``args`` of the adapter and of the relax policy's
    adapter. Row ``k`` of ``fails`` gets ``(code, updates, ||e||_inf, Newton steps)``.
    """
    fbuf, flay, ibuf, ilay = state
    P, q, A, b, G, h, lb, ub = qp
    n, m = q.shape[0], A.shape[0]
    zero = np.zeros(n)
    x_main, y_main, z_main, zb_main = np.empty(n), np.empty(m), np.empty(G.shape[0]), np.empty(n)
    x_rel, z_rel, zb_rel = np.empty(n), np.empty(G.shape[0]), np.empty(n)
    none2, none1 = np.zeros((0, 0)), np.zeros(0)
    unguarded = np.inf
    for k in range(k0, k1):
        t0 = now_ns(clock)
        n_rows = build_tick_from(scheme, fbuf, flay, ibuf, ilay, traj, k)
        t1 = now_ns(clock)
        if has_shadow:
            unguarded = _unguarded(shadow, state, traj, k)
        Gk, hk = (G[:n_rows], h[:n_rows]) if n_rows > 0 else (none2, none1)
        out = (x_main, y_main, z_main[:n_rows], zb_main)
        s0 = now_ns(clock)
        it, emax, status, _, acc, _ = solve_discrete(
            (P, q, Gk, hk, A, b, lb, ub), warm, opts, ws[0], ws[1], ws[2], ws[3], out
        )
        solve_ns = now_ns(clock) - s0
        iters = it + acc
        x = x_main
        code = SOLVED
        if status != CONVERGED:
            fails[k, 0], fails[k, 1], fails[k, 2], fails[k, 3] = status, it, emax, acc
            if policy == _FAIL:
                x, code = zero, FAILED
            elif policy == _RELAX:
                Pr, qr = relaxed_qp(P, q, A, b, weight)
                r_out = (x_rel, none1, z_rel[:n_rows], zb_rel)
                s0 = now_ns(clock)
                _, _, r_status, _, _, _ = solve_discrete(
                    (Pr, qr, Gk, hk, none2, none1, lb, ub),
                    warm,
                    opts,
                    relax_ws[0],
                    relax_ws[1],
                    relax_ws[2],
                    relax_ws[3],
                    r_out,
                )
                solve_ns += now_ns(clock) - s0
                if r_status == CONVERGED:
                    x, code = x_rel, RELAXED
                else:
                    x, code = zero, HOLD
            else:
                x, code = zero, HOLD
        ok = finish_tick(
            fbuf, flay, k, x, n_rows, dt, rec, rlay, code, iters, t1 - t0, solve_ns, unguarded
        )
        tick_ns[k] = now_ns(clock) - t0
        if code == FAILED:
            return k + 1, STOP_FAILED
        if not ok:
            return k + 1, STOP_NONFINITE
    return k1, RUNNING
