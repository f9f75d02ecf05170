""" "torque limits too low" names the joint, the torque it needs and its limit (issue 23).

With point contacts the outer approximations are the exact problem (convex models), so the
numbers of :func:`torque_shortfall` are checked against the exact solve on both sides:
just above them the grasp is optimal, at them it is infeasible.
"""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest

from grasp.cli import main
from grasp.grasping.build import load_problem
from grasp.resources import problem_path
from grasp.solvers import solve
from grasp.solvers.torque_shortfall import RTOL, torque_shortfall


def _allegro(tmp_path, model: str, limit: float):
    text = problem_path("allegro-sphere").read_text()
    text = text.replace('model = "power_law"', f'model = "{model}"')
    text = text.replace(
        'fingers = ["thumb", "index", "middle"]',
        f'fingers = ["thumb", "index", "middle"]\ntorque_limit = {limit}',
    )
    path = tmp_path / f"allegro-{model}-{limit}.toml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return path, load_problem(path)


@pytest.fixture(scope="module")
def point_allegro(tmp_path_factory):
    return _allegro(tmp_path_factory.mktemp("shortfall"), "point", 0.04)


def test_the_factor_and_the_joint_are_exact_with_point_contacts(point_allegro):
    _, p = point_allegro
    assert solve(p).status == "infeasible"
    found = torque_shortfall(p)
    assert found is not None and found.case == 0
    lim = p.torque_limits
    # every limit times the factor is infeasible, 2 % more is optimal (exact: convex)
    below = solve(dataclasses.replace(p, torque_limits=found.factor * lim))
    above = solve(dataclasses.replace(p, torque_limits=found.factor * (1 + 2 * RTOL) * lim))
    assert below.status == "infeasible", below.message
    assert above.status == "optimal", above.message
    # the largest whole torque |tau| / limit at the optimum above is about the factor
    tau = above.joint_torques + p.torque_offset
    assert np.max(np.abs(tau) / lim) == pytest.approx(found.factor, rel=3 * RTOL)
    assert found.joints, "one joint is the cause with the others raised"
    for j in found.joints:
        assert j.limit == lim[j.index] and j.needed > j.limit
        raised = found.raised * lim
        at = raised.copy()
        at[j.index] = j.needed
        more = raised.copy()
        more[j.index] = j.needed * (1 + 2 * RTOL)
        assert solve(dataclasses.replace(p, torque_limits=at)).status == "infeasible", j
        assert solve(dataclasses.replace(p, torque_limits=more)).status == "optimal", j


def test_no_shortfall_without_limits_or_when_the_contacts_cannot_hold_it(point_allegro):
    _, p = point_allegro
    assert torque_shortfall(dataclasses.replace(p, torque_limits=None)) is None
    big = dataclasses.replace(p, torque_limits=100.0 * p.torque_limits)
    assert solve(big).status == "optimal"
    assert torque_shortfall(big) is None  # not infeasible at all


@pytest.mark.slow  # an Allegro placement, two solves and the bisections: about 11 s
def test_the_command_line_names_joint_needed_and_allowed_torque(tmp_path, capsys):
    path, p = _allegro(tmp_path, "power_law", 0.04)
    assert main(["solve", str(path)]) == 1
    out = capsys.readouterr().out
    status = next(line for line in out.splitlines() if line.startswith("status"))
    found = torque_shortfall(p)
    worst = found.joints[0]
    assert f"{worst.name} needs at least {worst.needed:.3g} N·m" in status, status
    assert f"its limit is {worst.limit:.3g} N·m" in status, status
    assert "[hand] torque_limit" in status
    for internal in ("outer approximation", "method=", "tau_0", "high ="):
        assert internal not in status, status
    # the JSON carries the same words
    assert main(["solve", str(path), "--json"]) == 1
    record = json.loads(capsys.readouterr().out)
    assert record["message"] == status.split("status    infeasible: ", 1)[1]


def test_a_joint_no_contact_moves_is_named_with_its_weight_torque(tmp_path, capsys):
    # at 0.02 N·m a joint of the unused ring finger cannot hold its links' weight
    path, p = _allegro(tmp_path, "point", 0.02)
    J = np.array([c.jacobian for c in p.contacts])
    idle = ~np.any(J != 0.0, axis=(0, 1))
    over = np.flatnonzero(idle & (np.abs(p.torque_offset) > p.torque_limits))
    assert over.size == 1
    j = int(over[0])
    name = p.hand["joint_names"][j]
    assert main(["solve", str(path)]) == 1
    status = next(line for line in capsys.readouterr().out.splitlines() if "status" in line)
    assert f"{name} needs {abs(p.torque_offset[j]):.4g} N·m for the links' weight" in status
    assert "its limit is 0.02 N·m" in status and "tau_0" not in status, status
