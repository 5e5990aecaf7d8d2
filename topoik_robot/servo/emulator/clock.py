"""Clocks of the emulator: simulated time (default) or wall time (a paced dry run)."""

from __future__ import annotations

import time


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


def wall_clock() -> float:
    """Real time in seconds (for a dry run paced like the hardware)."""
    return time.monotonic()
