"""Every bundled hand problem holds in MuJoCo with gravity, under joint impedance control.

The bundled files ask for a friction safety factor (theory §9); their answers hold at the
commanded squeeze (scale 1) and slip when the squeeze is cut to 0.3 of it, while the same
problem solved without the factor (the bare optimum, on the friction limit) slips at 1.
"""

import re
from pathlib import Path

import numpy as np
import pytest
from _fixtures import crossed_allegro_hemicylinder

from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import parse_problem, read_problem_file
from grasp.sim import SimOptions, simulate
from grasp.sim.scene import row_carries
from grasp.sim.simulate import run_case
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"
HOLDING_HANDS = [
    "allegro-sphere",
    "trifinger-cube",
    "panda-box",
    "panda-cylinder-hemicylinder",
    "allegro-cylinder-hemicylinder",
]
#: The bundled mesh problems (problems/meshes/), also Allegro hands; they hold under the
#: joint impedance scene like the primitives (they slipped under the earlier constant-torque
#: hand with a 0.2 N·m/rad PD, which had no stiffness: docs/simulate.md).
MESH_HANDS = ["allegro-bottle-mesh", "allegro-mug-mesh", "allegro-stone-mesh"]
# allegro-cylinder-hemicylinder holds at the pose its file gives, the tips' axes laid along
# the cylinder; at the crossed joints CROSSED_Q (the file's default base pose) they cross it and
# the object turns while the contacts form (test_allegro_hemicylinder_crossed_tips_*).


def _solve_file(path):
    spec = read_problem_file(path)
    return spec, solve(build_problem(spec))


def _allegro_hemicylinder_as_placed(factor=None, fingertip=None, q=None):
    """allegro-cylinder-hemicylinder with its tips crossing the cylinder: (spec, solution).

    The bundled file at the default base pose (without its ``[hand]`` position and rpy) and
    the joints :data:`CROSSED_Q` (the index's and middle's axes cross the cylinder at 21 and
    24 deg), without its friction safety factor, unless ``factor`` is given; ``fingertip``
    replaces the ``[fingertip]`` table, ``q`` gives other joints.
    """
    data, path = crossed_allegro_hemicylinder(factor, fingertip, q)
    spec = parse_problem(data, path)
    return spec, solve(build_problem(spec))


def _without_safety_factor(tmp_path, name):
    text = (PROBLEMS / f"{name}.toml").read_text(encoding="utf-8")
    text = re.sub(r"^friction_safety_factor\s*=.*$", "", text, flags=re.MULTILINE)
    if "file = " in text:  # a mesh problem: its mesh file relative to the bundled folder
        text = re.sub(
            r'^file = "(.*)"$',
            lambda m: f'file = "{(PROBLEMS / m.group(1)).as_posix()}"',
            text,
            flags=re.MULTILINE,
        )
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", HOLDING_HANDS + MESH_HANDS)
def test_bundled_hand_holds_at_its_squeeze_and_slips_at_a_third(name):
    spec, sol = _solve_file(PROBLEMS / f"{name}.toml")
    assert sol.problem.has_hand and sol.is_optimal()
    assert spec.friction_safety_factor > 1.0  # the file asks for margin
    assert f"friction safety factor {spec.friction_safety_factor:g}" in spec.description
    held = simulate(spec.object, sol)
    assert held.gravity is True
    assert held.held, held
    assert held.translation_mm < 0.1 and held.rotation_deg < 0.1
    slipped = simulate(spec.object, sol, scale=0.3)
    assert not slipped.held
    # the object falls away: tens of millimetres at least, not a creep at the bound
    assert slipped.translation_mm > 50.0


# allegro-mug-mesh is left out: its bare optimum holds at scale 1 in MuJoCo (measured at the
# pose its six-load synthesis chose, 0.0001 mm).
# trifinger-cube too, since its placement keeps the contacts off the cube's edges (f240 was
# on one): its bare optimum holds at scale 1 and slips at 0.98 (the test below).
@pytest.mark.parametrize(
    "name",
    [
        "allegro-sphere",
        "panda-box",
        "panda-cylinder-hemicylinder",
        "allegro-bottle-mesh",
        "allegro-stone-mesh",
    ],
)
def test_bundled_hand_without_its_safety_factor_slips(tmp_path, name):
    spec, bare = _solve_file(_without_safety_factor(tmp_path, name))
    assert spec.friction_safety_factor == 1.0 and bare.is_optimal()
    result = simulate(spec.object, bare)
    assert not result.held, result


def test_trifinger_cube_bare_optimum_slips_just_below_its_squeeze(tmp_path):
    # with every contact on a face (placement keeps them R/2 off the edges), the bare optimum
    # (on the friction limit) holds at scale 1 in MuJoCo, as allegro-mug-mesh's does, and
    # falls 5 % below it (it slips at 0.98 already): no margin, unlike the file's answer,
    # solved with mu/1.2 (test_bundled_hand_holds_at_its_squeeze_and_slips_at_a_third)
    spec, bare = _solve_file(_without_safety_factor(tmp_path, "trifinger-cube"))
    assert spec.friction_safety_factor == 1.0 and bare.is_optimal()
    assert not [w for w in bare.warnings if "edge of the object" in w]
    slipped = simulate(spec.object, bare, scale=0.95)
    assert not slipped.held and slipped.translation_mm > 50.0, slipped


def test_gravity_off_applies_the_weight_at_the_object_and_still_holds():
    spec, sol = _solve_file(PROBLEMS / "allegro-sphere.toml")
    result = simulate(spec.object, sol, options=SimOptions(gravity=False))
    assert result.gravity is False
    assert result.held, result


def _with_margin(tmp_path, name: str) -> tuple[str, Path]:
    """The bundled problem ``name`` asking for friction_safety_factor 1.2: (text, its file)."""
    text = (PROBLEMS / f"{name}.toml").read_text(encoding="utf-8")
    text = text.replace(
        'objective = "min_normal_force"',
        'objective = "min_normal_force"\nfriction_safety_factor = 1.2',
        1,
    )
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return text, path


def test_hemicylinder_line_contacts_hold_where_the_tips_lie_along_the_object(tmp_path):
    # the simulator side of allegro-cylinder-hemicylinder's slip (docs/simulate.md): a row
    # of spheres carries a line contact whose axis lies along the cylinder, as in the tripod
    _, path = _with_margin(tmp_path, "tripod-hemicylinder")
    spec, sol = _solve_file(path)
    assert all(c.wrench_model.name == "hemicylinder" for c in sol.problem.contacts)
    held = simulate(spec.object, sol)
    assert held.held and held.translation_mm < 0.1, held
    assert not simulate(spec.object, sol, scale=0.3).held


def test_allegro_hemicylinder_crossed_tips_optimum_is_inside_its_patches_and_slips():
    # at the crossed placement: the solve keeps every wrench in its rectangle's contact
    # wrench cone (no contact named for a wrench no pressure on its patch gives); the index
    # tip sits on its tipping limit (its pressure on the patch's end), the others inside;
    # the solve warns that index and middle touch at a point, and MuJoCo lets it go
    spec, sol = _allegro_hemicylinder_as_placed()
    assert not [w for w in sol.warnings if "no pressure on its patch" in w]
    ratios = {
        c.name: c.wrench_model.tipping_ratio(w)
        for c, w in zip(sol.problem.contacts, sol.wrenches_local[0], strict=True)
    }
    assert ratios["index"] == pytest.approx(1.0, abs=1e-6)
    assert ratios["thumb"] < 0.9 and ratios["middle"] < 0.9, ratios
    assert sum("touches at a point" in w for w in sol.warnings) >= 2
    assert not simulate(spec.object, sol).held


@pytest.mark.parametrize("name", HOLDING_HANDS)
def test_bundled_hand_threshold_is_below_one_the_margin_it_asked_for(name):
    # the smallest squeeze that holds: under 1 (the margin of k = 1.2 is real in MuJoCo),
    # and above 0.8 (it is a margin, not an unbounded one: less squeeze lets go)
    from grasp.sim import threshold

    spec, sol = _solve_file(PROBLEMS / f"{name}.toml")
    s = threshold(spec.object, sol, low=0.8, high=1.0, tol=0.01)
    assert 0.8 < s < 1.0, s


@pytest.mark.parametrize("name", MESH_HANDS)
def test_bundled_mesh_hand_threshold_is_below_one(name):
    # the mesh problems' smallest holding squeeze: under 1 (the margin is real), above the
    # 0.3 that slips; the mug (0.64) holds below 1/1.2 = 0.83 because a cut squeeze is not
    # a scaled optimum: the object moves and the joint springs redistribute the forces
    from grasp.sim import threshold

    spec, sol = _solve_file(PROBLEMS / f"{name}.toml")
    s = threshold(spec.object, sol, low=0.3, high=1.0, tol=0.02)
    assert 0.3 < s < 1.0, s


def test_allegro_hemicylinder_crossed_posture_holds_when_solved_for_what_touches():
    # at the crossed placement the tips cross the cylinder: the grasp solved with the
    # contact that is really there (each tip touches the cylinder at a point, i.e. as a
    # 12 mm sphere, the middle one of the simulated row) holds at scale 1 and slips at 0.3;
    # it needs more squeeze than the line contacts' optimum promises
    _, line = _allegro_hemicylinder_as_placed(factor=1.2)
    assert line.is_optimal()
    q = [float(v) for v in line.problem.hand["q"]]
    tip = {"shape": "hemisphere", "radius": 0.012, "material": "RTV 240", "friction": 0.8}
    tip["model"] = "power_law"
    spec, point = _allegro_hemicylinder_as_placed(factor=1.2, fingertip=tip, q=q)
    assert point.is_optimal()
    assert all(c.wrench_model.name != "hemicylinder" for c in point.problem.contacts)
    assert point.problem.hand["q"] == pytest.approx(q, abs=1e-12)  # the same posture
    squeeze_line = float(line.wrenches_local[0][:, 2].sum())
    squeeze_point = float(point.wrenches_local[0][:, 2].sum())
    assert squeeze_point > 1.8 * squeeze_line  # the line contacts' tipping moments save
    held = simulate(spec.object, point)
    assert held.held and held.translation_mm < 0.1, held
    assert not simulate(spec.object, point, scale=0.3).held
    assert not simulate(spec.object, line).held


def _patch_carries(wrench, points, mu) -> bool:
    """Whether point forces at ``points`` [m] (contact frame), each in its friction cone of
    ``mu``, can sum to the contact wrench ``(f, m)`` [N, N·m] about the frame's origin.

    That set is the patch's exact wrench set for a pressure spread over those points (any
    pressure ≥ 0 on a patch is such a spread); with the points of the scene's row of spheres
    (condim 3 each) it is what the simulated tip can push. An SOCP solved with Clarabel,
    in units of f_z and of the patch's half-size so that it is well scaled.
    """
    import cvxpy as cp

    size = float(np.max(np.abs(points)))
    P = np.asarray(points, dtype=float) / size
    w = np.asarray(wrench, dtype=float)
    target = np.concatenate([w[:3], w[3:] / size]) / w[2]
    F = cp.Variable((len(P), 3))
    moment = sum(
        cp.hstack([p[1] * F[k, 2], -p[0] * F[k, 2], p[0] * F[k, 1] - p[1] * F[k, 0]])
        for k, p in enumerate(P)
    )
    cons = [cp.SOC(mu * F[k, 2], F[k, :2]) for k in range(len(P))]
    cons += [cp.sum(F, axis=0) == target[:3], moment == target[3:]]
    problem = cp.Problem(cp.Minimize(0), cons)
    try:
        problem.solve(solver="CLARABEL")
    except cp.error.SolverError:
        return False
    return problem.status == "optimal"


def _row(b: float, n: int, a: float = 0.0, across: int = 1) -> np.ndarray:
    """Points of a row of ``n`` along the axis y over ``[-b, b]`` (``across`` rows over
    ``[-a, a]`` in x: the 2a × 2b rectangle), in the contact plane z = 0 [m]."""
    xs = np.linspace(-a, a, across) if across > 1 else [0.0]
    return np.array([[x, y, 0.0] for x in xs for y in np.linspace(-b, b, n)])


def _friction_needed(wrench, points, high=10.0, tol=1e-4) -> float:
    """The least friction coefficient with which ``points`` carry ``wrench`` (bisection;
    inf when even ``high`` does not)."""
    if not _patch_carries(wrench, points, high):
        return float("inf")
    low = 0.0
    while high - low > tol:
        mid = 0.5 * (low + high)
        low, high = (low, mid) if _patch_carries(wrench, points, mid) else (mid, high)
    return high


def test_patch_wrench_set_check_matches_closed_forms():
    # a line [-b, b] pressed at f_z with torsion: two end forces ±m_z/(2b) across it carry
    # it, so the least friction is the larger of the tangential and torsion demands;
    # tipping |m_x| = b f_z is the end of the line, beyond it nothing carries it
    b, fz = 0.01, 2.0
    line = _row(b, 5)
    assert _friction_needed([0.3, 0.0, fz, 0.0, 0.0, 0.0], line) == pytest.approx(0.15, abs=2e-4)
    # pure torsion: all of f_z at the two ends, friction μ f_z/2 each at arm b
    mz = 0.004
    assert _friction_needed([0, 0, fz, 0, 0, mz], line) == pytest.approx(mz / (b * fz), abs=2e-4)
    assert _patch_carries([0, 0, fz, b * fz, 0, 0], line, 0.5)
    assert not _patch_carries([0, 0, fz, 1.01 * b * fz, 0, 0], line, 10.0)
    # a moment about the line's own axis needs width: a line has none, a rectangle has a
    assert not _patch_carries([0, 0, fz, 0, 1e-3 * fz, 0], line, 10.0)
    assert _patch_carries([0, 0, fz, 0, 1e-3 * fz, 0], _row(b, 5, 1e-3, 3), 0.5)


def test_panda_hemicylinder_wrenches_are_what_the_simulated_rows_carry(tmp_path):
    # the bundled hemicylinder hand problem that holds: the opposed fingers need no tipping
    # moment, each line presses evenly and carries the twist by its torsion; the scene's
    # row of spheres carries the solved wrench with less friction than MuJoCo's nominal μ
    # (the solve used μ/1.2), and the bare optimum's (on the limit) needs more than μ
    spec, sol = _solve_file(PROBLEMS / "panda-cylinder-hemicylinder.toml")
    n = SimOptions().segments
    needed = []
    for c, w in zip(sol.problem.contacts, sol.wrenches_local[0], strict=True):
        assert c.wrench_model.name == "hemicylinder"
        assert c.wrench_model.tipping_ratio(w) < 1e-6  # centre of pressure mid-line
        needed.append(_friction_needed(w, _row(c.wrench_model.half_length, n)))
    mu = spec.fingertip.friction
    k = spec.friction_safety_factor
    # the zero-width row needs a little more than the 2a x 2b patch's μ/k: 0.674 vs 0.667
    assert all(mu / k < m < 1.02 * mu / k for m in needed), needed
    assert not [w for w in sol.warnings if "touches at a point" in w]
    # the library's own check (grasp.sim.scene.row_carries) agrees, and simulate is quiet
    pairs = zip(sol.problem.contacts, sol.wrenches_local[0], strict=True)
    assert all(row_carries(c, w, n) for c, w in pairs)
    assert not [m for m in simulate(spec.object, sol).notes if "no pressure along" in m]
    # the bare optimum (on the friction limit at μ) needs more than μ from the row: it slips
    _, bare = _solve_file(_without_safety_factor(tmp_path, "panda-cylinder-hemicylinder"))
    for c, w in zip(bare.problem.contacts, bare.wrenches_local[0], strict=True):
        assert mu < _friction_needed(w, _row(c.wrench_model.half_length, n)) < 1.02 * mu
        assert not row_carries(c, w, n)


def test_allegro_hemicylinder_crossed_tips_wrenches_need_the_patch_width():
    # what the scene's rows cannot push on allegro-cylinder-hemicylinder at the library's
    # placement (not why it slips: a row with the width's torsion slips too, and the
    # tips touch at a point, test_allegro_hemicylinder_crossed_tips_lose_the_tipping_moment;
    # docs/simulate.md): every solved
    # wrench is one pressure on its 2a x 2b patch gives (a 21 x 5 grid of point forces, a
    # little more friction than the solve's: the model's set is an outer bound), but the
    # index, on its tipping limit m_x = b f_z, carries torsion that the end edge gives only
    # through its width: a row of points along the line (the scene's tip) does not push it
    # at any friction, and the thumb's needs far more than the nominal friction from it
    spec, sol = _allegro_hemicylinder_as_placed()
    need = {}
    for c, w in zip(sol.problem.contacts, sol.wrenches_local[0], strict=True):
        m = c.wrench_model
        b, a = m.half_length, m.half_width(w[2])
        assert _patch_carries(w, _row(b, 21, a, 5), 1.1 * m.mu), c.name
        along = np.array(w, dtype=float)
        along[4] = 0.0  # the row has no width: the moment about its axis left out
        need[c.name] = _friction_needed(along, _row(b, SimOptions().segments))
    assert need["index"] == float("inf"), need
    assert need["thumb"] > 1.2 * 0.8, need
    # and simulate says so in its notes, naming the contacts
    result = simulate(spec.object, sol)
    assert not result.held
    assert any(m.startswith("thumb, index") for m in result.notes), result.notes


def test_allegro_hemicylinder_crossed_tips_object_turns_while_the_contacts_form():
    # the settle phase holds the object with the opposite of the squeeze, so it stays put
    # when the contacts push the solved wrenches (the Franka hemicylinder grasp: microns; the
    # Allegro grasp at its file's pose: 0.1 mm, 0.23 deg); at the crossed placement the
    # object has turned by tens of degrees before the reference pose, and simulate says so
    spec, sol = _allegro_hemicylinder_as_placed()
    result = simulate(spec.object, sol)
    case = result.cases[0]
    assert case["settle_rotation_deg"] > 45.0 and case["settle_translation_mm"] > 5.0, case
    assert [m for m in result.notes if m.startswith("the object moved while the contacts")]
    for name, bound in (
        ("panda-cylinder-hemicylinder", 0.01),
        ("allegro-cylinder-hemicylinder", 0.5),
    ):
        spec, sol = _solve_file(PROBLEMS / f"{name}.toml")
        result = simulate(spec.object, sol)
        case = result.cases[0]
        assert case["settle_translation_mm"] < bound and case["settle_rotation_deg"] < bound, case
        assert not [m for m in result.notes if "while the contacts formed" in m]


def _tipping_ratios(sol, wrenches):
    """``m_x / (b f_z)`` of each contact's local wrench (NaN where it does not press)."""
    out = []
    for c, w in zip(sol.problem.contacts, np.asarray(wrenches, dtype=float), strict=True):
        out.append(w[3] / (c.wrench_model.half_length * w[2]) if w[2] > 1e-6 else np.nan)
    return np.array(out)


def test_allegro_hemicylinder_crossed_tips_lose_the_tipping_moment():
    # why the object turns at the crossed placement: the index's axis crosses the cylinder
    # (its ends 0.25 mm off, more than its indentation and far more than MuJoCo's few µm), so
    # only the middle sphere of its row touches: at 0.05 s, half the squeeze grown, its
    # centre of pressure is mid-line where the solve put it at the line's end (m_x = b f_z),
    # and with the same joint torques the finger pushes more tangential force instead, on its
    # friction cone (|f_t|/f_z = 0.80 = mu); the file's pose, axes laid along the cylinder,
    # has MuJoCo's normal forces the solve's (within 11 mN of 1.63, 0.087 and 0.075 N)
    spec, sol = _allegro_hemicylinder_as_placed()
    names = [c.name for c in sol.problem.contacts]
    lifts = dict(zip(names, sol.problem.hand["line_lift_offs"], strict=True))
    assert lifts["index"] > 2e-4 and lifts["middle"] > 2e-4, lifts
    index = names.index("index")
    out = run_case(spec.object, sol, 0, 1.0, SimOptions(), probe=(0.05,))
    W = np.array(out["probe"][0]["wrench"])
    assert _tipping_ratios(sol, sol.wrenches_local[0])[index] == pytest.approx(1.0, abs=1e-6)
    assert abs(_tipping_ratios(sol, W)[index]) < 0.05, W
    assert np.linalg.norm(W[index, :2]) / W[index, 2] > 0.79  # mu = 0.8: at its cone
    assert np.linalg.norm(sol.wrenches_local[0][index, :2]) / sol.wrenches_local[0][index, 2] < 0.77
    spec, sol = _solve_file(PROBLEMS / "allegro-cylinder-hemicylinder.toml")
    assert max(sol.problem.hand["line_lift_offs"]) < 3e-5
    out = run_case(spec.object, sol, 0, 1.0, SimOptions(), probe=(0.3,))
    W = np.array(out["probe"][0]["wrench"])
    fz = sol.wrenches_local[0][:, 2]
    np.testing.assert_allclose(W[:, 2], fz, atol=0.015)


def test_row_torsion_is_the_end_edges_closed_form():
    # at the tipping limit m_x = b f_z all the pressure is on the end sphere, so a line
    # turns with no friction at all, and with row_torsion up to mu a(f_z) f_z (an end
    # edge of width 2a with its pressure at its two ends: the rectangle's contact wrench cone)
    _, sol = _solve_file(PROBLEMS / "panda-cylinder-hemicylinder.toml")
    c = sol.problem.contacts[0]
    fz = 1.0
    b, a, mu = c.wrench_model.half_length, c.wrench_model.half_width(fz), c.friction
    n = SimOptions().segments

    def edge(m_z):
        return np.array([0.0, 0.0, fz, b * fz, 0.0, m_z])

    assert row_carries(c, edge(0.0), n) and row_carries(c, edge(0.0), n, torsion=True)
    assert not row_carries(c, edge(0.1 * mu * a * fz), n)
    assert row_carries(c, edge(0.99 * mu * a * fz), n, torsion=True)
    assert not row_carries(c, edge(1.01 * mu * a * fz), n, torsion=True)


def _with_factor(tmp_path, name: str, factor: float) -> Path:
    text = (PROBLEMS / f"{name}.toml").read_text(encoding="utf-8")
    text = text.replace(
        'objective = "min_normal_force"',
        f'objective = "min_normal_force"\nfriction_safety_factor = {factor}',
        1,
    )
    path = tmp_path / f"{name}-{factor}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_allegro_hemicylinder_holds_with_the_widths_torsion_and_factor_1_5(tmp_path):
    # docs/simulate.md: at the crossed placement (the tips crossing the cylinder), rows
    # whose spheres turn with the patch's width (row_torsion) carry the solved wrenches of
    # the grasp solved with friction margin, which the line cannot; solved with 1.5 MuJoCo
    # then holds it at scale 1 and lets it go at 0.3; the default scene lets it go at scale
    # 1; the object still turns by degrees while the contacts form
    spec, sol = _allegro_hemicylinder_as_placed(factor=1.5)
    n = SimOptions().segments
    pairs = list(zip(sol.problem.contacts, sol.wrenches_local[0], strict=True))
    assert all(row_carries(c, w, n, torsion=True) for c, w in pairs)
    assert not all(row_carries(c, w, n) for c, w in pairs)
    wide = SimOptions(row_torsion=True)
    held = simulate(spec.object, sol, options=wide)
    assert held.held and held.translation_mm < 0.1, held
    assert held.options["condim"] == 4 and held.options["row_torsion"] is True
    assert 1.0 < held.cases[0]["settle_rotation_deg"] < 10.0, held.cases
    assert not simulate(spec.object, sol, scale=0.3, options=wide).held
    assert not simulate(spec.object, sol).held


def test_bundled_bottle_is_held_by_its_squeeze_not_wedged():
    # the pose grasp synthesize chose for the six protocol loads: the bottle slips at half
    # the squeeze (its threshold is 0.84); the hand 10-12.5 mm nearer than the default pose
    # also held 6/6 but wedged the bottle on its shoulder, held down to 0.08-0.13 of the
    # squeeze (docs/simulate.md)
    spec, sol = _solve_file(PROBLEMS / "allegro-bottle-mesh.toml")
    assert sol.problem.hand["base_position"] == pytest.approx(spec.hand.position, abs=1e-15)
    half = simulate(spec.object, sol, scale=0.5)
    assert not half.held and half.translation_mm > 50.0, half


def test_trifinger_cube_placement_is_reproduced_by_place_fingertips():
    # the file's [hand] q is the library's placement from the pre-shape (0, 0.3, -0.6) per
    # finger at its base pose (the file's comment says so), and keeps every contact R/2 off
    # the cube's edges (the hinge's 0.1 mm tolerance)
    from grasp.grasping.build import mounted_hand
    from grasp.hands.placement import place_fingertips

    spec = read_problem_file(PROBLEMS / "trifinger-cube.toml")
    hand = mounted_hand(spec)
    base = np.eye(4)
    base[:3, 3] = spec.hand.position
    q = place_fingertips(
        hand, spec.object, spec.hand.fingers, base_pose=base, q0=np.array([0.0, 0.3, -0.6] * 3)
    )
    np.testing.assert_allclose(q, spec.hand.q, atol=1e-9)
    problem = build_problem(spec)
    assert min(problem.hand["edge_distances"]) >= 0.5 * spec.fingertip.radius - 1e-4


@pytest.mark.parametrize("name", ["allegro-sphere", "allegro-cylinder-hemicylinder"])
def test_scene_contact_wrenches_balance_the_load_at_rest(name):
    # grasp.sim.simulate.contact_wrenches (a probe's "wrench"): each contact's MuJoCo force
    # and moment about its solved point, in its solved frame; mapped to the object's origin
    # they sum to the wrench the squeeze balances (the load, weight included) once the
    # object is at rest at the end of the settle phase: measured to 0.17 mN and 0.08 mN·m
    # (a sphere with condim 4 torsion; a hemicylinder's row of five spheres)
    from grasp.sim.simulate import commanded_wrench

    spec, sol = _solve_file(PROBLEMS / f"{name}.toml")
    problem = sol.problem
    out = run_case(spec.object, sol, 0, 1.0, SimOptions(), probe=(0.3,))
    W = np.array(out["probe"][0]["wrench"])
    total = sum(problem.contact_map(i) @ W[i] for i in range(problem.n_contacts))
    expected = commanded_wrench(problem, sol.wrenches_local[0])
    assert expected[2] > 0.9  # the weight, carried by the contacts
    np.testing.assert_allclose(total[:3], expected[:3], atol=1e-3)
    np.testing.assert_allclose(total[3:], expected[3:], atol=2e-4)


def test_allegro_hemicylinder_file_pose_lays_every_tip_along_the_cylinder():
    # what the file's comment says of its fitted pose: each tip's axis along the cylinder
    # (its ends 0.0001, 0.024 and 0.026 mm off the surface, less than the tip's indentation
    # a^2/R at the solved force), the thumb under the middle of the cylinder and the index and
    # middle over it 30 mm either side, no link nearer the cylinder than 6.5 mm
    from grasp.grasping.build import mounted_hand
    from grasp.hands.collision import link_clearances

    spec, sol = _solve_file(PROBLEMS / "allegro-cylinder-hemicylinder.toml")
    problem = sol.problem
    for c, lift, w in zip(
        problem.contacts, problem.hand["line_lift_offs"], sol.wrenches_local[0], strict=True
    ):
        depth = c.wrench_model.half_width(w[2]) ** 2 / c.fingertip.radius
        assert lift < 3e-5 and lift < depth, (c.name, lift, depth)
    y = {c.name: c.point_world[1] for c in problem.contacts}
    z = {c.name: c.point_world[2] for c in problem.contacts}
    assert abs(y["thumb"]) < 1e-3 and z["thumb"] < -0.024
    assert y["index"] == pytest.approx(0.03, abs=1e-3) and z["index"] > 0.024
    assert y["middle"] == pytest.approx(-0.03, abs=1e-3) and z["middle"] > 0.024
    base = {"position": spec.hand.position, "rpy": spec.hand.rpy}
    clear = link_clearances(
        mounted_hand(spec), spec.hand.q, spec.object, base, fingers=spec.hand.fingers
    )
    assert min(clear.values()) > 6e-3, clear
