"""ROBOTIS calibration offsets (``offset.yaml`` of op3_tuning_module) as joint -> radians."""

from __future__ import annotations

import math
from pathlib import Path

from .errors import ServoMapError


def load_robotis_offsets(path: str | Path) -> dict[str, float]:
    """Joint -> offset (rad) from a ROBOTIS ``offset.yaml`` (op3_tuning_module/data).

    The file is one mapping ``offset:`` of ``joint: radians`` lines; ROBOTIS's controller
    sends joint angle + offset to the servo, which is this map's ``calibration``. Only that
    flat layout is read (no YAML library needed); anything else is a :class:`ServoMapError`
    naming the file and line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ServoMapError(f"cannot read offsets {p}: {exc}") from exc
    out: dict[str, float] = {}
    seen_header = False
    for n, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].rstrip()
        if not body.strip():
            continue
        if not seen_header:
            if body.strip() != "offset:":
                raise ServoMapError(f"{p}:{n}: expected 'offset:' (a ROBOTIS offset.yaml)")
            seen_header = True
            continue
        key, sep, value = body.strip().partition(":")
        if not sep or not body.startswith((" ", "\t")) or not key:
            raise ServoMapError(f"{p}:{n}: expected an indented 'joint: radians' line")
        try:
            v = float(value)
        except ValueError:
            raise ServoMapError(f"{p}:{n}: {key}: {value.strip()!r} is not a number") from None
        if not math.isfinite(v):
            raise ServoMapError(f"{p}:{n}: {key}: offset must be finite")
        out[key.strip()] = v
    if not seen_header:
        raise ServoMapError(f"{p}: empty: expected 'offset:' and joint lines")
    return out
