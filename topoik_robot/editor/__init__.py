"""The interactive posture editor: drag handles, the solver follows, collisions turn red.

- :mod:`.scene`: the scene's model with one mocap handle per end effector;
- :mod:`.state`: :class:`PostureEditor`, all of the editor's logic, without a window;
- :mod:`.script`: the unattended script language (moves, waits, actions) and its player;
- :mod:`.viewer`: the thin MuJoCo-viewer shell;
- ``topoik edit`` is :mod:`topoik_robot.cli.edit`.
"""

from .scene import (
    COLLIDING_RGBA,
    DRAGGED_RGBA,
    FREE_RGBA,
    HANDLE_PREFIX,
    HANDLE_RADIUS,
    PINNED_RGBA,
    STRAINED_RGBA,
    build_editor_model,
    check_database_fits,
    qpos_map,
)
from .script import ACTIONS, Script, ScriptEvent, ScriptPlayer, load_script, parse_script
from .state import FrameInfo, Handle, PostureEditor, next_free_path

__all__ = ["ACTIONS", "COLLIDING_RGBA", "DRAGGED_RGBA", "FREE_RGBA", "HANDLE_PREFIX",
           "HANDLE_RADIUS", "PINNED_RGBA", "STRAINED_RGBA", "FrameInfo", "Handle",
           "PostureEditor", "Script", "ScriptEvent", "ScriptPlayer", "build_editor_model",
           "check_database_fits", "load_script", "next_free_path", "parse_script", "qpos_map"]
