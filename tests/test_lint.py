"""The code passes the project's ruff rules (pyproject.toml), docstring rules included.

The same commands are the hooks of ``.pre-commit-config.yaml``; CI runs them here.
"""

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]
FOLDERS = ["grasp", "tests", "benchmarks", "examples"]


def _ruff(*args):
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, "--no-cache", *FOLDERS],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_ruff_check_is_clean():
    proc = _ruff("check")
    assert proc.returncode == 0, proc.stdout[-4000:]


def test_ruff_format_is_clean():
    proc = _ruff("format", "--check")
    assert proc.returncode == 0, proc.stdout[-4000:]


def test_pre_commit_hooks_run_these_checks():
    text = (ROOT / ".pre-commit-config.yaml").read_text(encoding="utf-8")
    assert "entry: python -m ruff check" in text
    assert "entry: python -m ruff format --check" in text
    assert "entry: python .ci/commit_msg.py" in text


def _commit_msg():
    spec = importlib.util.spec_from_file_location("commit_msg", ROOT / ".ci" / "commit_msg.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_commit_subject_hook_accepts_72_and_refuses_73_characters(tmp_path):
    mod = _commit_msg()
    assert mod.problems("x" * 72 + "\n\nbody") == []
    assert "73 characters" in mod.problems("x" * 73)[0]
    assert mod.problems("subject\nno blank line") == [
        "the second line must be blank (subject, blank line, body)"
    ]
    assert mod.problems("# only a comment\n") == ["the subject line is empty"]
    bad = tmp_path / "MSG"
    bad.write_text("y" * 80, encoding="utf-8")
    assert mod.main(["commit_msg.py", str(bad)]) == 1
    bad.write_text("short subject\n\nwhy and what was measured\n", encoding="utf-8")
    assert mod.main(["commit_msg.py", str(bad)]) == 0
