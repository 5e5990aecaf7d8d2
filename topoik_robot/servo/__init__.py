"""Optional hardware path: synthesized postures -> Dynamixel servo commands.

``ServoMap`` (TOML servo maps), ``Retargeter`` (:mod:`.pose_map`: humanoid pose ->
anatomical channels), ``SelfContactResolver`` (:mod:`.self_contact`: robot poses out of
self-contact on the servo model), ``PoseGuard`` (:mod:`.guard`: the one check of every
streamed pose), ``DynamixelDriver`` (dynamixel-sdk based; imported lazily, needs the
``servo`` extra) and ``MockBus`` (:mod:`.emulator`: a Protocol 1.0/2.0 bus emulator under
the real SDK, for tests and dry runs).

Where things live:

* the map: :mod:`.servo_map` (the mapping), :mod:`.servo_spec` (one servo),
  :mod:`.map_schema` (the TOML checks), :mod:`.robotis_offsets` (calibration import),
  :mod:`.control_table` (servo models);
* the robot: :mod:`.channels`, :mod:`.pose_map`, :mod:`.robot_model`, :mod:`.self_contact`, :mod:`.guard`;
* the bus, bottom up: :mod:`.packets`, :mod:`.port`, :mod:`.link`, :mod:`.sync`,
  :mod:`.status`, :mod:`.configure`, :mod:`.trajectory`, :mod:`.playback`, :mod:`.driver`,
  and :mod:`.scan` (no map needed).
"""

from __future__ import annotations

from .channels import CHANNELS
from .control_table import AX_12A, SERVO_MODELS, XM430_W350, ServoModel
from .emulator import MockBus, MockServo, SimClock
from .errors import ServoCommError, ServoDependencyError, ServoFaultError, ServoMapError
from .pose_map import Retargeter
from .robot_model import ServoHumanoid
from .servo_map import ServoMap
from .servo_spec import ServoSpec

__all__ = [
    "AX_12A", "CHANNELS", "SERVO_MODELS", "XM430_W350", "DynamixelDriver", "MockBus",
    "MockServo", "PlaybackReport", "Retargeter", "ServoCommError", "ServoDependencyError",
    "ServoFaultError", "ServoHumanoid", "ServoMap", "ServoMapError", "ServoModel", "ServoSpec",
    "ServoStatus", "SimClock", "scan_bus", "PoseGuard", "SelfContactResolver",
]


def __getattr__(name: str) -> object:
    # driver.py only touches dynamixel_sdk inside methods, but keep it lazy anyway
    if name == "DynamixelDriver":
        from .driver import DynamixelDriver

        return DynamixelDriver
    if name == "PlaybackReport":
        from .playback import PlaybackReport

        return PlaybackReport
    if name == "ServoStatus":
        from .status import ServoStatus

        return ServoStatus
    if name == "scan_bus":
        from .scan import scan_bus

        return scan_bus
    if name == "PoseGuard":
        from .guard import PoseGuard

        return PoseGuard
    if name == "SelfContactResolver":  # needs the contact QP (daqp): imported on use
        from .self_contact import SelfContactResolver

        return SelfContactResolver
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
