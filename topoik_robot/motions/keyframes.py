"""Keyframe interpolation for the embedded motion library (vectorized).

Keys are full poses (K, nq); each segment between two keys is eased with a smoothstep
(zero velocity at the keys, as in hand-keyed animation). Hinge angles and the root
position interpolate linearly in the eased parameter; the root quaternion by normalized
linear interpolation on the same hemisphere (keys are close, so this is near a slerp).
"""

from __future__ import annotations

import numpy as np


def smoothstep(t: np.ndarray) -> np.ndarray:
    """3t^2 - 2t^3 on [0, 1]."""
    return t * t * (3.0 - 2.0 * t)


def interpolate(keys: np.ndarray, frames: np.ndarray | list[int]) -> np.ndarray:
    """Poses (F, nq) through ``keys`` (K, nq); segment k has ``frames[k]`` >= 1 frames
    (its start key included, its end key not); the last key closes the sequence, so
    ``F = sum(frames) + 1``."""
    keys = np.asarray(keys, dtype=float)
    frames = np.asarray(frames, dtype=int)
    if keys.ndim != 2 or frames.shape != (keys.shape[0] - 1,) or np.any(frames < 1):
        raise ValueError("need K keys and K-1 positive frame counts")
    seg = np.repeat(np.arange(frames.size), frames)
    local = np.concatenate([np.arange(n) / n for n in frames])
    seg = np.append(seg, frames.size - 1)
    local = np.append(local, 1.0)
    s = smoothstep(local)[:, None]
    a, b = keys[seg], keys[seg + 1].copy()
    # quaternions (qpos[3:7]) on the same hemisphere
    flip = np.sum(a[:, 3:7] * b[:, 3:7], axis=1) < 0
    b[flip, 3:7] *= -1.0
    out = a + (b - a) * s
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out
