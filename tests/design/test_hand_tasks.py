"""Hand-based design tasks: the design's fingertip mounted on a registered hand."""

import sqlite3
import textwrap

import pytest
from _fixtures import gripper_twist_study

from grasp.design.evaluate import evaluate
from grasp.design.optimize import optimize_design
from grasp.design.store import ADDED_COLUMNS, COLUMNS, SCHEMA_VERSION, ResultStore
from grasp.design.study import read_study
from grasp.design.sweep import run_sweep
from grasp.errors import ValidationError
from grasp.hands.builtin import GRIPPER_FORCE_LIMIT_N

MASS, MU = 0.1, 0.8

HAND_STUDY = textwrap.dedent(
    f"""
    [study]
    name = "gripper"
    force_budget = 20.0
    disturbance = [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
    max_force = 60.0

    [design]
    shapes = ["hemisphere", "hemicylinder"]
    materials = ["RTV 23"]
    friction = {MU}
    radius = [0.006, 0.01]
    length = [0.02]

    [[tasks]]
    name = "gripper-box"
    object = {{shape = "box", size = [0.04, 0.04, 0.04], mass = {MASS}}}
    load = {{gravity = [0.0, 0.0, -9.81]}}
    hand = {{name = "parallel_gripper", fingers = ["left", "right"]}}

    [[tasks]]
    name = "weak-gripper"
    object = {{shape = "box", size = [0.04, 0.04, 0.04], mass = {MASS}}}
    load = {{gravity = [0.0, 0.0, -9.81]}}
    hand = {{name = "parallel_gripper", fingers = ["left", "right"], torque_limit = 0.3}}
    """
)


@pytest.fixture
def hand_study(tmp_path):
    path = tmp_path / "hand.toml"
    path.write_text(HAND_STUDY)
    return read_study(path)


def test_gripper_holds_weight_with_joint_forces_equal_to_the_squeeze(hand_study):
    strong, weak = hand_study.tasks
    assert strong.hand is not None and strong.hand.fingers == ("left", "right")
    assert strong.key != weak.key
    for design in hand_study.designs():
        row = evaluate(design, strong, hand_study.settings)
        assert row.status == "optimal", row.reason
        # two opposed pads carry the weight by friction: Σ f_z = m g / μ
        assert row.grip_force == pytest.approx(MASS * 9.81 / MU, rel=1e-6)
        # a prismatic finger pushes its pad along the normal: |τ_j| = f_z (in N)
        assert row.peak_joint_torque == pytest.approx(row.peak_force, rel=1e-6)
        assert row.joint_torque_ratio == pytest.approx(
            row.peak_force / GRIPPER_FORCE_LIMIT_N, rel=1e-6
        )
        # extra weight α up to the budget B: (m g + α) / μ = B
        assert row.disturbance_scale == pytest.approx(20.0 * MU - MASS * 9.81, rel=1e-6)
        # 0.61 N per finger is needed; 0.3 N of joint force is not enough
        low = evaluate(design, weak, hand_study.settings)
        assert low.status == "infeasible"
        assert "torque limits too low" in low.reason


def test_hand_rows_round_trip_and_old_databases_migrate(tmp_path, hand_study):
    db = tmp_path / "old.sqlite"
    old_columns = [f"{n} {k}" for n, k in COLUMNS if n not in ADDED_COLUMNS]
    with sqlite3.connect(db) as conn:  # a schema-1 file
        conn.execute(f"CREATE TABLE results ({', '.join(old_columns)})")
    designs = hand_study.designs()[:1]
    rows = run_sweep(
        designs, hand_study.tasks[:1], hand_study.settings, db, executor="serial", progress=False
    )
    assert rows[0].peak_joint_torque == pytest.approx(MASS * 9.81 / MU / 2, rel=1e-6)
    with ResultStore(db) as store:
        (back,) = store.get([(rows[0].design_key, rows[0].task_key)])
        version = store.conn.execute(
            "SELECT value FROM meta WHERE key = 'schema_version'"
        ).fetchone()[0]
    assert back.peak_joint_torque == rows[0].peak_joint_torque
    assert back.robust_grip_force == rows[0].robust_grip_force is not None
    assert back.robust_status == rows[0].robust_status == "optimal"
    assert version == SCHEMA_VERSION == "3"


def test_optimisation_on_a_hand_task_needs_no_more_grip_than_the_sweeps_best(tmp_path):
    # a twist about the grip axis: the pads' torsion limit grows with the tip size, the
    # footprint 2 R L caps it, so the best hemicylinder trades R against L; the hand
    # re-places its tips for every size
    text = gripper_twist_study()
    study = read_study(_write(tmp_path, text))
    task = study.tasks[0]
    assert task.external_wrench[4] == pytest.approx(0.004)
    sweep = [
        evaluate(d, task, study.settings)
        for d in study.designs()
        if study.envelope.violation(d) is None
    ]
    best = min(r.grip_force for r in sweep if r.status == "optimal")
    result = optimize_design(
        (task,),
        study.settings,
        study.envelope,
        shape="hemicylinder",
        material_name="RTV 23",
        friction=MU,
        grid=3,
    )
    assert result.status == "optimal", result.reason
    assert result.grip_force <= best * (1 + 1e-9)
    assert result.grip_force < best  # the continuous size beats the 3 x 3 grid here
    assert study.envelope.violation(result.design) is None
    # the reported grip is the library's, with the tips placed for the design's own size
    again = evaluate(result.design, task, study.settings)
    assert again.status == "optimal"
    assert again.grip_force == pytest.approx(result.grip_force, rel=1e-6)
    with pytest.raises(ValidationError, match="rounds"):
        optimize_design(
            (task,),
            study.settings,
            study.envelope,
            shape="hemicylinder",
            material_name="RTV 23",
            friction=MU,
            rounds=0,
        )


def _write(tmp_path, text):
    path = tmp_path / "twist.toml"
    path.write_text(text)
    return path
