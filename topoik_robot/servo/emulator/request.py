"""One instruction packet as a protocol handler sees it."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .. import packets as P

if TYPE_CHECKING:
    from .bus import MockBus
    from .servo import MockServo


@dataclass(frozen=True)
class Request:
    """``targets``: the addressed servos (all listeners for a broadcast), in ID order;
    ``listeners``: every powered servo at the bus's baud rate; ``t``: bus time (s)."""

    bus: MockBus
    packet: P.Packet
    targets: list[MockServo]
    listeners: list[MockServo]
    t: float

    @property
    def unicast(self) -> bool:
        return self.packet.id != P.BROADCAST_ID

    @property
    def params(self) -> bytes:
        return self.packet.params

    @property
    def inst(self) -> int:
        return self.packet.inst

    def listener(self, dxl_id: int) -> MockServo | None:
        return next((s for s in self.listeners if s.id == dxl_id), None)


def run(req: Request, handlers: Mapping[int, Callable[[Request], None]],
        status: Callable[..., None]) -> None:
    """Dispatch by instruction; a CRC error or an unknown instruction gets its status."""
    if not req.packet.crc_ok:
        if req.unicast:
            status(req, req.targets[0], P.ERR_CRC)
        return
    handler = handlers.get(req.inst)
    if handler is not None:
        handler(req)
    elif req.unicast:
        status(req, req.targets[0], P.ERR_INSTRUCTION)


def unicast_read(req: Request, status: Callable[..., None], n_params: int,
                 where: Callable[[bytes], tuple[int, int]]) -> None:
    """READ: one servo answers ``(address, length)`` of its table, decoded by ``where``."""
    if not req.unicast:
        return
    s = req.targets[0]
    if len(req.params) != n_params:
        status(req, s, P.ERR_DATA_LENGTH)
        return
    err, data = s.read(*where(req.params))
    status(req, s, err, data)


def write_each(req: Request, status: Callable[..., None], min_params: int,
               where: Callable[[bytes], tuple[int, bytes]],
               registered_item: str | None = None) -> None:
    """WRITE (applied now) or REG_WRITE (checked now, applied by ACTION) on the targets;
    ``where`` decodes ``(address, data)``, ``registered_item`` flags a registration."""
    prm = req.params
    if len(prm) < min_params:
        if req.unicast:
            status(req, req.targets[0], P.ERR_DATA_LENGTH)
        return
    addr, data = where(prm)
    for s in req.targets:
        if req.inst == P.INST_WRITE:
            err = s.write(addr, data, req.t, req.bus.goal_writes)
        else:
            err = s.check_write(addr, data)
            if err == 0:
                s.registered = (addr, data)
                if registered_item:
                    s.set(registered_item, 1)
        if req.unicast:
            status(req, s, err)
