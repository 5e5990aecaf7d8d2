"""The ``topoik`` command: ``topoik <command> --help`` describes each command."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from .errors import TopoIKError

# Modules that add their own sub-commands: ``add_subcommands(subparsers)``.
_COMMAND_MODULES = (
    "topoik_robot.audit_cli",   # audit, demo
    "topoik_robot.db_cli",      # db build, db info
    "topoik_robot.editor_cli",  # edit
    "topoik_robot.servo.cli",   # servo play, servo scan
)


def _info(args: argparse.Namespace) -> int:
    from .character import END_EFFECTORS, Character
    from .curves import BODY_CURVES

    ch = Character(args.model) if args.model else Character()
    m = ch.model
    print(f"model      {ch.path}")
    print(f"nq / nv    {ch.nq} / {ch.nv}   bodies {m.nbody - 1}   geoms {m.ngeom}")
    print(f"hinges     {len(ch.joint_names)}")
    if args.verbose:
        import numpy as np

        for name, (lo, hi) in zip(ch.joint_names, np.rad2deg(ch.ranges), strict=True):
            print(f"  {name:14s} [{lo:6.0f}, {hi:6.0f}] deg")
    else:
        print("  " + " ".join(ch.joint_names))
    print(f"sites      {' '.join(ch.site_names)}  (end effectors: {' '.join(END_EFFECTORS)})")
    print("curves")
    for name, pts in BODY_CURVES.items():
        print(f"  {name:6s} {' -> '.join(pts)}")
    pose = ch.standing_pose()
    head = ch.site_position(pose, "head")
    print(f"standing   head centre at {head[2]:.3f} m")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="topoik",
        description="Topology-aware data-driven IK for a MuJoCo humanoid, with contact audits.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = sub.add_parser("info", help="print the model, its joints, sites and curves",
                          description="Print the humanoid model: joints, ranges, sites, curves.")
    info.add_argument("--model", help="MJCF path (default: the packaged humanoid)")
    info.add_argument("-v", "--verbose", action="store_true", help="list joint ranges")
    info.set_defaults(func=_info)
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError as exc:  # an optional part (e.g. the servo extra) is missing
            if exc.name and exc.name.startswith("topoik_robot"):
                continue
            raise
        module.add_subcommands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except TopoIKError as exc:
        print(f"topoik: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("topoik: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `topoik info | head`: the reader left, not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
