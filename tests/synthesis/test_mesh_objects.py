"""grasp.synthesize on mesh objects: the search, the written problem files, the round trip.

The last test searches the bundled stone (problems/meshes/stone.obj) with the Allegro hand
and checks its grasps with the library's independent checks.

The mesh is a 50 mm cube written by trimesh in millimetres (read with ``scale = 0.001``),
so the search on it can be compared with the primitive :class:`~grasp.geometry.Box` of the
same size: the two give the same surface queries (flat faces, sharp edges), so the same
starts must end at the same grasps. The load is the closed-form shake of
tests/synthesis/test_synthesis.py (±1 N along z, no gravity, μ = 0.8): the best grasp
squeezes along z through the centre, Σ f_z = 2 F.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import grasp
from grasp._tomlfile import tomllib
from grasp.cli import main
from grasp.errors import ValidationError
from grasp.geometry import Box
from grasp.geometry.mesh import MeshObject
from grasp.grasping.build import mounted_hand
from grasp.grasping.problem_file import parse_problem, read_problem_file
from grasp.hands.collision import link_clearances, self_clearances
from grasp.synthesis import inputs

trimesh = pytest.importorskip("trimesh")  # the mesh extra; installed in CI (test extra)

F = 1.0  # [N]
SIZE = 0.05  # [m] cube edge
DENSITY = 400.0  # [kg/m³]: 50 g
LOADS = {"gravity": [0.0, 0.0, 0.0], "wrenches": [[0, 0, F, 0, 0, 0], [0, 0, -F, 0, 0, 0]]}
TIP = {
    "shape": "hemisphere",
    "radius": 0.0076,
    "material": "RTV 1701",
    "friction": 0.8,
    "model": "power_law",
}

PROBLEM = """\
[problem]
name = "gripper-shake-mesh"
objective = "min_normal_force"

[fingertip]
shape = "hemisphere"
radius = 0.0076
material = "RTV 1701"
friction = 0.8
model = "power_law"

[object]
shape = "mesh"
file = "meshes/cube.obj"
units = "mm"
density = 400.0

[load]
gravity = [0.0, 0.0, 0.0]
wrenches = [[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]]

[hand]
name = "parallel_gripper"
fingers = ["left", "right"]
"""


@pytest.fixture
def cube_file(tmp_path):
    folder = tmp_path / "meshes"
    folder.mkdir()
    path = folder / "cube.obj"
    trimesh.creation.box(extents=(1e3 * SIZE,) * 3).export(path)  # millimetres
    return path


def _synth(obj, starts=8):
    return grasp.synthesize(
        "parallel_gripper", obj, ("left", "right"), LOADS, fingertip=TIP, n_grasps=2,
        starts=starts, max_iter=60,
    )  # fmt: skip


@pytest.mark.slow
def test_a_mesh_cube_gives_the_grasps_of_the_primitive_box_and_its_files_round_trip(
    cube_file, tmp_path, monkeypatch, capsys
):
    mesh = MeshObject.from_file(cube_file, density=DENSITY, scale=1e-3)
    assert mesh.volume == pytest.approx(SIZE**3, rel=1e-12)
    on_mesh = _synth(mesh)
    on_box = _synth(Box(size=(SIZE,) * 3, mass=mesh.mass))
    assert on_mesh.found and len(on_mesh) == len(on_box)
    for a, b in zip(on_mesh, on_box, strict=True):
        assert a.objective == pytest.approx(b.objective, rel=1e-6)
        np.testing.assert_allclose(a.points, b.points, atol=1e-6)
    best = on_mesh.best
    assert best.objective == pytest.approx(2.0 * F, rel=1e-3)  # the closed form
    np.testing.assert_allclose(np.abs(best.frames[:, 2, 2]), 1.0, atol=1e-6)  # normals ±z

    # to_problem(): the [object] table names the file (absolute), its factor and mass
    table = tomllib.loads(best.to_toml())["object"]
    assert table["shape"] == "mesh" and table["scale"] == 1e-3
    assert table["mass"] == pytest.approx(DENSITY * SIZE**3, rel=1e-12)
    again = grasp.solve(best.to_problem())
    assert again.objective == pytest.approx(best.objective, rel=1e-9)

    # write(): the file relative to the problem file; solved from another folder
    out = tmp_path / "grasps"
    out.mkdir()
    path = best.write(out / "best.toml")
    assert tomllib.loads(path.read_text())["object"]["file"] == "../meshes/cube.obj"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = read_problem_file(path)
    assert isinstance(spec.object, MeshObject)
    np.testing.assert_allclose(spec.object.vertices, mesh.vertices, rtol=0, atol=0)
    assert main(["solve", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["objective"] == pytest.approx(best.objective, rel=1e-9)


@pytest.mark.slow
def test_grasp_synthesize_reads_and_writes_a_mesh_relative_to_the_problem_files(
    cube_file, tmp_path, monkeypatch, capsys
):
    problem = tmp_path / "shake-mesh.toml"
    problem.write_text(PROBLEM, encoding="utf-8")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the mesh is found from the problem file, not the cwd
    out = tmp_path / "run" / "out"
    args = ["synthesize", str(problem), "--n", "2", "--starts", "8", "--out", str(out)]
    assert main(args) == 0
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grasps"][0]["objective"] == pytest.approx(2.0 * F, rel=1e-3)
    for g in summary["grasps"]:
        written = tomllib.loads((out / g["file"]).read_text())
        assert written["object"]["file"] == "../../meshes/cube.obj"
        # the problem's own [object] otherwise (units, density), only the file re-based
        assert written["object"]["units"] == "mm" and written["object"]["density"] == DENSITY
        assert main(["solve", str(out / g["file"]), "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["status"] == "optimal"
        assert d["objective"] == pytest.approx(g["objective"], rel=1e-9)


def test_a_mesh_without_a_file_is_a_named_error_and_a_file_mesh_reads_back(cube_file):
    mesh = MeshObject.from_file(cube_file, mass=0.05, scale=1e-3, position=(0.0, 0.01, 0.02))
    from_arrays = MeshObject(np.array(mesh.vertices), np.array(mesh.faces), mass=0.05)
    with pytest.raises(ValidationError, match="from_file"):
        inputs.object_table(from_arrays)
    tables = inputs.tables_from_arguments(
        "parallel_gripper", mesh, ("left", "right"), LOADS, TIP, 0.0076
    )
    back = inputs.check_tables(tables).object
    assert isinstance(back, MeshObject) and back.mass == mesh.mass
    np.testing.assert_allclose(back.vertices, mesh.vertices, rtol=0, atol=0)
    np.testing.assert_allclose(back.origin_world, mesh.origin_world, rtol=0, atol=0)


def test_allegro_grasps_of_the_bundled_stone_pass_the_independent_checks(tmp_path, capsys):
    stone_file = Path(__file__).resolve().parents[2] / "problems" / "meshes" / "stone.obj"
    stone = MeshObject.from_file(stone_file, density=2600.0)
    tip = dict(TIP, radius=0.012)
    loads = {"gravity": [0.0, 0.0, -9.81], "wrench": [0.0, 0.0, 0.0, 0.0, 0.0, 0.005]}
    gs = grasp.synthesize(
        "allegro_right", stone, ("thumb", "index", "middle"), loads, fingertip=tip,
        n_grasps=2, starts=4, max_iter=30,
    )  # fmt: skip
    assert gs.found, gs.reasons
    for g in gs:
        spec = parse_problem(tomllib.loads(g.to_toml()))
        hand = mounted_hand(spec)
        # the library's own checks, on the mesh's collision pieces: links off the stone,
        # no self contact, joints within limits, the tips on the surface
        links = link_clearances(hand, g.q, stone, g.base_pose, fingers=g.fingers)
        assert min(links.values()) >= -1e-6
        assert min(self_clearances(hand, g.q).values()) >= -1e-6
        assert hand.within_limits(g.q, tol=0.0)
        np.testing.assert_allclose(stone.signed_distance(g.points), 0.0, atol=1e-6)
        path = g.write(tmp_path / f"stone-{g.rank}.toml")
        assert main(["solve", str(path), "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["status"] == "optimal"
        assert d["objective"] == pytest.approx(g.objective, rel=1e-9)
