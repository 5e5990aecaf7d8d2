"""The packaged scenes: their names and MJCF files (one home for both).

A scene is the humanoid plus its surroundings: ``basic`` (a floor), ``chair`` and
``ladder``. The audit, the contact constraints and the databases all find a scene here.
"""

from __future__ import annotations

from pathlib import Path

from ._resources import data_path
from .errors import ModelError, UnknownNameError

SCENES = ("basic", "chair", "ladder")


def scene_path(scene: str | Path) -> Path:
    """MJCF path of a named scene (basic, chair, ladder) or of a given ``.xml`` file."""
    if isinstance(scene, str) and scene in SCENES:
        return data_path("models", f"scene_{scene}.xml")
    path = Path(scene)
    if path.suffix.lower() == ".xml" and path.is_file():
        return path
    if path.suffix.lower() == ".xml":
        raise ModelError(f"scene file not found: {path}")
    raise UnknownNameError(f"unknown scene {scene!r}; known: {', '.join(SCENES)} or an MJCF path")
