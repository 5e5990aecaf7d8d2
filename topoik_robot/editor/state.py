"""Interactive posture editor: the logic, without a window (paper sections 1 and 7).

One module on purpose: :class:`PostureEditor` is one state machine (handles, pins, undo,
method, recording), driven alike by the viewer and by scripts.

An animator drags a few end-effector *handles*; every frame the solver takes one step
toward the pinned handles' positions, the new posture is audited for penetrations and the
colliding bodies turn red. :class:`PostureEditor` holds all of that state and is driven by
plain method calls, so it is tested without a display; :mod:`topoik_robot.editor.viewer`
is the thin MuJoCo-viewer shell around it.

The editor's model (:mod:`topoik_robot.editor.scene`) is the audit scene's model plus one
mocap body per handle; the audit runs on the scene's own model, which has no handles.

Handles are *pinned* (a positional constraint) or *free* (they ride on the end effector
and constrain nothing). By default the feet are pinned where they stand and the head and
hands are free; dragging a handle pins it. Undo restores the state before the last drag
(or pin toggle, reset, method switch).

Files (postures and recorded motions) are ``.npz`` archives with ``qpos`` (T, nq) and
``fps``, written atomically (temporary file + :func:`os.replace`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from .._atomic import save_npz
from ..audit import DEFAULT_TOLERANCE, AuditReport, ContactAudit
from ..character import END_EFFECTORS
from ..errors import EditorError
from ..solver import SOLVERS, TopologyIK
from .scene import (
    COLLIDING_RGBA,
    DRAGGED_RGBA,
    FREE_RGBA,
    HANDLE_PREFIX,
    PINNED_RGBA,
    STRAINED_RGBA,
    build_editor_model,
    check_database_fits,
    qpos_map,
)

if TYPE_CHECKING:
    from ..database import MotionDatabase

def next_free_path(folder: str | Path, stem: str, suffix: str = ".npz") -> Path:
    """``folder/stem_001.npz``, ``stem_002.npz``, ...: the first that does not exist."""
    folder = Path(folder)
    for i in range(1, 100000):
        p = folder / f"{stem}_{i:03d}{suffix}"
        if not p.exists():
            return p
    raise EditorError(f"no free file name for {stem} in {folder}")


# ----------------------------------------------------------------------------- state
@dataclass
class Handle:
    """A draggable end-effector target: ``position`` (3,) world metres, ``pinned``."""

    name: str
    position: np.ndarray
    pinned: bool = False


@dataclass
class FrameInfo:
    """What one :meth:`PostureEditor.step` did, for the overlay and the benchmarks."""

    frame: int
    method: str
    solved: bool
    solve_time: float  # s (0 when the solver was skipped: nothing changed)
    audit_time: float  # s
    frame_time: float  # s, the whole logic step
    max_error: float  # m, largest |target - end effector| over pinned handles
    errors: dict[str, float]
    penetrations: int
    max_depth: float  # m
    colliding: set[str]  # colliding body names
    recording: bool
    recorded: int


@dataclass
class _Snapshot:
    pose: np.ndarray
    handles: dict[str, tuple[np.ndarray, bool]]
    method: str
    converged: bool


@dataclass
class _Recording:
    poses: list[np.ndarray] = field(default_factory=list)
    times: list[float] = field(default_factory=list)


# ----------------------------------------------------------------------------- the editor
class PostureEditor:
    """Handles -> targets -> solver step -> audit -> colours, plus recording and undo.

    ``db``: the motion database (its character and scene); ``scene``: the audit scene
    (default ``db.scene``); ``method``: ``"topology"`` (TopologyIK) or ``"kinematic"``
    (the CH05 baseline); ``audit_every``: audit every n-th frame (and whenever the pose
    changed); ``tolerance``: audit penetration tolerance (m); ``fps``: the nominal frame
    rate (recording clock and export rate); ``pose``: the initial posture (default: the
    character's standing pose in the basic scene, the database's first pose elsewhere);
    ``pinned``: handles pinned at the start (default: the feet).
    """

    def __init__(self, db: MotionDatabase, scene: str | Path | None = None, *,
                 method: str = "topology", audit_every: int = 1, tolerance: float = DEFAULT_TOLERANCE,
                 fps: float = 30.0, pose: np.ndarray | None = None,
                 pinned: Sequence[str] = ("lfoot", "rfoot"), reach_tolerance: float = 0.01,
                 max_undo: int = 100, solver_options: Mapping[str, Any] | None = None) -> None:
        if method not in SOLVERS:
            raise EditorError(f"unknown method {method!r}; known: {', '.join(SOLVERS)}")
        if int(audit_every) != audit_every or audit_every < 1:
            raise EditorError(f"audit_every must be an integer >= 1, got {audit_every!r}")
        if not (math.isfinite(fps) and fps > 0):
            raise EditorError(f"fps must be a positive number, got {fps!r}")
        self.db = db
        self.character = db.character
        self.scene = str(scene if scene is not None else db.scene)
        self.audit = ContactAudit(self.scene)
        check_database_fits(db, self.scene, audit=self.audit)
        self.tolerance = float(tolerance)
        self.audit_every = int(audit_every)
        self.fps = float(fps)
        self.reach_tolerance = float(reach_tolerance)
        self.max_undo = int(max_undo)
        self._solver_options = dict(solver_options or {})
        self._solvers: dict[str, TopologyIK] = {}
        self.method = method
        self._solver(method)

        ch = self.character
        if pose is None:
            pose = ch.standing_pose() if self.scene == "basic" else db.poses[0].copy()
        self.initial_pose = ch.check_pose(pose).copy()
        self.pose = self.initial_pose.copy()
        sites = {n: ch.site_position(self.pose, n) for n in END_EFFECTORS}
        for n in pinned:
            self._check_handle(n)
        self.initial_pinned = tuple(pinned)
        self.handles: dict[str, Handle] = {
            n: Handle(n, sites[n].copy(), n in pinned) for n in END_EFFECTORS}

        # Editor model: scene + handles; map character qpos -> scene qpos -> editor qpos.
        self.model = build_editor_model(self.audit.path, sites)
        self.data = mujoco.MjData(self.model)
        self._to_scene = qpos_map(ch.model, self.audit.model)
        self._to_editor = qpos_map(ch.model, self.model)
        self._scene_qpos = self.audit.model.qpos0.copy()
        self._mocap = {n: int(self.model.body_mocapid[mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_BODY, HANDLE_PREFIX + n)]) for n in END_EFFECTORS}
        self._handle_geom = {n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM,
                                                  HANDLE_PREFIX + n) for n in END_EFFECTORS}
        self._handle_body = {mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY,
                                               HANDLE_PREFIX + n): n for n in END_EFFECTORS}
        self.base_rgba = self.model.geom_rgba.copy()
        body_names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
                      for b in range(self.model.nbody)]
        self._geoms_of: dict[str, np.ndarray] = {}
        for b, name in enumerate(body_names):
            if b == 0:  # the world body (floor plane): never painted
                continue
            self._geoms_of[name] = np.flatnonzero(self.model.geom_bodyid == b)

        self.frame = 0
        self.time = 0.0
        self.dragging: str | None = None
        self.report: AuditReport = self.audit.check(self.scene_pose())
        self.errors: dict[str, float] = {}
        self._converged = False
        self._idle_frames = 0
        self._last_targets: dict[str, np.ndarray] = {}
        self._audited_pose: np.ndarray | None = None
        self._undo: list[_Snapshot] = []
        self.recording = False
        self._rec = _Recording()
        self._rec_exported = False
        self.last_info: FrameInfo | None = None
        self.messages: list[str] = []
        self._update_errors()
        self.apply_colours()
        self.write_data()

    # -------------------------------------------------------------- names
    def _check_handle(self, name: str) -> None:
        if name not in END_EFFECTORS:
            raise EditorError(f"unknown handle {name!r}; known: {', '.join(END_EFFECTORS)}")

    def handle_of_body(self, body_id: int) -> str | None:
        """The handle whose mocap body is ``body_id`` in :attr:`model`, or None."""
        return self._handle_body.get(int(body_id))

    def mocap_index(self, name: str) -> int:
        self._check_handle(name)
        return self._mocap[name]

    def _solver(self, method: str) -> TopologyIK:
        if method not in self._solvers:
            self._solvers[method] = SOLVERS[method](self.db, **self._solver_options)
        return self._solvers[method]

    @property
    def solver(self) -> TopologyIK:
        return self._solver(self.method)

    # -------------------------------------------------------------- undo
    def _snapshot(self) -> _Snapshot:
        return _Snapshot(self.pose.copy(),
                         {n: (h.position.copy(), h.pinned) for n, h in self.handles.items()},
                         self.method, self._converged)

    def push_undo(self) -> None:
        """Remember the current state; :meth:`undo` returns to it."""
        self._undo.append(self._snapshot())
        if len(self._undo) > self.max_undo:
            del self._undo[0]

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    def undo(self) -> bool:
        """Return to the state before the last drag, pin toggle, reset or method switch."""
        self.end_drag()
        if not self._undo:
            self.messages.append("nothing to undo")
            return False
        s = self._undo.pop()
        self.pose = s.pose.copy()
        for n, (pos, pinned) in s.handles.items():
            self.handles[n].position = pos.copy()
            self.handles[n].pinned = pinned
        self.method = s.method
        self._converged = s.converged
        self._last_targets = self.targets()
        self._idle_frames = 0
        self.messages.append("undo")
        return True

    # -------------------------------------------------------------- handles
    def targets(self) -> dict[str, np.ndarray]:
        """Positions of the pinned handles: the solver's targets."""
        return {n: h.position.copy() for n, h in self.handles.items() if h.pinned}

    def drag(self, name: str, position: Sequence[float]) -> None:
        """Move a handle as part of a drag (the first call of a drag is one undo step).

        A dragged handle is pinned.
        """
        self._check_handle(name)
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise EditorError(f"handle position must be 3 finite numbers, got {position!r}")
        if self.dragging != name:
            self.end_drag()
            self.push_undo()
            self.dragging = name
        h = self.handles[name]
        h.pinned = True
        h.position = p.copy()

    def end_drag(self) -> None:
        """The mouse button was released."""
        self.dragging = None

    def set_pinned(self, name: str, pinned: bool) -> None:
        """Pin (constrain at its current position) or release (free) a handle."""
        self._check_handle(name)
        h = self.handles[name]
        if h.pinned == bool(pinned):
            return
        self.push_undo()
        h.pinned = bool(pinned)
        if h.pinned:  # pin where the end effector is now
            h.position = self.character.site_position(self.pose, name)
        self.messages.append(f"{name} {'pinned' if h.pinned else 'released'}")

    def toggle_pin(self, name: str) -> bool:
        """Toggle a handle between pinned and free; returns the new state."""
        self._check_handle(name)
        self.set_pinned(name, not self.handles[name].pinned)
        return self.handles[name].pinned

    # -------------------------------------------------------------- posture / method
    def reset(self) -> None:
        """Back to the initial posture, handles on the end effectors, default pins."""
        self.end_drag()
        self.push_undo()
        self.pose = self.initial_pose.copy()
        for n, h in self.handles.items():
            h.position = self.character.site_position(self.pose, n)
            h.pinned = n in self.initial_pinned
        self._converged = False
        self.messages.append("reset")

    def set_method(self, method: str) -> None:
        """Switch solver: ``"topology"`` or ``"kinematic"`` (CH05), to compare live."""
        if method not in SOLVERS:
            raise EditorError(f"unknown method {method!r}; known: {', '.join(SOLVERS)}")
        if method == self.method:
            return
        self.push_undo()
        self._solver(method)
        self.method = method
        self._converged = False
        self.messages.append(f"method: {method}")

    def toggle_method(self) -> str:
        """Topology-aware <-> CH05, keeping a name's suffix (``topology-paper`` <->
        ``kinematic-paper``) when both exist; else the next method of SOLVERS."""
        a, b = "topology", "kinematic"
        m = self.method
        other = b + m[len(a):] if m.startswith(a) else a + m[len(b):] if m.startswith(b) else ""
        if other not in SOLVERS:
            names = list(SOLVERS)
            other = names[(names.index(m) + 1) % len(names)]
        self.set_method(other)
        return self.method

    def scene_pose(self, pose: np.ndarray | None = None) -> np.ndarray:
        """A character pose as the audit scene's qpos."""
        q = self._scene_qpos.copy()
        q[self._to_scene] = self.pose if pose is None else pose
        return q

    # -------------------------------------------------------------- the frame
    def _targets_changed(self, targets: Mapping[str, np.ndarray]) -> bool:
        if targets.keys() != self._last_targets.keys():
            return True
        return any(not np.array_equal(targets[k], self._last_targets[k]) for k in targets)

    def _update_errors(self) -> None:
        pts = self.character.points(self.pose)
        self.errors = {
            n: float(np.linalg.norm(pts[self.character.point_index(n)] - h.position))
            for n, h in self.handles.items() if h.pinned}
        for n, h in self.handles.items():  # free handles ride on their end effector
            if not h.pinned:
                h.position = pts[self.character.point_index(n)].copy()

    def step(self, dt: float | None = None) -> FrameInfo:
        """One editor frame: solve toward the pinned handles, audit, colour, record.

        ``dt``: seconds since the last frame (recording clock); default ``1 / fps``.
        The solver is skipped while nothing changed and the posture has converged.
        """
        t0 = time.perf_counter()
        targets = self.targets()
        if self._targets_changed(targets):
            self._converged = False
            self._idle_frames = 0
        solved = False
        solve_time = 0.0
        if targets and not self._converged:
            new = self.solver.step(self.pose, targets)
            res = self.solver.last_result
            solve_time = res.time if res is not None else 0.0
            moved = float(np.max(np.abs(new - self.pose)))
            self.pose = new
            solved = True
            self._idle_frames += 1
            # Converged: targets met, or no progress, or a long time without a change.
            err = res.max_residual if res is not None else 0.0
            if (err < 1e-4 and moved < 1e-4) or moved < 1e-6 or self._idle_frames > 90:
                self._converged = True
        self._last_targets = targets
        self._update_errors()

        t1 = time.perf_counter()
        pose_changed = self._audited_pose is None or not np.array_equal(self._audited_pose,
                                                                        self.pose)
        if pose_changed and (self.frame % self.audit_every == 0 or not solved):
            self.report = self.audit.check(self.scene_pose(), tolerance=self.tolerance)
            self._audited_pose = self.pose.copy()
        audit_time = time.perf_counter() - t1
        self.apply_colours()
        self.write_data()

        self.time += (1.0 / self.fps) if dt is None else float(dt)
        if self.recording:
            self._rec.poses.append(self.pose.copy())
            self._rec.times.append(self.time)
        info = FrameInfo(
            frame=self.frame, method=self.method, solved=solved, solve_time=solve_time,
            audit_time=audit_time, frame_time=time.perf_counter() - t0,
            max_error=max(self.errors.values(), default=0.0), errors=dict(self.errors),
            penetrations=self.report.count, max_depth=self.report.max_depth,
            colliding=set(self.report.bodies), recording=self.recording,
            recorded=len(self._rec.poses))
        self.frame += 1
        self.last_info = info
        return info

    # -------------------------------------------------------------- output to the model
    def colours(self) -> np.ndarray:
        """Geom RGBA (ngeom, 4) of the editor model: colliding bodies red, handle states."""
        rgba = self.base_rgba.copy()
        for body in self.report.bodies:
            g = self._geoms_of.get(body)
            if g is not None and g.size:
                rgba[g] = COLLIDING_RGBA
        for n, h in self.handles.items():
            if n == self.dragging:
                c = DRAGGED_RGBA
            elif not h.pinned:
                c = FREE_RGBA
            elif self.errors.get(n, 0.0) > self.reach_tolerance:
                c = STRAINED_RGBA
            else:
                c = PINNED_RGBA
            rgba[self._handle_geom[n]] = c
        return rgba

    def apply_colours(self, model: mujoco.MjModel | None = None) -> None:
        (model or self.model).geom_rgba[:] = self.colours()

    def write_data(self, data: mujoco.MjData | None = None, *, skip: str | None = None) -> None:
        """Put the posture and the handles into an editor MjData (default :attr:`data`)
        and run kinematics. ``skip``: a handle whose mocap the viewer is moving."""
        d = self.data if data is None else data
        d.qpos[self._to_editor] = self.pose
        for n, h in self.handles.items():
            if n != skip:
                d.mocap_pos[self._mocap[n]] = h.position
        mujoco.mj_kinematics(self.model, d)

    # -------------------------------------------------------------- files
    def save_posture(self, path: str | Path) -> Path:
        """Save the current posture: ``qpos`` (1, nq), ``fps``, plus the handles."""
        names = list(self.handles)
        return save_npz(
            path, qpos=self.pose[None, :].copy(), fps=np.float64(self.fps),
            scene=np.str_(self.scene), method=np.str_(self.method),
            handle_names=np.array(names),
            handle_positions=np.array([self.handles[n].position for n in names]),
            handle_pinned=np.array([self.handles[n].pinned for n in names]))

    def start_recording(self) -> None:
        """Start a new recording (drops an earlier one)."""
        self._rec = _Recording()
        self._rec_exported = False
        self.recording = True
        self.messages.append("recording")

    def stop_recording(self) -> None:
        if self.recording:
            self.messages.append(f"recording stopped: {len(self._rec.poses)} frames")
        self.recording = False

    def toggle_recording(self) -> bool:
        if self.recording:
            self.stop_recording()
        else:
            self.start_recording()
        return self.recording

    @property
    def recorded_frames(self) -> int:
        return len(self._rec.poses)

    @property
    def unexported(self) -> bool:
        """A recording exists that was not exported since it was started."""
        return bool(self._rec.poses) and not self._rec_exported

    def recorded_motion(self, fps: float | None = None) -> np.ndarray:
        """The recording resampled to ``fps`` (default :attr:`fps`), (T, nq).

        Frames are sampled by zero-order hold on the recording clock, so a loop that ran
        slower or faster than ``fps`` still exports a motion with the right timing.
        """
        if not self._rec.poses:
            raise EditorError("nothing recorded: start a recording first")
        rate = self.fps if fps is None else float(fps)
        poses = np.array(self._rec.poses)
        times = np.array(self._rec.times) - self._rec.times[0]
        n = int(math.floor(times[-1] * rate + 1e-6)) + 1
        sample_t = np.arange(n) / rate
        idx = np.searchsorted(times, sample_t + 1e-9, side="right") - 1
        return poses[np.clip(idx, 0, len(poses) - 1)]

    def export_recording(self, path: str | Path, fps: float | None = None) -> Path:
        """Write the recording as a motion: ``qpos`` (T, nq) and ``fps``."""
        rate = self.fps if fps is None else float(fps)
        out = save_npz(path, qpos=self.recorded_motion(rate), fps=np.float64(rate),
                              scene=np.str_(self.scene))
        self._rec_exported = True
        self.messages.append(f"exported {out}")
        return out

    # -------------------------------------------------------------- overlay
    def overlay(self, loop_fps: float | None = None,
                render_fps: float | None = None) -> tuple[str, str]:
        """(titles, values) columns for the viewer's text overlay."""
        info = self.last_info
        rows = [("method", self.method + ("  (CH05)" if self.method == "kinematic" else ""))]
        if loop_fps is not None:
            rows.append(("editor loop", f"{loop_fps:.0f} fps"))
        if render_fps:
            rows.append(("rendered", f"{render_fps:.0f} fps"))
        if info is not None:
            rows.append(("frame", f"{info.frame_time * 1e3:.1f} ms (solve "
                                  f"{info.solve_time * 1e3:.1f}, "
                                  f"audit {info.audit_time * 1e3:.2f})"))
        err = max(self.errors.values(), default=0.0)
        rows.append(("constraint err", f"{err * 1e3:.1f} mm"))
        rows.append(("penetrations", f"{self.report.count}" + (
            f"  (max {self.report.max_depth * 1e3:.0f} mm)" if self.report.count else "")))
        rows.append(("pinned", " ".join(n for n, h in self.handles.items() if h.pinned) or "-"))
        rows.append(("recording", f"REC {self.recorded_frames}" if self.recording
                     else (f"{self.recorded_frames} frames" if self.recorded_frames else "off")))
        if self.messages:
            rows.append(("", self.messages[-1]))
        return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)
