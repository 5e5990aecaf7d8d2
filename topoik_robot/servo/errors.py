"""Errors of the servo path. All derive from :class:`topoik_robot.errors.ServoError`."""

from __future__ import annotations

from typing import Any

from ..errors import ServoError


class ServoMapError(ServoError, ValueError):
    """A servo map (TOML) is malformed; the message names the file and the servo."""


class ServoCommError(ServoError):
    """A servo did not answer (or answered garbage) after the bounded number of retries,
    or the port itself failed (``servo_ids`` empty: unplugged adapter, missing device).

    ``servo_ids`` lists the servos that could not be reached. Always critical: torque is
    turned off (best effort) before it propagates.
    """

    critical = True
    noise = False  # every attempt was corrupted: electrical noise rather than silence

    def __init__(self, message: str, servo_ids: tuple[int, ...] = ()) -> None:
        super().__init__(message)
        self.servo_ids = tuple(servo_ids)


class ServoFaultError(ServoError):
    """A servo reported a fault: hardware error status, overheating, a refused command,
    lost torque, or it is further from its goal than the map's tracking error.

    ``servo_id`` is the servo, ``bits`` the hardware error status (0 when not applicable).
    ``critical`` faults (overload, overheating, electrical) turn torque off; the others
    follow the map's fault policy (``[faults]``: hold the pose, or torque off).
    """

    def __init__(self, message: str, servo_id: int | None = None, bits: int = 0, *,
                 critical: bool = True) -> None:
        super().__init__(message)
        self.servo_id = servo_id
        self.bits = bits
        self.critical = critical


class ServoCollisionError(ServoError):
    """A pose about to be streamed self-penetrates on the servo model."""

    critical = False


class MockBusError(ServoError):
    """The bus emulator was set up wrongly (bad protocol, duplicate id, bad fault spec)."""


class ServoDependencyError(ServoError, ImportError):
    """The optional ``servo`` extra (dynamixel-sdk, pyserial) is not installed."""


def require_sdk() -> Any:
    """Import ``dynamixel_sdk`` lazily with a clear error when the extra is missing.

    ``Any``: the SDK ships no type information.
    """
    try:
        import dynamixel_sdk  # noqa: PLC0415
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ServoDependencyError(
            "the servo path needs the optional 'servo' extra: pip install 'topoik-robot[servo]' "
            f"(dynamixel-sdk, pyserial); import failed: {exc}"
        ) from exc
    return dynamixel_sdk
