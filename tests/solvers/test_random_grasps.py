"""Seeded random power-law grasps around a 40 mm sphere: sequential vs IPOPT (cold start)."""

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, contact_frame
from grasp.solvers import solve

RADIUS = 0.02
MATERIALS = ("RTV 23", "RTV 1701", "RTV 240")


def random_grasp(seed: int, shape: str = "hemisphere") -> GraspProblem:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 5))
    base = rng.uniform(0, 2 * np.pi)
    contacts = []
    for i in range(k):
        az = base + 2 * np.pi * i / k + rng.uniform(-0.3, 0.3)
        el = rng.uniform(-0.5, 0.5) if k == 3 else (0.6 if i % 2 else -0.6) + rng.uniform(-0.2, 0.2)
        p = RADIUS * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        mat = MATERIALS[int(rng.integers(3))]
        if shape == "hemisphere":
            tip = Hemisphere(0.0076, mat)
        else:
            tip = Hemicylinder(0.0076, 0.0152, mat)
        contacts.append(
            Contact(
                f"c{i}",
                p,
                contact_frame(-p / RADIUS, [0, 0, 1]),
                friction=rng.uniform(0.5, 1.2),
                model="power_law",
                fingertip=tip,
            )
        )
    wrench = np.concatenate([rng.normal(0, 1.0, 3), rng.normal(0, 0.01, 3)])
    return GraspProblem(contacts, mass=rng.uniform(0.0, 0.3), wrench=wrench)


def test_sequential_on_200_random_grasps_and_ipopt_agreement():
    n = 200
    programs, ipopt_ok, agree, worst, warm_ok = [], 0, 0, 0.0, 0
    for seed in range(n):
        p = random_grasp(seed)
        seq = solve(p, method="sequential")
        assert seq.status == "optimal", (seed, seq.message)
        res = seq.verify(1e-7)
        assert res.ok, (seed, res)
        assert "not converged" not in seq.message, (seed, seq.message)
        programs.append(seq.iterations)
        # the objective history never increases (feasible iterates, up to solver accuracy)
        hist = np.array(seq.extras["objective_history"])
        assert np.all(np.diff(hist) <= 1e-7 * hist[:-1]), seed
        ip = solve(p, method="ipopt", warm_start=False)
        if ip.status == "optimal":
            ipopt_ok += 1
            assert ip.verify(1e-7).ok
            rel = abs(ip.objective - seq.objective) / seq.objective
            worst = max(worst, rel)
            agree += rel <= 1e-6
            assert rel <= 1e-6, (seed, ip.objective, seq.objective)
        warm = solve(p, method="ipopt", initial=seq)
        if warm.status == "optimal":
            warm_ok += 1
            assert warm.objective == pytest.approx(seq.objective, rel=1e-6), seed
    print(
        f"\nsequential: {n}/{n} optimal, conic programs per solve: median "
        f"{np.median(programs):.0f}, max {max(programs)}"
    )
    print(
        f"IPOPT (cold start): converged {ipopt_ok}/{n} ({100 * ipopt_ok / n:.0f} %), "
        f"agrees with sequential in {agree}/{ipopt_ok}, worst relative gap {worst:.2e}"
    )
    print(
        f"IPOPT (warm start from sequential): converged {warm_ok}/{n} ({100 * warm_ok / n:.0f} %)"
    )
    # IPOPT is the cross-check, not the default: it is expected to fail on a part of them
    assert ipopt_ok >= n // 4
    assert warm_ok >= (3 * n) // 4


def test_random_hemicylinder_grasps():
    # IPOPT from the sequential answer and, for one grasp, from a cold start: a second
    # solver on the exact constraints; a floor on how many answers it compared (issue 25)
    compared = 0
    for seed in range(12):
        p = random_grasp(1000 + seed, shape="hemicylinder")
        seq = solve(p)
        assert seq.solver == "sequential"
        assert seq.status == "optimal", (seed, seq.message)
        assert seq.verify(1e-7).ok
        ip = solve(p, method="ipopt", initial=seq)
        if ip.status == "optimal":
            compared += 1
            assert ip.objective == pytest.approx(seq.objective, rel=1e-6), seed
    assert compared >= HEMICYLINDER_COMPARED, compared
    p = random_grasp(1000, shape="hemicylinder")
    cold = solve(p, method="ipopt", warm_start=False)
    assert cold.status == "optimal", cold.message
    assert cold.objective == pytest.approx(solve(p).objective, rel=1e-6)


#: IPOPT from the sequential answer converged on this many of the 12 hemicylinder grasps
#: (measured: 10; seeds 2 and 8 stop at IPOPT's max_iter, warm and cold alike).
HEMICYLINDER_COMPARED = 10


def test_max_margin_non_improving_step_is_not_convergence(monkeypatch):
    # A point-contact switch that drops a contact's torsion makes the next restriction
    # exclude the last iterate, so the step does not improve. It used to stop there as
    # "converged" (remaining = 0) at a lower margin; now the step is retried without the
    # switch, and the result is either as good as the default's or says "not converged".
    import dataclasses
    import sys
    from pathlib import Path

    from grasp.solvers import sequential

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from grasps import grasp_problem

    p = dataclasses.replace(grasp_problem(7), objective="max_margin", normal_force_budget=12.0)
    ref = solve(p)
    assert ref.converged and ref.is_optimal(1e-7)
    monkeypatch.setattr(sequential.specs, "POINT_MODE_RELATIVE", 0.1)  # its home
    sol = solve(p, newton=False)  # the sequential steps (the polish now ends the solve first)
    assert sol.extras["point_switch_retries"] >= 1
    assert sol.is_optimal(1e-7)
    if sol.converged:
        assert sol.scale >= ref.scale * (1 - 1e-6)
    else:
        assert "not converged" in sol.message
        assert sol.scale >= 1.5320322852266886  # what the early stop reported
