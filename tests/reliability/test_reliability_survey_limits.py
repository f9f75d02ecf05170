"""The last two unanswered grasps of the 3000-grasp survey (issue 16), each checked independently.

Seed 547 (a point contact, a fixed patch and a hemicylinder, all with normal-force bounds)
ended ``"failed"``, then was solved in a narrow band of hemicylinder forces; that band
needed wrenches outside the rectangle's contact wrench cone, and with the cone's coupling
rows it is infeasible, which the independent check confirms.

Seed 611 stalled with two contacts near zero force and was answered by the release
certificate (:func:`grasp.solvers.global_check.certify_released`); with the coupling rows
it no longer stalls.
"""

import numpy as np
import pytest
from checker import Independent, classify
from generator import random_grasp

from grasp.solvers import solve

pytestmark = pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")


def test_seed_547_is_infeasible_under_the_coupled_hemicylinder_set():
    # it was feasible only in a narrow band of hemicylinder forces, with wrenches outside the
    # rectangle's contact wrench cone; with the cone's coupling rows the library proves it
    # infeasible (the frozen-patch outer approximation) and the independent NLP, which has
    # the rows too, finds no feasible point from its starts
    p = random_grasp(547)
    sol = solve(p)
    assert sol.status == "infeasible", sol.message
    assert "cannot be resisted" in sol.message
    assert classify(p, sol, seed=547, starts=5).kind == "ok"
    nlp = Independent(p)
    assert nlp.find_feasible(np.random.default_rng(0), 5) is None


def test_seed_611_is_solved_without_a_stall():
    # it stalled with two contacts near zero force and was answered by the release
    # certificate (test_reliability_release.py tests the certificate on closed forms); with
    # the hemicylinder's coupling rows the sequential method ends optimal by itself, one
    # contact released, and the independent check agrees
    p = random_grasp(611)
    sol = solve(p)
    assert sol.status == "optimal", sol.message
    assert "release_certificate" not in sol.extras
    assert sol.verify().ok
    assert classify(p, sol, seed=611, starts=3).kind == "ok"
