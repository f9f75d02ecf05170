"""Synthesised grasps in MuJoCo's six-direction protocol (``grasp simulate --protocol six-axis``).

One case of benchmarks/synthesis_hold.py: the 70 mm, 100 g ball of the benchmark object set,
the Allegro right hand with three fingers. The search is given the protocol's own load cases
(a force ``m · 10 m/s²`` along each of ±x, ±y, ±z, no gravity); each grasp it returns then
runs the six trials (one grip, six MuJoCo runs of 1.3 s). The issue's target is that at
least 95 % of the trials hold: with 8 grasps (48 trials) that allows two failed trials; the
full object set measured 222 of 222 (docs/synthesis.md).

The counter-case shows why the loads matter: under its weight alone the least-force grasp
is a cradle (closed form m g / √(1 + μ²), tests/synthesis/test_synthesis.py) with every
inward normal pointing up, which no contact force can hold against a pull along +z.
"""

import dataclasses

import numpy as np
import pytest

from grasp._tomlfile import tomllib
from grasp.geometry import Sphere
from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import parse_problem
from grasp.sim.protocol import DISTURBANCE_ACCELERATION, six_axis
from grasp.synthesis import inputs, synthesize_tables

pytestmark = pytest.mark.slow
pytest.importorskip("mujoco", reason="the sim extra: pip install 'grasp[sim]'")

BALL = Sphere(radius=0.035, mass=0.1)
MU = 0.8
TIP = {
    "shape": "hemisphere",
    "radius": 0.012,
    "material": "RTV 1701",
    "friction": MU,
    "model": "power_law",
}
FINGERS = ("thumb", "index", "middle")


def _six_loads(mass):
    a = mass * DISTURBANCE_ACCELERATION
    cases = [[0.0] * 6 for _ in range(6)]
    for k in range(6):
        cases[k][k // 2] = a if k % 2 == 0 else -a
    return {"gravity": [0.0, 0.0, 0.0], "wrenches": cases}


def _trials(g):
    spec = parse_problem(tomllib.loads(g.to_toml()))
    problem = dataclasses.replace(build_problem(spec), wrench=np.zeros(6))  # protocol's load
    return six_axis(spec.object, problem)


def _synth(loads, n=8, **kw):
    tables = inputs.tables_from_arguments("allegro_right", BALL, FINGERS, loads, TIP, 0.012)
    return synthesize_tables(tables, n_grasps=n, starts=8, **kw)


def test_grasps_chosen_for_the_six_directions_hold_in_at_least_95_percent_of_trials():
    gs = _synth(_six_loads(BALL.mass))
    assert len(gs) >= 4  # enough trials for the rate to mean something (measured: 8)
    results = [_trials(g) for g in gs]
    held = sum(t["held"] for r in results for t in r.trials)
    trials = 6 * len(results)
    assert held / trials >= 0.95, [(r.success_rate, r.grip["unsolved"]) for r in results]
    for r in results:
        assert r.grip["status"] == "optimal"  # one grip for all six: the grasp resists them


def test_a_grasp_chosen_for_the_weight_alone_is_a_cradle_that_a_pull_upwards_takes_away():
    gs = _synth({"gravity": [0.0, 0.0, -9.81]}, n=1, require_closure=False, require_six_axis=False)
    best = gs.best
    m_g = BALL.mass * 9.81
    assert best.objective == pytest.approx(m_g / np.sqrt(1.0 + MU**2), rel=2e-3)
    assert np.all(best.frames[:, 2, 2] > 0.0)  # every inward normal has an upward part
    r = _trials(best)
    assert "+z" in [u["direction"] for u in r.grip["unsolved"]]
    up = next(t for t in r.trials if t["direction"] == "+z")
    assert not up["held"] and up["translation_mm"] > 50.0
    assert r.success_rate < 0.95
