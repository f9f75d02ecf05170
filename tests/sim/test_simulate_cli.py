"""``grasp simulate`` on bundled names, with the six-axis protocol, and on a folder."""

import json
import re
from pathlib import Path

import pytest

from grasp import resources
from grasp.cli import main

PROBLEMS = Path(__file__).parents[2] / "problems"


def _schema_errors(record):
    """What ``grasp schema simulate`` finds wrong with a record (none: valid)."""
    import jsonschema

    schema = resources.schema("simulate")
    jsonschema.Draft202012Validator.check_schema(schema)
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(record)]


def _folder_of_two(tmp_path):
    """panda-box as bundled (holds) and without its safety factor (slips at scale 1)."""
    folder = tmp_path / "grasps"
    folder.mkdir()
    text = (PROBLEMS / "panda-box.toml").read_text(encoding="utf-8")
    (folder / "panda-box.toml").write_text(text, encoding="utf-8")
    bare = re.sub(r"^friction_safety_factor\s*=.*$", "", text, flags=re.MULTILINE)
    bare = bare.replace('name = "panda-box"', 'name = "panda-box-bare"', 1)
    (folder / "panda-box-bare.toml").write_text(bare, encoding="utf-8")
    (folder / "notes.txt").write_text("not a problem file", encoding="utf-8")
    return folder


@pytest.mark.slow  # two spawned worker processes start from a clean interpreter: ~30 s
def test_folder_of_two_writes_the_table_and_the_summary(tmp_path, capsys):
    folder = _folder_of_two(tmp_path)
    out = tmp_path / "summary.json"
    code = main(["simulate", str(folder), "--jobs", "2", "--out", str(out)])
    assert code == 1  # one of the two slips
    text = capsys.readouterr().out
    rows = [line.split() for line in text.splitlines() if line.startswith("panda-box")]
    assert sorted((r[0], r[2]) for r in rows) == [("panda-box", "yes"), ("panda-box-bare", "NO")]
    assert "held      1 of 2 problems; success rate 50.0 %" in text
    assert re.search(r"slips     panda-box-bare, case 0: [\d.e+]+ mm", text)
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["problems"] == 2 and d["held"] == 1 and d["success_rate"] == 0.5
    assert [r["problem"] for r in d["results"]] == ["panda-box-bare", "panda-box"]  # by file
    (failure,) = d["failures"]
    assert failure["problem"] == "panda-box-bare" and failure["case"] == 0
    # how far it went: past a held bound (1 mm, 1 deg)
    assert failure["translation_mm"] > 1.0 or failure["rotation_deg"] > 1.0
    assert not (tmp_path / "summary.json.tmp").exists()


def test_folder_json_matches_the_records_of_single_runs(tmp_path, capsys):
    folder = _folder_of_two(tmp_path)
    assert main(["simulate", str(folder), "--jobs", "1", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert _schema_errors(d) == []
    for r in d["results"]:
        assert main(["simulate", r["file"], "--json"]) == (0 if r["held"] else 1)
        single = json.loads(capsys.readouterr().out)
        assert _schema_errors(single) == []
        assert single["held"] == r["held"]
        # the same solve and scene: the same motion to round-off
        assert single["translation_mm"] == pytest.approx(r["translation_mm"], rel=1e-6, abs=1e-9)


def test_simulate_takes_a_bundled_name_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "panda-box", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["problem"] == "panda-box" and d["held"] is True and d["protocol"] == "load"
    assert main(["simulate", "panda-bx"]) == 2
    err = capsys.readouterr().err
    assert "not the name of a bundled problem" in err and "panda-box" in err


def test_cli_six_axis_json(tmp_path, capsys):
    xml = tmp_path / "six.xml"
    code = main(
        ["simulate", "panda-box", "--protocol", "six-axis", "--json", "--save-xml", str(xml)]
    )
    d = json.loads(capsys.readouterr().out)
    assert code == (0 if d["held"] else 1)
    assert d["protocol"] == "six-axis" and d["gravity"] is False
    assert d["success_rate"] == pytest.approx(sum(t["held"] for t in d["trials"]) / 6)
    assert d["success_rate"] == 1.0  # the target on a bundled hand
    for t in d["trials"]:
        assert set(t) == {"direction", "held", "translation_mm", "rotation_deg"}
    assert 'condim="6"' in xml.read_text(encoding="utf-8")
    assert d["grip"]["grip"] == "stiffness" and _schema_errors(d) == []
    bad = json.loads(json.dumps(d))
    bad["grip"]["grip"] = "median"  # not a grip the protocol makes
    assert _schema_errors(bad)


@pytest.mark.parametrize(
    "argv",
    [
        ["--protocol", "six-axis", "--threshold"],
        ["--protocol", "six-axis", "--no-gravity"],
        ["--jobs", "2"],
    ],
)
def test_cli_rejects_options_that_do_not_fit(capsys, argv):
    assert main(["simulate", "pinch-weight-point", *argv]) == 2
    err = capsys.readouterr().err
    named = [a for a in argv if a.startswith("--") and a != "--protocol"][0]
    assert "error" in err and named in err  # the option that does not fit is named


def test_cli_six_axis_folder_rejects_no_gravity(tmp_path, capsys):
    folder = _folder_of_two(tmp_path)
    assert main(["simulate", str(folder), "--protocol", "six-axis", "--no-gravity"]) == 2
    assert "--no-gravity" in capsys.readouterr().err


def test_cli_reports_the_condim_its_scene_uses(tmp_path, capsys):
    # a point-contact pinch: its scene's pairs are condim 3 (no torsion), and so is the JSON
    xml = tmp_path / "pinch.xml"
    main(["simulate", "pinch-weight-point", "--json", "--save-xml", str(xml)])
    d = json.loads(capsys.readouterr().out)
    used = {int(c) for c in re.findall(r'<pair [^>]*condim="(\d)"', xml.read_text("utf-8"))}
    assert used == {3} and d["mujoco"]["condim"] == 3
    # a soft pinch: condim 4 in both
    main(["simulate", "pinch-torsion-power-law", "--json", "--save-xml", str(xml)])
    d = json.loads(capsys.readouterr().out)
    used = {int(c) for c in re.findall(r'<pair [^>]*condim="(\d)"', xml.read_text("utf-8"))}
    assert used == {4} and d["mujoco"]["condim"] == 4


def test_cli_folder_errors(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["simulate", str(empty)]) == 2
    assert "no problem files" in capsys.readouterr().err
    folder = _folder_of_two(tmp_path)
    assert main(["simulate", str(folder), "--jobs", "0"]) == 2
    assert "--jobs" in capsys.readouterr().err


def test_cli_no_gravity_applies_the_weight_at_the_object(capsys):
    assert main(["simulate", "allegro-sphere", "--json", "--no-gravity"]) == 0
    off = json.loads(capsys.readouterr().out)
    assert off["gravity"] is False and off["mujoco"]["gravity"] is False and off["held"]
    assert main(["simulate", "allegro-sphere", "--json"]) == 0
    on = json.loads(capsys.readouterr().out)
    assert on["gravity"] is True and on["held"]


def test_folder_with_a_broken_file_reports_it_and_runs_the_rest(tmp_path, capsys):
    folder = tmp_path / "mixed"
    folder.mkdir()
    text = (PROBLEMS / "pinch-weight-point.toml").read_text(encoding="utf-8")
    (folder / "good.toml").write_text(text, encoding="utf-8")
    (folder / "broken.toml").write_text("[problem\nname = ", encoding="utf-8")
    assert main(["simulate", str(folder), "--jobs", "1", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["problems"] == 2
    broken = [f for f in d["failures"] if "error" in f]
    assert len(broken) == 1 and broken[0]["problem"] == "broken"
    assert "malformed TOML" in broken[0]["error"]
    good = [r for r in d["results"] if r["problem"] == "pinch-weight-point"]
    assert len(good) == 1 and good[0]["status"] == "optimal" and "held" in good[0]


def test_a_summary_that_cannot_be_written_names_it_and_leaves_nothing(tmp_path):
    from grasp.cli import write_json
    from grasp.errors import OutputError

    target = tmp_path / "summary.json"
    target.mkdir()  # a folder where the summary should go
    with pytest.raises(OutputError, match=r"cannot write .*summary\.json: ") as e:
        write_json(target, {"held": 1})
    assert ".tmp" not in str(e.value) and isinstance(e.value, OSError)  # exit 4 in the CLI
    assert not (tmp_path / "summary.json.tmp").exists()


def _roomy_panda_box(tmp_path):
    """panda-box solved with 60 % of friction in reserve: its grasp holds at 0.8 (0.625)."""
    text = (PROBLEMS / "panda-box.toml").read_text(encoding="utf-8")
    assert "friction_safety_factor = 1.2" in text
    path = tmp_path / "panda-box-roomy.toml"
    path.write_text(text.replace("friction_safety_factor = 1.2", "friction_safety_factor = 1.6"))
    return path


def test_cli_threshold_widens_its_bracket_below_a_grasp_that_holds_at_0_8(tmp_path, capsys):
    # a grasp with a wide friction reserve holds at 0.8 (a cut squeeze is not a scaled
    # optimum: the joint springs share the load anew): the bracket's low end moves down until
    # the grasp slips, and the threshold found lies between that slipping end and 0.8 and is
    # seen to hold
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.sim import simulate
    from grasp.solvers import solve

    path = _roomy_panda_box(tmp_path)
    assert main(["simulate", str(path), "--json", "--threshold"]) == 0
    d = json.loads(capsys.readouterr().out)
    s = d["threshold"]
    assert 0.1 < s < 0.8
    spec = read_problem_file(path)
    sol = solve(build_problem(spec))
    assert simulate(spec.object, sol, scale=s).held
    assert not simulate(spec.object, sol, scale=s - 0.01).held


def test_threshold_names_the_lowest_scale_it_tried_when_it_still_holds(tmp_path):
    from grasp.errors import ValidationError
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.sim import threshold
    from grasp.solvers import solve

    spec = read_problem_file(_roomy_panda_box(tmp_path))
    sol = solve(build_problem(spec))
    with pytest.raises(ValidationError) as e:  # holds at 0.8: without lowest, no widening
        threshold(spec.object, sol, low=0.8, high=1.0)
    assert e.value.name == "low" and e.value.value == 0.8
    with pytest.raises(ValidationError) as e:  # holds down to the lowest end allowed
        threshold(spec.object, sol, low=0.8, high=1.0, lowest=0.7)
    assert e.value.name == "low" and e.value.value == 0.7
    with pytest.raises(ValidationError, match="lowest"):
        threshold(spec.object, sol, low=0.8, lowest=0.9)


def _unknown_finger(tmp_path):
    """The bundled allegro-sphere with a misspelt finger ('midle')."""
    text = (PROBLEMS / "allegro-sphere.toml").read_text(encoding="utf-8")
    assert '"index", "middle"]' in text
    bad = tmp_path / "typo-finger.toml"
    bad.write_text(text.replace('"index", "middle"]', '"index", "midle"]'), encoding="utf-8")
    return bad


@pytest.mark.parametrize("protocol", ["load", "six-axis"])
def test_an_unknown_finger_names_the_file_the_key_and_the_value(tmp_path, capsys, protocol):
    bad = _unknown_finger(tmp_path)
    assert main(["simulate", str(bad), "--protocol", protocol]) == 2
    err = capsys.readouterr().err
    # as grasp solve words it: the file, the key, the bad name and the known ones
    assert f"{bad}: [hand.fingers[2]] unknown finger 'midle'" in err
    assert "'middle'" in err and "Traceback" not in err


def test_a_folder_names_the_file_of_an_unknown_finger(tmp_path, capsys):
    folder = tmp_path / "grasps"
    folder.mkdir()
    bad = _unknown_finger(folder)
    assert main(["simulate", str(folder), "--jobs", "1", "--json"]) == 1
    (failure,) = json.loads(capsys.readouterr().out)["failures"]
    assert str(bad) in failure["error"] and "unknown finger 'midle'" in failure["error"]
