"""scenario/search.py: candidate keys follow a recorded path of the database."""

import numpy as np

from topoik_robot import MotionDatabase
from topoik_robot.scenario import search as tool


def test_candidate_keys_follow_the_recorded_path():
    db = MotionDatabase.default("chair")
    ch = db.character
    rec = int(np.flatnonzero(db.record_frame == db.record_frame.min())[0])
    keys = tool.candidate_keys(db, rec, "lhand", span=60, n_keys=5, back=False)
    assert keys.shape == (5, 4)
    np.testing.assert_allclose(keys[:, 0], np.linspace(0, 1, 5))
    np.testing.assert_allclose(keys[0, 1:], ch.site_position(db.poses[rec], "lhand"))
    same = np.flatnonzero(db.record_source == db.record_source[rec])
    recorded = np.array([ch.site_position(db.poses[i], "lhand") for i in same])
    for xyz in keys[:, 1:]:  # every key is a recorded hand position of the same primitive
        assert np.min(np.linalg.norm(recorded - xyz, axis=1)) < 1e-12
    back = tool.candidate_keys(db, rec, "lhand", span=60, n_keys=5, back=True)
    assert back.shape == (9, 4)
    np.testing.assert_allclose(back[:, 1:], back[::-1, 1:])  # out and back the same way
    assert tool.candidate_keys(db, rec, "lhand", span=0, n_keys=5, back=False) is None
