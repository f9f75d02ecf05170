"""The --plot figure is paper-ready: no text runs into other text, the load is drawn and named."""

import itertools

import numpy as np
import pytest

from grasp.grasping.objects import Box
from grasp.viz import colors
from grasp.viz.demo import demo_scenes
from grasp.viz.figure import figure
from grasp.viz.scene import HAND_ARROW_FRACTION, MOMENT_RADIUS_FRACTION, scene_from_dict


@pytest.fixture(scope="module")
def scenes():
    return demo_scenes()


def _texts(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax = fig.axes[0]
    groups = {}
    for name, axis in (("x", ax.xaxis), ("y", ax.yaxis), ("z", ax.zaxis)):
        ticks = [t for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
        groups[f"{name} ticks"] = [t.get_window_extent(renderer) for t in ticks]
        groups[f"{name} label"] = [axis.label.get_window_extent(renderer)]
    groups["title"] = [fig._suptitle.get_window_extent(renderer)]
    notes = [t for t in fig.texts if t is not fig._suptitle]
    groups["notes"] = [t.get_window_extent(renderer) for t in notes]
    return groups


@pytest.mark.parametrize("name", ["box_pinch", "allegro_sphere"])
def test_no_text_overlaps(scenes, name):
    groups = _texts(figure(scenes[name]))
    assert all(len(groups[f"{a} ticks"]) >= 2 for a in "xyz")
    for key, boxes in groups.items():  # tick labels of one axis never touch each other
        for a, b in itertools.combinations(boxes, 2):
            assert not a.overlaps(b), (key, a, b)
    flat = [(k, b) for k, boxes in groups.items() for b in boxes]
    for (ka, a), (kb, b) in itertools.combinations(flat, 2):  # nor title, notes, labels
        if ka.endswith("ticks") and kb.endswith("ticks"):
            continue  # ticks of different axes may meet at a corner of the box
        if {ka, kb} & {"title", "notes"} or (ka.endswith("label") and kb.endswith("label")):
            assert not a.overlaps(b), (ka, kb)


def test_title_names_the_load_case_and_the_moment():
    sol = {
        "status": "optimal",
        "object": {"origin": [0, 0, 0], "external_wrench": [0, 0, -1.0, 0.0, 0.0, 0.02]},
        "contacts": [],
        "load_cases": [{}, {}, {}],
    }
    scene = scene_from_dict(sol, Box((0.04, 0.04, 0.04)))
    title = figure(scene)._suptitle.get_text()
    assert "load case 1 of 3" in title
    assert "external force 1 N (0, 0, -1)" in title
    assert "moment 0.02 N·m (0, 0, 0.02)" in title


def test_moment_glyph_turns_about_the_moment_axis():
    sol = {
        "status": "optimal",
        "object": {"origin": [0, 0, 0], "external_wrench": [0, 0, -1.0, 0.0, 0.3, 0.4]},
        "contacts": [],
    }
    scene = scene_from_dict(sol, Box((0.04, 0.04, 0.04)))
    g = scene.moment_glyph()
    axis = np.array([0.0, 0.6, 0.8])
    pts = g.points()
    rel = pts - scene.obj.origin_world
    assert np.allclose(rel @ axis, 0.0, atol=1e-12)  # the arc lies in the plane normal to M
    assert np.allclose(
        np.linalg.norm(rel, axis=1), MOMENT_RADIUS_FRACTION * scene.obj.bounding_radius
    )
    turn = np.cross(rel[0], rel[1])  # counter-clockwise about M (right-hand rule)
    assert float(turn @ axis) > 0.0
    none = scene_from_dict(
        {**sol, "object": {"external_wrench": [0, 0, -1, 0, 0, 0]}}, Box((0.04,) * 3)
    )
    assert none.moment_glyph() is None
    assert "load case 1 of 1" in none.load_note and "moment" not in none.load_note


def test_hand_arrows_read_at_the_hand_scale(scenes):
    scene = scenes["allegro_sphere"]
    longest = scene.arrow_scale * scene.max_force
    assert scene.hand_reach > 2 * scene.obj.bounding_radius
    assert longest > 0.8 * scene.obj.bounding_radius  # longer than an object-scaled arrow
    assert 0.4 * HAND_ARROW_FRACTION * scene.hand_reach < longest  # 1-2-5 rounding: >= 0.4
    assert longest <= HAND_ARROW_FRACTION * scene.hand_reach * (1 + 1e-12)


def test_moment_is_drawn_in_the_load_colour(tmp_path, scenes):
    from matplotlib.image import imread

    from grasp.viz.figure import draw

    scene = scenes["box_pinch"]
    sol = {
        "status": "optimal",
        "object": {"origin": [0, 0, 0], "external_wrench": [0, 0, 0, 0.0, 0.0, 0.02]},
        "contacts": [],
    }
    with_m = scene_from_dict(sol, scene.obj)
    without = scene_from_dict({**sol, "object": {"external_wrench": [0.0] * 6}}, scene.obj)
    red = []
    for s, name in ((with_m, "m.png"), (without, "n.png")):
        img = imread(draw(s, tmp_path / name))
        d = np.linalg.norm(img[..., :3] - np.asarray(colors.LOAD_RGB), axis=-1)
        red.append(int(np.sum(d < 0.08)))
    assert red[0] > 200 and red[1] < 20
