"""BVH motion files (HIERARCHY + MOTION), e.g. the cgspeed CMU conversion.

Each joint has an ``OFFSET`` (file length units, from its parent's origin) and a
``CHANNELS`` list; rotation channels compose in the listed order as intrinsic rotations,
so ``Zrotation Yrotation Xrotation`` gives the local rotation ``Rz @ Ry @ Rx``. A joint's
world rotation is ``W = W_parent @ R_local`` and its position is
``p = p_parent + W_parent @ offset`` (plus the root's position channels).

The parser checks the structure strictly: balanced braces, known keywords, channel counts,
``Frames: N`` followed by exactly N lines of exactly as many numbers as there are channels.
Any defect is a :class:`~topoik_robot.errors.MotionFileError` naming the file and line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from ..rotations import axis_rotation

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclass(frozen=True)
class BvhJoint:
    """One BVH joint: offset in file units, channel names, parent index (-1 for the root)."""

    name: str
    parent: int
    offset: np.ndarray  # (3,)
    channels: tuple[str, ...]
    end_site: np.ndarray | None  # (3,) offset of an End Site child, if any
    line: int


@dataclass
class BvhMotion:
    """A parsed BVH file. ``channels`` is (T, n_channels) in file units and degrees."""

    path: Path
    joints: list[BvhJoint]
    frame_time: float
    channels: np.ndarray
    first_frame_line: int  # file line of frame 0 (for messages)

    @property
    def n_frames(self) -> int:
        return int(self.channels.shape[0])

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    def joint_index(self, name: str) -> int:
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise MotionFileError(self.path, None, f"no joint {name!r}")

    def channel_slices(self) -> list[slice]:
        """Column range of each joint's channels in :attr:`channels`."""
        out, start = [], 0
        for j in self.joints:
            out.append(slice(start, start + len(j.channels)))
            start += len(j.channels)
        return out

    def local_rotations(self, frames: np.ndarray | None = None) -> np.ndarray:
        """Local rotation matrices (T, J, 3, 3) from the rotation channels."""
        vals = self.channels if frames is None else self.channels[frames]
        t = vals.shape[0]
        out = np.broadcast_to(np.eye(3), (t, len(self.joints), 3, 3)).copy()
        for k, (j, sl) in enumerate(zip(self.joints, self.channel_slices(), strict=True)):
            rot = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
            for c, name in enumerate(j.channels):
                if name.endswith("rotation"):
                    rot = rot @ axis_rotation(name[0], np.deg2rad(vals[:, sl.start + c]))
            out[:, k] = rot
        return out

    def root_translation(self, frames: np.ndarray | None = None) -> np.ndarray:
        """Root position (T, 3), file units: root offset plus its position channels."""
        vals = self.channels if frames is None else self.channels[frames]
        root = self.joints[0]
        pos = np.broadcast_to(root.offset, (vals.shape[0], 3)).copy()
        sl = self.channel_slices()[0]
        for c, name in enumerate(root.channels):
            if name.endswith("position"):
                pos[:, "XYZ".index(name[0])] += vals[:, sl.start + c]
        return pos

    def forward_kinematics(
        self, frames: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (T, J, 3, 3) and joint positions (T, J, 3), file units and frame."""
        local = self.local_rotations(frames)
        t, nj = local.shape[:2]
        world = np.empty_like(local)
        pos = np.empty((t, nj, 3))
        root_pos = self.root_translation(frames)
        for k, j in enumerate(self.joints):
            if j.parent < 0:
                world[:, k] = local[:, k]
                pos[:, k] = root_pos
            else:
                world[:, k] = world[:, j.parent] @ local[:, k]
                pos[:, k] = pos[:, j.parent] + world[:, j.parent] @ j.offset
        return world, pos


def read_bvh(path: str | Path) -> BvhMotion:
    """Parse a BVH file; raises :class:`MotionFileError` (file and line) on any defect."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise MotionFileError(path, None, f"cannot read file: {exc.strerror}") from exc

    def err(lineno: int | None, problem: str) -> MotionFileError:
        return MotionFileError(path, lineno, problem)

    def floats(tokens: list[str], lineno: int, n: int) -> np.ndarray:
        if len(tokens) != n:
            raise err(lineno, f"expected {n} numbers, got {len(tokens)}")
        try:
            v = np.array([float(x) for x in tokens])
        except ValueError:
            raise err(lineno, f"bad number in {' '.join(tokens)!r}") from None
        if not np.all(np.isfinite(v)):
            raise err(lineno, "non-finite number")
        return v

    i = 0
    n_lines = len(lines)

    def next_tokens() -> tuple[int, list[str]]:
        nonlocal i
        while i < n_lines:
            tokens = lines[i].split()
            i += 1
            if tokens:
                return i, tokens
        raise err(n_lines, "unexpected end of file in HIERARCHY")

    lineno, tokens = next_tokens()
    if tokens != ["HIERARCHY"]:
        raise err(lineno, "file must start with HIERARCHY")
    joints: list[dict] = []
    stack: list[int] = []  # open joint indices; -2 marks an open End Site
    pending: tuple[str, int, int] | None = None  # (name, parent, line) awaiting '{'
    expect_root = True
    while True:
        lineno, tokens = next_tokens()
        key = tokens[0]
        if key in ("ROOT", "JOINT"):
            if (key == "ROOT") != expect_root or (key == "JOINT" and not stack):
                raise err(lineno, f"unexpected {key}")
            if len(tokens) != 2:
                raise err(lineno, f"{key} needs exactly one name")
            if stack and stack[-1] == -2:
                raise err(lineno, "JOINT inside an End Site")
            if any(j["name"] == tokens[1] for j in joints):
                raise err(lineno, f"duplicate joint name {tokens[1]!r}")
            pending = (tokens[1], stack[-1] if stack else -1, lineno)
            expect_root = False
        elif key == "End":
            if tokens[1:] != ["Site"] or not stack or stack[-1] == -2:
                raise err(lineno, "misplaced End Site")
            pending = ("__end__", stack[-1], lineno)
        elif key == "{":
            if pending is None:
                raise err(lineno, "'{' without a joint")
            name, parent, jl = pending
            pending = None
            if name == "__end__":
                stack.append(-2)
                joints[parent]["end_site_open"] = True
            else:
                joints.append({"name": name, "parent": parent, "line": jl, "offset": None,
                               "channels": None, "end_site": None})
                stack.append(len(joints) - 1)
        elif key == "}":
            if not stack:
                raise err(lineno, "unbalanced '}'")
            top = stack.pop()
            if top >= 0:
                j = joints[top]
                if j["offset"] is None or j["channels"] is None:
                    raise err(j["line"], f"joint {j['name']!r} lacks OFFSET or CHANNELS")
            if not stack:
                break
        elif key == "OFFSET":
            if not stack:
                raise err(lineno, "OFFSET outside a joint")
            off = floats(tokens[1:], lineno, 3)
            if stack[-1] == -2:
                owner = stack[-2]
                joints[owner]["end_site"] = off
            else:
                joints[stack[-1]]["offset"] = off
        elif key == "CHANNELS":
            if not stack or stack[-1] == -2:
                raise err(lineno, "CHANNELS outside a joint")
            try:
                count = int(tokens[1])
            except (IndexError, ValueError):
                raise err(lineno, "CHANNELS needs a count") from None
            names = tuple(tokens[2:])
            if len(names) != count:
                raise err(lineno, f"CHANNELS says {count} but lists {len(names)}")
            bad = [c for c in names if c not in _CHANNELS]
            if bad:
                raise err(lineno, f"unknown channel {bad[0]!r}")
            joints[stack[-1]]["channels"] = names
        else:
            raise err(lineno, f"unexpected {key!r} in HIERARCHY")
    if not joints:
        raise err(lineno, "no joints")
    lineno, tokens = next_tokens()
    if tokens != ["MOTION"]:
        raise err(lineno, f"expected MOTION, got {tokens[0]!r}")
    lineno, tokens = next_tokens()
    if len(tokens) != 2 or tokens[0] != "Frames:":
        raise err(lineno, "expected 'Frames: N'")
    try:
        n_frames = int(tokens[1])
    except ValueError:
        raise err(lineno, f"bad frame count {tokens[1]!r}") from None
    if n_frames < 1:
        raise err(lineno, "no frames")
    lineno, tokens = next_tokens()
    if len(tokens) != 3 or tokens[:2] != ["Frame", "Time:"]:
        raise err(lineno, "expected 'Frame Time: t'")
    frame_time = float(floats(tokens[2:], lineno, 1)[0])
    if frame_time <= 0:
        raise err(lineno, "frame time must be positive")
    n_ch = sum(len(j["channels"]) for j in joints)
    first = i + 1
    rows: list[tuple[int, list[str]]] = []  # (line number, values)
    for lineno in range(i + 1, n_lines + 1):
        text = lines[lineno - 1]
        if not text.strip():
            continue
        if len(rows) == n_frames:
            raise err(lineno, f"more data lines than 'Frames: {n_frames}'")
        parts = text.split()
        if len(parts) != n_ch:
            raise err(lineno, f"frame {len(rows) + 1} has {len(parts)} values, expected {n_ch}")
        rows.append((lineno, parts))
    if len(rows) != n_frames:
        raise err(n_lines, f"file has {len(rows)} frames but says 'Frames: {n_frames}' "
                  "(truncated?)")
    try:
        data = np.array([[float(x) for x in p] for _, p in rows])
    except ValueError:
        for ln, p in rows:  # find the offending line
            for x in p:
                try:
                    float(x)
                except ValueError:
                    raise err(ln, f"bad number {x!r}") from None
        raise
    if not np.all(np.isfinite(data)):
        bad_row = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise err(rows[bad_row][0], "non-finite value")
    out = [BvhJoint(name=j["name"], parent=j["parent"], offset=j["offset"],
                    channels=j["channels"], end_site=j["end_site"], line=j["line"])
           for j in joints]
    return BvhMotion(path=path, joints=out, frame_time=frame_time, channels=data,
                     first_frame_line=rows[0][0] if rows else first)
