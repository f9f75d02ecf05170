"""The squeeze test of placed hands (issue 23): a ball too large to surround is exit 2."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from grasp.cli import main
from grasp.grasping.build import load_problem
from grasp.grasping.problem import Contact, contact_frame
from grasp.grasping.surround import can_squeeze
from grasp.resources import problem_path
from grasp.solvers import solve


def _contact(name: str, n, mu: float) -> Contact:
    n = np.asarray(n, dtype=float) / np.linalg.norm(n)
    return Contact(name, -0.03 * n, contact_frame(n), friction=mu)


def _two_contacts(phi: float, mu: float) -> list[Contact]:
    # two inward normals phi apart in the x-z plane (phi = pi: opposed, a pinch)
    return [
        _contact(name, [math.sin(angle), 0.0, math.cos(angle)], mu)
        for name, angle in (("a", 0.0), ("b", phi))
    ]


@pytest.mark.parametrize("mu", [0.3, 0.8, 1.5])
def test_two_contacts_squeeze_exactly_when_their_cones_meet(mu):
    # f_a = -f_b with f_a in cone a and -f_a in cone b: the cone about n_a and the one
    # about -n_b (pi - phi apart) meet when pi - phi <= 2 atan(mu)
    edge = math.pi - 2.0 * math.atan(mu)
    assert can_squeeze(_two_contacts(edge + 0.02, mu))
    assert not can_squeeze(_two_contacts(edge - 0.02, mu))
    assert can_squeeze(_two_contacts(math.pi, mu))


def test_three_fingers_on_one_cap_cannot_squeeze_and_around_a_ball_can():
    mu, tilt = 0.8, 0.35  # inward normals near -z: all from one side
    turns = [2 * math.pi * k / 3 for k in range(3)]
    cap = [
        _contact(
            f"c{k}",
            [math.sin(tilt) * math.cos(t), math.sin(tilt) * math.sin(t), -math.cos(tilt)],
            mu,
        )
        for k, t in enumerate(turns)
    ]
    assert not can_squeeze(cap)
    around = [_contact(f"c{k}", [math.cos(t), math.sin(t), 0.0], mu) for k, t in enumerate(turns)]
    assert can_squeeze(around)  # a tripod on the equator
    assert not can_squeeze(around[:1])


def test_the_bundled_allegro_grasp_squeezes():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = load_problem(problem_path("allegro-sphere"))
    assert can_squeeze(p.contacts)


def test_a_ball_the_allegro_cannot_wrap_is_a_placement_failure(tmp_path, capsys):
    text = problem_path("allegro-sphere").read_text().replace("radius = 0.035", "radius = 0.15")
    path = tmp_path / "big-ball.toml"
    path.write_text(text)
    assert main(["solve", str(path), "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "could not surround the sphere of radius 150 mm" in err, err
    assert "thumb, index, middle" in err and "allegro_right" in err, err
    # the library reports the status; the contacts it placed cannot squeeze the ball
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve(load_problem(path))
    assert sol.status == "infeasible"
    assert not can_squeeze(sol.problem.contacts)
