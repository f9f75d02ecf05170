"""The margin figure: power-law optimum, MuJoCo threshold, patch frozen at 5 N."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from grasp.contact.fingertips import Hemisphere
from grasp.geometry import Box
from grasp.paper.margin import _problem, margin_sweep
from grasp.sim import simulate
from grasp.solvers import Solution, solve

SCRIPT = Path(__file__).parents[2] / "docs" / "figures" / "margin_figure.py"
LOADS = (2e-3, 0.025, 0.3)


@pytest.fixture(scope="module")
def sweep():
    return margin_sweep(LOADS, tol=2e-3)


def test_power_law_optimum_is_the_closed_form_and_mujoco_agrees(sweep):
    g, c, ck = sweep["gamma"], sweep["c"], sweep["c_k"]
    T = np.asarray(sweep["torsion"])
    N = np.asarray(sweep["power_law"])
    np.testing.assert_allclose(N, (T / (2 * ck * 1.0 * c)) ** (1 / (1 + g)), rtol=1e-6)
    slopes = np.diff(np.log(N)) / np.diff(np.log(T))
    np.testing.assert_allclose(slopes, 1 / (1 + g), rtol=1e-6)
    # MuJoCo's least force that holds is the optimum, to the bisection's 0.2 %
    np.testing.assert_allclose(sweep["mujoco_scale"], 1.0, atol=5e-3)


def test_frozen_patch_slips_at_small_loads_and_over_squeezes_at_large(sweep):
    T = np.asarray(sweep["torsion"])
    N5 = np.asarray(sweep["frozen"])
    ratio = N5 / np.asarray(sweep["power_law"])
    np.testing.assert_allclose(np.diff(np.log(N5)) / np.diff(np.log(T)), 1.0, rtol=1e-6)
    assert ratio[0] < 0.7 and ratio[-1] > 1.4
    # the frozen patch's forces with the real (power-law) patch, in MuJoCo
    tip = Hemisphere(sweep["radius"], sweep["material"])
    held = []
    for t in (LOADS[0], LOADS[-1]):
        real = _problem(t, "power_law", tip)
        frozen = solve(_problem(t, "fixed_patch", tip))
        sol = Solution(real, "optimal", wrenches_local=frozen.wrenches_local)
        held.append(simulate(Box((0.05, 0.05, 0.05)), sol).held)
    assert held == [False, True]


def test_docs_script_writes_the_figure(tmp_path):
    out = tmp_path / "margin.png"
    run = subprocess.run(
        [sys.executable, str(SCRIPT), str(out)], capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr
    img = imread(out)
    assert img.shape[0] > 600 and img.shape[1] > 600
    assert float(np.std(img[..., :3])) > 0.05
    assert "MuJoCo 0.99" in run.stdout or "MuJoCo 1.00" in run.stdout
