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

from ..._cache import memoize
from ..port import latency_timer_handler_class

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

    def write(self, data: bytes | bytearray) -> int:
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


@memoize(1)
def mock_port_handler_class() -> type:
    """The ``PortHandler`` subclass for a :class:`MockBus` (built lazily: needs the SDK)."""

    class MockPortHandler(latency_timer_handler_class()):  # type: ignore[misc]  # built at run time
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

        def open_serial(self) -> MockSerial:
            return self.bus.open_serial(self.port_name, self.baudrate)

        def getCurrentTime(self) -> float:  # noqa: N802 - SDK name; milliseconds
            return self.bus.time_ms()

    return MockPortHandler
