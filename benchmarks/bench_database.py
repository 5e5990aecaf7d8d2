"""Database build speed: FK (Character.points_batch) and GLI (BodyCurves.gli_vector).

Run:  python benchmarks/bench_database.py [--poses N]
Prints postures per second for each stage on one core; target >= 20,000 /s for FK + GLI.
Then the contact-resolving import of all of ``asfamc/`` (targets: >= 2,000 frames/s with
resolution, >= 99.5 % free of self-penetration > 1 cm, median displacement <= 1.5 cm).
Uses real CMU poses when ../shared/data/cmu is present, else random in-range poses.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from topoik_robot._resources import cmu_dir
from topoik_robot.character import Character
from topoik_robot.curves import BodyCurves
from topoik_robot.database import MotionDatabase, filter_indices

CMU = cmu_dir()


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
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--poses", type=int, default=20000, metavar="N",
                        help="postures for the FK and GLI timing (default 20000)")
    n = parser.parse_args().poses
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




def contact_resolution() -> None:
    """Contact-resolving import of every clip of ``asfamc/`` (every 4th frame, no filter):
    frames/s with and without resolution, frames moved and dropped, displacements, and the
    penetration-free rates at 1 cm (ContactAudit "basic": self pairs, and any pair with the
    floor) before and after."""
    from topoik_robot.audit import ContactAudit
    from topoik_robot.motions import retarget_file
    from topoik_robot.motions.resolve import ImportResolver

    if not (CMU / "asfamc").is_dir():
        print("contact resolution: CMU mocap not found, skipped")
        return
    ch = Character()
    clips = [retarget_file(p, ch, subsample=4).poses for p in sorted((CMU / "asfamc").glob("*/*.amc"))]
    raw = np.concatenate(clips)
    resolver = ImportResolver(ch)
    t = time.perf_counter()
    kept = [resolver(q) for q in clips]
    t_resolve = time.perf_counter() - t
    resolved = np.concatenate([q[k] for k, q in kept])
    audit = ContactAudit("basic")

    def free(q: np.ndarray) -> str:
        ma = audit.check_many(q, tolerance=0.01)
        self_free = np.mean([not f.of_kind("self") for f in ma.frames])
        return f"{self_free:.2%} of self-penetration, {1 - ma.penetration_rate:.2%} of any"

    st = resolver.stats.as_dict(resolver.max_displacement)
    n = len(raw)
    print(f"\ncontact-resolving import: {len(clips)} clips, {n} frames (every 4th)")
    print(f"  resolution only     {t_resolve:8.2f} s  {n / t_resolve:10,.0f} frames/s")
    print(f"  moved {int(st['moved'])} ({st['moved'] / n:.1%}), dropped {int(st['dropped'])} "
          f"({st['dropped'] / n:.1%})")
    print(f"  displacement of moved frames: median {st['median_displacement_m'] * 100:.2f} cm, "
          f"max {st['max_displacement_m'] * 100:.2f} cm")
    print(f"  raw frames free of {free(raw)} (floor included) deeper than 1 cm")
    print(f"  resolved frames free of {free(resolved)} deeper than 1 cm")


def timed_import(n_files: int = 0) -> None:
    """MotionDatabase.from_asf_amc on all of asfamc/ with and without resolution."""
    if not (CMU / "asfamc").is_dir():
        return
    files = sorted((CMU / "asfamc").glob("*/*.amc"))
    for resolve in (False, True):
        t = time.perf_counter()
        db = MotionDatabase.from_asf_amc(None, files, filter_threshold=None, progress=False,
                                         resolve_contacts=resolve)
        dt = time.perf_counter() - t
        frames = int(db.import_stats.get("frames", len(db)))
        print(f"  from_asf_amc resolve_contacts={resolve!s:5s} {dt:7.2f} s  "
              f"{frames / dt:8,.0f} frames/s (retargeting included)")


if __name__ == "__main__":
    main()
    contact_resolution()
    timed_import()
