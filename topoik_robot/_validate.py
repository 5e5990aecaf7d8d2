"""Input validation shared by the modules that take poses: typed errors, never numpy ones."""

from __future__ import annotations

import numpy as np

from .errors import PoseError


def as_poses(value: object, nq: int, *, batch: bool = False, what: str = "pose") -> np.ndarray:
    """``value`` as float64 of shape (nq,) (or (B, nq) with ``batch``), all finite.

    Raises :class:`PoseError` naming the problem (shape, non-numeric, first non-finite index).
    """
    try:
        q = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PoseError(f"{what} is not numeric: {exc}") from None
    ok = (q.ndim == 2 and q.shape[1] == nq) if batch else q.shape == (nq,)
    if not ok:
        want = f"(B, {nq})" if batch else f"({nq},)"
        raise PoseError(f"{what} must have shape {want}, got {q.shape}")
    finite = np.isfinite(q)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        where = f"qpos[{bad[-1]}]" + (f" of pose {bad[0]}" if batch else "")
        raise PoseError(f"{what} has a non-finite value at {where}")
    return q
