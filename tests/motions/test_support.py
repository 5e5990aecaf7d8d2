"""Physical support: the gaps of body parts to the floor, the seat and the rungs, and the
support rules."""

from __future__ import annotations

import pytest

from topoik_robot.database import MotionDatabase
from topoik_robot.errors import UnknownNameError
from topoik_robot.motions.support import REST_GAP, RULES, Support, supported


def test_support_rules_see_the_floor_seat_and_rungs(character):
    char = character
    q = char.standing_pose()
    q[2] -= char.lowest_point(q)
    g = Support("basic").gaps(q)
    assert g.rests("lfoot_floor") and g.rests("rfoot_floor") and not g.seated
    assert supported("feet", g) and supported("one_foot", g) and not supported("seated", g)
    up = q.copy()
    up[2] += 0.05  # 5 cm over the floor: not standing
    assert not supported("feet", Support("basic").gaps(up))
    chair = Support("chair")
    db = MotionDatabase.default("chair")
    sat = db.poses[db.sources.index("seated_idle") == db.record_source][0]
    assert chair.gaps(sat).seated and supported("seated", chair.gaps(sat))
    hover, off = sat.copy(), sat.copy()
    hover[2] += 0.03  # 3 cm over the seat: hovering
    off[0] += 0.35    # pelvis in front of the seat
    assert not chair.gaps(hover).seated and not chair.gaps(off).seated


def test_climbing_needs_three_limbs_on_the_ladder(character):
    """A ladder record holds on with at least three limbs; lifted 10 cm, no limb rests."""
    db = MotionDatabase.default("ladder")
    ladder = Support("ladder")
    q = db.poses[len(db) // 2]
    assert supported("climbing", ladder.gaps(q))
    lifted = q.copy()
    lifted[2] += 0.1
    g = ladder.gaps(lifted)
    assert min(g.lhand_rung, g.rhand_rung, g.lfoot_rung, g.rfoot_rung, g.lfoot_floor,
               g.rfoot_floor) > REST_GAP
    assert not supported("climbing", g)


def test_unknown_rule_is_a_typed_error(character):
    g = Support("basic").gaps(character.standing_pose())
    with pytest.raises(UnknownNameError, match="known: " + ", ".join(RULES)):
        supported("floating", g)
