"""The global check for parallel patches: two fingers side by side (issue 16, item 2).

Two power-law fingers on one face, 2 mm apart (their patches overlap), and one opposing
finger; a twist about the common normal and a 1 N load along the face. The sequential
method certifies a KKT point (a local certificate); releasing one of the side-by-side
fingers in turn finds a lower one. A multi-start NLP (checker.py, not the library's
solvers) confirms that the local answer is not the best, and that the final answer has
no lower point near it.
"""

import numpy as np
import pytest
from checker import Independent, classify

from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, contact_frame
from grasp.solvers import solve
from grasp.solvers.global_check import parallel_groups
from grasp.solvers.sequential import solve_sequential_local

TIP = Hemisphere(0.0076, "RTV 23")
N = np.array([1.0, 0.0, 0.0])


def _side_by_side(offset: float, wrench, fingertip=TIP) -> GraspProblem:
    kw = {"friction": 1.0, "model": "power_law", "fingertip": fingertip}
    contacts = [
        Contact("a", [-0.02, offset, 0.0], contact_frame(N), **kw),
        Contact("b", [-0.02, -offset, 0.0], contact_frame(N), **kw),
        Contact("c", [0.02, 0.0, 0.0], contact_frame(-N), **kw),
    ]
    return GraspProblem(contacts, wrench=wrench)


def test_releasing_a_parallel_finger_beats_the_local_certificate():
    p = _side_by_side(0.001, [0.0, 0.0, -1.0, 0.03, 0.0, 0.0])
    local = solve_sequential_local(p)
    assert local.status == "optimal" and local.certificate == "local"
    assert parallel_groups(p, local) == [[0, 1]]
    # an independent multi-start NLP finds a lower point than the local certificate
    best = Independent(p).best(np.random.default_rng(0), 20)
    assert best is not None and best[1] < 0.99 * local.objective
    sol = solve(p)
    assert sol.status == "optimal" and sol.verify().ok and sol.certificate == "local"
    info = sol.extras["global_check"]
    assert info["improved"] and info["parallel_groups"] == [["a", "b"]] and info["solves"] == 2
    assert "parallel" in sol.message and "released" in sol.message
    # at least as good as the NLP's best start, and no lower point next to it
    assert sol.objective <= best[1] * (1.0 + 1e-6)
    assert sol.objective < 0.98 * local.objective
    assert classify(p, sol, starts=3).kind == "ok"


def test_parallel_fingers_apart_pay_nothing():
    # 8 mm apart the patches (about 5 mm radius at these forces) do not overlap
    p = _side_by_side(0.004, [0.0, 0.0, -1.0, 0.03, 0.0, 0.0])
    sol = solve(p)
    assert sol.status == "optimal" and "global_check" not in sol.extras


@pytest.mark.parametrize("seed", range(8))
def test_the_parallel_check_never_makes_an_answer_worse(seed):
    rng = np.random.default_rng(seed)
    tip = Hemisphere(float(rng.uniform(0.005, 0.015)), "RTV 1701")
    w = np.concatenate([rng.normal(size=3), 0.02 * rng.normal(size=3)])
    p = _side_by_side(float(rng.uniform(1e-4, 2e-3)), w, tip)
    local = solve_sequential_local(p)
    sol = solve(p)
    assert sol.status == local.status
    if local.status == "optimal":
        assert "global_check" in sol.extras  # the patches overlap: the check ran
        assert sol.verify().ok
        assert sol.objective <= local.objective * (1.0 + 1e-12)
