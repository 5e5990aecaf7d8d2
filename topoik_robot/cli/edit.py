"""``topoik edit``: the interactive posture editor.

Wired into :mod:`topoik_robot.cli` through :func:`add_subcommands`. Exit codes: 0 done, 1 bad input (a
:class:`~topoik_robot.errors.TopoIKError`), 3 no display / the viewer could not start.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..audit import DEFAULT_TOLERANCE
from ..scenes import SCENES

_EPILOG = """\
keys (in the viewer window):
  double-click a handle sphere, then Ctrl + right drag   move it (the handle gets pinned)
  1 2 3 4 5    pin / release the head, lhand, rhand, lfoot, rfoot handle
  Backspace    reset the posture          Z  undo the last drag
  M            switch method (topology / CH05 kinematic)
  P            save the posture (OUT/posture_NNN.npz)
  V            start / stop recording     E  export the recording (OUT/motion_NNN.npz)
Green handle: pinned and reached; yellow: pinned, not reached; grey: free.
Colliding bodies are red. An unexported recording is exported on exit.

script (--script FILE, TOML), entries run in order:
  record = true                      # record from the start, export at the end
  [[move]]
  handle = "rhand"
  to = [0.4, -0.3, 1.3]              # world metres; or by = [dx, dy, dz]
  frames = 60
  [[move]]
  frames = 30                        # wait
  [[move]]
  action = "release"                 # pin release toggle undo reset method save
  handle = "lhand"                   # record stop export
"""


def _run(args: argparse.Namespace) -> int:
    from .._output import check_output_dir
    from ..database import MotionDatabase
    from ..editor.scene import check_database_fits
    from ..editor.script import load_script
    from ..editor.state import PostureEditor
    from ..editor.viewer import EditorShell, write_summary
    from ..errors import EditorError, ViewerError, error_line
    from ..solver import SOLVERS

    # Everything a user can get wrong is checked before the window opens.
    script = load_script(args.script) if args.script else None
    if args.duration is not None and not args.duration > 0:
        raise EditorError(f"--duration must be > 0, got {args.duration}")
    if args.method not in SOLVERS:
        raise EditorError(f"unknown method {args.method!r}; known: {', '.join(SOLVERS)}")
    out = check_output_dir(args.out)
    if args.summary:
        from .._output import check_output_file

        check_output_file(args.summary, "--summary")
    db = MotionDatabase.load(args.db) if args.db else None
    if db is not None:
        check_database_fits(db, args.scene or db.scene, args.db)
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY") \
            and sys.platform.startswith("linux"):
        print(error_line("edit: no display (DISPLAY is unset); run it on a desktop or under "
                         "a virtual one: xvfb-run -a topoik edit ..."), file=sys.stderr)
        return 3
    if db is None:
        db = MotionDatabase.default(args.scene or "basic")
    editor = PostureEditor(db, args.scene, method=args.method,
                           audit_every=args.audit_every, tolerance=args.tolerance,
                           fps=args.fps)
    shell = EditorShell(editor, script=script, duration=args.duration, out_dir=out,
                        loop_fps=args.fps, show_ui=args.ui, shadows=args.shadows)
    if args.record:
        editor.start_recording()
    try:
        summary = shell.run()
    except ViewerError as exc:
        print(error_line(f"edit: {exc}"), file=sys.stderr)
        return 3
    print(f"topoik edit: {summary.frames} frames in {summary.wall_time:.1f} s "
          f"({summary.loop_fps:.0f} fps; logic {summary.logic_ms_mean:.1f} ms mean, "
          f"{summary.logic_ms_p95:.1f} ms p95; rendered {summary.render_fps:.0f} fps), "
          f"method {summary.method}, "
          f"{summary.penetrating_frames} frames with penetrations; {summary.exit_reason}")
    if args.summary:
        write_summary(summary, args.summary)
    return 0


def add_subcommands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``edit`` to the ``topoik`` command."""
    p = subparsers.add_parser(
        "edit", help="interactive posture editor: drag end effectors, see contacts live",
        description="Open MuJoCo's viewer on a scene: drag the end-effector handles, the "
                    "character follows with TopologyIK (or CH05) every frame, colliding "
                    "bodies turn red. --script/--duration run it unattended.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", choices=SCENES, default=None,
                   help="scene and its embedded database (default: the --db's scene, or basic)")
    p.add_argument("--db", metavar="PATH", help="motion database file (default: the "
                   "embedded database of the scene)")
    p.add_argument("--method", default="topology", metavar="NAME",
                   help="solver at the start: a name of topoik_robot.solver.SOLVERS, e.g. "
                        "topology or kinematic (default: topology; M switches)")
    p.add_argument("--duration", type=float, metavar="SECONDS",
                   help="close the editor after this many seconds")
    p.add_argument("--script", metavar="FILE", help="TOML script of handle moves (see below); "
                   "without --duration the editor closes when the script ends")
    p.add_argument("--out", default=".", metavar="DIR",
                   help="folder for saved postures and motions (default: .)")
    p.add_argument("--record", action="store_true", help="record from the start")
    p.add_argument("--fps", type=float, default=60.0,
                   help="viewer frame rate cap and recording rate (default: 60)")
    p.add_argument("--audit-every", type=int, default=1, metavar="N",
                   help="audit contacts every N frames (default: 1)")
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE,
                   help=f"penetration tolerance in metres (default: {DEFAULT_TOLERANCE:g})")
    p.add_argument("--ui", action="store_true", help="show the viewer's side panels")
    p.add_argument("--shadows", action="store_true",
                   help="render shadows (slow with software GL, e.g. under Xvfb)")
    p.add_argument("--summary", metavar="FILE", help="write a JSON summary of the session")
    p.set_defaults(func=_run)

