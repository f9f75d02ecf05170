import json
from pathlib import Path

import numpy as np
import pytest

from grasp.cli import main

PROBLEMS = Path(__file__).parents[2] / "problems"


def test_default_problem_prints_a_table(capsys):
    assert main(["solve"]) == 0
    out = capsys.readouterr().out
    assert "status    optimal" in out
    for finger in ("thumb", "index", "middle"):
        assert finger in out
    assert "joint torques" in out


def test_json_has_the_interface_fields(capsys):
    assert main(["solve", str(PROBLEMS / "pinch-weight-point.toml"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)  # stdout is exactly one JSON object
    assert d["status"] == "optimal"
    for key in ("objective", "object", "contacts", "residuals"):
        assert key in d
    c = d["contacts"][0]
    for key in (
        "name",
        "point",
        "frame",
        "model",
        "friction",
        "wrench_local",
        "normal_force",
        "half_width",
        "half_length",
        "torsion_limit",
    ):
        assert key in c
    R = np.array(c["frame"])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert c["normal_force"] == pytest.approx(0.1 * 9.81 / (2 * 0.5), rel=1e-6)
    assert c["wrench_local"][2] == pytest.approx(c["normal_force"])


def test_hand_json_has_q_and_torques(capsys):
    assert main(["solve", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["hand"]["name"] == "allegro_right" and len(d["hand"]["q"]) == 16
    assert len(d["joint_torques"]) == len(d["torque_limits"]) == 16
    assert [c["name"] for c in d["contacts"]] == ["thumb", "index", "middle"]


def test_infeasible_exit_code_and_reason(capsys):
    assert main(["solve", str(PROBLEMS / "infeasible-point-torsion.toml")]) == 1
    assert "infeasible" in capsys.readouterr().out


def test_bad_file_exit_code_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[object]\nshape = 'sphere'\nradius = -1.0\n", encoding="utf-8")
    assert main(["solve", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "object.radius" in err and "-1.0" in err
    assert main(["solve", str(tmp_path / "missing.toml")]) == 2


@pytest.mark.parametrize(
    ("option", "name", "kinds"),
    [("--plot", "grip.jpg", ".png, .pdf or .svg"), ("--view", "grip.png", ".html")],
)
def test_an_output_of_the_wrong_kind_is_named_by_its_option(tmp_path, capsys, option, name, kinds):
    out = tmp_path / name
    assert main(["solve", "pinch-weight-point", option, str(out)]) == 2
    captured = capsys.readouterr()
    assert f"{option} = '{out}' is invalid: expected a file" in captured.err
    assert kinds in captured.err and "Traceback" not in captured.err
    assert captured.out == "" and not out.exists()  # refused before the solve prints


def test_list(capsys):
    assert main(["solve", "--list"]) == 0
    out = capsys.readouterr().out
    assert len([line for line in out.splitlines() if line.strip()]) >= 7


def test_closed_pipe_is_not_an_error(monkeypatch, tmp_path):
    import os
    import sys

    class ClosedPipe:  # what stdout becomes when the reader (e.g. `| head`) has left
        def __init__(self):
            self.fd = os.open(tmp_path / "sink", os.O_WRONLY | os.O_CREAT)

        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            pass

        def fileno(self):
            return self.fd

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["solve", str(PROBLEMS / "pinch-weight-point.toml"), "--json"]) == 0


def test_newton_polish_is_reported(capsys):
    root = Path(__file__).resolve().parents[2]
    problem = str(root / "problems" / "pinch-torsion-power-law.toml")
    assert main(["solve", problem, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["solver"] == "sequential" and d["iterations"] == 1
    assert d["newton"]["iterations"] >= 1 and d["newton"]["kkt_residual"] < 1e-8
    assert d["newton"]["released"] == [[]]
    assert main(["solve", problem]) == 0
    assert "Newton steps" in capsys.readouterr().out
    # hemicylinders are polished too (tipping limits in the KKT system)
    tripod = str(root / "problems" / "tripod-hemicylinder.toml")
    assert main(["solve", tripod, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["newton"]["kkt_residual"] < 1e-8 and d["iterations"] <= 2


def test_bundled_problem_by_name_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # nothing named like a problem here
    assert main(["solve", "pinch-weight-point", "--json"]) == 0
    by_name = json.loads(capsys.readouterr().out)
    assert main(["solve", "pinch-weight-point.toml", "--json"]) == 0  # the file name works too
    by_file_name = json.loads(capsys.readouterr().out)
    assert main(["solve", str(PROBLEMS / "pinch-weight-point.toml"), "--json"]) == 0
    by_path = json.loads(capsys.readouterr().out)
    for d in (by_name, by_file_name):
        assert d["problem"] == by_path["problem"] == "pinch-weight-point"
        assert d["contacts"][0]["normal_force"] == pytest.approx(
            by_path["contacts"][0]["normal_force"], rel=1e-9
        )


def test_an_existing_file_wins_over_a_bundled_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    text = (PROBLEMS / "pinch-weight-point.toml").read_text(encoding="utf-8")
    (tmp_path / "pinch-weight-point").write_text(text.replace("mass = 0.1", "mass = 0.2"))
    assert "mass = 0.2" in (tmp_path / "pinch-weight-point").read_text()
    assert main(["solve", "pinch-weight-point", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["contacts"][0]["normal_force"] == pytest.approx(0.2 * 9.81 / (2 * 0.5), rel=1e-6)


def test_unknown_name_lists_the_bundled_problems(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "allegro-spere"]) == 2
    err = capsys.readouterr().err
    assert "allegro-spere" in err and "not the name of a bundled problem" in err
    for name in ("allegro-sphere", "pinch-weight-point", "tripod-hemicylinder"):
        assert name in err


def test_list_names_every_bundled_problem_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "--list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert names == sorted(p.stem for p in PROBLEMS.glob("*.toml"))


def test_list_exits_non_zero_when_no_problem_is_found(monkeypatch, capsys):
    import grasp.resources

    monkeypatch.setattr(grasp.resources, "problem_files", dict)  # an install without its data
    assert main(["solve", "--list"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and "no bundled problems found" in captured.err
