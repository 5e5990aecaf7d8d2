"""Acclaim ASF skeleton files (the CMU motion-capture skeletons).

An ASF gives, per bone, a rest direction (unit vector, global frame), a length (in the
file's length units), an ``axis`` (Euler angles, degrees, of the bone's local frame C),
the degrees of freedom in AMC order, and their limits. Y is up in CMU files.

The bone's world rotation follows the Acclaim convention
``R_bone = R_parent @ C @ M @ C^-1`` where ``M = Rz(rz) @ Ry(ry) @ Rx(rx)`` is built from the
AMC values (fixed-axis X, then Y, then Z); the bone starts at its parent's end and ends at
``start + length * R_bone @ direction``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from ..errors import MotionFileError
from ..rotations import euler_matrix

#: One ASF length unit is (1/0.45) inch for CMU files with ``:units length 0.45``.
INCH = 0.0254


class BoneValues(Protocol):
    """Per-frame values of the bones (an :class:`~.amc.AmcMotion`): ``values[name]``
    (T, n_dofs) in the skeleton's dof order and units, ``values["root"]`` (T, 6)."""

    @property
    def values(self) -> dict[str, np.ndarray]: ...

    @property
    def n_frames(self) -> int: ...


@dataclass(frozen=True)
class AsfBone:
    """One bone of an ASF skeleton; lengths in file units, angles in degrees."""

    name: str
    direction: np.ndarray  # (3,) unit vector, global rest frame
    length: float
    axis: np.ndarray  # (3,) Euler angles of the local frame, degrees
    axis_order: str  # e.g. "XYZ"
    dofs: tuple[str, ...]  # e.g. ("rx", "ry", "rz"), AMC value order
    limits: tuple[tuple[float, float], ...]  # one (lo, hi) per dof, degrees
    line: int  # line of the bone's ``begin`` in the file


@dataclass
class AsfSkeleton:
    """A parsed ASF file."""

    path: Path
    length_unit: float  # metres per file length unit
    angle_unit: str  # "deg" or "rad"
    root_order: tuple[str, ...]
    root_axis: str
    root_position: np.ndarray
    root_orientation: np.ndarray
    bones: dict[str, AsfBone] = field(default_factory=dict)
    parent: dict[str, str] = field(default_factory=dict)  # child -> parent ("root" for top)

    def children(self, name: str) -> list[str]:
        """Children of a bone (or of ``"root"``) in file order."""
        return [c for c, p in self.parent.items() if p == name]

    def axis_matrix(self, name: str) -> np.ndarray:
        """The rotation C (3, 3) of a bone's local axis frame, in the file's frame."""
        bone = self.bones[name]
        return euler_matrix(np.deg2rad(bone.axis), bone.axis_order)


def _floats(tokens: list[str], path: Path, line: int, n: int | None = None) -> np.ndarray:
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError as exc:
        raise MotionFileError(path, line, f"bad number in {' '.join(tokens)!r}") from exc
    if n is not None and values.size != n:
        raise MotionFileError(path, line, f"expected {n} numbers, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise MotionFileError(path, line, "non-finite number")
    return values


def read_asf(path: str | Path) -> AsfSkeleton:
    """Parse an ASF file. Raises :class:`MotionFileError` naming the file and line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="latin-1")
    except OSError as exc:
        raise MotionFileError(path, None, f"cannot read file: {exc.strerror}") from exc
    lines = text.splitlines()
    length_scale = 1.0
    angle_unit = "deg"
    root_order: tuple[str, ...] = ("TX", "TY", "TZ", "RX", "RY", "RZ")
    root_axis = "XYZ"
    root_position = np.zeros(3)
    root_orientation = np.zeros(3)
    bones: dict[str, AsfBone] = {}
    parent: dict[str, str] = {}
    section = ""
    bone: dict | None = None
    in_limits = False
    seen_bonedata = False
    for lineno, raw in enumerate(lines, start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        tokens = stripped.split()
        key = tokens[0]
        if key.startswith(":"):
            section = key[1:].lower()
            in_limits = False
            if section == "bonedata":
                seen_bonedata = True
            continue
        if section == "units":
            if key == "length":
                length_scale = float(_floats(tokens[1:2], path, lineno, 1)[0])
            elif key == "angle":
                angle_unit = tokens[1].lower()[:3]
        elif section == "root":
            if key == "order":
                root_order = tuple(t.upper() for t in tokens[1:])
            elif key == "axis":
                root_axis = tokens[1].upper()
            elif key == "position":
                root_position = _floats(tokens[1:4], path, lineno, 3)
            elif key == "orientation":
                root_orientation = _floats(tokens[1:4], path, lineno, 3)
        elif section == "bonedata":
            if key == "begin":
                bone = {"line": lineno, "dofs": (), "limits": []}
                in_limits = False
            elif key == "end":
                if bone is None:
                    raise MotionFileError(path, lineno, "'end' without 'begin'")
                missing = {"name", "direction", "length", "axis"} - set(bone)
                if missing:
                    raise MotionFileError(
                        path, bone["line"], f"bone lacks {', '.join(sorted(missing))}"
                    )
                if len(bone["limits"]) not in (0, len(bone["dofs"])):
                    raise MotionFileError(
                        path, bone["line"],
                        f"bone {bone['name']}: {len(bone['dofs'])} dofs but "
                        f"{len(bone['limits'])} limits",
                    )
                direction = bone["direction"]
                norm = float(np.linalg.norm(direction))
                if norm < 1e-9:
                    raise MotionFileError(path, bone["line"], f"bone {bone['name']}: zero direction")
                bones[bone["name"]] = AsfBone(
                    name=bone["name"],
                    direction=direction / norm,
                    length=bone["length"],
                    axis=bone["axis"],
                    axis_order=bone["axis_order"],
                    dofs=bone["dofs"],
                    limits=tuple(bone["limits"]),
                    line=bone["line"],
                )
                bone = None
                in_limits = False
            elif bone is None:
                raise MotionFileError(path, lineno, f"{key!r} outside a begin/end block")
            elif key == "name":
                bone["name"] = tokens[1]
            elif key == "direction":
                bone["direction"] = _floats(tokens[1:4], path, lineno, 3)
            elif key == "length":
                bone["length"] = float(_floats(tokens[1:2], path, lineno, 1)[0])
            elif key == "axis":
                bone["axis"] = _floats(tokens[1:4], path, lineno, 3)
                bone["axis_order"] = tokens[4].upper() if len(tokens) > 4 else "XYZ"
            elif key == "dof":
                dofs = tuple(t.lower() for t in tokens[1:])
                bad = [d for d in dofs if d not in ("rx", "ry", "rz", "tx", "ty", "tz", "l")]
                if bad:
                    raise MotionFileError(path, lineno, f"unknown dof {bad[0]!r}")
                bone["dofs"] = dofs
            elif key == "limits" or (in_limits and key.startswith("(")):
                in_limits = True
                body = stripped[len("limits"):] if key == "limits" else stripped
                lo_hi = _floats(body.replace("(", " ").replace(")", " ").split(), path, lineno, 2)
                bone["limits"].append((float(lo_hi[0]), float(lo_hi[1])))
            elif key in ("id", "bodymass", "cofmass"):
                pass
        elif section == "hierarchy":
            if key in ("begin", "end"):
                continue
            for child in tokens[1:]:
                parent[child] = key
    if not seen_bonedata or not bones:
        raise MotionFileError(path, None, "no :bonedata section with bones")
    for child, par in parent.items():
        if child not in bones:
            raise MotionFileError(path, None, f"hierarchy names unknown bone {child!r}")
        if par != "root" and par not in bones:
            raise MotionFileError(path, None, f"hierarchy names unknown parent {par!r}")
    orphans = sorted(set(bones) - set(parent))
    if orphans:
        raise MotionFileError(path, None, f"bones missing from :hierarchy: {', '.join(orphans)}")
    # CMU: ":units length 0.45" means one stored unit is (1/0.45) inch.
    return AsfSkeleton(
        path=path,
        length_unit=INCH / length_scale,
        angle_unit=angle_unit,
        root_order=root_order,
        root_axis=root_axis,
        root_position=root_position,
        root_orientation=root_orientation,
        bones=bones,
        parent=parent,
    )


def asf_forward_kinematics(
    skeleton: AsfSkeleton, motion: BoneValues, frames: np.ndarray | None = None
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Acclaim FK in the file's frame and units: (world rotations, bone starts, bone ends).

    Each dict maps bone name -> (T, 3, 3) or (T, 3); ``"root"`` is included (its start and
    end are the root position). ``R_bone = R_parent C M C^-1`` (see :mod:`.asf`).
    """
    idx = np.arange(motion.n_frames) if frames is None else np.asarray(frames)
    root = motion.values["root"][idx]
    order = skeleton.root_order
    t = idx.size
    pos = np.zeros((t, 3))
    rang = np.zeros((t, 3))
    for c, name in enumerate(order):
        if name.startswith("T"):
            pos[:, "XYZ".index(name[1])] = root[:, c]
        else:
            rang[:, skeleton.root_axis.index(name[1])] = root[:, c]
    rot = {"root": euler_matrix(np.deg2rad(rang), skeleton.root_axis)}
    start, end = {"root": pos}, {"root": pos}
    pending = skeleton.children("root")
    while pending:
        name = pending.pop(0)
        bone = skeleton.bones[name]
        par = skeleton.parent[name]
        local = np.broadcast_to(np.eye(3), (t, 3, 3)).copy()
        if bone.dofs:
            vals = motion.values[name][idx]
            e = np.zeros((t, 3))
            for c, d in enumerate(bone.dofs):
                if d.startswith("r"):
                    e[:, "xyz".index(d[1])] = vals[:, c]
            cm = skeleton.axis_matrix(name)
            local = cm @ euler_matrix(np.deg2rad(e), "XYZ") @ cm.T
        rot[name] = rot[par] @ local
        start[name] = end[par]
        end[name] = start[name] + bone.length * (rot[name] @ bone.direction)
        pending.extend(skeleton.children(name))
    return rot, start, end
