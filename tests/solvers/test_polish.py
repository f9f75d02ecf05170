"""The Newton polish of the exact KKT system (grasp.solvers.polish) against independent methods.

Every comparison is with a method that does not use the polish: the sequential conic method
alone (``newton=False``), Clarabel on convex models, IPOPT, and the exact constraint values.
"""

import concurrent.futures
import dataclasses

import numpy as np
import pytest
from test_random_grasps import random_grasp

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, contact_frame, pinch
from grasp.solvers import polish, solve
from grasp.solvers.clarabel import ClarabelProgram
from grasp.solvers.conic import Geometry

TIP = Hemisphere(0.0076, "RTV 1701")


def _sphere_grasp(seed: int, models=("power_law",) * 4, cases: int = 1) -> GraspProblem:
    """Thumb against three fingers on a 40 mm sphere (the benchmark's layout), K load cases."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, 2 * np.pi)
    az = [phi, phi + np.pi - 0.7, phi + np.pi, phi + np.pi + 0.7]
    el = [0.0, 0.35, 0.0, -0.35]
    contacts = []
    for i, (a, e) in enumerate(zip(az, el, strict=True)):
        a += rng.uniform(-0.25, 0.25)
        e += rng.uniform(-0.25, 0.25)
        p = 0.02 * np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        model = models[i]
        contacts.append(
            Contact(
                f"c{i}",
                p,
                contact_frame(-p / 0.02, [0, 0, 1]),
                friction=0.8,
                model=model,
                fingertip=TIP if model != "point" else None,
                patch_force=2.0 if model == "fixed_patch" else None,
            )
        )
    loads = []
    for _ in range(cases):
        f = rng.normal(size=3)
        m = rng.normal(size=3)
        loads.append(np.r_[4.9 * f / np.linalg.norm(f), 0.03 * m / np.linalg.norm(m)])
    return GraspProblem(contacts, wrench=np.array(loads) if cases > 1 else loads[0])


def _utilisation(sol):
    p = sol.problem
    return np.array(
        [
            [m.utilisation(sol.wrenches_local[kk, i]) for i, m in enumerate(p.models)]
            for kk in range(p.n_cases)
        ]
    )


def test_polish_agrees_with_the_sequential_method_alone():
    polished, gaps = 0, []
    for seed in range(40):
        p = _sphere_grasp(seed)
        fast = solve(p, method="sequential")
        slow = solve(p, method="sequential", newton=False)
        assert fast.converged and slow.converged, seed
        assert fast.verify(1e-7).ok, seed
        gaps.append(abs(fast.objective - slow.objective) / slow.objective)
        if fast.extras["newton"] is not None:
            polished += 1
            assert fast.iterations == 1 or fast.iterations == 2, seed  # start (+ one step)
    # both reach the same KKT points; the polish ends most solves
    assert max(gaps) < 1e-7, max(gaps)
    assert polished >= 32, polished


def test_polished_point_is_on_the_exact_limit_or_released():
    checked = 0
    for seed in range(10):
        p = _sphere_grasp(seed)
        sol = solve(p)
        if sol.extras["newton"] is None:
            continue
        checked += 1
        util = _utilisation(sol)[0]
        released = set(sol.extras["newton"]["released"][0])
        on_limit = 0
        for i, u in enumerate(util):
            if i in released:
                assert np.all(sol.wrenches_local[0, i] == 0.0)
            else:
                # within the exact (power-law) limit, most contacts exactly on it
                assert u <= 1.0 + 1e-9, (seed, i, u)
                on_limit += abs(u - 1.0) < 1e-8
        assert on_limit >= 2, seed
        assert sol.extras["newton"]["kkt_residual"] < 1e-8
    print(f"\npolished {checked} of 10")
    assert checked >= 10, checked  # a floor (issue 25); measured 10 of 10


def test_polish_of_a_convex_problem_matches_clarabel():
    # fixed patch and point contacts are convex: Clarabel's optimum is the reference
    compared = 0
    for seed in range(8):
        p = _sphere_grasp(seed, models=("fixed_patch", "point", "fixed_patch", "point"))
        ref = solve(p, method="clarabel")
        geo = Geometry.of(p)
        prog = ClarabelProgram(p, geometry=geo, settings={"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6})
        start = prog.wrenches(prog.solve().x)
        pol = polish.polish(p, start, geo)
        if pol is None:
            continue
        compared += 1
        obj = float(pol.wrenches[..., 2].sum())
        assert abs(obj - ref.objective) <= 1e-7 * ref.objective, (seed, obj, ref.objective)
        # point contacts carry no torsion
        assert np.all(pol.wrenches[0, [1, 3], 5] == 0.0)
    print(f"\ncompared {compared} of 8")
    assert compared >= 8, compared  # a floor (issue 25); measured 8 of 8


def test_wrong_guesses_on_convex_problems_never_certify_a_worse_point():
    # convex (fixed patch): every KKT point is the global optimum, so whatever the polish
    # certifies from a wrong guess (one contact released) must be Clarabel's optimum
    import dataclasses

    rng = np.random.default_rng(0)
    certified = 0
    for seed in range(60):
        p = _sphere_grasp(seed, models=("fixed_patch",) * 4)
        w = p.external_wrenches[0].copy()
        w[3:] *= 4.0  # a large twist makes the patches' torsion matter
        p = dataclasses.replace(p, wrench=w)
        ref = solve(p, method="clarabel")
        if not ref.found:
            continue
        guess = ref.wrenches_local.copy()
        guess[0, rng.integers(4)] = 0.0
        pol = polish.polish(p, guess, Geometry.of(p))
        if pol is None:
            continue
        certified += 1
        assert pol.wrenches[..., 2].sum() <= ref.objective * (1 + 1e-7), seed
    assert certified >= 5


def test_mixed_models_and_several_load_cases():
    for seed in range(6):
        p = _sphere_grasp(seed, models=("power_law", "point", "power_law", "fixed_patch"), cases=3)
        fast = solve(p)
        slow = solve(p, newton=False)
        assert fast.verify(1e-7).ok and fast.converged
        assert abs(fast.objective - slow.objective) <= 1e-7 * slow.objective, seed


def test_agreement_with_ipopt_where_it_converges():
    agree = tried = 0
    for seed in range(15):
        p = _sphere_grasp(seed)
        fast = solve(p)
        ip = solve(p, method="ipopt", warm_start=False)
        if ip.status != "optimal":
            continue
        tried += 1
        agree += abs(ip.objective - fast.objective) <= 1e-6 * fast.objective
    assert tried >= 8 and agree == tried, (agree, tried)


def test_active_torque_limits_of_a_hand():
    import dataclasses
    from pathlib import Path

    from grasp.grasping.build import load_problem

    root = Path(__file__).resolve().parents[2]
    # symmetric limits on the contacts' part: the links' weight left out (no offset)
    base = dataclasses.replace(
        load_problem(root / "problems" / "allegro-sphere.toml"), joint_torque_offset=None
    )
    tau = solve(base).joint_torques
    polished = 0
    for j in (0, 1, 2, 8):  # joints whose limit can bind without making the grasp infeasible
        limits = np.full(base.n_joints, 0.7)
        limits[j] = 0.7 * abs(tau[j])
        p = dataclasses.replace(base, torque_limits=limits)
        fast, slow = solve(p), solve(p, newton=False)
        assert fast.status == slow.status == "optimal", j
        assert fast.verify(1e-7).ok and fast.converged
        # the limit binds, and both methods reach the same optimum
        assert abs(fast.joint_torques[j]) == pytest.approx(limits[j], rel=1e-6)
        assert fast.objective == pytest.approx(slow.objective, rel=1e-8)
        polished += fast.extras["newton"] is not None
    assert polished >= 3


def test_normal_force_bounds_and_budget():
    import dataclasses

    polished = 0
    for seed in range(12):
        g = _sphere_grasp(seed)
        contacts = [
            dataclasses.replace(c, model=c.wrench_model, normal_force_bounds=(0.3, 3.0))
            for c in g.contacts
        ]
        p = dataclasses.replace(g, contacts=contacts, normal_force_budget=20.0)
        fast, slow = solve(p), solve(p, newton=False)
        assert fast.status == slow.status, seed
        if not slow.found:
            continue
        assert fast.verify(1e-7).ok and fast.converged, seed
        assert fast.normal_forces.min() >= 0.3 - 1e-9 and fast.normal_forces.max() <= 3.0 + 1e-9
        assert fast.objective == pytest.approx(slow.objective, rel=1e-7), seed
        polished += fast.extras["newton"] is not None
    assert polished >= 6


def test_out_of_scope_problems_use_the_sequential_steps():
    # kinds without a polish law: a hemicylinder whose pressure profile has no symbolic
    # arm (k = 3), and the fixed patch's linear coupling mixed with power-law patches
    tip = Hemicylinder(0.0076, 0.0152, "RTV 1701", pressure=3.0)
    hemi = pinch(0.04, model="hemicylinder", fingertip=tip, wrench=[0, 0, 0, 0.02, 0, 0])
    g = _sphere_grasp(1)
    linear = dataclasses.replace(
        g,
        contacts=[
            dataclasses.replace(c, model="fixed_patch_linear", patch_force=2.0) if i == 0 else c
            for i, c in enumerate(g.contacts)
        ],
    )
    for p in (hemi, linear):
        assert not polish.applicable(p)
        sol = solve(p)
        assert sol.found and sol.extras["newton"] is None
    assert polish.applicable(_sphere_grasp(0))


def test_fallback_when_the_guess_cannot_be_certified():
    # random 3-4 contact grasps include inactive and released contacts; whatever the polish
    # does, the answer equals the sequential method's
    fallbacks = 0
    for seed in range(30):
        p = random_grasp(seed)
        fast = solve(p)
        slow = solve(p, newton=False)
        assert fast.converged and fast.verify(1e-7).ok, seed
        assert abs(fast.objective - slow.objective) <= 1e-7 * slow.objective, seed
        fallbacks += fast.extras["newton"] is None
    assert fallbacks < 30


def test_polish_rejects_a_bad_guess_instead_of_answering():
    p = _sphere_grasp(3)
    geo = Geometry.of(p)
    # a guess that presses nothing cannot be polished
    assert polish.polish(p, np.zeros((1, 4, 6)), geo) is None
    # a guess far from any solution is either certified (then exact) or rejected
    rng = np.random.default_rng(0)
    for _ in range(5):
        W = np.zeros((1, 4, 6))
        W[0, :, 2] = rng.uniform(0.1, 5.0, 4)
        pol = polish.polish(p, W, geo)
        if pol is not None:
            ref = solve(p, newton=False)
            assert abs(pol.wrenches[..., 2].sum() - ref.objective) <= 1e-6 * ref.objective


def test_threads_give_the_serial_answers():
    probs = [_sphere_grasp(seed) for seed in range(12)]
    serial = [solve(p).wrenches_local for p in probs]
    with concurrent.futures.ThreadPoolExecutor(max_workers=3) as pool:
        threaded = list(pool.map(lambda p: solve(p).wrenches_local, probs))
    for a, b in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("seed", [0, 5])
def test_newton_option_off_reproduces_the_pure_sequential_path(seed):
    p = _sphere_grasp(seed)
    sol = solve(p, newton=False)
    assert sol.extras["newton"] is None and sol.iterations >= 2


@pytest.mark.parametrize("objective", ["min_normal_force", "min_max_normal_force", "max_margin"])
def test_arrays_changed_in_place_get_fresh_rows(objective):
    """A problem whose arrays change in place after a solve: its next solve is polished on
    the new numbers, bit for bit the solve of a fresh problem with those numbers (the
    polish keeps one solve's rows; before, the second solve reused the first's rows, the
    polish failed its exact check and the sequential method answered, up to 2e-9 away)."""
    budget = 30.0 if objective == "max_margin" else None
    for seed in (1, 2):
        p = dataclasses.replace(
            _sphere_grasp(seed), objective=objective, normal_force_budget=budget
        )
        first = solve(p, method="sequential")
        assert first.status == "optimal" and "newton" in first.extras
        w = p.external_wrenches.copy()
        w[:, 3:] *= -0.8  # same force scale, other equilibrium rows
        w[:, 0] *= -1.0
        p.external_wrenches[:] = w
        p.contacts[0].point_world[:] *= 1.01  # and another grasp map
        again = solve(p, method="sequential")
        fresh = GraspProblem(
            [dataclasses.replace(c, point_world=c.point_world.copy()) for c in p.contacts],
            wrench=w,
            objective=objective,
            normal_force_budget=budget,
        )
        ref = solve(fresh, method="sequential")
        assert again.status == ref.status == "optimal"
        assert "newton" in again.extras and "newton" in ref.extras
        assert again.extras["conic_programs"] == ref.extras["conic_programs"]
        assert again.objective == ref.objective
        np.testing.assert_array_equal(again.wrenches_local, ref.wrenches_local)
        assert abs(again.objective - first.objective) > 1e-6 * abs(first.objective)


def _mixed_kinds(objective: str):
    """Problems with point, fixed-patch, power-law (two load cases) and hemicylinder
    contacts for ``objective``, and the budget ``max_margin`` needs (else None)."""
    from pathlib import Path

    from grasp.grasping.build import load_problem

    root = Path(__file__).resolve().parents[2] / "problems"
    problems = [
        _sphere_grasp(3, ("point", "fixed_patch", "power_law", "power_law"), cases=2),
        load_problem(root / "tripod-hemicylinder.toml"),
    ]
    return problems, 40.0 if objective == "max_margin" else None


@pytest.mark.parametrize("objective", ["min_normal_force", "min_max_normal_force", "max_margin"])
def test_block_wrenches_are_the_selection_products(objective):
    """The compiled function's wrenches (``newton.wrench_entries``, element by element) are
    ``S0 (ē x)`` with round-off entries set to zero, bit for bit; point, fixed-patch,
    power-law and hemicylinder contacts, one or two load cases. The laws' parts are shared
    by layouts of the same laws and objective, not across objectives."""
    import casadi as ca

    from grasp.solvers.conic import force_scale_of
    from grasp.solvers.polish import newton
    from grasp.solvers.polish.block import Block, Layout, _linear_rows, contact_laws

    rng = np.random.default_rng(7)
    problems, budget = _mixed_kinds(objective)
    tipping = 0
    for p in problems:
        p = dataclasses.replace(p, objective=objective, normal_force_budget=budget)
        geo = Geometry.of(p)
        laws = contact_laws(p)
        assert laws is not None
        tipping += sum(cl.law.tipping for cl in laws)
        scale = force_scale_of(p, geo)
        groups = [list(range(p.n_cases))] if objective != "min_normal_force" else [[0]]
        for cases in groups:
            lay = Layout(p, geo, laws, cases, _linear_rows(p), scale)
            again = Layout(p, geo, laws, cases, _linear_rows(p), scale)
            assert again.S0 is lay.S0 and again.par is lay.par
            other = (
                "min_normal_force" if objective != "min_normal_force" else "min_max_normal_force"
            )
            lay_o = Layout(
                dataclasses.replace(p, objective=other), geo, laws, cases, _linear_rows(p), scale
            )
            assert lay_o.S0 is not lay.S0
            W0 = rng.normal(size=(p.n_cases, p.n_contacts, 6))
            W0[..., 2] = rng.uniform(0.5, 3.0, size=W0.shape[:2])
            blk = Block(lay, W0, None)
            x = rng.normal(size=lay.N) * 2.0
            x[::5] = 1e-17  # round-off entries: set to zero
            ref = lay.S0 @ (blk.cols * x)
            ref[np.abs(ref) < 1e-15 * blk.check_scale] = 0.0
            ref = ref[: 6 * len(lay.laws)].reshape(len(cases), p.n_contacts, 6)
            ev = newton.Evaluator(lay.key)
            blk.write(ev)
            sym = newton._Sym(lay.key)
            fn = ca.Function("w", [sym.x, sym.P], [newton.wrench_entries(lay.key, sym.x, sym.part)])
            W = np.array(fn(x, ev.inp)).reshape(ref.shape)
            np.testing.assert_array_equal(W, ref)
            assert np.count_nonzero(ref == 0.0) > 0
    assert tipping > 0


@pytest.mark.parametrize("objective", ["min_normal_force", "min_max_normal_force", "max_margin"])
def test_compiled_equilibrium_rows_are_the_numpy_rows(objective):
    """The compiled function builds ``E`` from the raw grasp maps: bit for bit the numpy
    rows ``Layout.equilibrium()`` times ``ē``, and ``E x − d`` is the equilibrium residual
    ``Σ_i G_i w_i + s w_k (+ w_fixed)`` of the unknowns' wrenches, moment rows over ``L``;
    point, fixed-patch, power-law and hemicylinder contacts, one or two load cases."""
    import casadi as ca

    from grasp.solvers.conic import force_scale_of
    from grasp.solvers.polish import newton
    from grasp.solvers.polish.block import Block, Layout, _linear_rows, contact_laws

    rng = np.random.default_rng(11)
    problems, budget = _mixed_kinds(objective)
    for p in problems:
        p = dataclasses.replace(p, objective=objective, normal_force_budget=budget)
        geo = Geometry.of(p)
        if objective == "max_margin":  # a load that the margin does not scale
            geo = Geometry(geo.G, geo.length_scale, geo.loads, 0.3 * geo.loads[::-1])
        laws = contact_laws(p)
        scale = force_scale_of(p, geo)
        groups = [list(range(p.n_cases))] if objective != "min_normal_force" else [[0], [1]]
        for cases in groups[: p.n_cases]:
            lay = Layout(p, geo, laws, cases, _linear_rows(p), scale)
            W0 = rng.normal(size=(p.n_cases, p.n_contacts, 6))
            W0[..., 2] = rng.uniform(0.5, 3.0, size=W0.shape[:2])
            blk = Block(lay, W0, 0.7 if lay.ne else None)
            ev = newton.Evaluator(lay.key)
            blk.write(ev)
            sym = newton._Sym(lay.key)
            E = np.array(sym.rows()(ev.inp)).reshape(6 * len(cases), lay.N)  # row-major
            fn = ca.Function("eq", [sym.x, sym.P, sym.E_in], [sym.parts[4]])  # E x − d
            x = rng.normal(size=lay.N)
            eq = np.array(fn(x, ev.inp, E.ravel())).ravel()
            np.testing.assert_array_equal(E, lay.equilibrium() * np.array(blk.cols))
            # the residual from the wrenches, independently of E
            W = (lay.S0 @ (np.array(blk.cols) * x))[: 6 * len(lay.laws)]
            W = W.reshape(len(cases), p.n_contacts, 6)
            s = x[-1] / scale if objective == "max_margin" else 1.0
            rs = np.array([1.0] * 3 + [1.0 / geo.length_scale] * 3)
            for c, kk in enumerate(cases):
                res = np.einsum("irj,ij->r", geo.G, W[c]) + s * geo.loads[kk]
                if objective == "max_margin":
                    res = res + geo.fixed[kk]
                np.testing.assert_allclose(
                    eq[6 * c : 6 * c + 6], rs * res, rtol=0, atol=1e-12 * scale
                )


@pytest.mark.parametrize("released", [False, True])
def test_first_guess_masks_are_the_general_masks(released):
    """The first guess's masks and unknowns (``_Pattern.values``, ``_Pattern.x``) are
    exactly what ``_masks`` writes into the input for its pattern, and hold as many
    unknowns as counted here from the contacts (a released one: all its unknowns; one
    without torsion: its torsion unknown), with and without a released contact; point,
    fixed-patch, power-law and hemicylinder contacts. The checks' table lists the non-empty
    check outputs in the order they are tried."""
    from pathlib import Path

    from grasp.grasping.build import load_problem
    from grasp.solvers.conic import force_scale_of
    from grasp.solvers.polish import active_set, newton
    from grasp.solvers.polish.block import Block, Layout, _linear_rows, contact_laws

    root = Path(__file__).resolve().parents[2] / "problems"
    problems = [
        _sphere_grasp(5, ("point", "fixed_patch", "power_law", "power_law")),
        load_problem(root / "tripod-hemicylinder.toml"),
    ]
    rng = np.random.default_rng(3)
    for p in problems:
        geo = Geometry.of(p)
        laws = contact_laws(p)
        lay = Layout(p, geo, laws, [0], _linear_rows(p), force_scale_of(p, geo))
        W0 = rng.normal(size=(1, p.n_contacts, 6)) * 0.1
        W0[..., 2] = rng.uniform(0.5, 3.0, size=(1, p.n_contacts))
        if released:
            W0[0, 1, 2] = 1e-6  # below RELEASE_FRACTION of the largest
        blk = Block(lay, W0, None)
        pat = active_set._Pattern(blk)
        assert (0 in pat.state) == released
        ev = newton.Evaluator(lay.key)
        x = list(blk.x0_list)
        active_set._masks(blk, pat, x, ev)
        assert ev.inp[ev._pattern :].tolist() == [float(v) for v in pat.values]
        assert x == pat.x
        held = sum(
            w if st == 0 else (0 if tors else 1)
            for w, st, tors in zip(lay.widths, pat.state, lay.torsion, strict=True)
        )
        assert sum(pat.values[: lay.N]) == held  # released: all its unknowns; no torsion: t
        names = ("sizes", "tip_sizes", "row_sizes", "over", "tip_over", "row_over")
        want = [ev.out_at[n] for n in names if ev.out_at[n][1]]
        assert [(a, b - a) for a, b, *_ in ev.checks] == want
        fz = [x[off + 2] for off in lay.offsets]
        if lay.fz_at is not None:
            assert x[lay.fz_at] == fz


def test_float_arm_is_the_formulations_arm():
    """``ContactLaw.arm`` (the polish's start): bit for bit ``float(polish_arm(form, f,
    params))`` of the contact's formulation at float forces, for power-law and fixed-patch
    laws (written directly) and hemicylinders (their own ``polish_arm``)."""
    from pathlib import Path

    from grasp.grasping.build import load_problem
    from grasp.solvers.polish.block import contact_laws

    root = Path(__file__).resolve().parents[2] / "problems"
    p = _sphere_grasp(2, ("fixed_patch", "fixed_patch", "power_law", "power_law"))
    laws = contact_laws(p) + contact_laws(load_problem(root / "tripod-hemicylinder.toml"))
    forces = [1e-9, 3e-4, 0.37, 1.0, 2.5, 41.0]
    checked = 0
    for cl in laws:
        form, law = cl.formulation, cl.law
        for f in forces:
            want = float(form.polish_arm(law.form, f, law.params))
            assert form.polish_arm_of_float(law.form, law.params)(f) == want
            if form.polish_arm_is_cheap:
                assert cl.arm(f) == want
                checked += 1
            else:  # the model's own arm (a Gauss rule), to round-off
                assert cl.arm(f) == pytest.approx(want, rel=1e-12)
    assert checked == 4 * len(forces)
