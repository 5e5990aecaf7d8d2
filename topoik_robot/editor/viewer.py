"""The posture editor's window: a thin shell of ``mujoco.viewer.launch_passive`` around
:class:`~topoik_robot.editor.PostureEditor`.

Every viewer frame: read the handle being dragged (the viewer's perturbation, Ctrl + right
drag on a handle sphere after double-clicking it), handle keys, run one editor step, copy
posture, handles and colours into the viewer's model and data, and update the overlay.

MuJoCo's viewer binds nearly every letter to a rendering flag. The editor's keys are
chosen among the flags the shell can undo without side effects (visual flags and geom
groups 1-5), and the shell flips the flag back when it consumes the key.
"""

from __future__ import annotations

import copy
import queue
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TextIO

import mujoco
import numpy as np

from .._atomic import write_json
from ..character import END_EFFECTORS
from ..errors import ViewerError
from .script import Script, ScriptPlayer
from .state import PostureEditor, next_free_path

# GLFW key codes
KEY_BACKSPACE = 259
_V = mujoco.mjtVisFlag

#: key code -> (action, description, viewer side effect to undo: ("flag", i) | ("group", i))
KEYS: dict[int, tuple[str, str, tuple[str, int] | None]] = {
    ord("1") + i: (f"pin:{n}", f"pin / release {n}", ("group", i + 1))
    for i, n in enumerate(END_EFFECTORS)
}
KEYS.update({
    KEY_BACKSPACE: ("reset", "reset the posture", None),
    ord("Z"): ("undo", "undo the last drag", ("flag", int(_V.mjVIS_LIGHT))),
    ord("M"): ("method", "switch method (topology / CH05)", ("flag", int(_V.mjVIS_COM))),
    ord("P"): ("save", "save the posture", ("flag", int(_V.mjVIS_CONTACTSPLIT))),
    ord("V"): ("record", "start / stop recording", ("flag", int(_V.mjVIS_TENDON))),
    ord("E"): ("export", "export the recording", ("flag", int(_V.mjVIS_CONSTRAINT))),
})


def key_help() -> tuple[str, str]:
    """(keys, descriptions) columns for the overlay."""
    names = {KEY_BACKSPACE: "Backspace"}
    rows = [("1-5", "pin / release " + " ".join(END_EFFECTORS))]
    rows += [(names.get(k, chr(k)), d) for k, (a, d, _) in KEYS.items() if not a.startswith("pin:")]
    rows.append(("Ctrl+R drag", "move a handle (double-click it first)"))
    return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)


@dataclass
class RunSummary:
    """What a viewer session did (written as JSON by ``--summary``)."""

    frames: int = 0
    wall_time: float = 0.0
    loop_fps: float = 0.0  # editor loop frames per second over the session
    render_fps: float = 0.0  # frames the viewer rendered per second (overlay updates)
    logic_ms_mean: float = 0.0
    logic_ms_p95: float = 0.0
    logic_ms_max: float = 0.0
    penetrating_frames: int = 0
    max_penetrations: int = 0
    max_error: float = 0.0
    method: str = ""
    exit_reason: str = ""
    written: list[str] = field(default_factory=list)


class _Overlay(threading.Thread):
    """Pushes the latest overlay text to the viewer from its own thread.

    ``Handle.set_texts`` waits for the render thread to take the text (one rendered
    frame), so calling it from the editor loop would tie the loop to the render rate.
    The number of completed calls per second is the viewer's render rate.
    """

    def __init__(self, viewer) -> None:
        super().__init__(name="topoik-edit-overlay", daemon=True)
        self.viewer = viewer
        self.texts: list | None = None
        self.stop = threading.Event()
        self.renders = 0
        self.render_fps = 0.0
        self._times: list[float] = []

    def run(self) -> None:
        while not self.stop.is_set():
            texts = self.texts
            if texts is None:
                time.sleep(0.005)
                continue
            try:
                self.viewer.set_texts(texts)
            except Exception:  # the viewer went away
                return
            now = time.perf_counter()
            self.renders += 1
            self._times.append(now)
            self._times = [t for t in self._times if now - t < 1.0]
            if len(self._times) > 1:
                self.render_fps = (len(self._times) - 1) / (self._times[-1] - self._times[0])


class EditorShell:
    """Runs a :class:`PostureEditor` in MuJoCo's passive viewer.

    ``script``/``duration`` make it unattended; ``out_dir`` receives posture_NNN.npz and
    motion_NNN.npz; ``loop_fps`` caps the viewer loop rate (the editor's recording clock
    follows real time).
    """

    def __init__(self, editor: PostureEditor, *, script: Script | None = None,
                 duration: float | None = None, out_dir: str | Path = ".",
                 loop_fps: float = 60.0, show_ui: bool = False, shadows: bool = False,
                 log: TextIO | None = None) -> None:
        self.editor = editor
        self.player = ScriptPlayer(editor, script, out_dir) if script is not None else None
        self.duration = duration
        self.out_dir = Path(out_dir)
        self.loop_fps = float(loop_fps)
        self.show_ui = show_ui
        self.log = log if log is not None else sys.stdout
        self.summary = RunSummary(method=editor.method)
        self._keys: queue.SimpleQueue[int] = queue.SimpleQueue()
        # The viewer gets its own copies; the editor's model/data stay private to it.
        self.vmodel = copy.copy(editor.model)
        if not shadows:  # shadows cost ~3x render time with software GL (Xvfb, llvmpipe)
            self.vmodel.vis.quality.shadowsize = 0
        self.vdata = mujoco.MjData(self.vmodel)
        editor.write_data(self.vdata)

    # -------------------------------------------------------------- keys
    def _on_key(self, key: int) -> None:  # viewer thread: just queue it
        if key in KEYS:
            self._keys.put(key)

    def _handle_key(self, viewer, key: int) -> None:
        action, _, side = KEYS[key]
        if side is not None:  # undo the viewer's own use of the key
            kind, i = side
            arr = viewer.opt.flags if kind == "flag" else viewer.opt.geomgroup
            arr[i] = 1 - arr[i]
        self._do(action)

    def _do(self, action: str) -> None:
        ed = self.editor
        if action.startswith("pin:"):
            ed.toggle_pin(action[4:])
        elif action == "reset":
            ed.reset()
        elif action == "undo":
            ed.undo()
        elif action == "method":
            ed.toggle_method()
        elif action == "save":
            self._write(ed.save_posture(next_free_path(self.out_dir, "posture")))
        elif action == "record":
            ed.toggle_recording()
        elif action == "export":
            self.export()

    def _write(self, path: Path) -> None:
        self.summary.written.append(str(path))
        self.editor.messages.append(f"wrote {path.name}")
        print(f"topoik edit: wrote {path}", file=self.log, flush=True)

    def export(self) -> Path | None:
        if not self.editor.recorded_frames:
            self.editor.messages.append("nothing recorded (V starts recording)")
            return None
        path = self.editor.export_recording(next_free_path(self.out_dir, "motion"))
        self._write(path)
        return path

    # -------------------------------------------------------------- the loop
    def _read_drag(self, viewer) -> None:
        """Under the viewer lock: follow a handle the user is dragging."""
        ed = self.editor
        pert = viewer.perturb
        name = ed.handle_of_body(pert.select) if pert.select > 0 else None
        if name is not None and pert.active:
            mujoco.mjv_applyPerturbPose(self.vmodel, self.vdata, pert, 0)  # mocap only
            ed.drag(name, self.vdata.mocap_pos[ed.mocap_index(name)].copy())
        elif ed.dragging is not None and (self.player is None or self.player.done):
            ed.end_drag()

    def _setup_camera(self, viewer) -> None:
        root = self.editor.pose[:3]
        viewer.cam.lookat[:] = [root[0], root[1], 0.9]
        viewer.cam.distance = 3.6
        viewer.cam.azimuth = 150.0
        viewer.cam.elevation = -15.0

    def run(self) -> RunSummary:
        import mujoco.viewer

        ed = self.editor
        logic_times: list[float] = []
        t_start = time.perf_counter()
        period = 1.0 / self.loop_fps
        help_text = key_help()
        reason = "window closed"
        try:
            window = mujoco.viewer.launch_passive(self.vmodel, self.vdata,
                                                  key_callback=self._on_key,
                                                  show_left_ui=self.show_ui,
                                                  show_right_ui=self.show_ui)
        except Exception as exc:  # GLFW and GL failures come as plain exceptions of many types
            raise ViewerError(f"the viewer could not start: {exc}") from exc
        with window as viewer:
            with viewer.lock():
                self._setup_camera(viewer)
            overlay = _Overlay(viewer)
            overlay.start()
            last = time.perf_counter()
            fps_ema = self.loop_fps
            while viewer.is_running():
                now = time.perf_counter()
                if self.duration is not None and now - t_start >= self.duration:
                    reason = "duration"
                    break
                if self.player is not None and self.player.done and self.duration is None:
                    reason = "script done"
                    break
                dt = now - last
                last = now
                if dt > 0:
                    fps_ema = 0.9 * fps_ema + 0.1 / dt
                with viewer.lock():
                    while True:
                        try:
                            key = self._keys.get_nowait()
                        except queue.Empty:
                            break
                        self._handle_key(viewer, key)
                    self._read_drag(viewer)
                if self.player is not None:
                    self.player.advance()
                t0 = time.perf_counter()
                info = ed.step(dt if self.player is None and self.summary.frames else None)
                logic_times.append(time.perf_counter() - t0)
                s = self.summary
                s.frames += 1
                s.penetrating_frames += info.penetrations > 0
                s.max_penetrations = max(s.max_penetrations, info.penetrations)
                s.max_error = max(s.max_error, info.max_error)
                with viewer.lock():
                    self.vmodel.geom_rgba[:] = ed.model.geom_rgba
                    ed.write_data(self.vdata, skip=ed.dragging if self.player is None else None)
                overlay.texts = [
                    (mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                     *ed.overlay(fps_ema, overlay.render_fps)),
                    (mujoco.mjtFontScale.mjFONTSCALE_100, mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                     *help_text),
                ]
                viewer.sync()
                rest = period - (time.perf_counter() - now)
                if rest > 0:
                    time.sleep(rest)
            overlay.stop.set()
            overlay.join(2.0)
            self.summary.render_fps = overlay.renders / max(time.perf_counter() - t_start, 1e-9)
            viewer.close()
        _join_viewer_threads()
        if self.player is not None:
            for p in self.player.written:
                self._write(p)
        if ed.unexported:  # never lose a recording
            self.export()
        s = self.summary
        s.wall_time = time.perf_counter() - t_start
        s.loop_fps = s.frames / s.wall_time if s.wall_time > 0 else 0.0
        if logic_times:
            lt = np.array(logic_times) * 1e3
            s.logic_ms_mean = float(lt.mean())
            s.logic_ms_p95 = float(np.percentile(lt, 95))
            s.logic_ms_max = float(lt.max())
        s.method = ed.method
        s.exit_reason = reason
        return s


def _join_viewer_threads(timeout: float = 5.0) -> None:
    """Wait for the viewer's render thread, so the GL window is gone before exit."""
    deadline = time.perf_counter() + timeout
    for t in threading.enumerate():
        if t is threading.current_thread() or not t.daemon:
            continue
        target = getattr(t, "_target", None)
        if target is not None and getattr(target, "__name__", "") == "_launch_internal":
            t.join(max(0.0, deadline - time.perf_counter()))


def write_summary(summary: RunSummary, path: str | Path) -> Path:
    """Write a run summary as JSON atomically."""
    return write_json(path, asdict(summary))
