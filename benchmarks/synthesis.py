"""Path (j) of benchmarks/run.py: grasp synthesis against place_fingertips + solve.

    python benchmarks/synthesis.py [--json FILE] [--starts 8] [--n 8] [--quick]
                                   [--hands allegro3,allegro4,gripper] [--skip-hard]
    python benchmarks/synthesis.py --workers W [--quick] [--hands ...] [--json FILE]
    python benchmarks/synthesis.py --speed-against REV [--rounds 4] [--quick]
                                   [--hands allegro3,allegro4] [--json FILE]

Benchmark object set (RTV 1701 hemispheres, μ = 0.8, 100 g objects): a 70 mm ball, a
60 mm × 100 mm cylinder (axis z) and a 50 mm cube; hands (:data:`HANDS`): the Allegro right
hand with 3 fingers (thumb, index, middle) and 4 (and ring), R = 12 mm tips, and the
built-in parallel gripper, R = 7.6 mm; loads: the weight alone, and the weight with a
torsional moment (0.02 N·m for the Allegro, 0.002 N·m for the gripper) about the grasp axis
of today's route (the thumb-to-fingers direction of the place_fingertips grasp).

Per case, in this process and on the same tables:

- ``synthesis``: :func:`grasp.synthesize` (``--starts`` starts, at most ``--n`` grasps):
  verified distinct grasps per second of its wall time, and the best grasp's Σ f_z;
- ``place_and_solve``: today's route, the same tables without the search
  (:func:`grasp.load_problem` places the tips with ``place_fingertips``, then
  :func:`grasp.solve`): grasps per second (1 / its time, 0 when it finds none) and Σ f_z;
  ``force_ratio`` = best synthesised Σ f_z / the place_fingertips grasp's;
- ``hard``: the same search with point contacts (hard fingers: no torsion, no patch), its
  grasps then solved with the soft model: the best of them (``hard_then_soft``) beside the
  soft search's best (``soft_vs_hard`` = soft best / hard-chosen best, both soft-solved).

``--workers W`` (:func:`parallel`) times only the searches of every case, one case after
another in this process against the same cases as jobs of ``W`` spawned processes
(``grasp._parallel``, what ``grasp synthesize --workers`` uses), the pool's start-up
included: the dataset throughput of the machine.

``--speed-against REV`` (:func:`speed`) times only the search, this tree against revision
REV, each case in fresh processes alternating between the two versions.

Timings are wall-clock on a shared machine; nothing is asserted.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np

from grasp.geometry import Box, Cylinder, Sphere
from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import parse_problem
from grasp.solvers import solve
from grasp.synthesis import inputs, synthesize_tables

#: Hand, fingers, tip radius [m] and torsional moment [N·m] of each hand case.
HANDS = {
    "allegro3": ("allegro_right", ("thumb", "index", "middle"), 0.012, 0.02),
    "allegro4": ("allegro_right", ("thumb", "index", "middle", "ring"), 0.012, 0.02),
    "gripper": ("parallel_gripper", ("left", "right"), 0.0076, 0.002),
}
OBJECTS = {
    "sphere": Sphere(radius=0.035, mass=0.1),
    "cylinder": Cylinder(radius=0.03, height=0.1, mass=0.1),
    "box": Box(size=(0.05, 0.05, 0.05), mass=0.1),
}
TIP = {
    "shape": "hemisphere",
    "radius": 0.012,
    "material": "RTV 1701",
    "friction": 0.8,
    "model": "power_law",
}


def _tables(hand, obj, wrench=None, model="power_law"):
    name, fingers, radius, _ = HANDS[hand]
    loads = {"gravity": [0.0, 0.0, -9.81]}
    if wrench is not None:
        loads["wrench"] = list(wrench)
    tip = dict(TIP, model=model, radius=radius)
    return inputs.tables_from_arguments(name, obj, fingers, loads, tip, radius)


def place_and_solve(tables):
    """Today's route on synthesis tables: (seconds, solution or None, problem or None)."""
    t0 = time.perf_counter()
    try:
        problem = build_problem(parse_problem(copy.deepcopy(tables)))
        sol = solve(problem)
    except Exception as exn:  # noqa: BLE001 - a failed placement is a result here
        return time.perf_counter() - t0, None, str(exn).splitlines()[0]
    return time.perf_counter() - t0, sol, problem


def grasp_axis(problem) -> np.ndarray:
    """Unit thumb-to-fingers direction of a placed problem (contact 0 is the thumb)."""
    P = np.array([c.point_world for c in problem.contacts])
    d = P[1:].mean(axis=0) - P[0]
    return d / np.linalg.norm(d)


def _soft_objective(g) -> float:
    """Σ f_z of a grasp's own tables solved with the soft (power-law) model."""
    t = copy.deepcopy(dict(g.tables))
    t["fingertip"] = dict(t["fingertip"], model="power_law")
    sol = solve(build_problem(parse_problem(t)))
    return float(sol.objective) if sol.status == "optimal" else float("inf")


def run_case(obj_name, hand, torsional, starts, n, hard=True) -> dict:
    obj, torsion = OBJECTS[obj_name], HANDS[hand][3]
    wrench, error = _case_wrench(obj_name, hand, torsional)
    if error is not None:
        return {"object": obj_name, "hand": hand, "torsion": True, "error": error}
    tables = _tables(hand, obj, wrench)
    t_place, sol, prob = place_and_solve(tables)
    placed_ok = sol is not None and sol.status == "optimal"
    gs = synthesize_tables(tables, n_grasps=n, starts=starts)
    out = {
        "object": obj_name,
        "hand": hand,
        "torsion": bool(torsional),
        "torsion_Nm": torsion if torsional else 0.0,
        "starts": gs.starts,
        "synthesis_grasps": len(gs),
        "synthesis_s": gs.seconds,
        "synthesis_grasps_per_s": len(gs) / gs.seconds,
        "synthesis_local_optima": sum(g.optimality.local_optimum for g in gs),
        "synthesis_best_N": gs.best.objective if gs.found else None,
        "synthesis_outcomes": gs.outcomes,
        "place_and_solve_s": t_place,
        "place_and_solve_grasps_per_s": (1.0 / t_place) if placed_ok else 0.0,
        "place_and_solve_N": float(sol.objective) if placed_ok else None,
        "place_and_solve_status": sol.status if sol is not None else f"no placement: {prob}",
    }
    if gs.found and placed_ok:
        out["force_ratio"] = gs.best.objective / float(sol.objective)
    if hard:
        hs = synthesize_tables(_tables(hand, obj, wrench, "point"), n_grasps=n, starts=starts)
        soft_of_hard = [_soft_objective(g) for g in hs]
        out["hard_grasps"] = len(hs)
        out["hard_outcomes"] = hs.outcomes
        out["hard_best_point_N"] = hs.best.objective if hs.found else None
        out["hard_then_soft_N"] = min(soft_of_hard) if soft_of_hard else None
        if gs.found and soft_of_hard and np.isfinite(min(soft_of_hard)):
            out["soft_vs_hard"] = gs.best.objective / min(soft_of_hard)
    return out


def bench_j(starts=8, n=8, objects=tuple(OBJECTS), hands=tuple(HANDS), hard=True, log=print):
    """Every case of the object set (module docstring); a list of records."""
    rows = []
    for obj_name in objects:
        for hand in hands:
            for torsional in (False, True):
                r = run_case(obj_name, hand, torsional, starts, n, hard)
                rows.append(r)
                log(_line(r))
    return rows


def summary(rows) -> dict:
    """(j)'s totals: verified grasps per second of each route over every case."""
    ok = [r for r in rows if "error" not in r]
    syn_g = sum(r["synthesis_grasps"] for r in ok)
    syn_s = sum(r["synthesis_s"] for r in ok)
    pl_g = sum(r["place_and_solve_N"] is not None for r in ok)
    pl_s = sum(r["place_and_solve_s"] for r in ok)
    tors = [r["force_ratio"] for r in ok if r["torsion"] and "force_ratio" in r]
    return {
        "path": "j_synthesis",
        "cases": len(rows),
        "synthesis_grasps": syn_g,
        "synthesis_grasps_per_s": syn_g / syn_s if syn_s else 0.0,
        "place_and_solve_grasps_per_s": pl_g / pl_s if pl_s else 0.0,
        "torsional_force_ratio_max": max(tors) if tors else None,
        "torsional_force_ratio_median": float(np.median(tors)) if tors else None,
    }


def _f(v, fmt=".4g"):
    return "-" if v is None else format(v, fmt)


def _line(r) -> str:
    if "error" in r:
        return f"{r['object']:8s} {r['hand']:8s} torsion={r['torsion']}: {r['error']}"
    return (
        f"{r['object']:8s} {r['hand']:8s} {'torsion' if r['torsion'] else 'weight ':7s} "
        f"synth {r['synthesis_grasps']:2d} grasps {r['synthesis_grasps_per_s']:.3g}/s "
        f"best {_f(r['synthesis_best_N'])} N | "
        f"place+solve {r['place_and_solve_grasps_per_s']:.3g}/s "
        f"{_f(r['place_and_solve_N'])} N | ratio {_f(r.get('force_ratio'), '.3f')} | "
        f"hard->soft {_f(r.get('hard_then_soft_N'))} N "
        f"soft/hard {_f(r.get('soft_vs_hard'), '.3f')}"
    )


def _case_wrench(obj_name, hand, torsional):
    """``(wrench, error)`` of one case: the twist about today's grasp axis, or none.

    ``wrench`` is None for the weight alone; ``error`` is today's route's message when it
    places no grasp to take the axis from (then there is no torsional case).
    """
    if not torsional:
        return None, None
    _, sol0, prob0 = place_and_solve(_tables(hand, OBJECTS[obj_name]))
    if sol0 is None:
        return None, prob0
    return [0.0, 0.0, 0.0, *(HANDS[hand][3] * grasp_axis(prob0))], None


def _case_tables(obj_name, hand, torsional):
    """The tables of one case of :func:`run_case`, or None when it has no torsional case."""
    wrench, error = _case_wrench(obj_name, hand, torsional)
    return None if error is not None else _tables(hand, OBJECTS[obj_name], wrench)


def _search(tables, starts, n):
    gs = synthesize_tables(tables, n_grasps=n, starts=starts)
    return [g.objective for g in gs], [g.q.tolist() for g in gs]


def parallel(workers, starts=8, n=8, objects=tuple(OBJECTS), hands=tuple(HANDS), log=print):
    """Grasps/s of every case's search one by one here, then on ``workers`` processes.

    Both wall-clock over all cases; the pool's time includes starting its processes (each
    imports the solvers, loads the hands and the engine's compiled kernels). ``same``:
    both gave the same grasps (objectives and joints bit for bit).
    """
    from grasp._parallel import completed

    cases = [(o, h, t) for o in objects for h in hands for t in (False, True)]
    jobs = [(tab, starts, n) for tab in (_case_tables(*c) for c in cases) if tab is not None]
    _search(jobs[0][0], 1, 1)  # warm-up: models, compiled kernels
    t0 = time.perf_counter()
    serial = [_search(*job) for job in jobs]
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    pooled = dict(completed(_search, jobs, workers))
    t_pool = time.perf_counter() - t0
    grasps = sum(len(obj) for obj, _ in serial)
    row = {
        "cases": len(jobs),
        "workers": workers,
        "grasps": grasps,
        "serial_s": t_serial,
        "pool_s": t_pool,
        "serial_grasps_per_s": grasps / t_serial,
        "pool_grasps_per_s": sum(len(pooled[i][0]) for i in pooled) / t_pool,
        "speedup": t_serial / t_pool,
        "same": all(pooled[i] == serial[i] for i in range(len(jobs))),
    }
    log(
        f"{row['cases']} cases, {grasps} grasps: one by one {t_serial:.1f} s "
        f"({row['serial_grasps_per_s']:.2f}/s), {workers} processes {t_pool:.1f} s "
        f"({row['pool_grasps_per_s']:.2f}/s), x{row['speedup']:.2f}, same: {row['same']}"
    )
    return row


_SPEED_RUN = """
import json, sys, time
job = json.loads(sys.stdin.read())
# this version's grasp, not the one an editable install's import hook would give
sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f)]
sys.path.insert(0, job["tree"])
import grasp
assert grasp.__file__.startswith(job["tree"]), grasp.__file__
from grasp.synthesis import synthesize_tables
synthesize_tables(job["tables"], n_grasps=1, starts=1, max_iter=2)  # warm-up: models, JIT
t0, c0 = time.perf_counter(), time.process_time()
gs = synthesize_tables(job["tables"], n_grasps=job["n"], starts=job["starts"])
dt, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"s": dt, "cpu": cpu, "objectives": [g.objective for g in gs],
                  "q": [g.q.tolist() for g in gs],
                  "certified": sum(bool(g.optimality.local_optimum) for g in gs),
                  "edge": sum(any("edge of the object" in w for w in g.solution.warnings)
                              for g in gs)}))
"""


def _run_version(tree: Path, tables: dict, starts: int, n: int) -> dict:
    """One synthesis in a fresh process importing ``grasp`` from ``tree``."""
    import os
    import subprocess

    env = dict(os.environ, MPLBACKEND="Agg")
    job = json.dumps({"tables": tables, "starts": starts, "n": n, "tree": str(tree)})
    out = subprocess.run(
        [sys.executable, "-c", _SPEED_RUN], input=job, env=env, text=True,
        capture_output=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.splitlines()[-1])


def speed(rev: str, cases=("sphere", "cylinder", "box"), hands=("allegro3",), starts=8, n=8,
          rounds=4, log=print) -> list[dict]:  # fmt: skip
    """Grasps/s of this tree's synthesis against revision ``rev``'s, side by side.

    ``rev``'s ``grasp`` package is exported (``git archive``) to a temporary folder; each
    case (the weight load of :func:`run_case`) runs in a fresh process per version,
    alternating the order every round (A B, B A, ...) so both see the same machine; a
    version's time is its fastest round, wall-clock and the process's CPU time (on a shared
    machine the CPU time varies less: other processes' load lengthens the wall-clock time of
    a round, far less its CPU time). ``same`` says whether the two versions returned
    the same grasps (objectives and joints bit for bit); each version's objectives and its
    count of certified local optima are recorded too.
    """
    import io
    import subprocess
    import tarfile
    import tempfile

    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory(prefix="grasp-synth-speed-") as tmp:
        archive = subprocess.run(
            ["git", "-C", str(root), "archive", "--format=tar", rev, "grasp", "hands", "problems"],
            check=True, capture_output=True,
        ).stdout  # fmt: skip
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(tmp, filter="data")
        trees = {"before": Path(tmp), "after": root}
        rows = []
        for obj_name, hand in [(o, h) for o in cases for h in hands]:
            tables = _tables(hand, OBJECTS[obj_name])
            runs: dict[str, list[dict]] = {"before": [], "after": []}
            for r in range(rounds):
                order = ("before", "after") if r % 2 == 0 else ("after", "before")
                for label in order:
                    runs[label].append(_run_version(trees[label], tables, starts, n))
            best = {k: min(v, key=lambda x: x["s"]) for k, v in runs.items()}
            b, a = best["before"], best["after"]
            row = {
                "object": obj_name,
                "hand": hand,
                "starts": starts,
                "rev": rev,
                "grasps": len(a["objectives"]),
                "before_grasps": len(b["objectives"]),
                "before_s": b["s"],
                "after_s": a["s"],
                "before_s_all": [x["s"] for x in runs["before"]],
                "after_s_all": [x["s"] for x in runs["after"]],
                "before_cpu_s": min(x["cpu"] for x in runs["before"]),
                "after_cpu_s": min(x["cpu"] for x in runs["after"]),
                "before_grasps_per_s": len(b["objectives"]) / b["s"],
                "after_grasps_per_s": len(a["objectives"]) / a["s"],
                "speedup": b["s"] / a["s"],
                "same": b["objectives"] == a["objectives"] and b["q"] == a["q"],
                "before_objectives": b["objectives"],
                "after_objectives": a["objectives"],
                "before_certified": b["certified"],
                "after_certified": a["certified"],
                # grasps with a contact whose patch reaches past an edge (solution warning)
                "before_edge_grasps": b.get("edge"),
                "after_edge_grasps": a.get("edge"),
            }
            rows.append(row)
            row["cpu_speedup"] = row["before_cpu_s"] / row["after_cpu_s"]
            log(
                f"{obj_name:8s} {hand}: {row['before_grasps_per_s']:.3g} -> "
                f"{row['after_grasps_per_s']:.3g} grasps/s (x{row['speedup']:.2f}; "
                f"CPU {row['before_cpu_s']:.2f} -> {row['after_cpu_s']:.2f} s, "
                f"x{row['cpu_speedup']:.2f}), "
                f"same grasps: {row['same']}, certified local optima "
                f"{row['before_certified']} -> {row['after_certified']}, edge contacts "
                f"{row['before_edge_grasps']} -> {row['after_edge_grasps']}"
            )
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None, help="write the records to this file")
    ap.add_argument("--starts", type=int, default=8, help="starts per synthesis (default 8)")
    ap.add_argument("--n", type=int, default=8, help="most grasps per synthesis (default 8)")
    ap.add_argument("--quick", action="store_true", help="the sphere only")
    ap.add_argument(
        "--hands",
        default=None,
        help="comma-separated hand cases (default: all; allegro3 with --speed-against)",
    )
    ap.add_argument("--skip-hard", action="store_true", help="leave out the point-contact search")
    ap.add_argument(
        "--speed-against",
        metavar="REV",
        default=None,
        help="only time this tree's synthesis against git revision REV's, side by side",
    )
    ap.add_argument("--rounds", type=int, default=4, help="--speed-against: rounds (default 4)")
    ap.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="only time the cases' searches one by one against W processes",
    )
    args = ap.parse_args(argv)
    objects = ("sphere",) if args.quick else tuple(OBJECTS)
    if args.workers:
        hands = tuple(h for h in (args.hands or ",".join(HANDS)).split(",") if h)
        row = parallel(args.workers, args.starts, args.n, objects, hands)
        if args.json:
            args.json.write_text(json.dumps({"parallel": row}, indent=2) + "\n")
        return 0
    if args.speed_against:
        hands = tuple(h for h in args.hands.split(",") if h) if args.hands else ("allegro3",)
        rows = speed(
            args.speed_against, objects, hands, starts=args.starts, n=args.n, rounds=args.rounds
        )
        if args.json:
            args.json.write_text(json.dumps({"speed": rows}, indent=2) + "\n")
        return 0
    hands = tuple(h for h in (args.hands or ",".join(HANDS)).split(",") if h)
    rows = bench_j(args.starts, args.n, objects, hands, not args.skip_hard)
    total = summary(rows)
    print(json.dumps(total, indent=2))
    if args.json:
        args.json.write_text(json.dumps({"summary": total, "cases": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
