"""The ``linear_torsion`` kind (MuJoCo condim 4): ‖(f_x/μ, f_y/μ, m_z/μ_t)‖ ≤ f_z.

Closed forms of a two-finger pinch: a pure twist M about the grasp axis puts m_z = M/2 on
each contact, so the least total normal force is M/μ_t; with the weight W the elliptic cone
gives each contact f_z = ‖(W/(2μ), M/(2μ_t))‖. Every solver path (Clarabel, cvxpy, the
sequential method, IPOPT, the batched engine) is checked against them and each other.
"""

import dataclasses
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from grasp import resources
from grasp.cli import main
from grasp.contact.kinds import LinearTorsion, kind, make_model, names
from grasp.contact.models import violations
from grasp.errors import GraspError, ValidationError
from grasp.grasping.build import build_problem
from grasp.grasping.problem import pinch
from grasp.grasping.problem_file import read_problem_file
from grasp.solvers import solve
from grasp.solvers.batch import solve_contact_sets
from grasp.solvers.formulations import BY_CONE, formulation_of

PROBLEMS = Path(__file__).parents[2] / "problems"
MU, MU_T, M = 0.8, 2.0e-3, 0.01  # friction, torsional coefficient [m], twist [N·m]
MASS, G = 0.1, 9.81


def _file(tmp_path, *, mu_t=MU_T, weight=False, extra=""):
    """The bundled torsion pinch with model = "linear_torsion" (and the weight)."""
    name = "pinch-weight-torsion-power-law" if weight else "pinch-torsion-power-law"
    text = (PROBLEMS / f"{name}.toml").read_text()
    tip = 'model = "linear_torsion"\n' + (f"torsion_coefficient = {mu_t}\n" if mu_t else "")
    text = text.replace('model = "power_law"\n', tip + extra, 1)
    text = text.replace("friction = 1.0", f"friction = {MU}", 1)
    if not weight:
        text = text.replace("wrench = [0.0, 0.0, 0.0, 0.02,", f"wrench = [0.0, 0.0, 0.0, {M},")
    path = tmp_path / "lt.toml"
    path.write_text(text)
    return path


def test_the_kind_is_registered_as_the_fixed_ellipsoid_cone():
    k = kind("linear_torsion")
    assert "linear_torsion" in names() and k.cone == "ellipsoid" and k.batched
    m = make_model("linear_torsion", MU, parameters={"torsion_coefficient": MU_T})
    assert isinstance(m, LinearTorsion) and m.convex
    assert formulation_of(m) is BY_CONE["ellipsoid"]
    assert m.torsion_limit(3.0) == pytest.approx(MU_T * 3.0, rel=1e-15)
    with pytest.raises(ValidationError, match="torsion_coefficient"):
        make_model("linear_torsion", MU)
    with pytest.raises(ValidationError, match="torsion_coefficient"):
        make_model("linear_torsion", MU, parameters={"torsion_coefficient": -1.0})


def test_violation_is_the_elliptic_cone_in_newtons():
    m = LinearTorsion(MU, MU_T)
    fz = 2.0
    ft, mz = 0.6 * MU * fz, 0.8 * MU_T * fz  # on the cone: 0.6² + 0.8² = 1
    assert m.violation([ft, 0, fz, 0, 0, mz]) == pytest.approx(0.0, abs=1e-12)
    # 10 % more twist: ‖(f_t, m_z/e)‖ - μ f_z with e = μ_t/μ
    over = math.hypot(ft, 1.1 * mz * MU / MU_T) - MU * fz
    assert m.violation([ft, 0, fz, 0, 0, 1.1 * mz]) == pytest.approx(over, rel=1e-12)
    rng = np.random.default_rng(4)
    W = rng.normal(size=(50, 1, 6)) * [1, 1, 1, 1e-3, 1e-3, 1e-3]
    W[:, 0, 3:5] = 0.0
    np.testing.assert_allclose(
        violations([m], W)[:, 0], [m.violation(w[0]) for w in W], rtol=1e-12, atol=1e-15
    )


@pytest.mark.parametrize("method", ["clarabel", "cvxpy", "sequential", "ipopt"])
@pytest.mark.parametrize("mu_t", [MU_T, 5e-3])
def test_pure_twist_needs_M_over_mu_t_on_every_solver(method, mu_t):
    p = pinch(0.05, friction=MU, model="linear_torsion", parameters={"torsion_coefficient": mu_t})
    p = type(p)(p.contacts, wrench=[0, 0, 0, M, 0, 0])
    s = solve(p, method=method)
    assert s.status == "optimal"
    assert s.objective == pytest.approx(M / mu_t, rel=1e-6)
    np.testing.assert_allclose(np.abs(s.wrenches_local[0][:, 5]), M / 2, rtol=1e-6)
    assert s.verify().ok


@pytest.mark.parametrize("method", ["clarabel", "sequential", "ipopt"])
def test_weight_and_twist_share_the_elliptic_cone(tmp_path, method):
    spec = read_problem_file(_file(tmp_path, weight=True))
    W = MASS * G
    expected = math.hypot(W / (2 * MU), 0.01 / (2 * MU_T))  # each contact, the file's twist
    s = solve(build_problem(spec), method=method)
    assert s.status == "optimal"
    np.testing.assert_allclose(s.normal_forces[0], expected, rtol=1e-6)


def test_friction_safety_factor_divides_mu_and_mu_t_alike():
    k = 1.25
    p = pinch(0.05, friction=MU, model="linear_torsion", parameters={"torsion_coefficient": MU_T})
    c = [dataclasses.replace(c, friction_safety_factor=k) for c in p.contacts]
    for ci in c:
        assert ci.wrench_model.torsion_coefficient == pytest.approx(MU_T / k, rel=1e-15)
    s = solve(type(p)(c, wrench=[0, 0, 0, M, 0, 0]))
    assert s.objective == pytest.approx(k * M / MU_T, rel=1e-6)


def _arrays(n, seed):
    """n pinches at random widths and orientations, each under a random twist and weight."""
    from grasp.geometry import rpy_to_matrix

    rng = np.random.default_rng(seed)
    P, R, W = [], [], []
    base = pinch(
        0.05, friction=MU, model="linear_torsion", parameters={"torsion_coefficient": MU_T}
    )
    for _ in range(n):
        Q = rpy_to_matrix(rng.uniform(-np.pi, np.pi, 3))
        h = rng.uniform(0.02, 0.04)
        P.append([Q @ [-h, 0, 0], Q @ [h, 0, 0]])
        R.append([Q @ c.frame_world for c in base.contacts])
        W.append(np.concatenate([rng.normal(size=3) * 0.5, rng.normal(size=3) * 5e-3]))
    return base, np.array(P), np.array(R), np.array(W)


@pytest.mark.parametrize("engine", ["batched", "clarabel"])
def test_solve_contact_sets_matches_one_by_one(engine):
    base, P, R, W = _arrays(24, seed=7)
    res = solve_contact_sets(base, P, R, W, engine=engine)
    ref = []
    for i in range(len(P)):
        contacts = [
            dataclasses.replace(c, point_world=P[i, j], frame_world=R[i, j])
            for j, c in enumerate(base.contacts)
        ]
        ref.append(solve(type(base)(contacts, wrench=W[i])))
    assert list(res.status) == [s.status for s in ref]
    ok = res.status == "optimal"
    assert ok.sum() >= 12  # most random loads are held by a pinch with torsion
    np.testing.assert_allclose(
        res.objective[ok], [s.objective for s, o in zip(ref, ok, strict=True) if o], rtol=1e-6
    )
    assert np.max(res.residual[ok]) <= 1e-7


def test_problem_file_cli_solve_and_schema(tmp_path, capsys):
    path = _file(tmp_path)
    assert main(["solve", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["objective"] == pytest.approx(M / MU_T, rel=1e-6)
    assert {c["model"] for c in d["contacts"]} == {"linear_torsion"}
    jsonschema.validate(d, resources.schema("solution"))
    assert main(["schema", "problem"]) == 0
    schema = json.loads(capsys.readouterr().out)
    tip = schema["$defs"]["fingertip"]["properties"]
    assert "linear_torsion" in tip["model"]["enum"]
    assert tip["torsion_coefficient"]["exclusiveMinimum"] == 0
    import tomllib

    jsonschema.validate(tomllib.loads(path.read_text()), schema)


def test_a_file_without_the_coefficient_names_the_key(tmp_path, capsys):
    path = _file(tmp_path, mu_t=None)
    with pytest.raises(GraspError, match="torsion_coefficient"):
        read_problem_file(path)
    assert main(["solve", str(path)]) == 2
    assert "torsion_coefficient" in capsys.readouterr().err


def test_mujoco_scene_is_condim_4_with_mu_t_and_the_optimum_is_on_the_edge(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    from grasp.sim import build_scene, simulate

    spec = read_problem_file(_file(tmp_path, weight=True))
    sol = solve(build_problem(spec))
    model = mujoco.MjModel.from_xml_string(build_scene(spec.object, sol))
    assert model.npair == 2 and list(model.pair_dim) == [4, 4]
    np.testing.assert_allclose(model.pair_friction[:, 2], MU_T, rtol=1e-9)
    np.testing.assert_allclose(model.pair_friction[:, 0], MU, rtol=1e-12)
    assert simulate(spec.object, sol, scale=1.1).held
    slipped = simulate(spec.object, sol, scale=0.9)
    assert not slipped.held and (slipped.translation_mm > 10 or slipped.rotation_deg > 10)


def test_cli_simulate_holds_with_margin_and_slips_without(tmp_path, capsys):
    pytest.importorskip("mujoco")
    path = _file(tmp_path, weight=True)
    assert main(["simulate", str(path), "--scale", "1.1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["held"] is True and d["mujoco"]["cone"] == "elliptic"
    assert main(["simulate", str(path), "--scale", "0.9"]) == 1
    assert "NO: the object slips" in capsys.readouterr().out
