"""Bringing a map's servos up: the power board, identity by ping, then each servo's settings.

The settings are position mode, the map's limits and speed, and the return delay.
EEPROM items are written only when they differ from what the servo holds, since EEPROM
wears and needs torque off. A servo whose Drive Mode or Homing Offset contradicts what the
map assumes (a reversed direction, a stored offset) is refused rather than silently
rewritten, because the map's signs and calibration were measured against them.
"""

from __future__ import annotations

from collections.abc import Callable

from .control_table import MODEL_BY_NUMBER
from .errors import ServoCommError, ServoFaultError
from .link import ServoLink
from .servo_spec import ServoSpec

Log = Callable[[str], None]


def power_on(link: ServoLink, port_name: object, log: Log,
             sleep: Callable[[float], None]) -> None:
    """The map's ``[power]`` step (the OP3's OpenCR, id 200: address 24 <- 1), if any."""
    step = link.map.power
    if step is None:
        return
    try:
        link.write_byte(step.id, f"powering the servos (address {step.address} <- {step.value})",
                        step.address, step.value, check_alert=False)
    except ServoCommError as exc:
        raise ServoCommError(f"the power board (id {step.id}) does not answer on "
                             f"{port_name}: {exc}", (step.id,)) from None
    log(f"servo power on (id {step.id}, address {step.address} <- {step.value})")
    sleep(step.wait_s)  # op3_manager.cpp waits 100 ms before talking to the servos


def identify(link: ServoLink, port_name: object, baudrate: int) -> dict[int, int]:
    """Ping every servo of the map and check its model number. Returns id -> model number."""
    models: dict[int, int] = {}
    missing: list[ServoSpec] = []
    wrong: list[str] = []
    for s in link.map.servos:
        try:
            number = link.ping(s.id)
        except ServoCommError:
            missing.append(s)
            continue
        models[s.id] = number
        if number != s.model.model_number:
            found = MODEL_BY_NUMBER.get(number)
            wrong.append(f"{s.label}: model number {number}"
                         f"{f' ({found.name})' if found else ''}, expected "
                         f"{s.model.model_number} ({s.model.name})")
    if missing:
        ids = tuple(s.id for s in missing)
        raise ServoCommError(
            f"no answer to ping after {link.retries} attempts from "
            f"{', '.join(s.label for s in missing)} on {port_name} at {baudrate} baud", ids)
    if wrong:
        raise ServoFaultError("wrong servo model: " + "; ".join(wrong))
    return models


def configure_servo(link: ServoLink, s: ServoSpec, *, write_limits: bool, log: Log) -> None:
    """Position mode, return delay, limits (``write_limits``) and speed of one servo.

    Torque must be off.
    """
    m = s.model
    if m.role("operating_mode") is not None:
        _ensure(link, s, "operating_mode", 3, log)
    if link.map.return_delay_us is not None:
        _ensure(link, s, "return_delay", link.map.return_delay_us // 2, log)
    if write_limits:
        _ensure(link, s, "min_limit", s.min_tick, log)
        _ensure(link, s, "max_limit", s.max_tick, log)
    _verify_mode(link, s, log)
    units = m.velocity_to_units(s.velocity_limit)
    if m.role("velocity_limit") is not None:
        if link.read(s, "velocity_limit") < units:
            link.write(s, "velocity_limit", units)
    link.write(s, "speed", units)


def _verify_mode(link: ServoLink, s: ServoSpec, log: Log) -> None:
    """Drive Mode, Homing Offset and Profile Acceleration as the map assumes them."""
    if s.model.role("drive_mode") is not None:
        mode = link.read(s, "drive_mode")
        if mode & 0x01:
            raise ServoFaultError(f"{s.label}: Drive Mode {mode} has the reverse bit set: "
                                  f"the joint would turn the wrong way; clear it (or use "
                                  f"sign = {-int(s.sign)} and a cleared bit)", s.id)
        if mode & 0x04:
            log(f"{s.label}: writing drive_mode = {mode & ~0x04} (velocity-based "
                f"profile; the map's velocity limits are rad/s)")
            link.write(s, "drive_mode", mode & ~0x04)
    if s.model.role("homing_offset") is not None:
        home = link.read(s, "homing_offset")
        if home != 0:
            raise ServoFaultError(f"{s.label}: Homing Offset is {home} ticks, the map "
                                  f"assumes 0 (calibrate with the map's offset, e.g. "
                                  f"imported from ROBOTIS offset.yaml); clear it first", s.id)
    if s.model.role("profile_acceleration") is not None:
        link.write(s, "profile_acceleration", 0)
        got = link.read(s, "profile_acceleration")
        if got != 0:
            raise ServoFaultError(f"{s.label}: Profile Acceleration reads {got} after "
                                  f"writing 0", s.id)


def _ensure(link: ServoLink, spec: ServoSpec, role: str, value: int, log: Log) -> None:
    """Write ``value`` to ``role``'s item only when the servo holds something else."""
    if link.read(spec, role) != value:
        log(f"{spec.label}: writing {spec.model.role_item(role).name} = {value}")
        link.write(spec, role, value)
