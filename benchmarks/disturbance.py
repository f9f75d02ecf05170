"""max_disturbance on variable patches, this tree against another commit, side by side.

    python benchmarks/disturbance.py [--against COMMIT] [--grasps 10] [--rounds 2]
                                     [--repeat 3] [--study] [--json FILE]

Cases: the benchmark grasps of :mod:`benchmarks.grasps` (seeds 0 .. ``--grasps`` - 1) with
the exact power-law model and with hemicylinders, a 20 N normal-force budget, along the
12 directions of :func:`grasp.quality.fibonacci_directions` (taken as ``d`` [N, N·m]),
without and with the grasp's own load (4.9 N + 0.03 N·m) as the fixed load ``w_ext``.
Per case: ``scale``, ``upper_bound``, the number of conic programs and the fastest of
``--repeat`` evaluations (a :class:`grasp.quality.GraspEvaluator` per grasp, so programs
are reused between directions as :func:`grasp.quality.wrench_space_quality` does).

With ``--against COMMIT`` the same cases also run on that commit's code (``git archive``
into a temporary folder, imported first on ``PYTHONPATH``): the two trees run in turn in
fresh processes, ``--rounds`` times each, a case's time is its fastest over the rounds,
and the script prints per-model medians, their ratio (this tree / the other) and the
largest relative difference of ``scale``. With ``--study`` the bundled design study
(``problems/studies/pinch-and-twist.toml``, no plots) runs in both trees too and its
``disturbance_scale`` and ``grip_force`` columns are compared row by row.

Timings are wall-clock on a shared machine; nothing here is asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BUDGET = 20.0  # N
N_DIRECTIONS = 12


def _worker(n_grasps: int, repeat: int, study: bool) -> dict:
    """Run every case in this process (the tree on ``sys.path`` first)."""
    sys.path.insert(0, str(HERE))
    from grasps import grasp_problem, grasp_problem_hemicylinder

    import grasp
    from grasp.quality import GraspEvaluator, fibonacci_directions

    directions = fibonacci_directions(N_DIRECTIONS)
    out: dict = {"grasp": str(Path(grasp.__file__).parent), "cases": []}
    for seed in range(n_grasps):
        for model in ("power_law", "hemicylinder"):
            p = grasp_problem(seed) if model == "power_law" else grasp_problem_hemicylinder(seed)
            for loaded in (False, True):
                w_ext = p.external_wrenches[0] if loaded else None
                ev = GraspEvaluator(p, budget=BUDGET, external_wrench=w_ext)
                times = [math.inf] * len(directions)
                results = [None] * len(directions)
                for _ in range(repeat):
                    for j, d in enumerate(directions):
                        t0 = time.perf_counter()
                        r = ev.evaluate(d)
                        times[j] = min(times[j], time.perf_counter() - t0)
                        results[j] = r
                for j, r in enumerate(results):
                    out["cases"].append(
                        {
                            "key": f"{model}/{seed}/{'loaded' if loaded else 'free'}/{j}",
                            "model": model,
                            "status": r.status,
                            "scale": r.scale,
                            "upper": r.upper_bound,
                            "programs": r.conic_programs,
                            "residual": r.residual,
                            "seconds": times[j],
                        }
                    )
    if study:
        from grasp.design import read_study, run_study

        st = read_study(ROOT / "problems" / "studies" / "pinch-and-twist.toml")
        with tempfile.TemporaryDirectory() as tmp:
            rep = run_study(st, tmp, plots=False, progress=False)
        out["study"] = {
            f"{r.design_key}|{r.task}": [r.status, r.disturbance_scale, r.grip_force]
            for r in rep.results
        }
    return out


def _run_tree(tree: Path | None, args: argparse.Namespace) -> dict:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree) + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker"]
    cmd += ["--grasps", str(args.grasps), "--repeat", str(args.repeat)]
    if args.study:
        cmd.append("--study")
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def _rel(a: float, b: float) -> float:
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    return abs(a - b) / max(abs(a), abs(b), 1e-12)


def _summary(runs: list[dict]) -> dict:
    """Per case: the fastest time over rounds (and the values of the first round)."""
    cases = {c["key"]: dict(c) for c in runs[0]["cases"]}
    for run in runs[1:]:
        for c in run["cases"]:
            cases[c["key"]]["seconds"] = min(cases[c["key"]]["seconds"], c["seconds"])
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default=None, help="a commit to compare with")
    ap.add_argument("--grasps", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--study", action="store_true")
    ap.add_argument("--json", default=None)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.grasps, args.repeat, args.study)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        trees: dict[str, Path | None] = {"this": None}
        if args.against:
            other = Path(tmp) / "other"
            other.mkdir()
            archive = subprocess.run(
                ["git", "-C", str(ROOT), "archive", args.against],
                capture_output=True,
                check=True,
            ).stdout
            subprocess.run(["tar", "-x", "-C", str(other)], input=archive, check=True)
            trees[args.against] = other
        runs: dict[str, list[dict]] = {name: [] for name in trees}
        for _ in range(args.rounds):
            for name, tree in trees.items():
                runs[name].append(_run_tree(tree, args))
    report: dict = {"trees": {}}
    summaries = {name: _summary(r) for name, r in runs.items()}
    for name, r in runs.items():
        print(f"{name}: grasp imported from {r[0]['grasp']}")
    print(
        f"{'tree':>12} {'model':>13} {'median us':>10} {'programs':>9} {'optimal':>8} "
        f"{'max resid':>10}"
    )
    medians = {}
    for name, cases in summaries.items():
        for model in ("power_law", "hemicylinder"):
            rows = [c for c in cases.values() if c["model"] == model]
            med = float(np.median([c["seconds"] for c in rows])) * 1e6
            progs = float(np.median([c["programs"] for c in rows]))
            ok = sum(c["status"] == "optimal" for c in rows)
            resid = max(c["residual"] for c in rows if c["status"] == "optimal")
            medians[name, model] = med
            print(
                f"{name:>12} {model:>13} {med:10.1f} {progs:9.1f} {ok:4d}/{len(rows)} {resid:10.2e}"
            )
            report["trees"].setdefault(name, {})[model] = {
                "median_us": med,
                "median_programs": progs,
                "optimal": ok,
                "max_residual": resid,
                "cases": len(rows),
            }
    if args.against:
        new, old = summaries["this"], summaries[args.against]
        for model in ("power_law", "hemicylinder"):
            ratio = medians["this", model] / medians[args.against, model]
            keys = [k for k in new if new[k]["model"] == model]
            worst = max(_rel(new[k]["scale"], old[k]["scale"]) for k in keys)
            same = sum(new[k]["status"] == old[k]["status"] for k in keys)
            print(
                f"{model}: time this/{args.against} = {ratio:.3f}; largest relative "
                f"difference of scale {worst:.2e}; same status {same}/{len(keys)}"
            )
            report[model] = {"ratio": ratio, "max_rel_scale": worst, "same_status": same}
        if args.study:
            a, b = runs["this"][0]["study"], runs[args.against][0]["study"]
            worst_s = max(_rel(a[k][1] or 0.0, b[k][1] or 0.0) for k in a)
            worst_g = max(_rel(a[k][2] or 0.0, b[k][2] or 0.0) for k in a)
            same = sum(a[k][0] == b[k][0] for k in a)
            print(
                f"study ({len(a)} rows): largest relative difference of disturbance_scale "
                f"{worst_s:.2e}, of grip_force {worst_g:.2e}; same status {same}/{len(a)}"
            )
            report["study"] = {"rows": len(a), "max_rel_disturbance": worst_s}
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
