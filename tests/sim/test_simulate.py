"""MuJoCo check of solved grip forces (THEORY §9): margin holds, the bare optimum is on the edge."""

import builtins
import json
import re
from pathlib import Path

import pytest

from grasp.cli import main
from grasp.errors import MissingDependencyError
from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import read_problem_file
from grasp.sim import build_scene, simulate, threshold
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"
PINCHES = ["pinch-torsion-power-law", "pinch-weight-torsion-power-law", "pinch-weight-point"]


def _solved(tmp_path, name, k=None):
    text = (PROBLEMS / f"{name}.toml").read_text()
    if k is not None:
        text = re.sub(r"^friction_safety_factor\s*=.*$", "", text, flags=re.MULTILINE)
        text = text.replace(
            'objective = "min_normal_force"',
            f'objective = "min_normal_force"\nfriction_safety_factor = {k}',
            1,
        )
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    spec = read_problem_file(path)
    return spec, solve(build_problem(spec)), path


@pytest.mark.parametrize("name", PINCHES)
def test_pinch_with_safety_factor_holds_and_bare_optimum_slips_below_one(tmp_path, name):
    spec, sol, _ = _solved(tmp_path, name, k=1.1)
    held = simulate(spec.object, sol)
    assert held.held, held
    assert held.translation_mm < 1.0 and held.rotation_deg < 1.0
    spec, bare, _ = _solved(tmp_path, name)
    slipped = simulate(spec.object, bare, scale=0.9)
    assert not slipped.held
    # a slip is not a borderline creep: the load keeps accelerating the object
    assert slipped.translation_mm > 10.0 or slipped.rotation_deg > 10.0


@pytest.mark.parametrize("name", ["pinch-torsion-power-law", "pinch-weight-point"])
def test_bisected_threshold_of_the_bare_optimum_is_one(tmp_path, name):
    spec, bare, _ = _solved(tmp_path, name)
    s = threshold(spec.object, bare, low=0.95, high=1.05, tol=1e-3)
    assert abs(s - 1.0) < 0.01, s


def test_scene_uses_the_solved_patch_as_mujocos_torsion_coefficient(tmp_path):
    import mujoco

    spec, sol, _ = _solved(tmp_path, "pinch-torsion-power-law")
    model = mujoco.MjModel.from_xml_string(build_scene(spec.object, sol))
    c = sol.problem.contacts[0]
    N = sol.normal_forces[0, 0]
    m_max = c.wrench_model.torsion_limit(N)
    assert model.npair == 2
    assert model.pair_dim[0] == 4
    assert model.pair_friction[0, 2] == pytest.approx(m_max / N, rel=1e-9)
    assert model.pair_friction[0, 0] == pytest.approx(c.friction)
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.noslip_iterations > 0


def test_cli_simulate_json_and_xml(tmp_path, capsys):
    _, _, path = _solved(tmp_path, "pinch-torsion-power-law", k=1.1)
    out = tmp_path / "scene.xml"
    assert main(["simulate", str(path), "--json", "--save-xml", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["held"] is True and d["scale"] == 1.0
    for key in ("translation_mm", "rotation_deg", "mujoco"):
        assert key in d
    assert d["mujoco"]["noslip_iterations"] > 0 and d["mujoco"]["cone"] == "elliptic"
    assert "<pair" in out.read_text()
    assert main(["simulate", str(path), "--scale", "0.8"]) == 1
    assert "NO: the object slips" in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["0", "-1", "nan"])
def test_cli_simulate_rejects_a_bad_scale(tmp_path, capsys, bad):
    _, _, path = _solved(tmp_path, "pinch-weight-point")
    assert main(["simulate", str(path), "--scale", bad]) == 2
    assert "--scale" in capsys.readouterr().err


def test_simulate_without_mujoco_says_how_to_install(tmp_path, monkeypatch, capsys):
    spec, sol, path = _solved(tmp_path, "pinch-weight-point")
    real = builtins.__import__

    def no_mujoco(name, *args, **kwargs):
        if name == "mujoco" or name.startswith("mujoco."):
            raise ImportError("No module named 'mujoco'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mujoco)
    with pytest.raises(MissingDependencyError, match=r"pip install 'grasp\[sim\]'"):
        simulate(spec.object, sol)
    assert main(["simulate", str(path)]) == 2
    assert "grasp[sim]" in capsys.readouterr().err


def test_hand_problem_with_safety_factor_holds(tmp_path):
    spec, sol, _ = _solved(tmp_path, "allegro-sphere", k=1.05)
    assert sol.problem.has_hand and sol.is_optimal()
    held = simulate(spec.object, sol)
    assert held.held, held
    assert held.translation_mm < 1.0 and held.rotation_deg < 1.0
    slipped = simulate(spec.object, sol, scale=0.8)  # 20 % less torque: the ball falls
    assert not slipped.held and slipped.translation_mm > 10.0


def test_hand_scene_is_the_solvers_kinematics(tmp_path):
    import mujoco
    import numpy as np

    from grasp.sim.simulate import _controller

    spec, sol, _ = _solved(tmp_path, "allegro-sphere", k=1.05)
    model = mujoco.MjModel.from_xml_string(build_scene(spec.object, sol))
    data = mujoco.MjData(model)
    _controller(sol.problem, sol, 0, 1.0, model)(data, 1.0)  # sets the solved q
    for i, centre in enumerate(sol.problem.hand["tip_centres"]):
        np.testing.assert_allclose(data.geom_xpos[model.geom(f"tip{i}").id], centre, atol=1e-9)
    assert model.nu == len(sol.problem.hand["q"])
