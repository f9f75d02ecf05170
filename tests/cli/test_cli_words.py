"""Messages of the command line in its own words (issue 23): options, not Python syntax."""

from __future__ import annotations

import dataclasses
import json

import pytest

from grasp.cli import main
from grasp.cli.solve import _cli_words
from grasp.grasping.problem import pinch
from grasp.resources import problem_path
from grasp.solvers import solve


def test_python_method_syntax_becomes_the_option():
    sol = solve(pinch(0.04))
    said = dataclasses.replace(sol, message="stalled (try method='ipopt' or method='sequential')")
    assert _cli_words(said).message == "stalled (try --method ipopt or --method sequential)"
    assert _cli_words(sol) is sol  # nothing to rewrite


def test_an_error_says_the_option_not_the_keyword(capsys):
    argv = ["solve", str(problem_path("pinch-torsion-power-law")), "--method", "cvxpy"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--method sequential" in err and "method='" not in err, err


def _pinch_with_safety_factor(tmp_path, k):
    text = (
        problem_path("pinch-weight-point")
        .read_text()
        .replace(
            'objective = "min_normal_force"',
            f'objective = "min_normal_force"\nfriction_safety_factor = {k}',
            1,
        )
    )
    path = tmp_path / f"margin-{k}.toml"
    path.write_text(text)
    return path


def test_threshold_outside_its_bracket_is_said_in_option_words(tmp_path, capsys):
    pytest.importorskip("mujoco", reason="grasp simulate needs the sim extra")
    # a friction safety factor of 2 holds already at 0.8 times the solved forces: the low
    # end moves down and the threshold is found near 1/2 (the point contacts need mu/2)
    assert (
        main(["simulate", str(_pinch_with_safety_factor(tmp_path, 2.0)), "--json", "--threshold"])
        == 0
    )
    s = json.loads(capsys.readouterr().out)["threshold"]
    assert 0.4 < s < 0.8, s
    # a factor of 20 holds even at the lowest end, 0.1: said in the option's words
    assert main(["simulate", str(_pinch_with_safety_factor(tmp_path, 20.0)), "--threshold"]) == 2
    err = capsys.readouterr().err
    assert "--threshold" in err and "holds already at 0.1 times the solved forces" in err, err
    assert "low = " not in err and "high = " not in err, err
