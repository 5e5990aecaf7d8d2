"""Glue under dynamixel-sdk: a ``serial.Serial`` stand-in and a real ``PortHandler`` subclass.

:class:`MockSerial` offers the part of the ``serial.Serial`` interface that the SDK's
``PortHandler`` uses (``write``, non-blocking ``read``, ``in_waiting``,
``reset_input_buffer``, ``close``, ``baudrate``, ``is_open``); the handler from
:func:`mock_port_handler_class` installs it in ``openPort`` and reads the bus clock, so SDK
packet timeouts run in simulated time.
"""

from __future__ import annotations

import errno
from typing import TYPE_CHECKING

from ..errors import require_sdk

if TYPE_CHECKING:
    from .bus import MockBus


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
