"""Motion files: ``.npz`` archives of humanoid poses over time (format: docs/formats.md).

A motion holds ``qpos`` (T, nq) float64, the humanoid's MuJoCo poses (metres, radians,
root quaternion w x y z), and ``fps`` (a scalar, frames per second). The editor adds
``scene`` (a string); ``topoik audit`` writes ``motion_<method>.npz`` with the same keys.
Archives are read with ``allow_pickle=False``: no code runs on load.

:func:`read_motion` turns every defect (missing, truncated or bit-flipped file, another
kind of ``.npz``, a wrong shape, a non-finite value, a zero root quaternion) into one
:class:`~topoik_robot.errors.MotionError` naming the file (and the frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._validate import as_poses, read_npz
from .errors import MotionError, PoseError

DEFAULT_FPS = 30.0


@dataclass
class Motion:
    """A motion read from a file: ``qpos`` (T, nq), ``fps`` (1/s), the editor's ``scene``."""

    qpos: np.ndarray
    fps: float
    scene: str | None
    path: Path


def read_motion(path: str | Path, nq: int | None = None) -> Motion:
    """Read and check a motion ``.npz``; ``nq`` (when given) is the pose length it must have.

    Raises :class:`MotionError` naming the file, and the frame for bad values.
    """
    p = Path(path)
    raw = read_npz(p, MotionError, "motion")
    if "qpos" not in raw:
        raise MotionError(f"{p}: not a motion: no 'qpos' array (keys: "
                          f"{', '.join(raw) or 'none'})")
    qpos = raw["qpos"]
    if qpos.dtype.kind not in "fiu" or qpos.ndim != 2 or qpos.shape[0] == 0:
        raise MotionError(f"{p}: 'qpos' must be a numeric (T, nq) array with T >= 1, got "
                          f"{qpos.dtype} {qpos.shape}")
    if nq is not None and qpos.shape[1] != nq:
        raise MotionError(f"{p}: poses have {qpos.shape[1]} values, the humanoid needs {nq}")
    try:
        qpos = as_poses(qpos, qpos.shape[1], batch=True, what="motion")
    except PoseError as exc:  # "... of pose i" -> "frame i" of this file
        raise MotionError(f"{p}: {str(exc).replace(' of pose ', ' of frame ')}") from None
    fps = DEFAULT_FPS
    if "fps" in raw:
        f = raw["fps"]
        if f.dtype.kind not in "fiu" or f.size != 1 or not (np.isfinite(f).all() and f > 0):
            raise MotionError(f"{p}: 'fps' must be one positive number, got {f!r}")
        fps = float(f.reshape(()))
    scene = None
    if "scene" in raw:
        s = raw["scene"]
        if s.dtype.kind != "U" or s.size != 1:
            raise MotionError(f"{p}: 'scene' must be a string, got {s.dtype} {s.shape}")
        scene = str(s.reshape(()))
    return Motion(qpos=qpos, fps=fps, scene=scene, path=p)


def is_motion_path(path: str | Path) -> bool:
    """True for a name ending in ``.npz`` (a motion, as opposed to a scenario ``.toml``)."""
    return Path(path).suffix.lower() == ".npz"
