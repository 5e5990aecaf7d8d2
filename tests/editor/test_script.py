"""editor/script.py: the unattended script language, its errors, and its player."""

from __future__ import annotations

import numpy as np
import pytest

from topoik_robot.editor import ScriptPlayer, load_script, parse_script
from topoik_robot.errors import EditorError


def test_script_parse_errors(tmp_path):
    ok = parse_script({"record": True, "move": [
        {"handle": "rhand", "to": [0.3, -0.3, 1.3], "frames": 10}, {"frames": 5},
        {"action": "release", "handle": "lhand"}, {"action": "method", "method": "kinematic"}]})
    assert [e.kind for e in ok.events] == ["move", "wait", "action", "action"]
    assert ok.total_frames == 17
    for bad in ({"move": [{"handle": "tail", "to": [0, 0, 0]}]},
                {"move": [{"handle": "rhand", "to": [0, 0]}]},
                {"move": [{"handle": "rhand", "to": [0, 0, 1], "frames": 0}]},
                {"move": [{"action": "fly"}]},
                {"move": [{"action": "pin"}]},
                {"moves": []}):
        with pytest.raises(EditorError):
            parse_script(bad)
    f = tmp_path / "bad.toml"
    f.write_text("[[move]\n")
    with pytest.raises(EditorError, match="bad.toml"):
        load_script(f)
    with pytest.raises(EditorError, match="not found"):
        load_script(tmp_path / "missing.toml")


def test_script_player_moves_and_actions(editor, tmp_path):
    target = editor.handles["rhand"].position + [0.2, 0.0, 0.35]
    script = parse_script({"record": True, "move": [
        {"handle": "rhand", "to": target.tolist(), "frames": 20}, {"frames": 10},
        {"action": "save"}, {"action": "export"}]})
    player = ScriptPlayer(editor, script, tmp_path)
    frames = 0
    while not player.done:
        player.advance()
        editor.step()
        frames += 1
    assert frames == script.total_frames
    np.testing.assert_allclose(editor.character.site_position(editor.pose, "rhand"), target,
                               atol=5e-3)
    assert sorted(p.name for p in player.written) == ["motion_001.npz", "posture_001.npz"]
    assert editor.can_undo
