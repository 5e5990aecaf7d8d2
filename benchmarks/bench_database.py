"""Database build speed: FK (Character.points_batch) and GLI (BodyCurves.gli_vector).

Run:  python benchmarks/bench_database.py [N]
Prints postures per second for each stage on one core; target >= 20,000 /s for FK + GLI.
Uses real CMU poses when ../shared/data/cmu is present, else random in-range poses.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from topoik_robot.character import Character  # noqa: E402
from topoik_robot.curves import BodyCurves  # noqa: E402
from topoik_robot.database import MotionDatabase, filter_indices  # noqa: E402

CMU = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "cmu"


def poses(ch: Character, n: int) -> tuple[np.ndarray, str]:
    if (CMU / "asfamc").is_dir():
        from topoik_robot.motions import retarget_file

        q = np.concatenate([retarget_file(p, ch, subsample=4).poses
                            for p in sorted((CMU / "asfamc").glob("13/*.amc"))])
        return ch.normalize(np.resize(q, (n, ch.nq))), "CMU subject 13 (30 fps)"
    rng = np.random.default_rng(0)
    q = np.tile(ch.standing_pose(), (n, 1))
    q[:, ch.hinge_qpos] = rng.uniform(0.5 * ch.ranges[:, 0], 0.5 * ch.ranges[:, 1],
                                      (n, len(ch.joint_names)))
    return q, "random"


def best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    ch = Character()
    body = BodyCurves(ch)
    q, kind = poses(ch, n)
    pts = ch.points_batch(q)
    t_fk = best(lambda: ch.points_batch(q))
    t_gli = best(lambda: body.gli_vector(pts))
    t_norm = best(lambda: ch.normalize(q))
    t_filter = best(lambda: filter_indices(pts, 0.08), repeat=1)
    t_build = best(lambda: MotionDatabase.from_poses(q, ch), repeat=1)
    print(f"{n} postures ({kind}), one core")
    print(f"{'stage':34s} {'seconds':>8s} {'postures/s':>12s}")
    for name, t in [("FK (Character.points_batch)", t_fk), ("GLI (BodyCurves.gli_vector)", t_gli),
                    ("FK + GLI", t_fk + t_gli), ("normalize", t_norm),
                    ("near-duplicate filter (0.08 m^2)", t_filter),
                    ("MotionDatabase.from_poses (all)", t_build)]:
        print(f"{name:34s} {t:8.3f} {n / t:12,.0f}")


if __name__ == "__main__":
    main()
