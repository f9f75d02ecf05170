"""The six-direction disturbance protocol (DexGraspBench's, theory §11) on a bundled hand."""

import dataclasses
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import read_problem_file
from grasp.sim import build_scene, six_axis, six_axis_options
from grasp.sim.protocol import DIRECTIONS, disturbances, one_grip, six_axis_problem
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"


def _before(tmp_path, name: str, cube_rpy: str | None = "0.6") -> Path:
    """The bundled ``name`` as it was before it took its own placement (docs/simulate.md).

    ``[hand]`` position, rpy and q taken out (the library places the hand: the default base
    pose, ``place_fingertips``); trifinger-cube's cube turned ``cube_rpy`` rad about the
    vertical (None: square to the frame); a mesh file made absolute. The diagnoses below
    were measured on these geometries.
    """
    text = (PROBLEMS / f"{name}.toml").read_text(encoding="utf-8")
    head, hand = text.split("[hand]\n")
    hand, n = re.subn(r"^(position|rpy|q) = .*\n", "", hand, flags=re.MULTILINE)
    assert n >= 2  # the bundled file gives its placement
    if name == "trifinger-cube":
        turned = "" if cube_rpy is None else f"rpy = [0.0, 0.0, {cube_rpy}]\n"
        head = re.sub(r"^rpy = .*\n", turned, head, count=1, flags=re.MULTILINE)
    head = head.replace('file = "meshes/', f'file = "{(PROBLEMS / "meshes").as_posix()}/')
    path = tmp_path / f"{name}-before.toml"
    path.write_text(head + "[hand]\n" + hand, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def allegro():
    spec = read_problem_file(PROBLEMS / "allegro-sphere.toml")
    return spec, build_problem(spec)


def test_disturbances_are_m_times_10_along_each_axis():
    D = disturbances(0.25)
    assert D.shape == (6, 6)
    np.testing.assert_allclose(np.abs(D[:, :3]).sum(axis=1), 2.5)  # one axis each, m·10 N
    np.testing.assert_allclose(D.sum(axis=0), 0.0)  # ± pairs: they cancel
    np.testing.assert_allclose(D[:, 3:], 0.0)


def test_one_grip_balances_the_extra_wrench_and_covers_every_case(allegro):
    _, problem = allegro
    p6 = six_axis_problem(problem, 0.1)
    assert p6.n_cases == 6 and not np.any(p6.gravity)
    sol = solve(p6)
    assert sol.is_optimal()
    extra = problem.wrench[0]
    grip, s = one_grip(p6, sol.wrenches_local, extra)
    G = np.hstack([p6.contact_map(i) for i in range(p6.n_contacts)])
    # the unscaled mean is balanced: the scaled grip pushes s times the extra wrench
    np.testing.assert_allclose(G @ (grip / s).reshape(-1) + extra, 0.0, atol=1e-9)
    assert s >= 1.0
    assert np.all(grip[:, 2] >= sol.wrenches_local[:, :, 2].max(axis=0) - 1e-12)


def test_six_axis_holds_the_allegro_ball_in_every_direction(allegro):
    spec, problem = allegro
    result = six_axis(spec.object, problem)
    d = result.to_dict()
    assert d["protocol"] == "six-axis" and d["gravity"] is False
    assert [t["direction"] for t in d["trials"]] == list(DIRECTIONS)
    assert d["grip"]["status"] == "optimal" and d["grip"]["unsolved"] == []
    # the stiffness grip, solved for all six, and the model holds all six
    g = d["grip"]
    assert g["grip"] == "stiffness" and g["scale"] == 1.0
    assert g["directions"] == list(DIRECTIONS) == g["model_held"]
    assert [p["direction"] for p in g["predicted"]] == list(DIRECTIONS)
    assert len(g["cases_normal_forces"]) == 6 and len(g["stiffness_forces"]) == 3
    assert g["friction_safety_factor"] == 1.2  # the file's own
    assert d["success_rate"] == 1.0 and d["held"] is True
    for t in d["trials"]:
        # the benchmark's bounds are 50 mm and 15 deg; the impedance grasp moves < 1 mm
        assert t["translation_mm"] < 1.0 and t["rotation_deg"] < 1.0, t
    m = d["mujoco"]
    assert (m["timestep"], m["impratio"], m["noslip_iterations"], m["condim"]) == (
        0.004,
        10.0,
        2,
        6,
    )
    # a quarter of the grip lets the ball go in at least one direction
    weak = six_axis(spec.object, problem, scale=0.25)
    assert weak.success_rate < 1.0
    assert any(t["translation_mm"] > 50.0 for t in weak.trials if not t["held"])


def test_six_axis_scene_has_condim_6_and_rolling_at_the_patch(allegro):
    spec, problem = allegro
    sol = solve(six_axis_problem(problem, 0.1))
    opts = six_axis_options()
    model = mujoco.MjModel.from_xml_string(build_scene(spec.object, sol, options=opts))
    assert model.opt.timestep == 0.004 and model.opt.impratio == 10.0
    assert model.opt.noslip_iterations == 2 and not np.any(model.opt.gravity)
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    pair_of = {model.geom(model.pair_geom2[k]).name: k for k in range(model.npair)}
    for i, c in enumerate(sol.problem.contacts):
        fz = sol.wrenches_local[0, i, 2]
        k = pair_of[f"tip{i}"]
        assert model.pair_dim[k] == 6
        # the nominal friction (the real world's), the torsion arm e(f_z) of the solved patch
        assert model.pair_friction[k, 0] == pytest.approx(c.friction)
        assert model.pair_friction[k, 2] == pytest.approx(
            c.friction * c.wrench_model.torsion_arm(fz), rel=1e-9
        )
        assert model.pair_friction[k, 3] == pytest.approx(c.wrench_model.half_width(fz))
    # the joint motors saturate at the hand's torque limits
    limits = np.asarray(sol.problem.torque_limits)
    assert np.all(model.actuator_forcelimited == 1)
    np.testing.assert_allclose(np.sort(model.actuator_forcerange[:, 1]), np.sort(limits))


def test_a_partly_solvable_protocol_grips_inside_every_cone(tmp_path):
    # trifinger-cube placed by the library, its cube square to the frame: -y needs
    # more torque than a joint has, so the six cases do not solve together; the grip is then
    # the floor solve (equilibrium, inside every friction cone, every contact pressing at
    # least a fraction of its hardest solved direction)
    from grasp.sim.protocol import FLOOR_FRACTIONS, _solve_grip

    square = _before(tmp_path, "trifinger-cube", None)
    problem = build_problem(read_problem_file(square))
    p6 = six_axis_problem(problem, problem.mass)
    extra = np.asarray(problem.wrench, dtype=float)[0]
    sol, grip, info = _solve_grip(p6, extra)
    assert info["status"] != "optimal" and [u["direction"] for u in info["unsolved"]] == ["-y"]
    assert info["grip"] == "floor"
    G = np.hstack([p6.contact_map(i) for i in range(p6.n_contacts)])
    np.testing.assert_allclose(G @ grip.reshape(-1) + extra, 0.0, atol=1e-7)
    for c, w in zip(p6.contacts, grip, strict=True):
        assert np.hypot(w[0], w[1]) <= c.friction * w[2] * (1 + 1e-6)  # the solved μ/k
    solved = [
        solve(dataclasses.replace(p6, wrench=p6.wrench[k])).wrenches_local[0]
        for k, name in enumerate(DIRECTIONS)
        if name != "-y"
    ]
    need = np.array(solved)[:, :, 2].max(axis=0)
    assert any(np.all(grip[:, 2] >= f * need - 1e-6) for f in FLOOR_FRACTIONS)


def test_six_axis_on_the_turned_trifinger_cube_with_its_contacts_off_the_edges(tmp_path):
    # the cube as bundled before, placed by the library at the default base pose and turned
    # 0.6 rad about the vertical: placement keeps every contact R/2
    # off the cube's edges (issue 21), and +x and +y then need more than the joints' 0.36 N m:
    # the solver refuses them and the saturating motors let +x go (5/6). The placement that
    # does not look at edges puts f240 on an edge, where its contact normal is the edge's
    # diagonal (not a face's, which the patch model needs): that one solves and holds all six
    # (what this file was turned for). Square to the frame -y is refused (0.41 N m).
    from grasp.grasping.build import mounted_hand
    from grasp.hands.edges import edge_distance
    from grasp.hands.kinematics import contact_kinematics
    from grasp.hands.placement import default_base_pose, place_fingertips

    before = _before(tmp_path, "trifinger-cube")
    spec = read_problem_file(before)
    problem = build_problem(spec)
    assert float(np.max(problem.torque_limits)) == pytest.approx(0.36)
    assert min(problem.hand["edge_distances"]) >= 0.5 * 0.0095 - 1e-4
    d = six_axis(spec.object, problem).to_dict()
    assert sorted(u["direction"] for u in d["grip"]["unsolved"]) == ["+x", "+y"]
    assert all("torque limits" in u["message"] for u in d["grip"]["unsolved"])
    held = {t["direction"] for t in d["trials"] if t["held"]}
    assert {"-x", "-y", "+z", "-z"} <= held and "+x" not in held
    assert d["success_rate"] == pytest.approx(5 / 6)

    hand = mounted_hand(spec)
    base = default_base_pose(hand, spec.object)
    q_old = place_fingertips(hand, spec.object, spec.hand.fingers, base, avoid_edges=False)
    kin = contact_kinematics(hand, q_old, spec.object, spec.hand.fingers, base_pose=base)
    assert min(edge_distance(spec.object, c.point_world) for c in kin.contacts) < 1e-6
    text = before.read_text(encoding="utf-8")
    old = tmp_path / "on-an-edge.toml"
    q_line = "q = [" + ", ".join(repr(float(x)) for x in q_old) + "]\n"
    old.write_text(text + q_line, encoding="utf-8")
    s = read_problem_file(old)
    r = six_axis(s.object, build_problem(s)).to_dict()
    assert r["grip"]["status"] == "optimal" and r["grip"]["unsolved"] == []
    assert r["success_rate"] == 1.0, r["trials"]

    s = read_problem_file(_before(tmp_path, "trifinger-cube", None))
    r = six_axis(s.object, build_problem(s)).to_dict()
    assert [u["direction"] for u in r["grip"]["unsolved"]] == ["-y"]
    assert r["success_rate"] < 1.0


@pytest.mark.parametrize("name", ["trifinger-cube", "allegro-bottle-mesh"])
def test_six_axis_holds_the_bundled_cube_and_bottle_in_every_direction(name):
    # issue 21 item 4: trifinger-cube (its placement chosen by this protocol) and
    # allegro-bottle-mesh (the pose grasp synthesize chose for the six loads) solve every
    # direction within the joint torque limits with no contact near an edge, and MuJoCo
    # holds all six well inside the benchmark's 50 mm and 15 deg; placed by the library
    # they held 5/6 and 1/6 (the tests above and below)
    spec = read_problem_file(PROBLEMS / f"{name}.toml")
    problem = build_problem(spec)
    sol = solve(problem)
    assert sol.is_optimal() and not sol.warnings, sol.warnings
    d = six_axis(spec.object, problem).to_dict()
    assert d["grip"]["status"] == "optimal" and d["grip"]["unsolved"] == []
    assert d["success_rate"] == 1.0, d["trials"]
    assert all(t["translation_mm"] < 10.0 and t["rotation_deg"] < 7.5 for t in d["trials"])


def test_a_grip_is_scaled_up_only_as_far_as_the_joint_torque_limits(tmp_path, capsys):
    # the bottle with the hand at [-0.0706, -0.02, -0.03]: the six directions solve
    # together, each within the 0.7 N m limits, but their mean scaled by s = 2.93 (so every
    # tip presses its hardest case's force) asked the thumb's joint_14.0 for 1.52 tau_max.
    # MuJoCo's motor saturated there, the tips no longer pushed the grip and the bottle left
    # the hand before any disturbance (26 mm by 0.3 s; 0/6). Cut at the limit (s = 1.93)
    # the grip holds the bottle in five directions.
    from grasp.grasping.build import mounted_hand
    from grasp.hands.hand import as_pose
    from grasp.hands.placement import place_fingertips
    from grasp.sim.protocol import (
        _case_grip,
        _solve_grip,
        torque_limit_factor,
        within_torque_limits,
    )

    text = _before(tmp_path, "allegro-bottle-mesh").read_text(encoding="utf-8")
    moved = tmp_path / "bottle-moved.toml"
    text += "position = [-0.0706, -0.02, -0.03]\n"
    moved.write_text(text, encoding="utf-8")
    # the placement this was measured on: before a mesh's creases counted as edges
    spec = read_problem_file(moved)
    base = as_pose((spec.hand.position, spec.hand.rpy))
    q = place_fingertips(
        mounted_hand(spec), spec.object, spec.hand.fingers, base_pose=base, avoid_edges=False
    )
    moved.write_text(text + f"q = {[float(v) for v in q]}\n", encoding="utf-8")
    spec = read_problem_file(moved)
    problem = build_problem(spec)
    p6 = six_axis_problem(problem, problem.mass)
    extra = np.asarray(problem.wrench, dtype=float)[0]
    sol = solve(p6)
    assert sol.is_optimal()
    limits = np.asarray(p6.torque_limits)
    for k in range(6):  # each case within the limits (the solver's constraint)
        assert np.all(np.abs(p6.joint_torques(sol.wrenches_local[k])) <= limits * (1 + 1e-6))
    mean, s = one_grip(p6, sol.wrenches_local, extra)
    ratio = float(np.max(np.abs(p6.joint_torques(mean)) / limits))
    assert ratio > 1.1 and not within_torque_limits(p6, mean)
    assert torque_limit_factor(p6, mean) == pytest.approx(1.0 / ratio)

    _, grip, info, _ = _case_grip(p6, extra)
    assert info["torque_limited"] is True and info["unsolved"] == []
    assert info["scale"] == pytest.approx(s / ratio) and 1.0 < info["scale"] < s
    np.testing.assert_allclose(grip, mean / ratio, rtol=1e-12)
    tau = np.abs(p6.joint_torques(grip))
    assert np.max(tau / limits) == pytest.approx(1.0)  # one joint at its limit, none beyond
    for c, w in zip(p6.contacts, grip, strict=True):
        assert np.hypot(w[0], w[1]) <= c.friction * w[2] * (1 + 1e-6)

    d = six_axis(spec.object, problem).to_dict()
    # no stiffness grip holds the six here (its record says why): the cut mean is kept
    assert d["grip"]["grip"] == "mean"
    assert "outer approximation infeasible" in d["grip"]["stiffness"]  # proved, not given up
    assert d["grip"]["torque_limited"] is True
    assert d["success_rate"] >= 5 / 6, d["trials"]
    from grasp.cli import main

    capsys.readouterr()
    main(["simulate", str(moved), "--protocol", "six-axis"])
    assert "cut at a joint's torque limit" in capsys.readouterr().out
    # the ball's grip is far inside the limits: not cut
    ball = build_problem(read_problem_file(PROBLEMS / "allegro-sphere.toml"))
    b6 = six_axis_problem(ball, 0.1)
    assert _solve_grip(b6, np.asarray(ball.wrench)[0])[2]["torque_limited"] is False


def test_the_stiffness_grip_holds_a_direction_the_mean_grip_drops(tmp_path):
    # the bottle at the default pose (as bundled before it took the pose grasp synthesize
    # chose): +x, -y and +z need more joint torque than the limits, and no
    # floor grip solves, so the cases' grip is the balanced mean of the other three, which
    # drops the bottle in every direction. No stiffness grip holds -x, +y and -z together
    # (nor two of them); the one for -z holds it, by the model and in MuJoCo
    from grasp.sim.protocol import _case_grip
    from grasp.sim.simulate import run_case

    spec = read_problem_file(_before(tmp_path, "allegro-bottle-mesh"))
    problem = build_problem(spec)
    d = six_axis(spec.object, problem).to_dict()
    g = d["grip"]
    assert sorted(u["direction"] for u in g["unsolved"]) == ["+x", "+z", "-y"]
    assert g["grip"] == "stiffness" and g["directions"] == ["-z"] and g["model_held"] == ["-z"]
    held = {t["direction"]: t for t in d["trials"]}
    assert held["-z"]["held"] and held["-z"]["translation_mm"] < 5.0

    p6 = six_axis_problem(problem, problem.mass)
    extra = np.asarray(problem.wrench, dtype=float)[0]
    sol, mean, info, _ = _case_grip(p6, extra)
    assert info["grip"] == "mean" and info["unsolved"]
    k = DIRECTIONS.index("-z")
    load = p6.external_wrenches[k]  # the extra wrench plus the -z disturbance
    r = run_case(spec.object, sol, 0, 1.0, six_axis_options(), grip=mean, load=load)
    assert not r["held"] and r["translation_mm"] > 50.0


def test_the_stiffness_grip_keeps_at_least_a_fifth_of_friction_in_reserve(tmp_path):
    # the problem's own friction safety factor, but at least 1.2: a least squeeze on its
    # cones creeps in MuJoCo (docs/simulate.md)
    import re

    from grasp.sim.protocol import GRIP_FRICTION_SAFETY_FACTOR, grip_safety_factor

    assert GRIP_FRICTION_SAFETY_FACTOR == 1.2
    text = (PROBLEMS / "allegro-sphere.toml").read_text(encoding="utf-8")
    factors = {}
    for asked in (None, 1.1, 1.5):
        line = "" if asked is None else f"friction_safety_factor = {asked}"
        path = tmp_path / f"ball-{asked}.toml"
        path.write_text(
            re.sub(r"^friction_safety_factor\s*=.*$", line, text, flags=re.MULTILINE),
            encoding="utf-8",
        )
        factors[asked] = grip_safety_factor(build_problem(read_problem_file(path)))
    assert factors == {None: 1.2, 1.1: 1.2, 1.5: 1.5}
