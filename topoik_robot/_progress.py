"""Progress on long work (library generation, mocap import): a bar or lines on stderr.

On a terminal the counter redraws one line (tqdm when installed); in a log (stderr not a
terminal) it prints a line every 2 s and one at the end, so long work is never
silent and a log does not fill with carriage returns.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator, Sequence
from typing import TypeVar

T = TypeVar("T")
#: seconds between progress lines in a log
_LOG_EVERY = 2.0


def progress(items: Sequence[T], desc: str, enabled: bool = True, unit: str = "item") -> Iterator[T]:
    """Yield ``items`` while reporting ``desc: i/n`` on stderr (nothing when not ``enabled``
    or for fewer than two items)."""
    n = len(items)
    if not enabled or n < 2:
        yield from items
        return
    tty = sys.stderr.isatty()
    if tty:
        try:
            from tqdm import tqdm  # optional, not a declared dependency
        except ImportError:
            pass
        else:
            yield from tqdm(items, desc=desc, unit=unit, file=sys.stderr)
            return
    t0 = last = time.perf_counter()
    for i, item in enumerate(items, 1):
        yield item
        now = time.perf_counter()
        if tty:
            print(f"\r{desc}: {i}/{n} {unit}s", end="", file=sys.stderr, flush=True)
        elif now - last >= _LOG_EVERY and i < n:
            print(f"{desc}: {i}/{n} {unit}s", file=sys.stderr, flush=True)
            last = now
    print(f"{chr(13) if tty else ''}{desc}: {n}/{n} {unit}s in {time.perf_counter() - t0:.1f} s",
          file=sys.stderr, flush=True)


def stage(message: str, enabled: bool = True) -> None:
    """One line on stderr for a stage of long work."""
    if enabled:
        print(message, file=sys.stderr, flush=True)
