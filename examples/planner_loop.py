"""Re-solve many perturbed grasps quickly, reusing the conic program's structure.

A grasp planner scores hundreds of candidate grasps. Each candidate here is a 4-finger
grasp of a 300 g box whose contact points are jittered by up to 5 mm on the faces, under
gravity plus a random push. The contacts are soft fingers with the patch frozen at 5 N
("fixed_patch", convex, MuJoCo's condim 4 elliptic cone). So every candidate is one conic
program of the *same structure*, and only its numbers (grasp map, load) change.

`grasp.solvers.batch` builds the Clarabel solver once per structure and writes each
grasp's numbers into it (Clarabel's `update`) instead of rebuilding:

- `solve_batch(problems)`: a list of GraspProblems in, one checked Solution each out;
- `solve_contact_sets(template, points, frames, wrenches)`: arrays in, arrays out, with no
  per-grasp problem or Solution objects (still checked against the exact contact models).
  With the `engine` extra (numba) it runs a compiled interior-point method over the whole
  batch: the fastest path once its kernels are loaded. The first batched call of a process
  loads them from numba's cache (about 1.5 s; 10-40 s to compile them after an install),
  so at 200 grasps that first call is slower per grasp than solving one by one; the
  script times it apart from a second call, which is the engine's speed. Without numba
  it is one Clarabel program per grasp with value-only updates (the `engine` it prints).

The script checks all three against `grasp.solve` one by one and prints the timings.

Run:  python examples/planner_loop.py [N_CANDIDATES]     (default 200)
"""

import sys
import time

import numpy as np

import grasp
from grasp.geometry import contact_frame
from grasp.solvers.batch import solve_batch, solve_contact_sets

TIP = grasp.Hemisphere(radius=0.01, material="RTV 1701")
BOX = grasp.Box(size=(0.06, 0.08, 0.05), mass=0.3)  # m, kg
NOMINAL = [(-0.03, 0.02), (-0.03, -0.02), (0.03, 0.02), (0.03, -0.02)]  # (x, y) [m]


def candidate(rng: np.random.Generator) -> grasp.GraspProblem:
    """Two fingers on each x face of the box, jittered in y and z; a random push."""
    contacts = []
    for i, (x, y) in enumerate(NOMINAL):
        dy, dz = rng.uniform(-0.005, 0.005, 2)  # m
        contacts.append(
            grasp.Contact(
                f"f{i}",
                [x, y + dy, dz],
                contact_frame([-np.sign(x), 0.0, 0.0]),  # z into the box
                friction=0.6,
                model="fixed_patch",
                fingertip=TIP,
                patch_force=5.0,  # N: the patch (and its torsion arm) is frozen at this force
            )
        )
    push = np.concatenate([rng.normal(0.0, 0.5, 3), rng.normal(0.0, 0.005, 3)])  # N, N·m
    return grasp.GraspProblem(contacts, mass=BOX.mass, wrench=push, name="box candidate")


def main(n: int) -> int:
    rng = np.random.default_rng(0)
    problems = [candidate(rng) for _ in range(n)]

    t0 = time.perf_counter()
    one_by_one = [grasp.solve(p) for p in problems]  # build + solve every time
    t_single = time.perf_counter() - t0

    t0 = time.perf_counter()
    batch = solve_batch(problems)  # one prebuilt program, data updated per grasp
    t_batch = time.perf_counter() - t0

    # The same grasps as arrays: (n, k, 3) points, (n, k, 3, 3) frames, (n, 6) total loads.
    points = np.array([[c.point_world for c in p.contacts] for p in problems])
    frames = np.array([[c.frame_world for c in p.contacts] for p in problems])
    loads = np.array([p.external_wrenches[0] for p in problems])  # gravity included
    t0 = time.perf_counter()  # the first batched call of the process loads the kernels
    solve_contact_sets(problems[0], points, frames, loads)
    t_first = time.perf_counter() - t0
    t0 = time.perf_counter()  # the same call again: the engine's own speed
    arrays = solve_contact_sets(problems[0], points, frames, loads)
    t_arrays = time.perf_counter() - t0

    reference = np.array([s.objective for s in one_by_one])
    gap_batch = max(abs(s.objective - r) / r for s, r in zip(batch, reference, strict=True))
    gap_arrays = float(np.max(np.abs(arrays.objective - reference) / reference))
    statuses = [s.status for s in one_by_one]
    same = statuses == [s.status for s in batch] == list(arrays.status)
    best = int(np.argmin(reference))

    print(
        f"{n} candidate grasps: {statuses.count('optimal')} optimal, "
        f"{statuses.count('infeasible')} infeasible, {statuses.count('failed')} failed"
    )
    print(f"grasp.solve one by one: {1e3 * t_single / n:.3f} ms per grasp")
    print(f"solve_batch:            {1e3 * t_batch / n:.3f} ms per grasp")
    print(f"solve_contact_sets:     {1e3 * t_arrays / n:.3f} ms per grasp (engine {arrays.engine})")
    print(
        f"  its first call:       {1e3 * t_first / n:.3f} ms per grasp ("
        + (
            "includes loading the compiled kernels, once per process)"
            if arrays.engine == "batched"
            else "the same path; the compiled engine needs the engine extra, numba)"
        )
    )
    print(
        f"best candidate #{best}: total squeeze {reference[best]:.4f} N, normal forces "
        f"{np.array2string(one_by_one[best].normal_forces[0], precision=3)} N"
    )
    print(
        f"agreement: statuses {'match' if same else 'DIFFER'}, largest relative objective "
        f"gap {max(gap_batch, gap_arrays):.1e}"
    )
    return 0 if same and max(gap_batch, gap_arrays) < 1e-6 else 1


if __name__ == "__main__":
    raise SystemExit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 200))
