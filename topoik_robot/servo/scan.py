"""Finding the servos on a bus, without a servo map: ping at each baud rate."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from .control_table import MODEL_BY_NUMBER
from .errors import require_sdk
from .link import COMM_SUCCESS
from .packets import MAX_ID
from .port import open_port, port_timing
from .servo_spec import PowerStep


@dataclass(frozen=True)
class FoundServo:
    """A servo that answered a ping."""

    id: int
    model_number: int
    firmware: int | None  # only a broadcast ping (Protocol 2.0) reports it
    baudrate: int

    @property
    def model_name(self) -> str:
        m = MODEL_BY_NUMBER.get(self.model_number)
        return m.name if m else f"unknown model {self.model_number}"


def scan_bus(port: object, *, protocol: float = 2.0,
             baudrates: Iterable[int] = (2_000_000, 1_000_000, 57_600),
             ids: Iterable[int] | None = None,
             latency_timer_ms: float | None = None,
             power: PowerStep | None = None) -> list[FoundServo]:
    """Find servos: broadcast ping (Protocol 2.0) or a ping per id (1.0), per baud rate.

    ``port`` is a device path or a bus emulator. ``power`` (a map's ``[power]`` step, as
    :func:`.configure.power_on` runs it) is written first at each baud rate, so servos fed
    by a power board (the OP3's) answer; a board that does not answer is passed over.
    """
    sdk = require_sdk()
    _, sleep = port_timing(port)
    found: list[FoundServo] = []
    for baud in baudrates:
        ph = open_port(port, baud, latency_timer_ms)
        pk = sdk.PacketHandler(protocol)
        try:
            if power is not None:
                result, _ = pk.write1ByteTxRx(ph, power.id, power.address, power.value)
                if result == COMM_SUCCESS:
                    sleep(power.wait_s)
            if protocol == 2.0 and ids is None:
                data, result = pk.broadcastPing(ph)
                for sid, (number, fw) in sorted((data or {}).items()):
                    found.append(FoundServo(sid, number, fw, baud))
            else:
                for sid in (ids if ids is not None else range(MAX_ID[protocol] + 1)):
                    number, result, _ = pk.ping(ph, sid)
                    if result == COMM_SUCCESS:
                        found.append(FoundServo(sid, number, None, baud))
        finally:
            ph.closePort()
    return found
