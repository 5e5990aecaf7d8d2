"""One transaction with one servo, retried a bounded number of times, its status judged.

:class:`ServoLink` wraps an open dynamixel-sdk port and packet handler for the servos of a
:class:`ServoMap`. Every call either returns the servo's answer or raises a typed error
naming the servo: :class:`ServoCommError` when it stays silent or every reply is corrupted
(electrical noise: ``noise`` set), :class:`ServoFaultError` when it refuses a command or
raises a hardware alert. The counters a stream reports (:class:`LinkCounters`) are shared
with the driver, which outlives any one open port.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from . import packets as P
from .control_table import describe_hardware_error
from .errors import ServoCommError, ServoError, ServoFaultError
from .servo_map import ServoMap
from .servo_spec import ServoSpec

COMM_SUCCESS = 0
COMM_RX_CORRUPT = -3002  # dynamixel_sdk.robotis_def: a reply arrived with a bad CRC
NOISE_HINT = ("electrical noise or a wiring problem: check the cable and its connectors, "
              "the bus power supply and the ground")


@dataclass
class LinkCounters:
    """Running totals over every transaction of a driver."""

    retries: int = 0  # attempts after the first
    transactions: int = 0  # attempts, each one packet out (and its replies in)
    crc_errors: int = 0  # corrupted replies (or instructions the servo saw corrupted)
    late_replies: int = 0  # sync reads that needed a retry


def signed(raw: int, size: int) -> int:
    """A ``size``-byte register value read as two's complement."""
    bits = 8 * size
    raw &= (1 << bits) - 1
    return raw - (1 << bits) if raw >= 1 << (bits - 1) else raw


@dataclass
class ServoLink:
    """Bounded-retry transactions with the servos of ``map`` over an open SDK port.

    ``port`` (a ``PortHandler``) and ``ph`` (a ``PacketHandler``) are dynamixel-sdk objects
    (untyped, hence ``Any``), ``sdk`` the ``dynamixel_sdk`` module (for its group classes);
    ``retries`` is the number of attempts per transaction.
    """

    map: ServoMap
    port: Any
    ph: Any
    sdk: Any
    retries: int
    counters: LinkCounters

    def label(self, sid: int) -> str:
        return self.map.label_of(sid)

    def _check_error(self, sid: int, what: str, error: int, check_alert: bool) -> bool:
        """True if the status error asks for a retry; raises on a refusal or an alert."""
        if self.map.protocol == 2.0:
            num = error & 0x7F
            if num == P.ERR_CRC:
                return True
            if num:
                raise ServoFaultError(f"{self.label(sid)}: {what} refused: "
                                      f"{self.ph.getRxPacketError(num)}", sid)
            if check_alert and error & P.ALERT_BIT:
                self.raise_hardware_error(sid)
            return False
        if error & P.P1_ERR_CHECKSUM:
            return True
        if check_alert and error & P.P1_HARDWARE_BITS:
            bits = error & P.P1_HARDWARE_BITS
            raise ServoFaultError(f"{self.label(sid)}: hardware error: "
                                  f"{describe_hardware_error(bits)}", sid, bits)
        refused = error & ~P.P1_HARDWARE_BITS
        if refused:
            raise ServoFaultError(f"{self.label(sid)}: {what} refused: "
                                  f"{self.ph.getRxPacketError(refused)}", sid)
        return False

    def txrx(self, sid: int, what: str, call: Callable[[], tuple[Any, ...]], *,
             check_alert: bool = True) -> Any:
        """Run an SDK call returning (value..., result, error) with bounded retries."""
        last = None
        corrupt = 0
        c = self.counters
        for attempt in range(self.retries):
            if attempt:
                c.retries += 1
            c.transactions += 1
            out = call()
            value, result, error = (out[0] if len(out) == 3 else None), out[-2], out[-1]
            if result == COMM_SUCCESS:
                if not self._check_error(sid, what, error, check_alert):
                    return value
                last = f"status error {self.ph.getRxPacketError(error)}"
                corrupt += 1  # the servo saw a corrupted instruction
            else:
                corrupt += result == COMM_RX_CORRUPT
                last = self.ph.getTxRxResult(result)
        c.crc_errors += corrupt
        if corrupt == self.retries:
            exc = ServoCommError(f"{self.label(sid)}: {what}: corrupted packets (CRC errors) "
                                 f"on all {self.retries} attempts: {NOISE_HINT}", (sid,))
            exc.noise = True
            raise exc
        raise ServoCommError(f"{self.label(sid)}: {what} failed after {self.retries} "
                             f"attempts: {last}", (sid,))

    def ping(self, sid: int, *, check_alert: bool = True) -> int:
        """The model number ``sid`` answers a ping with."""
        return int(self.txrx(sid, "ping", lambda: self.ph.ping(self.port, sid),
                             check_alert=check_alert))

    def write_byte(self, sid: int, what: str, address: int, value: int, *,
                   check_alert: bool = True) -> None:
        """Write one byte at ``address`` of servo (or board) ``sid``."""
        self.txrx(sid, what, lambda: (None, *self.ph.write1ByteTxRx(self.port, sid, address,
                                                                    value)),
                  check_alert=check_alert)

    def read(self, spec: ServoSpec, role: str, *, check_alert: bool = True) -> int:
        """The value of ``role``'s item of one servo (sign-extended when signed)."""
        it = spec.model.role_item(role)
        ph, port = self.ph, self.port
        fn = {1: ph.read1ByteTxRx, 2: ph.read2ByteTxRx, 4: ph.read4ByteTxRx}[it.size]
        raw = self.txrx(spec.id, f"reading {it.name}", lambda: fn(port, spec.id, it.address),
                        check_alert=check_alert)
        return signed(raw, it.size) if it.signed else int(raw)

    def write(self, spec: ServoSpec, role: str, value: int, *, check_alert: bool = True) -> None:
        """Write ``value`` to ``role``'s item of one servo."""
        it = spec.model.role_item(role)
        ph, port = self.ph, self.port
        fn = {1: ph.write1ByteTxRx, 2: ph.write2ByteTxRx, 4: ph.write4ByteTxRx}[it.size]
        raw = int(value) & ((1 << (8 * it.size)) - 1)
        self.txrx(spec.id, f"writing {it.name}={value}",
                  lambda: (None, *fn(port, spec.id, it.address, raw)), check_alert=check_alert)

    def raise_hardware_error(self, sid: int) -> None:
        """Raise the :class:`ServoFaultError` of an alert, naming the status bits if readable."""
        spec = self.map.by_id(sid)
        bits = 0
        if spec.model.role("hardware_error") is not None:
            try:
                bits = self.read(spec, "hardware_error", check_alert=False)
            except ServoError:
                bits = 0
        what = describe_hardware_error(bits) if bits else "alert (status unreadable)"
        raise ServoFaultError(f"{spec.label}: hardware error: {what}", sid, bits)
