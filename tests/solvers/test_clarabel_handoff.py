"""Clarabel gets the program as plain lists, or as scipy matrices: the same solver either way."""

import numpy as np
import pytest
from test_polish import _sphere_grasp

from grasp.solvers import clarabel as clarabel_fast
from grasp.solvers.clarabel import ClarabelProgram


@pytest.fixture
def scipy_handoff():
    saved = clarabel_fast._LISTS_ACCEPTED[0]
    clarabel_fast._LISTS_ACCEPTED[0] = False
    yield
    clarabel_fast._LISTS_ACCEPTED[0] = saved


def _solve_all(models):
    out = []
    for seed in range(6):
        p = _sphere_grasp(seed, models=models)
        raw = ClarabelProgram(p).solve()
        out.append((raw.status, raw.iterations, raw.x))
    return out


@pytest.mark.parametrize("models", [("fixed_patch",) * 4, ("point", "fixed_patch") * 2])
def test_list_and_scipy_handoffs_solve_identically(models, request):
    lists = _solve_all(models)
    assert clarabel_fast._LISTS_ACCEPTED[0] is True  # this Clarabel takes the lists
    request.getfixturevalue("scipy_handoff")
    scipy = _solve_all(models)
    for (s1, i1, x1), (s2, i2, x2) in zip(lists, scipy, strict=True):
        assert s1 == s2 == "Solved" and i1 == i2
        np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-12)


@pytest.mark.parametrize("handoff", ["lists", "scipy"])
def test_value_updates_reach_the_fresh_programs_optimum(handoff, request):
    if handoff == "scipy":
        request.getfixturevalue("scipy_handoff")
    models = ("fixed_patch",) * 4
    prog = ClarabelProgram(_sphere_grasp(0, models=models))
    for seed in range(1, 6):
        p = _sphere_grasp(seed, models=models)
        assert prog.update(p)  # value-only
        reused, fresh = prog.solve(), ClarabelProgram(p).solve()
        assert reused.status == fresh.status == "Solved"
        assert abs(reused.objective - fresh.objective) <= 1e-7 * abs(fresh.objective)
