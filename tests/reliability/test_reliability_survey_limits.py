"""The last two unanswered grasps of the 3000-grasp survey (issue 16), each checked independently.

Seed 547 (a point contact, a fixed patch and a hemicylinder, all with normal-force bounds)
ended ``"failed"``: no exact-feasible start. It is feasible, but only in a narrow band of
hemicylinder forces (in the solve's force units about 150 to 520: a factor 3.3), which the
inner approximations stepped over in factors of 10, and there the conic programs end
``AlmostSolved`` (a thin feasible set). The inner approximations now grow by 10^(1/4) and
take any point that passes the exact check.

Seed 611 stalls with two contacts near zero force; it is answered by the release
certificate (:func:`grasp.solvers.global_check.certify_released`).
"""

import numpy as np
import pytest
from checker import Independent, classify
from generator import random_grasp

from grasp.solvers import solve

pytestmark = pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")


def test_seed_547_is_solved_in_its_narrow_band():
    p = random_grasp(547)
    sol = solve(p)
    assert sol.status == "optimal", sol.message
    assert sol.verify().ok
    assert classify(p, sol, seed=547, starts=3).kind == "ok"
    # an independent feasible point (phase one of the checker's NLP, then a local solve
    # from it) ends no lower than the answer
    nlp = Independent(p)
    rng = np.random.default_rng(0)
    W = nlp.find_feasible(rng, 5)
    assert W is not None
    got = nlp.local(nlp.scaled(W))
    assert got is not None
    assert got[1] >= sol.objective * (1.0 - 1e-6)


def test_seed_611_stall_is_certified_released():
    # the sequential steps stall with two contacts near zero force and IPOPT from the
    # stalled point does not converge; the release certificate answers it
    # (test_reliability_release.py tests the certificate itself)
    p = random_grasp(611)
    sol = solve(p)
    assert sol.status == "optimal", sol.message
    info = sol.extras["release_certificate"]
    assert info["certified"] and info["released"] == ["c1", "c3"]
    assert sol.objective <= sol.extras["stalled_objective"] / sol.extras["force_unit_scale"] * (
        1.0 + 1e-9
    )
    assert classify(p, sol, seed=611, starts=3).kind == "ok"
