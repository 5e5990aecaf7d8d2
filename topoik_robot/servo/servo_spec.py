"""One servo of a servo map, and the power-board step: immutable, validated by the loader.

Angles are radians, velocities rad/s. A servo's joint angle maps to its ticks through its
model's resolution plus the map's ``calibration``, always clamped into the joint limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .control_table import ServoModel

#: The fastest control rate a servo map or a playback may ask for (Hz).
MAX_RATE_HZ = 1000.0

DEFAULT_TRACKING_ERROR = 0.3  # rad (17 deg, 196 ticks of an XM430)
DEFAULT_APPROACH_S = 4.0  # ROBOTIS-OP3 op3_base_module/data/ini_pose.yaml: mov_time 4.0
DEFAULT_SETTLE_ERROR = 0.01  # rad (0.6 deg, 7 XM430 ticks) left when a motion has ended
FAULT_KINDS = ("late_reply", "tracking")
FAULT_ACTIONS = ("hold", "torque_off")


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


@dataclass(frozen=True)
class PowerStep:
    """A one-byte write that powers the servo bus (the OP3's OpenCR: id 200, address 24 <- 1)."""

    id: int
    address: int
    value: int
    wait_s: float

