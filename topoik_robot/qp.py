"""The small dense quadratic programs: the latent step's KKT system and the refinement QP.

:func:`solve_kkt` solves eq. 13 of the paper (an energy in normal-equation form under
equality constraints). :func:`solve_qp` solves the full-space refinement's step:

    minimize    1/2 x^T H x + f^T x
    subject to  lo <= x <= hi,   A x >= b

``H`` (n, n) symmetric positive definite, ``f`` (n,), ``lo``/``hi`` (n,), ``A`` (m, n),
``b`` (m,). A refinement step has n = nv (56 for the humanoid) and a few dozen rows. DAQP
(a dense dual active-set solver with simple-bound support, as mink uses; wheels for every
platform, no dependencies) solves it; a hand-written active set on the Cholesky factor
keeps cycling here, as the rows of a box resting on the floor are nearly dependent.
"""

from __future__ import annotations

import daqp
import numpy as np
from scipy.linalg import lapack

_INF = 1e30  # DAQP's "no bound"


def solve_qp(h: np.ndarray, f: np.ndarray, lo: np.ndarray, hi: np.ndarray, a: np.ndarray,
             b: np.ndarray, *, tol: float = 1e-9) -> tuple[np.ndarray, bool]:
    """The minimizer x (n,) and whether the rows of A had to be softened (infeasible hard
    problem: they are then violated as little as possible)."""
    # Many steps touch no inequality: the unconstrained minimizer (one Cholesky solve) is
    # then the solution, and DAQP is asked only when it violates something.
    factor, info = lapack.dpotrf(h)
    if info == 0:
        x = -lapack.dpotrs(factor, f)[0]
        if ((x >= lo - tol) & (x <= hi + tol)).all() and (b.size == 0 or (a @ x >= b - tol).all()):
            return x, False
    bu = np.concatenate([np.minimum(hi, _INF), np.full(b.size, _INF)])
    bl = np.concatenate([np.maximum(lo, -_INF), b])
    sense = np.zeros(bu.size, dtype=np.int32)
    x, _, flag, _ = daqp.solve(h, f, a, bu, bl, sense)
    if flag == 1:
        return np.asarray(x), False
    # Infeasible (e.g. a deep penetration the trust region cannot undo in one step): the
    # rows of A become soft constraints, violated as little as possible.
    sense[f.size:] = 8
    x, _, flag, _ = daqp.solve(h, f, a, bu, bl, sense)
    x = np.asarray(x)
    return (x if np.isfinite(x).all() else np.zeros(f.size)), True


def solve_kkt(q: np.ndarray, g: np.ndarray, h_mat: np.ndarray, h: np.ndarray,
              ridge: float = 1e-9, damping: float = 1e-6) -> tuple[np.ndarray, int, bool]:
    """Minimize ||M dl - b||^2 subject to H dl = h: the KKT system of eq. 13.

    The energy is given by its normal equations, ``q`` = M^T M (u, u) and ``g`` = M^T b
    (u,); H is (c, u). Solved by the Schur complement: with Q = M^T M + ridge I,
    ``S lambda = H Q^-1 g - h``, S = H Q^-1 H^T, and ``dl = Q^-1 (g - H^T lambda)``, the
    same solution as the full (u + c) system for a fraction of the work. Q and S are
    symmetric positive definite in the usual case and are factored by Cholesky. When S is
    singular (redundant, conflicting or unreachable targets) it is damped,
    ``(S + damping * trace(S) / c * I) lambda = ...``: the step then meets the constraints
    as closely as the energy allows (closest feasible posture) instead of raising or
    returning NaN. Returns (dl, numerical rank of H, fallback used).
    """
    u = q.shape[0]
    q = q.copy()  # the caller may solve again with more constraints (joint limits)
    q.flat[:: u + 1] += ridge
    c = h_mat.shape[0]
    sol = _solve_spd(q, np.concatenate((g[:, None], h_mat.T), axis=1))
    y0, y = sol[:, 0], sol[:, 1:]
    if c == 0:
        return y0, 0, False
    schur = h_mat @ y  # symmetric up to rounding; Cholesky reads one triangle
    rhs = h_mat @ y0 - h
    factor, info = lapack.dpotrf(schur)
    if info == 0:  # the usual case: H has full row rank, S is well conditioned
        pivots = factor.diagonal()
        if pivots.min() ** 2 >= 1e-6 * pivots.max() ** 2:
            return y0 - y @ lapack.dpotrs(factor, rhs)[0], c, False
    schur = 0.5 * (schur + schur.T)
    evals = np.linalg.eigvalsh(schur)
    top = max(float(evals[-1]), 1e-300)
    rank = int(np.sum(evals > 1e-8 * top))
    schur.flat[:: c + 1] += damping * float(np.trace(schur)) / c
    lam = np.linalg.solve(schur, rhs)
    return y0 - y @ lam, rank, True


def _solve_spd(a: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``a^-1 rhs`` for a symmetric matrix a (n, n) and rhs (n, r): Cholesky when a is
    positive definite, else LU (e.g. all weights zero).

    LAPACK's potrf/potrs directly: for these small systems scipy's cho_factor/cho_solve
    checks and numpy's LU cost more than the factorization itself.
    """
    factor, info = lapack.dpotrf(a)
    if info != 0:
        return np.linalg.solve(a, rhs)
    return lapack.dpotrs(factor, rhs)[0]
