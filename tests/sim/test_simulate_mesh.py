"""grasp simulate with mesh objects: one MuJoCo geom per convex piece, so a fingertip can
press on a cavity's wall (MuJoCo collides each mesh geom as its convex hull)."""

import numpy as np
import pytest
import tomllib
import trimesh

from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import parse_problem
from grasp.sim import build_scene, simulate
from grasp.solvers import solve

mujoco = pytest.importorskip("mujoco", reason="grasp simulate needs the sim extra")

RING = """
[problem]
objective = "min_normal_force"
friction_safety_factor = 1.1

[fingertip]
shape = "hemisphere"
radius = 0.0076
material = "RTV 1701"
friction = 0.8
model = "power_law"

[object]
shape = "mesh"
file = "ring.obj"
mass = 0.05

[load]
gravity = [0.0, 0.0, -9.81]

[[contacts]]
name = "left"
point = [{x}, {y}, 0.0]
normal = [{nx}, {ny}, 0.0]

[[contacts]]
name = "right"
point = [{mx}, {my}, 0.0]
normal = [{mnx}, {mny}, 0.0]
"""

#: The contacts sit mid-facet on the 64-gon's inner wall (at a vertex line, the seam of two
#: facets and of two convex pieces, each tip gets a contact with each piece, and the bare
#: 10 % margin was then not enough in MuJoCo: 25 deg of roll, held with 50 %).
_A = np.pi / 64
_R = 0.02 * np.cos(_A)
TEXT = RING.format(
    x=-_R * np.cos(_A),
    y=-_R * np.sin(_A),
    nx=-np.cos(_A),
    ny=-np.sin(_A),
    mx=_R * np.cos(_A),
    my=_R * np.sin(_A),
    mnx=np.cos(_A),
    mny=np.sin(_A),
)


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    """Two tips inside a ring's hole push outward on its inner wall (inside its hull)."""
    tmp = tmp_path_factory.mktemp("ring")
    mesh = trimesh.creation.annulus(r_min=0.02, r_max=0.03, height=0.02, sections=64)
    mesh.export(tmp / "ring.obj", digits=12)
    spec = parse_problem(tomllib.loads(TEXT), tmp / "ring.toml")
    sol = solve(build_problem(spec))
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    return spec, sol


def test_scene_has_a_geom_and_pairs_per_convex_piece(ring):
    spec, sol = ring
    obj = spec.object
    assert not obj.is_convex
    n = len(obj.convex_pieces)
    assert n > 1
    model = mujoco.MjModel.from_xml_string(build_scene(obj, sol))
    assert model.ngeom == n + 2 and model.nmesh == n
    assert model.npair == 2 * n  # every tip against every piece
    # The pieces in MuJoCo lie on the mesh: every vertex within 0.5 mm of its surface.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        m = model.geom_dataid[g]
        v = model.mesh_vert[model.mesh_vertadr[m] : model.mesh_vertadr[m] + model.mesh_vertnum[m]]
        world = v @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        assert np.max(np.abs(obj.signed_distance(world))) < 5e-4


@pytest.mark.slow
def test_tips_inside_the_ring_hold_it_and_less_squeeze_drops_it(ring):
    spec, sol = ring
    held = simulate(spec.object, sol)
    assert held.held, held
    slipped = simulate(spec.object, sol, scale=0.7)
    assert not slipped.held and slipped.translation_mm > 10.0
