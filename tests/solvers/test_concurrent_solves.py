"""Different problems solved on 4 threads give bit-identical answers to one by one.

What a solve returns must not depend on what else the process is solving, nor on what it
solved before: what a solve's polishes share is the solve's own (``polish.Context``), and
the module-level memos left (conic structures, per-model polish laws and block parts,
compiled CasADi functions per thread) are pure, keyed by what they store. The threads get
the problems in the reverse order, so each memo is filled by other problems first than in
the one-by-one run.
"""

import dataclasses
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

import grasp
from grasp.resources import problem_files

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_problem, grasp_problem_hemicylinder  # noqa: E402

#: Total normal-force budget [N] of the max_margin problems (unbounded without one).
BUDGET = 20.0


def _problems():
    out = []
    for seed in range(3):
        base = grasp_problem(seed)
        out.append(base)
        out.append(dataclasses.replace(base, objective="min_max_normal_force"))
        out.append(dataclasses.replace(base, objective="max_margin", normal_force_budget=BUDGET))
        out.append(grasp_problem(seed, "fixed_patch"))
        out.append(grasp_problem_hemicylinder(seed))
    out += [grasp.load_problem(path) for path in problem_files().values()]
    return out


def _answer(sol):
    W = None if sol.wrenches_local is None else np.array(sol.wrenches_local, dtype=float)
    return sol.status, sol.objective, W


def _same(a, b) -> bool:
    (s0, o0, W0), (s1, o1, W1) = a, b
    if s0 != s1:
        return False
    if not (o0 == o1 or (o0 is not None and o1 is not None and math.isnan(o0) and math.isnan(o1))):
        return False
    if W0 is None or W1 is None:
        return W0 is W1
    return W0.shape == W1.shape and np.array_equal(W0, W1, equal_nan=True)


def test_four_threads_give_the_answers_of_one_by_one():
    problems = _problems()
    serial = [_answer(grasp.solve(p)) for p in problems]
    with ThreadPoolExecutor(max_workers=4) as ex:
        futures = [ex.submit(grasp.solve, p) for p in reversed(problems)]
        threaded = [_answer(f.result()) for f in reversed(futures)]
    statuses = {s for s, _, _ in serial}
    assert "optimal" in statuses and "infeasible" in statuses  # the set covers both
    bad = [
        (p.name, a[0], b[0], a[1], b[1])
        for p, a, b in zip(problems, serial, threaded, strict=True)
        if not _same(a, b)
    ]
    assert not bad, f"answers that differ between threads and one by one: {bad}"


def test_the_comparison_sees_one_bit():
    W = np.array([[1.0, 2.0]])
    a = ("optimal", 3.0, W)
    assert _same(a, ("optimal", 3.0, W.copy()))
    assert not _same(a, ("optimal", math.nextafter(3.0, 4.0), W))
    assert not _same(a, ("optimal", 3.0, W + np.array([[0.0, 4e-16]])))
    assert not _same(a, ("feasible", 3.0, W))
    assert _same(("failed", math.nan, None), ("failed", math.nan, None))
