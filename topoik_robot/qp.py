"""The small dense QP of the full-space refinement.

    minimize    1/2 x^T H x + f^T x
    subject to  lo <= x <= hi,   A x >= b

``H`` (n, n) symmetric positive definite, ``f`` (n,), ``lo``/``hi`` (n,), ``A`` (m, n),
``b`` (m,). A refinement step has n = nv (56 for the humanoid) and a few dozen rows. DAQP
(a dense dual active-set solver with simple-bound support, as mink uses; wheels for every
platform, no dependencies) solves it in about 100 us. A hand-written active set on the
Cholesky factor was tried and was slower in Python: the rows of a box resting on the
floor are nearly dependent and keep it cycling.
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
