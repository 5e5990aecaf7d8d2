"""A protocol-faithful Dynamixel bus emulator, for tests and dry runs without hardware.

The emulator sits *under* the real dynamixel-sdk: :class:`MockSerial` offers the part of the
``serial.Serial`` interface that the SDK's ``PortHandler`` uses (``write``, non-blocking
``read``, ``in_waiting``, ``reset_input_buffer``, ``close``, ``baudrate``, ``is_open``), and
:meth:`MockBus.port_handler` returns a real ``PortHandler`` subclass whose ``openPort``
installs it. The SDK therefore builds and parses every packet; the emulator parses the
instruction bytes itself (CRC-16 / checksum checked), updates per-ID control-table memory
and answers with status packets like a servo would:

* Protocol 2.0 (XM430-W350): PING (model number + firmware), READ, WRITE, REG_WRITE,
  ACTION, REBOOT, FACTORY_RESET, SYNC_READ (one status per ID in the requested order),
  SYNC_WRITE, BULK_READ, BULK_WRITE; broadcast rules (no status for broadcast writes;
  every servo answers a broadcast PING in ID order); Status Return Level.
* Protocol 1.0 (AX-12A): PING, READ, WRITE, REG_WRITE, ACTION, RESET, SYNC_WRITE.
* Errors: CRC (checksum), data range, data length, access (EEPROM written with torque on,
  read-only items), data limit (goal outside the position limits), instruction; hardware
  alerts (bit 7 of ERR; the error bits for Protocol 1.0).
* Present Position moves toward Goal Position at the profile velocity (or the velocity
  limit when it is 0) in *simulated time*: the bus reads an injectable clock. With the
  default :class:`SimClock` nothing depends on wall time. Bytes on the wire advance the
  clock by their transmission time, the servos' return delay is honoured, and every empty
  read by the SDK advances it by ``poll_dt``, so an SDK timeout on a silent servo costs
  simulated milliseconds, not real ones.
* An unknown (or disconnected) ID stays silent.

* USB latency: a status packet reaches the host ``latency_ms`` after the servo sent it
  (default 16 ms, the FTDI latency timer's default, which the SDK also assumes), as on a
  real USB adapter; tests may pass ``latency_ms=0``.
* A power board (``[power]`` of a servo map, the OP3's OpenCR): the servos stay silent
  until the host writes the power value to it.
* One host at a time: opening the port twice fails, like an exclusively opened device.

Fault injection: :meth:`MockBus.drop_replies`, :meth:`MockBus.corrupt_replies`,
:meth:`MockBus.corrupt_instructions`, :meth:`MockBus.set_hardware_error`,
:meth:`MockBus.set_temperature`, :meth:`MockBus.disconnect` (now or at a simulated time),
and :meth:`MockBus.inject` for command-line specs (``reboot:13@1.0``, ``block:14@0.5``,
``unplug@1.0``, ``crc:0.01``).
"""

from __future__ import annotations

import errno
import random
import re
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from . import packets as P
from .control_table import SERVO_MODELS, ServoModel, baud_code, baud_of
from .errors import ServoError, require_sdk

FTDI_LATENCY_MS = 16.0  # the FTDI latency timer's default (and dynamixel_sdk's LATENCY_TIMER)
BLOCKED_OVERLOAD_S = 1.0  # a blocked servo pushing this long...
BLOCKED_OVERLOAD_TICKS = 100  # ...this far from its goal (~9 deg) raises its overload error
OVERLOAD_BIT = 0x20  # XM430 Hardware Error Status bit 5: overload


class MockBusError(ServoError):
    """The bus emulator was set up wrongly (bad protocol, duplicate id, bad fault spec)."""


class SimClock:
    """Simulated time in seconds; advances only when told (``advance``/``sleep``)."""

    def __init__(self, start: float = 0.0) -> None:
        self.t = float(start)

    def __call__(self) -> float:
        return self.t

    def now(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        if dt > 0:
            self.t += dt

    def sleep(self, dt: float) -> None:
        self.advance(dt)


@dataclass
class GoalWrite:
    """One attempt to write Goal Position, as the emulator saw it."""

    time: float
    id: int
    value: int
    accepted: bool
    error: int  # Protocol 2.0 error number, 0 when accepted


class MockServo:
    """One emulated servo: control-table memory, motion and fault state."""

    def __init__(self, dxl_id: int, model: ServoModel, present: int | None = None,
                 baudrate: int | None = None) -> None:
        self.model = model
        self.mem = model.defaults()
        self._set("id", dxl_id)
        if baudrate is not None:
            self._set("baud_rate", baud_code(model, baudrate))
        pos = model.center_tick if present is None else int(present)
        self._pos = float(pos)
        self._set("present_position", pos)
        self._set("goal_position", pos)
        self.hw_error_p1 = 0  # Protocol 1.0 models keep alerts outside the table
        self.online = True
        self.offline_at: float | None = None
        self.registered: tuple[int, bytes] | None = None
        self.last_error = 0
        self.blocked_since: float | None = None  # injected: the joint cannot move
        self.pushing_since: float | None = None  # blocked and far from the goal since
        self._t: float | None = None

    # ------------------------------------------------------------------ memory
    def _item(self, name: str):
        return self.model.item(name)

    def get(self, name: str) -> int:
        it = self._item(name)
        return it.decode(self.mem[it.address:it.end])

    def _set(self, name: str, value: int) -> None:
        it = self._item(name)
        self.mem[it.address:it.end] = it.encode(value)

    def set(self, name: str, value: int) -> None:
        """Back door for tests: set an item with no protocol checks."""
        self._set(name, value)
        if name == "present_position":
            self._pos = float(value)

    @property
    def id(self) -> int:
        return self.get("id")

    @property
    def baudrate(self) -> float:
        return baud_of(self.model, self.get("baud_rate"))

    @property
    def torque(self) -> bool:
        return bool(self.get("torque_enable"))

    @property
    def present(self) -> int:
        return self.get("present_position")

    @property
    def goal(self) -> int:
        return self.get("goal_position")

    @property
    def hardware_error(self) -> int:
        if self.model.role("hardware_error") is not None:
            return self.get("hardware_error_status")
        return self.hw_error_p1

    @hardware_error.setter
    def hardware_error(self, bits: int) -> None:
        if self.model.role("hardware_error") is not None:
            self._set("hardware_error_status", bits)
        else:
            self.hw_error_p1 = bits
        if bits & self.get("shutdown"):
            self._set("torque_enable", 0)

    # ------------------------------------------------------------------ motion
    def _speed_ticks(self) -> float:
        m = self.model
        speed_item = m.role("speed")
        units = self.get(speed_item.name) if speed_item else 0
        vlim = m.role("velocity_limit")
        cap = self.get(vlim.name) if vlim else m.max_speed_units
        if units <= 0:
            units = cap if vlim else m.max_speed_units
        units = min(units, cap) if cap > 0 else units
        return units * m.velocity_unit * m.ticks_per_rad

    def update(self, t: float) -> None:
        """Advance the servo to time ``t`` (seconds)."""
        if self.offline_at is not None and t >= self.offline_at:
            self.online = False
            self.offline_at = None
        if self._t is None:
            self._t = t
        dt = max(0.0, t - self._t)
        self._t = t
        goal = float(self.goal)
        moving = False
        if self.blocked_since is not None:
            if not self.torque or abs(goal - self._pos) <= BLOCKED_OVERLOAD_TICKS:
                self.pushing_since = None
            elif self.pushing_since is None:
                self.pushing_since = t
            elif t - self.pushing_since > BLOCKED_OVERLOAD_S:
                self.hardware_error = self.hardware_error | OVERLOAD_BIT
            dt = 0.0
        if self.torque and dt > 0:
            step = self._speed_ticks() * dt
            d = goal - self._pos
            self._pos = goal if abs(d) <= step else self._pos + step * (1 if d > 0 else -1)
        if self.torque and abs(goal - self._pos) > 1e-9:
            moving = True
        self._set("present_position", int(round(self._pos)))
        self._set("moving", 1 if moving else 0)
        if self.model.name == "XM430-W350":
            self._set("realtime_tick", int(t * 1000) % 32768)

    # ------------------------------------------------------------------ access
    def read(self, address: int, length: int) -> tuple[int, bytes]:
        if length <= 0 or address < 0 or address + length > self.model.table_size:
            return P.ERR_ACCESS, b""
        return 0, bytes(self.mem[address:address + length])

    def check_write(self, address: int, data: bytes) -> int:
        """Protocol 2.0 error number a write would get (0 = accepted)."""
        m = self.model
        end = address + len(data)
        if not data or address < 0 or end > m.table_size:
            return P.ERR_ACCESS
        a = address
        while a < end:
            it = m.item_at(a)
            if it is None:
                return P.ERR_ACCESS
            if it.address != a or it.end > end:
                return P.ERR_DATA_LENGTH
            if not it.writable:
                return P.ERR_ACCESS
            if it.address < m.eeprom_end and self.torque and not m.eeprom_writable_with_torque:
                return P.ERR_ACCESS
            value = it.decode(data[it.address - address:it.end - address])
            if (it.lo is not None and value < it.lo) or (it.hi is not None and value > it.hi):
                return P.ERR_DATA_RANGE
            if it.name == "goal_position" and not self._goal_within_limits(value):
                return P.ERR_DATA_LIMIT
            a = it.end
        return 0

    def _goal_within_limits(self, value: int) -> bool:
        m = self.model
        lo_it, hi_it = m.role("min_limit"), m.role("max_limit")
        op = m.role("operating_mode")
        if op is not None and self.get(op.name) not in (3,):
            return True  # limits apply to position control mode only
        lo, hi = self.get(lo_it.name), self.get(hi_it.name)
        if m.protocol == 1.0 and lo == 0 and hi == 0:
            return True  # wheel mode
        return lo <= value <= hi

    def write(self, address: int, data: bytes, t: float, log: list[GoalWrite] | None = None
              ) -> int:
        """Apply a write atomically; returns the Protocol 2.0 error number (0 = done)."""
        err = self.check_write(address, data)
        goal = self.model.role("goal")
        if log is not None and address <= goal.address and address + len(data) >= goal.end:
            off = goal.address - address
            log.append(GoalWrite(t, self.id, goal.decode(data[off:off + goal.size]), err == 0, err))
        self.last_error = err
        if err:
            return err
        self.mem[address:address + len(data)] = data
        torque_item = self.model.role("torque")
        if torque_item.address >= address and torque_item.address < address + len(data):
            if self.torque and self.hardware_error & self.get("shutdown"):
                self._set("torque_enable", 0)  # shut down: torque stays off until reboot
        return 0

    def reboot(self) -> None:
        self.hardware_error = 0
        self._set("torque_enable", 0)
        self._set("goal_position", int(round(self._pos)))
        self.registered = None

    def factory_reset(self, keep_id: bool, keep_baud: bool) -> None:
        sid, baud = self.get("id"), self.get("baud_rate")
        self.mem = self.model.defaults()
        self._set("id", sid if keep_id else 1)
        if keep_baud:
            self._set("baud_rate", baud)
        self._set("present_position", int(round(self._pos)))
        self._set("goal_position", int(round(self._pos)))


class MockSerial:
    """The ``serial.Serial`` surface dynamixel-sdk's PortHandler touches, backed by a bus."""

    def __init__(self, bus: MockBus, port: str, baudrate: int) -> None:
        self.bus = bus
        self.port = port
        self.baudrate = baudrate
        self.timeout = 0
        self.is_open = True
        self.bytesize = 8

    def _check(self) -> None:
        if not self.is_open:
            raise OSError("mock serial port is closed")
        self.bus.run_events()
        if self.bus.unplugged:
            raise OSError(errno.EIO, "Input/output error (the adapter was unplugged)")

    def write(self, data) -> int:
        self._check()
        raw = bytes(data)
        self.bus.host_write(raw, self.baudrate)
        return len(raw)

    def read(self, size: int = 1) -> bytes:
        self._check()
        return self.bus.host_read(size)

    @property
    def in_waiting(self) -> int:
        return self.bus.pending()

    def reset_input_buffer(self) -> None:
        self.bus.flush_output()

    def reset_output_buffer(self) -> None:
        pass

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.is_open = False

    def open(self) -> None:
        self.is_open = True


class MockBus:
    """A Dynamixel bus with emulated servos. See the module docstring."""

    def __init__(self, protocol: float = 2.0, baudrate: int = 1_000_000,
                 clock: Callable[[], float] | None = None, *, wire_time: bool = True,
                 poll_dt: float = 1e-4, latency_ms: float = FTDI_LATENCY_MS) -> None:
        if protocol not in (1.0, 2.0):
            raise MockBusError(f"protocol must be 1.0 or 2.0, got {protocol}")
        if not latency_ms >= 0:
            raise MockBusError(f"latency_ms must be >= 0, got {latency_ms}")
        self.latency_ms = float(latency_ms)
        self.protocol = float(protocol)
        self.baudrate = int(baudrate)
        self.clock = clock if clock is not None else SimClock()
        self.wire_time = wire_time
        self.poll_dt = poll_dt
        self.servos: list[MockServo] = []
        self._in = bytearray()
        self._out = bytearray()
        # logs
        self.tx_log: list[bytes] = []  # every host write, as written
        self.rx_log: list[bytes] = []  # every status packet sent back
        self.instructions: list[P.Packet] = []  # every instruction packet parsed
        self.goal_writes: list[GoalWrite] = []
        # faults
        self._drop: dict[int, int] = {}
        self._corrupt: dict[int, int] = {}
        self._corrupt_instructions = 0
        self.serial: MockSerial | None = None
        self._later: list[tuple[float, bytes]] = []  # status bytes still in the USB adapter
        self._events: list[tuple[float, Callable[[], None]]] = []
        self.unplugged = False
        self.crc_rate = 0.0
        self._rng = random.Random(0)
        self.power: tuple[int, int, int] | None = None  # (board id, address, value)
        self.power_mem = bytearray(256)

    def __repr__(self) -> str:
        return (f"MockBus(protocol={self.protocol}, baudrate={self.baudrate}, "
                f"servos={[s.id for s in self.servos]})")

    def __str__(self) -> str:
        return "mock"

    # ------------------------------------------------------------------ setup
    def add_servo(self, dxl_id: int, model: str | ServoModel = "XM430-W350",
                  present: int | None = None) -> MockServo:
        if isinstance(model, str) and model not in SERVO_MODELS:
            raise MockBusError(f"unknown servo model {model!r}; known: {', '.join(SERVO_MODELS)}")
        m = SERVO_MODELS[model] if isinstance(model, str) else model
        if m.protocol != self.protocol:
            raise MockBusError(f"{m.name} speaks protocol {m.protocol}, the bus {self.protocol}")
        if self.find(dxl_id) is not None:
            raise MockBusError(f"a servo with id {dxl_id} is already on the bus")
        s = MockServo(dxl_id, m, present=present, baudrate=self.baudrate)
        s.update(self.now())
        self.servos.append(s)
        return s

    @classmethod
    def from_servo_map(cls, servo_map, clock: Callable[[], float] | None = None,
                       present: Mapping[int, int] | None = None, **kwargs) -> MockBus:
        """A bus holding exactly the servos of a :class:`ServoMap`, at their centre ticks."""
        bus = cls(protocol=servo_map.protocol, baudrate=servo_map.baudrate, clock=clock, **kwargs)
        for s in servo_map.servos:
            bus.add_servo(s.id, s.model, present=(present or {}).get(s.id))
        step = getattr(servo_map, "power", None)
        if step is not None:
            bus.power = (step.id, step.address, step.value)
        return bus

    @property
    def powered(self) -> bool:
        """Servo power is on (always, without a power board)."""
        return self.power is None or self.power_mem[self.power[1]] == self.power[2]

    def find(self, dxl_id: int) -> MockServo | None:
        for s in self.servos:
            if s.id == dxl_id:
                return s
        return None

    def servo(self, dxl_id: int) -> MockServo:
        s = self.find(dxl_id)
        if s is None:
            raise MockBusError(f"no servo with id {dxl_id} on the mock bus")
        s.update(self.now())
        return s

    # ------------------------------------------------------------------ time
    def now(self) -> float:
        return float(self.clock())

    def time_ms(self) -> float:
        return self.now() * 1000.0

    def _advance(self, dt: float) -> None:
        adv = getattr(self.clock, "advance", None)
        if adv is not None and dt > 0:
            adv(dt)

    @property
    def simulated(self) -> bool:
        return hasattr(self.clock, "advance")

    # ------------------------------------------------------------------ SDK glue
    def open_serial(self, port: str = "mock", baudrate: int | None = None) -> MockSerial:
        if self.serial is not None and self.serial.is_open:
            raise OSError(errno.EBUSY, "the mock port is already open (opened exclusively)")
        if self.unplugged:
            raise OSError(errno.ENOENT, "no such port (the mock adapter is unplugged)")
        self.serial = MockSerial(self, port, baudrate or self.baudrate)
        self._in.clear()
        self._out.clear()
        self._later.clear()
        return self.serial

    def port_handler(self, port_name: str = "mock", latency_timer_ms: float | None = None):
        """A real dynamixel-sdk ``PortHandler`` whose ``openPort`` plugs into this bus."""
        return mock_port_handler_class()(self, port_name, latency_timer_ms)

    # ------------------------------------------------------------------ wire
    def _release(self) -> None:
        """Move the status bytes whose USB latency has passed to the host's buffer."""
        if not self._later:
            return
        now = self.now()
        while self._later and self._later[0][0] <= now + 1e-12:
            self._out.extend(self._later.pop(0)[1])

    def pending(self) -> int:
        self._release()
        return len(self._out)

    def flush_output(self) -> None:
        self._out.clear()
        self._later.clear()

    def host_read(self, size: int) -> bytes:
        self._release()
        if not self._out:
            if self._later and self.simulated:  # waiting for the adapter: jump to it
                self._advance(max(self.poll_dt, self._later[0][0] - self.now()))
            else:
                self._advance(self.poll_dt)  # the SDK is polling: time passes
            return b""
        n = min(size, len(self._out))
        data = bytes(self._out[:n])
        del self._out[:n]
        return data

    def host_write(self, data: bytes, baudrate: float) -> None:
        self.run_events()
        self.tx_log.append(bytes(data))
        if self._corrupt_instructions and len(data) > 3:
            self._corrupt_instructions -= 1
            data = bytearray(data)
            data[-3] ^= 0x5A  # last parameter byte: the servo's CRC check fails
            data = bytes(data)
        if self.wire_time:
            self._advance(len(data) * 10.0 / baudrate)
        header = P.HEADER2 if self.protocol == 2.0 else P.HEADER1
        if self._in and data.startswith(header):
            self._in.clear()  # a stale partial packet: a servo would have timed out
        self._in.extend(data)
        parse = P.parse_packet2 if self.protocol == 2.0 else P.parse_packet1
        while self._in:
            pkt, used = parse(bytes(self._in))
            if used == 0:
                break
            del self._in[:used]
            if pkt is not None:
                self.instructions.append(pkt)
                self._dispatch(pkt, baudrate)

    def _listeners(self, baudrate: float) -> list[MockServo]:
        t = self.now()
        out = []
        powered = self.powered
        for s in self.servos:
            s.update(t)
            if powered and s.online and abs(s.baudrate - baudrate) <= 0.03 * baudrate:
                out.append(s)
        return sorted(out, key=lambda s: s.id)

    def _send(self, servo: MockServo, packet: bytes) -> None:
        sid = servo.id
        if self._drop.get(sid, 0) > 0:
            self._drop[sid] -= 1
            return
        if self._corrupt.get(sid, 0) > 0 or (self.crc_rate and
                                             self._rng.random() < self.crc_rate):
            if self._corrupt.get(sid, 0) > 0:
                self._corrupt[sid] -= 1
            packet = bytearray(packet)
            packet[-1] ^= 0xFF  # breaks the CRC / checksum
            packet = bytes(packet)
        if self.wire_time and self.serial is not None:
            self._advance(servo.get("return_delay_time") * 2e-6
                          + len(packet) * 10.0 / self.serial.baudrate)
        self._send_raw(packet)

    # ------------------------------------------------------------------ dispatch
    def _dispatch_power_board(self, pkt: P.Packet) -> None:
        """The power board (Protocol 2.0): PING, READ and WRITE of its memory."""
        bid = self.power[0]
        if not pkt.crc_ok:
            return
        prm = pkt.params
        if pkt.inst == P.INST_PING:
            self._send_raw(P.build_status2(bid, 0, bytes([0, 0, 0])))
        elif pkt.inst == P.INST_WRITE and len(prm) >= 3:
            addr = prm[0] | prm[1] << 8
            self.power_mem[addr:addr + len(prm) - 2] = prm[2:]
            self._send_raw(P.build_status2(bid, 0))
        elif pkt.inst == P.INST_READ and len(prm) == 4:
            addr, n = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            self._send_raw(P.build_status2(bid, 0, bytes(self.power_mem[addr:addr + n])))

    def _send_raw(self, packet: bytes) -> None:
        self.rx_log.append(packet)
        if self.latency_ms > 0:
            self._later.append((self.now() + self.latency_ms / 1000.0, packet))
        else:
            self._out.extend(packet)

    def _dispatch(self, pkt: P.Packet, baudrate: float) -> None:
        if self.power is not None and pkt.id == self.power[0] and self.protocol == 2.0:
            self._dispatch_power_board(pkt)
            return
        listeners = self._listeners(baudrate)
        if pkt.id == P.BROADCAST_ID:
            targets = listeners
        else:
            targets = [s for s in listeners if s.id == pkt.id]
        if not targets:
            return
        if self.protocol == 2.0:
            self._dispatch2(pkt, targets, listeners)
        else:
            self._dispatch1(pkt, targets)

    def _status2(self, servo: MockServo, inst: int, error: int, params: bytes = b"") -> None:
        level = servo.get("status_return_level")
        if inst != P.INST_PING and (level == 0 or (level == 1 and inst not in
                                                   (P.INST_READ, P.INST_SYNC_READ,
                                                    P.INST_BULK_READ))):
            return
        if servo.hardware_error:
            error |= P.ALERT_BIT
        self._send(servo, P.build_status2(servo.id, error, params))

    def _dispatch2(self, pkt: P.Packet, targets: list[MockServo], listeners: list[MockServo]
                   ) -> None:
        t = self.now()
        unicast = pkt.id != P.BROADCAST_ID
        prm = pkt.params
        if not pkt.crc_ok:
            if unicast:
                self._status2(targets[0], pkt.inst, P.ERR_CRC)
            return
        inst = pkt.inst
        if inst == P.INST_PING:
            for s in targets:  # broadcast ping: every servo answers, in ID order
                number = s.get("model_number")
                self._status2(s, inst, 0, bytes([number & 0xFF, number >> 8,
                                                 s.get("firmware_version")]))
        elif inst == P.INST_READ:
            if not unicast:
                return
            s = targets[0]
            if len(prm) != 4:
                self._status2(s, inst, P.ERR_DATA_LENGTH)
                return
            err, data = s.read(prm[0] | prm[1] << 8, prm[2] | prm[3] << 8)
            self._status2(s, inst, err, data)
        elif inst in (P.INST_WRITE, P.INST_REG_WRITE):
            if len(prm) < 3:
                if unicast:
                    self._status2(targets[0], inst, P.ERR_DATA_LENGTH)
                return
            addr, data = prm[0] | prm[1] << 8, prm[2:]
            for s in targets:
                if inst == P.INST_WRITE:
                    err = s.write(addr, data, t, self.goal_writes)
                else:
                    err = s.check_write(addr, data)
                    if err == 0:
                        s.registered = (addr, data)
                        s._set("registered_instruction", 1)
                if unicast:
                    self._status2(s, inst, err)
        elif inst == P.INST_ACTION:
            for s in targets:
                err = 0
                if s.registered is not None:
                    addr, data = s.registered
                    err = s.write(addr, data, t, self.goal_writes)
                    s.registered = None
                    s._set("registered_instruction", 0)
                if unicast:
                    self._status2(s, inst, err)
        elif inst == P.INST_REBOOT:
            for s in targets:
                if unicast:
                    self._status2(s, inst, 0)
                s.reboot()
        elif inst == P.INST_FACTORY_RESET:
            option = prm[0] if prm else 0xFF
            for s in targets:
                if unicast:
                    self._status2(s, inst, 0)
                s.factory_reset(keep_id=option in (0x01, 0x02), keep_baud=option == 0x02)
        elif inst == P.INST_SYNC_READ:
            if unicast or len(prm) < 5:
                return
            addr, length = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            for sid in prm[4:]:  # one status per ID, in the requested order
                s = next((x for x in listeners if x.id == sid), None)
                if s is not None:
                    err, data = s.read(addr, length)
                    self._status2(s, inst, err, data)
        elif inst == P.INST_SYNC_WRITE:
            if unicast or len(prm) < 4:
                return
            addr, length = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            body = prm[4:]
            step = 1 + length
            for k in range(0, len(body) - step + 1, step):
                s = next((x for x in listeners if x.id == body[k]), None)
                if s is not None:
                    s.write(addr, body[k + 1:k + step], t, self.goal_writes)
        elif inst == P.INST_BULK_READ:
            if unicast:
                return
            for k in range(0, len(prm) - 4, 5):
                sid = prm[k]
                addr, length = prm[k + 1] | prm[k + 2] << 8, prm[k + 3] | prm[k + 4] << 8
                s = next((x for x in listeners if x.id == sid), None)
                if s is not None:
                    err, data = s.read(addr, length)
                    self._status2(s, inst, err, data)
        elif inst == P.INST_BULK_WRITE:
            if unicast:
                return
            k = 0
            while k + 5 <= len(prm):
                sid = prm[k]
                addr, length = prm[k + 1] | prm[k + 2] << 8, prm[k + 3] | prm[k + 4] << 8
                data = prm[k + 5:k + 5 + length]
                s = next((x for x in listeners if x.id == sid), None)
                if s is not None:
                    s.write(addr, data, t, self.goal_writes)
                k += 5 + length
        else:
            if unicast:
                self._status2(targets[0], inst, P.ERR_INSTRUCTION)

    # Protocol 1.0 ---------------------------------------------------------
    _P1_ERR = {P.ERR_DATA_RANGE: P.P1_ERR_RANGE, P.ERR_DATA_LENGTH: P.P1_ERR_RANGE,
               P.ERR_ACCESS: P.P1_ERR_RANGE, P.ERR_DATA_LIMIT: P.P1_ERR_ANGLE_LIMIT,
               P.ERR_INSTRUCTION: P.P1_ERR_INSTRUCTION, P.ERR_CRC: P.P1_ERR_CHECKSUM,
               P.ERR_RESULT_FAIL: P.P1_ERR_RANGE}

    def _status1(self, servo: MockServo, inst: int, error: int, params: bytes = b"") -> None:
        level = servo.get("status_return_level")
        if inst != P.INST_PING and (level == 0 or (level == 1 and inst != P.INST_READ)):
            return
        bits = self._P1_ERR.get(error, 0) | (servo.hardware_error & 0x25)
        self._send(servo, P.build_packet1(servo.id, bits, params))

    def _dispatch1(self, pkt: P.Packet, targets: list[MockServo]) -> None:
        t = self.now()
        unicast = pkt.id != P.BROADCAST_ID
        prm, inst = pkt.params, pkt.inst
        if not pkt.crc_ok:
            if unicast:
                self._status1(targets[0], inst, P.ERR_CRC)
            return
        if inst == P.INST_PING:
            if unicast:
                self._status1(targets[0], inst, 0)
        elif inst == P.INST_READ:
            if unicast:
                s = targets[0]
                if len(prm) != 2:
                    self._status1(s, inst, P.ERR_DATA_LENGTH)
                    return
                err, data = s.read(prm[0], prm[1])
                self._status1(s, inst, err, data)
        elif inst in (P.INST_WRITE, P.INST_REG_WRITE):
            if len(prm) < 2:
                if unicast:
                    self._status1(targets[0], inst, P.ERR_DATA_LENGTH)
                return
            for s in targets:
                if inst == P.INST_WRITE:
                    err = s.write(prm[0], prm[1:], t, self.goal_writes)
                else:
                    err = s.check_write(prm[0], prm[1:])
                    if err == 0:
                        s.registered = (prm[0], prm[1:])
                if unicast:
                    self._status1(s, inst, err)
        elif inst == P.INST_ACTION:
            for s in targets:
                if s.registered is not None:
                    s.write(*s.registered, t, self.goal_writes)
                    s.registered = None
                if unicast:
                    self._status1(s, inst, 0)
        elif inst == P.INST_FACTORY_RESET:
            for s in targets:
                if unicast:
                    self._status1(s, inst, 0)
                s.factory_reset(keep_id=False, keep_baud=False)
        elif inst == P.INST_SYNC_WRITE:
            if unicast or len(prm) < 2:
                return
            addr, length = prm[0], prm[1]
            body = prm[2:]
            step = 1 + length
            for k in range(0, len(body) - step + 1, step):
                s = next((x for x in targets if x.id == body[k]), None)
                if s is not None:
                    s.write(addr, body[k + 1:k + step], t, self.goal_writes)
        else:
            if unicast:
                self._status1(targets[0], inst, P.ERR_INSTRUCTION)

    # ------------------------------------------------------------------ faults
    def drop_replies(self, dxl_id: int, count: int = 1) -> None:
        """Swallow the next ``count`` status packets of a servo."""
        self._drop[dxl_id] = self._drop.get(dxl_id, 0) + count

    def corrupt_replies(self, dxl_id: int, count: int = 1) -> None:
        """Flip the last byte (CRC / checksum) of the next ``count`` status packets."""
        self._corrupt[dxl_id] = self._corrupt.get(dxl_id, 0) + count

    def corrupt_instructions(self, count: int = 1) -> None:
        """Corrupt a byte of the next ``count`` host packets: servos see a CRC error."""
        self._corrupt_instructions += count

    def set_hardware_error(self, dxl_id: int, bits: int) -> None:
        """Raise hardware error status bits (e.g. 0x20 overload); shutdown bits drop torque."""
        self.servo(dxl_id).hardware_error = bits

    def set_temperature(self, dxl_id: int, celsius: int) -> None:
        s = self.servo(dxl_id)
        s._set("present_temperature", int(celsius))
        if celsius > s.get("temperature_limit"):
            s.hardware_error = s.hardware_error | 0x04

    def disconnect(self, dxl_id: int, at: float | None = None) -> None:
        """The servo goes silent now, or once the simulated clock reaches ``at`` seconds."""
        s = self.servo(dxl_id)
        if at is None:
            s.online = False
        else:
            s.offline_at = float(at)

    def reconnect(self, dxl_id: int) -> None:
        s = self.find(dxl_id)
        if s is None:
            raise MockBusError(f"no servo with id {dxl_id} on the mock bus")
        s.online = True
        s.offline_at = None

    def at(self, t: float, action: Callable[[], None]) -> None:
        """Run ``action`` once the bus clock reaches ``t`` seconds."""
        self._events.append((float(t), action))
        self._events.sort(key=lambda e: e[0])

    def run_events(self) -> None:
        now = self.now()
        while self._events and self._events[0][0] <= now:
            self._events.pop(0)[1]()

    def block(self, dxl_id: int, at: float | None = None) -> None:
        """The servo's joint jams (now or at ``at`` s): it stops moving, and after
        pushing for a second it reports an overload."""
        s = self.servo(dxl_id)

        def jam() -> None:
            s.update(self.now())
            s.blocked_since = self.now()

        jam() if at is None else self.at(at, jam)

    def reboot_servo(self, dxl_id: int, at: float | None = None) -> None:
        """The servo reboots by itself (brown-out): torque off, error cleared."""
        s = self.servo(dxl_id)

        def boot() -> None:
            s.update(self.now())
            s.reboot()

        boot() if at is None else self.at(at, boot)

    def unplug(self, at: float | None = None) -> None:
        """The USB adapter disappears: every port access raises ``OSError``."""
        def pull() -> None:
            self.unplugged = True

        pull() if at is None else self.at(at, pull)

    _FAULT = re.compile(r"^(?:(reboot|block):(\d+)@([0-9.]+)|(unplug)@([0-9.]+)|"
                        r"(crc):([0-9.]+))$")

    @classmethod
    def parse_fault(cls, spec: str) -> tuple[str, int | None, float]:
        """(kind, servo id or None, time or probability) of a command-line fault spec."""
        m = cls._FAULT.match(spec.strip())
        bad = MockBusError(f"bad mock fault {spec!r}: use reboot:ID@T, block:ID@T, unplug@T "
                           f"or crc:P (T in seconds, P in [0, 1])")
        if m is None:
            raise bad
        try:
            if m.group(1):
                return m.group(1), int(m.group(2)), float(m.group(3))
            if m.group(4):
                return "unplug", None, float(m.group(5))
            p = float(m.group(7))
        except ValueError:
            raise bad from None
        if not 0.0 <= p <= 1.0:
            raise bad
        return "crc", None, p

    def inject(self, spec: str, offset: float = 0.0) -> None:
        """A fault from a command-line spec; times are seconds after ``offset``.

        ``reboot:ID@T`` the servo reboots, ``block:ID@T`` its joint jams, ``unplug@T`` the
        adapter goes away, ``crc:P`` each status packet is corrupted with probability P.
        """
        kind, sid, value = self.parse_fault(spec)
        if kind == "crc":
            self.crc_rate = value
        elif kind == "unplug":
            self.unplug(at=offset + value)
        else:
            (self.reboot_servo if kind == "reboot" else self.block)(sid, at=offset + value)

    # ------------------------------------------------------------------ views
    def positions(self) -> dict[int, int]:
        t = self.now()
        for s in self.servos:
            s.update(t)
        return {s.id: s.present for s in self.servos}

    def goals_of(self, dxl_id: int) -> list[int]:
        return [g.value for g in self.goal_writes if g.id == dxl_id]

    def clear_logs(self) -> None:
        self.tx_log.clear()
        self.rx_log.clear()
        self.instructions.clear()
        self.goal_writes.clear()


_PORT_HANDLER_CLASS = None


def mock_port_handler_class():
    """The ``PortHandler`` subclass for a :class:`MockBus` (built lazily: needs the SDK)."""
    global _PORT_HANDLER_CLASS
    if _PORT_HANDLER_CLASS is not None:
        return _PORT_HANDLER_CLASS
    sdk = require_sdk()

    class MockPortHandler(sdk.PortHandler):
        """A real SDK PortHandler; ``openPort`` installs a :class:`MockSerial`.

        Packet timeouts use the bus clock (simulated time with a :class:`SimClock`), and
        ``latency_timer_ms`` (default: the SDK's 16 ms) can be shortened.
        """

        def __init__(self, bus: MockBus, port_name: str = "mock",
                     latency_timer_ms: float | None = None) -> None:
            super().__init__(port_name)
            self.bus = bus
            self.baudrate = bus.baudrate
            self.latency_timer_ms = latency_timer_ms

        def setupPort(self, cflag_baud):  # noqa: N802 - SDK name
            if self.is_open:
                self.closePort()
            self.ser = self.bus.open_serial(self.port_name, self.baudrate)
            self.is_open = True
            self.ser.reset_input_buffer()
            self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
            return True

        def getCurrentTime(self):  # noqa: N802 - SDK name; milliseconds
            return self.bus.time_ms()

        def setPacketTimeout(self, packet_length):  # noqa: N802 - SDK name
            if self.latency_timer_ms is None:
                return super().setPacketTimeout(packet_length)
            self.packet_start_time = self.getCurrentTime()
            self.packet_timeout = (self.tx_time_per_byte * packet_length
                                   + self.latency_timer_ms * 2.0 + 2.0)
            return None

    _PORT_HANDLER_CLASS = MockPortHandler
    return MockPortHandler


def wall_clock() -> float:
    """Real time in seconds (for a dry run paced like the hardware)."""
    return time.monotonic()

