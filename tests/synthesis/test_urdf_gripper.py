"""Synthesis on a URDF gripper with one joint and a fixed jaw (example-robot-data's Z1)."""

import json

import jsonschema

from grasp import resources
from grasp.cli import main
from grasp.hands.registry import example_robot_data_share

Z1 = example_robot_data_share() / "example-robot-data/robots/z1_description/urdf/z1.urdf"

PROBLEM = f"""
[problem]
name = "z1-ball"

[fingertip]
shape = "hemisphere"
radius = 0.009
material = "RTV 1701"
friction = 0.8
model = "power_law"

[object]
shape = "sphere"
radius = 0.035
mass = 0.05

[load]
gravity = [0.0, 0.0, -9.81]

[hand]
urdf = "{Z1}"
root = "gripperStator"
tips = {{ grippermover = "gripperMover", fixed = "gripperStator" }}
fingers = ["grippermover", "fixed"]
tip_offset.grippermover = [0.0935174, -0.000578701, -0.00152782]
tip_offset.fixed = [0.13711, -0.00163509, -0.0189149]
tip_pole.grippermover = [0.232885, -0.00983985, -0.972455]
tip_pole.fixed = [0.199072, 0.185503, 0.962268]
preshape = [-0.78535]
hold_point = [0.12666, -0.0011069, 0.0230642]
opposing = "fixed"
"""


def test_a_one_joint_gripper_with_a_fixed_jaw_synthesises(tmp_path, capsys):
    # a one-joint model's frame Jacobian comes back from Pinocchio as a (6,) array, and a
    # gripper with no link pairs to check has infinite clearances: null in the summary
    path = tmp_path / "z1-ball.toml"
    path.write_text(PROBLEM, encoding="utf-8")
    out = tmp_path / "out"
    code = main(["synthesize", str(path), "--out", str(out), "--n", "1", "--starts", "2"])
    err = capsys.readouterr().err
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    jsonschema.validate(summary, resources.schema("synthesis"))
    assert summary["grasps"], summary
    best = summary["grasps"][0]
    assert best["link_clearance"] is None or best["link_clearance"] > 0.0
    # the written grasp re-solves with grasp solve (exit 0: optimal)
    assert main(["solve", str(out / best["file"])]) == 0, capsys.readouterr().err
