"""The guard rail for changes that must keep every answer: record answers, compare two records.

    python benchmarks/answers.py record OUT.json [--n 200] [--hemicylinders 40] [--no-bundled]
    python benchmarks/answers.py compare OLD.json NEW.json [--rtol 1e-9]

``record`` solves, one by one with :func:`grasp.solve`, the benchmark's seeded sphere grasps
(``benchmarks/grasps.py``) with the exact power law for ``min_normal_force``,
``min_max_normal_force`` and ``max_margin`` (a 20 N budget) and with the fixed patch; the first
``--hemicylinders`` of them with hemicylinder tips; and every bundled problem (with its own
objective and, on hands, ``min_joint_effort``). It writes each answer's status, objective
and contact wrenches (exact floats, ``repr``) by a key.

``compare`` prints how many keys agree (same status, objective and wrenches within ``rtol``
relative, of the largest wrench entry for the wrenches), lists the rest with the largest
difference, and exits 1 when any differ. A bundled problem whose file changed on purpose
shows here too: the list says which.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

OBJECTIVES = ("min_normal_force", "min_max_normal_force", "max_margin")

#: Total normal-force budget [N] of the ``max_margin`` problems (the margin is unbounded
#: without one).
BUDGET = 20.0


def _answer(problem) -> dict:
    import numpy as np

    import grasp

    sol = grasp.solve(problem)
    W = None if sol.wrenches_local is None else np.asarray(sol.wrenches_local, dtype=float)
    obj = sol.objective
    return {
        "status": sol.status,
        "objective": None if obj is None or not math.isfinite(obj) else repr(float(obj)),
        "wrenches": None if W is None else [repr(float(v)) for v in W.ravel()],
    }


def _problems(n: int, n_cyl: int, bundled: bool = True):
    from grasps import grasp_problem, grasp_problem_hemicylinder

    import grasp
    from grasp.resources import problem_files

    for seed in range(n):
        base = grasp_problem(seed)
        for objective in OBJECTIVES:
            extra = {"normal_force_budget": BUDGET} if objective == "max_margin" else {}
            yield (
                f"power_law/{objective}/{seed}",
                dataclasses.replace(base, objective=objective, **extra),
            )
        yield f"fixed_patch/{seed}", grasp_problem(seed, "fixed_patch")
    for seed in range(n_cyl):
        yield f"hemicylinder/{seed}", grasp_problem_hemicylinder(seed)
    for name, path in (problem_files() if bundled else {}).items():
        problem = grasp.load_problem(path)
        yield f"bundled/{name}", problem
        if problem.has_hand:
            yield (
                f"bundled/{name}/min_joint_effort",
                dataclasses.replace(problem, objective="min_joint_effort"),
            )


def record(out: Path, n: int, n_cyl: int, bundled: bool = True) -> int:
    """Solve every problem of the set and write the answers to ``out``."""
    answers = {key: _answer(p) for key, p in _problems(n, n_cyl, bundled)}
    out.write_text(json.dumps(answers, indent=0, sort_keys=True), encoding="utf-8")
    print(f"{len(answers)} answers written to {out}")
    return 0


def _rel(a: str | None, b: str | None) -> float:
    if a is None or b is None:
        return 0.0 if a == b else math.inf
    x, y = float(a), float(b)
    return abs(x - y) / max(abs(x), abs(y), 1e-300)


def _wrench_diff(a: list | None, b: list | None) -> float:
    if a is None or b is None:
        return 0.0 if a == b else math.inf
    if len(a) != len(b):
        return math.inf
    x = [float(v) for v in a]
    y = [float(v) for v in b]
    scale = max(max(map(abs, x), default=0.0), max(map(abs, y), default=0.0), 1e-300)
    return max((abs(p - q) for p, q in zip(x, y, strict=True)), default=0.0) / scale


def compare(old: Path, new: Path, rtol: float) -> int:
    """Print agreement between two records; 0 when every common key agrees."""
    a = json.loads(old.read_text(encoding="utf-8"))
    b = json.loads(new.read_text(encoding="utf-8"))
    common = sorted(set(a) & set(b))
    bad = []
    for key in common:
        x, y = a[key], b[key]
        d_obj = _rel(x["objective"], y["objective"])
        d_w = _wrench_diff(x["wrenches"], y["wrenches"])
        if x["status"] != y["status"] or d_obj > rtol or d_w > rtol:
            bad.append((key, x["status"], y["status"], d_obj, d_w))
    only = sorted(set(a) ^ set(b))
    print(f"{len(common) - len(bad)} of {len(common)} answers agree (rtol {rtol:g})")
    for key, s0, s1, d_obj, d_w in bad:
        print(f"  {key}: {s0} -> {s1}, objective {d_obj:.3g}, wrenches {d_w:.3g} (relative)")
    if only:
        print(f"  in one record only: {', '.join(only)}")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="solve the set and write the answers")
    r.add_argument("out", type=Path)
    r.add_argument("--n", type=int, default=200, help="benchmark sphere grasps (default 200)")
    r.add_argument("--hemicylinders", type=int, default=40, help="hemicylinder grasps (40)")
    r.add_argument("--no-bundled", action="store_true", help="leave out the bundled problems")
    c = sub.add_parser("compare", help="compare two records")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    c.add_argument("--rtol", type=float, default=1e-9)
    args = parser.parse_args(argv)
    if args.cmd == "record":
        return record(args.out, args.n, args.hemicylinders, not args.no_bundled)
    return compare(args.old, args.new, args.rtol)


if __name__ == "__main__":
    sys.exit(main())
