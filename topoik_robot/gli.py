"""Gauss linking integral (GLI) of polygon curves: exact, vectorized, with derivatives.

One module on purpose: the segment-pair kernel, its reverse-mode derivative and
:class:`GLIPlan`, which lays out the index tables both run on, are one computation.

Paper (Ho et al. 2013) section 4.2, eq. 1::

    GLI(g1, g2) = 1/(4 pi) * int_g1 int_g2  (dg1 x dg2) . (g1 - g2) / |g1 - g2|^3

For two straight segments 1 = r1->r2 and 2 = r3->r4 the double integral has the closed
form of Klenin & Langowski (2000), with rij = rj - ri::

    n1 = unit(r13 x r14), n2 = unit(r14 x r24), n3 = unit(r24 x r23), n4 = unit(r23 x r13)
    Omega = [asin(n1.n2) + asin(n2.n3) + asin(n3.n4) + asin(n4.n1)] * sign((r34 x r12) . r13)
    GLI = Omega / (4 pi)

and the GLI of two polylines is the sum over all segment pairs.

How it is computed
------------------
``Omega`` is the signed solid angle under which the parallelogram
``{x2 - x1 : x1 on segment 1, x2 on segment 2}``, with vertices ``a = r13, b = r14,
c = r24, d = r23``, is seen from the origin. This module evaluates that same solid angle
with the triangle formula of Van Oosterom & Strackee (1983), splitting the parallelogram
along its diagonal ``a-c`` into the triangles ``(a, b, c)`` and ``(a, c, d)``::

    T  = (r34 x r12) . r13 = e1 . m2 + e2 . m1       (e = segment vector, m = r_start x r_end)
    D1 = |a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|
    D2 = |a||c||d| + (a.c)|d| + (a.d)|c| + (c.d)|a|
    Omega / 2 = sign(T) * [atan2(|T|, D1) + atan2(|T|, D2)]
              = sign(T) * atan2(|T| |D1 + D2|, D1 D2 - T^2)

The last line is exact because both half angles lie in [0, pi] and add up to less than
pi (a planar convex polygon off the origin subtends less than a hemisphere), so
``D1 + D2 >= 0`` (the ``| |`` only removes rounding noise). One ``atan2`` per segment
pair, no normalisation, no ``asin`` near +-1. It agrees with the literal
Klenin-Langowski expression (kept as :func:`_segment_pair_gli_kl` for cross-checks) to
~1e-13, and is better behaved than it on degenerate pairs (see below).

The per-segment-pair work is kept scalar (numpy call overhead dominates at this size):
the norms ``|a|..|d|`` come from the distinct vertex differences ("cells") of each curve
pair, each shared by up to 4 segment pairs; the dot products follow by polarization from
squared norms only (``b - a = e2``, ``d - a = c - b = -e1``, ``c - d = e2`` and
``a.c = (|b|^2 + |d|^2 - |e1|^2 - |e2|^2) / 2``); ``T`` is the reciprocal product of the
segments' Pluecker coordinates (one small ``e_i . m_j`` matrix product per pose). All
linear steps are fixed small matrices. The derivative is the exact reverse-mode chain rule
through the same steps (no differences): per-pair scalars are accumulated onto cells and
(curve pair, segment) slots, then scattered onto the points. Arrays are batch-last, so a
batch of poses costs the same number of numpy calls as one pose.

Sign convention (that of eq. 1 as written above): segment ``(0,0,0)->(1,0,0)`` against
``(0.3,-0.5,0.4)->(0.6,0.7,0.2)`` gives ``-0.268674``. Two closed curves with linking
number +1 in the right-handed sense give +1, e.g. curve 1 the unit square in the xy plane
run counter-clockwise seen from +z, and curve 2 a loop that rises (+z) through the square's
interior and comes back down outside it. The mirror image of such a link, or reversing
one of the curves, gives -1. The GLI is symmetric: GLI(a, b) == GLI(b, a).

Degenerate pairs contribute exactly 0: coplanar (and colinear) segments, i.e. ``|T|``
below a bound of its rounding error (``64 eps max|difference|^3``), segments that touch
(an exactly zero vertex difference) and zero-length segments. The derivative is the
true one wherever the value is differentiable, including coplanar pairs that neither
cross nor touch (value 0, gradient not); it is 0 for coplanar pairs that cross or touch,
where the GLI jumps. It is never NaN. Segment pairs of a :class:`GLIPlan` that share a
point index (touching by construction) are dropped when the plan is built: they are
identically 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal, overload

import numpy as np

from ._cache import memoize
from .errors import PoseError

__all__ = ["GLIPlan", "gli", "gli_vector", "segment_pair_gli"]

_SCALE = 1.0 / (2.0 * math.pi)  # GLI = _SCALE * sign(T) * atan2(...)
#: |T| <= _TOL_T * max(|difference|)^3 counts as coplanar: T is then rounding noise
_TOL_T = 64.0 * np.finfo(np.float64).eps
#: a coplanar pair is differentiable only if D1, D2 exceed this times their |.||.||.|
_TOL_D = 1e-12
_TINY = 1e-150
_EXT = np.array([0, 1, 2, 0, 1])  # x, y, z, x, y: cross products from two shifted views


def _cross5(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product over axis 0 of arrays whose axis 0 holds (x, y, z, x, y)."""
    return u[1:4] * v[2:5] - u[2:5] * v[1:4]


# --------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------


def _as_float(x: Any, what: str) -> np.ndarray:
    if isinstance(x, np.ndarray) and x.dtype == np.float64:
        return x
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise PoseError(f"{what}: not a numeric array ({exc})") from None


def _check_finite(a: np.ndarray, what: str) -> None:
    if not np.isfinite(a).all():
        raise PoseError(f"{what}: contains non-finite values (NaN or inf)")


def _check_curves(curves: Any, what: str) -> list[tuple[int, ...]]:
    if isinstance(curves, (str, bytes)) or (isinstance(curves, np.ndarray) and curves.ndim < 2
                                            and curves.dtype != object):
        raise PoseError(f"{what}: expected a sequence of curves (sequences of point indices)")
    try:
        curves = list(curves)
    except TypeError:
        raise PoseError(f"{what}: expected a sequence of curves, got {type(curves).__name__}") \
            from None
    out = []
    for k, c in enumerate(curves):
        try:
            arr = np.asarray(c)
        except (TypeError, ValueError):
            raise PoseError(f"{what}[{k}]: not a sequence of point indices") from None
        if arr.ndim != 1:
            raise PoseError(f"{what}[{k}]: expected a 1-D sequence of point indices, "
                            f"got shape {arr.shape}")
        if arr.size < 2:
            raise PoseError(f"{what}[{k}]: a curve needs at least 2 vertices, got {arr.size}")
        if arr.dtype.kind not in "iu":
            raise PoseError(f"{what}[{k}]: point indices must be integers, got {arr.dtype}")
        if (arr < 0).any():
            raise PoseError(f"{what}[{k}]: point index out of range: {int(arr.min())} < 0")
        out.append(tuple(int(i) for i in arr))
    return out


# --------------------------------------------------------------------------------------
# plans
# --------------------------------------------------------------------------------------


# Fixed linear maps of the per-segment-pair scalars. Inputs X8 = (s_a, s_b, s_c, s_d,
# L1, L2, z_ij, z_ji) with s = |cell|^2, L = |segment|^2, z_ij = e_i . m_j; outputs
# (a.b, a.c | a.c, a.d | b.c, c.d, T): the dot products of the triangles (a, b, c) and
# (a, c, d) by polarization (b - a = e2, c - b = -e1, d - a = -e1, c - d = e2, and
# a.c = (|b|^2 + |d|^2 - |e1|^2 - |e2|^2) / 2), and T = e1.m2 + e2.m1.
_M_DOTS = np.array([
    [1, 1, 0, 0, 0, -1, 0, 0],   # a.b = (s_a + s_b - L2) / 2
    [0, 1, 0, 1, -1, -1, 0, 0],  # a.c = (s_b + s_d - L1 - L2) / 2
    [0, 1, 0, 1, -1, -1, 0, 0],  # a.c
    [1, 0, 0, 1, -1, 0, 0, 0],   # a.d = (s_a + s_d - L1) / 2
    [0, 1, 1, 0, -1, 0, 0, 0],   # b.c = (s_b + s_c - L1) / 2
    [0, 0, 1, 1, 0, -1, 0, 0],   # c.d = (s_c + s_d - L2) / 2
], dtype=np.float64) * 0.5
_M_LIN = np.vstack([_M_DOTS, [0, 0, 0, 0, 0, 0, 1, 1]])  # (7, 8)
# Adjoint: twice d/d(s_a, s_b, s_c, s_d, L1, L2) from (via-norm terms gn (6) | via-dot
# terms u6 (6)); the norms block N6 = (|c|, |d| | |b|, |c| | |a|, |a|).
_M_NORM = np.zeros((6, 6))
for _col, _cell in enumerate((2, 3, 1, 2, 0, 0)):
    _M_NORM[_cell, _col] = 1.0
_M_ADJ = np.hstack([_M_NORM, 2.0 * _M_DOTS[:, :6].T])  # (6, 12)
del _col, _cell


class GLIPlan:
    """Precomputed index arrays for many curve-pair GLIs over one array of points.

    ``GLIPlan(curves_a)`` plans every pair (i, j), i < j, of ``curves_a`` in lexicographic
    order; ``GLIPlan(curves_a, curves_b)`` every (a_i, b_j) in row-major order (i over
    curves_a). Each curve is a sequence of (at least 2) indices into a points array of
    shape (..., P, 3) with P >= :attr:`n_points`.

    Attributes: ``pairs`` (list of (i, j)), ``n_pairs``, ``n_points`` (max index + 1),
    ``n_segment_pairs`` (segment pairs evaluated; pairs sharing a point are dropped).
    """

    #: batches are processed in chunks of this many poses (keeps temporaries in cache)
    chunk = 32

    def __init__(self, curves_a: Sequence[Sequence[int]],
                 curves_b: Sequence[Sequence[int]] | None = None) -> None:
        ca = _check_curves(curves_a, "GLIPlan: curves_a")
        self_pairs = curves_b is None
        if self_pairs:
            cb = ca
            pairs = [(i, j) for i in range(len(ca)) for j in range(i + 1, len(ca))]
        else:
            cb = _check_curves(curves_b, "GLIPlan: curves_b")
            pairs = [(i, j) for i in range(len(ca)) for j in range(len(cb))]
        self.curves_a: tuple[tuple[int, ...], ...] = tuple(ca)
        self.curves_b: tuple[tuple[int, ...], ...] | None = None if self_pairs else tuple(cb)
        self.pairs: list[tuple[int, int]] = pairs
        self.n_pairs: int = len(pairs)
        used = [i for c in ca for i in c] + ([] if self_pairs else [i for c in cb for i in c])
        self.n_points: int = max(used) + 1 if used else 0
        self._ref = used[0] if used else 0  # coordinates are taken relative to this point

        # segments: those of curves_a, then (if given) those of curves_b
        seg_all: list[tuple[int, int]] = []
        first_a, first_b = [], []
        for c in ca:
            first_a.append(len(seg_all))
            seg_all.extend((c[s], c[s + 1]) for s in range(len(c) - 1))
        if self_pairs:
            first_b = first_a
        else:
            for c in cb:
                first_b.append(len(seg_all))
                seg_all.extend((c[s], c[s + 1]) for s in range(len(c) - 1))
        n_seg = len(seg_all)

        cells: dict[tuple[int, int, int], int] = {}  # (pair, p, q) -> cell r_q - r_p
        slots: dict[tuple[int, int], int] = {}  # (pair, segment) -> slot
        cell_rows, slot_rows, seg_rows, owner = [], [], [], []
        for k, (i, j) in enumerate(pairs):
            u, v = ca[i], cb[j]
            for s in range(len(u) - 1):
                for t in range(len(v) - 1):
                    a0, a1, b0, b1 = u[s], u[s + 1], v[t], v[t + 1]
                    if len({a0, a1, b0, b1}) < 4:
                        continue  # shares a point, or a zero-length segment: identically 0
                    gi, gj = first_a[i] + s, first_b[j] + t
                    # cells a = r3 - r1, b = r4 - r1, c = r4 - r2, d = r3 - r2
                    cell_rows.append([cells.setdefault((k, p, q), len(cells))
                                      for p, q in ((a0, b0), (a0, b1), (a1, b1), (a1, b0))])
                    slot_rows.append([slots.setdefault((k, gi), len(slots)),
                                      slots.setdefault((k, gj), len(slots))])
                    seg_rows.append([gi, gj])
                    owner.append(k)
        n_sp, n_cell, n_slot = len(owner), len(cells), len(slots)
        self.n_segment_pairs: int = n_sp
        self._n_cell, self._n_slot, self._n_seg = n_cell, n_slot, n_seg
        c_a, c_b, c_c, c_d = np.array(cell_rows, dtype=np.intp).reshape(n_sp, 4).T
        sl_a, sl_b = np.array(slot_rows, dtype=np.intp).reshape(n_sp, 2).T
        seg_i, seg_j = np.array(seg_rows, dtype=np.intp).reshape(n_sp, 2).T
        owner_a = np.array(owner, dtype=np.intp)
        comps = np.arange(3)[:, None]

        # difference vectors: the cells U = r_q - r_p, then the segments e = r_end - r_start,
        # as flat indices (3 point + component) into the points
        key = np.array(list(cells), dtype=np.intp).reshape(n_cell, 3)
        cell_k, cell_p, cell_q = key.T
        seg = np.array(seg_all, dtype=np.intp).reshape(n_seg, 2)
        self._ci_q = 3 * np.concatenate([cell_q, seg[:, 1]])[None] + comps  # (3, n_vec)
        self._ci_p = 3 * np.concatenate([cell_p, seg[:, 0]])[None] + comps
        # segment starts and ends with components (x, y, z, x, y) for cross products
        self._si5 = 3 * seg[None, :, 0] + _EXT[:, None]  # (5, n_seg)
        self._ti5 = 3 * seg[None, :, 1] + _EXT[:, None]

        # per-pose scalar table [s = |U|^2, |e|^2 (n_vec) | n = |U|, |e| (n_vec) |
        #                        z = e_i . m_j (n_seg^2) | 1 / n (n_vec, jacobian only)]
        n_vec = n_cell + n_seg
        o_l, o_n, o_z, o_i = n_cell, n_vec, 2 * n_vec, 2 * n_vec + n_seg * n_seg
        n6c = np.stack([c_c, c_d, c_b, c_c, c_a, c_a])  # N6 = (n3 | n2 | n1)
        self._rows = np.stack([
            c_a, c_b, c_c, c_d, o_l + seg_i, o_l + seg_j,  # X8 (see _M_LIN)
            o_z + seg_i * n_seg + seg_j, o_z + seg_j * n_seg + seg_i,
            *(o_n + n6c),  # N6  8:14
            *(o_n + np.stack([c_a, c_a, c_a, c_a, c_b, c_c])),  # PA 14:20 } PA * PB =
            *(o_n + np.stack([c_b, c_c, c_c, c_d, c_c, c_d])),  # PB 20:26 } (n1n2|n1n3|n2n3)
            *(o_i + n6c),  # 1 / N6  26:32
        ]).reshape(32, n_sp)
        self._rows_value = self._rows[:26]
        sm = np.zeros((self.n_pairs, n_sp))
        sm[owner_a, np.arange(n_sp)] = _SCALE
        self._sum = sm  # (n_pairs, S): curve-pair sums, scale included

        # jacobian: bins [cells | slots] of twice d/d(s_a, s_b, s_c, s_d, L1, L2)
        self._fbins = np.stack([c_a, c_b, c_c, c_d, n_cell + sl_a, n_cell + sl_b])
        # partner sums (d GLI / d T) * [e5 | m] of the other segment into each slot; for
        # batches by bincount, for one pose as the product [e5 | m] @ W with
        # W (n_seg, 3 n_slot) = [dT at (partner, slot) | -dT there | dL at (own, slot)]
        part_seg = np.concatenate([seg_j, seg_i])  # (2S,)
        self._part_seg = part_seg
        self._pbins = (np.arange(8)[:, None] * n_slot
                       + np.concatenate([sl_a, sl_b])[None])  # (8, 2S)
        slot_key = np.array(list(slots), dtype=np.intp).reshape(n_slot, 2)
        slot_k, slot_seg = slot_key.T
        self._slot_seg = slot_seg
        wcol = np.concatenate([sl_a, sl_b])
        self._widx = np.concatenate([
            part_seg * (3 * n_slot) + wcol, part_seg * (3 * n_slot) + n_slot + wcol,
            slot_seg * (3 * n_slot) + 2 * n_slot + np.arange(n_slot)])
        self._slot_ts5 = np.concatenate([self._ti5[:, slot_seg], self._si5[:, slot_seg]],
                                        axis=1)  # (5, 2 n_slot): ends | starts
        # final scatter: [cells -> q | slots -> end | -cells -> p | -slots -> start |
        #                 cross terms -> start | -> end]
        start, end = seg[slot_seg, 0], seg[slot_seg, 1]
        self._jpts = np.concatenate([cell_q, end, cell_p, start, start, end])
        self._jown = np.concatenate([cell_k, slot_k, cell_k, slot_k, slot_k, slot_k])
        self._jac_index: dict[int, np.ndarray] = {}
        self._bidx: dict[tuple[str, int], np.ndarray] = {}

    def __repr__(self) -> str:
        return (f"GLIPlan(n_pairs={self.n_pairs}, n_points={self.n_points}, "
                f"n_segment_pairs={self.n_segment_pairs})")

    # ------------------------------------------------------------------ internals
    def _check(self, points: Any) -> np.ndarray:
        pts = _as_float(points, "GLIPlan: points")
        if pts.ndim < 2 or pts.shape[-1] != 3:
            raise PoseError(f"GLIPlan: points must have shape (..., P, 3), got {pts.shape}")
        if pts.shape[-2] < self.n_points:
            raise PoseError(f"GLIPlan: point index out of range: the curves use point "
                            f"{self.n_points - 1}, points has only {pts.shape[-2]} points")
        _check_finite(pts, "GLIPlan: points")
        return pts

    def _batched(self, name: str, base: np.ndarray, nb: int) -> np.ndarray:
        """Flat indices ``base * nb + b`` for batch-last arrays (cached per batch size)."""
        key = (name, nb)
        idx = self._bidx.get(key)
        if idx is None:
            if len(self._bidx) > 16:
                self._bidx.clear()
            idx = self._bidx[key] = (base[..., None] * nb + np.arange(nb)).ravel()
        return idx

    def _jindex(self, n_pts: int) -> np.ndarray:
        idx = self._jac_index.get(n_pts)
        if idx is None:
            idx = ((self._jown * n_pts + self._jpts) * 3)[None] + np.arange(3)[:, None]
            self._jac_index[n_pts] = idx
        return idx

    @overload
    def _core(self, pts: np.ndarray, grad: Literal[True]) -> tuple[np.ndarray, np.ndarray]: ...

    @overload
    def _core(self, pts: np.ndarray, grad: Literal[False]) -> tuple[np.ndarray, None]: ...

    def _core(self, pts: np.ndarray, grad: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Batch-last core: pts (B, P, 3) -> values (n_pairs, B), jac (n_pairs, P, 3, B)."""
        nb, n_pts = pts.shape[0], pts.shape[1]
        q = (pts - pts[:, self._ref, None]).reshape(nb, -1).T  # (3P, B); translation inv.
        if nb > 1:
            q = np.ascontiguousarray(q)
        u = q.take(self._ci_q, axis=0) - q.take(self._ci_p, axis=0)  # (3, n_vec, B)
        s = np.einsum("cnb,cnb->nb", u, u)
        n = np.sqrt(s)
        nc = self._n_cell
        e = u[:, nc:]  # segments (3, n_seg, B)
        st5 = q.take(self._si5, axis=0)  # (5, n_seg, B)
        en5 = q.take(self._ti5, axis=0)
        mo = _cross5(st5, en5)  # Pluecker moments r_start x r_end
        if nb == 1:
            z = (e[:, :, 0].T @ mo[:, :, 0]).reshape(-1, 1)  # e_i . m_j
        else:
            z = np.einsum("cib,cjb->ijb", e, mo).reshape(-1, nb)
        if grad:
            tab = np.concatenate([s, n, z, 1.0 / np.maximum(n, _TINY)], axis=0)
            r = tab.take(self._rows, axis=0)  # (32, S, B)
        else:
            r = np.concatenate([s, n, z], axis=0).take(self._rows_value, axis=0)  # (26, S, B)

        lin = (_M_LIN @ r[0:8].reshape(8, -1)).reshape((7,) + r.shape[1:])
        dots, t = lin[0:6], lin[6]  # (a.b, a.c | a.c, a.d | b.c, c.d), T
        n6 = r[8:14]
        pd = r[14:20] * r[20:26] + dots  # (n1n2 + a.b, ... ) = d D / d (n3 | n2 | n1)
        dn = dots * n6
        d = pd[0:2] * n6[0:2] + dn[2:4] + dn[4:6]  # D1, D2  (2, S, B)
        d1, d2 = d[0], d[1]
        t2 = t * t
        f = np.arctan2(t * np.abs(d1 + d2), d1 * d2 - t2)  # = sign(T) atan2(|T| |.|, .)
        # degenerate pairs: coplanar within rounding (|T| below a bound of its rounding
        # error), or touching (an exactly zero vertex difference): contribute 0
        at = np.abs(t)
        if nb == 1:
            thr = _TOL_T * float(n.max()) ** 3
            degenerate = float(at.min()) <= thr or not n.all()
        else:
            nmax = n.max(axis=0)
            thr = _TOL_T * (nmax * nmax * nmax)  # (B,)
            degenerate = bool((at.min(axis=0) <= thr).any()) or not n.all()
        if degenerate:
            zero = (at <= thr) | ((r[14] * r[20]) * (r[19] * r[25]) == 0.0)  # |a||b||c||d|
            t[zero] = 0.0
            t2[zero] = 0.0
            f[zero] = 0.0
        vals = self._sum @ f  # (n_pairs, B)
        if not grad:
            return vals, None

        # --- derivative: df = sum_k (D_k dT - T dD_k) / (T^2 + D_k^2)
        rr = d * d + t2
        if degenerate:  # no derivative where the GLI jumps (coplanar crossing / touching)
            p3 = (pd[0:2] - dots[0:2]) * n6[0:2]
            bad = zero & ((d1 <= _TOL_D * p3[0]) | (d2 <= _TOL_D * p3[1]))
            rr[:, bad] = np.inf
        ir = _SCALE / rr
        w = -t * ir  # d GLI / d D_k  (2, S, B)
        dr = d * ir
        wt = dr[0] + dr[1]  # d GLI / d T
        g12 = np.concatenate([pd * r[26:32], n6], axis=0)  # d D / d s (via n) | d D / d dots
        g12 *= np.concatenate([w] * 6, axis=0)
        g12 = g12.reshape(12, -1)
        f6 = _M_ADJ @ g12  # twice d GLI / d(s_a, s_b, s_c, s_d, L1, L2)  (6, S * B)
        nbin = nc + self._n_slot
        fsum = np.bincount(self._batched("f", self._fbins, nb), f6.ravel(),
                           minlength=nbin * nb).reshape(nbin, nb)
        gu = fsum[None, :nc] * u[:, :nc]  # d GLI / d cells  (3, n_cell, B)
        # partner sums over the segment pairs of each slot (curve pair, segment):
        # Gm = sum(dT e'), Ge = sum(dT m'), e', m' those of the other segment
        ns = self._n_slot
        e5 = en5 - st5
        if nb == 1:
            wm = np.zeros(self._n_seg * 3 * ns)
            nwt = -wt
            wm[self._widx] = np.concatenate([wt, wt, nwt, nwt, fsum[nc:]], axis=0).ravel()
            res = (np.concatenate([e5, mo], axis=0).reshape(8, -1)
                   @ wm.reshape(self._n_seg, 3 * ns))[:, :, None]  # (8, 3 ns, 1)
            gmm = res[0:5, 0:2 * ns]  # [g_m | -g_m]
            g_e = res[5:8, 0:ns] + res[0:3, 2 * ns:]
        else:
            feat = np.concatenate([e5, mo], axis=0).take(self._part_seg, axis=1)
            feat *= np.concatenate([wt, wt], axis=0)  # (8, 2S, B)
            res_p = np.bincount(self._batched("p", self._pbins, nb), feat.ravel(),
                                minlength=8 * ns * nb).reshape(8, ns, nb)
            gmm = np.concatenate([res_p[0:5], -res_p[0:5]], axis=1)
            g_e = res_p[5:8] + fsum[None, nc:] * e.take(self._slot_seg, axis=1)
        # e = r_end - r_start, m = r_start x r_end:
        #   d/d r_start = -g_e + r_end x g_m ; d/d r_end = g_e - r_start x g_m
        c = _cross5(q.take(self._slot_ts5, axis=0), gmm)
        x = np.concatenate([gu, g_e], axis=1)
        gw = np.concatenate([x, -x, c], axis=1)  # (3, 2 n_cell + 4 n_slot, B)
        size = self.n_pairs * n_pts * 3
        jac = np.bincount(self._batched(f"j{n_pts}", self._jindex(n_pts), nb), gw.ravel(),
                          minlength=size * nb)
        return vals, jac.reshape(self.n_pairs, n_pts, 3, nb)

    # ------------------------------------------------------------------ public
    def value(self, points: Any) -> np.ndarray:
        """GLI of every planned curve pair: points (..., P, 3) -> (..., n_pairs)."""
        pts = self._check(points)
        lead = pts.shape[:-2]
        flat = pts.reshape((-1,) + pts.shape[-2:])
        nb = flat.shape[0]
        if self.n_segment_pairs == 0 or nb == 0:
            return np.zeros(lead + (self.n_pairs,))
        if nb == 1:
            return self._core(flat, False)[0].reshape(lead + (self.n_pairs,))
        out = np.empty((nb, self.n_pairs))
        for i in range(0, nb, self.chunk):
            out[i:i + self.chunk] = self._core(flat[i:i + self.chunk], False)[0].T
        return out.reshape(lead + (self.n_pairs,))

    def value_and_jacobian(self, points: Any) -> tuple[np.ndarray, np.ndarray]:
        """Values (..., n_pairs) and jac (..., n_pairs, P, 3) = d value / d points."""
        pts = self._check(points)
        lead = pts.shape[:-2]
        n_pts = pts.shape[-2]
        flat = pts.reshape((-1,) + pts.shape[-2:])
        nb = flat.shape[0]
        if self.n_segment_pairs == 0 or nb == 0:
            return (np.zeros(lead + (self.n_pairs,)),
                    np.zeros(lead + (self.n_pairs, n_pts, 3)))
        if nb == 1:
            v, j = self._core(flat, True)
            return (v.reshape(lead + (self.n_pairs,)),
                    j.reshape(lead + (self.n_pairs, n_pts, 3)))
        vals = np.empty((nb, self.n_pairs))
        jac = np.empty((nb, self.n_pairs, n_pts, 3))
        for i in range(0, nb, self.chunk):
            v, j = self._core(flat[i:i + self.chunk], True)
            vals[i:i + self.chunk] = v.T
            jac[i:i + self.chunk] = np.moveaxis(j, -1, 0)
        return (vals.reshape(lead + (self.n_pairs,)),
                jac.reshape(lead + (self.n_pairs, n_pts, 3)))

    def pose_value_and_jacobian(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`value_and_jacobian` of one pose without validation, for per-frame callers
        that guarantee ``points`` (P, 3) is float64, finite and holds every planned index
        (e.g. forward kinematics of a validated pose). Values (n_pairs,), jac (n_pairs, P, 3).
        """
        if self.n_segment_pairs == 0:
            return np.zeros(self.n_pairs), np.zeros((self.n_pairs,) + points.shape)
        v, j = self._core(points[None], True)
        return v[:, 0], j[..., 0]


@memoize(128)
def _self_plan(curves: tuple[tuple[int, ...], ...]) -> GLIPlan:
    return GLIPlan(curves)


@memoize(128)
def _two_curve_plan(va: int, vb: int) -> GLIPlan:
    return GLIPlan([range(va)], [range(va, va + vb)])


def gli_vector(points: Any, curves: Sequence[Sequence[int]]) -> np.ndarray:
    """GLI of every pair (i < j) of ``curves`` over ``points`` (..., P, 3) -> (..., n_pairs).

    Same as ``GLIPlan(curves).value(points)``; plans are cached per curves tuple.
    """
    checked = tuple(tuple(c) for c in _check_curves(curves, "gli_vector: curves"))
    return _self_plan(checked).value(points)


def gli(curve_a: Any, curve_b: Any) -> float | np.ndarray:
    """GLI of two open polylines (..., Va, 3) and (..., Vb, 3), V >= 2; batch dims broadcast.

    Returns a float for two single curves, else an array of the broadcast batch shape.
    """
    a = _as_float(curve_a, "gli: curve_a")
    b = _as_float(curve_b, "gli: curve_b")
    for name, c in (("curve_a", a), ("curve_b", b)):
        if c.ndim < 2 or c.shape[-1] != 3:
            raise PoseError(f"gli: {name} must have shape (..., V, 3), got {c.shape}")
        if c.shape[-2] < 2:
            raise PoseError(f"gli: {name} needs at least 2 vertices, got {c.shape[-2]}")
    try:
        batch = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    except ValueError:
        raise PoseError(f"gli: batch shapes {a.shape[:-2]} and {b.shape[:-2]} "
                        f"do not broadcast") from None
    va, vb = a.shape[-2], b.shape[-2]
    pts = np.concatenate([np.broadcast_to(a, batch + a.shape[-2:]),
                          np.broadcast_to(b, batch + b.shape[-2:])], axis=-2)
    out = _two_curve_plan(va, vb).value(pts)[..., 0]
    return float(out) if out.ndim == 0 else out


def segment_pair_gli(r1: Any, r2: Any, r3: Any, r4: Any) -> np.ndarray:
    """GLI of segment r1->r2 against segment r3->r4 (Klenin & Langowski closed form).

    Arrays of shape (..., 3) broadcast against each other; returns the broadcast shape
    without the last axis. Degenerate pairs give 0.
    """
    rs: list[np.ndarray] = []
    for i, r in enumerate((r1, r2, r3, r4)):
        x = _as_float(r, f"segment_pair_gli: r{i + 1}")
        if x.ndim < 1 or x.shape[-1] != 3:
            raise PoseError(f"segment_pair_gli: r{i + 1} must have shape (..., 3), "
                            f"got {x.shape}")
        rs.append(x)
    try:
        rs = list(np.broadcast_arrays(*rs))
    except ValueError:
        raise PoseError("segment_pair_gli: shapes "
                        f"{[x.shape for x in rs]} do not broadcast") from None
    pts = np.stack(rs, axis=-2)  # (..., 4, 3)
    return _two_curve_plan(2, 2).value(pts)[..., 0]


def _segment_pair_gli_kl(r1: Any, r2: Any, r3: Any, r4: Any) -> np.ndarray:
    """Literal Klenin-Langowski formula, asin clamped (reference for tests, not fast)."""
    r1, r2, r3, r4 = np.broadcast_arrays(*(np.asarray(r, dtype=np.float64)
                                           for r in (r1, r2, r3, r4)))

    def unit(u: np.ndarray) -> np.ndarray:
        nrm = np.linalg.norm(u, axis=-1, keepdims=True)
        return np.divide(u, nrm, out=np.zeros_like(u), where=nrm > 0)

    def asin(x: np.ndarray) -> np.ndarray:
        return np.arcsin(np.clip(x, -1.0, 1.0))

    r13, r14, r23, r24 = r3 - r1, r4 - r1, r3 - r2, r4 - r2
    n1 = unit(np.cross(r13, r14))
    n2 = unit(np.cross(r14, r24))
    n3 = unit(np.cross(r24, r23))
    n4 = unit(np.cross(r23, r13))
    omega = (asin((n1 * n2).sum(-1)) + asin((n2 * n3).sum(-1))
             + asin((n3 * n4).sum(-1)) + asin((n4 * n1).sum(-1)))
    sign = np.sign((np.cross(r4 - r3, r2 - r1) * r13).sum(-1))
    return omega * sign / (4.0 * math.pi)
