import numpy as np
import pytest
from _fixtures import fine_sweep_worst, optimiser_tasks  # tests/_fixtures.py

from grasp.design.evaluate import Settings
from grasp.design.grip import task_problem
from grasp.design.optimize import optimize_design
from grasp.design.space import Envelope
from grasp.solvers.solution import residuals

#: The optimum may exceed the sweep's best by at most this relative amount.
TOLERANCE = 1e-6

TASKS = optimiser_tasks()


@pytest.mark.parametrize(
    ("shape", "material"), [("hemicylinder", "RTV 23"), ("hemisphere", "RTV 240")]
)
def test_optimum_beats_fine_sweep_and_satisfies_exact_model(tmp_path, shape, material):
    settings = Settings(max_force=60.0)
    envelope = Envelope(radius=(0.004, 0.016), length=(0.008, 0.032), max_footprint=3e-4)
    worst = fine_sweep_worst(
        tmp_path, shape, material, TASKS, settings, envelope, lambda r: r.grip_force
    )
    best = min(worst.values())
    assert np.isfinite(best)
    opt = optimize_design(
        TASKS, settings, envelope, shape=shape, material_name=material, friction=0.8
    )
    assert opt.status == "optimal", opt.reason
    assert opt.grip_force <= best * (1 + TOLERANCE)
    assert opt.grip_force <= opt.nlp_objective * (1 + TOLERANCE)
    assert envelope.violation(opt.design) is None
    for task in TASKS:
        W = np.asarray(opt.wrenches[task.name])
        problem = task_problem(opt.design, task, settings.min_force, settings.max_force)
        assert residuals(problem, W[None]).ok  # the library's exact check at 1e-7
        assert np.sum(W[:, 2]) == pytest.approx(opt.task_forces[task.name], rel=1e-9)
    assert max(opt.task_forces.values()) == pytest.approx(opt.grip_force, rel=1e-12)


def test_task_block_torque_rows_carry_the_links_weight():
    """The design optimiser's joint-torque rows of a hand task are the contacts' torques
    ``Σ J_iᵀ λ_i^world`` with bounds ``∓τ_max − τ_0`` (the links' weight τ_0 included), and the
    sequential solve's optimum of the same problem satisfies them: rows recomputed from the
    problem's Jacobians and the exact solution, not from the optimiser's own expressions."""
    from pathlib import Path

    import casadi as ca

    from grasp.design.optimize import _pack, _task_block
    from grasp.grasping.build import load_problem
    from grasp.solvers import solve

    p = load_problem(Path(__file__).resolve().parents[2] / "problems" / "allegro-sphere.toml")
    assert p.joint_torque_offset is not None and np.any(p.joint_torque_offset != 0.0)
    tip = p.contacts[0].fingertip
    assert all(c.fingertip == tip for c in p.contacts)
    blk = _task_block(
        p,
        "hemisphere",
        tip.pressure,
        c=tip.law.c,
        b=0.0,
        gamma=tip.law.gamma,
        ck=tip.torsion_coefficient,
        mu=p.contacts[0].wrench_model.mu,
        prefix="t_",
    )
    nv = p.n_joints
    t_lo, t_hi = p.torque_bounds
    tau0, tmax = p.joint_torque_offset, p.torque_limits
    np.testing.assert_allclose(blk.lbg[-nv:], -tmax - tau0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(blk.ubg[-nv:], tmax - tau0, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(blk.lbg[-nv:], t_lo)
    sol = solve(p)
    assert sol.status == "optimal"
    W = sol.wrenches_local[0]
    g = np.array(ca.Function("g", [blk.x], [blk.g])(_pack(tip, W))).ravel()
    tau = p.joint_torques(W)  # the contacts' part, from the problem's Jacobians
    np.testing.assert_allclose(g[-nv:], tau, rtol=1e-12, atol=1e-12)
    # the optimum obeys the whole torque |τ + τ_0| ≤ τ_max, as the rows' bounds say
    assert np.all(np.abs(tau + tau0) <= tmax + 1e-9)
    assert np.all(g[-nv:] >= np.array(blk.lbg[-nv:]) - 1e-9)
    assert np.all(g[-nv:] <= np.array(blk.ubg[-nv:]) + 1e-9)
