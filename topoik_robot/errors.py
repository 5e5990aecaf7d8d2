"""Typed exceptions: every bad input the toolkit can meet raises one of these.

All derive from :class:`TopoIKError`, so a caller can catch the whole family, and each
message names the offending thing (file and line, joint, key, servo id, ...).
"""

from __future__ import annotations


class TopoIKError(Exception):
    """Base class of every error raised by topoik_robot."""


class ModelError(TopoIKError):
    """A model file (MJCF) is missing, malformed or lacks something the toolkit needs."""


class PoseError(TopoIKError, ValueError):
    """A pose has the wrong length, a non-finite value, or is otherwise unusable."""


class UnknownNameError(TopoIKError, KeyError):
    """A joint, site, body, curve or scene name is not known."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


class TargetError(TopoIKError, ValueError):
    """An IK target is unknown, non-finite or malformed."""


class MotionFileError(TopoIKError, ValueError):
    """A motion file (ASF, AMC, BVH) is malformed; the message names the file and line."""

    def __init__(self, path: object, line: int | None, problem: str) -> None:
        where = f"{path}:{line}" if line is not None else f"{path}"
        super().__init__(f"{where}: {problem}")
        self.path = path
        self.line = line
        self.problem = problem


class DatabaseError(TopoIKError, ValueError):
    """A motion database is empty, malformed, or was built for another model or version."""


class ScenarioError(TopoIKError, ValueError):
    """A scenario file is malformed; the message names the key (and line where known)."""


class ServoError(TopoIKError):
    """A servo map is invalid, or the servo bus reported a fault that could not be recovered."""
