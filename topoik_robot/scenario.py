"""Scripted drags from TOML scenario files -> solve -> independent contact audit -> report.

A scenario names the scene, the motion database, the start posture, the held and dragged
joints with keyframed target paths, and the solver settings (paper section 7). Example::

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
:class:`~topoik_robot.errors.ScenarioError` naming the file, the key and its line.

:func:`run_scenario` drives each method (``topology`` = :class:`TopologyIK`, ``kinematic`` =
the CH05 baseline :class:`KinematicIK`) along the same targets and audits every frame with
:class:`~topoik_robot.audit.ContactAudit`; :func:`build_report` summarizes;
:func:`write_outputs` writes report.json, frames.csv, motion_<method>.npz, penetration.png
and frames/*.png atomically.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_write_text, save_npz
from ._output import staged_dir
from ._resources import data_path
from .audit import SCENES, AuditReport, ContactAudit, MotionAudit
from .character import Character
from .errors import ScenarioError, TopoIKError

DATABASES = ("basic", "chair", "ladder")
DEFAULT_TOLERANCE = 0.01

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
def _line_of(text: str, key: str, section: str | None = None, index: int = 0) -> int | None:
    """Line (1-based) where ``key`` is set: in the ``index``-th ``[section]`` / ``[[section]]``
    block when ``section`` is given (or an inline ``section = { key = ... }``), else at the
    top level; falls back to the first line setting ``key`` anywhere, then to the block's
    header. ``key = ""`` asks for the block itself."""
    header = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*$")
    keypat = re.compile(rf"(^|[\s{{,.]){re.escape(key)}\s*=") if key else None
    inline = re.compile(rf"^\s*{re.escape(section)}\s*=") if section else None
    current, count = "", {}
    first_any = block = None
    for no, raw in enumerate(text.splitlines(), start=1):
        code = raw.split("#", 1)[0]
        m = header.match(code)
        if m:
            current = m.group(1).strip()
            count[current] = count.get(current, -1) + 1
            if section is None and key and current.split(".")[-1] == key:
                return no
            if section is not None and current == section and count[current] == index:
                block = no
            continue
        in_block = (section is None and current == "") or (
            section is not None and current == section and count[current] == index)
        is_inline = inline is not None and current == "" and bool(inline.search(code))
        if keypat is None:
            if is_inline:
                return no
            continue
        if keypat.search(code):
            if in_block or is_inline:
                return no
            first_any = first_any or no
    return first_any or block


class _Checker:
    """Builds ScenarioErrors that name the file, key and line."""

    def __init__(self, text: str, path: Path | str) -> None:
        self.text = text
        self.path = path

    def fail(self, key: str, problem: str, section: str | None = None, index: int = 0) -> ScenarioError:
        search = key.split(".")[-1]
        line = _line_of(self.text, search, section, index)
        if line is None and section is not None:
            line = _line_of(self.text, "", section, index)
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        return ScenarioError(f"{where}: key {key!r}: {problem}")

    def number(self, value: Any, key: str, *, lo: float | None = None, integer: bool = False,
               section: str | None = None, index: int = 0, strict_lo: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {value!r}", section, index)
        if integer and (not isinstance(value, int)):
            raise self.fail(key, f"must be an integer, got {value!r}", section, index)
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value!r}", section, index)
        if lo is not None and (value <= lo if strict_lo else value < lo):
            rel = ">" if strict_lo else ">="
            raise self.fail(key, f"must be {rel} {lo}, got {value!r}", section, index)
        return value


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
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario file {path}: {exc}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: not a scenario (TOML text): it is not UTF-8 text; a "
                            "motion .npz is audited with --scene") from None
    return parse_scenario(text, path, character)


def parse_scenario(text: str, path: str | Path = "<scenario>",
                   character: Character | None = None) -> Scenario:
    """Parse and validate scenario TOML text (``path`` is used in messages and to resolve
    relative database paths)."""
    chk = _Checker(text, path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    for key in doc:
        if key not in _TOP_KEYS:
            raise chk.fail(key, f"unknown key; known keys: {', '.join(sorted(_TOP_KEYS))}")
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
    if database not in DATABASES:
        db_path = Path(database)
        if not db_path.is_absolute():
            db_path = Path(str(path)).parent / db_path
        if db_path.suffix != ".npz" or not db_path.is_file():
            raise chk.fail("database", f"unknown database {database!r}: neither an embedded "
                           f"default ({', '.join(DATABASES)}) nor an existing .npz file")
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
    for key in start:
        if key not in _START_KEYS:
            raise chk.fail(f"start.{key}", f"unknown key; known: {', '.join(sorted(_START_KEYS))}",
                           "start")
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
    for key, value in solver.items():
        if key not in _SOLVER_KEYS:
            raise chk.fail(f"solver.{key}", f"unknown solver setting; known: "
                           f"{', '.join(_SOLVER_KEYS)}", "solver")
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
        for key in d:
            if key not in _DRAG_KEYS:
                raise chk.fail(f"drag.{key}", f"unknown key; known: {', '.join(sorted(_DRAG_KEYS))}",
                               sec, i)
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
    for key, value in render.items():
        if key not in _RENDER_KEYS:
            raise chk.fail(f"render.{key}", f"unknown key; known: {', '.join(sorted(_RENDER_KEYS))}",
                           "render")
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
                    path=Path(str(path)))


# ----------------------------------------------------------------------------- running
_DEFAULT_DBS: dict[str, Any] = {}


def load_database(scenario: Scenario):
    """The scenario's MotionDatabase (embedded default or .npz), checked against the scene."""
    from .database import MotionDatabase

    if scenario.database in DATABASES:
        # The embedded defaults are deterministic: build each once per process.
        db = _DEFAULT_DBS.get(scenario.database)
        if db is None:
            db = _DEFAULT_DBS[scenario.database] = MotionDatabase.default(scenario.database)
    else:
        db = MotionDatabase.load(scenario.database)
    db_scene = getattr(db, "scene", None)
    if db_scene is not None and db_scene != scenario.scene:
        raise ScenarioError(f"{scenario.path}: key 'database': database {scenario.database!r} "
                            f"belongs to scene {db_scene!r}, the scenario's scene is "
                            f"{scenario.scene!r}")
    return db


def _start_error(scenario: Scenario, key: str, problem: str) -> ScenarioError:
    line = None
    if scenario.path is not None and scenario.path.is_file():
        line = _line_of(scenario.path.read_text(encoding="utf-8"), key, "start")
    where = f"{scenario.path}:{line}" if line else f"{scenario.path}"
    return ScenarioError(f"{where}: key 'start.{key}': {problem}")


def start_record(scenario: Scenario, db) -> int | None:
    """Database index of the start posture (None for a named pose such as standing)."""
    st = scenario.start
    if "record" in st:
        idx = int(st["record"])
        if idx >= len(db):
            raise _start_error(scenario, "record", f"record {idx} out of range; the database "
                               f"has {len(db)} records")
        return idx
    if "source" in st:
        sources = list(db.sources)
        if st["source"] not in sources:
            raise _start_error(scenario, "source", f"no clip {st['source']!r} in the database; "
                               f"clips: {', '.join(sources)}")
        rec = np.flatnonzero(np.asarray(db.record_source) == sources.index(st["source"]))
        if rec.size == 0:
            raise _start_error(scenario, "source", f"clip {st['source']!r} has no records left "
                               "after filtering")
        frame = int(st.get("frame", 0))
        fr = np.asarray(db.record_frame)[rec]
        return int(rec[np.argmin(np.abs(fr - frame))])  # nearest kept frame of the clip
    return None


def start_pose(scenario: Scenario, db, character: Character) -> np.ndarray:
    """The start posture (nq,) named by ``scenario.start``."""
    idx = start_record(scenario, db)
    if idx is not None:
        return np.array(db.poses[idx], dtype=float)
    if scenario.start["pose"] == "standing":
        return character.standing_pose()
    return character.place_on_floor(character.default_pose())


def target_paths(scenario: Scenario, pose0: np.ndarray, character: Character) -> dict[str, np.ndarray]:
    """Every constrained joint's target path (T, 3), metres: held joints stay put."""
    points = character.points(pose0)
    times = np.linspace(0.0, 1.0, scenario.frames)
    out: dict[str, np.ndarray] = {}
    for j in scenario.hold:
        out[j] = np.repeat(points[character.point_index(j)][None], scenario.frames, axis=0)
    for d in scenario.drags:
        if d.origin == "world":
            origin = np.zeros(3)
        elif d.origin == "start":
            origin = points[character.point_index(d.joint)]
        else:
            origin = points[character.point_index(d.origin)]
        out[d.joint] = d.path(times, origin)
    return out


@dataclass
class MethodRun:
    """One method's motion along the scenario's targets, with its audit."""

    method: str
    qpos: np.ndarray  # (T, nq)
    times: np.ndarray | None  # (T,) seconds per frame (the step's own timing); None: a file
    residuals: dict[str, np.ndarray]  # joint -> (T,) metres
    fallback: np.ndarray  # (T,) bool: the damped null-space solve was used
    audit: MotionAudit


@dataclass
class ScenarioRun:
    scenario: Scenario
    db_size: int | None  # None: a motion file's audit, no database
    pose0: np.ndarray
    targets: dict[str, np.ndarray]
    runs: dict[str, MethodRun]
    wall_time: float = 0.0


def method_names() -> tuple[str, ...]:
    """Every method by name: the keys of :data:`topoik_robot.solver.SOLVERS` (imported here,
    on first use, so the command line starts without the solver)."""
    from .solver import SOLVERS

    return tuple(SOLVERS)


#: ``--method`` words that name several methods: "both" is the paper's comparison.
METHOD_GROUPS = {"both": ("topology", "kinematic")}


def resolve_methods(choice: str | Sequence[str] | None) -> tuple[str, ...]:
    """Method names from ``"all"``, ``"both"``, a name, or comma-separated names.

    Raises :class:`~topoik_robot.errors.SolverError` for an unknown name.
    """
    from .errors import SolverError

    known = method_names()
    if choice is None or choice == "all":
        return known
    words = choice.split(",") if isinstance(choice, str) else list(choice)
    out: list[str] = []
    for w in (w.strip() for w in words):
        for name in METHOD_GROUPS.get(w, (w,)):
            if name not in known:
                raise SolverError(f"unknown method {name!r}; known: {', '.join(known)}, "
                                  f"{', '.join(METHOD_GROUPS)} or all")
            if name not in out:
                out.append(name)
    if not out:
        raise SolverError(f"no method given; known: {', '.join(known)}")
    return tuple(out)


def make_solver(method: str, db, settings: Mapping[str, Any]):
    """``SOLVERS[method](db, **settings)``; bad settings raise ScenarioError."""
    from .solver import SOLVERS

    (method,) = resolve_methods([method])
    try:
        return SOLVERS[method](db, **settings)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"invalid solver settings {dict(settings)}: {exc}") from None


def run_scenario(scenario: Scenario, methods: Sequence[str] | None = None, *,
                 tolerance: float | None = None, frames: int | None = None, db=None,
                 progress: Callable[[str, int, int], None] | None = None) -> ScenarioRun:
    """Drive each method along the scenario's targets and audit every frame.

    ``methods``: names of :data:`~topoik_robot.solver.SOLVERS` (default: every one);
    ``tolerance`` (m) and ``frames`` override the file's values on a copy (``scenario``
    itself is left as it is); ``db`` a preloaded database.
    """
    methods = resolve_methods(methods)
    scenario = scenario.with_frames(frames)
    if tolerance is not None:
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise ScenarioError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
        scenario = replace(scenario, tolerance=float(tolerance))
    t_start = time.perf_counter()
    db = db if db is not None else load_database(scenario)
    character = db.character
    pose0 = start_pose(scenario, db, character)
    targets = target_paths(scenario, pose0, character)
    audit = ContactAudit(scenario.scene)
    runs: dict[str, MethodRun] = {}
    T = scenario.frames
    for method in methods:
        ik = make_solver(method, db, scenario.solver)
        pose = pose0.copy()
        qpos = np.empty((T, pose0.size))
        times = np.empty(T)
        fallback = np.zeros(T, dtype=bool)
        res = {j: np.empty(T) for j in targets}
        for f in range(T):
            pose = ik.step(pose, {j: p[f] for j, p in targets.items()})
            r = ik.last_result
            qpos[f] = pose
            times[f] = r.time
            fallback[f] = r.fallback
            for j in targets:
                res[j][f] = r.residuals[j]
            if progress is not None:
                progress(method, f + 1, T)
        runs[method] = MethodRun(method=method, qpos=qpos, times=times, residuals=res,
                                 fallback=fallback,
                                 audit=audit.check_many(qpos, scenario.tolerance))
    return ScenarioRun(scenario=scenario, db_size=len(db), pose0=pose0, targets=targets,
                       runs=runs, wall_time=time.perf_counter() - t_start)


def motion_label(path: str | Path) -> str:
    """The method column of a motion file: ``motion_topology.npz`` -> ``topology`` (as the
    audit wrote it), anything else (an editor's ``motion_001.npz``) -> ``motion``."""
    stem = Path(path).stem
    rest = stem.removeprefix("motion_")
    return rest if rest != stem and not rest.isdigit() and rest else "motion"


def audit_motion(path: str | Path, scene: str | Path | None = None, *,
                 tolerance: float | None = None) -> ScenarioRun:
    """Audit every frame of a motion ``.npz`` in ``scene`` (basic, chair, ladder or an MJCF
    path; default: the scene the file names). The run has no targets and no frame times."""
    from .errors import MotionError
    from .motion_file import read_motion

    motion = read_motion(path)
    scene = scene if scene is not None else motion.scene
    if scene is None:
        raise MotionError(f"{path}: the file names no scene; give --scene basic, chair, "
                          f"ladder or an MJCF file")
    tol = DEFAULT_TOLERANCE if tolerance is None else tolerance
    if not (math.isfinite(tol) and tol >= 0):
        raise ScenarioError(f"tolerance must be a finite number >= 0, got {tol!r}")
    t_start = time.perf_counter()
    audit = ContactAudit(scene)
    T, nq = motion.qpos.shape
    if nq != audit.nq:
        raise MotionError(f"{path}: poses have {nq} values, scene {scene} needs {audit.nq}")
    label = motion_label(path)
    sc = Scenario(name=Path(path).stem, scene=str(scene), database="", frames=T,
                  fps=motion.fps, tolerance=float(tol), path=Path(path))
    run = MethodRun(method=label, qpos=motion.qpos, times=None, residuals={},
                    fallback=np.zeros(T, dtype=bool),
                    audit=audit.check_many(motion.qpos, float(tol)))
    return ScenarioRun(scenario=sc, db_size=None, pose0=motion.qpos[0], targets={},
                       runs={label: run}, wall_time=time.perf_counter() - t_start)


# ----------------------------------------------------------------------------- report
def _frame_depths(rep: AuditReport, kinds: Sequence[str]) -> float:
    return max((p.depth for p in rep.penetrations if p.kind in kinds), default=0.0)


def _pct(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if values.size else 0.0


def method_summary(run: ScenarioRun, method: str) -> dict[str, Any]:
    """Report entry of one method (depths and errors in metres, times in milliseconds)."""
    r = run.runs[method]
    sc = run.scenario
    frames = r.audit.frames
    so = np.array([_frame_depths(f, ("self", "object")) for f in frames])
    self_d = np.array([_frame_depths(f, ("self",)) for f in frames])
    obj_d = np.array([_frame_depths(f, ("object",)) for f in frames])
    floor_d = np.array([_frame_depths(f, ("floor",)) for f in frames])
    counts: dict[str, list] = {}
    for f in frames:
        seen = set()
        for p in f.penetrations:
            if p.kind == "floor":
                continue
            entry = counts.setdefault(p.pair, [0, 0.0, p.kind])
            entry[1] = max(entry[1], p.depth)
            if p.pair not in seen:
                entry[0] += 1
                seen.add(p.pair)
    worst = sorted(counts.items(), key=lambda kv: (-kv[1][0], -kv[1][1]))[:5]
    dragged = [d.joint for d in sc.drags]
    drag_err = (np.max(np.stack([r.residuals[j] for j in dragged]), axis=0) if dragged
                else np.zeros(0))
    hold_err = (np.max(np.stack([r.residuals[j] for j in sc.hold]), axis=0) if sc.hold
                else np.zeros(0))
    pen = so > 0
    ms = None if r.times is None else 1000 * r.times
    return {
        "frames": len(frames),
        "db_size": run.db_size,
        "penetrating_frames": int(np.count_nonzero(pen)),
        "self_frames": int(np.count_nonzero(self_d > 0)),
        "object_frames": int(np.count_nonzero(obj_d > 0)),
        "floor_frames": int(np.count_nonzero(floor_d > 0)),
        "max_depth": float(so.max(initial=0.0)),
        "mean_depth": float(so[pen].mean()) if pen.any() else 0.0,
        "floor_max_depth": float(floor_d.max(initial=0.0)),
        "worst_pairs": [{"pair": k, "frames": v[0], "max_depth": v[1], "kind": v[2]}
                        for k, v in worst],
        "dragged_error_median": _pct(drag_err, 50) if dragged else None,
        "dragged_error_p90": _pct(drag_err, 90) if dragged else None,
        "dragged_error_max": float(drag_err.max()) if dragged else None,
        "held_error_median": _pct(hold_err, 50) if sc.hold else None,
        "held_error_p90": _pct(hold_err, 90) if sc.hold else None,
        "frame_time_median_ms": None if ms is None else _pct(ms, 50),
        "frame_time_p90_ms": None if ms is None else _pct(ms, 90),
        "fallback_frames": int(np.count_nonzero(r.fallback)),
    }


def build_report(run: ScenarioRun) -> dict[str, Any]:
    """The JSON-ready report of a scenario run (see the module docstring for units)."""
    sc = run.scenario
    return {
        "scenario": sc.name,
        "description": sc.description,
        "file": _display_path(sc.path) if sc.path else None,
        "scene": sc.scene,
        "kind": "scenario" if run.db_size is not None else "motion",
        "database": sc.database or None,
        "db_size": run.db_size,
        "frames": sc.frames,
        "fps": sc.fps,
        "tolerance": sc.tolerance,
        "held": list(sc.hold),
        "dragged": [d.joint for d in sc.drags],
        "units": {"depth": "m", "error": "m", "time": "ms"},
        "wall_time_s": run.wall_time,
        "methods": {m: method_summary(run, m) for m in run.runs},
    }


# ----------------------------------------------------------------------------- outputs
def frames_csv(run: ScenarioRun) -> str:
    """One row per frame and method."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    joints = list(run.targets)
    dragged = {d.joint for d in run.scenario.drags}
    w.writerow(["method", "frame", "time_s", "penetrating", "max_depth_m", "self_depth_m",
                "object_depth_m", "floor_depth_m", "pairs", "dragged_error_m", "held_error_m",
                "frame_time_ms", "fallback"] + [f"err_{j}_m" for j in joints])
    for method, r in run.runs.items():
        for f, rep in enumerate(r.audit.frames):
            so = _frame_depths(rep, ("self", "object"))
            pairs = sorted({p.pair for p in rep.penetrations if p.kind != "floor"})
            de = max((r.residuals[j][f] for j in joints if j in dragged), default=0.0)
            he = max((r.residuals[j][f] for j in joints if j not in dragged), default=0.0)
            w.writerow([method, f, f"{f / run.scenario.fps:.4f}", int(so > 0), f"{so:.5f}",
                        f"{_frame_depths(rep, ('self',)):.5f}",
                        f"{_frame_depths(rep, ('object',)):.5f}",
                        f"{_frame_depths(rep, ('floor',)):.5f}", ";".join(pairs), f"{de:.5f}",
                        f"{he:.5f}", "" if r.times is None else f"{1000 * r.times[f]:.3f}",
                        int(r.fallback[f])]
                       + [f"{r.residuals[j][f]:.5f}" for j in joints])
    return buf.getvalue()


def key_frames(run: ScenarioRun, count: int = 4) -> list[int]:
    """Frames worth a picture: evenly spread, plus each method's deepest penetration."""
    T = run.scenario.frames
    picks = [int(round(x)) for x in np.linspace(0, T - 1, count)]
    for r in run.runs.values():
        d = r.audit.max_depth_per_frame
        if d.size and d.max() > 0:
            picks.append(int(np.argmax(d)))
    return sorted(set(picks))


def picture_camera(run: ScenarioRun, renderer, frames: Sequence[int], base):
    """The key frames' camera (:func:`topoik_robot.render.choose_camera`): it shows each
    dragged joint and its target in every key frame, and each method's worst contact
    (the deepest of the whole run counts three times). Without a ``lookat`` and
    ``distance`` in the scenario's [render] table it frames the poses and the target paths."""
    import mujoco

    from . import render

    ch = Character()
    model = renderer.model
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(model.nbody)]

    def bodies_of(joint: str) -> frozenset[str]:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, joint)
        b = int(model.site_bodyid[sid]) if sid >= 0 else names.index(joint)
        return frozenset({names[b], names[int(model.body_parentid[b])]})

    dragged = {d.joint: bodies_of(d.joint) for d in run.scenario.drags}
    deepest = max(((p.depth, f, m) for m, r in run.runs.items()
                   for f in range(len(r.audit.frames))
                   for p in r.audit.frames[f].penetrations if p.kind != "floor"), default=None)
    views, fit = [], [p for p in run.targets.values()]
    for f in frames:
        for m, r in run.runs.items():
            pose = r.qpos[f]
            points = ch.points(pose)
            fit.append(points)
            its = []
            for j, bodies in dragged.items():
                its.append(render.Interest(run.targets[j][f], bodies, free=True))
                its.append(render.Interest(points[ch.point_index(j)], bodies))
            worst = max((p for p in r.audit.frames[f].penetrations if p.kind != "floor"),
                        key=lambda p: p.depth, default=None)
            if worst is not None:
                weight = 3.0 if deepest is not None and deepest[1:] == (f, m) else 1.0
                its.append(render.Interest(np.array(worst.position),
                                           frozenset({worst.body1, worst.body2}), weight))
            views.append((pose, its))
    framing = None if {"lookat", "distance"} <= set(run.scenario.render) else np.concatenate(fit)
    return render.choose_camera(renderer, views, base, fit=framing)


def write_outputs(run: ScenarioRun, out_dir: str | Path, *, report: dict | None = None,
                  pictures: bool = True, n_key_frames: int = 4,
                  motions: bool = True) -> dict[str, Any]:
    """Write report.json, frames.csv, motion_<method>.npz (with ``motions``),
    penetration.png and frames/*.png into ``out_dir``. Returns the report.

    The files are written into a temporary folder and moved into ``out_dir`` together once
    all are done: an error (a bad path, a failed render) leaves ``out_dir`` as it was.
    """
    with staged_dir(out_dir) as out:
        return _write_outputs(run, out, report if report is not None else build_report(run),
                              pictures, n_key_frames, motions)


def _write_outputs(run: ScenarioRun, out: Path, report: dict, pictures: bool,
                   n_key_frames: int, motions: bool) -> dict[str, Any]:
    sc = run.scenario
    files = ["report.json", "frames.csv"]
    if motions:
        for method, r in run.runs.items():
            save_npz(out / f"motion_{method}.npz", qpos=r.qpos, fps=np.float64(sc.fps),
                     scene=np.str_(sc.scene))
            files.append(f"motion_{method}.npz")
    atomic_write_text(out / "frames.csv", frames_csv(run))
    if pictures:
        from . import render

        depths = {m: np.array([_frame_depths(f, ("self", "object")) for f in r.audit.frames])
                  for m, r in run.runs.items()}
        render.plot_penetration(depths, out / "penetration.png", tolerance=sc.tolerance,
                                fps=sc.fps, title=f"{sc.name}: self and object penetration")
        files.append("penetration.png")
        cam = render.Camera(**{k: (tuple(v) if k == "lookat" else float(v))
                               for k, v in sc.render.items()})
        frames = key_frames(run, n_key_frames)
        paths = [run.targets[d.joint] for d in sc.drags]
        with render.SceneRenderer(sc.scene, width=420, height=420, camera=cam) as rdr:
            if "azimuth" not in sc.render:
                rdr.camera = picture_camera(run, rdr, frames, cam)
            for f in frames:
                poses = {m: r.qpos[f] for m, r in run.runs.items()}
                reps = {m: r.audit.frames[f] for m, r in run.runs.items()}
                img = render.render_comparison(rdr, poses, reps,
                                               [p[f] for p in run.targets.values()],
                                               caption=f"frame {f}: ", paths=paths)
                name = f"frames/frame_{f:04d}.png"
                render.save_png(img, out / name)
                files.append(name)
    report["files"] = files
    atomic_write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report


# ----------------------------------------------------------------------------- tables
def _num(value: float | None, width: int, scale: float = 1.0) -> str:
    """``scale * value`` with one decimal in ``width`` columns; "-" for a missing value."""
    return f"{'-':>{width}s}" if value is None else f"{scale * value:{width}.1f}"


def summary_table(report: Mapping[str, Any]) -> str:
    """A plain-text table of one report, one row per method."""
    db = f"DB {report['db_size']} records" if report.get("db_size") is not None else "a motion file"
    mw = max([10, *map(len, report["methods"])])  # method column: the longest name
    rows = [f"{report['scenario']}: scene {report['scene']}, {db}, "
            f"{report['frames']} frames, tolerance {1000 * report['tolerance']:g} mm",
            f"{'method':{mw}s} {'pen.frames':>10s} {'max mm':>7s} {'mean mm':>7s} {'floor':>5s} "
            f"{'drag med mm':>11s} {'drag p90 mm':>11s} {'hold p90 mm':>11s} "
            f"{'ms med':>7s} {'ms p90':>7s}  worst pairs"]
    for m, s in report["methods"].items():
        pairs = ", ".join(f"{p['pair']}({p['frames']})" for p in s["worst_pairs"][:3]) or "-"
        rows.append(
            f"{m:{mw}s} {s['penetrating_frames']:>4d}/{s['frames']:<5d} {1000 * s['max_depth']:7.1f} "
            f"{1000 * s['mean_depth']:7.1f} {s['floor_frames']:5d} "
            f"{_num(s['dragged_error_median'], 11, 1000)} {_num(s['dragged_error_p90'], 11, 1000)} "
            f"{_num(s['held_error_p90'], 11, 1000)} {_num(s['frame_time_median_ms'], 7)} "
            f"{_num(s['frame_time_p90_ms'], 7)}  {pairs}")
    return "\n".join(rows)


def table2(reports: Sequence[Mapping[str, Any]], markdown: bool = False) -> str:
    """The paper's Table 2 (database size, frame time for both methods) plus the penetration
    columns the paper showed only as pictures."""
    head = ["experiment", "DB size", "frames", "ours ms", "CH05 ms", "ours pen. frames",
            "CH05 pen. frames", "ours max mm", "CH05 max mm", "ours drag err mm",
            "CH05 drag err mm"]
    body = []
    for r in reports:
        t = r["methods"].get("topology", {})
        k = r["methods"].get("kinematic", {})

        def g(s, key, scale=1.0, fmt="{:.1f}"):
            return fmt.format(scale * s[key]) if s.get(key) is not None else "-"

        body.append([r["scenario"], str(r["db_size"]), str(r["frames"]),
                     g(t, "frame_time_median_ms"), g(k, "frame_time_median_ms"),
                     g(t, "penetrating_frames", fmt="{:.0f}"),
                     g(k, "penetrating_frames", fmt="{:.0f}"),
                     g(t, "max_depth", 1000), g(k, "max_depth", 1000),
                     g(t, "dragged_error_median", 1000), g(k, "dragged_error_median", 1000)])
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(row) + " |" for row in body]
        return "\n".join(lines)
    widths = [max(len(h), *(len(row[i]) for row in body)) if body else len(h)
              for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:{'<' if i == 0 else '>'}{w}}}" for i, w in enumerate(widths))
    return "\n".join([fmt.format(*head)] + [fmt.format(*row) for row in body])


def run_and_write(path: str | Path, out_dir: str | Path | None, *,
                  methods: Sequence[str] | None = None, tolerance: float | None = None,
                  frames: int | None = None, pictures: bool = True,
                  progress: Callable[[str, int, int], None] | None = None,
                  scene: str | Path | None = None) -> dict[str, Any]:
    """Load, run, report (and write into ``out_dir`` when given) one scenario file, or
    audit one motion ``.npz`` in ``scene`` (then ``methods`` and ``frames`` do not apply)."""
    from .motion_file import is_motion_path

    if is_motion_path(path):
        run = audit_motion(path, scene, tolerance=tolerance)
    else:
        if scene is not None:
            raise ScenarioError(f"{path}: a scenario names its own scene; --scene is for "
                                "motion files")
        scenario = load_scenario(resolve_scenario_path(path))
        run = run_scenario(scenario, methods, tolerance=tolerance, frames=frames,
                           progress=progress)
    report = build_report(run)
    if out_dir is not None:
        report = write_outputs(run, out_dir, report=report, pictures=pictures,
                               motions=run.db_size is not None)
    return report


__all__ = ["Drag", "METHODS",  # noqa: F822 - METHODS: module __getattr__
           "METHOD_GROUPS", "MethodRun", "Scenario", "ScenarioRun", "TopoIKError",
           "audit_motion", "build_report", "frames_csv", "list_scenarios", "load_scenario",
           "method_names", "motion_label", "parse_scenario", "resolve_methods", "run_and_write",
           "run_scenario", "scenarios_dir", "summary_table", "table2", "write_outputs"]


def __getattr__(name: str):
    # METHODS reads SOLVERS on first use: importing this module does not import the solver.
    if name == "METHODS":
        return method_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
