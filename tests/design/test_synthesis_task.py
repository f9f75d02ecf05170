"""Design tasks that choose the grasp per design (``synthesize`` on a hand task)."""

import textwrap

import pytest
from _fixtures import check_placed_and_chosen

from grasp.design.study import read_study
from grasp.errors import ProblemFileError

MASS, MU, G = 0.1, 0.8, 9.81

TASK = """
[[tasks]]
name = "{name}"
object = {{shape = "box", size = [0.04, 0.04, 0.04], mass = {mass}}}
load = {{gravity = [0.0, 0.0, -9.81]}}
hand = {{name = "parallel_gripper", fingers = ["left", "right"]}}
{extra}
"""

HEAD = f"""
[study]
name = "gripper-choice"
force_budget = 20.0
disturbance = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
max_force = 60.0

[design]
shapes = ["hemisphere", "hemicylinder"]
materials = ["RTV 23"]
friction = {MU}
radius = [0.006, 0.01]
length = [0.02]
"""


def _study(tmp_path, *tasks):
    text = HEAD + "".join(TASK.format(name=name, mass=MASS, extra=extra) for name, extra in tasks)
    path = tmp_path / "study.toml"
    path.write_text(textwrap.dedent(text))
    return read_study(path)


def test_a_synthesis_task_chooses_a_grasp_per_design_needing_less_grip(tmp_path):
    study = _study(
        tmp_path,
        ("placed", ""),
        ("chosen", "synthesize = {starts = 6, max_iter = 40}"),
    )
    placed, chosen = study.tasks
    assert placed.hand.synthesis is None and chosen.hand.synthesis is not None
    # a task without the key keeps the key it always had
    (alone,) = _study(tmp_path, ("placed", "")).tasks
    assert alone.key == placed.key and chosen.key != placed.key
    hemispheres = [d for d in study.designs() if d.shape == "hemisphere"]
    assert len(hemispheres) == 2
    for design in hemispheres:
        # placed: m g / μ; chosen: m g + 2 f_min (μ < 1)
        check_placed_and_chosen(design, placed, chosen, study.settings, MASS * G, MU)


@pytest.mark.parametrize(
    ("extra", "where"),
    [
        ("synthesize = {starts = 0}", "tasks[0].synthesize.starts"),
        ("synthesize = {tries = 3}", "tasks[0].synthesize.tries"),
        ('synthesize = "yes"', "tasks[0].synthesize"),
    ],
)
def test_bad_synthesize_options_name_the_key(tmp_path, extra, where):
    with pytest.raises(ProblemFileError, match=where.replace("[", r"\[").replace("]", r"\]")):
        _study(tmp_path, ("chosen", extra))


def test_synthesize_needs_a_hand(tmp_path):
    text = HEAD + textwrap.dedent(
        """
        [[tasks]]
        name = "pinch"
        object = {shape = "sphere", radius = 0.02, mass = 0.1}
        load = {gravity = [0.0, 0.0, -9.81]}
        contacts = [
          {point = [0.02, 0.0, 0.0], normal = [-1.0, 0.0, 0.0], axis = [0.0, 0.0, 1.0]},
          {point = [-0.02, 0.0, 0.0], normal = [1.0, 0.0, 0.0], axis = [0.0, 0.0, 1.0]},
        ]
        synthesize = true
        """
    )
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(ProblemFileError, match="needs a \\[hand\\]"):
        read_study(path)
