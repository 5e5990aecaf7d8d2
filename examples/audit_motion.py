"""Audit a motion file in a scene: the scripted contact audit of anyone's motion.

    python examples/audit_motion.py [MOTION.npz] [--scene basic|chair|ladder|FILE.xml]

Without a file it first writes one (a short drag by the CH05 baseline as published, which
pushes a hand into a thigh) so there is something to find. The audit is the same as
``topoik audit MOTION.npz --scene basic --out DIR``: every frame checked by MuJoCo, a
report and a penetration plot written to ``audit_out/``.
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

from topoik_robot import Character, KinematicIK, MotionDatabase
from topoik_robot.scenario import run_and_write


def make_motion(path: Path) -> Path:
    """A 60-frame drag of the right hand toward the hip, by CH05 without contacts."""
    char, db = Character(), MotionDatabase.default("basic")
    ik = KinematicIK(db, contacts=False)
    pose = db.poses[0]
    pts = char.points(pose)
    hand, hip = pts[char.point_index("rhand")], pts[char.point_index("body:rfemur")]
    feet = {f: char.site_position(pose, f) for f in ("lfoot", "rfoot")}
    frames = []
    for s in np.linspace(0.0, 1.0, 60):
        pose = ik.step(pose, {**feet, "rhand": hand + s * (hip - hand)})
        frames.append(pose)
    np.savez(path, qpos=np.array(frames), fps=30.0, scene="basic")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("motion", nargs="?", type=Path)
    ap.add_argument("--scene", default="basic")
    ap.add_argument("--out", type=Path, default=Path("audit_out"))
    args = ap.parse_args()
    motion = args.motion or make_motion(Path(tempfile.mkdtemp()) / "motion.npz")
    report = run_and_write(motion, args.out, scene=args.scene)
    for method, s in report["methods"].items():
        print(f"{method}: {s['penetrating_frames']}/{s['frames']} frames penetrate deeper "
              f"than 1 cm (deepest {1000 * s['max_depth']:.1f} mm); report in {args.out}")


if __name__ == "__main__":
    main()
