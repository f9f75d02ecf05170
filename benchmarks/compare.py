"""Two versions of grasp side by side in one process: paths (c), (d), (g), (h) of ``run.py``.

    python benchmarks/compare.py REV [--n 100] [--batch-n 1000] [--rounds 6] [--json FILE]
    python benchmarks/compare.py --tree PATH [...]

Separate runs of ``run.py`` on a shared machine differ by 5-10 % from one run to the next,
which hides a change of that size. This script loads the working tree's ``grasp`` and the
one of ``REV`` (a git revision, checked out in a temporary worktree that is removed at the
end) or of ``PATH`` (a checkout) in one process, builds each version's own benchmark grasps
(``benchmarks/grasps.py`` of that version) and alternates rounds between the two (A B, B A,
...), so both see the same machine state. Per grasp, a version's time is its fastest
round, as in ``run.py``; the table gives each version's median, their ratio and how many
answers agree (same status, objective within 1e-9 relative).

Paths:

- ``c_clarabel_fast``: one ``ClarabelProgram`` per version, ``update(p)`` (value-only) +
  ``solve()`` + ``to_solution`` on the fixed-patch grasps;
- ``d_exact_power_law``: ``solve(p, method="sequential")`` on the power-law grasps;
- ``d_hemicylinder``: ``solve(p)`` on the same grasps with hemicylinder patches (one by
  one: the sequential method and its polish);
- ``g_batched_convex``: one ``solve_contact_sets(..., engine="batched")`` call on
  ``--batch-n`` fixed-patch grasps (the compiled interior-point core);
- ``h_batched_exact``: the same on the power-law model (sweeps and the batched KKT polish);
- ``h_hemicylinder``: the same with hemicylinder patches (sweeps with tipping and
  coupling-row cones, the polish with tipping and coupling rows).

For (g) and (h) a round is one call on the whole batch, and the time per grasp is the
fastest round over ``--batch-n``; the answers agree when every row does.

Timings are wall-clock; nothing here is asserted.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def _ours(name: str) -> bool:
    return name == "grasp" or name.startswith("grasp.") or name == "grasps"


def _swap_in(modules: dict) -> None:
    """Make ``modules`` (one version's ``grasp`` modules) the ones imports find."""
    for name in [m for m in sys.modules if _ours(m)]:
        del sys.modules[name]
    sys.modules.update(modules)


class Version:
    """One version's ``grasp`` package, its benchmark grasps and the paths to time."""

    def __init__(self, label: str, tree: Path, n: int, batch_n: int = 1000) -> None:
        self.label, self.tree = label, tree
        _swap_in({})
        sys.path[:0] = [str(tree)]
        try:
            import grasp.solvers as gs

            spec = importlib.util.spec_from_file_location("grasps", tree / "benchmarks/grasps.py")
            grasps = importlib.util.module_from_spec(spec)
            sys.modules["grasps"] = grasps
            spec.loader.exec_module(grasps)
        finally:
            del sys.path[0]
        if not Path(gs.__file__).resolve().is_relative_to(tree.resolve()):
            raise SystemExit(f"{label}: imported grasp from {gs.__file__}, not from {tree}")
        self.modules = {m: sys.modules[m] for m in sys.modules if _ours(m)}
        self.solve = gs.solve
        exact = [grasps.grasp_problem(s, "power_law") for s in range(n)]
        hemi = [grasps.grasp_problem_hemicylinder(s) for s in range(n)]
        convex = [grasps.grasp_problem(s, "fixed_patch") for s in range(n)]
        prog = gs.ClarabelProgram(convex[0])
        prog.solve()

        def c_path(p):
            prog.update(p)
            return prog.to_solution(prog.solve())

        def d_path(p):
            return gs.solve(p, method="sequential")

        from grasp.solvers.batch import solve_contact_sets

        geo = [grasps.grasp_geometry(s) for s in range(batch_n)]
        P, R, W = (np.array([g[j] for g in geo]) for j in range(3))

        def batch_path(template):
            return lambda _: solve_contact_sets(template, P, R, W, engine="batched")

        self.paths = {
            "c_clarabel_fast": (c_path, convex),
            "d_exact_power_law": (d_path, exact),
            "d_hemicylinder": (gs.solve, hemi),
            "g_batched_convex": (batch_path(convex[0]), [None]),
            "h_batched_exact": (batch_path(exact[0]), [None]),
            "h_hemicylinder": (batch_path(grasps.grasp_problem_hemicylinder(0)), [None]),
        }
        self.per = {"g_batched_convex": batch_n, "h_batched_exact": batch_n}
        self.per["h_hemicylinder"] = batch_n
        for fn, problems in self.paths.values():  # warm-up: imports, compiled functions
            for p in problems:
                fn(p)


def _answer(sol) -> tuple:
    """``(status, objective)``; for a batch result, their tuples over the rows."""
    if isinstance(sol.status, str):
        return sol.status, sol.objective
    objective = (None if math.isnan(x) else float(x) for x in sol.objective)
    return tuple(str(s) for s in sol.status), tuple(objective)


def _same(a: tuple, b: tuple) -> bool:
    if isinstance(a[1], tuple):  # a batch: every row
        pairs = zip(zip(a[0], a[1], strict=True), zip(b[0], b[1], strict=True), strict=True)
        return all(_same(x, y) for x, y in pairs)
    if a[0] != b[0]:
        return False
    if a[1] is None or b[1] is None:
        return a[1] is b[1]
    return abs(a[1] - b[1]) <= 1e-9 * max(abs(a[1]), abs(b[1]), 1e-300)


def compare(versions: list[Version], rounds: int) -> dict:
    """Alternating rounds; per path and version the median of the per-grasp fastest round."""
    out: dict = {}
    for path in versions[0].paths:
        best = {v.label: None for v in versions}
        answers = {v.label: None for v in versions}
        for r in range(rounds):
            order = versions if r % 2 == 0 else versions[::-1]
            for v in order:
                _swap_in(v.modules)
                fn, problems = v.paths[path]
                times = best[v.label] or [math.inf] * len(problems)
                got = []
                for j, p in enumerate(problems):
                    t0 = time.perf_counter()
                    sol = fn(p)
                    times[j] = min(times[j], time.perf_counter() - t0)
                    got.append(_answer(sol))
                best[v.label] = times
                answers[v.label] = got
        a, b = versions
        per = a.per.get(path, 1)
        med = {v.label: statistics.median(best[v.label]) * 1e6 / per for v in versions}
        same = sum(_same(x, y) for x, y in zip(answers[a.label], answers[b.label], strict=True))
        out[path] = {
            "median_us": med,
            "ratio": med[a.label] / med[b.label],
            "same_answers": same,
            "n": len(answers[a.label]),
        }
    return out


@contextlib.contextmanager
def _checkout(rev: str):
    """A temporary detached worktree of ``rev`` (removed afterwards)."""
    where = Path(tempfile.mkdtemp(prefix="grasp-compare-")) / "tree"
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(where), rev],
        check=True,
        capture_output=True,
        text=True,
    )
    try:
        yield where
    finally:
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(where)],
            check=False,
            capture_output=True,
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description="Time paths (c), (d), (g), (h) of benchmarks/run.py for the working tree and "
        "another version in one process, alternating rounds.",
    )
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("rev", nargs="?", help="git revision to compare with (e.g. a commit)")
    which.add_argument("--tree", type=Path, help="a checkout to compare with instead of REV")
    ap.add_argument("--n", type=int, default=100, help="grasps per path (default 100)")
    ap.add_argument("--batch-n", type=int, default=1000, help="grasps per batch (default 1000)")
    ap.add_argument("--rounds", type=int, default=6, help="alternating rounds (default 6)")
    ap.add_argument("--json", type=Path, help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    if args.n < 1 or args.rounds < 1 or args.batch_n < 1:
        ap.error("--n, --batch-n and --rounds must be at least 1")
    warnings.simplefilter("ignore")  # the plausibility warnings of either version
    with contextlib.ExitStack() as stack:
        other = args.tree if args.tree is not None else stack.enter_context(_checkout(args.rev))
        if not (other / "grasp").is_dir() or not (other / "benchmarks/grasps.py").is_file():
            ap.error(f"{other} has no grasp/ package or benchmarks/grasps.py")
        label = args.rev or str(args.tree)
        versions = [
            Version("this tree", ROOT, args.n, args.batch_n),
            Version(label, other, args.n, args.batch_n),
        ]
        res = compare(versions, args.rounds)
    print(f"{'path':20s} {'this tree':>12s} {label[:12]:>12s} {'ratio':>7s}  same answers")
    for path, r in res.items():
        m = r["median_us"]
        print(
            f"{path:20s} {m['this tree']:10.1f}us {m[label]:10.1f}us {r['ratio']:7.3f}  "
            f"{r['same_answers']}/{r['n']}"
        )
    print(f"(load average {os.getloadavg()[0]:.2f}; ratio = this tree / {label})")
    if args.json is not None:
        args.json.write_text(json.dumps({"other": label, "rounds": args.rounds, **res}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
