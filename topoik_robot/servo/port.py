"""Opening a servo port: a serial device (exclusively) or a bus emulator, and its USB latency.

A port is a device path (``/dev/ttyUSB0``) or a bus emulator. The emulator is known here only
by its shape (:class:`BusEmulator`: ``port_handler()``, ``now()``, ``sleep()``,
``latency_ms``), so nothing on the driver side imports it. Both kinds of port end up as a
real dynamixel-sdk ``PortHandler`` subclass (:func:`latency_timer_handler_class`) whose
packet timeouts can follow a shortened USB latency timer instead of the SDK's fixed 16 ms.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any, Protocol, TypeGuard

from .._cache import memoize
from .errors import ServoCommError, require_sdk

SDK_LATENCY_MS = 16.0  # dynamixel_sdk port_handler.LATENCY_TIMER, the FTDI default


class BusEmulator(Protocol):
    """What the driver side needs of a bus emulator (:class:`~.emulator.MockBus`)."""

    latency_ms: float  # emulated USB latency of the adapter

    def port_handler(self, port_name: str = ..., latency_timer_ms: float | None = ...) -> Any:
        """A dynamixel-sdk ``PortHandler`` plugged into the emulator."""

    def now(self) -> float:
        """The bus clock, seconds."""

    def sleep(self, dt: float) -> None:
        """Wait ``dt`` seconds on the bus clock."""


def is_emulator(port: object) -> TypeGuard[BusEmulator]:
    """A bus emulator (anything with ``port_handler()``) rather than a device path."""
    return callable(getattr(port, "port_handler", None))


def port_timing(port: object) -> tuple[Callable[[], float], Callable[[float], None]]:
    """The clock and sleep a driver of ``port`` keeps time with: the emulator's, else wall time."""
    if is_emulator(port):
        return port.now, port.sleep
    return time.monotonic, time.sleep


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


def bus_latency_ms(port: object, latency_timer_ms: float | None) -> float:
    """USB latency (ms) a read waits: the emulator's, the adapter's, or the SDK default."""
    if is_emulator(port):
        return float(getattr(port, "latency_ms", 0.0))
    found = latency_timer_of(str(port))
    if found is not None:
        return found
    return float(latency_timer_ms if latency_timer_ms is not None else SDK_LATENCY_MS)


@memoize(1)
def latency_timer_handler_class() -> type:
    """The SDK's ``PortHandler`` with a pluggable serial device and latency timer.

    Subclasses implement ``open_serial()``; ``latency_timer_ms`` (None: the SDK's 16 ms)
    sets the packet timeout. Built on first use, since it needs the SDK.
    """
    sdk = require_sdk()

    # mypy cannot see a base class imported at run time (the SDK is an optional extra)
    class LatencyTimerPortHandler(sdk.PortHandler):  # type: ignore[name-defined]
        """A ``PortHandler`` whose ``setupPort`` opens ``open_serial()``."""

        latency_timer_ms: float | None = None
        # set by the SDK's PortHandler.__init__
        is_open: bool
        ser: Any
        baudrate: int
        port_name: str
        tx_time_per_byte: float
        packet_start_time: float
        packet_timeout: float

        def open_serial(self) -> Any:
            raise NotImplementedError

        def setupPort(self, cflag_baud: int) -> bool:  # noqa: N802 - SDK name
            if self.is_open:
                self.closePort()
            self.ser = self.open_serial()
            self.is_open = True
            self.ser.reset_input_buffer()
            self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
            return True

        def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 - SDK name
            if self.latency_timer_ms is None:
                return super().setPacketTimeout(packet_length)
            self.packet_start_time = self.getCurrentTime()
            self.packet_timeout = (self.tx_time_per_byte * packet_length
                                   + self.latency_timer_ms * 2.0 + 2.0)
            return None

    return LatencyTimerPortHandler


@memoize(1)
def _exclusive_handler_class() -> type:
    class ExclusivePortHandler(latency_timer_handler_class()):  # type: ignore[misc]  # built at run time
        """The SDK's handler, opening the device exclusively (no second program on the bus)."""

        def open_serial(self) -> Any:
            import serial  # noqa: PLC0415 - pyserial comes with the servo extra

            return serial.Serial(port=self.port_name, baudrate=self.baudrate,
                                 bytesize=serial.EIGHTBITS, timeout=0, exclusive=True)

    return ExclusivePortHandler


def make_port_handler(port_name: str, latency_timer_ms: float | None = None) -> Any:
    """A dynamixel-sdk PortHandler; ``latency_timer_ms`` overrides the SDK's 16 ms."""
    require_sdk()
    if not os.path.exists(port_name):
        raise ServoCommError(f"{port_name}: no such port; use --port mock for a dry run")
    handler = _exclusive_handler_class()(port_name)
    handler.latency_timer_ms = latency_timer_ms
    return handler


def open_port(port: object, baudrate: int, latency_timer_ms: float | None = None) -> Any:
    """An open SDK ``PortHandler`` of a device path or a bus emulator at ``baudrate``."""
    if is_emulator(port):
        handler = port.port_handler("mock", latency_timer_ms)
    else:
        handler = make_port_handler(str(port), latency_timer_ms)
    handler.baudrate = baudrate
    try:
        ok = handler.openPort()  # opens at handler.baudrate
    except Exception as exc:  # serial.SerialException, OSError, ...
        raise ServoCommError(f"cannot open servo port {port}: {exc}") from exc
    if not ok:
        raise ServoCommError(f"cannot open servo port {port} at {baudrate} baud")
    return handler
