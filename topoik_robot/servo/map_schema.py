"""The servo map's TOML schema: every key checked, every problem named by file and servo.

:func:`parse_map` validates the parsed TOML (nested dicts and lists) and returns the
servos and the ``[robot]`` settings; :class:`~.servo_map.ServoMap` is built from them.
Besides types and ranges it checks the map against what it names: servo models and the
protocol they speak, joints of the robot MJCF and their ranges, humanoid joints in
``feeds``, and retarget channels. Every problem is a :class:`ServoMapError`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TypedDict

from .._cache import memoize
from .._resources import data_path
from ..errors import ModelError
from .channels import CHANNEL_INDEX, CHANNELS
from .control_table import SERVO_MODELS
from .errors import ServoMapError
from .servo_spec import (
    DEFAULT_APPROACH_S,
    DEFAULT_SETTLE_ERROR,
    DEFAULT_TRACKING_ERROR,
    FAULT_ACTIONS,
    FAULT_KINDS,
    PowerStep,
    ServoSpec,
)

FIXED_SOURCE = "fixed"
SUPPORTED_BAUDRATES = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000,
                       921600, 1000000, 1152000, 2000000, 2500000, 3000000, 3500000, 4000000)

_ROBOT_KEYS = {"name", "protocol", "baudrate", "model", "rate_hz", "temperature_limit",
               "return_delay_us", "tracking_error", "approach_s", "settle_error"}
_SERVO_KEYS = {"id", "model", "joint", "source", "feeds", "sign", "offset", "min", "max",
               "velocity_limit", "tracking_error", "calibration"}
_POWER_KEYS = {"id", "address", "value", "wait_s"}
_REQUIRED_SERVO_KEYS = ("id", "model", "joint", "source", "min", "max", "velocity_limit")


class MapSettings(TypedDict):
    """The validated ``[robot]``, ``[power]`` and ``[faults]`` of a map (ServoMap keywords)."""

    name: str
    protocol: float
    baudrate: int
    rate_hz: float
    temperature_limit: float
    model_path: Path | None
    return_delay_us: int | None
    approach_s: float
    power: PowerStep | None
    faults: dict[str, str]
    settle_error: float


@memoize(16)
def _mjcf_joint_ranges(path: str) -> dict[str, tuple[float, float] | None]:
    """Joint name -> (lo, hi) radians of an MJCF, None for an unlimited joint."""
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_path(path)
    except ValueError as exc:
        raise ModelError(f"cannot load MJCF {path}: {exc}") from exc
    return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or "":
            ((float(m.jnt_range[j][0]), float(m.jnt_range[j][1])) if m.jnt_limited[j] else None)
            for j in range(m.njnt)}


def _mjcf_joint_names(path: str) -> frozenset[str]:
    return frozenset(_mjcf_joint_ranges(path))


def default_source_joints() -> frozenset[str] | None:
    """Joint names of the packaged humanoid, or None when it is not available."""
    try:
        path = data_path("models", "humanoid.xml")
    except ModelError:
        return None
    return _mjcf_joint_names(str(path))


def parse_map(data: object, *, where: str = "<servo map>", base_dir: Path | None = None,
              source_joints: Iterable[str] | None = None,
              robot_joints: Iterable[str] | None = None
              ) -> tuple[list[ServoSpec], MapSettings]:
    """Validate a parsed map; ``where`` names it in errors, ``base_dir`` resolves its model.

    ``source_joints`` are the humanoid's joint names the ``feeds`` must come from (default:
    the packaged humanoid's); ``robot_joints`` the robot's
    (default: those of the MJCF named by ``[robot] model``).
    """
    if not isinstance(data, Mapping):
        raise ServoMapError(f"{where}: a servo map must be a table")
    unknown = set(data) - {"robot", "servo", "power", "faults"}
    if unknown:
        raise ServoMapError(f"{where}: unknown top-level key(s) {_names(unknown)}; "
                            "expected [robot], [[servo]], [power] and [faults]")
    robot = data.get("robot", {})
    if not isinstance(robot, Mapping):
        raise ServoMapError(f"{where}: [robot] must be a table")
    bad = set(robot) - _ROBOT_KEYS
    if bad:
        raise ServoMapError(f"{where}: [robot]: unknown key(s) {_names(bad)}; "
                            f"known: {_names(_ROBOT_KEYS)}")
    rw = f"{where}: [robot]"
    name = robot.get("name", "robot")
    if not isinstance(name, str):
        raise ServoMapError(f"{rw}: name must be a string")
    protocol = _number(robot.get("protocol", 2.0), "protocol", rw)
    if protocol not in (1.0, 2.0):
        raise ServoMapError(f"{rw}: protocol must be 1.0 or 2.0, got {protocol}")
    baudrate = _integer(robot.get("baudrate", 1_000_000), "baudrate", rw)
    if baudrate not in SUPPORTED_BAUDRATES:
        raise ServoMapError(f"{rw}: baudrate {baudrate} is not one the Dynamixel SDK "
                            f"supports ({', '.join(map(str, SUPPORTED_BAUDRATES))})")
    rate_hz = _number(robot.get("rate_hz", 50.0), "rate_hz", rw)
    if not 0.0 < rate_hz <= 1000.0:
        raise ServoMapError(f"{rw}: rate_hz must be in (0, 1000], got {rate_hz}")
    temp = _number(robot.get("temperature_limit", 70.0), "temperature_limit", rw)
    if not 0.0 < temp <= 100.0:
        raise ServoMapError(f"{rw}: temperature_limit must be in (0, 100] degC, got {temp}")
    return_delay: int | None = None
    if "return_delay_us" in robot:
        return_delay = _integer(robot["return_delay_us"], "return_delay_us", rw)
        if not 0 <= return_delay <= 508 or return_delay % 2:
            raise ServoMapError(f"{rw}: return_delay_us must be an even number of "
                                f"microseconds in 0..508, got {return_delay}")
    tracking = _number(robot.get("tracking_error", DEFAULT_TRACKING_ERROR),
                       "tracking_error", rw)
    if not 0.0 < tracking <= math.pi:
        raise ServoMapError(f"{rw}: tracking_error must be in (0, pi] rad, got {tracking}")
    approach = _number(robot.get("approach_s", DEFAULT_APPROACH_S), "approach_s", rw)
    if not 0.0 <= approach <= 60.0:
        raise ServoMapError(f"{rw}: approach_s must be in [0, 60] s, got {approach}")
    settle = _number(robot.get("settle_error", DEFAULT_SETTLE_ERROR), "settle_error", rw)
    if not 0.0 < settle <= 0.5:
        raise ServoMapError(f"{rw}: settle_error must be in (0, 0.5] rad, got {settle}")
    power = _parse_power(data.get("power"), where, protocol)
    faults = _parse_faults(data.get("faults"), where)
    model_path = None
    if "model" in robot:
        if not isinstance(robot["model"], str):
            raise ServoMapError(f"{rw}: model must be a path string")
        model_path = _resolve_model(robot["model"], base_dir, rw)
    if robot_joints is None and model_path is not None:
        try:
            robot_joints = _mjcf_joint_names(str(model_path))
        except ModelError as exc:
            raise ServoMapError(f"{rw}: {exc}") from exc
    robot_set = frozenset(robot_joints) if robot_joints is not None else None
    ranges = _mjcf_joint_ranges(str(model_path)) if model_path is not None else {}
    if source_joints is None:
        source_set = default_source_joints()
    else:
        source_set = frozenset(source_joints)

    raw_servos = data.get("servo")
    if not isinstance(raw_servos, list) or not raw_servos:
        raise ServoMapError(f"{where}: no servos: add [[servo]] tables")
    specs: list[ServoSpec] = []
    seen_ids: dict[int, int] = {}
    seen_joints: dict[str, int] = {}
    for i, raw in enumerate(raw_servos, start=1):
        spec = _parse_servo(raw, i, where, protocol, robot_set, source_set, tracking)
        if spec.id in seen_ids:
            raise ServoMapError(f"{where}: servo #{i} ({spec.joint}): duplicate id {spec.id} "
                                f"(already used by servo #{seen_ids[spec.id]})")
        if spec.joint in seen_joints:
            raise ServoMapError(f"{where}: servo #{i} (id {spec.id}): joint {spec.joint!r} is "
                                f"already driven by servo #{seen_joints[spec.joint]}")
        seen_ids[spec.id] = i
        seen_joints[spec.joint] = i
        rng = ranges.get(spec.joint)
        if rng is not None and (spec.min < rng[0] - 1e-5 or spec.max > rng[1] + 1e-5):
            raise ServoMapError(f"{where}: servo #{i} ({spec.joint}): limits "
                                f"[{spec.min:.4f}, {spec.max:.4f}] rad exceed the robot "
                                f"model's joint range [{rng[0]:.4f}, {rng[1]:.4f}]")
        specs.append(spec)
    return specs, MapSettings(name=name, protocol=protocol, baudrate=baudrate,
                              rate_hz=rate_hz, temperature_limit=temp,
                              model_path=model_path, return_delay_us=return_delay,
                              approach_s=approach, power=power, faults=faults,
                              settle_error=settle)


def _names(keys: Iterable[str]) -> str:
    return ", ".join(repr(k) for k in sorted(keys))


def _number(value: object, key: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ServoMapError(f"{where}: {key} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ServoMapError(f"{where}: {key} must be finite, got {value!r}")
    return v


def _integer(value: object, key: str, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ServoMapError(f"{where}: {key} must be an integer, got {value!r}")
    return int(value)


def _resolve_model(name: str, base_dir: Path | None, where: str) -> Path:
    p = Path(name)
    candidates = [p] if p.is_absolute() else []
    if not p.is_absolute():
        if base_dir is not None:
            candidates.append(base_dir / p)
        try:
            candidates.append(data_path("models", p.name))
        except ModelError:
            pass
    for c in candidates:
        if c.is_file():
            return c.resolve()
    raise ServoMapError(f"{where}: robot model file not found: {name}")


def _parse_power(raw: object, where: str, protocol: float) -> PowerStep | None:
    if raw is None:
        return None
    w = f"{where}: [power]"
    if not isinstance(raw, Mapping):
        raise ServoMapError(f"{w} must be a table")
    bad = set(raw) - _POWER_KEYS
    if bad:
        raise ServoMapError(f"{w}: unknown key(s) {_names(bad)}; known: {_names(_POWER_KEYS)}")
    missing = [k for k in ("id", "address", "value") if k not in raw]
    if missing:
        raise ServoMapError(f"{w}: missing key(s) {', '.join(missing)}")
    pid = _integer(raw["id"], "id", w)
    if not 0 <= pid <= (252 if protocol == 2.0 else 253):
        raise ServoMapError(f"{w}: id {pid} is not a valid Dynamixel id")
    address = _integer(raw["address"], "address", w)
    value = _integer(raw["value"], "value", w)
    if not 0 <= address <= 0xFFFF or not 0 <= value <= 0xFF:
        raise ServoMapError(f"{w}: address must be in 0..65535 and value in 0..255")
    wait = _number(raw.get("wait_s", 0.1), "wait_s", w)
    if not 0.0 <= wait <= 10.0:
        raise ServoMapError(f"{w}: wait_s must be in [0, 10] s, got {wait}")
    return PowerStep(pid, address, value, wait)


def _parse_faults(raw: object, where: str) -> dict[str, str]:
    if raw is None:
        return {}
    w = f"{where}: [faults]"
    if not isinstance(raw, Mapping):
        raise ServoMapError(f"{w} must be a table")
    bad = set(raw) - set(FAULT_KINDS)
    if bad:
        raise ServoMapError(f"{w}: unknown key(s) {_names(bad)}; known: {_names(FAULT_KINDS)}")
    for k, v in raw.items():
        if v not in FAULT_ACTIONS:
            raise ServoMapError(f"{w}: {k} must be one of {', '.join(FAULT_ACTIONS)}, got {v!r}")
    return dict(raw)


def _parse_servo(raw: object, i: int, where: str, protocol: float,
                 robot_joints: frozenset[str] | None,
                 source_joints: frozenset[str] | None,
                 tracking_default: float = DEFAULT_TRACKING_ERROR) -> ServoSpec:
    if not isinstance(raw, Mapping):
        raise ServoMapError(f"{where}: servo #{i} must be a table")
    sid = raw.get("id")
    joint = raw.get("joint")
    label = f"servo #{i}"
    if isinstance(sid, int) and not isinstance(sid, bool):
        label += f" (id {sid}"
        label += f", {joint})" if isinstance(joint, str) else ")"
    elif isinstance(joint, str):
        label += f" ({joint})"
    w = f"{where}: {label}"
    bad = set(raw) - _SERVO_KEYS
    if bad:
        raise ServoMapError(f"{w}: unknown key(s) {_names(bad)}; known: {_names(_SERVO_KEYS)}")
    missing = [k for k in _REQUIRED_SERVO_KEYS if k not in raw]
    if missing:
        raise ServoMapError(f"{w}: missing key(s) {', '.join(missing)}")
    sid = _integer(raw["id"], "id", w)
    max_id = 252 if protocol == 2.0 else 253
    if not 0 <= sid <= max_id:
        raise ServoMapError(f"{w}: id must be in 0..{max_id}, got {sid}")
    model_name = raw["model"]
    if not isinstance(model_name, str) or model_name not in SERVO_MODELS:
        raise ServoMapError(f"{w}: unknown servo model {model_name!r}; known: "
                            f"{', '.join(SERVO_MODELS)}")
    model = SERVO_MODELS[model_name]
    if model.protocol != protocol:
        raise ServoMapError(f"{w}: {model.name} speaks protocol {model.protocol}, "
                            f"but the bus is protocol {protocol}")
    if not isinstance(joint, str) or not joint:
        raise ServoMapError(f"{w}: joint must be a non-empty string, got {joint!r}")
    if robot_joints is not None and joint not in robot_joints:
        raise ServoMapError(f"{w}: unknown joint {joint!r}: not a joint of the robot model")
    source = raw["source"]
    if not isinstance(source, str) or (source not in CHANNEL_INDEX and source != FIXED_SOURCE):
        raise ServoMapError(f"{w}: unknown source {source!r}; known: "
                            f"{', '.join(CHANNELS)} or {FIXED_SOURCE!r}")
    feeds = raw.get("feeds", [])
    if not isinstance(feeds, list) or not all(isinstance(f, str) and f for f in feeds):
        raise ServoMapError(f"{w}: feeds must be a list of humanoid joint names")
    if source != FIXED_SOURCE and not feeds:
        raise ServoMapError(f"{w}: feeds must name the humanoid joints that drive {source}")
    if len(set(feeds)) != len(feeds):
        raise ServoMapError(f"{w}: feeds lists a joint twice")
    if source_joints is not None:
        unknown = [f for f in feeds if f not in source_joints]
        if unknown:
            raise ServoMapError(f"{w}: unknown humanoid joint(s) in feeds: {_names(unknown)}")
    sign = _number(raw.get("sign", 1), "sign", w)
    if sign not in (1.0, -1.0):
        raise ServoMapError(f"{w}: sign must be 1 or -1, got {raw.get('sign')!r}")
    offset = _number(raw.get("offset", 0.0), "offset", w)
    if abs(offset) > 2 * math.pi:
        raise ServoMapError(f"{w}: offset {offset} rad is more than a turn")
    lo = _number(raw["min"], "min", w)
    hi = _number(raw["max"], "max", w)
    if not lo < hi:
        raise ServoMapError(f"{w}: min ({lo}) must be less than max ({hi})")
    tol = 1e-6
    if lo < model.min_angle - tol or hi > model.max_angle + 1.0 / model.ticks_per_rad + tol:
        raise ServoMapError(f"{w}: limits [{lo:.4f}, {hi:.4f}] rad exceed the {model.name} "
                            f"position range [{model.min_angle:.4f}, {model.max_angle:.4f}]")
    if not lo - tol <= offset <= hi + tol and source == FIXED_SOURCE:
        raise ServoMapError(f"{w}: fixed offset {offset} lies outside [min, max]")
    vel = _number(raw["velocity_limit"], "velocity_limit", w)
    if not 0.0 < vel <= model.max_velocity:
        raise ServoMapError(f"{w}: velocity_limit must be in (0, {model.max_velocity:.2f}] rad/s "
                            f"for {model.name}, got {vel}")
    tracking = _number(raw.get("tracking_error", tracking_default), "tracking_error", w)
    if not 0.0 < tracking <= math.pi:
        raise ServoMapError(f"{w}: tracking_error must be in (0, pi] rad, got {tracking}")
    calibration = _number(raw.get("calibration", 0.0), "calibration", w)
    if abs(calibration) > 0.5:
        raise ServoMapError(f"{w}: calibration {calibration} rad is more than 0.5 rad: "
                            f"that is an assembly error, not a calibration")
    return ServoSpec(id=sid, model=model, joint=joint, source=source, feeds=tuple(feeds),
                     sign=sign, offset=offset, min=lo, max=hi, velocity_limit=vel,
                     tracking_error=tracking, calibration=calibration)
