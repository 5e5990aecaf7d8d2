"""Progress on long work (library generation, mocap import, audits): a bar or lines on stderr.

On a terminal the counter redraws one line (tqdm when installed); in a log (stderr not a
terminal) it prints a line every 2 s and one at the end, so long work is never
silent and a log does not fill with carriage returns.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import TypeVar

T = TypeVar("T")
#: seconds between progress lines in a log
_LOG_EVERY = 2.0


class _Lines:
    """The counter lines of one piece of work: a redrawn line on a terminal, in a log a line
    every :data:`_LOG_EVERY` seconds, and one at the end."""

    def __init__(self, desc: str, unit: str) -> None:
        self.desc, self.unit = desc, unit
        self.tty = sys.stderr.isatty()
        self.t0 = self.last = time.perf_counter()

    def update(self, i: int, n: int) -> None:
        now = time.perf_counter()
        if i >= n:
            print(f"{chr(13) if self.tty else ''}{self.desc}: {n}/{n} {self.unit}s in "
                  f"{now - self.t0:.1f} s", file=sys.stderr, flush=True)
        elif self.tty:
            print(f"\r{self.desc}: {i}/{n} {self.unit}s", end="", file=sys.stderr, flush=True)
        elif now - self.last >= _LOG_EVERY:
            print(f"{self.desc}: {i}/{n} {self.unit}s", file=sys.stderr, flush=True)
            self.last = now


def progress(items: Sequence[T], desc: str, enabled: bool = True, unit: str = "item") -> Iterator[T]:
    """Yield ``items`` while reporting ``desc: i/n`` on stderr (nothing when not ``enabled``
    or for fewer than two items)."""
    n = len(items)
    if not enabled or n < 2:
        yield from items
        return
    if sys.stderr.isatty():
        try:
            from tqdm import tqdm  # optional, not a declared dependency
        except ImportError:
            pass
        else:
            yield from tqdm(items, desc=desc, unit=unit, file=sys.stderr)
            return
    lines = _Lines(desc, unit)
    for i, item in enumerate(items, 1):
        yield item
        lines.update(i, n)


def counter(enabled: bool = True, unit: str = "item") -> Callable[[str, int, int], None] | None:
    """A progress callback ``(desc, done, total)`` for work that reports its own steps
    (a scenario's frames per method), with the lines of :func:`progress`; None when not
    ``enabled``."""
    if not enabled:
        return None
    current: list[_Lines] = []

    def report(desc: str, done: int, total: int) -> None:
        if not current or current[0].desc != desc:
            current[:] = [_Lines(desc, unit)]
        current[0].update(done, total)

    return report


def stage(message: str, enabled: bool = True) -> None:
    """One line on stderr for a stage of long work."""
    if enabled:
        print(message, file=sys.stderr, flush=True)
