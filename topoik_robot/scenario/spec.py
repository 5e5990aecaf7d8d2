"""Scenario files: the TOML schema of a scripted drag, parsed and validated (paper section 7).

A scenario names the scene, the motion database, the start posture, the held and dragged
joints with keyframed target paths, and the solver settings (docs/formats.md). Example::

    name = "basic"
    scene = "basic"                 # basic | chair | ladder (a ContactAudit scene)
    database = "basic"              # embedded default (basic | chair | ladder) or a .npz
    frames = 240                    # keyframes are interpolated over this many frames
    fps = 30
    tolerance = 0.01                # audit tolerance, metres (optional, default 1 cm)
    hold = ["lfoot", "rfoot"]       # constrained at their start positions
    start = { source = "hands_on_hips", frame = 0 }   # a clip's record (the kept frame
                                    # nearest ``frame``), or { record = 123 }, or
                                    # { pose = "standing" }

    [solver]                        # all optional: TopologyIK / KinematicIK settings
    k = 50
    latent_dim = 30

    [[drag]]
    joint = "rhand"
    origin = "start"                # offsets from the joint's start position (default);
                                    # "world", or a point name (its start position)
    interpolation = "smooth"        # clamped cubic spline through the keys, or "linear"
    keys = [                        # [t, x, y, z]: t from 0 to 1 over the motion, metres
      [0.0, 0.0, 0.0, 0.0],
      [1.0, 0.1, 0.3, 0.2],
    ]

    [render]                        # optional camera for the key-frame pictures
    azimuth = 150
    elevation = -15
    distance = 3.0

Every defect (unknown key, joint, scene or database; a wrong type or bad number) raises

Every defect (unknown key, joint, scene or database; a wrong type or bad number) raises
:class:`~topoik_robot.errors.ScenarioError` naming the file, the key and its line.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._resources import data_path
from .._toml import TomlChecker, parse_toml
from .._validate import read_text
from ..audit import DEFAULT_TOLERANCE
from ..character import Character
from ..errors import ScenarioError
from ..scenes import SCENES

_TOP_KEYS = {"name", "description", "scene", "database", "frames", "fps", "tolerance", "hold",
             "start", "solver", "drag", "render"}
_SOLVER_KEYS = {"k": int, "latent_dim": int, "iterations": int, "w_t": float, "w_m": float,
                "w_s": float, "n_topology": int}
_DRAG_KEYS = {"joint", "origin", "interpolation", "keys"}
_START_KEYS = {"record", "pose", "source", "frame"}
_RENDER_KEYS = {"azimuth", "elevation", "distance", "lookat"}



# ----------------------------------------------------------------------------- model
@dataclass
class Drag:
    """One dragged joint: keyframes ``keys`` (K, 4) rows ``[t, x, y, z]`` (t in [0, 1],
    metres) relative to ``origin``."""

    joint: str
    keys: np.ndarray
    origin: str = "start"
    interpolation: str = "smooth"

    def path(self, times: np.ndarray, origin_xyz: np.ndarray) -> np.ndarray:
        """Target positions (T, 3) at ``times`` (T,) in [0, 1]; held before/after the keys."""
        t, xyz = self.keys[:, 0], self.keys[:, 1:]
        tt = np.clip(times, t[0], t[-1])
        if self.interpolation == "linear" or len(t) < 2:
            out = np.stack([np.interp(tt, t, xyz[:, i]) for i in range(3)], axis=1)
        else:
            from scipy.interpolate import CubicSpline

            out = CubicSpline(t, xyz, axis=0, bc_type="clamped")(tt)
        return out + origin_xyz


@dataclass
class Scenario:
    """A parsed, validated scenario file."""

    name: str
    scene: str
    database: str  # a default name or a resolved .npz path
    frames: int
    fps: float = 30.0
    tolerance: float = DEFAULT_TOLERANCE
    description: str = ""
    hold: list[str] = field(default_factory=list)
    drags: list[Drag] = field(default_factory=list)
    start: dict[str, Any] = field(default_factory=lambda: {"pose": "standing"})
    solver: dict[str, Any] = field(default_factory=dict)
    render: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    text: str = field(default="", repr=False)  # the TOML it was parsed from: errors name lines

    @property
    def joints(self) -> list[str]:
        """Every constrained joint: held first, then dragged."""
        return self.hold + [d.joint for d in self.drags]

    def with_frames(self, frames: int | None) -> Scenario:
        """The same scenario over ``frames`` frames (the keyframe paths are unchanged)."""
        if frames is None:
            return self
        if int(frames) != frames or frames < 2:
            raise ScenarioError(f"frames must be an integer >= 2, got {frames!r}")
        return replace(self, frames=int(frames))


# ----------------------------------------------------------------------------- parsing
def scenarios_dir() -> Path:
    """The packaged scenario folder (``sim/scenarios``)."""
    return data_path("sim", "scenarios")


def list_scenarios(folder: str | Path | None = None) -> list[Path]:
    """Scenario files of a folder (default: the packaged ones), in the paper's order."""
    folder = Path(folder) if folder is not None else scenarios_dir()
    order = {"basic": 0, "ladder": 1, "chair_setup1": 2, "chair_setup2": 3}
    return sorted(folder.glob("*.toml"), key=lambda p: (order.get(p.stem, 99), p.name))


def _display_path(path: str | Path) -> str:
    """A packaged scenario as ``sim/scenarios/<name>``; a user's file relative to the
    current folder when it is inside it (reports should not name a machine's paths)."""
    p = Path(path).resolve()
    packaged = scenarios_dir().resolve()
    if p.parent == packaged:
        return f"sim/scenarios/{p.name}"
    try:
        return str(p.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def resolve_scenario_path(name: str | Path) -> Path:
    """A scenario file path, or the name of a packaged scenario (``basic``, ``ladder``...)."""
    p = Path(name)
    if p.is_file():
        return p
    if p.suffix == "" and not p.parent.parts:
        candidate = scenarios_dir() / f"{p.name}.toml"
        if candidate.is_file():
            return candidate
    known = ", ".join(q.stem for q in list_scenarios())
    raise ScenarioError(f"scenario file not found: {name} (packaged scenarios: {known})")


def load_scenario(path: str | Path, character: Character | None = None) -> Scenario:
    """Parse and validate a scenario TOML file."""
    path = Path(path)
    text = read_text(path, ScenarioError, "scenario", "; a motion .npz is audited with --scene")
    return parse_scenario(text, path, character)


def parse_scenario(text: str, path: str | Path = "<scenario>",
                   character: Character | None = None) -> Scenario:
    """Parse and validate scenario TOML text (``path`` is used in messages and to resolve
    relative database paths)."""
    chk = TomlChecker(text, path, ScenarioError)
    doc = parse_toml(text, path, ScenarioError)
    chk.known_keys(doc, _TOP_KEYS)
    ch = character or Character()

    def req(key: str) -> Any:
        if key not in doc:
            raise ScenarioError(f"{path}: missing required key {key!r}")
        return doc[key]

    name = doc.get("name", Path(str(path)).stem)
    if not isinstance(name, str) or not name:
        raise chk.fail("name", f"must be a non-empty string, got {name!r}")
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise chk.fail("description", "must be a string")
    scene = req("scene")
    if not isinstance(scene, str) or scene not in SCENES:
        raise chk.fail("scene", f"unknown scene {scene!r}; known: {', '.join(SCENES)}")
    database = req("database")
    if not isinstance(database, str) or not database:
        raise chk.fail("database", f"must be a string, got {database!r}")
    if database not in SCENES:  # each scene has its shipped default database
        db_path = Path(database)
        if not db_path.is_absolute():
            db_path = Path(str(path)).parent / db_path
        if db_path.suffix != ".npz" or not db_path.is_file():
            raise chk.fail("database", f"unknown database {database!r}: neither an embedded "
                           f"default ({', '.join(SCENES)}) nor an existing .npz file")
        database = str(db_path)
    frames = int(chk.number(req("frames"), "frames", lo=2, integer=True))
    fps = float(chk.number(doc.get("fps", 30.0), "fps", lo=0, strict_lo=True))
    tolerance = float(chk.number(doc.get("tolerance", DEFAULT_TOLERANCE), "tolerance", lo=0))

    def joint_name(value: Any, key: str, section: str | None = None, index: int = 0) -> str:
        if not isinstance(value, str):
            raise chk.fail(key, f"joint names are strings, got {value!r}", section, index)
        try:
            ch.point_index(value)
        except KeyError:
            raise chk.fail(key, f"unknown joint {value!r}; use a site "
                           f"({', '.join(ch.site_names)}) or a body name", section, index) from None
        return value

    hold = doc.get("hold", [])
    if not isinstance(hold, list):
        raise chk.fail("hold", "must be a list of joint names")
    hold = [joint_name(h, "hold") for h in hold]

    start = doc.get("start", {"pose": "standing"})
    if not isinstance(start, dict):
        raise chk.fail("start", "must be a table: { record = N } or { pose = \"standing\" }")
    chk.known_keys(start, _START_KEYS, "start.", "start")
    forms = [k for k in ("record", "pose", "source") if k in start]
    if len(forms) != 1 or ("frame" in start and "source" not in start):
        raise chk.fail("start", "give exactly one of record = N, pose = \"standing\" or "
                       "source = \"clip\" (with an optional frame = F)")
    if "record" in start:
        chk.number(start["record"], "start.record", lo=0, integer=True, section="start")
    elif "source" in start:
        if not isinstance(start["source"], str) or not start["source"]:
            raise chk.fail("start.source", "must be a clip name (a database source)", "start")
        chk.number(start.get("frame", 0), "start.frame", lo=0, integer=True, section="start")
    elif start["pose"] not in ("standing", "default"):
        raise chk.fail("start.pose", f"unknown pose {start['pose']!r}; known: standing, default",
                       "start")

    solver = doc.get("solver", {})
    if not isinstance(solver, dict):
        raise chk.fail("solver", "must be a table")
    settings: dict[str, Any] = {}
    chk.known_keys(solver, _SOLVER_KEYS, "solver.", "solver")
    for key, value in solver.items():
        if _SOLVER_KEYS[key] is int:
            lo = 1 if key in ("latent_dim", "iterations") else 2
            settings[key] = int(chk.number(value, f"solver.{key}", lo=lo, integer=True,
                                           section="solver"))
        else:
            settings[key] = float(chk.number(value, f"solver.{key}", lo=0, section="solver"))

    drags_raw = doc.get("drag", [])
    if isinstance(drags_raw, dict):
        drags_raw = [drags_raw]
    if not isinstance(drags_raw, list):
        raise chk.fail("drag", "must be an array of tables ([[drag]])")
    drags = []
    for i, d in enumerate(drags_raw):
        sec = "drag"
        if not isinstance(d, dict):
            raise chk.fail("drag", "each drag must be a table", sec, i)
        chk.known_keys(d, _DRAG_KEYS, "drag.", sec, i)
        if "joint" not in d:
            raise chk.fail("drag", f"drag #{i + 1} has no 'joint'", sec, i)
        joint = joint_name(d["joint"], "drag.joint", sec, i)
        if joint in hold:
            raise chk.fail("drag.joint", f"{joint!r} is both held and dragged", sec, i)
        origin = d.get("origin", "start")
        if not isinstance(origin, str):
            raise chk.fail("drag.origin", "must be \"start\", \"world\" or a joint name", sec, i)
        if origin not in ("start", "world"):
            joint_name(origin, "drag.origin", sec, i)
        interp = d.get("interpolation", "smooth")
        if interp not in ("smooth", "linear"):
            raise chk.fail("drag.interpolation", f"must be \"smooth\" or \"linear\", got {interp!r}",
                           sec, i)
        keys = d.get("keys")
        if not isinstance(keys, list) or not keys:
            raise chk.fail("drag.keys", "must be a non-empty list of [t, x, y, z]", sec, i)
        rows = []
        for row in keys:
            if not isinstance(row, list) or len(row) != 4:
                raise chk.fail("drag.keys", f"each key is [t, x, y, z], got {row!r}", sec, i)
            rows.append([chk.number(v, "drag.keys", section=sec, index=i) for v in row])
        arr = np.array(rows, dtype=float)
        t = arr[:, 0]
        if t[0] < 0 or t[-1] > 1 or np.any(np.diff(t) <= 0):
            raise chk.fail("drag.keys", "key times must increase strictly within [0, 1]", sec, i)
        drags.append(Drag(joint=joint, keys=arr, origin=origin, interpolation=interp))
    names = [d.joint for d in drags]
    if len(set(names)) != len(names):
        raise chk.fail("drag.joint", "a joint is dragged twice", "drag", 0)
    if not drags and not hold:
        raise ScenarioError(f"{path}: a scenario needs at least one held or dragged joint")

    render = doc.get("render", {})
    if not isinstance(render, dict):
        raise chk.fail("render", "must be a table")
    chk.known_keys(render, _RENDER_KEYS, "render.", "render")
    for key, value in render.items():
        if key == "lookat":
            if not isinstance(value, list) or len(value) != 3:
                raise chk.fail("render.lookat", "must be [x, y, z]", "render")
            for v in value:
                chk.number(v, "render.lookat", section="render")
        else:
            chk.number(value, f"render.{key}", section="render",
                       lo=0 if key == "distance" else None, strict_lo=key == "distance")
    return Scenario(name=name, scene=scene, database=database, frames=frames, fps=fps,
                    tolerance=tolerance, description=description, hold=hold, drags=drags,
                    start=dict(start), solver=settings, render=dict(render),
                    path=Path(str(path)), text=text)


