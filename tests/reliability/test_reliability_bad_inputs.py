"""The bad-input table of issue 16: every bad input is the library's own named error.

Python calls must raise a :class:`grasp.errors.GraspError` subclass (the named one in the
table); command lines must exit with code 2, print no result on stdout, name the problem
on stderr, and write or change nothing (no output folder, no plot, a database left byte
for byte as it was). Cases cover the API, the CLI's arguments, problem files, CSV data
files, study files and databases.
"""

import dataclasses
import hashlib
import math
import sqlite3
import textwrap
from pathlib import Path

import numpy as np
import pytest
from _fixtures import ONE_DESIGN_STUDY as SMALL_STUDY  # tests/_fixtures.py

import grasp
import grasp.contact.models
from grasp.cli import main
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.errors import GraspError, ProblemFileError, UnknownNameError, ValidationError
from grasp.grasping.problem import Contact, GraspProblem, contact_frame, pinch
from grasp.solvers import solve
from grasp.solvers.batch import solve_batch, solve_contact_sets

TIP = Hemisphere(0.0076, "RTV 23")
FRAME = contact_frame([1.0, 0.0, 0.0])
HUGE = int("9" * 400)


def _contact(**kw):
    base = {"name": "c", "point_world": [0, 0, 0], "frame_world": FRAME}
    return Contact(**{**base, **kw})


def _left_handed():
    R = FRAME.copy()
    R[:, 0] *= -1.0
    return R


def _frames_twice_long():
    p = pinch(0.04, wrench=[0, 0, -1, 0, 0, 0])
    P = np.array([[c.point_world for c in p.contacts]])
    R = np.array([[c.frame_world for c in p.contacts]])
    R[0, 0, :, :2] *= 2.0
    return solve_contact_sets(p, P, R)


def _nan_points():
    p = pinch(0.04, wrench=[0, 0, -1, 0, 0, 0])
    P = np.full((1, 2, 3), np.nan)
    R = np.array([[c.frame_world for c in p.contacts]])
    return solve_contact_sets(p, P, R)


def _solved():
    return solve(pinch(0.04, wrench=[0, 0, -1, 0, 0, 0]))


def _wrong_shape():
    sol = _solved()
    return dataclasses.replace(sol, wrenches_local=sol.wrenches_local[:, :1])


API = [
    ("solve(None)", lambda: solve(None), ValidationError),
    ("solve(a path)", lambda: solve("problems/pinch-weight-point.toml"), ValidationError),
    ("unknown method", lambda: solve(pinch(0.04), method="simplex"), UnknownNameError),
    ("negative radius", lambda: Hemisphere(-0.01, "RTV 23"), ValidationError),
    ("NaN radius", lambda: Hemisphere(math.nan, "RTV 23"), ValidationError),
    ("400-digit radius", lambda: Hemisphere(HUGE, "RTV 23"), ValidationError),
    ("unknown material", lambda: Hemisphere(0.0076, "RTV 9999"), UnknownNameError),
    ("negative length", lambda: Hemicylinder(0.0076, -0.01, "RTV 23"), ValidationError),
    ("material()", lambda: grasp.material("unobtainium"), UnknownNameError),
    ("zero friction", lambda: _contact(friction=0.0), ValidationError),
    ("NaN friction", lambda: _contact(friction=math.nan), ValidationError),
    ("unknown model", lambda: _contact(model="magnetic"), UnknownNameError),
    ("power law without tip", lambda: _contact(model="power_law"), ValidationError),
    (
        "fixed patch without force",
        lambda: _contact(model="fixed_patch", fingertip=TIP),
        ValidationError,
    ),
    ("f_max < f_min", lambda: _contact(normal_force_bounds=(2.0, 1.0)), ValidationError),
    ("negative f_min", lambda: _contact(normal_force_bounds=(-1.0, None)), ValidationError),
    ("non-unit normal", lambda: _contact(frame_world=2.0 * FRAME), ValidationError),
    ("left-handed frame", lambda: _contact(frame_world=_left_handed()), ValidationError),
    ("NaN point", lambda: _contact(point_world=[0, math.nan, 0]), ValidationError),
    ("no contacts", lambda: GraspProblem([]), ValidationError),
    ("duplicate names", lambda: GraspProblem([_contact(), _contact()]), ValidationError),
    ("NaN wrench", lambda: pinch(0.04, wrench=[0, 0, math.nan, 0, 0, 0]), ValidationError),
    ("5-number wrench", lambda: pinch(0.04, wrench=[0, 0, 1, 0, 0]), ValidationError),
    ("unknown objective", lambda: pinch(0.04, objective="min_cost"), UnknownNameError),
    (
        "unbounded margin",
        lambda: pinch(0.04, objective="max_margin", wrench=[0, 0, 1, 0, 0, 0]),
        ValidationError,
    ),
    ("negative mass", lambda: pinch(0.04, mass=-1.0), ValidationError),
    ("zero budget", lambda: pinch(0.04, normal_force_budget=0.0), ValidationError),
    ("limits without hand", lambda: pinch(0.04, torque_limits=[1.0]), ValidationError),
    ("fit: N <= 0", lambda: grasp.fit_power_law([0, 1, 2], [1e-3, 2e-3, 3e-3]), ValidationError),
    ("fit: 2 points", lambda: grasp.fit_power_law([1, 2], [1e-3, 2e-3]), ValidationError),
    (
        "fit: NaN",
        lambda: grasp.fit_power_law([1, 2, math.nan], [1e-3, 2e-3, 3e-3]),
        ValidationError,
    ),
    ("fit: one force", lambda: grasp.fit_power_law([2, 2, 2], [1e-3, 2e-3, 3e-3]), ValidationError),
    ("PowerLaw c < 0", lambda: grasp.PowerLaw(-1.0, 0.2), ValidationError),
    ("batch of None", lambda: solve_batch([None]), ValidationError),
    ("frames of length 2", _frames_twice_long, ValidationError),
    ("NaN contact points", _nan_points, ValidationError),
    # issue 25: inputs that were accepted silently, friction out of range, verify()'s tol
    ("radius=True", lambda: Hemisphere(True, "RTV 23"), ValidationError),
    ("radius as a string", lambda: Hemisphere("0.01", "RTV 23"), ValidationError),
    ("point as strings", lambda: _contact(point_world=["0", "0", "0"]), ValidationError),
    ("bounds (0.0,)", lambda: _contact(normal_force_bounds=(0.0,)), ValidationError),
    ("bounds of 3 numbers", lambda: _contact(normal_force_bounds=(0, 1, 2)), ValidationError),
    ("name=None", lambda: _contact(name=None), ValidationError),
    ("empty name", lambda: _contact(name=""), ValidationError),
    ("friction 1e12", lambda: _contact(friction=1e12), ValidationError),
    ("friction 1e9", lambda: _contact(friction=1e9), ValidationError),
    ("friction 1e-12", lambda: _contact(friction=1e-12), ValidationError),
    (
        "friction/k below 1e-3",
        lambda: _contact(friction=1e-3, friction_safety_factor=2),
        ValidationError,
    ),
    ("model friction 1e12", lambda: grasp.contact.models.PointContact(1e12), ValidationError),
    ("verify(tol=inf)", lambda: _solved().verify(math.inf), ValidationError),
    ("verify(tol=1.0)", lambda: _solved().verify(1.0), ValidationError),
    ("verify(tol=0)", lambda: _solved().verify(0.0), ValidationError),
    ("verify(tol=NaN)", lambda: _solved().verify(math.nan), ValidationError),
    ("verify() of (1, 1, 6) wrenches", lambda: _wrong_shape().verify(), ValidationError),
    ("solve(check_tol=1.0)", lambda: solve(pinch(0.04), check_tol=1.0), ValidationError),
]


@pytest.mark.parametrize("call, error", [c[1:] for c in API], ids=[c[0] for c in API])
def test_api_bad_input_is_a_named_error(call, error):
    with pytest.raises(error) as info:
        call()
    assert isinstance(info.value, GraspError)
    assert str(info.value)  # a message


# --- files and command lines ---------------------------------------------------------------

GOOD = textwrap.dedent(
    """
    [problem]
    name = "pinch"
    objective = "min_normal_force"

    [fingertip]
    shape = "hemisphere"
    radius = 0.0076
    material = "RTV 1701"
    friction = 0.5
    model = "point"

    [object]
    shape = "sphere"
    radius = 0.03
    mass = 0.1

    [[contacts]]
    name = "left"
    point = [-0.03, 0.0, 0.0]
    normal = [1.0, 0.0, 0.0]

    [[contacts]]
    name = "right"
    point = [0.03, 0.0, 0.0]
    normal = [-1.0, 0.0, 0.0]
    """
)

#: (id, how the good problem file is spoiled: (old, new) or raw bytes, words in the error)
PROBLEM_FILES = [
    ("not UTF-8", b'[problem]\nname = "\xff\xfe"\n', "UTF-8"),
    ("malformed TOML", b"[problem\nname = 1\n", "malformed TOML"),
    ("empty file", b"", ""),
    ("400-digit radius", ("radius = 0.03", f"radius = {HUGE}"), "digits"),
    ("radius 1e400", ("radius = 0.03", "radius = 1e400"), "finite"),
    ("negative radius", ("radius = 0.0076", "radius = -0.0076"), "radius"),
    ("radius as text", ("radius = 0.0076", 'radius = "big"'), "radius"),
    ("unknown key", ("mass = 0.1", "mass = 0.1\nmas = 0.2"), "mas"),
    ("unknown material", ('"RTV 1701"', '"RTV 9999"'), "[fingertip.material] unknown material"),
    ("unknown shape", ('shape = "sphere"', 'shape = "torus"'), "torus"),
    ("unknown model", ('model = "point"', 'model = "glue"'), "glue"),
    ("unknown objective", ('"min_normal_force"', '"min_price"'), "min_price"),
    ("zero friction", ("friction = 0.5", "friction = 0.0"), "friction"),
    ("non-unit normal", ("normal = [1.0, 0.0, 0.0]", "normal = [2.0, 0.0, 0.0]"), "normal"),
    ("normal with 2 numbers", ("normal = [1.0, 0.0, 0.0]", "normal = [1.0, 0.0]"), "normal"),
    ("NaN mass", ("mass = 0.1", "mass = nan"), "mass"),
    (
        "hand and contacts",
        ("[object]", '[hand]\nname = "allegro_right"\n\n[object]'),
        "exactly one",
    ),
    ("unknown hand", "HAND", "octopus"),
    ("unknown finger", "HAND:indx", "[hand.fingers[1]] unknown finger 'indx' of hand"),
    ("q of 2 values", "HAND:q", "[hand.q] [0.1, 0.2] is invalid: expected 16 joint values"),
    ("friction 1e12", ("friction = 0.5", "friction = 1e12"), "friction"),
    (
        "power_law_range with gamma = 1",
        (
            'model = "point"',
            'model = "power_law"\npower_law_range = {c = {min = 0.003, max = 0.004}, '
            "gamma = {min = 0.2, max = 1.0}}",
        ),
        "[fingertip.power_law_range.gamma]",
    ),
]


def _problem_file(tmp_path: Path, spoil) -> Path:
    path = tmp_path / "bad.toml"
    if spoil == "HAND":  # a hand instead of the contacts, of a name not in the registry
        hand = '[hand]\nname = "octopus"\nfingers = ["thumb", "index"]\n'
        spoil = (GOOD.split("[[contacts]]")[0] + hand).encode()
    elif spoil == "HAND:indx":  # a typo in a finger's name
        hand = '[hand]\nname = "allegro_right"\nfingers = ["thumb", "indx"]\n'
        spoil = (GOOD.split("[[contacts]]")[0] + hand).encode()
    elif spoil == "HAND:q":  # joint values of the wrong length
        hand = '[hand]\nname = "allegro_right"\nfingers = ["thumb", "index"]\nq = [0.1, 0.2]\n'
        spoil = (GOOD.split("[[contacts]]")[0] + hand).encode()
    if isinstance(spoil, bytes):
        path.write_bytes(spoil)
    else:
        old, new = spoil
        assert old in GOOD
        path.write_text(GOOD.replace(old, new, 1), encoding="utf-8")
    return path


def _run(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exn:  # argparse's own usage errors
        code = exn.code
    out, err = capsys.readouterr()
    return code, out, err


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize(
    "spoil, words", [c[1:] for c in PROBLEM_FILES], ids=[c[0] for c in PROBLEM_FILES]
)
def test_bad_problem_file_exits_2_and_writes_nothing(tmp_path, capsys, spoil, words):
    path = _problem_file(tmp_path, spoil)
    before = _files(tmp_path)
    code, out, err = _run(["solve", path, "--json", "--plot", tmp_path / "f.png"], capsys)
    assert code == 2 and out == ""
    assert "bad.toml" in err and words in err, err
    assert "Traceback" not in err
    assert _files(tmp_path) == before
    # the Python reader gives the named error too
    with pytest.raises((ProblemFileError, UnknownNameError)) as exn:
        grasp.load_problem(path)
    assert words in str(exn.value) and (not str(exn.value) or "bad.toml" in str(exn.value))


def test_good_problem_file_is_the_control(tmp_path, capsys):
    path = _problem_file(tmp_path, ('name = "pinch"', 'name = "pinch"'))
    code, out, _ = _run(["solve", path, "--json"], capsys)
    assert code == 0 and '"optimal"' in out


CLI = [
    ("missing file", ["solve", "{tmp}/nope.toml"], "nope.toml"),
    ("a folder as the file", ["solve", "{tmp}"], "bundled"),
    ("unknown method", ["solve", "{good}", "--method", "simplex"], "simplex"),
    ("plot into a missing folder", ["solve", "{good}", "--plot", "{tmp}/no/f.png"], "no"),
    ("view into a missing folder", ["solve", "{good}", "--view", "{tmp}/no/v.html"], "no"),
    ("unknown command", ["squeeze"], "squeeze"),
    ("fit: missing units", ["fit", "{csv}"], "units"),
    ("fit: unknown method", ["fit", "{csv}", "--units", "mm", "--method", "magic"], "magic"),
    ("design: negative max rows", ["design", "{study}", "--max-rows", "-3"], "max-rows"),
    ("design: --top 0", ["design", "{study}", "--top", "0", "--out", "{tmp}/out"], "--top"),
    ("design: --top -5", ["design", "{study}", "--top", "-5", "--out", "{tmp}/out"], "--top"),
    (
        "design: database in a missing folder",
        ["design", "{study}", "--database", "{tmp}/no/r.sqlite", "--out", "{tmp}/out"],
        "no of the results database does not exist",
    ),
]


def _good_inputs(tmp_path: Path) -> dict[str, Path]:
    good = tmp_path / "good.toml"
    good.write_text(GOOD, encoding="utf-8")
    csv = tmp_path / "data.csv"
    csv.write_text("force,width\n1,2.0\n2,2.3\n4,2.7\n8,3.1\n", encoding="utf-8")
    study = tmp_path / "study.toml"
    study.write_text(SMALL_STUDY, encoding="utf-8")
    return {"tmp": tmp_path, "good": good, "csv": csv, "study": study}


@pytest.mark.parametrize("argv, words", [c[1:] for c in CLI], ids=[c[0] for c in CLI])
def test_bad_command_line_exits_2_and_writes_nothing(tmp_path, capsys, argv, words):
    names = _good_inputs(tmp_path)
    argv = [a.format(**names) for a in argv]
    before = _files(tmp_path)
    code, out, err = _run(argv, capsys)
    assert code == 2 and out == ""
    assert words in err and "Traceback" not in err, err
    assert _files(tmp_path) == before


CSVS = [
    ("not UTF-8", b"force,width\n1,\xff\n", "text"),
    ("a word in a cell", b"force,width\n1,2.0\n2,wide\n4,2.7\n", "wide"),
    ("zero force", b"force,width\n0,2.0\n2,2.3\n4,2.7\n", "0"),
    ("negative width", b"force,width\n1,2.0\n2,-2.3\n4,2.7\n", "-2.3"),
    ("two rows", b"force,width\n1,2.0\n2,2.3\n", "3"),
    ("ragged rows", b"force,width\n1,2.0\n2,2.3,9\n4,2.7\n", "column"),
    ("one distinct force", b"force,width\n2,2.0\n2,2.3\n2,2.7\n", "distinct"),
    ("empty", b"", "no data rows"),
    ("header only", b"force,width\n", "no data rows"),
    ("NaN cell", b"force,width\n1,2.0\n2,nan\n4,2.7\n", "nan"),
]


@pytest.mark.parametrize("data, words", [c[1:] for c in CSVS], ids=[c[0] for c in CSVS])
def test_bad_csv_exits_2_and_writes_nothing(tmp_path, capsys, data, words):
    path = tmp_path / "data.csv"
    path.write_bytes(data)
    before = _files(tmp_path)
    code, out, err = _run(
        ["fit", path, "--units", "mm", "--json", "--plot", tmp_path / "p.png"], capsys
    )
    assert code == 2 and out == ""
    assert words in err and "Traceback" not in err, err
    assert _files(tmp_path) == before


STUDIES = [
    ("not UTF-8", b'[study]\nname = "\xff"\n', "UTF-8"),
    ("malformed TOML", b"[study\n", "malformed TOML"),
    (
        "unknown key",
        ("reference_force = 5.0", "reference_force = 5.0\nreference_farce = 1"),
        "farce",
    ),
    ("unknown material", ('["RTV 23"]', '["RTV 9999"]'), "RTV 9999"),
    ("unknown shape", ('["hemisphere"]', '["cube"]'), "cube"),
    ("negative radius", ("radius = [0.0076]", "radius = [-0.0076]"), "radius"),
    ("400-digit radius", ("radius = [0.0076]", f"radius = [{HUGE}]"), "digits"),
    (
        "a billion radii",
        ("radius = [0.0076]", "radius = {min = 0.004, max = 0.016, num = 1e9}"),
        "radius",
    ),
    ("no tasks", ("[[tasks]]", "[[not_tasks]]"), "tasks"),
    ("NaN friction", ("friction = 0.8", "friction = nan"), "friction"),
    (
        "length = [1e12]",
        ("radius = [0.0076]", "radius = [0.0076]\nlength = [1e12]"),
        "[design.length[0]]",
    ),
    (
        "database in a missing folder",
        ('name = "tiny"', 'name = "tiny"\ndatabase = "no/such/r.sqlite"'),
        "[study.database]",
    ),
    (
        "unknown object shape in a task",
        ('object = {shape = "box"', 'object = {shape = "blob"'),
        "[tasks[0].object.shape] unknown object shape 'blob'",
    ),
]


@pytest.mark.parametrize("spoil, words", [c[1:] for c in STUDIES], ids=[c[0] for c in STUDIES])
def test_bad_study_exits_2_and_writes_nothing(tmp_path, capsys, spoil, words):
    path = tmp_path / "study.toml"
    if isinstance(spoil, bytes):
        path.write_bytes(spoil)
    else:
        assert spoil[0] in SMALL_STUDY
        path.write_text(SMALL_STUDY.replace(*spoil, 1), encoding="utf-8")
    before = _files(tmp_path)
    code, out, err = _run(["design", path, "--json", "--out", tmp_path / "out", "--quiet"], capsys)
    assert code == 2 and out == ""
    assert words in err and "Traceback" not in err, err
    assert _files(tmp_path) == before


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _sqlite(path: Path, script: str) -> None:
    conn = sqlite3.connect(path)
    with conn:
        conn.executescript(script)
    conn.close()


DATABASES = [
    (
        "unrelated results table",
        "CREATE TABLE results (id INTEGER, score REAL); INSERT INTO results VALUES (1, 2.5);",
    ),
    (
        "unrelated other table",
        "CREATE TABLE invoices (id INTEGER); INSERT INTO invoices VALUES (7);",
    ),
    ("a text file", None),
]


@pytest.mark.parametrize("script", [c[1] for c in DATABASES], ids=[c[0] for c in DATABASES])
def test_foreign_database_is_refused_and_left_untouched(tmp_path, capsys, script):
    study = tmp_path / "study.toml"
    study.write_text(SMALL_STUDY, encoding="utf-8")
    db = tmp_path / "theirs.sqlite"
    if script is None:
        db.write_text("my notes, not a database\n", encoding="utf-8")
    else:
        _sqlite(db, script)
    before, files = _digest(db), _files(tmp_path)
    argv = ["design", study, "--database", db, "--out", tmp_path / "out", "--quiet", "--json"]
    code, out, err = _run(argv, capsys)
    assert code == 2 and out == ""
    assert "theirs.sqlite" in err and "Traceback" not in err, err
    assert _digest(db) == before and _files(tmp_path) == files


# --- outputs that cannot be written: exit code 4, one line (issue 25) ----------------------

#: (id, command line; ``{dir}`` is a folder whose name ends like a file the command writes)
OUTPUTS = [
    ("solve --plot onto a folder", ["solve", "{good}", "--plot", "{tmp}/f.png"]),
    ("solve --view onto a folder", ["solve", "{good}", "--view", "{tmp}/v.html"]),
    ("fit --plot onto a folder", ["fit", "{csv}", "--units", "mm", "--plot", "{tmp}/p.png"]),
    (
        "design --database onto a folder",
        ["design", "{study}", "--database", "{tmp}/r.sqlite", "--out", "{tmp}/out", "--quiet"],
    ),
]


@pytest.mark.parametrize("argv", [c[1] for c in OUTPUTS], ids=[c[0] for c in OUTPUTS])
def test_an_output_that_cannot_be_written_exits_4_with_one_line(tmp_path, capsys, argv):
    # a folder where the file should go: the operating system refuses to write it (a
    # read-only folder does the same for a normal user; these tests may run as root)
    names = _good_inputs(tmp_path)
    for target in ("f.png", "v.html", "p.png", "r.sqlite"):
        (tmp_path / target).mkdir()
    argv = [a.format(**names) for a in argv]
    code, _, err = _run(argv, capsys)
    assert code == 4, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "cannot" in lines[0] and "Traceback" not in err, err
    assert str(tmp_path) in lines[0]  # the file is named


def test_the_table_has_at_least_60_cases():
    n = len(API) + len(PROBLEM_FILES) + len(CLI) + len(CSVS) + len(STUDIES) + len(DATABASES)
    assert n + len(OUTPUTS) >= 60
