"""Bundled names for ``grasp design``: a bundled study by name, bundled problems as tasks.

Issue 23: ``grasp solve allegro-sphere`` worked but ``grasp design pinch-and-twist`` said
"cannot read the file". Every command that reads a problem or study file takes the bundled
names (``simulate`` is covered with the robot tests).
"""

from __future__ import annotations

import json

import pytest

from grasp.cli import main
from grasp.cli.design import study_path
from grasp.resources import study_files
from grasp.resources import study_path as bundled_study

G = 9.81


def _study(task: str) -> str:
    return (
        '[study]\nname = "named"\nreference_force = 5.0\nforce_budget = 20.0\n'
        "max_force = 60.0\n\n[design]\n"
        'shapes = ["hemisphere"]\nmaterials = ["RTV 23"]\nfriction = [0.5]\n'
        f"radius = [0.0076]\n\n[[tasks]]\n{task}\n"
    )


def test_a_bundled_study_by_name_is_the_bundled_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file of that name here
    for name in study_files():
        assert study_path(name) == bundled_study(name)
        assert study_path(f"{name}.toml") == bundled_study(name)
    local = tmp_path / "pinch-and-twist"  # a file of that name wins over the bundled one
    local.write_text("x")
    assert study_path("pinch-and-twist").resolve() == local


def test_a_task_names_a_bundled_problem_and_gets_its_closed_form(tmp_path, capsys):
    # pinch-weight-point: a 100 g ball held against gravity by two opposed contacts; with
    # no twist the power-law patches carry no torsion and the grip is W / mu in total
    study = tmp_path / "named.toml"
    study.write_text(_study('problem = "pinch-weight-point"'))
    argv = ["design", str(study), "--json", "--out", str(tmp_path / "o"), "--no-plots"]
    code = main([*argv, "--quiet", "--executor", "serial"])
    out = capsys.readouterr().out
    assert code == 0, out
    best = json.loads(out)["best"]
    assert best["grip_force"] == pytest.approx(0.1 * G / 0.5, rel=1e-6)


def test_a_task_file_next_to_the_study_wins_over_a_bundled_name(tmp_path, capsys):
    study = tmp_path / "named.toml"
    study.write_text(_study('problem = "pinch-weight-point.toml"'))
    (tmp_path / "pinch-weight-point.toml").write_text("not toml [")
    code = main(["design", str(study), "--out", str(tmp_path / "o"), "--no-plots", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "tasks[0].problem" in err and "malformed TOML" in err, err


def test_a_task_name_that_is_neither_a_file_nor_bundled_lists_the_bundled(tmp_path, capsys):
    study = tmp_path / "named.toml"
    study.write_text(_study('problem = "allegro-spere"'))
    out = tmp_path / "o"
    assert main(["design", str(study), "--out", str(out), "--no-plots", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{study}: [tasks[0].problem] allegro-spere: no such file next to the study" in err
    assert "bundled: allegro-bottle-mesh," in err and "allegro-sphere," in err, err
    assert not out.exists()


def test_an_unknown_name_lists_the_bundled_studies(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["design", "pinch-and-twirl", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "pinch-and-twirl" in err and "pinch-and-twist" in err, err
    assert not (tmp_path / "o").exists()
    # a bundled problem is not a study: say how to use it
    assert main(["design", "allegro-sphere", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "grasp solve allegro-sphere" in err and 'problem = "allegro-sphere"' in err, err


def test_without_a_study_grasp_design_runs_the_bundled_default(tmp_path, monkeypatch, capsys):
    # as grasp solve without a problem: the bundled pinch-and-twist, its database in ./
    monkeypatch.chdir(tmp_path)
    assert main(["design", "--no-plots", "--json", "--max-rows", "0"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["study"] == "pinch-and-twist" and report["designs"]
    assert (tmp_path / "pinch-and-twist-design" / "results.sqlite").is_file()
