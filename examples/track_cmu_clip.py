"""Build a motion database from CMU mocap files and track another clip's end effectors.

    python examples/track_cmu_clip.py [CMU_DIR]

CMU_DIR holds ``asfamc/SS/SS.asf`` and ``SS_TT.amc`` files (default: ``TOPOIK_CMU_DIR`` or
``shared/data/cmu`` beside the checkout). The database is built from two clips of CMU
subject 13 (imported contact-free: penetrating frames are projected out); a third clip's
head, hands and feet are then the targets, frame after frame at 30 fps.
"""

import sys
from pathlib import Path

import numpy as np

from topoik_robot import Character, ContactAudit, MotionDatabase, TopologyIK
from topoik_robot._resources import cmu_dir
from topoik_robot.motions import retarget_file

EFFECTORS = ("head", "lhand", "rhand", "lfoot", "rfoot")


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else cmu_dir()
    subject = root / "asfamc" / "13"
    if not subject.is_dir():
        print(f"no CMU clips at {root}: pass the folder that holds asfamc/")
        return 0
    char = Character()
    db = MotionDatabase.from_asf_amc(subject / "13.asf", [subject / "13_29.amc",
                                                          subject / "13_31.amc"], char,
                                     progress=False)
    clip = retarget_file(subject / "13_30.amc", char, subsample=4).poses[:150]  # 30 fps, 5 s
    ik, audit = TopologyIK(db), ContactAudit("basic")
    idx = [char.point_index(e) for e in EFFECTORS]
    truth = char.points_batch(clip)
    pose, errors, penetrating = clip[0], [], 0
    for t in range(len(clip)):
        pose = ik.step(pose, dict(zip(EFFECTORS, truth[t, idx], strict=True)))
        errors.append(ik.last_result.max_residual)
        penetrating += any(p.kind != "floor" for p in audit.check(pose).penetrations)
    print(f"database {len(db)} postures; tracked {len(clip)} frames: median end-effector "
          f"error {1000 * np.median(errors):.2f} mm, penetrating frames {penetrating}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
