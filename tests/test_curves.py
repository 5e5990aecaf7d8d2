import mujoco
import numpy as np
import pytest

from topoik_robot.curves import BODY_CURVES, BodyCurves, InteractionCurves, object_curves
from topoik_robot.errors import ModelError


@pytest.fixture(scope="module")
def body(character):
    return BodyCurves(character)


def test_five_paper_curves_and_ten_pairs(body):
    assert body.names == ("torso", "rarm", "larm", "rleg", "lleg")
    assert body.plan.n_pairs == 10
    assert body.pair_names[0] == "torso-rarm" and body.pair_names[4] == "rarm-larm"


def test_limb_curves_share_no_vertex_with_the_torso(body, character):
    pts = character.points(character.standing_pose())
    torso = pts[[character.point_index(p) for p in BODY_CURVES["torso"]]]
    for limb in ("rarm", "larm", "rleg", "lleg"):
        verts = pts[[character.point_index(p) for p in BODY_CURVES[limb]]]
        gaps = np.linalg.norm(verts[:, None] - torso[None], axis=2)
        assert gaps.min() > 0.05, limb  # no shared or coincident vertex


def test_gli_vector_single_and_batch(body, character):
    q = np.stack([character.standing_pose(), character.place_on_floor(character.default_pose())])
    pts = character.points_batch(q)
    batch = body.gli_vector(pts)
    assert batch.shape == (2, 10)
    np.testing.assert_allclose(body.gli_vector(pts[0]), batch[0])
    assert np.all(np.abs(batch) < 0.5)  # apart, unlinked body parts


SCENE = """<mujoco><worldbody>
  <body name="box"><geom type="box" size=".1 .1 .1"/>
    <site name="box_curve0_0" pos="0 0 0"/><site name="box_curve0_1" pos="0 0 1"/>
    <site name="box_curve1_0" pos="1 0 0"/><site name="box_curve1_1" pos="1 1 0"/>
    <site name="box_curve1_2" pos="1 1 1"/>
  </body></worldbody></mujoco>"""


def test_object_curves_from_sites_and_interaction_gli(body, character):
    model = mujoco.MjModel.from_xml_string(SCENE)
    curves = object_curves(model)["box"]
    assert [c.shape for c in curves] == [(2, 3), (3, 3)]
    inter = InteractionCurves.from_model(body, model, "box")
    assert inter.n_values == 5 * 2
    pts = character.points(character.standing_pose())
    assert inter.gli_vector(pts).shape == (10,)
    with pytest.raises(ModelError, match="chair"):
        InteractionCurves.from_model(body, model, "chair")


def test_object_curves_with_gaps_are_rejected():
    bad = SCENE.replace('box_curve1_1" pos="1 1 0"', 'box_curve1_5" pos="1 1 0"')
    with pytest.raises(ModelError, match="curve 1"):
        object_curves(mujoco.MjModel.from_xml_string(bad))
