"""The ``topoik`` command: ``topoik <command> --help`` describes each command."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from ..errors import TopoIKError, UsageError, error_line

# Modules that add their own sub-commands: ``add_subcommands(subparsers)``.
_COMMAND_MODULES = (
    "topoik_robot.cli.audit",   # audit, demo
    "topoik_robot.cli.db",      # db build, db info
    "topoik_robot.cli.edit",    # edit
    "topoik_robot.cli.servo",   # servo play, servo scan
)


def _info(args: argparse.Namespace) -> int:
    from ..character import END_EFFECTORS, Character
    from ..curves import BODY_CURVES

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


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors in the project's error format (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        where = self.prog.split(" ", 1)[1] + ": " if " " in self.prog else ""  # the subcommand
        sys.stderr.write(error_line(f"{where}{message} (see {self.prog} --help)") + "\n")
        sys.exit(2)


def _version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version

        return version("topoik-robot")
    except PackageNotFoundError:  # a checkout on PYTHONPATH, not installed
        from .. import __version__

        return __version__


def _leaf_parsers(parser: argparse.ArgumentParser):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield parser
    for action in subs:
        for sub in dict.fromkeys(action.choices.values()):  # aliases share a parser
            yield from _leaf_parsers(sub)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="topoik",
        description="Topology-aware data-driven IK for a MuJoCo humanoid, with contact audits. "
                    "File formats: docs/formats.md.",
    )
    parser.add_argument("--version", action="version", version=f"topoik {_version()}")
    parser.add_argument("-q", "--quiet", action="store_true", dest="quiet_all",
                        help="print nothing but errors (also after the command: topoik CMD -q)")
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
    for leaf in _leaf_parsers(parser):
        if leaf is not parser and "-q" not in leaf._option_string_actions:
            leaf.add_argument("-q", "--quiet", action="store_true",
                              help="print nothing but errors")
    return parser


def _fail(exc: BaseException, code: int) -> int:
    print(error_line(exc), file=sys.stderr)
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``topoik`` command; returns the exit status.

    0 done; 1 bad input or a file that cannot be read or written (one line on stderr,
    ``topoik: error: ...``); 2 usage; 3 and up as the command documents; 130 interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    quiet = args.quiet_all or getattr(args, "quiet", False)
    args.quiet = quiet
    stdout = sys.stdout
    try:
        with open(os.devnull, "w") if quiet else contextlib.nullcontext() as sink:
            if sink is not None:
                sys.stdout = sink
            return int(args.func(args) or 0)
    except UsageError as exc:
        return _fail(exc, 2)
    except TopoIKError as exc:
        return _fail(exc, 1)
    except OSError as exc:  # a file the command could not read or write: still one line
        if isinstance(exc, BrokenPipeError):  # `topoik info | head`: the reader left
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return 0
        return _fail(exc, 1)
    except KeyboardInterrupt:
        print("topoik: interrupted", file=sys.stderr)
        return 130
    finally:
        sys.stdout = stdout


if __name__ == "__main__":
    sys.exit(main())
