"""Compiled kernels of the LVI-PDNN (paper eqs. 16-17); the mathematics is in
:mod:`voabench.solvers.lvi_pdnn`.

Everything works on caller-owned arrays and allocates nothing. The primal-dual state
``chi = [x; mu_e; mu_i]`` of size ``N = n + m + k`` lives in the first ``N`` entries of a buffer.
``M`` is formed only for the Newton step and the stiff integrator; elsewhere ``M chi + q_chi`` and
``M^T e`` are computed from the blocks ``P, A, G``.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

# kernel exit codes
CONVERGED = 0
MAX_ITER = 1
NOT_FINITE = 2
INFEASIBLE = 3

#: updates between two infeasibility checks of :func:`projection_contraction`
FARKAS_EVERY = 50

#: Newton steps chained in one trial of :func:`projection_contraction`
NEWTON_CHAIN = 8
#: a trial replaces the iterate if its residual is below this factor times the best so far
NEWTON_GAIN = 0.5
#: step halvings tried per Newton step of a chain
NEWTON_BACKTRACK = 4
#: dual regularization of a singular Newton system
NEWTON_REG = 1e-9
#: projection updates after an accepted regularized Newton jump within which the solve must
#: converge, else the jump is undone (see projection_contraction)
NEWTON_REVERT_AFTER = 200

# preconditioning modes
RAW = 0  # no transformation
DIAGONAL = 1  # x = S x' with S diagonal; bounds stay a box
CHOLESKY = 2  # x = L^-T x' with P = L L^T; bounds become inequality rows


# -- small dense linear algebra ----------------------------------------------------------------
@njit(cache=True)
def cholesky_lower(S: NDArray[np.float64], n: int, L: NDArray[np.float64]) -> bool:
    """``S[:n, :n] = L L^T`` (lower ``L``); False if ``S`` is not numerically positive definite."""
    scale = 0.0
    for i in range(n):
        scale = max(scale, abs(S[i, i]))
    for j in range(n):
        s = S[j, j]
        for c in range(j):
            s -= L[j, c] * L[j, c]
        if not s > 1e-12 * scale or scale == 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = S[i, j]
            for c in range(j):
                t -= L[i, c] * L[j, c]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True)
def lu_factor(W: NDArray[np.float64], N: int, piv: NDArray[np.int64]) -> bool:
    """In-place LU with partial pivoting of ``W[:N, :N]``; False if (numerically) singular."""
    scale = 0.0
    for i in range(N):
        for j in range(N):
            scale = max(scale, abs(W[i, j]))
    if scale == 0.0:
        return False
    for c in range(N):
        p = c
        big = abs(W[c, c])
        for i in range(c + 1, N):
            if abs(W[i, c]) > big:
                big = abs(W[i, c])
                p = i
        piv[c] = p
        if big <= 1e-13 * scale:
            return False
        if p != c:
            for j in range(N):
                t = W[c, j]
                W[c, j] = W[p, j]
                W[p, j] = t
        inv = 1.0 / W[c, c]
        for i in range(c + 1, N):
            f = W[i, c] * inv
            W[i, c] = f
            if f != 0.0:
                for j in range(c + 1, N):
                    W[i, j] -= f * W[c, j]
    return True


@njit(cache=True)
def lu_solve(
    W: NDArray[np.float64], N: int, piv: NDArray[np.int64], x: NDArray[np.float64]
) -> None:
    """Solve ``W x = rhs`` in place (``x`` holds ``rhs``) with the factors of :func:`lu_factor`."""
    for c in range(N):
        p = piv[c]
        if p != c:
            t = x[c]
            x[c] = x[p]
            x[p] = t
    for i in range(N):
        s = x[i]
        for j in range(i):
            s -= W[i, j] * x[j]
        x[i] = s
    for i in range(N - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, N):
            s -= W[i, j] * x[j]
        x[i] = s / W[i, i]


# -- the LVI map ---------------------------------------------------------------------------------
@njit(cache=True)
def box_bounds(
    lbx: NDArray[np.float64], ubx: NDArray[np.float64], n: int, m: int, k: int, varpi: float,
    lo: NDArray[np.float64], hi: NDArray[np.float64],
) -> None:
    """``chi^- = [lbx; -varpi; 0]``, ``chi^+ = [ubx; varpi; varpi]``."""
    for i in range(n):
        lo[i] = lbx[i]
        hi[i] = ubx[i]
    for i in range(n, n + m):
        lo[i] = -varpi
        hi[i] = varpi
    for i in range(n + m, n + m + k):
        lo[i] = 0.0
        hi[i] = varpi


@njit(cache=True)
def residual_map(
    P: NDArray[np.float64], q: NDArray[np.float64],
    A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    chi: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
    r: NDArray[np.float64], e: NDArray[np.float64],
) -> tuple[float, float]:
    """``r = M chi + q_chi`` and ``e = chi - P_Omega(chi - r)``; returns ``(||e||_inf, ||e||^2)``.

    ``M chi + q_chi = [P x - A^T mu_e + G^T mu_i + q;  A x - b;  h - G x]``.
    """
    n = q.shape[0]
    for i in range(n):
        s = q[i]
        for j in range(n):
            s += P[i, j] * chi[j]
        r[i] = s
    for a in range(m):
        mu = chi[n + a]
        s = -b[a]
        for j in range(n):
            s += A[a, j] * chi[j]
            r[j] -= A[a, j] * mu
        r[n + a] = s
    for g in range(k):
        mu = chi[n + m + g]
        s = h[g]
        for j in range(n):
            s -= G[g, j] * chi[j]
            r[j] += G[g, j] * mu
        r[n + m + g] = s
    emax = 0.0
    ee = 0.0
    for i in range(n + m + k):
        v = chi[i] - r[i]
        if v < lo[i]:
            v = lo[i]
        elif v > hi[i]:
            v = hi[i]
        ei = chi[i] - v
        e[i] = ei
        ee += ei * ei
        if abs(ei) > emax:
            emax = abs(ei)
    if not np.isfinite(ee):
        emax = np.inf
    return emax, ee


@njit(cache=True)
def direction(
    P: NDArray[np.float64], A: NDArray[np.float64], m: int, G: NDArray[np.float64], k: int,
    e: NDArray[np.float64], d: NDArray[np.float64],
) -> float:
    """``d = (I + M^T) e``; returns ``||d||^2``.

    ``M^T e = [P^T e_x + A^T e_e - G^T e_i;  -A e_x;  G e_x]``.
    """
    n = P.shape[0]
    for i in range(n):
        s = e[i]
        for j in range(n):
            s += P[j, i] * e[j]
        d[i] = s
    for a in range(m):
        ea = e[n + a]
        s = ea
        for j in range(n):
            s -= A[a, j] * e[j]
            d[j] += A[a, j] * ea
        d[n + a] = s
    for g in range(k):
        eg = e[n + m + g]
        s = eg
        for j in range(n):
            s += G[g, j] * e[j]
            d[j] -= G[g, j] * eg
        d[n + m + g] = s
    dd = 0.0
    for i in range(n + m + k):
        dd += d[i] * d[i]
    return dd


@njit(cache=True)
def fill_M(
    P: NDArray[np.float64], A: NDArray[np.float64], m: int, G: NDArray[np.float64], k: int,
    Mat: NDArray[np.float64],
) -> None:
    """``Mat[:N, :N] = M = [[P, -A^T, G^T], [A, 0, 0], [-G, 0, 0]]``."""
    n = P.shape[0]
    N = n + m + k
    for i in range(N):
        for j in range(N):
            Mat[i, j] = 0.0
    for i in range(n):
        for j in range(n):
            Mat[i, j] = P[i, j]
    for a in range(m):
        for j in range(n):
            Mat[j, n + a] = -A[a, j]
            Mat[n + a, j] = A[a, j]
    for g in range(k):
        for j in range(n):
            Mat[j, n + m + g] = G[g, j]
            Mat[n + m + g, j] = -G[g, j]


@njit(cache=True)
def newton_trial(
    P: NDArray[np.float64], A: NDArray[np.float64], m: int, G: NDArray[np.float64], k: int,
    chi: NDArray[np.float64], r: NDArray[np.float64], e: NDArray[np.float64],
    lo: NDArray[np.float64], hi: NDArray[np.float64],
    W: NDArray[np.float64], piv: NDArray[np.int64], trial: NDArray[np.float64],
    allow_reg: bool = True,
) -> int:
    """Semismooth Newton step on the PLPE ``e(chi) = 0`` (eq. 16): ``trial = chi + delta``.

    With ``D = diag(lo < chi - r < hi)`` the generalized Jacobian of ``e`` is ``I - D (I - M)``:
    a clamped component is moved onto its bound, the free ones solve ``(M delta)_i = -r_i``.
    When ``D`` is the solution's pattern, ``trial`` is the exact solution. A singular system is
    retried (if ``allow_reg``) with ``NEWTON_REG`` on the free multipliers' diagonal. Returns 0
    (no step: singular, or not finite), 1 (a step) or 2 (a step of the regularized system).
    """
    n = P.shape[0]
    N = n + m + k
    code = 0
    for attempt in range(2 if allow_reg else 1):
        fill_M(P, A, m, G, k, W)
        for i in range(N):
            v = chi[i] - r[i]
            if not (lo[i] < v < hi[i]):
                for j in range(N):
                    W[i, j] = 0.0
                W[i, i] = 1.0
            elif attempt == 1 and i >= n:
                # dependent active rows make the pattern's KKT matrix singular: a small dual
                # regularization picks one of its solutions
                W[i, i] = NEWTON_REG
            trial[i] = -e[i]
        if lu_factor(W, N, piv):
            code = attempt + 1
            break
    if code == 0:
        return 0
    lu_solve(W, N, piv, trial)
    for i in range(N):
        trial[i] += chi[i]
        if not np.isfinite(trial[i]):
            return 0
    return code


@njit(cache=True)
def farkas_certificate(
    n: int, A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    lo: NDArray[np.float64], hi: NDArray[np.float64],
    chi: NDArray[np.float64], saved: NDArray[np.float64], w: NDArray[np.float64],
) -> bool:
    """Whether the growth of the multipliers between ``saved`` and ``chi`` proves infeasibility.

    With ``y = -(mu_e - mu_e_saved)``, ``z = max(mu_i - mu_i_saved, 0)`` and the box multipliers
    ``u - l = w = -(A^T y + G^T z)`` (``u, l >= 0``), Farkas' lemma: if
    ``b^T y + h^T z + ub^T u - lb^T l < 0`` no ``x`` satisfies ``A x = b, G x <= h,
    lb <= x <= ub`` (for such an ``x``, ``0 = (A^T y + G^T z + u - l)^T x`` would be at most
    that sum). The certificate is exact by construction except where a bound is infinite and
    ``w`` must vanish; a margin covers rounding. On an infeasible QP the network's multipliers
    diverge along such a direction.
    """
    scale = 0.0
    for a in range(m):
        scale = max(scale, abs(chi[n + a] - saved[n + a]))
    for g in range(k):
        scale = max(scale, chi[n + m + g] - saved[n + m + g])
    if not scale > 0.0:
        return False
    for j in range(n):
        w[j] = 0.0
    c = 0.0
    mag = 0.0
    for a in range(m):
        y = -(chi[n + a] - saved[n + a])
        c += b[a] * y
        mag += abs(b[a] * y)
        for j in range(n):
            w[j] -= A[a, j] * y
    for g in range(k):
        z = chi[n + m + g] - saved[n + m + g]
        if z <= 0.0:
            continue
        c += h[g] * z
        mag += abs(h[g] * z)
        for j in range(n):
            w[j] -= G[g, j] * z
    for j in range(n):
        if w[j] > 1e-12 * scale:
            if not np.isfinite(hi[j]):
                return False
            c += hi[j] * w[j]
            mag += abs(hi[j] * w[j])
        elif w[j] < -1e-12 * scale:
            if not np.isfinite(lo[j]):
                return False
            c += lo[j] * w[j]
            mag += abs(lo[j] * w[j])
    return c < -1e-9 * mag and c < 0.0


@njit(cache=True)
def projection_contraction(
    P: NDArray[np.float64], q: NDArray[np.float64],
    A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    chi: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
    work: NDArray[np.float64], W: NDArray[np.float64], piv: NDArray[np.int64],
    gamma: float, step: float, tol: float, max_iter: int, newton_every: int,
    from_origin: bool = False,
) -> tuple[int, float, int, int, int]:
    """Discrete LVI-PDNN: ``chi <- chi - alpha (I + M^T) e(chi)`` until ``||e||_inf <= tol``.

    ``alpha = gamma ||e||^2 / ||(I + M^T) e||^2`` when ``step <= 0``, else the fixed ``step``.
    If ``newton_every > 0`` a Newton trial (:func:`newton_trial`) is made at the first update and
    then every ``newton_every`` updates; it replaces the iterate only if it at least halves the
    best ``||e||_inf`` seen so far; with ``from_origin`` the first trial's chains also start from
    ``chi = 0``. A jump made with a regularized Newton system (dependent active rows) is undone,
    with any jumps after it, if the solve has not converged ``NEWTON_REVERT_AFTER`` updates later,
    and no regularized step is tried again in this solve: on an infeasible QP that system
    is inconsistent and its solution a jump of order ``1 / NEWTON_REG`` along the multipliers,
    which lowers ``||e||`` (bounded by the box whatever the multipliers) without leading anywhere,
    while the plain iteration from the point before it proves the infeasibility. Every
    ``FARKAS_EVERY`` updates the multipliers' growth since the last test (or jump) is tested as an
    infeasibility certificate (:func:`farkas_certificate`). ``work`` is an (11, >= N) scratch
    array, ``W`` (>= N, >= N).
    On convergence ``chi`` is replaced by ``P_Omega(chi - r)``, a point of ``Omega`` within
    ``tol`` of the iterate. Returns ``(projection updates, ||e||_inf, code, Newton trials,
    accepted Newton steps)``; ``code`` is CONVERGED, MAX_ITER, NOT_FINITE or INFEASIBLE.
    """
    N = q.shape[0] + m + k
    r = work[0]
    e = work[1]
    d = work[2]
    r2 = work[3]
    e2 = work[4]
    y2 = work[5]
    saved = work[6]
    wbox = work[7]
    y3 = work[8]
    y4 = work[9]
    undo = work[10]
    have_saved = False
    allow_reg = True
    reg_jump = False
    jump_at = 0
    best_before = np.inf
    trial = d
    emax = np.inf
    best = np.inf
    updates = 0
    trials = 0
    accepted = 0
    since = 0
    emax, ee = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
    while True:
        if not np.isfinite(emax):
            return updates, emax, NOT_FINITE, trials, accepted
        if emax < best:
            best = emax
        if emax <= tol:
            for i in range(N):
                chi[i] -= e[i]
            return updates, emax, CONVERGED, trials, accepted
        if updates >= max_iter:
            return updates, emax, MAX_ITER, trials, accepted
        if newton_every > 0 and (trials == 0 or since >= newton_every):
            since = 0
            trials += 1
            # chains of Newton steps, each step from the last point (whose pattern is usually
            # closer to the solution's): first with full steps, then, if that did not gain
            # enough, with each step halved until it lowers the residual (up to
            # NEWTON_BACKTRACK times); the best point of the chains is taken if it beats the
            # best residual seen so far by the factor NEWTON_GAIN
            chain_best = np.inf
            best_reg = False
            # on the first trial the chains may also start from the origin: a warm start from
            # a tick whose active set differs can be a worse start than none
            for phase in range(4 if (trials == 1 and from_origin) else 2):
                if chain_best <= min(tol, NEWTON_GAIN * best) or (
                    phase >= 1 and chain_best <= NEWTON_GAIN * best
                ):
                    break
                damped = phase % 2 == 1
                if phase < 2:
                    for i in range(N):
                        y2[i] = chi[i]
                        r2[i] = r[i]
                        e2[i] = e[i]
                    em_cur = emax
                else:
                    for i in range(N):
                        y2[i] = 0.0
                    em_cur, _ = residual_map(P, q, A, b, m, G, h, k, y2, lo, hi, r2, e2)
                chain_reg = False
                for _ in range(NEWTON_CHAIN):
                    step_code = newton_trial(P, A, m, G, k, y2, r2, e2, lo, hi, W, piv, trial,
                                             allow_reg)
                    if step_code == 0:
                        break
                    chain_reg = chain_reg or step_code == 2
                    t = 1.0
                    em2 = np.inf
                    for _bt in range(NEWTON_BACKTRACK + 1 if damped else 1):
                        for i in range(N):
                            y4[i] = y2[i] + t * (trial[i] - y2[i])
                        em2, _ = residual_map(P, q, A, b, m, G, h, k, y4, lo, hi, r2, e2)
                        if em2 < em_cur:
                            break
                        t *= 0.5
                    if damped and not em2 < em_cur:
                        break
                    em_cur = em2
                    for i in range(N):
                        y2[i] = y4[i]
                    if em2 < chain_best:
                        chain_best = em2
                        best_reg = chain_reg
                        for i in range(N):
                            y3[i] = y4[i]
                    if em2 <= tol:
                        break
            if chain_best <= NEWTON_GAIN * best:
                accepted += 1
                if best_reg and not reg_jump:  # the first regularized jump: keep the way back
                    reg_jump = True
                    best_before = best
                    jump_at = updates
                    for i in range(N):
                        undo[i] = chi[i]
                for i in range(N):
                    chi[i] = y3[i]
                have_saved = False  # the growth test compares updates, not jumps
                emax, ee = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
                since = newton_every  # progress: try again from there at once
                continue
        dd = direction(P, A, m, G, k, e, d)
        alpha = step if step > 0.0 else gamma * ee / dd
        for i in range(N):
            chi[i] -= alpha * d[i]
        updates += 1
        since += 1
        if reg_jump and updates - jump_at >= NEWTON_REVERT_AFTER:
            # not converged since the regularized jump: undo it, and try no more of them
            reg_jump = False
            allow_reg = False
            have_saved = False
            best = best_before
            for i in range(N):
                chi[i] = undo[i]
        if updates % FARKAS_EVERY == 0:
            n = q.shape[0]
            if have_saved and farkas_certificate(n, A, b, m, G, h, k, lo, hi, chi, saved, wbox):
                return updates, emax, INFEASIBLE, trials, accepted
            for i in range(N):
                saved[i] = chi[i]
            have_saved = True
        emax, ee = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)


# -- preconditioning: an equivalent QP with a better conditioned LVI ------------------------
@njit(cache=True)
def precondition(
    P: NDArray[np.float64], q: NDArray[np.float64],
    A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    lb: NDArray[np.float64], ub: NDArray[np.float64], enabled: bool,
    P2: NDArray[np.float64], q2: NDArray[np.float64], A2: NDArray[np.float64],
    b2: NDArray[np.float64], G2: NDArray[np.float64], h2: NDArray[np.float64],
    lbx: NDArray[np.float64], ubx: NDArray[np.float64],
    T: NDArray[np.float64], Lp: NDArray[np.float64], Le: NDArray[np.float64],
    rs: NDArray[np.float64], S: NDArray[np.float64],
) -> tuple[int, int, bool]:
    """Build the equivalent QP in ``x = T x'``: fills ``P2 = T^T P T, q2 = T^T q``, ``A2, b2``
    (rows orthonormalized: ``A2 = Le^-1 A T`` with ``Le Le^T = A T T^T A^T``), ``G2, h2`` (rows of
    ``G T``, plus the bound rows in Cholesky mode, scaled to unit norm by ``rs``) and the box
    ``lbx <= x' <= ubx``. ``Lp`` receives the Cholesky factor of ``P`` (Cholesky mode), ``S`` is
    (n, n) scratch.

    ``enabled = False`` copies the problem unchanged (``T = I``). Returns ``(mode, k2, eq_ok)``:
    ``k2`` the number of ``G2`` rows, ``eq_ok`` whether ``Le`` is a Cholesky factor (else the
    equality rows were only normalized and ``Le`` is diagonal).
    """
    n = q.shape[0]
    for i in range(n):
        for j in range(n):
            T[i, j] = 0.0
    mode = RAW
    if enabled:
        # Jacobi scaling; if P is far from diagonal, the Cholesky change of variables instead
        off = 0.0
        for i in range(n):
            s = 0.0
            for j in range(n):
                if j != i and P[i, i] > 0.0 and P[j, j] > 0.0:
                    s += abs(P[i, j]) / np.sqrt(P[i, i] * P[j, j])
            off = max(off, s)
        mode = DIAGONAL
        if off > 0.5 and cholesky_lower(P, n, Lp):
            mode = CHOLESKY
    if mode == CHOLESKY:
        # T = L^-T: solve L^T T = I column by column (upper-triangular back substitution)
        for c in range(n):
            for i in range(n - 1, -1, -1):
                s = 1.0 if i == c else 0.0
                for j in range(i + 1, n):
                    s -= Lp[j, i] * T[j, c]
                T[i, c] = s / Lp[i, i]
    else:
        for i in range(n):
            T[i, i] = 1.0 / np.sqrt(P[i, i]) if (mode == DIAGONAL and P[i, i] > 0.0) else 1.0
    # P2 = T^T P T, q2 = T^T q
    for i in range(n):
        for j in range(n):
            s = 0.0
            for c in range(n):
                s += P[i, c] * T[c, j]
            S[i, j] = s
    for i in range(n):
        for j in range(n):
            s = 0.0
            for c in range(n):
                s += T[c, i] * S[c, j]
            P2[i, j] = s
    for i in range(n):
        for j in range(i + 1, n):
            avg = 0.5 * (P2[i, j] + P2[j, i])
            P2[i, j] = avg
            P2[j, i] = avg
        s = 0.0
        for c in range(n):
            s += T[c, i] * q[c]
        q2[i] = s
    # equality rows: A T, then orthonormalized
    for a in range(m):
        for j in range(n):
            s = 0.0
            for c in range(n):
                s += A[a, c] * T[c, j]
            A2[a, j] = s
        b2[a] = b[a]
    eq_ok = False
    if m > 0 and enabled:
        for a in range(m):
            for c in range(a + 1):
                s = 0.0
                for j in range(n):
                    s += A2[a, j] * A2[c, j]
                S[a, c] = s
                S[c, a] = s
        eq_ok = cholesky_lower(S, m, Le)
        if not eq_ok:
            for a in range(m):
                for c in range(m):
                    Le[a, c] = 0.0
                nrm = np.sqrt(S[a, a])
                Le[a, a] = nrm if nrm > 0.0 else 1.0
        # A2 <- Le^-1 A2, b2 <- Le^-1 b2 (forward substitution, row by row)
        for a in range(m):
            for c in range(a):
                f = Le[a, c]
                if f != 0.0:
                    for j in range(n):
                        A2[a, j] -= f * A2[c, j]
                    b2[a] -= f * b2[c]
            inv = 1.0 / Le[a, a]
            for j in range(n):
                A2[a, j] *= inv
            b2[a] *= inv
    else:
        for a in range(m):
            for c in range(m):
                Le[a, c] = 1.0 if a == c else 0.0
    # inequality rows: G T (and the bound rows in Cholesky mode), unit norm
    k2 = k
    for g in range(k):
        for j in range(n):
            s = 0.0
            for c in range(n):
                s += G[g, c] * T[c, j]
            G2[g, j] = s
        h2[g] = h[g]
    if mode == CHOLESKY:
        for i in range(n):
            lbx[i] = -np.inf
            ubx[i] = np.inf
        for i in range(n):
            if np.isfinite(ub[i]):
                for j in range(n):
                    G2[k2, j] = T[i, j]
                h2[k2] = ub[i]
                k2 += 1
        for i in range(n):
            if np.isfinite(lb[i]):
                for j in range(n):
                    G2[k2, j] = -T[i, j]
                h2[k2] = -lb[i]
                k2 += 1
    else:
        for i in range(n):
            lbx[i] = lb[i] / T[i, i]
            ubx[i] = ub[i] / T[i, i]
    for g in range(k2):
        s = 0.0
        for j in range(n):
            s += G2[g, j] * G2[g, j]
        nrm = np.sqrt(s)
        f = 1.0 / nrm if (enabled and nrm > 0.0) else 1.0
        rs[g] = f
        for j in range(n):
            G2[g, j] *= f
        h2[g] *= f
    return mode, k2, eq_ok


@njit(cache=True)
def match_rows(
    G: NDArray[np.float64], k: int, G_prev: NDArray[np.float64], k_prev: int,
    z_prev: NDArray[np.float64], used: NDArray[np.bool_], z: NDArray[np.float64],
) -> None:
    """``z[i]``: the multiplier of the previous tick's row nearest to row ``i`` of ``G``.

    Nearest in coefficients, relative distance below 0.5, each previous row used once; 0 if none.
    Obstacle rows come and go and shift position from tick to tick, and the row nearest in ``G``
    is the same (obstacle, link) pair a control period later.
    """
    n = G.shape[1]
    for j in range(k_prev):
        used[j] = False
    for i in range(k):
        norm = 0.0
        for c in range(n):
            norm += G[i, c] * G[i, c]
        best, best_j = 0.25 * norm, -1
        for j in range(k_prev):
            if used[j]:
                continue
            dist = 0.0
            for c in range(n):
                diff = G[i, c] - G_prev[j, c]
                dist += diff * diff
            if dist < best:
                best, best_j = dist, j
        if best_j >= 0:
            used[best_j] = True
            z[i] = z_prev[best_j]
        else:
            z[i] = 0.0


@njit(cache=True)
def to_chi(
    mode: int, n: int, m: int, k: int, T: NDArray[np.float64], Lp: NDArray[np.float64],
    Le: NDArray[np.float64], eq_ok: bool, rs: NDArray[np.float64], ub: NDArray[np.float64],
    lb: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64], y_valid: bool,
    z: NDArray[np.float64], z_box: NDArray[np.float64], chi: NDArray[np.float64],
) -> None:
    """The transformed state ``chi' = [x'; mu_e'; mu_i']`` of a primal-dual point in qpsolvers'
    convention (``y`` for equalities, ``z >= 0`` for ``G``, ``z_box``).

    ``x = T x'``; ``y = Le^-T y'`` and ``mu_e' = -y'``; ``z = rs z'``; in Cholesky mode the bound
    rows take ``z_box^+`` (upper) and ``z_box^-`` (lower). ``Lp`` holds ``L`` (Cholesky mode).
    """
    if mode == CHOLESKY:
        # x' = T^-1 x = L^T x
        for i in range(n):
            s = 0.0
            for j in range(i, n):
                s += Lp[j, i] * x[j]
            chi[i] = s
    else:
        for i in range(n):
            chi[i] = x[i] / T[i, i]
    for a in range(m):
        if not y_valid:
            chi[n + a] = 0.0
            continue
        s = 0.0
        if eq_ok:
            for c in range(a, m):
                s += Le[c, a] * y[c]
        else:
            s = Le[a, a] * y[a]
        chi[n + a] = -s
    for g in range(k):
        chi[n + m + g] = z[g] / rs[g]
    if mode == CHOLESKY:
        g = k
        for i in range(n):
            if np.isfinite(ub[i]):
                chi[n + m + g] = max(z_box[i], 0.0) / rs[g]
                g += 1
        for i in range(n):
            if np.isfinite(lb[i]):
                chi[n + m + g] = max(-z_box[i], 0.0) / rs[g]
                g += 1


@njit(cache=True)
def from_chi(
    mode: int, n: int, m: int, k: int, T: NDArray[np.float64], Le: NDArray[np.float64],
    eq_ok: bool, rs: NDArray[np.float64], ub: NDArray[np.float64], lb: NDArray[np.float64],
    P2: NDArray[np.float64], q2: NDArray[np.float64], A2: NDArray[np.float64],
    G2: NDArray[np.float64], k2: int, chi: NDArray[np.float64],
    x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64],
    z_box: NDArray[np.float64], tmp: NDArray[np.float64],
) -> None:
    """The original problem's ``(x, y, z, z_box)`` (qpsolvers' convention) from ``chi'``.

    Outside Cholesky mode ``z_box' = -(P2 x' + q2 - A2^T mu_e' + G2^T mu_i')`` (the box normal
    component), mapped back by ``z_box = T^-T z_box'``.
    """
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += T[i, j] * chi[j]
        x[i] = s
    # y = Le^-T y', y' = -mu_e'
    for a in range(m):
        tmp[a] = -chi[n + a]
    for a in range(m - 1, -1, -1):
        s = tmp[a]
        if eq_ok:
            for c in range(a + 1, m):
                s -= Le[c, a] * y[c]
        y[a] = s / Le[a, a]
    for g in range(k):
        z[g] = rs[g] * chi[n + m + g]
    if mode == CHOLESKY:
        for i in range(n):
            z_box[i] = 0.0
        g = k
        for i in range(n):
            if np.isfinite(ub[i]):
                z_box[i] += rs[g] * chi[n + m + g]
                g += 1
        for i in range(n):
            if np.isfinite(lb[i]):
                z_box[i] -= rs[g] * chi[n + m + g]
                g += 1
    else:
        for i in range(n):
            s = q2[i]
            for j in range(n):
                s += P2[i, j] * chi[j]
            for a in range(m):
                s -= A2[a, i] * chi[n + a]
            for g in range(k2):
                s += G2[g, i] * chi[n + m + g]
            z_box[i] = -s / T[i, i]


# -- the network in continuous time --------------------------------------------------------------
@njit(cache=True)
def network_rhs(
    P: NDArray[np.float64], q: NDArray[np.float64],
    A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    chi: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
    r: NDArray[np.float64], e: NDArray[np.float64], out: NDArray[np.float64],
) -> float:
    """Time-rescaled network (eq. 17 with ``tau = lambda t``): ``out = -(I + M^T) e(chi)``.

    Returns ``||e(chi)||_inf``.
    """
    emax, _ = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
    direction(P, A, m, G, k, e, out)
    N = q.shape[0] + m + k
    for i in range(N):
        out[i] = -out[i]
    return emax


@njit(cache=True)
def stiffness_bound(P: NDArray[np.float64], A: NDArray[np.float64], m: int,
                    G: NDArray[np.float64], k: int) -> float:
    """Upper bound on the spectral radius of the network's Jacobian (per unit of ``tau``):
    ``(1 + ||M||_2)^2`` with ``||M||_2 <= sqrt(||M||_1 ||M||_inf)``."""
    n = P.shape[0]
    n1 = 0.0
    ninf = 0.0
    for j in range(n):
        col = 0.0
        row = 0.0
        for i in range(n):
            col += abs(P[i, j])
            row += abs(P[j, i])
        for a in range(m):
            col += abs(A[a, j])
            row += abs(A[a, j])
        for g in range(k):
            col += abs(G[g, j])
            row += abs(G[g, j])
        n1 = max(n1, col)
        ninf = max(ninf, row)
    for a in range(m):
        s = 0.0
        for j in range(n):
            s += abs(A[a, j])
        n1 = max(n1, s)
        ninf = max(ninf, s)
    for g in range(k):
        s = 0.0
        for j in range(n):
            s += abs(G[g, j])
        n1 = max(n1, s)
        ninf = max(ninf, s)
    nm = np.sqrt(n1 * ninf)
    return (1.0 + nm) * (1.0 + nm)


# Dormand-Prince 5(4) tableau
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = (
    9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
)
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
# error weights: b - b_hat
_E1 = 71.0 / 57600.0
_E3 = -71.0 / 16695.0
_E4 = 71.0 / 1920.0
_E5 = -17253.0 / 339200.0
_E6 = 22.0 / 525.0
_E7 = -1.0 / 40.0


@njit(cache=True)
def integrate_dopri5(
    P: NDArray[np.float64], q: NDArray[np.float64],
    A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    chi: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
    work: NDArray[np.float64], span: float, rtol: float, atol: float, h0: float,
    max_steps: int,
) -> tuple[int, int, float, float, int]:
    """Integrate ``dchi/dtau = -(I + M^T) e(chi)`` over ``tau in [0, span]`` in place.

    Explicit adaptive Dormand-Prince 5(4) (RMS error against ``atol + rtol |chi|``, FSAL) for
    non-stiff ticks; ``work`` a (10, >= N) scratch array, ``h0`` the first trial step. Returns
    ``(accepted steps, rejected steps, ||e||_inf at the end, last accepted step, code)``.
    """
    N = q.shape[0] + m + k
    r = work[0]
    e = work[1]
    k1 = work[2]
    k2 = work[3]
    k3 = work[4]
    k4 = work[5]
    k5 = work[6]
    k6 = work[7]
    k7 = work[8]
    y = work[9]
    network_rhs(P, q, A, b, m, G, h, k, chi, lo, hi, r, e, k1)
    tau = 0.0
    step = min(h0, span) if h0 > 0.0 else min(0.05, span)
    accepted = 0
    rejected = 0
    last = step
    while tau < span:
        if accepted + rejected >= max_steps:
            emax, _ = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
            return accepted, rejected, emax, last, MAX_ITER
        hs = step
        final = False
        if tau + hs >= span:
            hs = span - tau
            final = True
        for i in range(N):
            y[i] = chi[i] + hs * _A21 * k1[i]
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k2)
        for i in range(N):
            y[i] = chi[i] + hs * (_A31 * k1[i] + _A32 * k2[i])
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k3)
        for i in range(N):
            y[i] = chi[i] + hs * (_A41 * k1[i] + _A42 * k2[i] + _A43 * k3[i])
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k4)
        for i in range(N):
            y[i] = chi[i] + hs * (_A51 * k1[i] + _A52 * k2[i] + _A53 * k3[i] + _A54 * k4[i])
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k5)
        for i in range(N):
            y[i] = chi[i] + hs * (
                _A61 * k1[i] + _A62 * k2[i] + _A63 * k3[i] + _A64 * k4[i] + _A65 * k5[i]
            )
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k6)
        for i in range(N):
            y[i] = chi[i] + hs * (
                _B1 * k1[i] + _B3 * k3[i] + _B4 * k4[i] + _B5 * k5[i] + _B6 * k6[i]
            )
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k7)
        err = 0.0
        for i in range(N):
            est = hs * (
                _E1 * k1[i] + _E3 * k3[i] + _E4 * k4[i] + _E5 * k5[i] + _E6 * k6[i] + _E7 * k7[i]
            )
            ratio = est / (atol + rtol * max(abs(chi[i]), abs(y[i])))
            err += ratio * ratio
        err = np.sqrt(err / N)
        if not np.isfinite(err):
            return accepted, rejected, np.inf, last, NOT_FINITE
        if err <= 1.0:
            tau = span if final else tau + hs
            for i in range(N):
                chi[i] = y[i]
                k1[i] = k7[i]
            accepted += 1
            if not final:
                last = hs
            step = hs * (5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** (-0.2))))
        else:
            rejected += 1
            step = hs * max(0.2, 0.9 * err ** (-0.2))
    emax, _ = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
    return accepted, rejected, emax, last, CONVERGED


@njit(cache=True)
def network_jacobian(
    Mat: NDArray[np.float64], N: int, chi: NDArray[np.float64], r: NDArray[np.float64],
    lo: NDArray[np.float64], hi: NDArray[np.float64], B: NDArray[np.float64],
    Jac: NDArray[np.float64],
) -> None:
    """``Jac = -(I + M^T)(I - D (I - M))``, the network's Jacobian where the projection pattern
    ``D = diag(lo < chi - r < hi)`` holds (``r = M chi + q_chi`` at ``chi``); ``B`` is scratch."""
    for i in range(N):
        v = chi[i] - r[i]
        free = lo[i] < v < hi[i]
        for j in range(N):
            B[i, j] = Mat[i, j] if free else (1.0 if i == j else 0.0)
    for i in range(N):
        for j in range(N):
            s = B[i, j]
            for c in range(N):
                s += Mat[c, i] * B[c, j]
            Jac[i, j] = -s


_RD = 1.0 / (2.0 + np.sqrt(2.0))
_RE32 = 6.0 + np.sqrt(2.0)


@njit(cache=True)
def integrate_rosenbrock(
    P: NDArray[np.float64], q: NDArray[np.float64],
    A: NDArray[np.float64], b: NDArray[np.float64], m: int,
    G: NDArray[np.float64], h: NDArray[np.float64], k: int,
    chi: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64],
    work: NDArray[np.float64], Mat: NDArray[np.float64], B: NDArray[np.float64],
    Jac: NDArray[np.float64], W: NDArray[np.float64], piv: NDArray[np.int64],
    span: float, rtol: float, atol: float, h0: float, max_steps: int,
) -> tuple[int, int, float, float, int]:
    """Integrate the network over ``tau in [0, span]`` with the L-stable Rosenbrock 2(3) pair of
    Shampine and Reichelt (MATLAB's ode23s) and the exact piecewise-constant Jacobian, for stiff
    ticks. ``work`` (8, >= N); ``Mat, B, Jac, W`` (>= N, >= N). Returns as
    :func:`integrate_dopri5`.
    """
    N = q.shape[0] + m + k
    r = work[0]
    e = work[1]
    f0 = work[2]
    k1 = work[3]
    k2 = work[4]
    k3 = work[5]
    y = work[6]
    f1 = work[7]
    fill_M(P, A, m, G, k, Mat)
    network_rhs(P, q, A, b, m, G, h, k, chi, lo, hi, r, e, f0)
    tau = 0.0
    step = min(h0, span) if h0 > 0.0 else min(1e-3, span)
    accepted = 0
    rejected = 0
    last = step
    jac_ok = False
    while tau < span:
        if accepted + rejected >= max_steps:
            emax, _ = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
            return accepted, rejected, emax, last, MAX_ITER
        if not jac_ok:
            residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
            network_jacobian(Mat, N, chi, r, lo, hi, B, Jac)
            jac_ok = True
        hs = step
        final = False
        if tau + hs >= span:
            hs = span - tau
            final = True
        for i in range(N):
            for j in range(N):
                W[i, j] = -hs * _RD * Jac[i, j]
            W[i, i] += 1.0
        if not lu_factor(W, N, piv):
            rejected += 1
            step = 0.5 * hs
            continue
        for i in range(N):
            k1[i] = f0[i]
        lu_solve(W, N, piv, k1)
        for i in range(N):
            y[i] = chi[i] + 0.5 * hs * k1[i]
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, f1)
        for i in range(N):
            k2[i] = f1[i] - k1[i]
        lu_solve(W, N, piv, k2)
        for i in range(N):
            k2[i] += k1[i]
            y[i] = chi[i] + hs * k2[i]
        network_rhs(P, q, A, b, m, G, h, k, y, lo, hi, r, e, k3)
        # k3 holds f2 = f(y_new) until overwritten below; keep it in e (free scratch) for FSAL
        for i in range(N):
            e[i] = k3[i]
            k3[i] = k3[i] - _RE32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - f0[i])
        lu_solve(W, N, piv, k3)
        err = 0.0
        for i in range(N):
            est = hs / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i])
            ratio = est / (atol + rtol * max(abs(chi[i]), abs(y[i])))
            err += ratio * ratio
        err = np.sqrt(err / N)
        if not np.isfinite(err):
            return accepted, rejected, np.inf, last, NOT_FINITE
        if err <= 1.0:
            tau = span if final else tau + hs
            for i in range(N):
                chi[i] = y[i]
                f0[i] = e[i]
            accepted += 1
            jac_ok = False
            if not final:
                last = hs
            step = hs * (5.0 if err == 0.0 else min(5.0, max(0.2, 0.8 * err ** (-1.0 / 3.0))))
        else:
            rejected += 1
            step = hs * max(0.2, 0.8 * err ** (-1.0 / 3.0))
    emax, _ = residual_map(P, q, A, b, m, G, h, k, chi, lo, hi, r, e)
    return accepted, rejected, emax, last, CONVERGED


# -- per-tick drivers (one compiled call per tick) ------------------------------------------
@njit(cache=True)
def store_state(n, m, k, G, out_x, out_y, out_z, out_zb, st_x, st_y, st_z, st_zb, st_G, istate):  # noqa: ANN001, ANN201, E501
    """Keep a tick's primal-dual point and its ``G`` rows as the next tick's warm start."""
    for i in range(n):
        st_x[i] = out_x[i]
        st_zb[i] = out_zb[i]
    for a in range(m):
        st_y[a] = out_y[a]
    for g in range(k):
        st_z[g] = out_z[g]
        for j in range(n):
            st_G[g, j] = G[g, j]
    istate[0] = 1
    istate[1] = m
    istate[2] = k


@njit(cache=True)
def solve_discrete(
    P, q, A, b, m, G, h, k, lb, ub, warm, precond, gamma, step, tol, max_iter, newton_every,
    varpi, st_x, st_y, st_z, st_zb, st_G, istate,
    P2, q2, A2, b2, G2, h2, lbx, ubx, T, Lp, Le, rs, S, chi, lo, hi, work, W, piv, used, ztmp,
    out_x, out_y, out_z, out_zb,
):  # pragma: no cover - argument list documented in LVIPDNNAdapter
    """One discrete tick: precondition, warm start, iterate, map back, keep the state.

    ``istate = [has state, m, k]`` of the stored ``st_*`` (qpsolvers-convention point of the
    last converged tick). Returns ``(updates, ||e||_inf, code, Newton trials, accepted, mode)``.
    """
    n = q.shape[0]
    mode, k2, eq_ok = precondition(
        P, q, A, b, m, G, h, k, lb, ub, precond, P2, q2, A2, b2, G2, h2, lbx, ubx, T, Lp, Le, rs, S
    )
    N = n + m + k2
    # a tick with another equality count is another kind of problem (the relaxed one of the
    # infeasibility policy, say): its multipliers are no guide, start cold
    warm_started = warm and istate[0] == 1 and istate[1] == m
    if warm_started:
        match_rows(G, k, st_G, istate[2], st_z, used, ztmp)
        to_chi(mode, n, m, k, T, Lp, Le, eq_ok, rs, ub, lb, st_x, st_y, True, ztmp, st_zb, chi)
    else:
        for i in range(N):
            chi[i] = 0.0
    box_bounds(lbx, ubx, n, m, k2, varpi, lo, hi)
    it, emax, code, trials, acc = projection_contraction(
        P2, q2, A2, b2, m, G2, h2, k2, chi, lo, hi, work, W, piv, gamma, step, tol, max_iter,
        newton_every, warm_started,
    )
    from_chi(mode, n, m, k, T, Le, eq_ok, rs, ub, lb, P2, q2, A2, G2, k2, chi, out_x, out_y,
             out_z, out_zb, ztmp)
    if code == CONVERGED:
        for i in range(n):
            if not np.isfinite(out_x[i]):
                code = NOT_FINITE
    if code == CONVERGED:
        store_state(n, m, k, G, out_x, out_y, out_z, out_zb, st_x, st_y, st_z, st_zb, st_G, istate)
    else:
        istate[0] = 0
    return it, emax, code, trials, acc, mode


@njit(cache=True)
def solve_continuous(
    P, q, A, b, m, G, h, k, lb, ub, warm, varpi, span, rtol, atol, max_steps, integrator,
    stiff_limit, st_x, st_y, st_z, st_zb, st_G, istate, hstate,
    P2, q2, A2, b2, G2, h2, lbx, ubx, T, Lp, Le, rs, S, chi, lo, hi, work, W, piv, used, ztmp,
    Mat, B, Jac, out_x, out_y, out_z, out_zb,
):  # pragma: no cover - argument list documented in LVIPDNNAdapter
    """One continuous tick: the network on the raw QP, integrated over ``span = lambda dt``
    from the previous tick's state. ``integrator``: 0 auto (explicit unless
    ``span * stiffness_bound > stiff_limit``), 1 Dormand-Prince, 2 Rosenbrock. ``hstate`` holds
    the last accepted step of each integrator. Returns ``(accepted, rejected, ||e||_inf, code,
    integrator used)``.
    """
    n = q.shape[0]
    precondition(P, q, A, b, m, G, h, k, lb, ub, False, P2, q2, A2, b2, G2, h2, lbx, ubx, T, Lp,
                 Le, rs, S)
    N = n + m + k
    if warm and istate[0] == 1:
        match_rows(G, k, st_G, istate[2], st_z, used, ztmp)
        to_chi(0, n, m, k, T, Lp, Le, False, rs, ub, lb, st_x, st_y, istate[1] == m, ztmp, st_zb,
               chi)
    else:
        for i in range(N):
            chi[i] = 0.0
    box_bounds(lbx, ubx, n, m, k, varpi, lo, hi)
    which = integrator
    if which == 0:
        which = 1 if span * stiffness_bound(P2, A2, m, G2, k) <= stiff_limit else 2
    if which == 1:
        acc, rej, emax, last, code = integrate_dopri5(
            P2, q2, A2, b2, m, G2, h2, k, chi, lo, hi, work, span, rtol, atol, hstate[0], max_steps
        )
        hstate[0] = last
    else:
        acc, rej, emax, last, code = integrate_rosenbrock(
            P2, q2, A2, b2, m, G2, h2, k, chi, lo, hi, work, Mat, B, Jac, W, piv, span, rtol, atol,
            hstate[1], max_steps,
        )
        hstate[1] = last
    from_chi(0, n, m, k, T, Le, False, rs, ub, lb, P2, q2, A2, G2, k, chi, out_x, out_y, out_z,
             out_zb, ztmp)
    finite = code != NOT_FINITE
    for i in range(N):
        if not np.isfinite(chi[i]):
            finite = False
    if finite:
        store_state(n, m, k, G, out_x, out_y, out_z, out_zb, st_x, st_y, st_z, st_zb, st_G, istate)
    else:
        istate[0] = 0
        code = NOT_FINITE
    return acc, rej, emax, code, which
