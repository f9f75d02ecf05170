"""``grasp.load_problem`` and ``read_study`` take a bundled name, as the commands do.

A user who ran ``grasp solve allegro-sphere`` expects ``grasp.load_problem("allegro-sphere")``
to work in Python from any folder; a file of that name in the working folder wins, and a
name that is neither gives the library's error listing the bundled names.
"""

from __future__ import annotations

import numpy as np
import pytest

import grasp
from grasp import resources
from grasp.design.study import read_study
from grasp.errors import ProblemFileError


def test_a_bundled_name_loads_the_bundled_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file of that name here
    name = "pinch-torsion-power-law"
    by_name = grasp.load_problem(name)
    by_file = grasp.load_problem(resources.problem_path(name))
    assert by_name.name == by_file.name == name
    assert np.array_equal(np.asarray(by_name.wrench), np.asarray(by_file.wrench))
    assert grasp.load_problem(f"{name}.toml").name == name
    a, b = grasp.solve(by_name), grasp.solve(by_file)
    assert a.status == b.status == "optimal"
    assert a.objective == pytest.approx(b.objective, rel=1e-12)


def test_a_local_file_of_that_name_wins(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = resources.problem_path("pinch-weight-point").read_text(encoding="utf-8")
    local = tmp_path / "pinch-weight-point"
    local.write_text(text.replace('name = "pinch-weight-point"', 'name = "mine"'))
    assert grasp.load_problem("pinch-weight-point").name == "mine"


def test_neither_a_file_nor_a_bundled_name_lists_the_bundled_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ProblemFileError) as info:
        grasp.load_problem("allegro-spere")
    message = str(info.value)
    assert "allegro-spere" in message and "not the name of a bundled problem" in message
    assert "allegro-sphere" in message  # the bundled names are listed
    with pytest.raises(ProblemFileError, match="is a folder"):
        grasp.load_problem(tmp_path)


def test_read_study_takes_a_bundled_study_by_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in resources.study_files():
        assert read_study(name).name == read_study(resources.study_path(name)).name
    with pytest.raises(ProblemFileError, match="is a bundled problem"):
        read_study("allegro-sphere")
