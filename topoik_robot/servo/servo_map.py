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
:class:`ServoMapError` naming the file and the servo (:mod:`.map_schema` checks the file;
this module is the validated map: lookups and the channel -> angle -> tick arithmetic).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np

from .._resources import data_path
from .._toml import read_toml
from .channels import CHANNEL_INDEX, CHANNELS
from .errors import ServoMapError
from .map_schema import parse_map
from .servo_spec import (
    DEFAULT_APPROACH_S,
    DEFAULT_SETTLE_ERROR,
    FAULT_KINDS,
    PowerStep,
    ServoSpec,
)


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
        data, text = read_toml(p, ServoMapError, "servo map")
        return cls.from_dict(data, where=str(p), base_dir=p.parent,
                             source_joints=source_joints, robot_joints=robot_joints, path=p,
                             text=text)

    @classmethod
    def from_dict(cls, data: Mapping[str, object], *, where: str = "<servo map>",
                  base_dir: Path | None = None, source_joints: Iterable[str] | None = None,
                  robot_joints: Iterable[str] | None = None, path: Path | None = None,
                  text: str = "") -> ServoMap:
        """Validate a parsed map (the TOML structure as nested dicts and lists; ``text``,
        the file's text, lets errors name the line)."""
        specs, settings = parse_map(data, where=where, base_dir=base_dir,
                                    source_joints=source_joints, robot_joints=robot_joints,
                                    text=text)
        return cls(specs, path=path, **settings)

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return len(self.servos)

    def __iter__(self) -> Iterator[ServoSpec]:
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
                                f"{', '.join(repr(k) for k in unknown)}")
        specs = [replace(s, calibration=s.calibration + float(offsets.get(s.joint, 0.0)))
                 for s in self.servos]
        return ServoMap(specs, name=self.name, protocol=self.protocol, baudrate=self.baudrate,
                        rate_hz=self.rate_hz, temperature_limit=self.temperature_limit,
                        model_path=self.model_path, path=self.path,
                        return_delay_us=self.return_delay_us, approach_s=self.approach_s,
                        power=self.power, faults=self.faults, settle_error=self.settle_error)

    def angles_by_joint(self, angles: np.ndarray) -> dict[str, float]:
        return {s.joint: float(a) for s, a in zip(self.servos, angles, strict=True)}
