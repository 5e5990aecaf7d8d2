"""Dynamixel Protocol 1.0 instructions of the emulator (AX-12A), as a dispatch table.

PING, READ, WRITE, REG_WRITE, ACTION, RESET, SYNC_WRITE. The status packet carries the
error bits (checksum, range, angle limit, instruction) and the alarm bits (voltage,
overheating, overload) of the servo.
"""

from __future__ import annotations

from collections.abc import Callable

from .. import packets as P
from .request import Request, run, unicast_read, write_each
from .servo import MockServo

#: Protocol 2.0 error numbers (what MockServo returns) -> Protocol 1.0 error bits.
P1_ERROR_BITS = {P.ERR_DATA_RANGE: P.P1_ERR_RANGE, P.ERR_DATA_LENGTH: P.P1_ERR_RANGE,
                 P.ERR_ACCESS: P.P1_ERR_RANGE, P.ERR_DATA_LIMIT: P.P1_ERR_ANGLE_LIMIT,
                 P.ERR_INSTRUCTION: P.P1_ERR_INSTRUCTION, P.ERR_CRC: P.P1_ERR_CHECKSUM,
                 P.ERR_RESULT_FAIL: P.P1_ERR_RANGE}


def status(req: Request, servo: MockServo, error: int, params: bytes = b"") -> None:
    level = servo.get("status_return_level")
    if req.inst != P.INST_PING and (level == 0 or (level == 1 and req.inst != P.INST_READ)):
        return
    bits = P1_ERROR_BITS.get(error, 0) | (servo.hardware_error & P.P1_HARDWARE_BITS)
    req.bus.send(servo, P.build_packet1(servo.id, bits, params))


def ping(req: Request) -> None:
    if req.unicast:
        status(req, req.targets[0], 0)


def read(req: Request) -> None:
    unicast_read(req, status, 2, lambda prm: (prm[0], prm[1]))


def write(req: Request) -> None:
    write_each(req, status, 2, lambda prm: (prm[0], prm[1:]))


def action(req: Request) -> None:
    for s in req.targets:
        if s.registered is not None:
            s.write(*s.registered, req.t, req.bus.goal_writes)
            s.registered = None
        if req.unicast:
            status(req, s, 0)


def reset(req: Request) -> None:
    for s in req.targets:
        if req.unicast:
            status(req, s, 0)
        s.factory_reset(keep_id=False, keep_baud=False)


def sync_write(req: Request) -> None:
    prm = req.params
    if req.unicast or len(prm) < 2:
        return
    addr, length = prm[0], prm[1]
    body, step = prm[2:], 1 + length
    for k in range(0, len(body) - step + 1, step):
        s = next((x for x in req.targets if x.id == body[k]), None)
        if s is not None:
            s.write(addr, body[k + 1:k + step], req.t, req.bus.goal_writes)


HANDLERS: dict[int, Callable[[Request], None]] = {
    P.INST_PING: ping, P.INST_READ: read, P.INST_WRITE: write, P.INST_REG_WRITE: write,
    P.INST_ACTION: action, P.INST_FACTORY_RESET: reset, P.INST_SYNC_WRITE: sync_write,
}


def dispatch(req: Request) -> None:
    run(req, HANDLERS, status)
