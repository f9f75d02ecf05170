"""Where should the fingers go? Synthesise the grasps that need the least grip force.

An Allegro right hand (thumb, index, middle; RTV 1701 hemispheres, R = 12 mm, μ = 0.8)
holds a 70 mm, 100 g ball against its weight and a 20 mN·m twist about the grasp axis of
today's placement. Two routes on the same loads:

- today's: ``place_fingertips`` from the default pre-shape and base pose, then
  ``grasp.solve``: one reachable grasp, not chosen for the force it needs;
- ``grasp.synthesize``: starts around the ball, each improved by projected-gradient steps
  on the base pose and the joints with the exact soft-contact objective, every grasp kept
  verified by ``grasp.solve`` on its own problem file and checked to be a local optimum.

The best synthesised grasp is written as a problem file and solved again, as
``grasp solve`` would.

Run:  python examples/synthesize_grasps.py [OUT.toml [STARTS]]   (best_grasp.toml, 8)
"""

import sys

import numpy as np

import grasp
from grasp.grasping.build import load_problem
from grasp.grasping.problem_file import parse_problem
from grasp.synthesis.inputs import tables_from_arguments

OUT = sys.argv[1] if len(sys.argv) > 1 else "best_grasp.toml"
STARTS = int(sys.argv[2]) if len(sys.argv) > 2 else 8
FINGERS = ("thumb", "index", "middle")
TIP = {"shape": "hemisphere", "radius": 0.012, "material": "RTV 1701", "friction": 0.8}
ball = grasp.Sphere(radius=0.035, mass=0.1)

# today's route: the problem-file tables without q place the tips (place_fingertips)
tables = tables_from_arguments("allegro_right", ball, FINGERS, None, TIP, 0.012)
placed = grasp.build_problem(parse_problem(tables))
P = np.array([c.point_world for c in placed.contacts])
axis = P[1:].mean(axis=0) - P[0]
axis /= np.linalg.norm(axis)
loads = {"gravity": [0.0, 0.0, -9.81], "wrench": [0.0, 0.0, 0.0, *(0.02 * axis)]}
tables = tables_from_arguments("allegro_right", ball, FINGERS, loads, TIP, 0.012)
today = grasp.solve(grasp.build_problem(parse_problem(tables)))
print(f"place_fingertips + solve: {today.status}, sum of normal forces {today.objective:.4f} N")

gs = grasp.synthesize("allegro_right", ball, FINGERS, loads, fingertip=TIP, starts=STARTS)
print(f"synthesize: {len(gs)} distinct verified grasps from {gs.starts} starts")
for g in gs:
    fz = ", ".join(f"{f:.3f}" for f in g.solution.normal_forces[0])
    print(
        f"  rank {g.rank}: {g.objective:.4f} N (f_z {fz} N), {g.start_class}, "
        f"local optimum {g.optimality.local_optimum}, link clearance "
        f"{1e3 * g.link_clearance:.2f} mm"
    )
for klass, counts in gs.outcomes.items():
    words = (f"{k} {w}s" if w == "grasp" and k != 1 else f"{k} {w}" for w, k in counts.items() if k)
    print(f"  starts {klass}: " + ", ".join(words))
best = gs.best
print(f"best / today's force: {best.objective / today.objective:.3f}")

best.write(OUT)
again = grasp.solve(load_problem(OUT))
rel = abs(again.objective - best.objective) / best.objective
print(f"wrote {OUT}; grasp.solve of it: {again.status}, {again.objective:.6f} N")
print(f"same grasp from the file: relative difference {rel:.1e}")
