"""A material measured with ``grasp fit`` is named in the problem file (issue 23).

With ``power_law_fit``, ``[fingertip] material`` may be a new name (or left out): the fit's
best estimate is that material's law at the file's fingertip, and the solve holds for the
fit's 95 % box as before.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from grasp.cli import main
from grasp.contact.fitting import fit_power_law
from grasp.grasping.build import build_problem
from grasp.grasping.problem_file import read_problem_file
from grasp.resources import problem_path
from grasp.solvers import solve

FORCES = np.array([1.0, 2.0, 4.0, 8.0, 16.0])  # N
WIDTHS = 2.0e-3 * FORCES**0.21 * (1 + 0.01 * np.array([1, -1, 1, -1, 0]))  # m


def _files(tmp_path, material_line: str, shape=None):
    fit = fit_power_law(FORCES, WIDTHS, shape=shape).to_dict()
    (tmp_path / "myfit.json").write_text(json.dumps(fit))
    text = problem_path("pinch-weight-torsion-power-law").read_text()
    text = text.replace('material = "RTV 1701"\n', f'{material_line}power_law_fit = "myfit.json"\n')
    path = tmp_path / "p.toml"
    path.write_text(text)
    return path, fit


def test_a_new_material_name_beside_a_fit_is_the_fit(tmp_path):
    path, fit = _files(tmp_path, 'material = "my silicone"\n')
    spec = read_problem_file(path)
    tip = spec.fingertip.fingertip()
    assert tip.material.name == "my silicone"
    for N in (0.5, 3.0, 20.0):  # the nominal law is the fit's estimate at this fingertip
        assert tip.half_width(N) == pytest.approx(fit["c"] * N ** fit["gamma"], rel=1e-12)
    named = solve(build_problem(spec))
    assert named.status == "optimal", named.message
    # the same box with a registered material: the robust answer depends on the box only
    text = path.read_text().replace('"my silicone"', '"RTV 1701"')
    other = tmp_path / "registered.toml"
    other.write_text(text)
    ref = solve(build_problem(read_problem_file(other)))
    assert named.objective == pytest.approx(ref.objective, rel=1e-9)


def test_without_a_name_the_material_is_named_after_the_fit(tmp_path, capsys):
    path, _ = _files(tmp_path, "")
    assert read_problem_file(path).fingertip.fingertip().material.name == "fit myfit"
    assert main(["solve", str(path)]) == 0, capsys.readouterr().err


def test_a_fit_of_another_shape_is_named(tmp_path, capsys):
    path, _ = _files(tmp_path, 'material = "my silicone"\n', shape="hemicylinder")
    assert main(["solve", str(path)]) == 2
    err = capsys.readouterr().err
    assert "[fingertip.power_law_fit]" in err and "hemicylinder" in err, err


def test_an_unknown_material_without_a_fit_is_still_an_error(tmp_path, capsys):
    text = problem_path("pinch-weight-torsion-power-law").read_text()
    path = tmp_path / "p.toml"
    path.write_text(text.replace('"RTV 1701"', '"my silicone"'))
    assert main(["solve", str(path)]) == 2
    assert "my silicone" in capsys.readouterr().err


def test_the_schema_takes_a_fit_without_a_material_name(tmp_path):
    import jsonschema
    import tomllib

    from grasp.resources import schema

    path, _ = _files(tmp_path, "")
    data = tomllib.loads(path.read_text())
    jsonschema.validate(data, schema("problem"))  # no material: the fit names it
    del data["fingertip"]["power_law_fit"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, schema("problem"))  # and without the fit it is required
