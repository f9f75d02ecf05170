"""The TOML and shell examples of the docs are true to the code.

Python blocks run in ``test_code_blocks.py``. Here: every ```toml block parses, each
complete problem file validates with the problem-file reader, the study-file block reads
as a study, and every ``$ grasp ...`` command line of the docs parses with the CLI's own
parser (options that do not exist, or values of the wrong kind, fail).
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
import tomllib

from grasp.cli import build_parser
from grasp.design import read_study
from grasp.grasping.problem_file import parse_problem

ROOT = Path(__file__).resolve().parents[2]
PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md", ROOT / "CONTRIBUTING.md"]


def _blocks(lang: str) -> list[tuple[str, str]]:
    out = []
    for page in PAGES:
        for m in re.finditer(rf"```{lang}\n(.*?)```", page.read_text(encoding="utf-8"), re.S):
            out.append((f"{page.name}:{page.read_text()[: m.start()].count(chr(10)) + 1}", m[1]))
    return out


TOML = _blocks("toml")


def test_the_docs_have_toml_blocks_to_check():
    assert len(TOML) >= 8


@pytest.mark.parametrize(("where", "text"), TOML, ids=[w for w, _ in TOML])
def test_every_toml_block_parses_and_a_problem_file_validates(where, text, tmp_path):
    data = tomllib.loads(text)
    if "problem" in data and "urdf" not in data.get("hand", {}):
        # a whole problem file (the own-hand page's URDF file runs in its own test)
        parse_problem(data)
    if "study" in data:
        # its second task names a problem file one folder up
        shutil.copy(ROOT / "problems" / "tripod-hemicylinder.toml", tmp_path)
        path = tmp_path / "studies" / "study.toml"
        path.parent.mkdir()
        path.write_text(text, encoding="utf-8")
        study = read_study(path)
        assert len(study.tasks) == 3 and study.tasks[0].name == "pinch-twist"


def _commands() -> list[tuple[str, list[str]]]:
    out = []
    for page in PAGES:
        for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), start=1):
            m = re.match(r"^\s*\$ grasp (.*)$", line)
            if not m:
                continue
            text = re.split(r" (?:\||2?>|&&|;) ", m[1])[0]  # the command ends at a pipe
            words = shlex.split(text, comments=True)
            out.append((f"{page.name}:{n}", words))
    return out


COMMANDS = _commands()


def test_the_docs_have_command_lines_to_check():
    assert len(COMMANDS) >= 30


@pytest.mark.parametrize(("where", "argv"), COMMANDS, ids=[w for w, _ in COMMANDS])
def test_every_documented_command_line_parses(where, argv, capsys):
    parser = build_parser(argv[0] if argv and not argv[0].startswith("-") else "*")
    try:
        parser.parse_args(argv)
    except SystemExit as exn:  # --help and --version exit 0; a usage error exits 2
        assert exn.code == 0, f"{where}: grasp {' '.join(argv)}: {capsys.readouterr().err}"


def _help_blocks() -> list[tuple[str, str, str]]:
    """Each ``$ grasp CMD --help`` block of the docs: (where, CMD, the text shown)."""
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in re.finditer(r"^\$ grasp (\w+) --help\n(.*?)^```", text, re.S | re.M):
            out.append((f"{page.name}:{text[: m.start()].count(chr(10)) + 1}", m[1], m[2]))
    return out


HELP = _help_blocks()


def test_the_docs_show_help_texts_to_check():
    assert {cmd for _, cmd, _ in HELP} >= {"solve", "design"}


@pytest.mark.parametrize(("where", "command", "shown"), HELP, ids=[w for w, _, _ in HELP])
def test_every_documented_help_text_is_the_commands(where, command, shown, monkeypatch, capsys):
    # argparse wraps at $COLUMNS; the pages show an 80-column terminal
    monkeypatch.setenv("COLUMNS", "80")
    with pytest.raises(SystemExit) as exn:
        build_parser(command).parse_args([command, "--help"])
    assert exn.value.code == 0
    assert capsys.readouterr().out == shown, f"{where}: paste the output of grasp {command} --help"
