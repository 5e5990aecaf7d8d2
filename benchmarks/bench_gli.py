"""Benchmark of the Gauss linking integral (topoik_robot.gli) on humanoid-sized poses.

Times, per pose, the GLI vector of the 5 body curves (``GLIPlan.value``: 10 curve pairs,
192 segment pairs) and ``GLIPlan.value_and_jacobian``, for one pose and for a batch of
31 poses, plus the throughput of ``value`` on a large batch (database building). Poses
are random but realistic: 27 points, a 7-vertex torso/head curve about 1.7 m tall and
four 5-vertex limb curves, each limb a random chain of human segment lengths.

Medians over many repetitions (time.perf_counter), after a warm-up (the first calls of
a fresh process are slower while the allocator settles).

    python benchmarks/bench_gli.py [--reps 2000] [--big 100000] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from topoik_robot._atomic import write_json
from topoik_robot.gli import GLIPlan

CURVES = [[0, 1, 2, 3, 4, 5, 6], [7, 8, 9, 10, 11], [12, 13, 14, 15, 16],
          [17, 18, 19, 20, 21], [22, 23, 24, 25, 26]]
ARM = (0.30, 0.26, 0.08, 0.10)  # shoulder-elbow, elbow-wrist, wrist-hand, hand-tip [m]
LEG = (0.43, 0.42, 0.08, 0.12)  # hip-knee, knee-ankle, ankle-toes, toes-tip


def random_poses(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 27, 3) random humanoid point sets in the 5-curve layout, about 1.7 m tall."""
    out = np.empty((n, 27, 3))
    z = np.array([0.95, 1.10, 1.25, 1.40, 1.50, 1.60, 1.72])
    out[:, 0:7] = 0.0
    out[:, 0:7, 2] = z
    out[:, 1:7, 0] += np.cumsum(rng.normal(scale=0.03, size=(n, 6)), axis=1)  # bend
    out[:, 1:7, 1] += np.cumsum(rng.normal(scale=0.02, size=(n, 6)), axis=1)

    def limb(root: np.ndarray, lengths: tuple[float, ...], down: float) -> np.ndarray:
        d = rng.normal(size=(n, len(lengths), 3))
        d[..., 2] -= down  # limbs tend to hang / stand
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        steps = d * np.asarray(lengths)[None, :, None]
        return np.concatenate([root[:, None], root[:, None] + np.cumsum(steps, axis=1)], 1)

    for k, side in ((7, -1.0), (12, 1.0)):  # right / left arm from the shoulders
        root = out[:, 3] + [0.0, 0.18 * side, -0.02]
        out[:, k:k + 5] = limb(root, ARM, 0.8)
    for k, side in ((17, -1.0), (22, 1.0)):  # legs from the hips
        root = out[:, 0] + [0.0, 0.09 * side, -0.05]
        out[:, k:k + 5] = limb(root, LEG, 2.5)
    # heading and position in the room
    yaw = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.zeros((n, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
    out = out @ rot.transpose(0, 2, 1)
    out[..., :2] += rng.uniform(-2.0, 2.0, size=(n, 1, 2))
    return out


def median_time(fn, reps: int) -> float:
    ts = np.empty(reps)
    for i in range(reps):
        t0 = time.perf_counter()
        fn()
        ts[i] = time.perf_counter() - t0
    return float(np.median(ts))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=2000, help="repetitions per timing")
    ap.add_argument("--big", type=int, default=100_000, help="poses for the throughput run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    plan = GLIPlan(CURVES)
    one = random_poses(1, rng)[0]
    batch = random_poses(31, rng)
    big = random_poses(args.big, rng)

    # sanity: batch == per-pose, so the timed paths compute the same thing
    vb, jb = plan.value_and_jacobian(batch)
    v1, j1 = plan.value_and_jacobian(batch[7])
    assert np.allclose(vb[7], v1, atol=1e-14) and np.allclose(jb[7], j1, atol=1e-12)

    for _ in range(300):  # warm-up
        plan.value(one)
        plan.value_and_jacobian(one)
        plan.value(batch)
        plan.value_and_jacobian(batch)

    rows = []
    for label, fn, n in (
        ("value, 1 pose", lambda: plan.value(one), 1),
        ("value_and_jacobian, 1 pose", lambda: plan.value_and_jacobian(one), 1),
        ("value, batch of 31", lambda: plan.value(batch), 31),
        ("value_and_jacobian, batch of 31", lambda: plan.value_and_jacobian(batch), 31),
    ):
        t = median_time(fn, args.reps)
        rows.append({"case": label, "poses": n, "median_call_us": t * 1e6,
                     "us_per_pose": t * 1e6 / n, "poses_per_s": n / t})
    plan.value(big[:1000])
    t_big = min(median_time(lambda: plan.value(big), 1) for _ in range(3))
    rows.append({"case": f"value, batch of {args.big}", "poses": args.big,
                 "median_call_us": t_big * 1e6, "us_per_pose": t_big * 1e6 / args.big,
                 "poses_per_s": args.big / t_big})

    print(f"GLI benchmark: 5 body curves, {plan.n_pairs} curve pairs, "
          f"{plan.n_segment_pairs} segment pairs, P = 27; median of {args.reps} reps "
          f"(big batch: best of 3)")
    print(f"{'case':36s} {'per call [us]':>14s} {'per pose [us]':>14s} {'poses/s':>12s}")
    for r in rows:
        print(f"{r['case']:36s} {r['median_call_us']:14.1f} {r['us_per_pose']:14.2f} "
              f"{r['poses_per_s']:12.0f}")

    if args.json is not None:
        result = {
            "benchmark": "gli",
            "curves": CURVES,
            "n_pairs": plan.n_pairs,
            "n_segment_pairs": plan.n_segment_pairs,
            "reps": args.reps,
            "seed": args.seed,
            "results": rows,
            "environment": {
                "python": platform.python_version(),
                "numpy": np.__version__,
                "machine": platform.machine(),
                "processor": platform.processor(),
                "cpu_count": os.cpu_count(),
                "platform": platform.platform(),
            },
        }
        write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
