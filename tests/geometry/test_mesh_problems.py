"""Meshes in whole problems: the same answers as the primitives, a mug held without a link
inside it, and bad mesh files as named problem-file errors with the CLI's exit code 2."""

from pathlib import Path

import numpy as np
import pytest
import tomllib
import trimesh

from grasp.cli import main
from grasp.errors import MeshError, ProblemFileError
from grasp.grasping.build import build_problem, load_problem, mounted_hand
from grasp.grasping.problem_file import parse_problem, read_problem_file
from grasp.hands.collision import CollisionChecker
from grasp.hands.hand import as_pose
from grasp.hands.placement import PENETRATION_TOLERANCE
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"


def _with_object(name, table, tmp_path, mesh=None):
    """Problem ``name`` with its [object] replaced (the mesh written next to the file)."""
    data = tomllib.loads((PROBLEMS / name).read_text(encoding="utf-8"))
    data["object"] = dict(table)
    path = tmp_path / name
    if mesh is not None:
        mesh.export(tmp_path / "object.obj", digits=12)
        data["object"]["file"] = "object.obj"
    return data, path


def _solve(data, path):
    sol = solve(build_problem(parse_problem(data, path)))
    assert sol.status == "optimal", sol.message
    assert sol.verify(1e-7).ok
    return sol


def _forces(sol):
    return np.array([c.normal_force for c in sol.cases[0].contacts])


def test_meshed_box_pinch_gives_the_boxs_forces(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    ref = solve(load_problem(PROBLEMS / "pinch-torsion-power-law.toml"))
    data, path = _with_object(
        "pinch-torsion-power-law.toml", {"shape": "mesh", "mass": 0.0}, tmp_path, box
    )
    sol = _solve(data, path)
    np.testing.assert_allclose(_forces(sol), _forces(ref), rtol=1e-6)


def test_meshed_cylinder_tripod_within_1_percent_of_the_cylinder(tmp_path):
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=512)
    ref = solve(load_problem(PROBLEMS / "tripod-hemicylinder.toml"))
    data, path = _with_object(
        "tripod-hemicylinder.toml", {"shape": "mesh", "mass": 0.2}, tmp_path, cyl
    )
    # The contacts' points are on the true cylinder, within 0.03 (1 - cos(pi/512)) = 0.6 um
    # of the 512-gon (the file allows 0.1 mm).
    sol = _solve(data, path)
    assert sol.objective == pytest.approx(ref.objective, rel=0.01)
    np.testing.assert_allclose(_forces(sol), _forces(ref), rtol=0.01)


@pytest.mark.slow
def test_meshed_sphere_in_the_allegro_hand_within_1_percent_of_the_sphere(tmp_path):
    """allegro-sphere at the primitive's placement, the ball a 5120-face icosphere."""
    spec = read_problem_file(PROBLEMS / "allegro-sphere.toml")
    ref_problem = build_problem(spec)
    ref = solve(ref_problem)
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.035)
    data, path = _with_object("allegro-sphere.toml", {"shape": "mesh", "mass": 0.1}, tmp_path, ball)
    data["hand"]["q"] = ref_problem.hand["q"]
    data["hand"]["position"] = ref_problem.hand["base_position"]
    data["hand"]["rpy"] = ref_problem.hand["base_rpy"]
    sol = _solve(data, path)
    assert sol.objective == pytest.approx(ref.objective, rel=0.01)
    # The mass properties came from the mesh: 0.1 kg, inertia that of the ball within 1 %.
    obj = parse_problem(data, path).object
    assert np.allclose(obj.inertia, 0.4 * 0.1 * 0.035**2 * np.eye(3), rtol=0.01, atol=1e-12)


def _box_samples(half, n=7):
    """Points on the surface of a box of half sides ``half`` (a grid on each face)."""
    t = np.linspace(-1.0, 1.0, n)
    u, v = np.meshgrid(t, t)
    u, v = u.ravel(), v.ravel()
    pts = []
    for k in range(3):
        i, j = [a for a in range(3) if a != k]
        for s in (-1.0, 1.0):
            p = np.zeros((u.size, 3))
            p[:, k], p[:, i], p[:, j] = s, u, v
            pts.append(p * half)
    return np.concatenate(pts)


def _sphere_samples(r, n=200):
    d = np.random.default_rng(0).normal(size=(n, 3))
    return r * d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.slow
def test_mug_placement_puts_no_link_inside_the_mug():
    """Every link's collision surface, sampled, lies outside the mug's triangles (its exact
    signed distance), and no closer than the convex pieces the placement used say."""
    import coal

    spec = read_problem_file(PROBLEMS / "allegro-mug-mesh.toml")
    problem = build_problem(spec)
    mug = spec.object
    assert not mug.is_convex and len(mug.convex_pieces) > 1
    hand = mounted_hand(spec)
    base = as_pose((problem.hand["base_position"], problem.hand["base_rpy"]))
    checker = CollisionChecker(hand, mug, base, spec.hand.fingers)
    hand.forward(np.array(problem.hand["q"]))
    piece_d = checker.distances()
    worst = np.inf
    for shape, d_pieces in zip(checker.shapes, piece_d, strict=True):
        g = shape.geometry
        if isinstance(g, coal.Box):
            local = _box_samples(np.asarray(g.halfSide))
        elif isinstance(g, coal.Sphere):
            local = _sphere_samples(g.radius)
        else:  # pragma: no cover - the Allegro's links are boxes, its tips spheres
            pytest.fail(f"unexpected link geometry {type(g).__name__}")
        pose = base * hand.data.oMi[shape.joint_id] * shape.placement
        world = local @ pose.rotation.T + pose.translation
        sd = float(np.min(mug.signed_distance(world)))
        # The pieces contain the solid: the true distance is at least theirs.
        # (To 10 um: coal's GJK tolerance, and the cached pieces' coordinates.)
        assert sd >= d_pieces - 1e-5, (shape.link, sd, d_pieces)
        worst = min(worst, sd)
    assert worst >= -PENETRATION_TOLERANCE
    assert max(abs(g) for g in problem.hand["gaps"]) <= 1e-4  # the tips touch the mug
    sol = solve(problem)
    assert sol.status == "optimal" and sol.verify(1e-7).ok


# --- bad files through a problem file and the CLI ---------------------------------------

PINCH = """
[fingertip]
shape = "hemisphere"
radius = 0.0076
material = "RTV 23"
friction = 1.0
model = "power_law"

[object]
shape = "mesh"
file = "{file}"
{mass}

[load]
wrench = [0.0, 0.0, 0.0, 0.02, 0.0, 0.0]

[[contacts]]
name = "left"
point = [-0.025, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]

[[contacts]]
name = "right"
point = [0.025, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
"""


def _bad_files(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    files = {}
    (tmp_path / "empty.obj").write_bytes(b"")
    files["empty"] = "empty.obj"
    (tmp_path / "garbage.ply").write_bytes(b"ply\nnot a mesh\x00\x01")
    files["unreadable"] = "garbage.ply"
    trimesh.Trimesh(box.vertices, box.faces[1:], process=False).export(tmp_path / "holed.obj")
    files["watertight"] = "holed.obj"
    trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False).export(tmp_path / "inv.obj")
    files["winding"] = "inv.obj"
    # A degenerate face on a duplicate vertex that trimesh's loader keeps (no merging of
    # vertices that far apart): a sliver of three collinear vertices.
    v = np.vstack([box.vertices, [[0.025, 0.0, 0.025], [0.025, 0.0, 0.0249999999]]])
    f = np.vstack([box.faces, [[8, 9, 0]]])
    _write_obj(tmp_path / "sliver.obj", v, f)
    files["degenerate"] = "sliver.obj"
    trimesh.creation.box((50.0, 50.0, 50.0)).export(tmp_path / "mm.stl")
    files["units"] = "mm.stl"
    return files


def _write_obj(path, v, f):
    lines = [f"v {x:.12g} {y:.12g} {z:.12g}" for x, y, z in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_each_bad_mesh_file_is_a_named_error_and_exit_code_2(tmp_path, capsys):
    for check, name in _bad_files(tmp_path).items():
        text = PINCH.format(file=name, mass="mass = 0.1")
        path = tmp_path / f"bad-{check}.toml"
        path.write_text(text, encoding="utf-8")
        with pytest.raises(ProblemFileError) as info:
            read_problem_file(path)
        assert info.value.key == "object.file", check
        cause = info.value
        while cause is not None and not isinstance(cause, MeshError):
            cause = cause.__cause__
        assert cause is not None and cause.check == check, (check, str(info.value))
        assert name in str(info.value)
        capsys.readouterr()
        assert main(["solve", str(path)]) == 2, check
        err = capsys.readouterr().err
        assert f"mesh {check}" in err and name in err, (check, err)


@pytest.mark.parametrize(
    ("mass", "words"),
    [("mass = 0.1\ndensity = 1000.0", "both given"), ("", "neither given")],
    ids=["both", "neither"],
)
def test_mass_and_density_both_or_neither_is_a_named_error_and_exit_code_2(
    tmp_path, capsys, mass, words
):
    trimesh.creation.box((0.05, 0.05, 0.05)).export(tmp_path / "box.obj")
    path = tmp_path / "p.toml"
    path.write_text(PINCH.format(file="box.obj", mass=mass), encoding="utf-8")
    with pytest.raises(ProblemFileError, match=words) as info:
        read_problem_file(path)
    assert info.value.key == "object.mass"
    assert main(["solve", str(path)]) == 2
    assert words in capsys.readouterr().err


STUDY = """
[study]
name = "mesh-study"

[design]
shapes = ["hemisphere"]
materials = ["RTV 1701"]
friction = [0.8]
radius = [0.012]

[[tasks]]
name = "stone-inline"
object = {{shape = "mesh", file = "stone.obj", density = 2600.0}}
load = {{gravity = [0.0, 0.0, -9.81]}}
hand = {{name = "allegro_right", fingers = ["thumb", "index", "middle"]}}

[[tasks]]
problem = "{problem}"
"""


def test_study_hand_tasks_find_their_mesh_from_another_folder(tmp_path, monkeypatch):
    """A hand task's tables are parsed again in each design's solve, away from the study
    file: a relative mesh path is made absolute when the study is read."""
    import shutil

    from grasp.design.study import read_study
    from grasp.geometry import MeshObject

    folder = tmp_path / "study"
    folder.mkdir()
    shutil.copy(PROBLEMS / "meshes" / "stone.obj", folder / "stone.obj")
    path = folder / "study.toml"
    path.write_text(
        STUDY.format(problem=(PROBLEMS / "allegro-mug-mesh.toml").as_posix()), encoding="utf-8"
    )
    study = read_study(path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    objects = [t.hand.spec().object for t in study.tasks]
    assert [type(o) for o in objects] == [MeshObject, MeshObject]
    stone = MeshObject.from_file(PROBLEMS / "meshes" / "stone.obj", density=2600.0)
    assert objects[0].mass == pytest.approx(stone.mass, rel=1e-12)
    assert objects[1].mass == pytest.approx(0.25)
