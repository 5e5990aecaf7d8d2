"""Servo maps: which servo drives which joint, fed by which humanoid channel, within which limits.

A servo map is a TOML file (see ``hardware/op3.toml``)::

    [robot]
    name = "ROBOTIS OP3"
    protocol = 2.0                      # Dynamixel protocol of the bus: 1.0 or 2.0
    baudrate = 2000000
    model = "../models/servo_humanoid.xml"   # MJCF of the robot (relative to this file)
    rate_hz = 50.0                      # streaming rate
    temperature_limit = 70              # degC; playback stops above (optional)
    return_delay_us = 0                 # servo status return delay, set on connect (optional)

    [[servo]]
    id = 1
    model = "XM430-W350"
    joint = "r_sho_pitch"               # joint of the robot MJCF
    source = "rshoulder.pitch"          # retarget channel (topoik_robot.servo.pose_map)
    feeds = ["rclavicle_ry", "rclavicle_rz", "rhumerus_rx", "rhumerus_ry", "rhumerus_rz"]
    sign = 1                            # joint angle = sign * channel + offset
    offset = 0.0                        # rad
    min = -2.827433                     # rad, joint-angle limits
    max = 2.827433
    velocity_limit = 4.0                # rad/s
    tracking_error = 0.3                # rad; optional, default [robot] tracking_error
    calibration = 0.0                   # rad; optional: servo angle = joint angle + this
                                        # (ROBOTIS offset.yaml; see load_robotis_offsets)

    [power]                             # optional: a board that powers the servos
    id = 200                            # (the OP3's OpenCR), written before anything else
    address = 24
    value = 1
    wait_s = 0.1

    [faults]                            # optional: "hold" (default) or "torque_off"
    late_reply = "hold"                 # a servo missed one status packet
    tracking = "hold"                   # a servo is further than tracking_error from its goal

``[robot]`` also takes ``tracking_error`` (rad, default 0.3), ``approach_s`` (seconds of
the safe start from the present pose to the first frame, default 4) and ``settle_error``
(rad, default 0.01: a servo further than this from its last goal once the motion has
ended and settled fails the run; raise it for a loaded robot whose P-only position control
keeps a steady-state error).
``source = "fixed"`` holds the joint at ``offset``. Every problem is a
:class:`ServoMapError` naming the file and the servo.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .._resources import data_path
from .._validate import read_text
from ..errors import ModelError
from .control_table import SERVO_MODELS, ServoModel
from .errors import ServoMapError
from .pose_map import CHANNEL_INDEX, CHANNELS

FIXED_SOURCE = "fixed"
SUPPORTED_BAUDRATES = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000,
                       921600, 1000000, 1152000, 2000000, 2500000, 3000000, 3500000, 4000000)

_ROBOT_KEYS = {"name", "protocol", "baudrate", "model", "rate_hz", "temperature_limit",
               "return_delay_us", "tracking_error", "approach_s", "settle_error"}
_SERVO_KEYS = {"id", "model", "joint", "source", "feeds", "sign", "offset", "min", "max",
               "velocity_limit", "tracking_error", "calibration"}
_POWER_KEYS = {"id", "address", "value", "wait_s"}
FAULT_KINDS = ("late_reply", "tracking")
FAULT_ACTIONS = ("hold", "torque_off")
DEFAULT_TRACKING_ERROR = 0.3  # rad (17 deg, 196 ticks of an XM430)
DEFAULT_APPROACH_S = 4.0  # ROBOTIS-OP3 op3_base_module/data/ini_pose.yaml: mov_time 4.0
DEFAULT_SETTLE_ERROR = 0.01  # rad (0.6 deg, 7 XM430 ticks) left when a motion has ended
_REQUIRED_SERVO_KEYS = ("id", "model", "joint", "source", "min", "max", "velocity_limit")


@dataclass(frozen=True)
class ServoSpec:
    """One servo of a map. Angles in radians, velocity in rad/s."""

    id: int
    model: ServoModel
    joint: str
    source: str
    feeds: tuple[str, ...]
    sign: float
    offset: float
    min: float
    max: float
    velocity_limit: float
    tracking_error: float = DEFAULT_TRACKING_ERROR  # rad
    calibration: float = 0.0  # rad: servo angle = joint angle + calibration

    @property
    def label(self) -> str:
        return f"servo {self.id} ({self.joint})"

    @property
    def min_tick(self) -> int:
        """Lowest tick inside the angle limits."""
        lo = self.model.angle_to_ticks_float(self.min + self.calibration)
        return max(self.model.min_tick, math.ceil(lo - 1e-9))

    @property
    def max_tick(self) -> int:
        top = math.floor(self.model.angle_to_ticks_float(self.max + self.calibration) + 1e-9)
        return min(self.model.max_tick, top)

    def clamp(self, angle: float) -> float:
        return min(max(float(angle), self.min), self.max)

    def angle_to_ticks(self, angle: float) -> int:
        """Joint angle -> goal ticks, always inside the map's limits."""
        t = self.model.angle_to_ticks(self.clamp(angle) + self.calibration)
        return min(max(t, self.min_tick), self.max_tick)

    def ticks_to_angle(self, ticks: float) -> float:
        """Ticks -> joint angle (the calibration removed)."""
        return self.model.ticks_to_angle(ticks) - self.calibration

    def clamp_ticks(self, ticks: int) -> int:
        return min(max(int(ticks), self.min_tick), self.max_tick)

    def channel_to_angle(self, value: float) -> float:
        return self.sign * value + self.offset


@dataclass(frozen=True)
class PowerStep:
    """A one-byte write that powers the servo bus (the OP3's OpenCR: id 200, address 24 <- 1)."""

    id: int
    address: int
    value: int
    wait_s: float


@lru_cache(maxsize=16)
def _mjcf_joint_ranges(path: str) -> dict[str, tuple[float, float] | None]:
    """Joint name -> (lo, hi) radians of an MJCF, None for an unlimited joint."""
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_path(path)
    except ValueError as exc:
        raise ModelError(f"cannot load MJCF {path}: {exc}") from exc
    return {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or "":
            (tuple(float(x) for x in m.jnt_range[j]) if m.jnt_limited[j] else None)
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


class ServoMap:
    """A validated servo map. Servos are kept sorted by id."""

    def __init__(self, servos: Iterable[ServoSpec], *, name: str = "robot", protocol: float = 2.0,
                 baudrate: int = 1_000_000, rate_hz: float = 50.0,
                 temperature_limit: float = 70.0, model_path: Path | None = None,
                 path: Path | None = None, return_delay_us: int | None = None,
                 approach_s: float = DEFAULT_APPROACH_S, power: PowerStep | None = None,
                 faults: Mapping[str, str] | None = None,
                 settle_error: float = DEFAULT_SETTLE_ERROR) -> None:
        self.servos: tuple[ServoSpec, ...] = tuple(sorted(servos, key=lambda s: s.id))
        self.name = name
        self.protocol = float(protocol)
        self.baudrate = int(baudrate)
        self.rate_hz = float(rate_hz)
        self.temperature_limit = float(temperature_limit)
        self.model_path = model_path
        self.path = path
        self.return_delay_us = return_delay_us
        self.approach_s = float(approach_s)
        self.settle_error = float(settle_error)
        self.power = power
        self.faults = {k: "hold" for k in FAULT_KINDS} | dict(faults or {})
        self._by_id = {s.id: s for s in self.servos}
        self._by_joint = {s.joint: s for s in self.servos}
        self._sign = np.array([s.sign for s in self.servos])
        self._offset = np.array([s.offset for s in self.servos])
        self._col = np.array([CHANNEL_INDEX.get(s.source, -1) for s in self.servos], dtype=int)
        self.lower = np.array([s.min for s in self.servos])
        self.upper = np.array([s.max for s in self.servos])
        self.velocity_limits = np.array([s.velocity_limit for s in self.servos])
        self.tracking_errors = np.array([s.tracking_error for s in self.servos])

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, path: str | Path | None = None, *,
             source_joints: Iterable[str] | None = None,
             robot_joints: Iterable[str] | None = None) -> ServoMap:
        """Load and validate a TOML map (default: the packaged ``hardware/op3.toml``).

        ``source_joints`` are the humanoid's joint names the ``feeds`` must come from
        (default: the packaged humanoid's); ``robot_joints`` the robot's joint names
        (default: those of the MJCF named by ``[robot] model``).
        """
        p = Path(path) if path is not None else data_path("hardware", "op3.toml")
        text = read_text(p, ServoMapError, "servo map")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ServoMapError(f"{p}: invalid TOML: {exc}") from exc
        return cls.from_dict(data, where=str(p), base_dir=p.parent,
                             source_joints=source_joints, robot_joints=robot_joints, path=p)

    @classmethod
    def from_dict(cls, data: Mapping, *, where: str = "<servo map>",
                  base_dir: Path | None = None, source_joints: Iterable[str] | None = None,
                  robot_joints: Iterable[str] | None = None, path: Path | None = None
                  ) -> ServoMap:
        """Validate a parsed map (the TOML structure as nested dicts and lists)."""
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
        return_delay = None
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
        return cls(specs, name=name, protocol=protocol, baudrate=baudrate, rate_hz=rate_hz,
                   temperature_limit=temp, model_path=model_path, path=path,
                   return_delay_us=return_delay, approach_s=approach, power=power,
                   faults=faults, settle_error=settle)

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return len(self.servos)

    def __iter__(self):
        return iter(self.servos)

    @property
    def ids(self) -> list[int]:
        return [s.id for s in self.servos]

    @property
    def joint_names(self) -> list[str]:
        return [s.joint for s in self.servos]

    def by_id(self, servo_id: int) -> ServoSpec:
        try:
            return self._by_id[servo_id]
        except KeyError:
            raise ServoMapError(f"no servo with id {servo_id} in map {self.name}") from None

    def by_joint(self, joint: str) -> ServoSpec:
        try:
            return self._by_joint[joint]
        except KeyError:
            raise ServoMapError(f"no servo drives joint {joint!r} in map {self.name}") from None

    def label_of(self, servo_id: int) -> str:
        """``servo ID (joint)``, or ``servo ID`` for an id the map does not hold."""
        spec = self._by_id.get(servo_id)
        return spec.label if spec is not None else f"servo {servo_id}"

    def index_of(self, servo_id: int) -> int:
        return self.servos.index(self.by_id(servo_id))

    # ------------------------------------------------------------------ conversions
    def angles_from_channels(self, channels: np.ndarray | Mapping[str, float]) -> np.ndarray:
        """Joint angles (unclamped) from channel values: (..., len(CHANNELS)) -> (..., S)."""
        if isinstance(channels, Mapping):
            vec = np.zeros(len(CHANNELS))
            for k, v in channels.items():
                if k not in CHANNEL_INDEX:
                    raise ServoMapError(f"unknown retarget channel {k!r}")
                vec[CHANNEL_INDEX[k]] = v
            channels = vec
        ch = np.asarray(channels, dtype=float)
        if ch.shape[-1] != len(CHANNELS):
            raise ServoMapError(f"channel arrays must end in {len(CHANNELS)} columns, "
                                f"got shape {ch.shape}")
        vals = np.where(self._col >= 0, ch[..., np.maximum(self._col, 0)], 0.0)
        return self._sign * vals + self._offset

    def clamp(self, angles: np.ndarray) -> np.ndarray:
        """Joint angles clipped into the map's limits, (..., S)."""
        return np.clip(np.asarray(angles, dtype=float), self.lower, self.upper)

    def to_ticks(self, angles: np.ndarray) -> np.ndarray:
        """Joint angles (S,) -> goal ticks (S,), clamped to the limits."""
        a = np.asarray(angles, dtype=float)
        if a.shape != (len(self.servos),):
            raise ServoMapError(f"expected {len(self.servos)} angles, got shape {a.shape}")
        return np.array([s.angle_to_ticks(x) for s, x in zip(self.servos, a, strict=True)],
                        dtype=np.int64)

    def from_ticks(self, ticks: Iterable[float]) -> np.ndarray:
        t = list(ticks)
        return np.array([s.ticks_to_angle(x) for s, x in zip(self.servos, t, strict=True)])

    def with_calibration(self, offsets: Mapping[str, float]) -> ServoMap:
        """A copy with per-joint calibration offsets (rad) added, e.g. ROBOTIS offset.yaml."""
        unknown = sorted(set(offsets) - set(self._by_joint))
        if unknown:
            raise ServoMapError(f"calibration for joint(s) the map does not drive: "
                                f"{_names(unknown)}")
        specs = [replace(s, calibration=s.calibration + float(offsets.get(s.joint, 0.0)))
                 for s in self.servos]
        return ServoMap(specs, name=self.name, protocol=self.protocol, baudrate=self.baudrate,
                        rate_hz=self.rate_hz, temperature_limit=self.temperature_limit,
                        model_path=self.model_path, path=self.path,
                        return_delay_us=self.return_delay_us, approach_s=self.approach_s,
                        power=self.power, faults=self.faults, settle_error=self.settle_error)

    def angles_by_joint(self, angles: np.ndarray) -> dict[str, float]:
        return {s.joint: float(a) for s, a in zip(self.servos, angles, strict=True)}


# ---------------------------------------------------------------------- validation helpers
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


def load_robotis_offsets(path: str | Path) -> dict[str, float]:
    """Joint -> offset (rad) from a ROBOTIS ``offset.yaml`` (op3_tuning_module/data).

    The file is one mapping ``offset:`` of ``joint: radians`` lines; ROBOTIS's controller
    sends joint angle + offset to the servo, which is this map's ``calibration``. Only that
    flat layout is read (no YAML library needed); anything else is a :class:`ServoMapError`
    naming the file and line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ServoMapError(f"cannot read offsets {p}: {exc}") from exc
    out: dict[str, float] = {}
    seen_header = False
    for n, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].rstrip()
        if not body.strip():
            continue
        if not seen_header:
            if body.strip() != "offset:":
                raise ServoMapError(f"{p}:{n}: expected 'offset:' (a ROBOTIS offset.yaml)")
            seen_header = True
            continue
        key, sep, value = body.strip().partition(":")
        if not sep or not body.startswith((" ", "\t")) or not key:
            raise ServoMapError(f"{p}:{n}: expected an indented 'joint: radians' line")
        try:
            v = float(value)
        except ValueError:
            raise ServoMapError(f"{p}:{n}: {key}: {value.strip()!r} is not a number") from None
        if not math.isfinite(v):
            raise ServoMapError(f"{p}:{n}: {key}: offset must be finite")
        out[key.strip()] = v
    if not seen_header:
        raise ServoMapError(f"{p}: empty: expected 'offset:' and joint lines")
    return out
