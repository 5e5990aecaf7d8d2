"""Streaming a motion at a fixed control rate: plan it, check it, play it on its clock.

:func:`make_plan` resamples the frames to the control rate and puts the safe-start approach
from the present pose in front; every sample passes the :class:`PoseGuard` before anything
moves. :func:`run_stream` then sends the plan cycle by cycle through a :class:`StreamIO`
(the driver's bus operations), so the schedule lives here and the bus in the driver:

* each cycle sends the sample due at that time, velocity-limited and checked again;
* a late cycle skips the deadlines it missed and re-phases the schedule, so no two cycles
  go out closer than one period (no catch-up burst; the velocity limit holds per period);
* each cycle makes one read: the present positions, or every ``status_every`` cycles one
  status item in turn, so a status cycle costs no more than any other;
* at the end the final pose is held until the servos arrive or a timeout passes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import NoReturn

import numpy as np

from .errors import ServoCommError, ServoError, ServoFaultError
from .guard import PoseGuard
from .link import NOISE_HINT, LinkCounters
from .servo_map import ServoMap
from .servo_spec import MAX_RATE_HZ
from .trajectory import approach_path, limit_step, resample

CRC_ERROR_RATE_LIMIT = 0.001  # corrupted replies per transaction that fail a run...
CRC_ERRORS_TOLERATED = 5  # ...beyond a few (a single glitch is retried and forgotten)

Ticks = dict[int, int]  # servo id -> ticks


@dataclass
class Plan:
    """A checked stream: the safe-start approach then the motion, at ``rate_hz``."""

    samples: np.ndarray  # (N, S) joint angles, radians
    rate_hz: float
    approach: int  # the first ``approach`` samples go from the present pose to frame 0
    frames: int
    clamped: int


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
    final_goal: Ticks = field(default_factory=dict)
    final_present: Ticks = field(default_factory=dict)

    @property
    def final_error(self) -> Ticks:
        return {i: self.final_present[i] - g for i, g in self.final_goal.items()
                if i in self.final_present}

    def summary(self) -> str:
        worst = max((abs(e) for e in self.final_error.values()), default=0)
        return (f"{self.frames} frames -> {self.cycles} cycles at {self.rate_hz:g} Hz in "
                f"{self.duration:.2f} s; clamped {self.clamped}, velocity-limited "
                f"{self.velocity_limited}, overruns {self.overruns} (skipped {self.skipped} "
                f"deadlines), retries {self.retries}, CRC errors {self.crc_errors}; "
                f"final error max {worst} ticks ({'settled' if self.settled else 'not settled'})")

    def add_counters(self, before: LinkCounters, after: LinkCounters) -> None:
        """The transactions the stream made: ``after`` minus ``before``."""
        self.retries = after.retries - before.retries
        self.late_replies = after.late_replies - before.late_replies
        self.crc_errors = after.crc_errors - before.crc_errors
        self.transactions = after.transactions - before.transactions

    def noise_error(self) -> ServoCommError | None:
        """The error of a stream with more corrupted packets than a glitch explains."""
        if self.crc_errors <= max(CRC_ERRORS_TOLERATED,
                                  CRC_ERROR_RATE_LIMIT * self.transactions):
            return None
        err = ServoCommError(f"{self.crc_errors} of {self.transactions} transactions "
                             f"had corrupted packets (CRC errors): {NOISE_HINT}")
        err.critical = False  # the motion completed; torque goes off as usual
        return err


# ---------------------------------------------------------------------- rate and plan
def cycle_time_estimate(servo_map: ServoMap, baudrate: int, latency_ms: float) -> float:
    """Seconds of one stream cycle on the wire: goal sync write, position sync read."""
    n = len(servo_map)
    if servo_map.protocol == 2.0:  # header 7 + inst 1 + params + CRC 2 (+ status 11 + data)
        write = 10 + 4 + n * 5
        read = 10 + 4 + n + n * (11 + 4)
    else:
        write = 8 + n * 3
        read = n * (8 + 6 + 2)
    byte_s = 10.0 / baudrate
    delay = 2e-6 * (servo_map.return_delay_us or 0) * n
    return (write + read) * byte_s + delay + latency_ms / 1000.0


def check_rate(servo_map: ServoMap, rate_hz: float | None, baudrate: int,
               latency_ms: float) -> float:
    """The control rate (default the map's), refused outside (0, 1000] Hz or faster than
    the bus at ``baudrate`` with ``latency_ms`` of USB latency can sustain."""
    rate = float(rate_hz if rate_hz is not None else servo_map.rate_hz)
    if not (math.isfinite(rate) and 0.0 < rate <= MAX_RATE_HZ):
        raise ServoError(f"control rate must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate:g}")
    cycle = cycle_time_estimate(servo_map, baudrate, latency_ms)
    if cycle > 1.0 / rate:
        raise ServoError(f"a control rate of {rate:g} Hz leaves {1000.0 / rate:.1f} ms per "
                         f"cycle, but a cycle (sync write + sync read of {len(servo_map)} "
                         f"servos at {baudrate} baud, {latency_ms:g} ms USB "
                         f"latency) takes about {cycle * 1000:.1f} ms: use at most "
                         f"{math.floor(1.0 / cycle):d} Hz")
    return rate


def stream_frames(angles: np.ndarray, servo_map: ServoMap) -> np.ndarray:
    """Joint-angle frames as a float array (T, S), refused in any other shape."""
    frames = np.asarray(angles, dtype=float)
    if frames.ndim != 2 or frames.shape[1] != len(servo_map):
        raise ServoError(f"angles must have shape (T, {len(servo_map)}), got {frames.shape}")
    return frames


def make_plan(servo_map: ServoMap, guard: PoseGuard, frames: np.ndarray, fps: float,
              rate: float, present: Mapping[int, int],
              approach_s: float | None = None) -> Plan:
    """Plan and check frames (T, S) at ``fps`` for a stream at ``rate`` Hz.

    ``present``: the servos' present ticks by id; the approach from there to frame 0 takes
    ``approach_s`` seconds (default the map's). Every sample passes ``guard``.
    """
    targets_raw = resample(frames, fps, rate)
    targets = servo_map.clamp(targets_raw)
    here = servo_map.clamp(servo_map.from_ticks(present[s.id] for s in servo_map.servos))
    duration = servo_map.approach_s if approach_s is None else float(approach_s)
    if not (math.isfinite(duration) and duration >= 0):
        raise ServoError(f"approach duration must be >= 0 s, got {duration}")
    approach = approach_path(here, targets[0], duration, rate, servo_map.velocity_limits)
    guard.check(here, what="the present pose")
    guard.check_path(approach, "approach from the present pose")
    guard.check_path(targets, "motion")
    return Plan(np.vstack([approach, targets]) if len(approach) else targets, rate,
                len(approach), frames.shape[0],
                int(np.count_nonzero(targets != targets_raw)))


# ---------------------------------------------------------------------- the stream
@dataclass
class StreamIO:
    """The bus operations a stream needs, provided by the driver."""

    send: Callable[[np.ndarray], Ticks]  # joint angles (S,) -> goal ticks sent
    read_positions: Callable[[], Ticks]  # a cycle's read (the late-reply policy applied)
    read_ticks: Callable[[], Ticks]  # a plain read, while settling
    status_item: Callable[[int], None]  # judge the k-th status item of the stream
    check_status: Callable[[], object]  # judge the whole status
    fault: Callable[[ServoFaultError, str], NoReturn]  # apply the fault policy and raise
    clock: Callable[[], float]
    sleep: Callable[[float], None]


def tracking_fault(servo_map: ServoMap, pos: Mapping[int, int], goals: Mapping[int, int]
                   ) -> ServoFaultError | None:
    """The fault of the servo furthest over its ``tracking_error`` from its goal, if any."""
    err = np.abs(servo_map.from_ticks(pos[s.id] for s in servo_map.servos)
                 - servo_map.from_ticks(goals[s.id] for s in servo_map.servos))
    track = servo_map.tracking_errors
    bad = np.flatnonzero(err > track)
    if not bad.size:
        return None
    i = int(bad[np.argmax(err[bad])])
    s = servo_map.servos[i]
    return ServoFaultError(
        f"{s.label}: {np.degrees(err[i]):.0f} deg from its goal, over the map's "
        f"tracking error {np.degrees(track[i]):.0f} deg (blocked, or not following)",
        s.id, critical=False)


def settle_fault(servo_map: ServoMap, pos: Mapping[int, int], final: np.ndarray,
                 settle_timeout: float) -> ServoFaultError | None:
    """After the settle wait, a servo further than ``settle_error`` from its last goal
    fails the run (a jammed joint that did not need to move far)."""
    err = np.abs(servo_map.from_ticks(pos[s.id] for s in servo_map.servos) - final)
    i = int(np.argmax(err))
    if err[i] <= servo_map.settle_error:
        return None
    s = servo_map.servos[i]
    return ServoFaultError(
        f"{s.label}: {np.degrees(err[i]):.1f} deg from its last goal {settle_timeout:g} "
        f"s after the motion, over the map's settle_error "
        f"{np.degrees(servo_map.settle_error):.1f} deg (blocked or overloaded)",
        s.id, critical=False)


def run_stream(io: StreamIO, servo_map: ServoMap, guard: PoseGuard, plan: Plan, *,
               status_every: int, settle: bool = True, settle_timeout: float = 5.0,
               tolerance: int = 1, on_cycle: Callable[[int, Ticks], None] | None = None
               ) -> PlaybackReport:
    """Send ``plan`` through ``io`` on its clock; see the module docstring.

    With ``settle`` the final pose is held until every servo is within ``tolerance``
    ticks or ``settle_timeout`` seconds pass. The report's transaction counts are left
    to the caller (:meth:`PlaybackReport.add_counters`).
    """
    rate = plan.rate_hz
    dt = 1.0 / rate
    samples = plan.samples
    report = PlaybackReport(frames=plan.frames, rate_hz=rate, clamped=plan.clamped,
                            approach_cycles=plan.approach)
    present = io.read_positions()
    cmd = servo_map.clamp(servo_map.from_ticks(present[s.id] for s in servo_map.servos))
    vmax = servo_map.velocity_limits
    start = t0 = io.clock()
    cycle = 0
    slot = 0  # index of the sample due now
    last_pos = present

    def step(target: np.ndarray) -> Ticks:
        nonlocal cmd, cycle, slot, last_pos, start
        new = servo_map.clamp(limit_step(cmd, target, vmax, dt))
        report.velocity_limited += int(np.count_nonzero(np.abs(new - target) > 1e-12))
        guard.check(new, previous=cmd, dt=dt, what=f"cycle {cycle}")
        cmd = new
        goals = io.send(cmd)
        if (cycle + 1) % status_every == 0:
            # a status cycle reads one status item instead of the positions: it costs
            # one read like every cycle, so a slow USB latency does not make it overrun
            try:
                io.status_item((cycle + 1) // status_every - 1)
            except ServoFaultError as exc:
                io.fault(exc, "tracking")
            pos = last_pos
        else:
            pos = last_pos = io.read_positions()
            report.max_tracking_error = max(report.max_tracking_error,
                                            max(abs(pos[i] - goals[i]) for i in goals))
            fault = tracking_fault(servo_map, pos, goals)
            if fault is not None:
                io.fault(fault, "tracking")
        if on_cycle is not None:
            on_cycle(cycle, pos)
        cycle += 1
        now = io.clock()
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
        io.sleep(max(0.0, start + slot * dt - now))
        return pos

    pos = present
    while slot < len(samples):
        pos = step(samples[slot])
    final = samples[-1]
    final_goals = {s.id: int(t) for s, t in zip(servo_map.servos, servo_map.to_ticks(final),
                                                strict=True)}
    if settle:
        # finish the velocity-limited approach, then wait for the servos to arrive
        gap = float(np.max(np.abs(final - cmd) / vmax)) if len(vmax) else 0.0
        for _ in range(int(math.ceil(gap * rate)) + 1):
            if np.allclose(cmd, final, atol=1e-12):
                break
            pos = step(final)
        deadline = io.clock() + settle_timeout
        while True:
            if all(abs(pos[i] - g) <= tolerance for i, g in final_goals.items()):
                report.settled = True
                break
            if io.clock() >= deadline:
                break
            io.sleep(dt)
            pos = io.read_ticks()
        try:
            io.check_status()
        except ServoFaultError as exc:
            io.fault(exc, "tracking")
        if not report.settled:
            fault = settle_fault(servo_map, pos, final, settle_timeout)
            if fault is not None:
                io.fault(fault, "tracking")
    report.cycles = cycle
    report.duration = io.clock() - t0
    report.final_goal = final_goals
    report.final_present = dict(pos)
    return report
