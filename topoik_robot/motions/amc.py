"""Acclaim AMC motion files: per-frame root translation and per-bone Euler angles.

Values are kept in the file's units (ASF length units, degrees); retargeting converts them.
A frame must list every bone that has dofs in the skeleton, each with exactly its dof count,
so a truncated or edited file is an error naming the file and line, never a partial import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from .asf import AsfSkeleton


@dataclass
class AmcMotion:
    """Frames of one AMC file.

    ``values[name]`` is (T, n_dofs) in the file's units, columns in the bone's ASF dof order;
    ``values["root"]`` is (T, 6) in the ASF root order (TX TY TZ RX RY RZ for CMU).
    """

    path: Path
    values: dict[str, np.ndarray]
    frame_numbers: np.ndarray  # (T,) as written in the file

    @property
    def n_frames(self) -> int:
        return int(self.frame_numbers.size)


def read_amc(path: str | Path, skeleton: AsfSkeleton) -> AmcMotion:
    """Parse an AMC file against its skeleton; raises :class:`MotionFileError` on any defect.

    A file in the canonical layout (every frame: its number, then the same bone lines in
    the same order) is read block-wise, vectorized; anything else, and every defect, goes
    through the line-by-line reader, which names the offending line."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise MotionFileError(path, None, f"cannot read file: {exc.strerror}") from exc
    widths = {"root": len(skeleton.root_order)}
    widths.update({n: len(b.dofs) for n, b in skeleton.bones.items() if b.dofs})
    fast = _read_blocks(path, lines, widths)
    return fast if fast is not None else _read_lines(path, lines, skeleton, widths)


def _read_blocks(path: Path, lines: list[str], widths: dict[str, int]) -> AmcMotion | None:
    """The canonical layout, vectorized; None if the file is not exactly in it."""
    data = [ln.strip() for ln in lines]
    data = [ln for ln in data if ln and not ln.startswith(("#", ":"))]
    block = len(widths) + 1
    if not data or len(data) % block:
        return None
    numbers = data[::block]
    if not all(n.isdigit() for n in numbers):
        return None
    frame_numbers = np.array([int(n) for n in numbers])
    if frame_numbers.size > 1 and np.any(np.diff(frame_numbers) != 1):
        return None
    first = [ln.split(None, 1)[0] for ln in data[1:block]]
    if sorted(first) != sorted(widths):
        return None
    values: dict[str, np.ndarray] = {}
    n = frame_numbers.size
    for k, name in enumerate(first, start=1):
        rows = data[k::block]
        if any(not r.startswith(name) or r[len(name):len(name) + 1] not in (" ", "\t")
               for r in rows):
            return None
        try:
            flat = np.array(" ".join(r[len(name):] for r in rows).split(), dtype=float)
        except ValueError:
            return None
        if flat.size != n * widths[name] or not np.all(np.isfinite(flat)):
            return None
        values[name] = flat.reshape(n, widths[name])
    return AmcMotion(path=path, values={m: values[m] for m in widths}, frame_numbers=frame_numbers)


def _read_lines(path: Path, lines: list[str], skeleton: AsfSkeleton,
                widths: dict[str, int]) -> AmcMotion:
    """Line by line, naming the line of the first defect."""
    order = list(widths)
    rows: dict[str, list[list[float]]] = {n: [] for n in order}
    frame_numbers: list[int] = []
    current: dict[str, list[float]] | None = None
    current_line = 0

    def close_frame(frame: dict[str, list[float]]) -> None:
        missing = [n for n in order if n not in frame]
        if missing:
            raise MotionFileError(
                path, current_line,
                f"frame {frame_numbers[-1]} lacks {', '.join(missing[:4])}"
                + (" ..." if len(missing) > 4 else ""),
            )
        for n in order:
            rows[n].append(frame[n])

    for lineno, raw in enumerate(lines, start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#") or stripped.startswith(":"):
            continue
        tokens = stripped.split()
        if len(tokens) == 1 and tokens[0].isdigit():
            if current is not None:
                close_frame(current)
            number = int(tokens[0])
            if frame_numbers and number != frame_numbers[-1] + 1:
                raise MotionFileError(
                    path, lineno, f"frame {number} follows frame {frame_numbers[-1]}"
                )
            frame_numbers.append(number)
            current = {}
            current_line = lineno
            continue
        if current is None:
            raise MotionFileError(path, lineno, f"data before the first frame number: {tokens[0]!r}")
        name = tokens[0]
        if name not in widths:
            if name in skeleton.bones:  # a bone without dofs may not carry values
                raise MotionFileError(path, lineno, f"bone {name!r} has no dofs in the skeleton")
            raise MotionFileError(path, lineno, f"unknown bone {name!r}")
        if name in current:
            raise MotionFileError(path, lineno, f"bone {name!r} listed twice in one frame")
        if len(tokens) - 1 != widths[name]:
            raise MotionFileError(
                path, lineno, f"bone {name!r} needs {widths[name]} values, got {len(tokens) - 1}"
            )
        try:
            vals = [float(t) for t in tokens[1:]]
        except ValueError as exc:
            raise MotionFileError(path, lineno, f"bad number in line for {name!r}") from exc
        if not all(map(math.isfinite, vals)):  # per value: np.isfinite per line was 1/3 of import
            raise MotionFileError(path, lineno, f"non-finite value for {name!r}")
        current[name] = vals
    if current is None:
        raise MotionFileError(path, None, "no frames")
    close_frame(current)
    values = {n: np.asarray(rows[n], dtype=float).reshape(len(frame_numbers), widths[n])
              for n in order}
    return AmcMotion(path=path, values=values, frame_numbers=np.asarray(frame_numbers))
