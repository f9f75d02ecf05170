"""Reliability counts: seeded random grasps, each answer checked by an independent NLP.

    python benchmarks/reliability.py [--n 200] [--start 0] [--explore] [--json FILE]
                                     [--progress FILE] [--no-check]

The grasps and the checker are those of the test suite (``tests/reliability/generator.py``
and ``checker.py``: 2-5 contacts on spheres and boxes, point / fixed-patch / power-law
contacts mixed, random loads, bounds and budgets; IPOPT from several starts on constraints
written apart from the library). :func:`reliability_counts` is also what
``benchmarks/run.py`` puts in its JSON under ``"reliability"``. Nothing is asserted here
(the tests do that); times are wall-clock. ``--no-check`` counts the statuses only (the
independent checks take about three quarters of the time): every verdict is then
``unchecked``.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "reliability"))

from checker import classify  # noqa: E402
from generator import random_grasp  # noqa: E402

from grasp.solvers import solve  # noqa: E402


@dataclasses.dataclass(frozen=True)
class _Unchecked:
    kind: str = "unchecked"
    detail: str = ""
    better_elsewhere: None = None


_UNCHECKED = _Unchecked()


def reliability_counts(
    n: int,
    start: int = 0,
    explore: bool = False,
    progress: Path | None = None,
    check: bool = True,
) -> dict:
    """Statuses and verdicts of grasps ``start .. start + n - 1`` (module docstring).

    Returns a JSON-ready record: counts per status (``optimal``, ``feasible``,
    ``infeasible``, ``failed``), apart from them ``status_failed`` (the status ``failed``),
    ``optimal_unconverged`` (``optimal`` answers whose method did not meet its stopping
    test: must be 0) and ``rescued`` (answers of :mod:`grasp.solvers.fallback` after the
    default path failed), per verdict (``false_optimal``, ``false_infeasible``,
    ``failed``: the errors; ``ok``), with ``explore`` how many optimal answers of
    non-convex grasps a random start beat (a local certificate), and the solve and check
    times [s]. With ``progress``, one JSON line per grasp is appended to that file as it
    is checked (seed, status, verdict, times), so a long run that is stopped keeps its
    results. With ``check=False`` the independent checker is not run: the statuses are
    counted and every verdict is ``unchecked``.
    """
    counts: collections.Counter = collections.Counter()
    wrong = []
    t_solve = t_check = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # plausibility warnings of extreme random grasps
        for seed in range(start, start + n):
            p = random_grasp(seed)
            t0 = time.perf_counter()
            sol = solve(p)
            t1 = time.perf_counter()
            v = classify(p, sol, seed=seed, explore=explore) if check else _UNCHECKED
            t_check += time.perf_counter() - t1
            t_solve += t1 - t0
            counts[f"status {sol.status}"] += 1  # apart from the verdicts ("failed" is both)
            if sol.status == "optimal" and not sol.converged:
                counts["optimal_unconverged"] += 1  # must stay 0: optimal implies converged
            if "fallback" in sol.extras:
                counts["rescued"] += 1  # the default path failed; the fallbacks answered
            counts[v.kind] += 1
            if v.better_elsewhere:
                counts["better_local_optimum_elsewhere"] += 1
            if v.kind not in ("ok", "unchecked"):
                wrong.append({"seed": seed, "verdict": v.kind, "detail": v.detail[:300]})
            if progress is not None:
                row = {
                    "seed": seed,
                    "status": sol.status,
                    "converged": sol.converged,
                    "rescued": "fallback" in sol.extras,
                    "verdict": v.kind,
                    "better_elsewhere": v.better_elsewhere,
                    "models": sorted({m.name for m in p.models}),
                    "solve_s": round(t1 - t0, 4),
                    "detail": v.detail[:300],
                }
                with progress.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
    return {
        "grasps": n,
        "seeds": [start, start + n - 1],
        "checker": "IPOPT (CasADi) from several starts, constraints written in the test"
        if check
        else None,
        "status": {
            k: counts[f"status {k}"] for k in ("optimal", "feasible", "infeasible", "failed")
        },
        "status_failed": counts["status failed"],
        "optimal_unconverged": counts["optimal_unconverged"],
        "rescued": counts["rescued"],
        "false_optimal": counts["false_optimal"],
        "false_infeasible": counts["false_infeasible"],
        "failed": counts["failed"],
        "ok": counts["ok"],
        "unchecked": counts["unchecked"],
        "better_local_optimum_elsewhere": counts["better_local_optimum_elsewhere"]
        if explore
        else None,
        "wrong": wrong,
        "solve_time_s": t_solve,
        "check_time_s": t_check,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="number of grasps (default 200)")
    ap.add_argument("--start", type=int, default=0, help="first seed (default 0)")
    ap.add_argument("--explore", action="store_true", help="also look for lower local optima")
    ap.add_argument("--json", type=Path, default=None, help="write the counts to this file")
    ap.add_argument(
        "--progress", type=Path, default=None, help="append one JSON line per grasp to this file"
    )
    ap.add_argument(
        "--no-check", action="store_true", help="count the statuses only, no independent check"
    )
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error("--n must be >= 1")
    rec = reliability_counts(
        args.n, args.start, args.explore, args.progress, check=not args.no_check
    )
    print(json.dumps({k: v for k, v in rec.items() if k != "wrong"}, indent=2))
    for w in rec["wrong"]:
        print(w)
    if args.json is not None:
        args.json.write_text(json.dumps(rec, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
