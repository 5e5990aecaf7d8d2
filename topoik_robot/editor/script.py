"""The editor's unattended script language: moves, waits and actions, read from TOML.

A script drives a :class:`~topoik_robot.editor.state.PostureEditor` frame by frame (the
tests and benchmarks run the editor under Xvfb with one); see :func:`parse_script`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._toml import TomlChecker, read_toml
from ..character import END_EFFECTORS
from ..errors import EditorError
from ..solver import SOLVERS
from .state import PostureEditor, next_free_path

ACTIONS = ("pin", "release", "toggle", "undo", "reset", "method", "save", "record", "stop",
           "export")


@dataclass
class ScriptEvent:
    """One entry of a script: a move (handle, to, frames), a wait, or an action."""

    kind: str  # "move" | "wait" | "action"
    frames: int = 1
    handle: str | None = None
    to: np.ndarray | None = None
    by: np.ndarray | None = None
    action: str | None = None
    method: str | None = None


@dataclass
class Script:
    events: list[ScriptEvent]
    record: bool = False
    path: str = "<script>"

    @property
    def total_frames(self) -> int:
        return sum(e.frames for e in self.events)


def _vector(value: Any, key: str, chk: TomlChecker, index: int) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise chk.fail(key, f"must be 3 numbers, got {value!r}", "move", index) from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise chk.fail(key, f"must be 3 finite numbers, got {value!r}", "move", index)
    return v


def parse_script(data: Mapping[str, Any], path: str = "<script>", text: str = "") -> Script:
    """Validate a script's TOML data. Top level: ``record`` (bool) and ``[[move]]`` entries,
    run in order. Each entry is a move (``handle``, ``to = [x, y, z]`` world metres or
    ``by = [dx, dy, dz]``, ``frames``), a wait (only ``frames``) or an action
    (``action`` = pin | release | toggle (with ``handle``) | undo | reset | method (optional
    ``method``) | save | record | stop | export). ``text``, the file's text, lets errors
    name the line."""
    chk = TomlChecker(text, path, EditorError)
    chk.known_keys(data, ("move", "record"))
    record = data.get("record", False)
    if not isinstance(record, bool):
        raise chk.fail("record", "must be true or false")
    moves = data.get("move", [])
    if not isinstance(moves, list):
        raise chk.fail("move", "must be an array of tables ([[move]])")
    events = []
    for i, e in enumerate(moves):
        where = f"move[{i}]"

        def fail(key: str, problem: str, i: int = i, where: str = where) -> EditorError:
            return chk.fail(f"{where}.{key}" if key else where, problem, "move", i)

        if not isinstance(e, Mapping):
            raise fail("", "must be a table")
        chk.known_keys(e, ("handle", "to", "by", "frames", "action", "method"), f"{where}.",
                       "move", i)
        frames = int(chk.number(e.get("frames", 30 if ("to" in e or "by" in e) else 1),
                                f"{where}.frames", lo=1, integer=True, section="move", index=i))
        handle = e.get("handle")
        if handle is not None and handle not in END_EFFECTORS:
            raise fail("handle", f"unknown handle {handle!r}; known: {', '.join(END_EFFECTORS)}")
        if "action" in e:
            action = e["action"]
            if action not in ACTIONS:
                raise fail("action", f"unknown action {action!r}; known: {', '.join(ACTIONS)}")
            if action in ("pin", "release", "toggle") and handle is None:
                raise fail("action", f"action {action!r} needs a handle")
            method = e.get("method")
            if method is not None and method not in SOLVERS:
                raise fail("method", f"unknown method {method!r}; known: {', '.join(SOLVERS)}")
            if "to" in e or "by" in e:
                raise fail("action", "an action entry cannot also move (to/by)")
            events.append(ScriptEvent("action", frames, handle, action=action, method=method))
        elif "to" in e or "by" in e:
            if handle is None:
                raise fail("handle", "a move needs a handle")
            if "to" in e and "by" in e:
                raise fail("to", "give either to or by, not both")
            to = _vector(e["to"], f"{where}.to", chk, i) if "to" in e else None
            by = _vector(e["by"], f"{where}.by", chk, i) if "by" in e else None
            events.append(ScriptEvent("move", frames, handle, to=to, by=by))
        else:
            if handle is not None:
                raise fail("handle", "a handle without to/by/action")
            events.append(ScriptEvent("wait", frames))
    return Script(events, record, path)


def load_script(path: str | Path) -> Script:
    """Read and validate a TOML script file (see :func:`parse_script`)."""
    p = Path(path)
    data, text = read_toml(p, EditorError, "script")
    return parse_script(data, str(p), text)


class ScriptPlayer:
    """Feeds a :class:`Script` into an editor, one call of :meth:`advance` per frame.

    ``out_dir``: where ``save``/``export`` actions write (posture_NNN.npz, motion_NNN.npz).
    """

    def __init__(self, editor: PostureEditor, script: Script, out_dir: str | Path = ".") -> None:
        self.editor = editor
        self.script = script
        self.out_dir = Path(out_dir)
        self.written: list[Path] = []
        self._i = 0
        self._k = 0
        self._start: np.ndarray | None = None
        if script.record:
            editor.start_recording()

    @property
    def done(self) -> bool:
        return self._i >= len(self.script.events)

    def advance(self) -> None:
        """Apply this frame's part of the script (call before :meth:`PostureEditor.step`)."""
        if self.done:
            return
        ed = self.editor
        e = self.script.events[self._i]
        if e.kind == "move":
            assert e.handle is not None  # parse_script: a move has a handle, and to or by
            if self._k == 0:
                self._start = ed.handles[e.handle].position.copy()
            start = self._start
            assert start is not None
            end = e.to if e.to is not None else start + e.by
            s = (self._k + 1) / e.frames
            s = s * s * (3 - 2 * s)  # ease in and out, as a hand would
            ed.drag(e.handle, start + (end - start) * s)
            if self._k + 1 == e.frames:
                ed.end_drag()
        elif e.kind == "action" and self._k == 0:
            self._act(e)
        self._k += 1
        if self._k >= e.frames:
            self._i += 1
            self._k = 0

    def _act(self, e: ScriptEvent) -> None:
        ed = self.editor
        if e.action in ("pin", "release", "toggle"):
            assert e.handle is not None  # parse_script: these actions name a handle
            if e.action == "toggle":
                ed.toggle_pin(e.handle)
            else:
                ed.set_pinned(e.handle, e.action == "pin")
        elif e.action == "undo":
            ed.undo()
        elif e.action == "reset":
            ed.reset()
        elif e.action == "method":
            if e.method is None:
                ed.toggle_method()
            else:
                ed.set_method(e.method)
        elif e.action == "save":
            self.written.append(ed.save_posture(next_free_path(self.out_dir, "posture")))
        elif e.action == "record":
            ed.start_recording()
        elif e.action == "stop":
            ed.stop_recording()
        elif e.action == "export":
            self.written.append(ed.export_recording(next_free_path(self.out_dir, "motion")))
