"""The planner engine: the batched core against one-by-one solves, gradients against
central finite differences (THEORY §8), for point, fixed-patch, power-law and hemicylinder
templates, single- and multi-case."""

import dataclasses

import numpy as np
import pytest
from test_batch import geometry, grasp

from grasp.contact.fingertips import Hemicylinder
from grasp.errors import UnknownNameError, ValidationError
from grasp.grasping.problem import Contact, GraspProblem, pinch
from grasp.solvers import solve
from grasp.solvers.batch import solve_contact_sets

pytest.importorskip("numba")  # the grasp[engine] extra; CI installs it with grasp[test]

CYL = Hemicylinder(0.0076, 0.0152, "RTV 1701")
TIGHT = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


def arrays(seeds, k=4):
    geo = [geometry(s, k) for s in seeds]
    return (np.array([g[i] for g in geo]) for i in range(3))


def template(model, k=4, **kw):
    if model != "hemicylinder":
        return dataclasses.replace(grasp(0, model=model, k=k), **kw)
    P, F, w = geometry(0, k)
    contacts = [
        Contact(f"c{i}", P[i], F[i], friction=0.8, model="power_law", fingertip=CYL)
        for i in range(k)
    ]
    return GraspProblem(contacts, **{"wrench": w, **kw})


def one_by_one(t, P, F, W):
    out = []
    for g in range(P.shape[0]):
        contacts = [
            dataclasses.replace(c, model=c.wrench_model, point_world=p, frame_world=R)
            for c, p, R in zip(t.contacts, P[g], F[g], strict=True)
        ]
        out.append(solve(dataclasses.replace(t, contacts=contacts, wrench=W[g], mass=0.0)))
    return out


@pytest.mark.parametrize("model", ["fixed_patch", "point"])
def test_batched_core_matches_one_by_one_solves(model):
    P, F, W = arrays(range(60))
    t = template(model)
    res = solve_contact_sets(t, P, F, W, engine="batched")
    assert res.engine == "batched"
    ref = one_by_one(t, P, F, W)
    assert list(res.status) == [s.status for s in ref]
    assert np.all(res.found) and np.nanmax(res.residual) <= 1e-7
    np.testing.assert_allclose(res.objective, [s.objective for s in ref], rtol=1e-6)
    # the exact check of every row, recomputed from the problem objects
    for g in range(0, 60, 7):
        sol = dataclasses.replace(ref[g], wrenches_local=res.wrenches_local[g])
        assert sol.verify(1e-7).ok


def test_infeasible_rows_stay_infeasible():
    # point contacts pinching along x cannot resist a torque about x
    t = pinch(0.04, friction=0.8, mass=0.1)
    n = 12
    P = np.broadcast_to([c.point_world for c in t.contacts], (n, 2, 3)).copy()
    F = np.broadcast_to([c.frame_world for c in t.contacts], (n, 2, 3, 3)).copy()
    W = np.tile(t.external_wrenches[0], (n, 1))
    W[::3, 3] = 0.05  # every third grasp: a torque about the pinch axis
    res = solve_contact_sets(t, P, F, W, engine="batched")
    ref = one_by_one(t, P, F, W)
    assert list(res.status) == [s.status for s in ref]
    assert set(res.status[::3]) == {"infeasible"} and np.all(res.found[1::3])
    assert set(res.fallback_rows.tolist()) >= set(range(0, n, 3))
    np.testing.assert_allclose(
        res.objective[res.found], [s.objective for s in ref if s.found], rtol=1e-6
    )
    clar = solve_contact_sets(t, P, F, W, engine="clarabel")
    assert np.array_equal(clar.status, res.status)


def test_multi_case_loads_match():
    P, F, W1 = arrays(range(20))
    _, _, W2 = arrays(range(100, 120))
    W = np.stack([W1, W2], axis=1)
    t = template("fixed_patch", wrench=np.stack([W1[0], W2[0]]))
    res = solve_contact_sets(t, P, F, W, engine="batched")
    ref = one_by_one(t, P, F, W)
    assert list(res.status) == [s.status for s in ref]
    np.testing.assert_allclose(res.objective, [s.objective for s in ref], rtol=1e-6)
    assert res.wrenches_local.shape == (20, 2, 4, 6)


def test_engine_choice_and_errors():
    P, F, W = arrays(range(3))
    with pytest.raises(UnknownNameError):
        solve_contact_sets(template("fixed_patch"), P, F, W, engine="gpu")
    budget = template("fixed_patch", normal_force_budget=30.0)
    with pytest.raises(ValidationError, match="budget"):
        solve_contact_sets(budget, P, F, W, engine="batched")
    assert solve_contact_sets(budget, P, F, W).engine == "clarabel"  # auto: reference
    assert solve_contact_sets(template("power_law"), P, F, W).engine == "batched"
    assert solve_contact_sets(template("hemicylinder"), P, F, W).engine == "batched"
    cyl = solve_contact_sets(template("hemicylinder"), P, F, W, engine="clarabel")
    assert cyl.engine == "sequential"
    bounded = template("power_law")
    bounded = dataclasses.replace(
        bounded,
        contacts=[
            dataclasses.replace(bounded.contacts[0], normal_force_bounds=(0.5, None)),
            *bounded.contacts[1:],
        ],
    )
    with pytest.raises(ValidationError, match="exact"):
        solve_contact_sets(bounded, P, F, W, engine="batched")


@pytest.mark.parametrize("cases", [1, 2])
def test_batched_exact_power_law_matches_one_by_one_solves(cases):
    P, F, W = arrays(range(40))
    if cases == 2:
        _, _, W2 = arrays(range(300, 340))
        W = np.stack([W, 0.7 * W2], axis=1)
    t = template("power_law", wrench=W[0])
    res = solve_contact_sets(t, P, F, W, engine="batched")
    assert res.engine == "batched"
    ref = one_by_one(t, P, F, W)
    assert list(res.status) == [s.status for s in ref]
    assert np.nanmax(res.residual) <= 1e-7
    np.testing.assert_allclose(res.objective, [s.objective for s in ref], rtol=1e-6)
    # most rows are certified by the batched polish, not handed to the reference path
    assert len(res.fallback_rows) <= 0.25 * len(res)


def _rotate(F, omega):
    """Frames turned by the rotation vectors ``omega`` (…, 3) (Rodrigues)."""
    th = np.linalg.norm(omega, axis=-1, keepdims=True)[..., None]
    K = np.zeros((*omega.shape[:-1], 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -omega[..., 2], omega[..., 1], -omega[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    Kn = K / np.maximum(th, 1e-300)
    Rot = np.eye(3) + np.sin(th) * Kn + (1 - np.cos(th)) * Kn @ Kn
    return Rot @ F


def _fd_check(t, P, F, W, engine, settings=None, tol=1e-5, h=1e-6, ref_engine="clarabel"):
    res = solve_contact_sets(t, P, F, W, gradients=True, engine=engine)
    good = res.found & ~res.degenerate
    assert good.sum() >= 3, "too few non-degenerate grasps to check"
    P, F, W = P[good], F[good], W[good]
    dp = res.d_objective_d_points[good]
    dR = res.d_objective_d_frames[good]
    dw = res.d_objective_d_wrenches[good]
    assert np.isnan(res.d_objective_d_points[~res.found]).all()
    rng = np.random.default_rng(7)
    n = P.shape[0]
    dP = rng.normal(size=P.shape) * 1.0
    om = rng.normal(size=P.shape)
    dW = rng.normal(size=W.shape)
    dW[..., 3:] *= 0.02
    cases = [
        ("points", (P + h * dP, F, W), (P - h * dP, F, W), np.einsum("nkj,nkj->n", dp, dP)),
        (
            "frames",
            (P, _rotate(F, h * om), W),
            (P, _rotate(F, -h * om), W),
            # d/dh of R(h) = exp(h [ω]x) R is [ω]x R
            np.einsum("nkab,nkab->n", dR, np.cross(om[..., :, None], F, axis=-2)),
        ),
        (
            "wrenches",
            (P, F, W + h * dW),
            (P, F, W - h * dW),
            (dw * dW.reshape(dw.shape)).reshape(n, -1).sum(axis=1),
        ),
    ]
    for name, plus, minus, analytic in cases:
        jp = solve_contact_sets(t, *plus, engine=ref_engine, settings=settings)
        jm = solve_contact_sets(t, *minus, engine=ref_engine, settings=settings)
        assert np.all(jp.found) and np.all(jm.found), name
        fd = (jp.objective - jm.objective) / (2 * h)
        scale = np.maximum(np.abs(fd), 1e-3 * np.abs(res.objective[good]))
        err = np.abs(analytic - fd) / scale
        assert err.max() <= tol, (name, err.max(), n)


@pytest.mark.parametrize("model", ["fixed_patch", "point"])
def test_gradients_of_the_batched_core_match_finite_differences(model):
    P, F, W = arrays(range(24))
    _fd_check(template(model), P, F, W, "batched", TIGHT)


def test_gradients_of_power_law_patches_match_finite_differences():
    P, F, W = arrays(range(12))
    # the polished reference is accurate to ~1e-13 relative: a smaller step cuts truncation
    _fd_check(template("power_law"), P, F, W, "auto", h=1e-7)


def test_gradients_of_hemicylinder_patches_match_finite_differences():
    # on the sphere most hemicylinder optima release contacts (one patch tips against the
    # load); a jittered pinch keeps both pressed
    rng = np.random.default_rng(3)
    t = pinch(0.04, friction=0.8, model="power_law", fingertip=CYL, mass=0.2)
    n = 16
    P = np.array([[c.point_world for c in t.contacts]] * n) + rng.normal(size=(n, 2, 3)) * 1e-3
    F = _rotate(
        np.array([[c.frame_world for c in t.contacts]] * n), rng.normal(size=(n, 2, 3)) * 0.05
    )
    W = np.tile(t.external_wrenches[0], (n, 1))
    W[:, :3] += rng.normal(size=(n, 3)) * 0.3
    W[:, 3:] += rng.normal(size=(n, 3)) * 0.01
    # "auto" takes the batched path: its multipliers come from the certified KKT point
    # (the tipping rows' multipliers included), so the issue's 1e-5 holds
    res = solve_contact_sets(t, P, F, W)
    assert res.engine == "batched"
    _fd_check(t, P, F, W, "auto", tol=1e-5)


def test_gradients_multi_case():
    P, F, W1 = arrays(range(48))
    _, _, W2 = arrays(range(200, 248))
    W = np.stack([W1, 0.5 * W2], axis=1)
    for model in ("fixed_patch", "point", "power_law"):
        t = template(model, wrench=np.stack([W1[0], W2[0]]))
        if model == "power_law":
            _fd_check(t, P, F, W, "batched", h=1e-7)
        else:
            _fd_check(t, P, F, W, "batched", TIGHT)


def test_gradient_formulas_on_a_pinch_closed_form():
    # two point contacts at x = ±h, weight m g along -z, μ: each f_z = m g / (2 μ),
    # J = m g / μ; moving the load straight up is a pure dJ/dw_z = -1/μ.
    t = pinch(0.04, friction=0.5, mass=0.2)
    P = np.array([[c.point_world for c in t.contacts]])
    F = np.array([[c.frame_world for c in t.contacts]])
    res = solve_contact_sets(t, P, F, gradients=True, engine="batched")
    assert res.objective[0] == pytest.approx(0.2 * 9.81 / 0.5, rel=1e-7)
    assert res.d_objective_d_wrenches[0, 0, 2] == pytest.approx(-1 / 0.5, rel=1e-6)
    assert res.d_objective_d_wrenches[0, 0, :2] == pytest.approx([0, 0], abs=1e-6)
    # a row that is not optimal has NaN gradients and is flagged
    W = np.array([[0, 0, -1.962, 0.05, 0, 0]])
    bad = solve_contact_sets(t, P, F, W, gradients=True, engine="batched")
    assert bad.status[0] == "infeasible" and bad.degenerate[0]
    assert np.isnan(bad.d_objective_d_frames).all()


def test_first_batched_call_for_a_set_of_models_is_logged(caplog):
    """A first compiled call (which compiles the kernels after an install) says so, once."""
    import logging

    from grasp.solvers import engine

    t = template("fixed_patch")
    P, F, W = arrays(range(4))
    engine._CALLED.discard(frozenset(m.name for m in t.models))
    with caplog.at_level(logging.INFO, logger="grasp.solvers.engine"):
        first = solve_contact_sets(t, P, F, W, engine="batched")
        second = solve_contact_sets(t, P, F, W, engine="batched")
    said = [r.getMessage() for r in caplog.records if r.name == "grasp.solvers.engine"]
    assert sum("first batched call" in m for m in said) == 1, said
    assert first.engine == second.engine == "batched"
    np.testing.assert_array_equal(first.objective, second.objective)


@pytest.mark.parametrize("model", ["point", "power_law"])
def test_gradients_without_numba_say_which_extra_before_solving(model, monkeypatch):
    # Without the engine extra the reference path solves; the gradients' KKT polish is
    # compiled code (it raised a bare ModuleNotFoundError after every solve).
    import grasp.solvers.engine as engine
    from grasp.errors import MissingDependencyError

    monkeypatch.setattr(engine, "available", lambda: False)
    t = template(model)
    P, F, W = arrays(range(3))
    with pytest.raises(MissingDependencyError, match=r"'numba'.*pip install 'grasp\[engine\]'"):
        solve_contact_sets(t, P, F, W, gradients=True)
    res = solve_contact_sets(t, P, F, W)  # without gradients: the reference path
    assert res.engine in ("clarabel", "sequential") and list(res.status) == ["optimal"] * 3
    for got, one in zip(res.objective, one_by_one(t, P, F, W), strict=True):
        assert got == pytest.approx(one.objective, rel=1e-6)  # the same answers
