"""max_disturbance runs the sequential method (SequentialMethod.refine): cross-checks.

The disturbance found is compared with a second path, the grip-force solver: at the load
``w_ext + s d`` the least total squeeze must be the budget itself (a larger ``s`` would need
more, a smaller less).
"""

import math

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import pinch
from grasp.quality import GraspEvaluator, max_disturbance
from grasp.solvers import solve

BUDGET = 10.0  # N
TIP = Hemisphere(0.0076, "RTV 1701")


def _least_squeeze(width, load):
    p = pinch(width, friction=0.8, model="power_law", fingertip=TIP, wrench=load)
    sol = solve(p, method="sequential")
    assert sol.found, sol.message
    return float(np.sum(sol.wrenches_local[:, :, 2]))


@pytest.mark.parametrize(
    "d",
    [[0.0, 0.0, -1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.05, 0, 0]],
)
def test_disturbance_is_where_the_least_squeeze_reaches_the_budget(d):
    width = 0.05
    p = pinch(width, friction=0.8, model="power_law", fingertip=TIP)
    r = max_disturbance(p, d, budget=BUDGET)
    assert r.found and r.method == "sequential" and r.residual <= 1e-7
    assert r.lower_bound <= r.upper_bound
    load = r.scale * np.asarray(d)
    assert _least_squeeze(width, load) == pytest.approx(BUDGET, rel=1e-6)


def test_a_twist_point_contacts_cannot_hold_starts_from_the_outer_relaxation():
    # the fixed load twists about the pinch axis: point contacts cannot hold it, so the
    # point-contact start has no feasible point and the method starts from the outer
    # relaxation's forces instead
    width = 0.05
    twist = np.array([0.0, 0.0, 0.0, 0.004, 0.0, 0.0])
    d = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    p = pinch(width, friction=0.8, model="power_law", fingertip=TIP)
    ev = GraspEvaluator(p, budget=BUDGET, external_wrench=twist)
    r = ev.evaluate(d)
    assert r.found and r.residual <= 1e-7
    assert math.isnan(ev.last_point_scale)  # the point-contact start was not feasible
    assert 0.0 < r.scale < max_disturbance(p, d, budget=BUDGET).scale
    assert _least_squeeze(width, twist + r.scale * d) == pytest.approx(BUDGET, rel=1e-6)
