"""URDF in, solved grasp out: example-robot-data hands that the registry does not hold.

Each hand goes the way a user's would: ``grasp hands --urdf FILE --root FRAME --json``, its
``hand_toml`` pasted under a ``[problem]``, ``[fingertip]`` (the tip radius the inspector
measured) and ``[object]``, then ``grasp solve``. No number in these tests is about a hand:
the object is the sphere the inspector suggests, the load its weight. The answers are
checked here, independently
of the solver: the contact wrenches balance the load, every contact lies on the object's
surface, every joint torque is within its limit.
"""

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _fixtures import coupled_two_finger_urdf, two_finger_box_problem

from grasp.cli import main
from grasp.errors import KinematicsError, ValidationError
from grasp.grasping.build import load_problem
from grasp.hands.custom import frame_id
from grasp.hands.registry import example_robot_data_share, hand, urdf_path

ROBOTS = example_robot_data_share() / "example-robot-data" / "robots"
DATA = Path(__file__).parent / "data"
TWO_FINGER = DATA / "two_finger.urdf"

#: (URDF under example-robot-data's robots folder, the frame the hand hangs from).
HANDS = {
    # TIAGo's Hey5: five fingers, 36 joints (19 of them "virtual"), links overlapping at rest
    "hey5": ("tiago_description/robots/tiago.urdf", "hand_palm_link"),
    # Unitree Z1's gripper: one moving jaw against the stator's fixed jaw; a fixed joint
    # and its link share the name gripperStator
    "z1": ("z1_description/urdf/z1.urdf", "gripperStator"),
    # Baxter's electric gripper: two prismatic fingers
    "baxter": ("baxter_description/urdf/baxter.urdf", "left_gripper_base_link"),
    # Unitree G1's Dex3-1 hand: thumb (3 joints) and two fingers (2 joints each)
    "g1_dex3": ("g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf", "left_hand_palm_link"),
}

#: The problem around the pasted [hand]: a 50 g sphere [m, kg, m/s^2].
OBJECT = """
[problem]
name = "{name}"
objective = "min_normal_force"

[fingertip]
shape = "hemisphere"
radius = {radius!r}
material = "RTV 1701"
friction = 0.8
model = "power_law"

[object]
shape = "sphere"
radius = {object_radius!r}
mass = 0.05

[load]
gravity = [0.0, 0.0, -9.81]

"""
MASS, G = 0.05, np.array([0.0, 0.0, -9.81])


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def inspect(capsys, urdf, root=None, *extra):
    argv = ["hands", "--urdf", urdf, "--json", *extra] + (["--root", root] if root else [])
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    return json.loads(out)


def problem_from_inspection(tmp_path, name, record):
    """A problem file in ``tmp_path``: the inspector's sphere and [hand], its tip radius."""
    radius = min(f["tip_radius_m"] for f in record["fingers"])
    path = tmp_path / f"{name}.toml"
    text = OBJECT.format(name=name, radius=radius, object_radius=record["object_radius_m"])
    path.write_text(text + record["hand_toml"])
    return path


def check_answer(answer, fingers, radius):
    """Independent checks of a ``grasp solve --json`` answer."""
    assert answer["status"] == "optimal", answer["message"]
    contacts = answer["contacts"]
    assert [c["name"] for c in contacts] == list(fingers)
    origin = np.array(answer["object"]["origin"])
    force, moment = np.zeros(3), np.zeros(3)
    for c in contacts:
        p, R = np.array(c["point"]), np.array(c["frame"])
        w = np.array(c["wrench_local"])
        # the contact frame's columns: tangents, then the normal (into the object)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        f_world = R @ w[:3]
        force += f_world
        moment += np.cross(p - origin, f_world) + R @ w[3:]
        # placed on the sphere's surface (0.1 mm gap tolerance), pushing inwards
        assert abs(np.linalg.norm(p - origin) - radius) <= 1.1e-4
        assert np.dot(R[:, 2], origin - p) > 0.99 * np.linalg.norm(origin - p)
        assert c["normal_force"] >= 0.0
    # the contact wrenches carry the weight (and nothing else)
    np.testing.assert_allclose(force, -MASS * G, atol=1e-6)
    np.testing.assert_allclose(moment, 0.0, atol=1e-7)
    ext = np.array(answer["object"]["external_wrench"])
    np.testing.assert_allclose(ext[:3], MASS * G, atol=1e-12)
    # every joint torque within its limit (the actuated joints when joints are coupled)
    tau, limit = np.array(answer["joint_torques_total"]), np.array(answer["torque_limits"])
    assert tau.shape == limit.shape == (len(answer["hand"]["joint_names"]),)
    assert np.all(np.abs(tau) <= limit * (1 + 1e-6) + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(HANDS))
def test_a_hand_from_example_robot_data_goes_from_urdf_to_an_optimal_solve(
    name, tmp_path, monkeypatch, capsys
):
    rel, root = HANDS[name]
    urdf = ROBOTS / rel
    monkeypatch.chdir(tmp_path)
    record = inspect(capsys, urdf, root)
    # the registry does not hold it: the inspector found the hand's own fingers
    assert record["root"] == root and record["fingers"]
    fingers = [f["name"] for f in record["fingers"]]
    path = problem_from_inspection(tmp_path, name, record)
    code, out, err = run(capsys, "solve", path.name, "--json")
    assert code == 0, err
    answer = json.loads(out)
    check_answer(answer, fingers, record["object_radius_m"])
    # the hand of the answer is the URDF's, cut below root
    model = pin.buildModelFromUrdf(str(urdf))
    q_names = answer["hand"]["q_joint_names"]
    assert set(q_names) <= set(model.names[1:])
    assert len(answer["hand"]["q"]) == len(q_names)


@pytest.mark.slow
def test_the_z1_gripper_has_a_fixed_jaw_and_a_stator_named_twice(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rec = inspect(capsys, ROBOTS / HANDS["z1"][0], "gripperStator")
    jaws = {f["name"]: f for f in rec["fingers"]}
    assert len(jaws) == 2
    fixed = [f for f in jaws.values() if not f["joints"]]
    moving = [f for f in jaws.values() if f["joints"]]
    assert len(fixed) == 1 and len(moving) == 1
    assert fixed[0]["tip_frame"] == "gripperStator" and moving[0]["joints"] == ["jointGripper"]
    # gripperStator is a fixed joint's frame and a link's: the link is meant
    model = pin.buildModelFromUrdf(str(ROBOTS / HANDS["z1"][0]))
    same = [f for f in model.frames if f.name == "gripperStator"]
    assert len(same) == 2
    fid = frame_id(model, "gripperStator", "hand.root")
    assert model.frames[fid].type == pin.FrameType.BODY


def test_ambiguous_frame_names_are_a_named_error():
    model = pin.buildModelFromUrdf(str(TWO_FINGER))
    parent = model.getFrameId("left_link")
    for k in range(2):  # two operational frames of one name (addFrame refuses the second)
        model.frames.append(
            pin.Frame(
                "marker",
                model.frames[parent].parentJoint,
                parent,
                pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.01 * k])),
                pin.FrameType.OP_FRAME,
            )
        )
    with pytest.raises(ValueError, match="Several frames"):  # what pinocchio says
        model.getFrameId("marker")
    with pytest.raises(ValidationError) as e:
        frame_id(model, "marker", "hand.tips.left", "my_hand.urdf")
    msg = str(e.value)
    assert "hand.tips.left" in msg and "'marker'" in msg and "2 frames" in msg
    assert "my_hand.urdf" in msg
    with pytest.raises(ValidationError, match="links found: palm, left_link"):
        frame_id(model, "nowhere", "hand.root")


def test_a_joint_and_a_link_of_one_name_resolve_to_the_link(tmp_path):
    # the two-finger hand with its tip joint named like its tip link (as in the Z1's URDF)
    text = TWO_FINGER.read_text().replace('joint name="left_tip_joint"', 'joint name="left_tip"')
    urdf = tmp_path / "twice.urdf"
    urdf.write_text(text)
    model = pin.buildModelFromUrdf(str(urdf))
    assert sum(f.name == "left_tip" for f in model.frames) == 2
    fid = frame_id(model, "left_tip", "hand.tips.left")
    assert model.frames[fid].type == pin.FrameType.BODY
    problem = load_problem(_two_finger_problem(tmp_path, urdf, "position = [0.0, 0.0, -0.075]"))
    # the tip is the link's: the closed form of test_custom_hand (tips 80 mm out, 30 mm box)
    np.testing.assert_allclose(problem.hand["q"], math.asin(0.005 / 0.08), atol=2e-3)


def _two_finger_problem(tmp_path, urdf, extra, tips='{left = "left_tip", right = "right_tip"}'):
    path = tmp_path / "p.toml"
    path.write_text(two_finger_box_problem(str(urdf), f"tips = {tips}\n{extra}"))
    return path


def test_fingers_without_joints_are_named_errors(tmp_path):
    # every chosen finger on the base: nothing can close on the object
    only = _two_finger_problem(tmp_path, TWO_FINGER, "", tips='{p = "palm"}')
    with pytest.raises(ValidationError) as e:
        load_problem(only)
    msg = str(e.value)
    assert "fingers" in msg and "'p'" in msg and "tip frame palm" in msg
    assert "a joint moves" in msg
    # two fixed jaws: the base pose can rest the object on one only
    two = _two_finger_problem(
        tmp_path, TWO_FINGER, "", tips='{p = "palm", r = "palm", left = "left_tip"}'
    )
    with pytest.raises(ValidationError, match="at most one finger without joints"):
        load_problem(two)
    # a fixed jaw with the base pose given off the object: the error says what moves it
    placed = _two_finger_problem(
        tmp_path,
        TWO_FINGER,
        "position = [0.0, 0.0, -0.075]",
        tips='{left = "left_tip", p = "palm"}',
    )
    with pytest.raises(KinematicsError) as e:
        load_problem(placed)
    msg = str(e.value)
    assert "finger p has no joints" in msg and "only the base pose moves it" in msg
    # p's gap: the palm's tip is at the palm origin, the box's near face 60 mm above it
    assert "p: +50.00 mm" in msg


@pytest.mark.slow
def test_the_allegro_through_urdf_equals_the_registrys_allegro(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    builtin = hand("allegro_right")
    rec = inspect(capsys, urdf_path("allegro_right"))
    # the inspector finds the registry's tips on its own: the 12 mm collision spheres at
    # the tip frames, the pad between the palm side (+x) and the finger's end (+z), and
    # the thumb (by its pad facing the others': no link is called thumb)
    by_frame = {f["tip_frame"]: f for f in rec["fingers"]}
    assert set(by_frame) == set(builtin.fingers.values())
    name = {finger: by_frame[frame]["name"] for finger, frame in builtin.fingers.items()}
    for f in rec["fingers"]:
        assert f["tip_radius_m"] == pytest.approx(builtin.tip.radius, abs=1e-12)
        np.testing.assert_allclose(f["tip_offset_m"], builtin.tip.offset, atol=1e-12)
        pole = np.array(builtin.tip.pole) / np.linalg.norm(builtin.tip.pole)
        np.testing.assert_allclose(f["tip_pole"], pole, atol=1e-9)
    assert rec["opposing"] == name[builtin.opposing]
    bundled = Path(__file__).parents[2] / "problems" / "allegro-sphere.toml"
    code, out, err = run(capsys, "solve", bundled, "--json")
    assert code == 0, err
    ref = json.loads(out)
    used = [name[c["name"]] for c in ref["contacts"]]  # thumb, index, middle
    head = bundled.read_text().split("[hand]")[0]
    fingers_line = next(ln for ln in rec["hand_toml"].splitlines() if ln.startswith("fingers"))
    pasted = rec["hand_toml"].replace(fingers_line, f"fingers = {json.dumps(used)}")
    # 1. its own placement (the inspector's pre-shape and hold point): an optimal solve
    own = tmp_path / "own.toml"
    own.write_text(head + pasted + "torque_limit = 0.7\n")
    code, out, err = run(capsys, "solve", own, "--json")
    assert code == 0, err
    assert json.loads(out)["status"] == "optimal"
    # 2. at the registry's placement (its q and base pose, read from its answer): the same
    # answer, force for force and torque for torque
    at_ref = tmp_path / "at_ref.toml"
    at_ref.write_text(
        own.read_text()
        + f"q = {json.dumps(ref['hand']['q'])}\n"
        + f"position = {json.dumps(ref['hand']['base_position'])}\n"
        + f"rpy = {json.dumps(ref['hand']['base_rpy'])}\n"
    )
    code, out, err = run(capsys, "solve", at_ref, "--json")
    assert code == 0, err
    got = json.loads(out)
    assert got["status"] == ref["status"] == "optimal"
    assert got["hand"]["joint_names"] == ref["hand"]["joint_names"]
    assert got["objective"] == pytest.approx(ref["objective"], rel=1e-6)
    for a, b in zip(got["contacts"], ref["contacts"], strict=True):
        assert a["name"] == name[b["name"]]
        np.testing.assert_allclose(a["point"], b["point"], atol=1e-9)
        np.testing.assert_allclose(a["wrench_local"], b["wrench_local"], atol=1e-6)
    for key in ("joint_torques_total", "joint_torques_gravity", "torque_limits"):
        np.testing.assert_allclose(got[key], ref[key], atol=1e-6)


def test_the_inspectors_figure_shows_each_tip_where_the_hand_puts_it(tmp_path, capsys):
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    from grasp.hands.hand import load_hand
    from grasp.hands.inspector import inspect_urdf
    from grasp.hands.plotting import plot_inspection

    out = tmp_path / "hand.png"
    code, text, err = run(capsys, "hands", "--urdf", TWO_FINGER, "--plot", out)
    assert code == 0, err
    assert f"figure: {out}" in text
    image = mpimg.imread(out)
    assert image.shape[0] > 300 and image.shape[1] > 300
    # orange tips and red pad arrows were drawn (not a blank canvas)
    rgb = image[..., :3]
    orange = (rgb[..., 0] > 0.9) & (abs(rgb[..., 1] - 0.5) < 0.1) & (rgb[..., 2] < 0.2)
    assert orange.sum() > 50
    # the rings are centred on the tip centres the hand's kinematics give at the pre-shape
    report = inspect_urdf(TWO_FINGER)
    ax = plot_inspection(report)
    h = load_hand(report.description(name="figure_check", torque_limit=1.0))
    h.forward(report.preshape)
    rings = [ln for ln in ax.lines if ln.get_color() == "tab:orange"]
    assert len(rings) == len(report.fingers) == 2
    for ring, f in zip(rings, report.fingers, strict=True):
        xs, ys, zs = (v[:-1] for v in ring.get_data_3d())  # the closing point repeats
        centre = np.array([xs.mean(), ys.mean(), zs.mean()])
        np.testing.assert_allclose(
            centre, h.tip_centre_world(f.name, pin.SE3.Identity()), atol=1e-9
        )
        # a circle of the tip's radius
        radius = np.linalg.norm(np.stack([xs, ys, zs]).T - centre, axis=1)
        np.testing.assert_allclose(radius, f.tip_radius, rtol=1e-9)
    assert sorted(t.get_text().strip() for t in ax.texts) == ["left", "right"]
    plt.close(ax.figure)


def test_the_pasted_hand_table_is_a_valid_problem_file_that_solves(tmp_path, monkeypatch, capsys):
    import jsonschema

    from grasp import resources
    from grasp._tomlfile import tomllib
    from grasp.solvers import solve

    # the two-finger test hand, as a user's: its URDF in a folder of its own
    (tmp_path / "hand").mkdir()
    (tmp_path / "hand" / "two_finger.urdf").write_text(TWO_FINGER.read_text())
    monkeypatch.chdir(tmp_path)
    rec = inspect(capsys, "hand/two_finger.urdf")
    assert 'urdf = "hand/two_finger.urdf"' in rec["hand_toml"]  # relative to this folder
    path = problem_from_inspection(tmp_path, "two", rec)
    data = tomllib.loads(path.read_text())
    # every key the inspector writes is in the published schema
    schema = resources.schema("problem")
    assert not [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(data)]
    assert {"tip_offset", "tip_pole", "hold_point", "preshape"} <= set(data["hand"])
    problem = load_problem(path)
    sol = solve(problem)
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    # the suggested sphere: the tips' mean distance from the hold point at the pre-shape,
    # less their radius, rounded up to 5 mm (recomputed from the hand's kinematics)
    from grasp.hands.hand import load_hand
    from grasp.hands.inspector import inspect_urdf

    report = inspect_urdf("hand/two_finger.urdf")
    h = load_hand(report.description(name="two_check", torque_limit=1.0))
    h.forward(rec["preshape"])
    reach = [
        np.linalg.norm(h.tip_centre_world(f["name"], pin.SE3.Identity()) - rec["hold_point_m"])
        - f["tip_radius_m"]
        for f in rec["fingers"]
    ]
    assert rec["object_radius_m"] == pytest.approx(math.ceil(np.mean(reach) / 0.005) * 0.005)
    assert rec["object_radius_m"] - 0.005 < np.mean(reach) <= rec["object_radius_m"]
    check_answer(sol.to_dict(), ["left", "right"], rec["object_radius_m"])


def test_a_slow_placement_says_so_on_stderr_once_when_not_a_terminal(capsys, monkeypatch):
    from grasp.geometry import Box
    from grasp.hands import placement
    from grasp.hands.custom import describe_urdf
    from grasp.hands.hand import load_hand

    h = load_hand(describe_urdf(TWO_FINGER, {"left": "left_tip", "right": "right_tip"}))
    box = Box((0.03, 0.03, 0.03))
    base = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.075]))  # as in test_custom_hand
    quick = placement.place_fingertips(h, box, ("left", "right"), base_pose=base)
    assert capsys.readouterr().err == ""  # fast: nothing said
    monkeypatch.setattr(placement, "PROGRESS_AFTER", 0.0)  # every placement is "slow" now
    q = placement.place_fingertips(h, box, ("left", "right"), base_pose=base)
    np.testing.assert_array_equal(q, quick)  # reporting changes nothing
    lines = capsys.readouterr().err.splitlines()
    # captured stderr is no terminal: one line when slow, one when done, no \r updates
    assert len(lines) == 2 and "\r" not in "".join(lines)
    assert "placing the fingertips of left, right of hand 'two_finger': slow" in lines[0]
    assert (
        lines[1].startswith("placing the fingertips of left, right")
        and "placed at start 1" in lines[1]
    )
    # an object out of reach: every start is reported as one line still, then the failure
    far = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5]))
    with pytest.raises(KinematicsError):
        placement.place_fingertips(h, box, ("left", "right"), base_pose=far, restarts=3)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and "no start succeeded" in lines[1]


def test_mimic_joints_couple_the_placement_and_sum_the_torques_on_the_actuator(tmp_path):
    from grasp.solvers import solve

    # the two-finger hand with its right finger driven by the left joint (one motor)
    urdf = coupled_two_finger_urdf(tmp_path)
    coupled = load_problem(_two_finger_problem(tmp_path, urdf, "position = [0.0, 0.0, -0.075]"))
    q = np.array(coupled.hand["q"])
    assert coupled.hand["q_joint_names"] == ["left_joint", "right_joint"]
    assert coupled.hand["joint_names"] == ["left_joint"]  # the torque rows: the actuator
    np.testing.assert_allclose(q[1], q[0], atol=1e-12)  # the coupling holds exactly
    np.testing.assert_allclose(q, math.asin(0.005 / 0.08), atol=2e-3)  # the closed form
    assert coupled.hand["torque_limits_hardware"] == [0.8]
    # the same grasp with independent joints: the actuator carries the sum of both torques
    free = load_problem(
        _two_finger_problem(
            tmp_path, TWO_FINGER, f"position = [0.0, 0.0, -0.075]\nq = {json.dumps(q.tolist())}"
        )
    )
    a, b = solve(coupled).to_dict(), solve(free).to_dict()
    assert a["status"] == b["status"] == "optimal"
    np.testing.assert_allclose(a["objective"], b["objective"], rtol=1e-7)
    assert len(a["joint_torques_total"]) == 1 and len(b["joint_torques_total"]) == 2
    np.testing.assert_allclose(
        a["joint_torques_total"][0], sum(b["joint_torques_total"]), atol=1e-7
    )
    np.testing.assert_allclose(
        a["joint_torques_gravity"][0], sum(b["joint_torques_gravity"]), atol=1e-12
    )
    # a position-controlled actuator drives both joints: stiffness Aᵀ K A = K_l + K_r (the
    # two joints' springs in parallel), its target q_l + (τ_c + τ_g) / (K_l + K_r)
    assert len(a["joint_stiffness"]) == len(a["joint_targets"]) == 1
    np.testing.assert_allclose(a["joint_stiffness"][0], sum(b["joint_stiffness"]), rtol=1e-12)
    squeeze = (a["joint_torques_contact"][0] + sum(b["joint_torques_gravity"])) / a[
        "joint_stiffness"
    ][0]
    np.testing.assert_allclose(a["joint_targets"][0], q[0] + squeeze, atol=1e-9)


def _blocks(page):
    """The fenced blocks of a docs page: (info string, lines)."""
    out, lines, info = [], None, ""
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            if lines is None:
                lines, info = [], line[3:].strip()
            else:
                out.append((info, lines))
                lines = None
        elif lines is not None:
            lines.append(line)
    return out


@pytest.mark.slow
def test_the_own_hand_page_runs_as_written(tmp_path, monkeypatch, capsys):
    page = Path(__file__).parents[2] / "docs" / "own-hand.md"
    blocks = _blocks(page)
    (tmp_path / "z1_description").mkdir()
    (tmp_path / "z1_description" / "urdf").mkdir()
    (tmp_path / "z1_description" / "urdf" / "z1.urdf").write_text(
        (ROBOTS / HANDS["z1"][0]).read_text()
    )
    monkeypatch.chdir(tmp_path)
    # step 1: the inspector's text, line for line
    inspect_block = next(b for _, b in blocks if b[0].startswith("$ grasp hands --urdf"))
    argv = inspect_block[0].removeprefix("$ grasp ").split()
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    assert out.splitlines() == inspect_block[1:]
    # step 2: the problem file of the page, pasted table included, is what the inspector gave
    toml = next(b for info, b in blocks if info == "toml" and b[0] == "[problem]")
    hand_lines = toml[toml.index("[hand]") :]
    assert hand_lines == [ln for ln in out.split("# paste into")[1].splitlines()[1:-1]]
    (tmp_path / "z1-ball.toml").write_text("\n".join(toml) + "\n")
    # step 3: the solve's lines shown on the page (the elided ones aside)
    solve_block = next(b for _, b in blocks if b[0] == "$ grasp solve z1-ball.toml")
    code, out, err = run(capsys, "solve", "z1-ball.toml")
    assert code == 0, err
    printed = out.splitlines()
    for line in solve_block[1:]:
        if line != "...":
            assert line in printed


def test_a_urdf_is_read_again_when_the_file_changes(tmp_path):
    import os

    from grasp.hands.registry import read_urdf

    urdf = tmp_path / "hand.urdf"
    urdf.write_text(TWO_FINGER.read_text())
    first = read_urdf(urdf)
    assert read_urdf(urdf)[0] is first[0]  # read once
    # a new limit, same size: the modification time tells
    urdf.write_text(TWO_FINGER.read_text().replace('upper="0.8"', 'upper="0.7"'))
    stat = urdf.stat()
    os.utime(urdf, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    second = read_urdf(urdf)
    assert second[0] is not first[0]
    np.testing.assert_allclose(second[0].upperPositionLimit, [0.7, 0.7])
    np.testing.assert_allclose(first[0].upperPositionLimit, [0.8, 0.8])
    with pytest.raises(ValidationError, match="a URDF Pinocchio can read"):
        (tmp_path / "bad.urdf").write_text("<robot name='x'><link></robot>")
        read_urdf(tmp_path / "bad.urdf")


def test_a_slow_placement_updates_one_line_on_a_terminal(monkeypatch):
    import io
    import sys

    from grasp.geometry import Box
    from grasp.hands import placement
    from grasp.hands.custom import describe_urdf
    from grasp.hands.hand import load_hand

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.setattr(placement, "PROGRESS_AFTER", 0.0)
    h = load_hand(describe_urdf(TWO_FINGER, {"left": "left_tip", "right": "right_tip"}))
    far = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5]))
    with pytest.raises(KinematicsError):
        placement.place_fingertips(h, Box((0.03, 0.03, 0.03)), "left", base_pose=far, restarts=2)
    text = term.getvalue()
    # one line rewritten in place (\r) per start, then the verdict on a line of its own
    assert text.count("\n") == 1 and text.endswith("\n")
    updates = text.split("\r")[1:]
    assert [u.split(": ", 1)[1].split(",")[0] for u in updates[:-1]] == [
        f"start {k} of 4" for k in range(1, 5)
    ]
    assert "no start succeeded" in updates[-1]


def test_the_figure_of_an_unknown_format_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "hand.xyz"
    code, text, err = run(capsys, "hands", "--urdf", TWO_FINGER, "--plot", out)
    assert code == 2 and not out.exists()
    assert "hand.xyz" in err and ".png, .pdf or .svg" in err and "Traceback" not in err


def test_hands_options_that_need_a_urdf_and_a_missing_plot_folder_are_bad_input(tmp_path, capsys):
    for argv in (
        ["hands", "allegro_right", "--root", "palm_link"],
        ["hands", "--plot", tmp_path / "h.png"],
        ["hands", "allegro_right", "--urdf", TWO_FINGER],
    ):
        code, _, err = run(capsys, *argv)
        assert code == 2 and "--urdf" in err and "Traceback" not in err, (argv, err)
    missing = tmp_path / "no" / "hand.png"
    code, text, err = run(capsys, "hands", "--urdf", TWO_FINGER, "--plot", missing)
    assert code == 2 and text == "" and "existing folder" in err and str(missing) in err
    assert not missing.parent.exists()


def test_an_arm_carrying_the_hand_gets_a_root_hint_that_works(capsys):
    urdf = ROBOTS / "panda_description" / "urdf" / "panda.urdf"
    whole = inspect(capsys, urdf)
    hints = [n for n in whole["notes"] if "--root" in n]
    assert len(hints) == 1 and "7 joint(s)" in hints[0], whole["notes"]
    root = hints[0].split("--root ")[1].split()[0]
    assert root == "panda_link7"
    hand_only = inspect(capsys, urdf, root)
    assert len(hand_only["joints"]) == 2
    assert not [n for n in hand_only["notes"] if "--root" in n]
    for name, (path, frame) in HANDS.items():  # hands cut at their root get no such hint
        record = inspect(capsys, ROBOTS / path, frame)
        assert not [n for n in record["notes"] if "--root" in n], name


def test_the_hand_table_writes_rounding_noise_as_zero(capsys):
    # the whole panda.urdf (arm and hand): the tips' centres estimated through the arm's
    # chain carry 1e-19 m of rounding in x, written as such before
    import tomllib

    record = inspect(capsys, ROBOTS / "panda_description" / "urdf" / "panda.urdf")
    table = tomllib.loads(record["hand_toml"])["hand"]
    values = [x for key in ("tip_offset", "tip_pole") for v in table[key].values() for x in v]
    values += table["preshape"] + table["hold_point"]
    assert values and all(x == 0 or abs(x) >= 1e-9 for x in values), values
    assert any(x == 0 for x in table["tip_offset"]["panda_leftfinger"])
    # the record keeps the measured numbers; the table rounds only what is below 1e-12
    for f in record["fingers"]:
        pasted = table["tip_offset"][f["name"]]
        np.testing.assert_allclose(pasted, f["tip_offset_m"], rtol=1e-5, atol=1e-12)
