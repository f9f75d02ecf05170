"""A synthesis task measures hemicylinder designs too (their grasps chosen per design)."""

import textwrap

from _fixtures import check_placed_and_chosen

from grasp.design.evaluate import evaluate
from grasp.design.study import read_study

MASS, MU, G = 0.1, 0.8, 9.81

STUDY = f"""
[study]
name = "gripper-hemicylinders"
force_budget = 20.0
disturbance = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
max_force = 60.0

[design]
shapes = ["hemicylinder"]
materials = ["RTV 23"]
friction = {MU}
radius = [0.006]
length = [0.02]

[[tasks]]
name = "placed"
object = {{shape = "box", size = [0.04, 0.04, 0.04], mass = {MASS}}}
load = {{gravity = [0.0, 0.0, -9.81]}}
hand = {{name = "parallel_gripper", fingers = ["left", "right"]}}

[[tasks]]
name = "chosen"
object = {{shape = "box", size = [0.04, 0.04, 0.04], mass = {MASS}}}
load = {{gravity = [0.0, 0.0, -9.81]}}
hand = {{name = "parallel_gripper", fingers = ["left", "right"]}}
synthesize = {{starts = 6, max_iter = 40}}

[[tasks]]
name = "ball"
object = {{shape = "sphere", radius = 0.02, mass = {MASS}}}
load = {{gravity = [0.0, 0.0, -9.81]}}
hand = {{name = "parallel_gripper", fingers = ["left", "right"]}}
synthesize = true
"""


def test_a_synthesis_task_measures_a_hemicylinder_design_on_its_chosen_grasp(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(textwrap.dedent(STUDY))
    study = read_study(path)
    placed, chosen, ball = study.tasks
    (design,) = study.designs()
    assert design.shape == "hemicylinder"
    # placed: m g / μ; chosen: the pads along gravity, a line contact on the top and
    # bottom faces: m g + 2 f_min
    check_placed_and_chosen(design, placed, chosen, study.settings, MASS * G, MU)
    # a ball has no straight line for the tip's length: the row fails with that reason
    row = evaluate(design, ball, study.settings)
    assert row.status == "failed" and "straight line" in row.reason
