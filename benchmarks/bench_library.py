"""Time the embedded motion library: generation per kind (wall and CPU seconds), counts;
and draw its contact sheets.

Run: ``python benchmarks/bench_library.py`` (target: under 30 s per kind).
``python benchmarks/bench_library.py --sheets docs`` renders ``docs/library_<kind>.png``
from the shipped default databases instead: one row per primitive (its mirrored copy
left out), four of its records evenly spread over its playback (needs MUJOCO_GL=egl on a
machine without a display, and pillow).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from topoik_robot.character import Character
from topoik_robot.motions import library
from topoik_robot.scenes import SCENES

#: camera per kind: look-at point (None: the character's root), distance, azimuth, elevation
_CAMERAS = {"basic": (None, 2.6, 150.0, -12.0), "chair": ((0.1, 0.0, 0.8), 2.7, 125.0, -15.0),
            "ladder": ((0.25, 0.0, 1.35), 3.6, 150.0, -10.0)}


def timing() -> None:
    char = Character()
    print(f"library {library.LIBRARY_VERSION}")
    for kind in SCENES:
        stats: dict = {}
        cpu = time.process_time()
        q, sources, _, _ = library.generate(kind, char, stats=stats)
        cpu = time.process_time() - cpu
        print(f"{kind:7s} generated {stats['generated']:5d}  dropped {stats['dropped']:4d} "
              f"(audit {stats['dropped_audit']}, support {stats['dropped_support']}, range "
              f"{stats['dropped_range']})  kept {len(q):5d}  sources {len(sources):3d}  "
              f"wall {stats['seconds']:5.1f} s  cpu {cpu:5.1f} s")


def contact_sheet(kind: str, out: Path, per_row: int = 4, size: int = 200) -> Path:
    """Render the shipped default database of ``kind`` as a contact sheet PNG."""
    from topoik_robot.database import MotionDatabase
    from topoik_robot.render import Camera, SceneRenderer, save_png, side_by_side

    db = MotionDatabase.default(kind)
    look, dist, az, el = _CAMERAS[kind]
    rows = []
    with SceneRenderer(kind, width=size, height=size,
                       camera=Camera(lookat=look, distance=dist, azimuth=az, elevation=el)) as r:
        for s, name in enumerate(db.sources):
            if name.endswith("~mirror"):
                continue
            idx = np.flatnonzero(db.record_source == s)
            idx = idx[np.argsort(db.record_frame[idx], kind="stable")]
            pick = idx[np.linspace(0, len(idx) - 1, per_row).round().astype(int)] if len(idx) else []
            images = [r.render(db.poses[i]) for i in pick]
            labels = [f"{name} #{db.record_frame[i]}" if k == 0 else f"#{db.record_frame[i]}"
                      for k, i in enumerate(pick)]
            if images:
                rows.append(side_by_side(images, labels))
    width = max(row.shape[1] for row in rows)
    rows = [np.pad(row, ((0, 6), (0, width - row.shape[1]), (0, 0)), constant_values=255)
            for row in rows]
    return save_png(np.concatenate(rows), out / f"library_{kind}.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sheets", type=Path, help="render docs/library_<kind>.png into DIR")
    args = parser.parse_args()
    if args.sheets is None:
        timing()
        return
    os.environ.setdefault("MUJOCO_GL", "egl")
    for kind in SCENES:
        print(f"wrote {contact_sheet(kind, args.sheets)}")


if __name__ == "__main__":
    main()
