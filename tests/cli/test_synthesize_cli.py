"""grasp synthesize: files written as it goes, the summary's schema, resume, exit codes."""

import json

import jsonschema
import numpy as np
import pytest

import grasp
from grasp import resources
from grasp.cli import main
from grasp.grasping.build import load_problem

SHAKE = """\
[problem]
name = "gripper-shake"
description = "parallel gripper, 30 mm ball, shaken up and down by 1 N"
objective = "min_normal_force"

[fingertip]
shape = "hemisphere"
radius = 0.0076
material = "RTV 1701"
friction = 0.8
model = "power_law"

[object]
shape = "sphere"
radius = {radius}
mass = 0.1

[load]
gravity = [0.0, 0.0, 0.0]
wrenches = [[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]]

[hand]
name = "parallel_gripper"
fingers = ["left", "right"]
"""


def _file(tmp_path, radius=0.03, extra=""):
    p = tmp_path / "shake.toml"
    p.write_text(SHAKE.format(radius=radius) + extra, encoding="utf-8")
    return p


def _spy(monkeypatch):
    """Count the chunks actually searched (the real synthesis runs)."""
    import grasp.synthesis as synthesis

    calls = []
    real = synthesis.synthesize_tables

    def counted(*args, **kw):
        calls.append(len(kw["starts"]))
        return real(*args, **kw)

    monkeypatch.setattr(synthesis, "synthesize_tables", counted)
    return calls


def test_writes_problem_files_summary_and_gallery_that_grasp_solve_reproduces(
    tmp_path, capsys, monkeypatch
):
    calls = _spy(monkeypatch)
    out = tmp_path / "out"
    args = ["synthesize", str(_file(tmp_path)), "--n", "3", "--starts", "16", "--out", str(out)]
    assert main(args + ["--view"]) == 0
    assert calls == [8, 8]  # two chunks of CHUNK starts
    printed = capsys.readouterr().out
    assert "grasp-00.toml" in printed and "summary.json" in printed
    summary = json.loads((out / "summary.json").read_text())
    jsonschema.Draft202012Validator(resources.schema("synthesis")).validate(summary)
    assert summary["complete"] and sorted(summary["chunks_done"]) == [0, 1]
    grasps = summary["grasps"]
    assert 1 <= len(grasps) <= 3
    objectives = [g["objective"] for g in grasps]
    assert objectives == sorted(objectives)
    # best: along the load axis, one squeeze per case: 2 F (closed form, test_synthesis)
    assert objectives[0] == pytest.approx(2.0, rel=1e-3)
    for g in grasps:
        sol = grasp.solve(load_problem(out / g["file"]))
        assert sol.status == "optimal"
        assert sol.objective == pytest.approx(g["objective"], rel=1e-9)
        np.testing.assert_allclose(sol.normal_forces, g["normal_forces"], rtol=1e-9, atol=1e-12)
    assert sorted(p.name for p in out.glob("grasp-*.toml")) == [g["file"] for g in grasps]
    assert (out / "gallery.png").stat().st_size > 10_000
    assert "<html" in (out / "grasp-00.html").read_text()[:500].lower()


def test_a_rerun_resumes_and_an_interrupted_run_redoes_only_the_missing_chunk(
    tmp_path, capsys, monkeypatch
):
    calls = _spy(monkeypatch)
    out = tmp_path / "out"
    args = ["synthesize", str(_file(tmp_path)), "--n", "2", "--starts", "16", "--out", str(out)]
    args += ["--no-gallery", "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    assert len(calls) == 2
    # the same run again: nothing to do, the same answer
    assert main(args) == 0
    assert len(calls) == 2
    assert json.loads(capsys.readouterr().out)["grasps"] == first["grasps"]
    # as if interrupted after chunk 0: only chunk 1 runs again
    path = out / "summary.json"
    s = json.loads(path.read_text())
    s["chunks_done"], s["complete"] = [0], False
    path.write_text(json.dumps(s))
    assert main(args) == 0
    assert len(calls) == 3
    again = json.loads(capsys.readouterr().out)
    assert again["complete"]
    assert [g["objective"] for g in again["grasps"]] == [g["objective"] for g in first["grasps"]]
    # the table says what this run resumed
    assert main(args[:-1]) == 0
    assert "all resumed from an earlier run's summary.json" in capsys.readouterr().out
    s = json.loads(path.read_text())
    s["chunks_done"], s["complete"] = [0], False
    path.write_text(json.dumps(s))
    assert main(args[:-1]) == 0
    assert len(calls) == 4
    assert "1 of 2 chunks resumed" in capsys.readouterr().out
    # other options: a fresh run (the summary's hash differs)
    assert main([*args[:-2], "--seed", "1", "--no-gallery", "--json"]) == 0
    assert len(calls) == 6


def test_no_closure_no_six_axis_keeps_the_cradle_that_the_default_rejects(tmp_path, capsys):
    # under its weight alone, mu = 0.8: the least force is the cradle m g / sqrt(1 + mu^2)
    # (tests/synthesis/test_synthesis.py), not in force closure
    from grasp.quality.closure import force_closure

    text = SHAKE.format(radius=0.03).replace(
        "gravity = [0.0, 0.0, 0.0]\nwrenches = [[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], "
        "[0.0, 0.0, -1.0, 0.0, 0.0, 0.0]]",
        "gravity = [0.0, 0.0, -9.81]",
    )
    assert "wrenches" not in text
    path = tmp_path / "weight.toml"
    path.write_text(text, encoding="utf-8")
    schema = jsonschema.Draft202012Validator(resources.schema("synthesis"))
    summaries = {}
    for flag in ([], ["--no-closure", "--no-six-axis"]):
        out = tmp_path / ("open" if flag else "closed")
        args = ["synthesize", str(path), "--n", "2", "--starts", "8", "--out", str(out)]
        assert main([*args, *flag, "--no-gallery", "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        schema.validate(summary)
        assert summary["options"]["require_closure"] is not bool(flag)
        assert summary["options"]["require_six_axis"] is not bool(flag)
        summaries[bool(flag)] = (out, summary)

    def rejected(summary):
        return sum(c.get("not force closure", 0) for c in summary["outcomes"].values())

    out, open_ = summaries[True]
    cradle = open_["grasps"][0]["objective"]
    assert cradle == pytest.approx(0.1 * 9.81 / np.sqrt(1 + 0.8**2), rel=1e-3)
    assert not force_closure(load_problem(out / open_["grasps"][0]["file"])).is_force_closure
    assert rejected(open_) == 0
    out, closed = summaries[False]
    assert rejected(closed) >= 1
    for g in closed["grasps"]:
        assert force_closure(load_problem(out / g["file"])).is_force_closure
        assert g["objective"] > cradle * (1 + 1e-3)


def test_no_grasp_is_exit_code_1_with_the_reasons(tmp_path, capsys):
    path = _file(tmp_path, radius=0.2)  # only a cradle reaches it; it cannot hold both cases
    out = tmp_path / "out"
    code = main(["synthesize", str(path), "--starts", "4", "--max-iter", "5", "--out", str(out)])
    assert code == 1
    printed = capsys.readouterr().out
    assert "infeasible under the loads" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["grasps"] == [] and summary["complete"]
    assert not (out / "gallery.png").exists()


@pytest.mark.parametrize(
    ("extra", "named", "option"),
    [
        ("q = [0.01, 0.01]\n", "hand.q", []),
        ("", "--n", ["--n", "0"]),
        ("", "--workers", ["--workers", "0"]),
        ("", "--edge-clearance", ["--edge-clearance", "-0.001"]),
        ("", "--edge-clearance", ["--edge-clearance", "nan"]),
    ],
)
def test_bad_input_is_exit_code_2_naming_the_value(tmp_path, capsys, extra, named, option):
    path = _file(tmp_path, extra=extra)
    code = main(["synthesize", str(path), "--n", "2", *option, "--out", str(tmp_path / "o")])
    assert code == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_edge_clearance_is_an_option_of_the_summary_and_its_grasps_keep_it(tmp_path, capsys):
    from grasp.geometry import Box
    from grasp.hands.edges import edge_distance

    text = SHAKE.format(radius=0.03).replace(
        'shape = "sphere"\nradius = 0.03', 'shape = "box"\nsize = [0.05, 0.05, 0.05]'
    )
    assert "box" in text
    path = tmp_path / "box.toml"
    path.write_text(text, encoding="utf-8")
    schema = jsonschema.Draft202012Validator(resources.schema("synthesis"))
    box = Box(size=(0.05, 0.05, 0.05), mass=0.1)
    keys = []
    for option in ([], ["--edge-clearance", "0.018"]):
        out = tmp_path / ("wide" if option else "default")
        args = ["synthesize", str(path), "--n", "2", "--starts", "8", "--out", str(out)]
        assert main([*args, *option, "--no-gallery", "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        schema.validate(summary)
        e = summary["options"]["edge_clearance"]
        assert e == (0.018 if option else None)
        least = 0.018 if option else 0.5 * 0.0076
        for g in summary["grasps"]:
            assert min(edge_distance(box, p) for p in g["points"]) >= least - 1e-6
        keys.append(summary["input_sha256"])
    assert keys[0] != keys[1]


def test_workers_run_the_chunks_in_processes_with_the_one_by_one_answer(tmp_path, capsys):
    path = _file(tmp_path)
    summaries = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}"
        args = ["synthesize", str(path), "--n", "3", "--starts", "16", "--max-iter", "20"]
        assert main([*args, "--workers", workers, "--out", str(out), "--no-gallery"]) == 0
        capsys.readouterr()
        summaries.append(json.loads((out / "summary.json").read_text()))
    one, two = summaries
    assert two["complete"] and two["chunks"] == 2 and two["chunks_done"] == [0, 1]
    assert two["outcomes"] == one["outcomes"]
    assert len(two["grasps"]) == len(one["grasps"]) >= 1
    for a, b in zip(one["grasps"], two["grasps"], strict=True):
        assert b["objective"] == pytest.approx(a["objective"], rel=1e-12)
        np.testing.assert_allclose(b["q"], a["q"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(b["base_position"], a["base_position"], rtol=0, atol=1e-12)


def test_objects_folder_runs_on_dask_one_resumable_folder_each(tmp_path, capsys):
    from dask.distributed import LocalCluster

    objects = tmp_path / "objects"
    objects.mkdir()
    (objects / "ball.toml").write_text('[object]\nshape = "sphere"\nradius = 0.03\nmass = 0.1\n')
    (objects / "cube.toml").write_text('[object]\nshape = "box"\nsize = [0.04, 0.04, 0.04]\n')
    (objects / "bad.toml").write_text('[object]\nshape = "cone"\n')
    out = tmp_path / "out"
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False)
    try:
        args = ["synthesize", str(_file(tmp_path)), "--objects", str(objects), "--out", str(out)]
        args += ["--n", "2", "--starts", "4", "--max-iter", "20", "--json"]
        args += ["--scheduler", cluster.scheduler_address]
        assert main(args) == 1  # the cone file has no grasp: an error row, not a crash
        index = json.loads(capsys.readouterr().out)
        rows = {r["object"]: r for r in index["objects"]}
        assert set(rows) == {"ball", "bad", "cube"}
        assert "cone" in rows["bad"]["error"]
        validator = jsonschema.Draft202012Validator(resources.schema("synthesis"))
        for name in ("ball", "cube"):
            assert rows[name]["grasps"] >= 1 and rows[name]["complete"]
            summary = json.loads((out / name / "summary.json").read_text())
            validator.validate(summary)
            g = summary["grasps"][0]
            problem = load_problem(out / name / g["file"])
            assert problem.name.endswith(f"-{name}-0")  # the grasp is named after its object
            sol = grasp.solve(problem)
            assert sol.objective == pytest.approx(g["objective"], rel=1e-9)
            assert sol.objective == pytest.approx(rows[name]["best_objective"], rel=1e-12)
        # both objects shaken by +-1 N along z: the antipodal grasp along z, 2 N
        assert rows["ball"]["best_objective"] == pytest.approx(2.0, rel=2e-3)
        assert json.loads((out / "dataset.json").read_text()) == index
        # a rerun resumes: every chunk is done, nothing is searched again
        before = {n: (out / n / "summary.json").stat().st_mtime_ns for n in ("ball", "cube")}
        assert main(args) == 1
        again = json.loads(capsys.readouterr().out)
        assert [r.get("best_objective") for r in again["objects"]] == [
            r.get("best_objective") for r in index["objects"]
        ]
        after = {n: (out / n / "summary.json").stat().st_mtime_ns for n in ("ball", "cube")}
        assert after == before
    finally:
        cluster.close()


def test_a_bundled_problem_by_name(tmp_path, capsys, monkeypatch):
    # like grasp solve and simulate: a name from grasp solve --list, from any folder
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    code = main(["synthesize", "synthesize-allegro-sphere", "--out", str(out), "--n", "1"])
    assert code in (0, 1), capsys.readouterr().err  # 1: no grasp, still an answer
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["problem"].endswith("synthesize-allegro-sphere.toml")
    assert main(["synthesize", "no-such-problem", "--out", str(out)]) == 2
    assert "synthesize-allegro-sphere" in capsys.readouterr().err  # the names are listed


def test_without_numba_exit_code_2_and_no_output_folder(tmp_path, monkeypatch, capsys):
    import grasp.solvers.engine as engine

    monkeypatch.setattr(engine, "available", lambda: False)  # as if numba were not installed
    out = tmp_path / "out"
    args = ["synthesize", str(_file(tmp_path)), "--n", "1", "--starts", "2", "--out", str(out)]
    code = main(args)
    assert code == 2
    assert "numba" in capsys.readouterr().err
    assert not out.exists()
