"""The interactive posture editor: drag handles, the solver follows, collisions turn red.

- :mod:`.state`: :class:`PostureEditor`, all of the editor's logic, without a window;
- :mod:`.script`: the unattended script language (moves, waits, actions) and its player;
- :mod:`.viewer`: the thin MuJoCo-viewer shell;
- :mod:`.cli`: ``topoik edit``.
"""

from .script import ACTIONS, Script, ScriptEvent, ScriptPlayer, load_script, parse_script
from .state import (
    COLLIDING_RGBA,
    DRAGGED_RGBA,
    FREE_RGBA,
    HANDLE_PREFIX,
    HANDLE_RADIUS,
    PINNED_RGBA,
    STRAINED_RGBA,
    FrameInfo,
    Handle,
    PostureEditor,
    build_editor_model,
    check_database_fits,
    next_free_path,
    qpos_map,
)

__all__ = ["ACTIONS", "COLLIDING_RGBA", "DRAGGED_RGBA", "FREE_RGBA", "HANDLE_PREFIX",
           "HANDLE_RADIUS", "PINNED_RGBA", "STRAINED_RGBA", "FrameInfo", "Handle",
           "PostureEditor", "Script", "ScriptEvent", "ScriptPlayer", "build_editor_model",
           "check_database_fits", "load_script", "next_free_path", "parse_script", "qpos_map"]
