"""Frame rate of the posture editor: the logic, and the viewer loop under Xvfb.

    PYTHONPATH=. python benchmarks/bench_editor.py [--db PATH] [--frames 300] [--viewer]
                                                   [--screenshot docs/editor.png]

Logic: frames per second of PostureEditor.step (solver + audit + colouring) while a hand
is dragged continuously (the worst case: the solver runs every frame), for both methods.
--viewer: runs ``topoik edit`` unattended under ``xvfb-run`` and reports its loop rate
and the rate the viewer rendered. --screenshot: an offscreen render (mujoco.Renderer,
EGL) of the editor's model: handles, and a posture with red colliding bodies.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

REPO = Path(__file__).resolve().parent.parent

from topoik_robot.database import MotionDatabase  # noqa: E402
from topoik_robot.editor import PostureEditor  # noqa: E402


def drag_path(editor: PostureEditor, frames: int) -> dict[str, np.ndarray]:
    """Hand positions of a continuous figure-of-eight drag of the right hand."""
    start = editor.handles["rhand"].position.copy()
    t = np.linspace(0, 2 * np.pi, frames)
    return np.stack([start + [0.25 + 0.15 * np.sin(a), 0.1 * np.sin(2 * a),
                              0.45 + 0.2 * np.cos(a)] for a in t])


def bench_logic(db: MotionDatabase, method: str, frames: int) -> dict:
    ed = PostureEditor(db, method=method)
    path = drag_path(ed, frames)
    times, solve, audit = [], [], []
    for p in path:
        t0 = time.perf_counter()
        ed.drag("rhand", p)
        info = ed.step()
        times.append(time.perf_counter() - t0)
        solve.append(info.solve_time)
        audit.append(info.audit_time)
    ft = np.array(times[5:]) * 1e3  # skip warm-up
    return {"method": method, "frames": len(ft), "fps_mean": 1e3 / ft.mean(),
            "ms_mean": ft.mean(), "ms_p95": float(np.percentile(ft, 95)), "ms_max": ft.max(),
            "solve_ms": 1e3 * float(np.mean(solve)), "audit_ms": 1e3 * float(np.mean(audit))}


def bench_viewer(db_path: Path, seconds: float) -> dict | None:
    if shutil.which("xvfb-run") is None:
        print("viewer: xvfb-run not found, skipped")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "s.toml"
        moves = "".join(
            f'[[move]]\nhandle = "rhand"\nby = [{dx}, 0.0, {dz}]\nframes = 45\n'
            for dx, dz in [(0.3, 0.5), (-0.2, -0.2), (0.1, 0.3), (-0.2, -0.6)] * 4)
        script.write_text(moves)
        summary = Path(tmp) / "summary.json"
        env = dict(os.environ, PYTHONPATH=str(REPO))
        env.pop("MUJOCO_GL", None)
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x960x24", sys.executable, "-m",
               "topoik_robot.cli", "edit", "--db", str(db_path), "--script",
               str(script), "--duration", str(seconds), "--out", tmp, "--summary", str(summary)]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
        if proc.returncode != 0:
            print(proc.stdout, proc.stderr)
            return None
        return json.loads(summary.read_text())


def screenshot(db: MotionDatabase, path: Path) -> Path:
    import mujoco

    from topoik_robot.render import save_png

    ed = PostureEditor(db)
    ch = ed.character
    # Legs crossed (thighs and hands penetrate: red), feet and right hand pinned (green),
    # head and left hand free (grey).
    q = ed.pose.copy()
    for name, deg in (("lfemur_rz", 40.0), ("rfemur_rz", -40.0)):
        q[ch.hinge_qpos[ch.joint_index(name)]] = np.deg2rad(deg)
    ed.pose = ch.place_on_floor(q)
    for n in ("lfoot", "rfoot", "rhand"):
        ed.handles[n].position = ch.site_position(ed.pose, n)
        ed.handles[n].pinned = True
    ed._last_targets = ed.targets()
    ed._converged = True  # keep this posture: render it as it is
    ed.step()
    m = ed.model
    r = mujoco.Renderer(m, 720, 960)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = [ed.pose[0], ed.pose[1], 0.9]
    cam.distance, cam.azimuth, cam.elevation = 3.2, 150.0, -12.0
    r.update_scene(ed.data, cam)
    img = r.render()
    save_png(img, path)
    print(f"screenshot: {path} (penetrations {ed.report.count}: {sorted(ed.report.bodies)})")
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", help="database file (default: build the embedded basic one)")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--viewer", action="store_true", help="also time the viewer under Xvfb")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--screenshot", type=Path)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.db:
            db_path = Path(args.db)
        else:
            db_path = Path(tmp) / "basic.npz"
            t = time.perf_counter()
            MotionDatabase.default("basic").save(db_path)
            print(f"built the default basic database in {time.perf_counter() - t:.1f} s")
        db = MotionDatabase.load(db_path)
        print(f"database: {db}")
        for method in ("topology", "kinematic"):
            r = bench_logic(db, method, args.frames)
            print(f"logic {method:9s}: {r['fps_mean']:6.0f} fps  (frame {r['ms_mean']:.1f} ms "
                  f"mean, {r['ms_p95']:.1f} p95, {r['ms_max']:.1f} max; solve "
                  f"{r['solve_ms']:.1f} ms, audit {r['audit_ms']:.2f} ms) over {r['frames']} "
                  "dragged frames")
        if args.viewer:
            s = bench_viewer(db_path, args.seconds)
            if s:
                print(f"viewer (Xvfb, software GL): loop {s['loop_fps']:.0f} fps over "
                      f"{s['frames']} frames, logic {s['logic_ms_mean']:.1f} ms mean / "
                      f"{s['logic_ms_p95']:.1f} ms p95, rendered {s['render_fps']:.0f} fps, "
                      f"{s['penetrating_frames']} penetrating frames")
        if args.screenshot:
            screenshot(db, args.screenshot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
