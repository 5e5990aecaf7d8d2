"""``topoik servo play`` and ``topoik servo scan``: argparse wiring for the main CLI.

The main CLI calls :func:`add_subcommands` with its sub-parsers; every leaf parser sets
``func`` to a callable taking the parsed arguments and returning an exit code.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..errors import TopoIKError
from .errors import ServoError

DEFAULT_FPS = 30.0
MOCK_PORT = "mock"


def add_subcommands(subparsers) -> None:
    """Add the ``servo`` command (``play``, ``scan``) to an argparse sub-parsers object."""
    servo = subparsers.add_parser(
        "servo", help="drive a Dynamixel servo humanoid (optional hardware path)",
        description="Play synthesized motions on a ROBOTIS Dynamixel servo humanoid, or scan "
                    "a bus. '--port mock' runs against the built-in bus emulator.")
    sub = servo.add_subparsers(dest="servo_command", metavar="{play,scan}")
    sub.required = True

    play = sub.add_parser(
        "play", help="retarget a motion and stream it to the servos",
        description="Retarget MOTION.npz (key 'qpos' of shape (T, nq) of the project "
                    "humanoid, optional 'fps'), or the motion a SCENARIO.toml synthesizes, "
                    "to the servo map's joints, check the servo "
                    "poses for self-penetration, then stream them with per-servo velocity "
                    "limits. Torque is turned off at the end, on Ctrl-C and on any error.")
    play.add_argument("motion", help="MOTION.npz (key 'qpos'), or a SCENARIO.toml to synthesize "
                      "with the topology-aware solver first")
    play.add_argument("--robot", default=None,
                      help="servo map TOML (default: the packaged hardware/op3.toml)")
    play.add_argument("--port", default="/dev/ttyUSB0",
                      help="serial device, or 'mock' for a dry run (default /dev/ttyUSB0)")
    play.add_argument("--humanoid", default=None,
                      help="MJCF of the source humanoid (default: packaged models/humanoid.xml)")
    play.add_argument("--fps", type=float, default=None,
                      help=f"frame rate of the motion (default: the file's 'fps', else "
                           f"{DEFAULT_FPS:g})")
    play.add_argument("--speed", type=float, default=1.0, help="playback speed factor")
    play.add_argument("--rate", type=float, default=None,
                      help="control rate in Hz (default: the map's rate_hz)")
    play.add_argument("--retries", type=int, default=3, help="attempts per transaction")
    play.add_argument("--latency-ms", type=float, default=None,
                      help="USB latency timer used for packet timeouts (SDK default 16)")
    play.add_argument("--collision-tolerance", type=float, default=0.01,
                      help="self-penetration depth (m) that stops playback (default 0.01)")
    play.add_argument("--allow-collisions", action="store_true",
                      help="play even if servo poses self-penetrate")
    play.add_argument("--realtime", action="store_true",
                      help="with --port mock: pace the dry run in wall-clock time")
    play.set_defaults(func=cmd_play)

    scan = sub.add_parser(
        "scan", help="list the servos answering on a bus",
        description="Ping the bus (broadcast ping for Protocol 2.0, one ping per id for 1.0) "
                    "at each baud rate and list the servos found. With --robot, compare them "
                    "with the servo map (exit code 1 when a servo is missing or wrong).")
    scan.add_argument("--port", default="/dev/ttyUSB0",
                      help="serial device, or 'mock' (emulates the --robot map)")
    scan.add_argument("--robot", default=None, help="servo map TOML to compare with")
    scan.add_argument("--protocol", type=float, choices=(1.0, 2.0), default=None,
                      help="protocol (default: the map's, else 2.0)")
    scan.add_argument("--baud", type=int, action="append", default=None,
                      help="baud rate to scan (repeatable; default: the map's, else "
                           "2000000, 1000000 and 57600)")
    scan.add_argument("--ids", default=None,
                      help="ids to ping one by one, e.g. 1-20 or 1,3,5 (default: broadcast "
                           "ping for 2.0, 0-252 for 1.0)")
    scan.add_argument("--latency-ms", type=float, default=None,
                      help="USB latency timer used for packet timeouts (SDK default 16)")
    scan.set_defaults(func=cmd_scan)


# ---------------------------------------------------------------------- helpers
def _err(msg: str) -> None:
    print(f"error: {msg}", file=sys.stderr)


def load_motion(path: str | Path, fps: float | None = None) -> tuple[np.ndarray, float]:
    """(qpos (T, nq), fps) from a MOTION.npz, or from a SCENARIO.toml: the scenario is run
    with the topology-aware solver and its synthesized motion is played."""
    p = Path(path)
    if p.suffix.lower() == ".toml":
        return _scenario_motion(p, fps)
    if p.suffix.lower() != ".npz":
        raise ServoError(f"{p}: expected a MOTION.npz (key 'qpos') or a SCENARIO.toml")
    if not p.is_file():
        raise ServoError(f"motion file not found: {p}")
    try:
        with np.load(p, allow_pickle=False) as z:
            if "qpos" not in z:
                raise ServoError(f"{p}: no 'qpos' array (keys: {', '.join(z.files) or 'none'})")
            qpos = np.asarray(z["qpos"], dtype=float)
            file_fps = float(np.asarray(z["fps"]).reshape(())) if "fps" in z else None
    except (OSError, ValueError) as exc:
        raise ServoError(f"{p}: cannot read motion: {exc}") from exc
    if qpos.ndim != 2 or qpos.shape[0] == 0:
        raise ServoError(f"{p}: 'qpos' must have shape (T, nq), got {qpos.shape}")
    rate = fps if fps is not None else (file_fps if file_fps is not None else DEFAULT_FPS)
    if not (np.isfinite(rate) and rate > 0):
        raise ServoError(f"{p}: fps must be positive, got {rate}")
    return qpos, float(rate)


def _scenario_motion(path: Path, fps: float | None) -> tuple[np.ndarray, float]:
    from ..errors import TopoIKError
    from ..scenario import load_scenario, run_scenario

    try:
        scenario = load_scenario(path)
        run = run_scenario(scenario, methods=("topology",))
    except TopoIKError as exc:
        raise ServoError(f"{path}: cannot run the scenario: {exc}") from exc
    return run.runs["topology"].qpos, float(fps if fps is not None else scenario.fps)


def _source(humanoid: str | None):
    """The source humanoid: a Character when available, else the MJCF path."""
    try:
        from ..character import Character
    except ImportError:  # pragma: no cover - the foundation is always there
        Character = None
    if Character is not None:
        return Character(humanoid) if humanoid else Character()
    from .._resources import data_path

    return humanoid or data_path("models", "humanoid.xml")


def _parse_ids(text: str) -> list[int]:
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                ids.extend(range(int(a), int(b) + 1))
            else:
                ids.append(int(part))
        except ValueError:
            raise ServoError(f"bad --ids {text!r}: use e.g. 1-20 or 1,3,5") from None
    if not ids or any(not 0 <= i <= 252 for i in ids):
        raise ServoError(f"bad --ids {text!r}: ids are 0..252")
    return ids


# ---------------------------------------------------------------------- commands
def cmd_play(args: argparse.Namespace) -> int:
    from .driver import DynamixelDriver
    from .mock_bus import MockBus, wall_clock
    from .retarget import Retargeter
    from .robot_model import ServoHumanoid
    from .servo_map import ServoMap

    try:
        smap = ServoMap.load(args.robot)
        if not (np.isfinite(args.speed) and args.speed > 0):
            raise ServoError(f"--speed must be positive, got {args.speed}")
        qpos, fps = load_motion(args.motion, args.fps)
        retargeter = Retargeter(_source(args.humanoid))
        if qpos.shape[1] != retargeter.nq:
            raise ServoError(f"{args.motion}: qpos has {qpos.shape[1]} columns, the humanoid "
                             f"has nq = {retargeter.nq}")
        raw = smap.angles_from_channels(retargeter.motion_channels(qpos))
        angles = smap.clamp(raw)
        clamped = int(np.count_nonzero(angles != raw))
        print(f"{args.motion}: {qpos.shape[0]} frames at {fps:g} fps -> {len(smap)} servos of "
              f"{smap.name}; {clamped} angle(s) clamped to the map's limits")
        if smap.model_path is not None:
            robot = ServoHumanoid(smap.model_path)
            bad = []
            for i, a in enumerate(angles):
                pens = robot.penetrations(robot.qpos_from_map(smap, a), args.collision_tolerance)
                if pens:
                    bad.append((i, pens))
            if bad:
                i, pens = bad[0]
                worst = max(pens, key=lambda c: c.depth)
                msg = (f"{len(bad)} of {len(angles)} servo poses self-penetrate by more than "
                       f"{args.collision_tolerance:g} m (first: frame {i}, {worst.geom1} / "
                       f"{worst.geom2} by {worst.depth * 1000:.0f} mm)")
                if not args.allow_collisions:
                    raise ServoError(msg + "; refusing to play (use --allow-collisions)")
                print(f"warning: {msg}", file=sys.stderr)
        if args.port == MOCK_PORT:
            bus = MockBus.from_servo_map(smap, clock=wall_clock if args.realtime else None)
            port: object = bus
            print("dry run against the Dynamixel bus emulator")
        else:
            port = args.port
        with DynamixelDriver(smap, port, retries=args.retries,
                             latency_timer_ms=args.latency_ms, log=print) as drv:
            drv.play(angles, fps * args.speed, rate_hz=args.rate)
        return 0
    except KeyboardInterrupt:
        print("interrupted: torque off", file=sys.stderr)
        return 130
    except (TopoIKError, ServoError) as exc:
        _err(str(exc))
        return 1


def cmd_scan(args: argparse.Namespace) -> int:
    from .driver import scan_bus
    from .mock_bus import MockBus
    from .servo_map import ServoMap

    try:
        smap = ServoMap.load(args.robot) if (args.robot or args.port == MOCK_PORT) else None
        protocol = args.protocol or (smap.protocol if smap else 2.0)
        if args.baud:
            bauds = args.baud
        elif smap is not None:
            bauds = [smap.baudrate]
        else:
            bauds = [2_000_000, 1_000_000, 57_600]
        ids = _parse_ids(args.ids) if args.ids else None
        if args.port == MOCK_PORT:
            port: object = MockBus.from_servo_map(smap)
            print(f"scanning the bus emulator holding {smap.name}")
        else:
            port = args.port
        found = scan_bus(port, protocol=protocol, baudrates=bauds, ids=ids,
                         latency_timer_ms=args.latency_ms)
        for f in found:
            fw = "" if f.firmware is None else f", firmware {f.firmware}"
            print(f"id {f.id:3d}: {f.model_name} (model {f.model_number}{fw}) at {f.baudrate} baud")
        print(f"{len(found)} servo(s) found")
        if smap is None or not args.robot:
            return 0 if found else 1
        by_id = {f.id: f for f in found}
        problems = []
        for s in smap.servos:
            f = by_id.get(s.id)
            if f is None:
                problems.append(f"{s.label}: missing")
            elif f.model_number != s.model.model_number:
                problems.append(f"{s.label}: found {f.model_name}, expected {s.model.name}")
        extra = sorted(set(by_id) - set(smap.ids))
        if extra:
            print(f"not in the map: ids {', '.join(map(str, extra))}")
        for p in problems:
            print(p, file=sys.stderr)
        if not problems:
            print(f"all {len(smap)} servos of {smap.name} present")
        return 1 if problems else 0
    except KeyboardInterrupt:
        return 130
    except (TopoIKError, ServoError) as exc:
        _err(str(exc))
        return 1
