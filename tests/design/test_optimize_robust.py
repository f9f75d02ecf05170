"""The continuous design optimiser minimising the robust grip (``optimize_design(robust=)``).

The robust NLP holds every task at both size scalings of ``c_range`` (and, with a law
uncertainty, at the vertices of its ``(c, γ)`` box) with one set of wrenches per task; its
answer must be the library's own robust grip (``evaluate(...).robust_grip_force``) and no
worse than the best point of a fine sweep ranked the same way.
"""

import dataclasses

import numpy as np
import pytest
from _fixtures import (
    fine_sweep_worst,  # tests/_fixtures.py
    gripper_twist_study,
    optimiser_tasks,
    study_text,
)

from grasp.design import read_study, run_study
from grasp.design.evaluate import Settings, evaluate, worst_case_problem
from grasp.design.grip import task_problem
from grasp.design.optimize import optimize_design, robust_grip
from grasp.design.space import Envelope
from grasp.design.tasks import make_task
from grasp.errors import ValidationError
from grasp.solvers.robust import with_law
from grasp.solvers.solution import residuals

#: The optimum may exceed the sweep's best by at most this relative amount.
TOLERANCE = 1e-6

TASKS = optimiser_tasks()
ENVELOPE = Envelope(radius=(0.004, 0.016), length=(0.008, 0.032), max_footprint=3e-4)

#: A hard twist about the pinch axis (0.1 N·m on 1 N of weight): the torsion sets the grip.
TWIST = make_task(
    "pinch-hard-twist",
    [[-0.025, 0, 0], [0.025, 0, 0]],
    [[1, 0, 0], [-1, 0, 0]],
    [0, 0, -0.981, 0.1, 0, 0],
    axes=[[0, 0, 1], [0, 0, 1]],
)
#: Wide radius, short lengths, a 4 cm² footprint: its extremes are R = 30 mm × L = 6 mm (a
#: wide patch) and R = 8.33 mm × L = 24 mm (a long one, on the footprint limit).
TWIST_ENVELOPE = Envelope(radius=(0.004, 0.03), length=(0.006, 0.024), max_footprint=4e-4)


def _library_robust(design, tasks, settings):
    """Worst task's ``robust_grip_force`` of the library's evaluator [N]."""
    rows = [evaluate(design, t, settings) for t in tasks]
    assert all(r.robust_grip_force is not None for r in rows), [r.reason for r in rows]
    return max(r.robust_grip_force for r in rows)


@pytest.mark.parametrize(
    ("shape", "material"), [("hemicylinder", "RTV 23"), ("hemisphere", "RTV 240")]
)
def test_robust_optimum_beats_fine_sweep_robust_best(tmp_path, shape, material):
    settings = Settings(max_force=60.0)
    worst = fine_sweep_worst(
        tmp_path, shape, material, TASKS, settings, ENVELOPE, lambda r: r.robust_grip_force
    )
    best = min(worst.values())
    assert np.isfinite(best)
    opt = optimize_design(
        TASKS, settings, ENVELOPE, shape=shape, material_name=material, friction=0.8, robust=True
    )
    assert opt.status == "optimal", opt.reason
    assert opt.objective == "robust_grip_force"
    assert opt.to_dict()["objective"] == "robust_grip_force"
    assert opt.grip_force <= best * (1 + TOLERANCE)
    assert envelope_ok(opt.design)
    # the library's robust evaluation at the optimum is the reported grip, and it agrees
    # with the NLP's own value (or is lower)
    library = _library_robust(opt.design, TASKS, settings)
    assert library == pytest.approx(opt.grip_force, rel=1e-9)
    assert opt.grip_force <= opt.nlp_objective * (1 + TOLERANCE)
    assert opt.grip_force == pytest.approx(opt.nlp_objective, rel=TOLERANCE)
    # the reported wrenches hold the task at both size scalings (each law on its own, by
    # the library's exact check), which is what the robust set asks
    for task in TASKS:
        W = np.asarray(opt.wrenches[task.name])
        problem = task_problem(opt.design, task, settings.min_force, settings.max_force)
        tip = problem.contacts[0].fingertip
        for c in tip.c_range:
            law = with_law(tip, c, tip.gamma)
            contacts = [dataclasses.replace(con, fingertip=law) for con in problem.contacts]
            assert residuals(dataclasses.replace(problem, contacts=contacts), W[None]).ok
        worst_problem = worst_case_problem(problem)
        assert worst_problem is not None  # the optimum is away from the reference size
        assert residuals(worst_problem, W[None]).ok
        assert np.sum(W[:, 2]) == pytest.approx(opt.task_forces[task.name], rel=1e-9)


def envelope_ok(design):
    return ENVELOPE.violation(design) is None


@pytest.mark.parametrize(
    ("shape", "material"), [("hemicylinder", "RTV 23"), ("hemisphere", "RTV 240")]
)
def test_robust_false_is_the_nominal_optimum(shape, material):
    """``robust=False`` is the nominal optimiser: the default without a law uncertainty,
    and blind to one (the same optimum to 1e-9 with ``law_uncertainty`` set); each
    optimum is the better one at its own objective."""
    nominal = Settings(max_force=60.0)
    uncertain = Settings(max_force=60.0, law_uncertainty=(0.1, 0.02))
    kw = {"shape": shape, "material_name": material, "friction": 0.8}
    default = optimize_design(TASKS, nominal, ENVELOPE, **kw)
    off = optimize_design(TASKS, nominal, ENVELOPE, robust=False, **kw)
    blind = optimize_design(TASKS, uncertain, ENVELOPE, robust=False, **kw)
    for r in (default, off, blind):
        assert r.status == "optimal", r.reason
        assert r.objective == "grip_force"
        assert r.design.radius == pytest.approx(default.design.radius, rel=1e-9)
        if shape == "hemicylinder":
            assert r.design.length == pytest.approx(default.design.length, rel=1e-9)
        assert r.grip_force == pytest.approx(default.grip_force, rel=1e-9)
    rows = [evaluate(off.design, t, nominal) for t in TASKS]
    assert max(r.grip_force for r in rows) == pytest.approx(off.grip_force, rel=1e-6)
    # the robust optimum needs no less nominal grip, and no more robust grip
    robust = optimize_design(TASKS, nominal, ENVELOPE, robust=True, **kw)
    assert robust.status == "optimal", robust.reason
    robust_nominal = max(evaluate(robust.design, t, nominal).grip_force for t in TASKS)
    assert off.grip_force <= robust_nominal * (1 + TOLERANCE)
    assert robust.grip_force <= _library_robust(off.design, TASKS, nominal) * (1 + TOLERANCE)
    # the default follows the settings: robust with a law uncertainty
    assert optimize_design(TASKS, uncertain, ENVELOPE, **kw).objective == "robust_grip_force"


# the 4 × 4 start grid's R = 4 mm tips need a patch wider than the tip on this twist (a
# PlausibilityWarning each); neither optimum is one of them
@pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")
def test_law_uncertainty_moves_the_robust_optimum_to_the_long_patch():
    """On a hard twist the nominal optimum is the wide tip (R = 30 mm, L = 6 mm), whose
    torsion arm comes from the patch half-width a = c N^γ; the (c, γ) uncertainty shrinks
    a, not the half-length b, so the robust optimum moves to the long tip (R = 8.33 mm,
    L = 24 mm, torsion arm ≈ b/2): a smaller R and a longer L, as measured (docs/design.md)."""
    kw = {"shape": "hemicylinder", "material_name": "RTV 23", "friction": 0.8}
    plain = Settings(max_force=60.0)
    uncertain = Settings(max_force=60.0, law_uncertainty=(0.1, 0.02))
    nominal = optimize_design((TWIST,), plain, TWIST_ENVELOPE, robust=False, **kw)
    robust = optimize_design((TWIST,), uncertain, TWIST_ENVELOPE, robust=True, **kw)
    assert nominal.status == robust.status == "optimal", (nominal.reason, robust.reason)
    # the nominal optimum at the widest, shortest tip; the robust one at the longest tip on
    # the footprint limit 2 R L = 4 cm²
    assert nominal.design.radius == pytest.approx(TWIST_ENVELOPE.radius[1], rel=1e-6)
    assert nominal.design.length == pytest.approx(TWIST_ENVELOPE.length[0], rel=1e-6)
    assert robust.design.length == pytest.approx(TWIST_ENVELOPE.length[1], rel=1e-6)
    area = 2 * robust.design.radius * robust.design.length
    assert area == pytest.approx(TWIST_ENVELOPE.max_footprint, rel=1e-6)
    assert robust.design.radius < 0.5 * nominal.design.radius
    assert robust.design.length > 2.0 * nominal.design.length
    # the move is worth it under the uncertainty, and costs nominal grip
    robust_at_nominal = _library_robust(nominal.design, (TWIST,), uncertain)
    assert _library_robust(robust.design, (TWIST,), uncertain) == pytest.approx(
        robust.grip_force, rel=1e-9
    )
    assert robust.grip_force < robust_at_nominal * (1 - 1e-3)
    nominal_at_robust = evaluate(robust.design, TWIST, plain).grip_force
    assert nominal.grip_force < nominal_at_robust


@pytest.mark.parametrize("bad", ["yes", 1, 0.0, np.bool_(True)])
def test_robust_must_be_a_bool(bad):
    with pytest.raises(ValidationError, match="robust"):
        optimize_design(
            TASKS,
            Settings(),
            ENVELOPE,
            shape="hemisphere",
            material_name="RTV 240",
            friction=0.8,
            robust=bad,
        )


@pytest.mark.parametrize("rank_by", ["robust_grip_force", "grip_force"])
def test_study_optimises_what_it_ranks_by(tmp_path, rank_by):
    text = study_text(
        "one",
        'shapes = ["hemisphere"]\nmaterials = ["RTV 23"]\nfriction = 0.8\n'
        "radius = [0.005, 0.012]\n",
        envelope="radius = [0.004, 0.016]\nmax_footprint = 3.0e-4",
    )
    text = text.replace("max_force = 60.0", f'max_force = 60.0\nrank_by = "{rank_by}"', 1)
    path = tmp_path / "one.toml"
    path.write_text(text)
    study = read_study(path)
    assert study.rank_by == rank_by
    report = run_study(study, tmp_path, optimize=True, plots=False, progress=False)
    opt = report.optimum
    assert opt["status"] == "optimal", opt["reason"]
    assert opt["objective"] == rank_by
    # both grips of the optimum, as a sweep row measures them; the minimised one is the
    # optimum's grip_force
    measured = "nominal_grip_force" if rank_by == "grip_force" else "robust_grip_force"
    assert opt[measured] == pytest.approx(opt["grip_force"], rel=1e-6)
    assert opt["nominal_grip_force"] <= opt["robust_grip_force"] * (1 + 1e-9)
    assert opt["grip_force"] <= opt["start_grip_force"] * (1 + 1e-9)


def test_robust_hand_task_agrees_with_the_library_chord(tmp_path):
    """A hand task whose contact forces (about 0.74 N each) straddle 1 N: there the
    library's robust solve uses the log-log chord of the box's smallest patch, below it
    (grasp.solvers.robust), and the NLP holds that chord too, so its value is the
    library's robust grip (the box's vertices alone gave 1.3e-5 less, measured)."""
    path = tmp_path / "twist.toml"
    path.write_text(gripper_twist_study(law_uncertainty=True))
    study = read_study(path)
    task = study.tasks[0]
    settings = study.settings
    assert settings.law_uncertainty == (0.1, 0.02)
    sweep = [
        evaluate(d, task, settings) for d in study.designs() if study.envelope.violation(d) is None
    ]
    best = min(r.robust_grip_force for r in sweep if r.robust_grip_force is not None)
    opt = optimize_design(
        (task,),
        settings,
        study.envelope,
        shape="hemicylinder",
        material_name="RTV 23",
        friction=0.8,
        grid=3,
    )
    assert opt.status == "optimal", opt.reason
    assert opt.objective == "robust_grip_force"  # the default with a law uncertainty
    assert opt.grip_force <= best * (1 + 1e-9)
    assert _library_robust(opt.design, (task,), settings) == pytest.approx(opt.grip_force, rel=1e-9)
    assert opt.grip_force <= opt.nlp_objective * (1 + TOLERANCE)
    # the case the chord is for: the robust solve's force range spans 1 N
    sol = robust_grip(opt.design, task, settings)
    lo, hi = sol.problem.uncertainty["power_law_worst_case"]["worst_case_law"]["force_range"]
    assert lo < 1.0 < hi
