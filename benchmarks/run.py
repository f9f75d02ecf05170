"""Speed benchmark: the grip-force paths side by side on seeded random sphere grasps.

    python benchmarks/run.py [--json FILE] [--n 200] [--workers 2] [--rounds 3] [--skip-ipopt]
                             [--reliability 100] [--skip-latency] [--synthesis]

Problem set: :mod:`benchmarks.grasps` (40 mm *diameter* sphere, thumb opposing three
fingers, 4.9 N + 0.03 N·m random load, RTV 1701 hemispheres, μ = 0.8). Paths, all measured
in this process on the same grasps, per grasp (everything a caller waits for: loading the
data, solving, building the checked Solution):

- ``a_cvxpy_new_problem``: ``solve(p, method="cvxpy")``: a new cvxpy Problem per grasp
  (fixed patch, convex);
- ``b_cvxpy_parameters``: one DPP ``CvxpyModel``, ``update(p)`` + ``solve()``;
- ``c_clarabel_fast``: one ``ClarabelProgram``, ``update(p)`` (value-only) + Clarabel +
  ``to_solution`` (the library's fast path, with Clarabel's own reported ``solve_time``
  alongside);
- ``d_exact_power_law``: ``solve(p, method="sequential")`` on the power-law model (a
  program per solve), and with a shared ``ProgramCache`` (``cached_*`` fields); a success
  is a verified optimal result that also met the stopping test (``converged``);
- ``d_min_max_normal_force``, ``d_max_margin`` (budget 1.5x the grasp's least total
  normal force), ``d_hemicylinder`` (the same grasps with RTV 1701 hemicylinders) and
  ``d_min_joint_effort`` (the bundled hand problems, ``--n`` solves spread over them): the
  exact solve with the Newton polish beside ``newton=False``, both in this process on the
  same problems (``ratio_vs_newton_off`` = median with / median without; ``polished_rate``:
  solves the polish ended; ``max_rel_gap``: largest relative objective difference);
- ``e_ipopt_exact``: ``solve(p, method="ipopt", warm_start=False)`` (CasADi + IPOPT, cold
  start) on the power-law model, with its agreement with (d);
- ``f_batch_throughput``: :func:`grasp.solvers.batch.solve_contact_sets` on all grasps
  (repeated), serial and on a ``ProcessPoolExecutor`` with ``--workers`` processes;
- ``g_batched_convex``: ``solve_contact_sets(..., engine="batched")`` on ``--batch-n``
  distinct seeded fixed-patch grasps (the compiled interior-point core of
  :mod:`grasp.solvers.engine`), with its agreement with (c)'s one-by-one solves;
- ``h_batched_exact``: the same on the power-law model (tilted frozen-patch sweeps and the batched
  Newton polish), agreement with (d); the hemicylinder model beside it
  (``hemicylinder_*`` fields: the batched path on the same grasps, with tipping and
  coupling-row cones in the sweeps and those rows in the polish, against one sequential
  solve per grasp on the first ``--n``, whose rate is
  ``hemicylinder_reference_grasps_per_s``);
- ``i_batched_gradients``: (g) with ``gradients=True``; ``cost_vs_solve`` is its time over
  (g)'s, and ``exact_cost_vs_solve`` the same for (h) (each the fastest of 3 rounds).
- ``j_synthesis`` (the JSON's ``"synthesis"``, with ``--synthesis``: minutes):
  verified distinct grasps per second of :func:`grasp.synthesize` beside today's route
  (``place_fingertips`` + ``solve``) on the benchmark object set of
  :mod:`benchmarks.synthesis` (``--synthesis-starts`` starts per case), the best grasp's
  Σ f_z over the placed grasp's, and the point-contact search solved soft.

The JSON's ``"latency"`` (leave it out with ``--skip-latency``): one
``solve_contact_sets(..., engine="batched")`` call on n = 1, 4, 16, 64, 256 grasps (those
up to ``--n``, at least 1 and 4) for the fixed-patch, power-law and hemicylinder
templates, with and without gradients, warm: the median call time beside the sum of one
:func:`grasp.solvers.solve` per grasp on the same grasps (``speedup_vs_one_by_one``).

With ``--reliability N`` (default 100) the JSON also has ``"reliability"``: N random grasps
statuses checked by an independent NLP (:mod:`benchmarks.reliability`).

Timings are wall-clock; nothing here is asserted. The machine is shared: (a)-(d) go over the
grasps ``--rounds`` times and a grasp's time is its fastest round (``first_round_*`` give
the first round alone); (e) runs once; (f) reports the fastest of 3 timed rounds (and the
median round).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from grasps import grasp_geometry, grasp_problem  # noqa: E402

from grasp.solvers import solve  # noqa: E402
from grasp.solvers.batch import solve_contact_sets  # noqa: E402
from grasp.solvers.clarabel import ClarabelProgram  # noqa: E402
from grasp.solvers.cvxpy_model import CvxpyModel  # noqa: E402
from grasp.solvers.sequential import ProgramCache  # noqa: E402


def _residual(sol) -> float:
    r = sol.verify()
    return max(r.equilibrium, r.contact, r.torque)


#: Rounds over the grasp set per path (``--rounds``); a grasp's time is its fastest round.
ROUNDS = [3]


def _stats(
    path: str,
    times: list[float],
    found: list[bool],
    residuals: list[float],
    first: list[float] | None = None,
) -> dict:
    t = np.asarray(times) * 1e6
    res = [r for r, f in zip(residuals, found, strict=True) if f]
    out = {
        "path": path,
        "n": len(times),
        "median_us": float(np.median(t)),
        "p90_us": float(np.percentile(t, 90)),
        "success_rate": float(np.mean(found)),
        "max_residual": float(max(res)) if res else None,
    }
    if first is not None:
        f = np.asarray(first) * 1e6
        out["rounds"] = ROUNDS[0]
        out["first_round_median_us"] = float(np.median(f))
        out["first_round_p90_us"] = float(np.percentile(f, 90))
    return out


def _timed(fn, problems, rounds: int | None = None):
    """Per grasp: the fastest of ``rounds`` timed calls (the machine is shared, and other
    jobs slow single calls down by up to 1.7x); answers and checks from the first round."""
    rounds = ROUNDS[0] if rounds is None else rounds
    best = [math.inf] * len(problems)
    first, found, res, sols = [], [], [], []
    for r in range(rounds):
        for j, p in enumerate(problems):
            t0 = time.perf_counter()
            sol = fn(p)
            dt = time.perf_counter() - t0
            best[j] = min(best[j], dt)
            if r == 0:
                first.append(dt)
                found.append(sol.status == "optimal")
                res.append(_residual(sol) if sol.status == "optimal" else float("nan"))
                sols.append(sol)
    return best, found, res, sols, first


def bench_a(convex):
    solve(convex[0], method="cvxpy")  # warm-up (imports, first compile)
    times, found, res, _, first = _timed(lambda p: solve(p, method="cvxpy"), convex)
    return _stats("a_cvxpy_new_problem", times, found, res, first)


def bench_b(convex):
    model = CvxpyModel(convex[0])
    model.solve()

    def one(p):
        model.update(p)
        return model.solve()

    times, found, res, _, first = _timed(one, convex)
    return _stats("b_cvxpy_parameters", times, found, res, first)


def bench_c(convex):
    prog = ClarabelProgram(convex[0])
    prog.solve()
    own = []
    wall = []

    def one(p):
        prog.update(p)
        raw = prog.solve()
        wall.append(raw.solve_time)
        own.append(raw.clarabel_time)
        return prog.to_solution(raw)

    times, found, res, sols, first = _timed(one, convex)
    out = _stats("c_clarabel_fast", times, found, res, first)
    out["clarabel_solve_time_median_us"] = float(np.median(own) * 1e6)
    out["clarabel_solve_time_p90_us"] = float(np.percentile(own, 90) * 1e6)
    out["clarabel_call_wall_median_us"] = float(np.median(wall) * 1e6)
    out["ratio_vs_clarabel_solve_time"] = out["median_us"] / out["clarabel_solve_time_median_us"]
    out["ratio_vs_clarabel_call_wall"] = out["median_us"] / out["clarabel_call_wall_median_us"]
    out["value_only_updates"] = int(prog.updates)
    return out, sols


def bench_d(exact):
    solve(exact[0], method="sequential")
    times, found, res, sols, first = _timed(lambda p: solve(p, method="sequential"), exact)
    out = _stats("d_exact_power_law", times, [s.converged for s in sols], res, first)
    out["verified_optimal_rate"] = float(np.mean(found))
    out["not_converged"] = int(sum(f and not s.converged for f, s in zip(found, sols, strict=True)))
    out["conic_programs_median"] = float(np.median([s.iterations for s in sols]))
    out["conic_programs_max"] = int(max(s.iterations for s in sols))
    out["clarabel_time_median_us"] = float(np.median([s.solve_time for s in sols]) * 1e6)
    cache = ProgramCache()
    solve(exact[0], method="sequential", cache=cache)
    t2, _, _, s2, _ = _timed(lambda p: solve(p, method="sequential", cache=cache), exact)
    out["cached_median_us"] = float(np.median(t2) * 1e6)
    out["cached_p90_us"] = float(np.percentile(t2, 90) * 1e6)
    out["cached_success_rate"] = float(np.mean([s.converged for s in s2]))
    gaps = [
        abs(a.objective - b.objective) / abs(b.objective)
        for a, b in zip(s2, sols, strict=True)
        if a.found and b.found
    ]
    out["cached_vs_fresh_max_rel_gap"] = float(max(gaps)) if gaps else None
    return out, sols


def _newton_vs_off(path: str, problems) -> dict:
    """The exact solve with the polish and with ``newton=False`` on the same problems."""
    for p in problems[:3]:  # build the compiled Newton functions of these structures
        solve(p, method="sequential")
    on, found, res, sols, _ = _timed(lambda p: solve(p, method="sequential"), problems)
    off, _, _, ref, _ = _timed(lambda p: solve(p, method="sequential", newton=False), problems)
    out = _stats(path, on, [s.converged for s in sols], res)
    out["newton_off_median_us"] = float(np.median(off) * 1e6)
    out["ratio_vs_newton_off"] = out["median_us"] / out["newton_off_median_us"]
    out["polished_rate"] = float(np.mean([s.extras["newton"] is not None for s in sols]))
    out["conic_programs_median"] = float(np.median([s.iterations for s in sols]))
    out["newton_off_conic_programs_median"] = float(np.median([s.iterations for s in ref]))
    gaps = [
        abs(a.objective - b.objective) / max(abs(b.objective), 1e-12)
        for a, b in zip(sols, ref, strict=True)
        if a.found and b.found
    ]
    out["max_rel_gap"] = float(max(gaps)) if gaps else None
    return out


def bench_d_objectives(n: int) -> list[dict]:
    """(d) for the other objectives, hemicylinders and hand effort (module docstring)."""
    import dataclasses
    import warnings

    from grasps import grasp_problem_hemicylinder

    from grasp.grasping.build import load_problem

    seeds = range(n)
    exact = [grasp_problem(s, "power_law") for s in seeds]
    minmax = [dataclasses.replace(p, objective="min_max_normal_force") for p in exact]
    base = [solve(p, method="sequential").objective for p in exact]
    margin = [
        dataclasses.replace(p, objective="max_margin", normal_force_budget=1.5 * b)
        for p, b in zip(exact, base, strict=True)
    ]
    cyl = [grasp_problem_hemicylinder(s) for s in seeds]
    root = Path(__file__).resolve().parents[1] / "problems"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        hands = [
            dataclasses.replace(load_problem(root / f"{name}.toml"), objective="min_joint_effort")
            for name in ("trifinger-cube", "panda-box", "allegro-sphere")
        ]
    effort = [hands[j % len(hands)] for j in range(n)]
    return [
        _newton_vs_off("d_min_max_normal_force", minmax),
        _newton_vs_off("d_max_margin", margin),
        _newton_vs_off("d_hemicylinder", cyl),
        _newton_vs_off("d_min_joint_effort", effort),
    ]


def bench_e(exact, seq):
    solve(exact[0], method="ipopt", warm_start=False)
    # one round: IPOPT is not a target, and a round takes seconds
    times, found, res, sols, first = _timed(
        lambda p: solve(p, method="ipopt", warm_start=False), exact, rounds=1
    )
    out = _stats("e_ipopt_exact", times, found, res)
    gaps = [
        abs(a.objective - b.objective) / abs(b.objective)
        for a, b in zip(sols, seq, strict=True)
        if a.found and b.found
    ]
    out["agreement_with_d_max_rel_gap"] = float(max(gaps)) if gaps else None
    out["agreement_with_d_within_1e-6"] = float(np.mean(np.array(gaps) <= 1e-6)) if gaps else None
    out["build_time_median_us"] = float(np.median([s.build_time for s in sols]) * 1e6)
    out["ipopt_solve_time_median_us"] = float(np.median([s.solve_time for s in sols]) * 1e6)
    return out


def bench_f(template, P, R, W, workers: int, repeat: int):
    n = P.shape[0]
    Pr, Rr, Wr = (np.concatenate([a] * repeat) for a in (P, R, W))
    solve_contact_sets(template, P[:5], R[:5], W[:5], engine="clarabel")
    t0 = time.perf_counter()
    serial = solve_contact_sets(template, Pr, Rr, Wr, engine="clarabel")
    t_serial = time.perf_counter() - t0
    rounds = []
    with ProcessPoolExecutor(workers) as ex:
        solve_contact_sets(
            template,
            Pr[: 4 * workers],
            Rr[: 4 * workers],
            Wr[: 4 * workers],
            executor=ex,
            engine="clarabel",
        )  # start the workers
        for _ in range(3):
            t0 = time.perf_counter()
            par = solve_contact_sets(template, Pr, Rr, Wr, executor=ex, engine="clarabel")
            rounds.append(time.perf_counter() - t0)
    per = np.array(rounds) / len(Pr)
    found = par.found
    out = {
        "path": "f_batch_throughput",
        "n": int(len(Pr)),
        # as for (a)-(d): the fastest of the timed rounds (the median round beside it)
        "median_us": float(np.min(per) * 1e6),
        "p90_us": float(np.max(per) * 1e6),
        "median_round_us": float(np.median(per) * 1e6),
        "median_round_grasps_per_second": float(len(Pr) / np.median(rounds)),
        "success_rate": float(np.mean(found)),
        "max_residual": float(np.nanmax(par.residual[found])) if np.any(found) else None,
        "workers": workers,
        "grasps_per_second": float(len(Pr) / np.min(rounds)),
        "serial_grasps_per_second": float(len(Pr) / t_serial),
        "serial_us_per_grasp": float(t_serial / len(Pr) * 1e6),
        "serial_success_rate": float(np.mean(serial.found)),
        "serial_equals_parallel": bool(
            np.array_equal(serial.status, par.status)
            and np.allclose(serial.objective, par.objective, rtol=1e-7, equal_nan=True)
        ),
        "distinct_grasps": int(n),
        "repeat": int(repeat),
        "note": "us per grasp = round wall time / grasps (throughput, not latency); "
        "median_us: fastest of 3 rounds, p90_us: slowest",
    }
    return out


def _batch_rounds(fn, rounds: int = 3):
    """The fastest of ``rounds`` timed calls of ``fn()`` and its result."""
    times, out = [], None
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.min(times)), float(np.median(times)), out


def _vs_single(res, singles) -> tuple[float | None, bool]:
    """Largest relative objective gap to one-by-one solves, and whether statuses agree."""
    m = len(singles)
    same = [a == b.status for a, b in zip(res.status[:m], singles, strict=True)]
    gaps = [
        abs(res.objective[j] - s.objective) / abs(s.objective)
        for j, s in enumerate(singles)
        if s.found and res.status[j] == "optimal"
    ]
    return (float(max(gaps)) if gaps else None), bool(all(same))


def _batch_entry(path, n, best, median, res, singles) -> dict:
    gap, same = _vs_single(res, singles)
    found = res.found
    return {
        "path": path,
        "n": int(n),
        "median_us": best / n * 1e6,
        "p90_us": median / n * 1e6,
        "median_round_us": median / n * 1e6,
        "grasps_per_s": n / best,
        "success_rate": float(np.mean(found)),
        "max_residual": float(np.nanmax(res.residual[found])) if np.any(found) else None,
        "max_rel_diff_vs_single": gap,
        "compared_with_single": len(singles),
        "statuses_identical": same,
        "fallback_rows": int(len(res.fallback_rows)) if res.fallback_rows is not None else 0,
        "engine": res.engine,
        "iterations_median": float(np.median(res.iterations)),
        "note": "us per grasp = fastest of 3 rounds / grasps (throughput); p90_us: median round",
    }


def _hemicylinder_entry(P, R, W, m: int) -> dict:
    """(h)'s ``hemicylinder_*`` fields: the batched path on every grasp, one-by-one beside it.

    The batch is timed as the fastest of 3 rounds; ``hemicylinder_reference_grasps_per_s``
    is one :func:`grasp.solvers.solve` per grasp on the first ``m`` (the reference path's
    rate), which also gives ``max_rel_diff_vs_single``. ``tipping_rows``: rows where a
    pressed patch has ``|m_x| = b f_z`` or ``|m_y| = a(f_z) f_z`` (to 1e-9 relative).
    """
    from grasps import grasp_problem_hemicylinder

    from grasp.solvers import solve

    cyl_t = grasp_problem_hemicylinder(0)
    solve_contact_sets(cyl_t, P[:8], R[:8], W[:8], engine="batched", gradients=True)
    best, med, res = _batch_rounds(lambda: solve_contact_sets(cyl_t, P, R, W, engine="batched"))
    t0 = time.perf_counter()
    singles = [solve(grasp_problem_hemicylinder(s)) for s in range(m)]
    t_ref = time.perf_counter() - t0
    e = _batch_entry("h_hemicylinder", len(P), best, med, res, singles)
    model = cyl_t.models[0]
    Wl = res.wrenches_local[:, 0]
    fz = Wl[..., 2]
    a = np.array([[model.half_width(f) for f in row] for row in fz])
    pressed = fz > 1e-9
    tol = 1 - 1e-9
    binds = pressed & (
        (np.abs(Wl[..., 3]) >= tol * model.half_length * fz) | (np.abs(Wl[..., 4]) >= tol * a * fz)
    )
    out = {f"hemicylinder_{key}": val for key, val in e.items() if key not in ("path", "note")}
    out["hemicylinder_reference_grasps_per_s"] = m / t_ref
    out["hemicylinder_tipping_rows"] = int(np.sum(np.any(binds, axis=1) & res.found))
    return out


def bench_g_h_i(n_batch: int, singles_convex, singles_exact) -> list[dict]:
    from grasps import TIP_RADIUS

    geo = [grasp_geometry(s) for s in range(n_batch)]
    P = np.array([g[0] for g in geo])
    R = np.array([g[1] for g in geo])
    W = np.array([g[2] for g in geo])
    convex_t = grasp_problem(0, "fixed_patch")
    exact_t = grasp_problem(0, "power_law")
    for t in (convex_t, exact_t):  # load the compiled kernels (numba's cache)
        solve_contact_sets(t, P[:8], R[:8], W[:8], engine="batched", gradients=True)
    best, med, g_res = _batch_rounds(
        lambda: solve_contact_sets(convex_t, P, R, W, engine="batched")
    )
    g = _batch_entry("g_batched_convex", n_batch, best, med, g_res, singles_convex)
    best_h, med_h, h_res = _batch_rounds(
        lambda: solve_contact_sets(exact_t, P, R, W, engine="batched")
    )
    h = _batch_entry("h_batched_exact", n_batch, best_h, med_h, h_res, singles_exact)
    h.update(_hemicylinder_entry(P, R, W, len(singles_exact)))
    h["hemicylinder_tip_radius_m"] = TIP_RADIUS
    best_i, med_i, i_res = _batch_rounds(
        lambda: solve_contact_sets(convex_t, P, R, W, engine="batched", gradients=True)
    )
    i = _batch_entry("i_batched_gradients", n_batch, best_i, med_i, i_res, singles_convex)
    i["cost_vs_solve"] = best_i / best
    i["degenerate_rate"] = float(np.mean(i_res.degenerate))
    best_ie, _, ie_res = _batch_rounds(
        lambda: solve_contact_sets(exact_t, P, R, W, engine="batched", gradients=True)
    )
    i["exact_cost_vs_solve"] = best_ie / best_h
    i["exact_degenerate_rate"] = float(np.mean(ie_res.degenerate))
    return [g, h, i]


LATENCY_SIZES = (1, 4, 16, 64, 256)


def bench_latency(sizes=LATENCY_SIZES, rounds: int = 3) -> list[dict]:
    """Latency of one ``solve_contact_sets`` call on few rows, one-by-one ``solve`` beside it.

    For the convex (fixed patch), power-law and hemicylinder templates, with and without
    ``gradients=True``, warm (after the kernels are loaded): ``call_median_ms`` is the
    median over repeated calls on the first ``n`` benchmark grasps;
    ``one_by_one_ms`` the sum over the same grasps of one :func:`solve` each (each its
    fastest of ``rounds``), the baseline a planner would otherwise pay.
    """
    from grasps import grasp_problem_hemicylinder

    top = max(sizes)
    geo = [grasp_geometry(s) for s in range(top)]
    P = np.array([g[0] for g in geo])
    R = np.array([g[1] for g in geo])
    W = np.array([g[2] for g in geo])
    makers = {
        "fixed_patch": lambda s: grasp_problem(s, "fixed_patch"),
        "power_law": lambda s: grasp_problem(s, "power_law"),
        "hemicylinder": grasp_problem_hemicylinder,
    }
    out = []
    for kind, make in makers.items():
        t = make(0)
        solve_contact_sets(t, P[:8], R[:8], W[:8], engine="batched", gradients=True)
        solve(make(0))  # warm: the first solve of a structure loads its code
        single = []
        for s in range(top):
            p = make(s)
            times = []
            for _ in range(rounds):
                t0 = time.perf_counter()
                solve(p)
                times.append(time.perf_counter() - t0)
            single.append(min(times))
        for grads in (False, True):
            for n in sizes:
                calls = []
                for _ in range(max(5, min(50, 2000 // n))):
                    t0 = time.perf_counter()
                    solve_contact_sets(t, P[:n], R[:n], W[:n], engine="batched", gradients=grads)
                    calls.append(time.perf_counter() - t0)
                call = float(np.median(calls))
                base = float(np.sum(single[:n]))
                out.append(
                    {
                        "template": kind,
                        "gradients": grads,
                        "n": int(n),
                        "call_median_ms": call * 1e3,
                        "per_row_us": call / n * 1e6,
                        "one_by_one_ms": base * 1e3,
                        "speedup_vs_one_by_one": base / call,
                    }
                )
    return out


def machine() -> dict:
    import casadi
    import clarabel
    import cvxpy
    import scipy

    info = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "clarabel": clarabel.__version__,
        "cvxpy": cvxpy.__version__,
        "casadi": casadi.__version__,
    }
    try:
        info["load_average"] = list(os.getloadavg())
    except OSError:
        pass
    return info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="number of grasps (default 200)")
    ap.add_argument("--json", type=Path, default=None, help="write results to this file")
    ap.add_argument("--workers", type=int, default=2, help="processes for (f) (default 2)")
    ap.add_argument(
        "--repeat",
        type=int,
        default=None,
        help="(f): repeat the set (default: to about 4000 grasps)",
    )
    ap.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="(a)-(d): rounds over the grasps; a grasp's time is its fastest round (default 3; "
        "the first round alone is reported too)",
    )
    ap.add_argument("--skip-ipopt", action="store_true", help="leave out (e)")
    ap.add_argument(
        "--skip-objectives",
        action="store_true",
        help="leave out (d) for the other objectives and hemicylinders",
    )
    ap.add_argument(
        "--reliability",
        type=int,
        default=100,
        help="random grasps checked independently for the reliability counts (0: none)",
    )
    ap.add_argument(
        "--skip-latency",
        action="store_true",
        help="leave out the small-batch latency of solve_contact_sets",
    )
    ap.add_argument(
        "--batch-n",
        type=int,
        default=4000,
        help="(g)-(i): distinct seeded grasps per batched path (default 4000)",
    )
    ap.add_argument("--synthesis", action="store_true", help="add (j), grasp synthesis (minutes)")
    ap.add_argument(
        "--synthesis-starts", type=int, default=8, help="(j): starts per case (default 8)"
    )
    args = ap.parse_args(argv)
    if args.n < 1:
        ap.error("--n must be >= 1")
    if args.rounds < 1:
        ap.error("--rounds must be >= 1")
    ROUNDS[0] = args.rounds
    seeds = range(args.n)
    convex = [grasp_problem(s, "fixed_patch") for s in seeds]
    exact = [grasp_problem(s, "power_law") for s in seeds]
    geo = [grasp_geometry(s) for s in seeds]
    P = np.array([g[0] for g in geo])
    R = np.array([g[1] for g in geo])
    W = np.array([g[2] for g in geo])[:, None, :]
    t_start = time.perf_counter()
    results = [bench_a(convex), bench_b(convex)]
    c, c_sols = bench_c(convex)
    d, seq = bench_d(exact)
    results += [c, d]
    if not args.skip_objectives:
        results += bench_d_objectives(args.n)
    if not args.skip_ipopt:
        results.append(bench_e(exact, seq))
    repeat = args.repeat or max(1, round(4000 / args.n))
    results.append(bench_f(convex[0], P, R, W, args.workers, repeat))
    results += bench_g_h_i(max(args.batch_n, args.n), c_sols, seq)
    naive = results[0]["median_us"]
    for r in results:
        r["ratio_vs_naive"] = r["median_us"] / naive
        r["speedup_vs_naive"] = naive / r["median_us"]
    report = {
        "benchmark": "grasp speed benchmark (benchmarks/run.py)",
        "grasps": args.n,
        "problem_set": "40 mm diameter sphere, thumb vs three fingers, 4.9 N + 0.03 N*m, "
        "RTV 1701 hemispheres R = 7.6 mm, mu = 0.8; convex paths: fixed patch at 2 N",
        "machine": machine(),
        "wall_time_s": time.perf_counter() - t_start,
        "results": results,
    }
    if not args.skip_latency:
        # sizes up to --n (at least 1 and 4 grasps), so that a small run stays small
        report["latency"] = bench_latency([s for s in LATENCY_SIZES if s <= max(4, args.n)])
        for r in report["latency"]:
            print(
                f"latency {r['template']:12s} gradients={r['gradients']!s:5s} n={r['n']:4d}: "
                f"{r['call_median_ms']:8.2f} ms per call, {r['one_by_one_ms']:8.2f} ms one "
                f"by one ({r['speedup_vs_one_by_one']:.1f}x)"
            )
    if args.reliability > 0:  # statuses checked by an independent NLP (benchmarks/reliability.py)
        from reliability import reliability_counts

        report["reliability"] = reliability_counts(args.reliability)
        rel = report["reliability"]
        print(
            f"reliability: {rel['grasps']} random grasps, {rel['false_optimal']} false optimal, "
            f"{rel['false_infeasible']} false infeasible, {rel['failed']} failed"
        )
    print(
        f"{'path':24s} {'median us':>10s} {'p90 us':>10s} {'success':>8s} "
        f"{'max resid':>10s} {'x naive':>8s}"
    )
    for r in results:
        res = r["max_residual"]
        print(
            f"{r['path']:24s} {r['median_us']:10.1f} {r['p90_us']:10.1f} "
            f"{100 * r['success_rate']:7.1f}% {res if res is not None else float('nan'):10.2e} "
            f"{r['speedup_vs_naive']:7.1f}x"
        )
    print(
        "first round alone (median us): "
        + ", ".join(
            f"{r['path'][0]} {r['first_round_median_us']:.0f}"
            for r in results
            if "first_round_median_us" in r
        )
    )
    print(
        f"(c) Clarabel's own solve_time: median {c['clarabel_solve_time_median_us']:.1f} us; "
        f"path / Clarabel = {c['ratio_vs_clarabel_solve_time']:.2f}; wall of its solve() call "
        f"{c['clarabel_call_wall_median_us']:.1f} us (path / call = "
        f"{c['ratio_vs_clarabel_call_wall']:.2f})"
    )
    print(
        f"(d) {d['conic_programs_median']:.0f} conic programs (max {d['conic_programs_max']}), "
        f"{d['not_converged']} verified but not converged; with a ProgramCache: median "
        f"{d['cached_median_us']:.0f} us"
    )
    for r in results:
        if "ratio_vs_newton_off" in r:
            print(
                f"({r['path']}) median {r['median_us']:.0f} us with the polish, "
                f"{r['newton_off_median_us']:.0f} us without (ratio "
                f"{r['ratio_vs_newton_off']:.2f}); polished {100 * r['polished_rate']:.0f}%, "
                f"max rel gap {r['max_rel_gap']}"
            )
    f = next(r for r in results if r["path"] == "f_batch_throughput")
    for r in results:
        if r["path"][0] in "ghi":
            r["rate_vs_naive"] = r["speedup_vs_naive"]
            print(
                f"({r['path'][0]}) {r['grasps_per_s']:.0f} grasps/s = "
                f"{r['rate_vs_naive']:.0f}x (a); "
                f"{100 * r['success_rate']:.1f}% optimal, max rel diff vs single "
                f"{r['max_rel_diff_vs_single']}, statuses identical {r['statuses_identical']}, "
                f"{r['fallback_rows']} rows to the reference path"
            )
    i = results[-1]
    print(
        f"(i) gradients cost {i['cost_vs_solve']:.2f}x the solve (exact: "
        f"{i['exact_cost_vs_solve']:.2f}x)"
    )
    h = results[-2]
    print(
        f"(h) hemicylinder {h['hemicylinder_grasps_per_s']:.0f} grasps/s batched "
        f"({h['hemicylinder_reference_grasps_per_s']:.0f} one by one), "
        f"{100 * h['hemicylinder_success_rate']:.1f}% optimal, max rel diff vs single "
        f"{h['hemicylinder_max_rel_diff_vs_single']}, statuses identical "
        f"{h['hemicylinder_statuses_identical']}, {h['hemicylinder_fallback_rows']} rows to "
        f"the reference path, tipping binds on {h['hemicylinder_tipping_rows']} rows"
    )
    print(
        f"(f) {f['grasps_per_second']:.0f} grasps/s on {f['workers']} processes, fastest of 3 "
        f"rounds (median round {f['median_round_grasps_per_second']:.0f}; "
        f"{f['serial_grasps_per_second']:.0f} serial)"
    )
    if not args.skip_ipopt:
        e = next(r for r in results if r["path"] == "e_ipopt_exact")
        print(
            f"(e) agreement with (d): max relative objective gap "
            f"{e['agreement_with_d_max_rel_gap']}"
        )
    if args.synthesis:  # (j): benchmarks/synthesis.py
        import synthesis as synth_bench

        rows = synth_bench.bench_j(args.synthesis_starts, args.synthesis_starts)
        report["synthesis"] = {"summary": synth_bench.summary(rows), "cases": rows}
        j = report["synthesis"]["summary"]
        print(
            f"(j) synthesis {j['synthesis_grasps_per_s']:.2f} verified grasps/s, "
            f"place_fingertips + solve {j['place_and_solve_grasps_per_s']:.2f} grasps/s; "
            f"torsional cases: best grasp's force / placed grasp's at most "
            f"{j['torsional_force_ratio_max']}"
        )
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
