"""Input validation shared by the modules that take poses or text files: typed errors,
never numpy or codec ones."""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

from .errors import PoseError, TopoIKError, one_line

#: Where the root free joint's quaternion (w x y z) sits in a pose.
ROOT_QUAT = slice(3, 7)
#: A root quaternion shorter than this has no direction: normalizing it would divide by ~0.
MIN_QUAT_NORM = 1e-6


def as_poses(value: object, nq: int, *, batch: bool = False, what: str = "pose") -> np.ndarray:
    """``value`` as float64 of shape (nq,) (or (B, nq) with ``batch``), all finite, with a
    root quaternion ``qpos[3:7]`` that can be normalized (norm >= 1e-6).

    Raises :class:`PoseError` naming the problem (shape, non-numeric, first non-finite index,
    zero quaternion).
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
    if nq >= ROOT_QUAT.stop:
        norms = np.linalg.norm(np.atleast_2d(q)[:, ROOT_QUAT], axis=1)
        if norms.min(initial=np.inf) < MIN_QUAT_NORM:
            i = int(np.argmin(norms))
            of = f" of pose {i}" if batch else ""
            raise PoseError(f"{what} has a zero root quaternion qpos[3:7]{of} (norm "
                            f"{norms[i]:.3g}); it must be a rotation (w x y z), e.g. 1 0 0 0")
    return q


def read_text(path: Path, error: type[TopoIKError], noun: str, hint: str = "") -> str:
    """The UTF-8 text of ``path``; ``error`` naming the file and the ``noun`` it should be
    (e.g. "servo map") when it cannot be read or is not text; ``hint`` ends that message."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"cannot read {noun} {path}: file not found") from None
    except OSError as exc:
        raise error(f"cannot read {noun} {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a {noun} (TOML text): it is not UTF-8 text (damaged, or "
                    f"another format){hint}") from None


#: What numpy raises on a truncated, bit-flipped or foreign file.
_DAMAGED = (OSError, ValueError, EOFError, KeyError, NotImplementedError, zipfile.BadZipFile,
            zlib.error)


def read_npz(path: Path, error: type[TopoIKError], noun: str) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` archive ``path`` (no pickles); ``error`` naming the file
    and the ``noun`` it should be (e.g. "motion") when it is missing, not an archive or
    damaged."""
    if not path.is_file():
        raise error(f"{path}: no such {noun} file (not found)")
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):  # a .npy saved under an .npz name
            raise error(f"{path}: not a {noun} (.npz archive): a bare array")
        with z:
            return {k: z[k] for k in z.files}
    except TopoIKError:
        raise
    except _DAMAGED as exc:
        raise error(f"{path}: not a {noun} (.npz archive), or damaged: "
                    f"{type(exc).__name__}: {one_line(exc)}") from None
