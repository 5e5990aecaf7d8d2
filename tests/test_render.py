"""Rendering: colliding bodies are drawn red where they are, clean poses have no red."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest
from conftest import with_degrees

from topoik_robot import render
from topoik_robot.audit import ContactAudit
from topoik_robot.character import Character


@pytest.fixture(scope="module")
def setup():
    ch = Character()
    audit = ContactAudit("basic")
    try:
        rdr = render.SceneRenderer(audit, width=320, height=320)
    except render.RenderError as exc:
        pytest.skip(f"no offscreen GL: {exc}")
    yield ch, audit, rdr
    rdr.close()


def _crossed_legs(ch: Character) -> np.ndarray:
    return with_degrees(ch, ch.standing_pose(), lfemur_rz=-30.0, rfemur_rz=30.0)


def test_penetrating_bodies_are_red_where_they_are(setup):
    ch, audit, rdr = setup
    q = _crossed_legs(ch)
    rep = audit.check(q)
    red = render.colliding_bodies(rep)
    assert {"lfemur", "rfemur"} <= red  # the thighs pass through each other
    img = rdr.render(q, render.method_style("kinematic").colour, red)
    seg = rdr.render(q, segmentation=True)
    mask = render.red_mask(img)
    geoms = np.flatnonzero(rdr.geom_mask(red))
    where = np.isin(seg, geoms)
    assert where.sum() > 200  # the colliding parts are in view
    assert mask[where].mean() > 0.8  # and drawn red
    assert mask[~where].mean() < 0.01  # nothing else is red


def test_clean_pose_has_no_red(setup):
    ch, audit, rdr = setup
    q = ch.standing_pose()
    rep = audit.check(q)
    assert rep.ok
    img = rdr.render(q, render.method_style("topology").colour, render.colliding_bodies(rep),
                     targets=[ch.site_position(q, "rhand")])
    assert render.red_mask(img).sum() == 0
    assert img.std() > 10  # not a blank picture


def test_comparison_and_plot_files(setup, tmp_path):
    ch, audit, rdr = setup
    q0, q1 = ch.standing_pose(), _crossed_legs(ch)
    img = render.render_comparison(rdr, {"topology": q0, "kinematic": q1},
                                   {"topology": audit.check(q0), "kinematic": audit.check(q1)})
    h, w = rdr.size
    assert img.shape[0] == h and img.shape[1] > 2 * w
    left, right = img[:, :w], img[:, -w:]
    assert render.red_mask(left).sum() == 0 and render.red_mask(right).sum() > 200
    path = render.save_png(img, tmp_path / "f" / "cmp.png")
    from PIL import Image

    assert Image.open(path).size == (img.shape[1], img.shape[0])
    plot = render.plot_penetration({"topology": np.zeros(50), "kinematic": np.linspace(0, 0.03, 50)},
                                   tmp_path / "pen.png", tolerance=0.01)
    assert plot.stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "pen.png"]


def test_projection_lands_on_the_part(setup):
    ch, audit, rdr = setup
    q = ch.standing_pose()
    ids = rdr.render(q, segmentation=True)
    body_of = {n: rdr._body_names.index(n) for n in ("head", "lfoot")}
    for name, body in body_of.items():
        u, v = rdr.project(ch.site_position(q, name)[None], q)[0]
        g = ids[int(v), int(u)]
        assert g >= 0 and rdr.model.geom_bodyid[g] == body, name


def test_camera_is_chosen_to_show_a_hand_behind_the_back(setup):
    ch, audit, rdr = setup
    q = with_degrees(ch, ch.standing_pose(), rhumerus_rx=40.0, rradius_rx=100.0)  # hand behind
    hand = render.Interest(ch.site_position(q, "rhand"), frozenset({"rhand", "rwrist"}))
    cam = render.choose_camera(rdr, [(q, [hand])], render.Camera(azimuth=0.0))
    saved = rdr.camera
    try:
        seen = {}
        for az in np.arange(0.0, 360.0, 30.0):
            rdr.camera = render.Camera(lookat=cam.lookat, distance=cam.distance, azimuth=az)
            seen[az] = bool(rdr.seen(q, [hand])[0])
        assert not all(seen.values())  # from some sides the body hides the hand ...
        assert seen[cam.azimuth]  # ... the chosen camera is not one of them
    finally:
        rdr.camera = saved


def test_label_names_the_depth_and_the_path_is_drawn(setup):
    ch, audit, rdr = setup
    q = _crossed_legs(ch)
    rep = audit.check(q)
    depth = round(1000 * rep.max_depth)
    assert render.method_label("kinematic", rep) == f"CH05 + contacts, max penetration {depth} mm"
    assert render.method_label("topology", audit.check(ch.standing_pose())) == \
        "topology-aware + contacts (ours)"
    path = np.array([ch.site_position(q, "rhand") + [0.3, -0.3 + 0.02 * i, 0.0] for i in range(30)])
    plain = rdr.render(q)
    drawn = rdr.render(q, paths=[path])
    assert np.abs(drawn.astype(int) - plain).sum(axis=2).astype(bool).sum() > 100


def test_every_method_has_one_style():
    """Pictures, plots and Table 2 read one style per method of SOLVERS."""
    from topoik_robot.scenario import table2
    from topoik_robot.solver import SOLVERS

    assert set(render.METHOD_STYLES) == set(SOLVERS)
    shorts = [render.method_style(m).short for m in SOLVERS]
    assert len(set(shorts)) == len(shorts)
    report = {"scenario": "s", "db_size": 3, "frames": 2,
              "methods": {m: {"frame_time_median_ms": 1.0} for m in SOLVERS}}
    table = table2([report])
    assert all(s in table for s in shorts)
    assert render.method_style("new-method").label == "new-method"
