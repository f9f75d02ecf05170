"""A hemicylinder's simulated row of spheres against the solve's line contact.

The solve's hemicylinder wrench set is its 2a × 2b patch's (the ellipsoid, the tipping
limits and the contact wrench cone's coupling rows, theory §4-5); the row has no width and
pushes only sums of point forces along the line (``grasp.sim.scene.row_carries``). Where
the solved wrench is outside that set, MuJoCo's contact forces differ from the solve's, and
the grasp holds only if other forces balance the load.
"""

import numpy as np

from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import read_problem_file
from grasp.sim import SimOptions, simulate
from grasp.sim.scene import row_carries
from grasp.sim.simulate import _controller, build_scene, commanded_wrench
from grasp.solvers import solve

#: Two hemicylinders along y pinch a 100 g box across x, twisted 0.01 N·m about the vertical.
PINCH = """
[problem]
name = "pinch-hemicylinder-twist"
objective = "min_normal_force"
friction_safety_factor = 1.2

[fingertip]
shape = "hemicylinder"
radius = 0.0076
length = 0.02
material = "RTV 240"
friction = 0.8
model = "power_law"

[object]
shape = "box"
size = [0.04, 0.06, 0.04]
mass = 0.1

[load]
gravity = [0.0, 0.0, -9.81]
wrench = [0.0, 0.0, 0.0, 0.0, 0.0, 0.01]

[[contacts]]
name = "a"
point = [0.02, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]

[[contacts]]
name = "b"
point = [-0.02, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
"""


def test_a_twisted_pinch_inside_the_wrench_cone_is_pushed_by_the_row(tmp_path):
    import mujoco

    path = tmp_path / "pinch.toml"
    path.write_text(PINCH)
    spec = read_problem_file(path)
    sol = solve(build_problem(spec))
    assert sol.is_optimal()
    problem, W = sol.problem, sol.wrenches_local[0]
    n = SimOptions().segments
    # before the solvers had the contact wrench cone's coupling rows, the optimum carried
    # the twist by shifting each line's centre of pressure 0.68 b off the middle with its
    # tangential force across the line, a pair the row could not give (friction 2.08 at
    # one end); inside the cone the shift is 0.30 b and the row pushes the solved wrench
    for c, w in zip(problem.contacts, W, strict=True):
        assert c.wrench_model.tipping_ratio(w) < 0.5
        assert row_carries(c, w, n)
    result = simulate(spec.object, sol)
    assert not any("no pressure along the simulated line" in m for m in result.notes)
    assert result.held and result.translation_mm < 0.1, result
    # MuJoCo holds it with other forces: run the same schedule and read the spheres'
    # contact forces at 2 s; each line presses evenly and the twist is carried by
    # tangential forces along the lines (world y), opposite at the two contacts
    model = mujoco.MjModel.from_xml_string(build_scene(spec.object, sol))
    data = mujoco.MjData(model)
    control = _controller(problem, sol, 0, 1.0, model)
    body = model.body("object").id
    squeeze = commanded_wrench(problem, W)
    weight = np.concatenate([spec.object.mass * np.asarray(problem.gravity), np.zeros(3)])
    for step in range(2000):
        grow, ramp = min((step + 1) / 100, 1.0), min(max(step - 300, 0) / 500, 1.0)
        data.xfrc_applied[body] = (
            (1 - ramp) * grow * (-squeeze) + ramp * problem.external_wrenches[0] - weight
        )
        control(data, grow)
        mujoco.mj_step(model, data)
    normal = {0: [], 1: []}
    along = {0: 0.0, 1: 0.0}
    for k in range(data.ncon):
        contact = data.contact[k]
        (tip,) = {model.geom(contact.geom1).name, model.geom(contact.geom2).name} - {"object"}
        f = np.zeros(6)
        mujoco.mj_contactForce(model, data, k, f)
        world = contact.frame.reshape(3, 3).T @ f[:3]
        i = int(tip[3])
        normal[i].append(f[0])
        along[i] += world[1]
    for i in (0, 1):
        assert len(normal[i]) == n  # every sphere of the row touches
        spread = (max(normal[i]) - min(normal[i])) / np.mean(normal[i])
        assert spread < 0.05, normal[i]  # centre of pressure mid-line (the solve has it 0.30 b off)
    # the two lines' forces along y make the 0.01 N·m twist about z at x = ±0.02 m
    assert along[0] * along[1] < 0.0
    twist = 0.02 * abs(along[0]) + 0.02 * abs(along[1])
    assert abs(twist - 0.01) < 5e-4, twist
