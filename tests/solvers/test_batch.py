"""Batch API: same answers as one-by-one solves (serial, threads, arrays); benchmark smoke."""

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.errors import UnknownNameError, ValidationError
from grasp.grasping.problem import Contact, GraspProblem, contact_frame, pinch
from grasp.solvers import ClarabelProgram, solve
from grasp.solvers.batch import solve_batch, solve_contact_sets
from grasp.solvers.conic import Geometry, assemble, grasp_maps
from grasp.solvers.solution import residuals

ROOT = Path(__file__).resolve().parents[2]
TIP = Hemisphere(0.0076, "RTV 1701")
R = 0.02


def geometry(seed, k=4):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi)
    az = phi + np.array([0.0, np.pi - 0.7, np.pi, np.pi + 0.7])[:k] + rng.uniform(-0.25, 0.25, k)
    el = np.array([0.0, 0.35, 0.0, -0.35])[:k] + rng.uniform(-0.25, 0.25, k)
    P = R * np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    F = np.array([contact_frame(-p / R, [0, 0, 1]) for p in P])
    f = rng.normal(size=3)
    m = rng.normal(size=3)
    w = np.concatenate([4.9 * f / np.linalg.norm(f), 0.03 * m / np.linalg.norm(m)])
    return P, F, w


def grasp(seed, model="fixed_patch", k=4, **kw):
    P, F, w = geometry(seed, k)
    contacts = [
        Contact(
            f"c{i}",
            P[i],
            F[i],
            friction=0.8,
            model=model,
            fingertip=TIP,
            patch_force=2.0 if model.startswith("fixed") else None,
        )
        for i in range(k)
    ]
    return GraspProblem(contacts, wrench=w, **kw)


def same(a, b, tol=1e-7):
    assert a.status == b.status
    if a.found:
        assert a.objective == pytest.approx(b.objective, rel=tol, abs=tol)
        assert a.verify(1e-7).ok and b.verify(1e-7).ok


def test_solve_batch_matches_one_by_one_convex():
    problems = [grasp(s) for s in range(30)]
    batch = solve_batch(problems)
    assert len(batch) == 30
    for p, b in zip(problems, batch, strict=True):
        assert b.problem is p and b.solver == "clarabel" and b.extras["batch"]
        same(b, solve(p))


def test_thread_pool_gives_identical_results_and_matches_serial():
    problems = [grasp(s) for s in range(24)]
    serial = solve_batch(problems, chunk_size=6)
    with ThreadPoolExecutor(max_workers=3) as ex:
        threaded = solve_batch(problems, executor=ex, chunk_size=6)
        default_chunks = solve_batch(problems, executor=ex)
    for a, b, c, p in zip(serial, threaded, default_chunks, problems, strict=True):
        # same chunks -> the same programs -> the same numbers
        assert np.array_equal(a.wrenches_local, b.wrenches_local)
        same(c, a)
        same(c, solve(p))


def test_mixed_structures_objectives_and_methods():
    problems = [
        grasp(1),
        grasp(2, model="point"),
        grasp(3, k=3),
        grasp(4, objective="max_margin", normal_force_budget=20.0),
        grasp(5, objective="min_max_normal_force"),
        grasp(6, model="power_law"),
        grasp(7),
        pinch(0.04, friction=0.2, mass=1.0),
        grasp(8, objective="max_margin", normal_force_budget=20.0),
    ]
    for p, b in zip(problems, solve_batch(problems), strict=True):
        same(b, solve(p))
    for p, b in zip(problems[:5], solve_batch(problems[:5], "cvxpy"), strict=True):
        assert b.solver == "cvxpy"
        same(b, solve(p, method="cvxpy"), tol=1e-6)


def test_infeasible_in_batch():
    bad = grasp(9, normal_force_budget=0.5)  # 4.9 N cannot be held with 0.5 N in total
    ok = grasp(9)
    out = solve_batch([ok, bad, ok])
    assert [s.status for s in out] == ["optimal", "infeasible", "optimal"]
    assert out[1].message == solve(bad).message


def test_contact_sets_arrays_match_problems():
    n = 40
    geo = [geometry(s) for s in range(n)]
    P = np.array([g[0] for g in geo])
    F = np.array([g[1] for g in geo])
    W = np.array([g[2] for g in geo])
    template = grasp(0)
    res = solve_contact_sets(template, P, F, W, engine="clarabel")
    assert len(res) == n and np.all(res.found)
    assert np.nanmax(res.residual) <= 1e-7
    ref = [solve(grasp(s)) for s in range(n)]
    assert res.objective == pytest.approx([s.objective for s in ref], rel=1e-7)
    with ThreadPoolExecutor(2) as ex:
        par = solve_contact_sets(template, P, F, W, executor=ex, chunk_size=7)
    assert par.objective == pytest.approx(res.objective, rel=1e-7)
    assert np.all(res.clarabel_solve_time > 0) and np.all(res.iterations > 0)


def test_vectorised_geometry_and_residual_equal_solution_verify():
    for s in range(10):
        p = grasp(s, objective="max_margin", normal_force_budget=15.0) if s % 2 else grasp(s)
        sol = solve(p)
        P = np.array([c.point_world for c in p.contacts])
        F = np.array([c.frame_world for c in p.contacts])
        G = grasp_maps(P, F, p.origin_world)
        for i in range(p.n_contacts):
            assert np.allclose(G[i], p.contact_map(i), atol=1e-15)
        geo = Geometry(G, p.length_scale, p.external_wrenches)
        mine = residuals(p, sol.wrenches_local, sol.scale, 1e-7, geo)
        r = sol.verify()
        for a, b in zip(mine.to_dict().values(), r.to_dict().values(), strict=True):
            assert a == pytest.approx(b, abs=1e-12)
        # the reference: per-contact maps, one contact at a time
        eq = 0.0
        for k in range(p.n_cases):
            e = p.equilibrium_residual(sol.wrenches_local[k], k, sol.scale)
            eq = max(eq, np.linalg.norm(e[:3]), np.linalg.norm(e[3:]) / p.length_scale)
        assert r.equilibrium == pytest.approx(eq, abs=1e-12)
        con = max(m.violation(w) for m, w in zip(p.models, sol.wrenches_local[0], strict=True))
        assert r.contact == pytest.approx(max(con, 0.0), abs=1e-12)


def test_value_only_update_equals_full_assembly():
    prog = ClarabelProgram(grasp(0))
    for s in (1, 2, 3):
        p = grasp(s)
        assert prog.update(p)  # same structure: values only
        d, ref = prog.data, assemble(p, prog.specs)
        assert d.pattern == ref.pattern
        np.testing.assert_allclose(d.A.data, ref.A.data, rtol=0, atol=1e-15)
        np.testing.assert_allclose(d.b, ref.b, rtol=0, atol=1e-15)
    other = grasp(1, model="point")
    assert not prog.update(other)  # another structure: rebuilt
    same(prog.to_solution(prog.solve()), solve(other))
    back = grasp(2)
    assert not prog.update(back)
    same(prog.to_solution(prog.solve()), solve(back))
    assert prog.rebuilds == 2 and prog.updates == 3


def test_hand_problems_fall_back_and_match():
    from grasp.grasping.build import load_problem

    p = load_problem(ROOT / "problems" / "allegro-sphere.toml")
    if not p.convex:
        p = GraspProblem(
            [
                Contact(
                    c.name,
                    c.point_world,
                    c.frame_world,
                    c.friction,
                    "fixed_patch",
                    TIP,
                    patch_force=2.0,
                    jacobian=c.jacobian,
                )
                for c in p.contacts
            ],
            wrench=p.wrench,
            mass=p.mass,
            torque_limits=p.torque_limits,
        )
    out = solve_batch([p, p])
    for b in out:
        same(b, solve(p))


def test_errors():
    with pytest.raises(UnknownNameError):
        solve_batch([grasp(0)], "nope")
    with pytest.raises(ValidationError):
        solve_batch([grasp(0), "not a problem"])
    assert solve_batch([]) == []
    with pytest.raises(ValidationError, match="points_world"):
        solve_contact_sets(grasp(0), np.zeros((2, 3, 3)), np.zeros((2, 3, 3, 3)))
    # variable patches are solved in batch since issue 14, for min_normal_force
    margin = grasp(0, model="power_law", objective="max_margin", normal_force_budget=20.0)
    P0, F0, _ = geometry(0)
    with pytest.raises(ValidationError, match="convex"):
        solve_contact_sets(margin, P0[None], F0[None])


def _benchmark(script: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``benchmarks/<script>`` with ``args`` in a fresh interpreter."""
    return subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_compare_benchmark_against_the_same_tree(tmp_path):
    """benchmarks/compare.py loads two versions in one process: the tree against itself
    gives every answer equal and both versions' own grasps (a wrong import would not)."""
    out = tmp_path / "compare.json"
    # a small batch: the default 1000 grasps per batched path take a minute
    run = _benchmark(
        "compare.py", "--tree", str(ROOT), "--n", "4", "--rounds", "2", "--batch-n", "100",
        "--json", str(out),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    data = json.loads(out.read_text())
    for path in ("c_clarabel_fast", "d_exact_power_law", "d_hemicylinder"):
        r = data[path]
        assert r["n"] == 4 and r["same_answers"] == 4, r
        assert all(t > 0.0 for t in r["median_us"].values()) and r["ratio"] > 0.0
    bad = _benchmark("compare.py", "--tree", str(tmp_path), timeout=60)
    assert bad.returncode != 0 and "no grasp/ package" in bad.stderr


def test_benchmark_smoke(tmp_path):
    out = tmp_path / "bench.json"
    # a small batch for (g)-(i): the hemicylinder batch's rows on the contact wrench cone's
    # coupling rows go to the reference path (the kernel has no such rows), about 25 times
    # the kernel's time per grasp, so the default 4000 grasps take minutes
    run = _benchmark("run.py", "--n", "3", "--repeat", "2", "--batch-n", "200", "--json", str(out))
    assert run.returncode == 0, run.stderr
    data = json.loads(out.read_text())
    paths = [r["path"] for r in data["results"]]
    assert paths == [
        "a_cvxpy_new_problem",
        "b_cvxpy_parameters",
        "c_clarabel_fast",
        "d_exact_power_law",
        "d_min_max_normal_force",
        "d_max_margin",
        "d_hemicylinder",
        "d_min_joint_effort",
        "e_ipopt_exact",
        "f_batch_throughput",
        "g_batched_convex",
        "h_batched_exact",
        "i_batched_gradients",
    ]
    for r in data["results"]:
        assert {
            "path",
            "median_us",
            "p90_us",
            "success_rate",
            "max_residual",
            "ratio_vs_naive",
        } <= set(r)
        assert 0.0 <= r["success_rate"] <= 1.0
    c = data["results"][2]
    assert c["clarabel_solve_time_median_us"] > 0
    for r in data["results"][10:]:  # the batched paths (issue 14)
        assert {"grasps_per_s", "max_rel_diff_vs_single", "statuses_identical"} <= set(r)
        assert r["statuses_identical"] and r["max_rel_diff_vs_single"] <= 1e-6
    assert {"python", "clarabel", "cvxpy"} <= set(data["machine"])


def test_program_cache_is_shared_safely_by_threads():
    from grasp.solvers.sequential import ProgramCache

    problems = [grasp(s, model="power_law") for s in range(12)]
    ref = [solve(p) for p in problems]
    cache = ProgramCache()
    with ThreadPoolExecutor(max_workers=3) as ex:
        out = list(ex.map(lambda p: solve(p, cache=cache), problems))
    for a, b in zip(out, ref, strict=True):
        same(a, b)
        assert a.converged
    # one program per solve (the start), a second where the polish falls back to the
    # restricted steps
    takes = cache.hits + cache.misses
    assert cache.hits > 0 and len(problems) <= takes <= 2 * len(problems)


def test_vectorised_values_and_checks_equal_the_per_grasp_ones():
    import dataclasses

    from grasp.contact.models import violations
    from grasp.solvers import conic
    from grasp.solvers.solution import residuals_many

    base = grasp(0, normal_force_budget=12.0)
    template = dataclasses.replace(
        base,
        contacts=[
            dataclasses.replace(c, model=c.wrench_model, normal_force_bounds=(0.05, 6.0))
            for c in base.contacts
        ],
    )
    geos = [geometry(s) for s in range(1, 9)]
    P = np.array([g[0] for g in geos])
    F = np.array([g[1] for g in geos])
    loads = np.array([[g[2]] for g in geos])
    o = template.origin_world
    G = grasp_maps(P, F, o)
    Ls = np.maximum(np.sqrt(((P - o) ** 2).sum(axis=2).max(axis=1)), 1e-3)
    prog = ClarabelProgram(template)
    A, b = conic.values_many(prog.structure, template, prog.spec_arrays, G, Ls, loads)
    rng = np.random.default_rng(1)
    W = rng.normal(size=(8, 1, 4, 6)) * [1, 1, 1, 1e-3, 1e-3, 1e-3]
    W[..., 2] = np.abs(W[..., 2])
    scales = rng.uniform(0.5, 2.0, 8)
    many = residuals_many(template, W, scales, G, Ls, loads)
    for g in range(8):
        geo = Geometry(G[g], float(Ls[g]), loads[g])
        one = conic.values(prog.structure, template, prog.specs, geo, arrays=prog.spec_arrays)
        np.testing.assert_array_equal(A[g], one.A)
        np.testing.assert_array_equal(b[g], one.b)
        r = residuals(template, W[g], scales[g], 1e-7, geo)
        assert many[g] == pytest.approx(max(r.equilibrium, r.contact), rel=1e-12)
    # the vectorised exact violations equal each model's own, for every model kind
    tip = Hemisphere(0.0076, "RTV 1701")
    from grasp.contact.fingertips import Hemicylinder
    from grasp.contact.models import FixedPatch, HemicylinderPatch, PointContact, PowerLawPatch

    models = [
        PointContact(0.8),
        FixedPatch(0.7, 0.002),
        FixedPatch(0.5, 0.003, coupling="linear"),
        PowerLawPatch(0.9, tip),
        HemicylinderPatch(0.6, Hemicylinder(0.0076, 0.0152, "RTV 1701")),
    ]
    Wm = rng.normal(size=(40, 2, 5, 6)) * [1, 1, 1, 1e-3, 1e-3, 3e-3]
    Wm[..., 2] *= rng.choice([1.0, -1.0, 0.0], size=Wm.shape[:-1], p=[0.8, 0.1, 0.1])
    V = violations(models, Wm)
    for a in range(40):
        for c in range(2):
            for i, m in enumerate(models):
                assert V[a, c, i] == pytest.approx(m.violation(Wm[a, c, i]), rel=1e-12, abs=1e-15)


def test_answers_guard_rail_finds_a_changed_answer(tmp_path):
    """benchmarks/answers.py: a record agrees with itself, and one changed wrench entry
    (1e-6 relative) or status makes compare list that key and exit 1."""
    import json

    rec = tmp_path / "a.json"
    run = _benchmark(
        "answers.py", "record", str(rec), "--n", "2", "--hemicylinders", "1", "--no-bundled"
    )
    assert run.returncode == 0, run.stderr[-2000:]
    answers = json.loads(rec.read_text())
    assert len(answers) == 2 * 4 + 1
    assert all(a["status"] == "optimal" for a in answers.values())
    same = _benchmark("answers.py", "compare", str(rec), str(rec))
    assert same.returncode == 0 and "9 of 9 answers agree" in same.stdout
    key = "power_law/min_normal_force/1"
    w = [float(v) for v in answers[key]["wrenches"]]
    k = max(range(len(w)), key=lambda i: abs(w[i]))
    w[k] *= 1.0 + 1e-6
    answers[key]["wrenches"] = [repr(v) for v in w]
    answers["fixed_patch/0"]["status"] = "failed"
    changed = tmp_path / "b.json"
    changed.write_text(json.dumps(answers))
    diff = _benchmark("answers.py", "compare", str(rec), str(changed))
    assert diff.returncode == 1
    assert "7 of 9 answers agree" in diff.stdout
    assert key in diff.stdout and "fixed_patch/0: optimal -> failed" in diff.stdout
