"""Mesh objects: query time per face count, and placement/solve on a mesh against the primitive.

(a) Closest-point queries (``MeshObject`` through coal's BVH, the backend the library uses)
on icospheres of 320 to 81 920 faces and a 10 000-face torus (non-convex): per point in a
batch of 2000 points near the surface, and per call of one point (what placement does),
as medians of ``--rounds`` rounds, both wall-clock and process CPU time (on a shared
machine the CPU time is the steadier number). With ``--trimesh`` also trimesh's
``proximity.closest_point`` on the torus (the alternative backend). Target (issue 22):
at most 20 us per closest point on a 10 k-face mesh.

(b) allegro-sphere (the bundled default problem) with its 70 mm ball as the primitive
sphere and as a 5120-face icosphere: fingertip placement (``place_fingertips``) and the
problem's build at the placed configuration (contact kinematics on the object) and the
grip-force solve (15 of each per round: milliseconds each), alternating primitive and mesh in each
round; medians and the mesh/primitive ratios, and the objective of the mesh at the
sphere's placement.

    python benchmarks/mesh.py [--rounds 5] [--placements 3] [--trimesh] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from grasp.geometry import MeshObject, Sphere  # noqa: E402

TARGET_US = 20.0


def _near(obj: MeshObject, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return obj.surface_point(rng.normal(size=(n, 3))) + rng.normal(size=(n, 3)) * 0.005


def _clock(fn, rounds: int) -> tuple[float, float]:
    """Medians of (wall, CPU) seconds of ``fn()`` over ``rounds`` calls."""
    wall, cpu = [], []
    for _ in range(rounds):
        w, c = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return statistics.median(wall), statistics.median(cpu)


def queries(rounds: int, with_trimesh: bool) -> list[dict]:
    meshes = [
        (f"icosphere {4**s * 20} faces", trimesh.creation.icosphere(subdivisions=s, radius=0.035))
        for s in (2, 3, 4, 5, 6)
    ]
    torus = trimesh.creation.torus(
        major_radius=0.03, minor_radius=0.01, major_sections=100, minor_sections=50
    )
    meshes.insert(3, ("torus 10000 faces", torus))
    rows = []
    print(
        f"{'mesh':<24} {'faces':>6} {'batch wall':>11} {'batch CPU':>10} {'1-pt wall':>10} "
        f"{'1-pt CPU':>9}   [us per point]"
    )
    for name, m in meshes:
        obj = MeshObject(m.vertices, m.faces, mass=0.1)
        q = obj._query
        pts = _near(obj, 2000)
        q._closest(pts[:4])  # builds the tree
        batch = _clock(lambda q=q, pts=pts: q._closest(pts), rounds)
        single = _clock(lambda q=q, pts=pts: [q._closest(p[None]) for p in pts[:200]], rounds)
        row = {
            "mesh": name,
            "faces": len(m.faces),
            "batch_wall_us": batch[0] / len(pts) * 1e6,
            "batch_cpu_us": batch[1] / len(pts) * 1e6,
            "single_wall_us": single[0] / 200 * 1e6,
            "single_cpu_us": single[1] / 200 * 1e6,
        }
        rows.append(row)
        print(
            f"{name:<24} {row['faces']:>6} {row['batch_wall_us']:>11.1f} "
            f"{row['batch_cpu_us']:>10.1f} {row['single_wall_us']:>10.1f} "
            f"{row['single_cpu_us']:>9.1f}"
        )
        if with_trimesh and name.startswith("torus"):
            sub = pts[:300] + obj.file_com
            trimesh.proximity.closest_point(m, sub[:4])
            w, c = _clock(lambda m=m, sub=sub: trimesh.proximity.closest_point(m, sub), 1)
            row["trimesh_wall_us"], row["trimesh_cpu_us"] = w / 300 * 1e6, c / 300 * 1e6
            print(
                f"{'  trimesh.proximity':<24} {'':>6} {row['trimesh_wall_us']:>11.1f} "
                f"{row['trimesh_cpu_us']:>10.1f}"
            )
    ten_k = next(r for r in rows if r["faces"] == 10000)
    ok = "ok" if ten_k["batch_cpu_us"] <= TARGET_US else "MISS"
    print(
        f"target: closest point <= {TARGET_US:g} us on 10 k faces: "
        f"{ten_k['batch_cpu_us']:.1f} us CPU ({ok}), {ten_k['batch_wall_us']:.1f} us wall"
    )
    return rows


def placement(rounds: int) -> dict:
    import dataclasses

    import pinocchio as pin

    from grasp.grasping.build import build_problem, mounted_hand
    from grasp.grasping.problem_file import read_problem_file
    from grasp.hands.placement import default_base_pose, place_fingertips
    from grasp.solvers import solve

    spec = read_problem_file(ROOT / "problems" / "allegro-sphere.toml")
    ball = trimesh.creation.icosphere(subdivisions=4, radius=0.035)
    objects = {
        "sphere": Sphere(0.035, mass=0.1),
        "mesh": MeshObject(ball.vertices, ball.faces, mass=0.1),
    }
    hand = mounted_hand(spec)
    fingers = spec.hand.fingers
    times: dict[str, dict[str, list[float]]] = {
        k: {"place": [], "build": [], "solve": []} for k in objects
    }

    def problem_at(obj, q, base):
        hs = dataclasses.replace(
            spec.hand,
            q=np.asarray(q),
            position=np.asarray(base.translation),
            rpy=np.asarray(pin.rpy.matrixToRpy(base.rotation)),
        )
        return dataclasses.replace(spec, object=obj, hand=hs)

    placed = {}
    for name, obj in objects.items():  # warm-up: trees, caches, imports, the first solve
        base = default_base_pose(hand, obj)
        placed[name] = (place_fingertips(hand, obj, fingers, base_pose=base), base)
        solve(build_problem(problem_at(obj, *placed[name])))
    for _ in range(rounds):
        for name, obj in objects.items():
            base = default_base_pose(hand, obj)
            t = time.perf_counter()
            place_fingertips(hand, obj, fingers, base_pose=base)
            times[name]["place"].append(time.perf_counter() - t)
            for _ in range(15):  # contact kinematics at the placed q: milliseconds too
                t = time.perf_counter()
                problem = build_problem(problem_at(obj, *placed[name]))
                times[name]["build"].append(time.perf_counter() - t)
            for _ in range(15):  # a solve is milliseconds: many per round
                t = time.perf_counter()
                solve(problem)
                times[name]["solve"].append(time.perf_counter() - t)
    answers = {
        name: solve(build_problem(problem_at(obj, *placed[name]))).objective
        for name, obj in objects.items()
    }
    # The mesh at the sphere's own placement: the same grasp on the two objects.
    same = solve(build_problem(problem_at(objects["mesh"], *placed["sphere"]))).objective
    out: dict = {"answers": answers, "mesh_at_sphere_placement": same}
    print(f"\n{'allegro-sphere':<22} {'sphere [s]':>11} {'mesh [s]':>10} {'ratio':>7}")
    for step, label in (
        ("place", "place_fingertips"),
        ("build", "build at placed q (15)"),
        ("solve", "solve"),
    ):
        a = statistics.median(times["sphere"][step])
        b = statistics.median(times["mesh"][step])
        out[step] = {"sphere_s": a, "mesh_s": b, "ratio": b / a}
        print(f"{label:<22} {a:>11.4f} {b:>10.4f} {b / a:>7.2f}")
    rel = answers["mesh"] / answers["sphere"] - 1.0
    print(
        f"objective: sphere {answers['sphere']:.5f}, mesh {answers['mesh']:.5f} ({rel:+.2%}, "
        f"its own placement), mesh at the sphere's placement {same:.5f} "
        f"({same / answers['sphere'] - 1.0:+.2%})"
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="rounds of each query timing")
    ap.add_argument("--placements", type=int, default=3, help="rounds of (b)")
    ap.add_argument("--trimesh", action="store_true", help="also time trimesh.proximity")
    ap.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    args = ap.parse_args()
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average {load:.1f}, {os.cpu_count()} cores\n")
    result = {"load_average": load, "queries": queries(args.rounds, args.trimesh)}
    if args.placements > 0:
        result["allegro_sphere"] = placement(args.placements)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(result, fh, indent=2)


if __name__ == "__main__":
    main()
