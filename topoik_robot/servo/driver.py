"""Driving a Dynamixel servo bus with dynamixel-sdk: connect, configure, stream, read back.

::

    smap = ServoMap.load("hardware/op3.toml")
    with DynamixelDriver(smap, "/dev/ttyUSB0") as drv:   # connect, configure, torque on
        report = drv.play(angles, fps=30)                 # (T, S) joint angles, radians
    # torque is off here, also after Ctrl-C or any error

Safety rules the driver keeps:

* every goal is clamped to the map's limits in the one function that sends goals;
* EEPROM items (operating mode, position limits, velocity limit) are written only with
  torque off and only when they differ from what the servo holds;
* every transaction is retried a bounded number of times (``retries``); a servo that still
  does not answer is reported by id and joint (:class:`ServoCommError`), a servo that
  reports a hardware error or refuses a command raises :class:`ServoFaultError`, and in
  both cases torque is turned off on every servo before the error propagates;
* the context manager turns torque off on exit, on Ctrl-C and on any error, except
  after a non-critical fault under the map's ``hold`` fault policy: then the servos keep
  torque and hold their present pose, so a standing robot does not collapse;
* every pose that is sent, and the whole planned stream before it starts (the safe-start
  approach from the present pose included), passes one :class:`PoseGuard` (limits,
  velocity, self-contact on the servo model);
* the stream keeps its clock: a late cycle skips the deadlines it missed instead of
  sending a burst to catch up, and a rate the bus cannot sustain is refused;
* a lost port (unplugged adapter) becomes one :class:`ServoCommError` line after a
  best-effort torque off.

``clock`` and ``sleep`` are injectable so streaming runs in simulated time against a
:class:`MockBus` (its :class:`SimClock` is picked up automatically). The driver knows a
bus emulator only by its ``port_handler()`` method (it never imports the emulator).
"""

from __future__ import annotations

import functools
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from . import packets as P
from .control_table import MODEL_BY_NUMBER, describe_hardware_error
from .errors import ServoCommError, ServoError, ServoFaultError, require_sdk
from .guard import PoseGuard
from .servo_map import ServoMap, ServoSpec
from .trajectory import approach_path, limit_step, resample

COMM_SUCCESS = 0
COMM_RX_CORRUPT = -3002  # dynamixel_sdk.robotis_def: a reply arrived with a bad CRC
MAX_RATE_HZ = 1000.0
CRC_ERROR_RATE_LIMIT = 0.001  # corrupted replies per transaction that fail a run...
CRC_ERRORS_TOLERATED = 5  # ...beyond a few (a single glitch is retried and forgotten)
SDK_LATENCY_MS = 16.0  # dynamixel_sdk port_handler.LATENCY_TIMER, the FTDI default
NOISE_HINT = ("electrical noise or a wiring problem: check the cable and its connectors, "
              "the bus power supply and the ground")
_P1_HARDWARE_BITS = P.P1_ERR_VOLTAGE | P.P1_ERR_OVERHEAT | P.P1_ERR_OVERLOAD


@dataclass(frozen=True)
class ServoStatus:
    """Health of one servo."""

    id: int
    joint: str
    hardware_error: int
    temperature: int | None

    @property
    def ok(self) -> bool:
        return self.hardware_error == 0

    def describe(self) -> str:
        err = "ok" if self.ok else describe_hardware_error(self.hardware_error)
        temp = "?" if self.temperature is None else f"{self.temperature} C"
        return f"servo {self.id} ({self.joint}): {err}, {temp}"


@dataclass
class PlaybackReport:
    """What a :meth:`DynamixelDriver.play` did."""

    frames: int
    cycles: int = 0
    rate_hz: float = 0.0
    duration: float = 0.0  # seconds of clock time, including settling
    overruns: int = 0  # cycles that ended after the next deadline
    skipped: int = 0  # deadlines skipped after an overrun (no catch-up bursts)
    approach_cycles: int = 0  # cycles of the safe start from the present pose
    late_replies: int = 0  # reads that needed a retry
    crc_errors: int = 0  # corrupted replies
    transactions: int = 0
    clamped: int = 0  # (sample, servo) targets clipped into the limits
    velocity_limited: int = 0  # (cycle, servo) commands slowed by the velocity limit
    retries: int = 0
    settled: bool = False
    max_tracking_error: int = 0  # ticks, |present - goal| over the stream
    final_goal: dict[int, int] = field(default_factory=dict)
    final_present: dict[int, int] = field(default_factory=dict)

    @property
    def final_error(self) -> dict[int, int]:
        return {i: self.final_present[i] - g for i, g in self.final_goal.items()
                if i in self.final_present}

    def summary(self) -> str:
        worst = max((abs(e) for e in self.final_error.values()), default=0)
        return (f"{self.frames} frames -> {self.cycles} cycles at {self.rate_hz:g} Hz in "
                f"{self.duration:.2f} s; clamped {self.clamped}, velocity-limited "
                f"{self.velocity_limited}, overruns {self.overruns} (skipped {self.skipped} "
                f"deadlines), retries {self.retries}, CRC errors {self.crc_errors}; "
                f"final error max {worst} ticks ({'settled' if self.settled else 'not settled'})")


@dataclass
class Plan:
    """A checked stream: the safe-start approach then the motion, at ``rate_hz``."""

    samples: np.ndarray  # (N, S) joint angles, radians
    rate_hz: float
    approach: int  # the first ``approach`` samples go from the present pose to frame 0
    frames: int
    clamped: int


def _guarded(method):
    """On any error (or Ctrl-C) inside a driver operation, turn torque off, then re-raise."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        try:
            return method(self, *args, **kwargs)
        except OSError as exc:  # serial.SerialException too: the port itself failed
            self.emergency_stop()
            self.port_lost = True
            raise ServoCommError(f"lost the servo port {self.port} ({exc}); is the adapter "
                                 f"unplugged? {self._torque_off_note()}") from None
        except BaseException as exc:
            if not (self.holding and not getattr(exc, "critical", True)):
                self.emergency_stop()
            raise

    return wrapper


def _is_bus(port: object) -> bool:
    """A bus emulator (anything with ``port_handler()``) rather than a device path."""
    return callable(getattr(port, "port_handler", None))


def latency_timer_of(port: str) -> float | None:
    """The FTDI latency timer (ms) of a Linux USB serial port, when sysfs shows it."""
    name = os.path.basename(os.path.realpath(port))
    try:
        with open(f"/sys/bus/usb-serial/devices/{name}/latency_timer", encoding="ascii") as fh:
            return float(fh.read().strip())
    except (OSError, ValueError):
        return None


def latency_advice(port: str, latency_ms: float | None) -> str | None:
    """A hint when the adapter's latency timer makes every read wait (None when fine)."""
    if latency_ms is None or latency_ms <= 2.0:
        return None
    name = os.path.basename(os.path.realpath(port))
    return (f"the USB latency timer of {name} is {latency_ms:g} ms: every read waits up to "
            f"that long; set it to 1 ms with 'echo 1 | sudo tee "
            f"/sys/bus/usb-serial/devices/{name}/latency_timer'")


def make_port_handler(port_name: str, latency_timer_ms: float | None = None):
    """A dynamixel-sdk PortHandler; ``latency_timer_ms`` overrides the SDK's 16 ms."""
    sdk = require_sdk()
    if not os.path.exists(port_name):
        raise ServoCommError(f"{port_name}: no such port; use --port mock for a dry run")

    class ExclusivePortHandler(sdk.PortHandler):
        """The SDK's handler, opening the device exclusively (no second program on the bus)."""

        def setupPort(self, cflag_baud):  # noqa: N802 - SDK name
            import serial  # noqa: PLC0415 - pyserial comes with the servo extra

            if self.is_open:
                self.closePort()
            self.ser = serial.Serial(port=self.port_name, baudrate=self.baudrate,
                                     bytesize=serial.EIGHTBITS, timeout=0, exclusive=True)
            self.is_open = True
            self.ser.reset_input_buffer()
            self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
            return True

        def setPacketTimeout(self, packet_length):  # noqa: N802 - SDK name
            if latency_timer_ms is None:
                return super().setPacketTimeout(packet_length)
            self.packet_start_time = self.getCurrentTime()
            self.packet_timeout = (self.tx_time_per_byte * packet_length
                                   + latency_timer_ms * 2.0 + 2.0)
            return None

    return ExclusivePortHandler(port_name)


class DynamixelDriver:
    """Servo bus driver for a :class:`ServoMap`; ``port`` is a device path or a :class:`MockBus`."""

    def __init__(self, servo_map: ServoMap, port: object = "/dev/ttyUSB0", *,
                 baudrate: int | None = None, retries: int = 3,
                 clock: Callable[[], float] | None = None,
                 sleep: Callable[[float], None] | None = None,
                 latency_timer_ms: float | None = None, write_limits: bool = True,
                 status_every: int = 10, log: Callable[[str], None] | None = None,
                 guard: PoseGuard | None = None) -> None:
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 1:
            raise ServoError(f"retries must be an integer of at least 1, got {retries!r}")
        self.map = servo_map
        self.port = port
        self.baudrate = int(baudrate or servo_map.baudrate)
        self.retries = int(retries)
        self.latency_timer_ms = latency_timer_ms
        self.write_limits = write_limits
        self.status_every = max(1, int(status_every))
        self.log = log or (lambda msg: None)
        if _is_bus(port):
            self.clock = clock or port.now
            self.sleep = sleep or (port.clock.sleep if port.simulated else time.sleep)
        else:
            self.clock = clock or time.monotonic
            self.sleep = sleep or time.sleep
        self.retry_count = 0
        self.torque_on = False
        self.unconfirmed_torque_off: tuple[int, ...] = ()
        self.models: dict[int, int] = {}
        self._sdk = None
        self._port = None
        self._ph = None
        self._goal_groups: dict[tuple[int, int], list[ServoSpec]] = {}
        self._last_goal: dict[int, int] = {}
        self.guard = guard if guard is not None else PoseGuard(servo_map)
        self.holding = False  # a non-critical fault left torque on, holding the pose
        self.port_lost = False  # the port failed (unplugged): nothing more can be sent
        self.crc_errors = 0
        self.transactions = 0
        self.record: list[tuple[float, dict[int, int]]] | None = None  # (time, goals) sent
        self.late_replies = 0

    # ------------------------------------------------------------------ context manager
    def __enter__(self) -> DynamixelDriver:
        self.connect()
        self.configure()
        self.enable_torque()
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        self.close()
        return False

    # ------------------------------------------------------------------ port
    @property
    def is_open(self) -> bool:
        return self._port is not None and bool(getattr(self._port, "is_open", False))

    def open(self) -> None:
        """Open the port at the map's baud rate."""
        if self.is_open:
            return
        sdk = require_sdk()
        self._sdk = sdk
        if _is_bus(self.port):
            port = self.port.port_handler("mock", self.latency_timer_ms)
        else:
            port = make_port_handler(str(self.port), self.latency_timer_ms)
        port.baudrate = self.baudrate
        try:
            ok = port.openPort()  # opens at port.baudrate
        except Exception as exc:  # serial.SerialException, OSError, ...
            raise ServoCommError(f"cannot open servo port {self.port}: {exc}") from exc
        if not ok:
            raise ServoCommError(f"cannot open servo port {self.port} at {self.baudrate} baud")
        self._port = port
        self._ph = sdk.PacketHandler(self.map.protocol)
        self._goal_groups = {}
        for s in self.map.servos:
            g = s.model.role("goal")
            self._goal_groups.setdefault((g.address, g.size), []).append(s)

    def close(self) -> None:
        """Torque off (if it may be on; not while holding after a fault) and close the port."""
        try:
            if self.is_open and not self.holding and not self.port_lost:
                self.disable_torque()
            elif self.holding:
                self.log("torque stays on, holding the pose (fault policy 'hold'); "
                         "'topoik servo read' turns it off")
        finally:
            if self._port is not None:
                try:
                    self._port.closePort()
                except Exception:  # noqa: BLE001 - closing must not mask the real error
                    pass
            self._port = None

    # ------------------------------------------------------------------ transactions
    def _label(self, sid: int) -> str:
        try:
            return self.map.by_id(sid).label
        except ServoError:
            return f"servo {sid}"

    def _check_error(self, sid: int, what: str, error: int, check_alert: bool) -> bool:
        """True if the status error asks for a retry; raises on a refusal or an alert."""
        if self.map.protocol == 2.0:
            num = error & 0x7F
            if num == P.ERR_CRC:
                return True
            if num:
                raise ServoFaultError(f"{self._label(sid)}: {what} refused: "
                                      f"{self._ph.getRxPacketError(num)}", sid)
            if check_alert and error & P.ALERT_BIT:
                self._raise_hardware_error(sid)
            return False
        if error & P.P1_ERR_CHECKSUM:
            return True
        if check_alert and error & _P1_HARDWARE_BITS:
            bits = error & _P1_HARDWARE_BITS
            raise ServoFaultError(f"{self._label(sid)}: hardware error: "
                                  f"{describe_hardware_error(bits)}", sid, bits)
        refused = error & ~_P1_HARDWARE_BITS
        if refused:
            raise ServoFaultError(f"{self._label(sid)}: {what} refused: "
                                  f"{self._ph.getRxPacketError(refused)}", sid)
        return False

    def _txrx(self, sid: int, what: str, call: Callable[[], tuple], *,
              check_alert: bool = True):
        """Run an SDK call returning (value..., result, error) with bounded retries."""
        last = None
        corrupt = 0
        for attempt in range(self.retries):
            if attempt:
                self.retry_count += 1
            self.transactions += 1
            out = call()
            value, result, error = (out[0] if len(out) == 3 else None), out[-2], out[-1]
            if result == COMM_SUCCESS:
                if not self._check_error(sid, what, error, check_alert):
                    return value
                last = f"status error {self._ph.getRxPacketError(error)}"
                corrupt += 1  # the servo saw a corrupted instruction
            else:
                corrupt += result == COMM_RX_CORRUPT
                last = self._ph.getTxRxResult(result)
        self.crc_errors += corrupt
        if corrupt == self.retries:
            exc = ServoCommError(f"{self._label(sid)}: {what}: corrupted packets (CRC errors) "
                                 f"on all {self.retries} attempts: {NOISE_HINT}", (sid,))
            exc.noise = True
            raise exc
        raise ServoCommError(f"{self._label(sid)}: {what} failed after {self.retries} "
                             f"attempts: {last}", (sid,))

    def _read(self, spec: ServoSpec, role: str, *, check_alert: bool = True) -> int:
        it = spec.model.role(role)
        ph, port = self._ph, self._port
        fn = {1: ph.read1ByteTxRx, 2: ph.read2ByteTxRx, 4: ph.read4ByteTxRx}[it.size]
        raw = self._txrx(spec.id, f"reading {it.name}", lambda: fn(port, spec.id, it.address),
                         check_alert=check_alert)
        return _signed(raw, it.size) if it.signed else raw

    def _write(self, spec: ServoSpec, role: str, value: int, *, check_alert: bool = True) -> None:
        it = spec.model.role(role)
        ph, port = self._ph, self._port
        fn = {1: ph.write1ByteTxRx, 2: ph.write2ByteTxRx, 4: ph.write4ByteTxRx}[it.size]
        raw = int(value) & ((1 << (8 * it.size)) - 1)
        self._txrx(spec.id, f"writing {it.name}={value}",
                   lambda: (None, *fn(port, spec.id, it.address, raw)), check_alert=check_alert)

    def _raise_hardware_error(self, sid: int) -> None:
        spec = self.map.by_id(sid)
        bits = 0
        if spec.model.role("hardware_error") is not None:
            try:
                bits = self._read(spec, "hardware_error", check_alert=False)
            except ServoError:
                bits = 0
        what = describe_hardware_error(bits) if bits else "alert (status unreadable)"
        raise ServoFaultError(f"{spec.label}: hardware error: {what}", sid, bits)

    def _torque_off_note(self) -> str:
        n = len(self.unconfirmed_torque_off)
        if n == len(self.map):
            return "torque off attempted, confirmed by no servo"
        if n:
            return (f"torque off attempted, not confirmed by "
                    f"{', '.join(self._label(i) for i in self.unconfirmed_torque_off)}")
        return "torque off"

    def _need_open(self) -> None:
        if not self.is_open:
            raise ServoError("the servo port is not open: call connect() first")

    # ------------------------------------------------------------------ setup
    @_guarded
    def connect(self) -> dict[int, int]:
        """Open the port, ping every servo and check its model number. Returns id -> model."""
        self.open()
        ph, port = self._ph, self._port
        self.power_on()
        missing, wrong = [], []
        for s in self.map.servos:
            try:
                number = self._txrx(s.id, "ping", lambda s=s: ph.ping(port, s.id))
            except ServoCommError:
                missing.append(s)
                continue
            self.models[s.id] = number
            if number != s.model.model_number:
                found = MODEL_BY_NUMBER.get(number)
                wrong.append(f"{s.label}: model number {number}"
                             f"{f' ({found.name})' if found else ''}, expected "
                             f"{s.model.model_number} ({s.model.name})")
        if missing:
            ids = tuple(s.id for s in missing)
            raise ServoCommError(
                f"no answer to ping after {self.retries} attempts from "
                f"{', '.join(s.label for s in missing)} on {self.port} at {self.baudrate} baud",
                ids)
        if wrong:
            raise ServoFaultError("wrong servo model: " + "; ".join(wrong))
        self.log(f"connected: {len(self.map)} servos answer on {self.port}")
        return dict(self.models)

    def power_on(self) -> None:
        """The map's ``[power]`` step (the OP3's OpenCR, id 200: address 24 <- 1), if any."""
        step = self.map.power
        if step is None:
            return
        ph, port = self._ph, self._port
        try:
            self._txrx(step.id, f"powering the servos (address {step.address} <- {step.value})",
                       lambda: (None, *ph.write1ByteTxRx(port, step.id, step.address,
                                                         step.value)), check_alert=False)
        except ServoCommError as exc:
            raise ServoCommError(f"the power board (id {step.id}) does not answer on "
                                 f"{self.port}: {exc}", (step.id,)) from None
        self.log(f"servo power on (id {step.id}, address {step.address} <- {step.value})")
        self.sleep(step.wait_s)  # op3_manager.cpp waits 100 ms before talking to the servos

    @_guarded
    def configure(self) -> None:
        """Torque off, position mode, limits and speed from the map (EEPROM only if changed)."""
        self._need_open()
        self.disable_torque(strict=True)
        for s in self.map.servos:
            m = s.model
            if m.role("operating_mode") is not None:
                self._ensure(s, "operating_mode", 3)
            if self.map.return_delay_us is not None:
                self._ensure(s, "return_delay", self.map.return_delay_us // 2)
            if self.write_limits:
                self._ensure(s, "min_limit", s.min_tick)
                self._ensure(s, "max_limit", s.max_tick)
            self._verify_mode(s)
            units = m.velocity_to_units(s.velocity_limit)
            if m.role("velocity_limit") is not None:
                if self._read(s, "velocity_limit") < units:
                    self._write(s, "velocity_limit", units)
            self._write(s, "speed", units)
        bad = [st for st in self.read_status() if not st.ok]
        if bad:
            st = bad[0]
            raise ServoFaultError("hardware error before start: " +
                                  "; ".join(b.describe() for b in bad), st.id, st.hardware_error)

    def _verify_mode(self, s: ServoSpec) -> None:
        """Drive Mode, Homing Offset and Profile Acceleration as the map assumes them."""
        if s.model.role("drive_mode") is not None:
            mode = self._read(s, "drive_mode")
            if mode & 0x01:
                raise ServoFaultError(f"{s.label}: Drive Mode {mode} has the reverse bit set: "
                                      f"the joint would turn the wrong way; clear it (or use "
                                      f"sign = {-int(s.sign)} and a cleared bit)", s.id)
            if mode & 0x04:
                self.log(f"{s.label}: writing drive_mode = {mode & ~0x04} (velocity-based "
                         f"profile; the map's velocity limits are rad/s)")
                self._write(s, "drive_mode", mode & ~0x04)
        if s.model.role("homing_offset") is not None:
            home = self._read(s, "homing_offset")
            if home != 0:
                raise ServoFaultError(f"{s.label}: Homing Offset is {home} ticks, the map "
                                      f"assumes 0 (calibrate with the map's offset, e.g. "
                                      f"imported from ROBOTIS offset.yaml); clear it first", s.id)
        if s.model.role("profile_acceleration") is not None:
            self._write(s, "profile_acceleration", 0)
            got = self._read(s, "profile_acceleration")
            if got != 0:
                raise ServoFaultError(f"{s.label}: Profile Acceleration reads {got} after "
                                      f"writing 0", s.id)

    def _ensure(self, spec: ServoSpec, role: str, value: int) -> None:
        if self._read(spec, role) != value:
            self.log(f"{spec.label}: writing {spec.model.role(role).name} = {value}")
            self._write(spec, role, value)

    @_guarded
    def enable_torque(self) -> None:
        """Hold the present positions (clamped into the limits), then torque on."""
        self._need_open()
        present = self.read_ticks()
        self._send_goal_ticks(present)
        for s in self.map.servos:
            self._write(s, "torque", 1)
        self.torque_on = True

    def disable_torque(self, strict: bool = False) -> tuple[int, ...]:
        """Torque off on every servo. Returns the ids that did not confirm (non-strict)."""
        if not self.is_open:
            return tuple(s.id for s in self.map.servos)
        failed = []
        for s in self.map.servos:
            try:
                self._write(s, "torque", 0, check_alert=False)  # an alert must not block it
            except (ServoError, OSError):
                if strict:
                    raise
                failed.append(s.id)
        self.torque_on = False
        self.unconfirmed_torque_off = tuple(failed)
        if failed:
            self.log("torque off not confirmed by " + ", ".join(self._label(i) for i in failed))
        return tuple(failed)

    def emergency_stop(self) -> None:
        """Best effort torque off: broadcast, then each servo once. Never raises."""
        port, ph = self._port, self._ph
        if port is None or ph is None or not getattr(port, "is_open", False):
            return
        port.is_using = False  # an interrupted transaction may have left the port busy
        sent = set()
        failed = []
        for s in self.map.servos:
            it = s.model.role("torque")
            if it.address not in sent:
                try:
                    ph.write1ByteTxOnly(port, P.BROADCAST_ID, it.address, 0)
                except Exception:  # noqa: BLE001
                    pass
                sent.add(it.address)
            try:
                result, error = ph.write1ByteTxRx(port, s.id, it.address, 0)
                if result != COMM_SUCCESS:
                    failed.append(s.id)
            except Exception:  # noqa: BLE001
                failed.append(s.id)
        self.torque_on = False
        self.unconfirmed_torque_off = tuple(failed)
        if failed:
            self.log("torque off not confirmed by " + ", ".join(self._label(i) for i in failed))

    # ------------------------------------------------------------------ goals
    def _send_goal_ticks(self, ticks: Mapping[int, int]) -> None:
        """THE place goals leave the driver: clamp to the map's limits, then sync write."""
        sdk = self._sdk
        if self.record is not None:
            sent = {s.id: s.clamp_ticks(ticks[s.id]) for s in self.map.servos if s.id in ticks}
            self.record.append((self.clock(), sent))
        for (addr, size), specs in self._goal_groups.items():
            group = sdk.GroupSyncWrite(self._port, self._ph, addr, size)
            for s in specs:
                if s.id not in ticks:
                    continue
                t = s.clamp_ticks(ticks[s.id])
                self._last_goal[s.id] = t
                group.addParam(s.id, list((t & ((1 << (8 * size)) - 1)).to_bytes(size, "little")))
            if not group.data_dict:
                continue
            result = None
            for attempt in range(self.retries):
                if attempt:
                    self.retry_count += 1
                result = group.txPacket()
                if result == COMM_SUCCESS:
                    break
            else:
                ids = tuple(s.id for s in specs)
                raise ServoCommError(f"sync write of goal positions failed after {self.retries} "
                                     f"attempts: {self._ph.getTxRxResult(result)}", ids)

    @_guarded
    def write_angles(self, angles: np.ndarray) -> dict[int, int]:
        """Send joint angles (S,) in map order (checked by the guard, without a speed check);
        returns the goal ticks actually sent."""
        self._need_open()
        self.guard.check(self.map.clamp(angles), what="pose")
        ticks = self.map.to_ticks(self.map.clamp(angles))
        goals = {s.id: int(t) for s, t in zip(self.map.servos, ticks, strict=True)}
        self._send_goal_ticks(goals)
        return goals

    # ------------------------------------------------------------------ reading
    @_guarded
    def read_ticks(self) -> dict[int, int]:
        """Present positions (ticks) of every servo."""
        self._need_open()
        return self._read_role_all("present")

    def read_angles(self) -> np.ndarray:
        t = self.read_ticks()
        return self.map.from_ticks(t[s.id] for s in self.map.servos)

    def _read_role_all(self, role: str) -> dict[int, int]:
        out: dict[int, int] = {}
        if self.map.protocol == 2.0:
            groups: dict[tuple[int, int, bool], list[ServoSpec]] = {}
            for s in self.map.servos:
                it = s.model.role(role)
                if it is not None:
                    groups.setdefault((it.address, it.size, it.signed), []).append(s)
            for (addr, size, signed), specs in groups.items():
                out.update(self._sync_read(specs, addr, size, signed, role))
        else:
            for s in self.map.servos:
                if s.model.role(role) is not None:
                    out[s.id] = self._read(s, role)
        return out

    def _sync_read(self, specs: list[ServoSpec], addr: int, size: int, signed: bool,
                   role: str) -> dict[int, int]:
        sdk = self._sdk
        group = sdk.GroupSyncRead(self._port, self._ph, addr, size)
        for s in specs:
            group.addParam(s.id)
        for attempt in range(self.retries):
            if attempt:
                self.retry_count += 1
                self.late_replies += 1
            self.transactions += 1
            result = group.txRxPacket()
            if result == COMM_SUCCESS:
                out = {}
                for s in specs:
                    raw = group.getData(s.id, addr, size)
                    out[s.id] = _signed(raw, size) if signed else raw
                return out
            self.crc_errors += result == COMM_RX_CORRUPT
        # The sync read keeps failing: ask each servo alone to find the culprit(s).
        out, dead, noisy = {}, [], []
        for s in specs:
            try:
                out[s.id] = self._read(s, role, check_alert=False)
            except ServoCommError as exc:
                (noisy if getattr(exc, "noise", False) else dead).append(s)
        if dead:
            raise ServoCommError(
                f"{', '.join(s.label for s in dead)} stopped answering (reading "
                f"{dead[0].model.role(role).name}, {self.retries} attempts)",
                tuple(s.id for s in dead))
        if noisy:
            raise ServoCommError(
                f"{', '.join(s.label for s in noisy)}: corrupted replies (CRC errors) on every "
                f"attempt: {NOISE_HINT}", tuple(s.id for s in noisy))
        return out

    @_guarded
    def read_status(self) -> list[ServoStatus]:
        """Hardware error status and temperature of every servo."""
        self._need_open()
        if self.map.protocol == 2.0:
            temps = self._read_role_all("temperature")
            errs = self._read_role_all("hardware_error")
        else:  # Protocol 1.0: the alert bits come with every status packet
            temps, errs = {}, {}
            ph, port = self._ph, self._port
            for s in self.map.servos:
                it = s.model.role("temperature")
                seen = [0]

                def call(s=s, it=it, seen=seen):
                    value, result, error = ph.read1ByteTxRx(port, s.id, it.address)
                    seen[0] = error
                    return value, result, error & ~_P1_HARDWARE_BITS

                temps[s.id] = self._txrx(s.id, "reading present_temperature", call,
                                         check_alert=False)
                errs[s.id] = seen[0] & _P1_HARDWARE_BITS
        return [ServoStatus(s.id, s.joint, errs.get(s.id, 0), temps.get(s.id))
                for s in self.map.servos]

    def check_status(self) -> list[ServoStatus]:
        """Read the status and raise :class:`ServoFaultError` on a fault or overheating, and
        (while torque should be on) on a servo whose torque went off by itself."""
        status = self.read_status()
        self._judge("hardware_error", {st.id: st.hardware_error for st in status})
        self._judge("temperature", {st.id: st.temperature for st in status
                                    if st.temperature is not None})
        if self.torque_on:
            self._judge("torque", self._read_role_all("torque"))
        return status

    #: What a stream's status cycles read, one item per cycle in turn (Protocol 2.0).
    STATUS_ITEMS = ("hardware_error", "torque", "temperature")

    def _check_status_item(self, k: int) -> None:
        """The ``k``-th status cycle of a stream: one item for every servo, judged."""
        if self.map.protocol != 2.0:  # the alert bits come with every status packet
            self.check_status()
            return
        role = self.STATUS_ITEMS[k % len(self.STATUS_ITEMS)]
        self._judge(role, self._read_role_all(role))

    def _judge(self, role: str, values: Mapping[int, int]) -> None:
        """Raise the fault that status ``values`` (id -> value of ``role``) show, if any."""
        for sid, v in values.items():
            if role == "hardware_error" and v:
                raise ServoFaultError(f"{self._label(sid)}: hardware error: "
                                      f"{describe_hardware_error(v)}", sid, v)
            if role == "temperature" and v > self.map.temperature_limit:
                raise ServoFaultError(f"{self._label(sid)}: temperature {v} C exceeds the "
                                      f"map's limit {self.map.temperature_limit:g} C", sid)
            if role == "torque" and self.torque_on and not v:
                spec = self.map.by_id(sid)
                if spec.model.role("hardware_error") is not None:  # shut down by a fault?
                    self._judge("hardware_error",
                                {sid: self._read(spec, "hardware_error", check_alert=False)})
                raise ServoFaultError(f"{self._label(sid)}: torque went off by itself (the "
                                      f"servo rebooted or lost power)", sid, critical=False)

    # ------------------------------------------------------------------ streaming
    def _check_rate(self, rate_hz: float | None) -> float:
        """The control rate, refused when outside (0, 1000] Hz or faster than the bus."""
        rate = float(rate_hz if rate_hz is not None else self.map.rate_hz)
        if not (math.isfinite(rate) and 0.0 < rate <= MAX_RATE_HZ):
            raise ServoError(f"control rate must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate:g}")
        cycle = self.cycle_time_estimate()
        if cycle > 1.0 / rate:
            raise ServoError(f"a control rate of {rate:g} Hz leaves {1000.0 / rate:.1f} ms per "
                             f"cycle, but a cycle (sync write + sync read of {len(self.map)} "
                             f"servos at {self.baudrate} baud, {self.bus_latency_ms():g} ms USB "
                             f"latency) takes about {cycle * 1000:.1f} ms: use at most "
                             f"{math.floor(1.0 / cycle):d} Hz")
        return rate

    def bus_latency_ms(self) -> float:
        """USB latency (ms) a read waits: the emulator's, the adapter's, or the SDK default."""
        if _is_bus(self.port):
            return float(getattr(self.port, "latency_ms", 0.0))
        found = latency_timer_of(str(self.port))
        if found is not None:
            return found
        return float(self.latency_timer_ms if self.latency_timer_ms is not None
                     else SDK_LATENCY_MS)

    def cycle_time_estimate(self) -> float:
        """Seconds of one stream cycle on the wire: goal sync write, position sync read."""
        n = len(self.map)
        if self.map.protocol == 2.0:  # header 7 + inst 1 + params + CRC 2 (+ status 11 + data)
            write = 10 + 4 + n * 5
            read = 10 + 4 + n + n * (11 + 4)
        else:
            write = 8 + n * 3
            read = n * (8 + 6 + 2)
        byte_s = 10.0 / self.baudrate
        delay = 2e-6 * (self.map.return_delay_us or 0) * n
        return (write + read) * byte_s + delay + self.bus_latency_ms() / 1000.0

    @_guarded
    def plan(self, angles: np.ndarray, fps: float, *, rate_hz: float | None = None,
             approach_s: float | None = None) -> Plan:
        """Plan and check a stream of frames (T, S) at ``fps``: read the present pose, add
        the safe-start approach (``approach_s``, default the map's), resample to the control
        rate, and pass every sample through the guard. Nothing moves; torque may be off."""
        self._need_open()
        frames = np.asarray(angles, dtype=float)
        if frames.ndim != 2 or frames.shape[1] != len(self.map):
            raise ServoError(f"angles must have shape (T, {len(self.map)}), got {frames.shape}")
        rate = self._check_rate(rate_hz)
        targets_raw = resample(frames, fps, rate)
        targets = self.map.clamp(targets_raw)
        present = self.read_ticks()
        here = self.map.clamp(self.map.from_ticks(present[s.id] for s in self.map.servos))
        duration = self.map.approach_s if approach_s is None else float(approach_s)
        if not (math.isfinite(duration) and duration >= 0):
            raise ServoError(f"approach duration must be >= 0 s, got {duration}")
        approach = approach_path(here, targets[0], duration, rate, self.map.velocity_limits)
        self.guard.check(here, what="the present pose")
        self.guard.check_path(approach, "approach from the present pose")
        self.guard.check_path(targets, "motion")
        return Plan(np.vstack([approach, targets]) if len(approach) else targets, rate,
                    len(approach), frames.shape[0],
                    int(np.count_nonzero(targets != targets_raw)))

    @_guarded
    def play(self, angles: np.ndarray, fps: float, *, rate_hz: float | None = None,
             settle: bool = True, settle_timeout: float = 5.0, tolerance: int = 1,
             approach_s: float | None = None,
             on_cycle: Callable[[int, dict[int, int]], None] | None = None) -> PlaybackReport:
        """Stream joint-angle frames (T, S) sampled at ``fps`` to the servos (torque on).

        :meth:`plan` first (safe start from the present pose over ``approach_s``, every
        sample checked), then :meth:`stream`. See :meth:`stream` for the rest.
        """
        self._need_torque()
        plan = self.plan(angles, fps, rate_hz=rate_hz, approach_s=approach_s)
        return self.stream(plan, settle=settle, settle_timeout=settle_timeout,
                           tolerance=tolerance, on_cycle=on_cycle)

    def _need_torque(self) -> None:
        self._need_open()
        if not self.torque_on:
            raise ServoError("torque is off: call enable_torque() (or use the driver as a "
                             "context manager) before play()")

    def _fault(self, exc: ServoFaultError, kind: str) -> None:
        """Apply the map's fault policy to a fault, then raise it."""
        if not exc.critical and self.map.faults.get(kind, "torque_off") == "hold":
            self.holding = True
            try:
                self._send_goal_ticks(self.read_ticks())  # stop where the servos are
            except ServoError:
                exc.critical = True  # cannot hold: turn torque off instead
                self.holding = False
            else:
                exc.args = (f"{exc.args[0]}; holding the pose with torque on",)
        else:
            exc.critical = True
        raise exc

    @_guarded
    def stream(self, plan: Plan, *, settle: bool = True, settle_timeout: float = 5.0,
               tolerance: int = 1,
               on_cycle: Callable[[int, dict[int, int]], None] | None = None) -> PlaybackReport:
        """Send a :class:`Plan` at its rate, every command velocity-limited and checked.

        The sample sent at each cycle is the one due at that time. After a cycle that
        overruns, the next starts at once with the sample then due: the deadlines missed are
        skipped, and the schedule is re-phased so that no two cycles go out closer than one
        period (no catch-up burst; the velocity limit holds per period). Each cycle makes
        one read: the present positions (a servo further than its ``tracking_error`` from
        its goal is a fault) or, every ``status_every`` cycles, one status item in turn
        (hardware error, torque, temperature). Faults follow the map's fault policy.
        With ``settle`` the final pose is held until every servo is within ``tolerance``
        ticks or ``settle_timeout`` passes; a servo then further than the map's
        ``settle_error`` from its last goal is a fault too.
        """
        self._need_torque()
        rate = plan.rate_hz
        dt = 1.0 / rate
        samples = plan.samples
        report = PlaybackReport(frames=plan.frames, rate_hz=rate, clamped=plan.clamped,
                                approach_cycles=plan.approach)
        retries0, late0 = self.retry_count, self.late_replies
        crc0, tx0 = self.crc_errors, self.transactions
        present = self._stream_read()
        cmd = self.map.clamp(self.map.from_ticks(present[s.id] for s in self.map.servos))
        vmax = self.map.velocity_limits
        track = self.map.tracking_errors
        start = t0 = self.clock()
        cycle = 0
        slot = 0  # index of the sample due now
        last_pos = present

        def step(target: np.ndarray) -> dict[int, int]:
            nonlocal cmd, cycle, slot, last_pos, start
            new = self.map.clamp(limit_step(cmd, target, vmax, dt))
            report.velocity_limited += int(np.count_nonzero(np.abs(new - target) > 1e-12))
            self.guard.check(new, previous=cmd, dt=dt, what=f"cycle {cycle}")
            cmd = new
            goals = self._write_angles_unguarded(cmd)
            if (cycle + 1) % self.status_every == 0:
                # a status cycle reads one status item instead of the positions: it costs
                # one read like every cycle, so a slow USB latency does not make it overrun
                try:
                    self._check_status_item((cycle + 1) // self.status_every - 1)
                except ServoFaultError as exc:
                    self._fault(exc, "tracking")
                pos = last_pos
            else:
                pos = last_pos = self._stream_read()
                self._check_tracking(pos, goals, track, report)
            if on_cycle is not None:
                on_cycle(cycle, pos)
            cycle += 1
            now = self.clock()
            nxt = slot + 1
            if now > start + nxt * dt + 1e-9:
                # late: start at once with the sample due now; the deadlines in between
                # are skipped (never sent in a burst to catch up)
                report.overruns += 1
                due = int(math.floor((now - start) / dt + 1e-9))
                report.skipped += max(0, due - nxt)
                nxt = max(nxt, due)
                start = now - nxt * dt  # re-phase: the next cycle is a full period away
            slot = nxt
            self.sleep(max(0.0, start + slot * dt - now))
            return pos

        pos = present
        while slot < len(samples):
            pos = step(samples[slot])
        final = samples[-1]
        final_goals = {s.id: int(t) for s, t in zip(self.map.servos, self.map.to_ticks(final),
                                                    strict=True)}
        if settle:
            # finish the velocity-limited approach, then wait for the servos to arrive
            gap = float(np.max(np.abs(final - cmd) / vmax)) if len(vmax) else 0.0
            for _ in range(int(math.ceil(gap * rate)) + 1):
                if np.allclose(cmd, final, atol=1e-12):
                    break
                pos = step(final)
            deadline = self.clock() + settle_timeout
            while True:
                if all(abs(pos[i] - g) <= tolerance for i, g in final_goals.items()):
                    report.settled = True
                    break
                if self.clock() >= deadline:
                    break
                self.sleep(dt)
                pos = self.read_ticks()
            try:
                self.check_status()
            except ServoFaultError as exc:
                self._fault(exc, "tracking")
            if not report.settled:
                self._check_settled(pos, final, settle_timeout)
        report.cycles = cycle
        report.duration = self.clock() - t0
        report.retries = self.retry_count - retries0
        report.late_replies = self.late_replies - late0
        report.crc_errors = self.crc_errors - crc0
        report.transactions = self.transactions - tx0
        report.final_goal = final_goals
        report.final_present = dict(pos)
        self.log(report.summary())
        if report.crc_errors > max(CRC_ERRORS_TOLERATED,
                                   CRC_ERROR_RATE_LIMIT * report.transactions):
            exc = ServoCommError(f"{report.crc_errors} of {report.transactions} transactions "
                                 f"had corrupted packets (CRC errors): {NOISE_HINT}")
            exc.critical = False  # the motion completed; torque goes off as usual
            raise exc
        return report

    def _check_tracking(self, pos: Mapping[int, int], goals: Mapping[int, int],
                        track: np.ndarray, report: PlaybackReport) -> None:
        """A servo further than its ``tracking_error`` from its goal is a fault."""
        err = np.abs(self.map.from_ticks(pos[s.id] for s in self.map.servos)
                     - self.map.from_ticks(goals[s.id] for s in self.map.servos))
        report.max_tracking_error = max(report.max_tracking_error,
                                        max(abs(pos[i] - goals[i]) for i in goals))
        bad = np.flatnonzero(err > track)
        if bad.size:
            i = int(bad[np.argmax(err[bad])])
            s = self.map.servos[i]
            self._fault(ServoFaultError(
                f"{s.label}: {np.degrees(err[i]):.0f} deg from its goal, over the map's "
                f"tracking error {np.degrees(track[i]):.0f} deg (blocked, or not following)",
                s.id, critical=False), "tracking")

    def _check_settled(self, pos: Mapping[int, int], final: np.ndarray,
                       settle_timeout: float) -> None:
        """After the settle wait, a servo further than ``settle_error`` from its last goal
        fails the run (a jammed joint that did not need to move far)."""
        err = np.abs(self.map.from_ticks(pos[s.id] for s in self.map.servos) - final)
        i = int(np.argmax(err))
        if err[i] > self.map.settle_error:
            s = self.map.servos[i]
            self._fault(ServoFaultError(
                f"{s.label}: {np.degrees(err[i]):.1f} deg from its last goal {settle_timeout:g} "
                f"s after the motion, over the map's settle_error "
                f"{np.degrees(self.map.settle_error):.1f} deg (blocked or overloaded)",
                s.id, critical=False), "tracking")

    def _stream_read(self) -> dict[int, int]:
        """Present positions; a reply that needed a retry is fatal under the map's
        ``late_reply = "torque_off"`` policy (with "hold" the retry is the hold)."""
        late = self.late_replies
        pos = self.read_ticks()
        if self.late_replies > late and self.map.faults.get("late_reply") == "torque_off":
            raise ServoCommError("a servo reply was late (fault policy late_reply = "
                                 "torque_off)")
        return pos

    def _write_angles_unguarded(self, angles: np.ndarray) -> dict[int, int]:
        """Like :meth:`write_angles` without the guard (used inside guarded loops)."""
        ticks = self.map.to_ticks(self.map.clamp(angles))
        goals = {s.id: int(t) for s, t in zip(self.map.servos, ticks, strict=True)}
        self._send_goal_ticks(goals)
        return goals

    @_guarded
    def reboot(self, servo_id: int) -> int:
        """Reboot one servo (clears its hardware error; torque comes back off). Returns the
        hardware error status it reports afterwards (0 = clear)."""
        self._need_open()
        spec = self.map.by_id(servo_id)
        ph, port = self._ph, self._port
        if self.map.protocol != 2.0:
            raise ServoError("reboot is a Protocol 2.0 instruction")
        self._txrx(spec.id, "reboot", lambda: (None, *ph.reboot(port, spec.id)),
                   check_alert=False)
        self.sleep(0.5)  # the servo boots
        self._txrx(spec.id, "ping", lambda: ph.ping(port, spec.id), check_alert=False)
        return self._read(spec, "hardware_error", check_alert=False)


def _signed(raw: int, size: int) -> int:
    bits = 8 * size
    raw &= (1 << bits) - 1
    return raw - (1 << bits) if raw >= 1 << (bits - 1) else raw


# ---------------------------------------------------------------------- scanning
@dataclass(frozen=True)
class FoundServo:
    id: int
    model_number: int
    firmware: int | None
    baudrate: int

    @property
    def model_name(self) -> str:
        m = MODEL_BY_NUMBER.get(self.model_number)
        return m.name if m else f"unknown model {self.model_number}"


def scan_bus(port: object, *, protocol: float = 2.0,
             baudrates: Iterable[int] = (2_000_000, 1_000_000, 57_600),
             ids: Iterable[int] | None = None,
             latency_timer_ms: float | None = None) -> list[FoundServo]:
    """Find servos: broadcast ping (Protocol 2.0) or a ping per id (1.0), per baud rate."""
    sdk = require_sdk()
    found: list[FoundServo] = []
    for baud in baudrates:
        if _is_bus(port):
            ph = port.port_handler("mock", latency_timer_ms)
        else:
            ph = make_port_handler(str(port), latency_timer_ms)
        ph.baudrate = baud
        try:
            ok = ph.openPort()
        except Exception as exc:
            raise ServoCommError(f"cannot open servo port {port}: {exc}") from exc
        if not ok:
            raise ServoCommError(f"cannot open servo port {port} at {baud} baud")
        pk = sdk.PacketHandler(protocol)
        try:
            if protocol == 2.0 and ids is None:
                data, result = pk.broadcastPing(ph)
                for sid, (number, fw) in sorted((data or {}).items()):
                    found.append(FoundServo(sid, number, fw, baud))
            else:
                for sid in (ids if ids is not None else range(0, 253)):
                    number, result, _ = pk.ping(ph, sid)
                    if result == COMM_SUCCESS:
                        found.append(FoundServo(sid, number, None, baud))
        finally:
            ph.closePort()
    return found
