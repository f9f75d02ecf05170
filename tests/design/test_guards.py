"""Study guards: named errors, a size limit, foreign databases refused, workers die with us."""

import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from _fixtures import gripper_twist_study  # tests/_fixtures.py

from grasp.cli import main
from grasp.design.space import DesignSpace
from grasp.design.study import DEFAULT_MAX_ROWS, read_study, run_study
from grasp.errors import ProblemFileError, UnknownNameError, ValidationError


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        ("[study]", '[study]\nrank_by = "cost"', "study.rank_by", ["'cost'", "'grip_force'"]),
        ('"RTV 240"', '"RTV 9000"', "design.materials[1]", ["'RTV 9000'", "'RTV 1701'"]),
        ('"hemicylinder"]', '"cube"]', "design.shapes[1]", ["'cube'", "'hemisphere'"]),
        ('shape = "box"', 'shape = "pyramid"', "tasks[0].object.shape", ["'pyramid'", "'box'"]),
    ],
)
def test_unknown_names_name_the_file_and_key(tmp_path, small_text, old, new, key, words):
    path = tmp_path / "bad.toml"
    path.write_text(small_text.replace(old, new, 1))
    with pytest.raises(UnknownNameError) as info:
        read_study(path)
    assert info.value.key == key
    assert info.value.path == path
    message = str(info.value)
    assert message.startswith(f"{path}: [{key}] unknown")
    for word in words:
        assert word in message


def test_cli_prints_file_and_key_of_an_unknown_name(tmp_path, small_text, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(small_text.replace("[study]", '[study]\nrank_by = "cost"'))
    assert main(["design", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: [study.rank_by] unknown ranking 'cost'" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        (
            '"left", "right"]',
            '"left", "rigth"]',
            "tasks[0].hand.fingers[1]",
            ["'rigth'", "'right'"],
        ),
        ('name = "parallel_gripper"', 'name = "paralel_gripper"', "tasks[0].hand", ["'trifinger'"]),
    ],
)
def test_a_hand_tasks_unknown_hand_or_finger_is_bad_input(tmp_path, capsys, old, new, key, words):
    # found when the study is read, not in each design's solve (each row "failed", exit 1)
    text = gripper_twist_study()
    assert old in text
    path = tmp_path / "hand.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(UnknownNameError) as info:
        read_study(path)
    assert info.value.key == key and info.value.path == path
    assert all(word in str(info.value) for word in words)
    out = tmp_path / "o"
    assert main(["design", str(path), "--out", str(out), "--quiet", "--no-plots"]) == 2
    assert f"{path}: [{key}] unknown" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    "space",
    [
        DesignSpace(radius=(0.004, 0.008, 0.012), length=(0.01, 0.02), friction=(0.5, 1.0)),
        DesignSpace(shapes=("hemicylinder",), radius=(0.004, 0.01), length=(0.01,) * 3),
        DesignSpace(sampling="random", samples=7, radius=(0.004, 0.01), length=(0.01, 0.03)),
    ],
)
def test_count_matches_the_designs(space):
    assert space.count() == len(space.designs())


def test_a_huge_range_is_refused_at_read_time(tmp_path, small_text):
    path = tmp_path / "huge.toml"
    path.write_text(
        small_text.replace(
            "radius = [0.005, 0.0076, 0.012]",
            "radius = {min = 0.004, max = 0.016, num = 1000000000}",
        )
    )
    with pytest.raises(ProblemFileError) as info:
        read_study(path)
    assert info.value.key == "design.radius.num"
    assert "1000000000" in str(info.value)


def test_max_rows_refuses_a_large_study_unless_asked(tmp_path, small_text, capsys):
    path = tmp_path / "big.toml"
    path.write_text(
        small_text.replace(
            "radius = [0.005, 0.0076, 0.012]", "radius = {min = 0.004, max = 0.016, num = 5000}"
        )
    )
    study = read_study(path)
    assert study.rows == 5000 * (1 + 2) * 2 > DEFAULT_MAX_ROWS  # 2 materials, 2 lengths
    with pytest.raises(ValidationError, match="30000 designs x 1 tasks") as info:
        run_study(study, tmp_path / "o", plots=False, progress=False)
    assert info.value.value == 30000
    assert "--max-rows" in str(info.value)
    assert not (tmp_path / "o").exists()
    # The command line says the same and exits 2; a lower limit refuses the small study too.
    assert main(["design", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "more" not in capsys.readouterr().out
    small = tmp_path / "small.toml"
    small.write_text(small_text)
    assert main(["design", str(small), "--max-rows", "17", "--out", str(tmp_path / "s")]) == 2
    assert "18" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize(
    "schema",
    [
        "CREATE TABLE results (id INTEGER PRIMARY KEY, score REAL);"
        "INSERT INTO results VALUES (1, 2.5);",
        "CREATE TABLE invoices (id INTEGER, total REAL); INSERT INTO invoices VALUES (7, 9.5);",
    ],
)
def test_a_foreign_database_is_refused_and_left_untouched(tmp_path, small_study, capsys, schema):
    db = tmp_path / "theirs.sqlite"
    with sqlite3.connect(db) as conn:
        conn.executescript(schema)
    conn.close()
    before = _digest(db)
    code = main(
        ["design", str(small_study), "--database", str(db), "--out", str(tmp_path / "o"), "--quiet"]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert str(db) in err and "refusing to write into this database" in err
    assert _digest(db) == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("theirs")) == [
        "theirs.sqlite"
    ]


def test_verbose_logs_what_the_sweep_decides(tmp_path, small_study, capsys):
    code = main(
        ["-v", "design", str(small_study), "--out", str(tmp_path / "o"), "--quiet", "--no-plots"]
    )
    assert code == 0
    err = capsys.readouterr().err
    assert "sweep: 18 designs x 1 tasks = 18 rows, 0 stored" in err
    assert "18 to compute (serial)" in err
    assert "grasp.solvers" not in err  # one line per row only with -vv


def _children(pid: int) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_process_workers_end_when_the_parent_is_killed(tmp_path, small_study):
    script = textwrap.dedent(
        f"""
        from grasp.design.study import read_study
        from grasp.design.sweep import run_sweep
        s = read_study({str(small_study)!r})
        run_sweep(s.designs() * 1, s.tasks, s.settings, {str(tmp_path / "r.sqlite")!r},
                  envelope=s.envelope, executor="process", workers=2, progress=False)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120.0
        workers: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            # the spawn pool starts a resource tracker and the workers; wait for both workers
            workers = {p for p in _children(proc.pid) if "spawn_main" in _cmdline(p)}
            if len(workers) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None and len(workers) >= 2, "no pool workers were seen"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    left = [p for p in workers if _alive(p)]
    for p in left:  # do not leave strays behind if the assertion fails
        os.kill(p, signal.SIGKILL)
    assert left == []


def _cmdline(pid: int) -> str:
    try:
        return (Path("/proc") / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child needs POSIX")
def test_ctrl_c_keeps_the_rows_computed(tmp_path, small_study):
    db = tmp_path / "r.sqlite"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "grasp",
            "design",
            str(small_study),
            "--database",
            str(db),
            "--out",
            str(tmp_path / "o"),
            "--quiet",
            "--no-plots",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    written = 0
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and proc.poll() is None:
            if db.exists():
                try:
                    with sqlite3.connect(db) as conn:
                        written = conn.execute("SELECT COUNT(*) FROM results").fetchone()[0]
                except sqlite3.OperationalError:
                    written = 0
            if written >= 2:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep finished before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert "interrupted" in err
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        kept = conn.execute("SELECT COUNT(*) FROM results").fetchone()[0]
    assert written <= kept < 18


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--workers", "0"], "--workers = 0 is invalid: expected an integer >= 1"),
        (["--max-rows", "-1"], "--max-rows = -1 is invalid: expected an integer >= 0"),
    ],
)
def test_cli_names_a_bad_option_before_reading_the_study(tmp_path, small_text, capsys, argv, words):
    small = tmp_path / "small.toml"
    small.write_text(small_text)
    out = tmp_path / "o"
    assert main(["design", str(small), "--out", str(out), "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err
    assert not out.exists()  # refused before anything is computed or written
