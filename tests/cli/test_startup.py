"""Start-up behaviour: `import grasp` and `grasp --help` load no heavy dependency.

Timing lives in benchmarks/startup.py; here we check the behaviour that makes it fast.
"""

import subprocess
import sys

import pytest

from grasp import cli

HEAVY = ("cvxpy", "casadi", "scipy.stats", "scipy", "matplotlib", "pinocchio", "numpy")


def _loaded_after(code: str) -> list[str]:
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    return out.stdout.split()


def test_import_grasp_loads_no_heavy_dependency():
    assert _loaded_after("import grasp") == []


def test_help_loads_no_heavy_dependency():
    code = (
        "import contextlib, io\nfrom grasp.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n        main(['--help'])\n    except SystemExit:\n        pass"
    )
    assert _loaded_after(code) == []


def test_public_name_loads_on_first_use():
    assert "scipy" in _loaded_after("import grasp\ngrasp.Hemisphere")
    assert "cvxpy" in _loaded_after("from grasp import solve")


def test_unknown_attribute_is_an_attribute_error():
    import grasp

    with pytest.raises(AttributeError, match="no_such_name"):
        grasp.no_such_name  # noqa: B018
    assert "solve" in dir(grasp)
    assert grasp.__all__ == sorted(grasp._EXPORTS)


def test_summaries_match_the_subcommands_own_help():
    full = cli.build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    shown = {c.dest: c.help for c in sub._choices_actions}
    assert shown == {name: summary for name, (_, summary) in cli.SUMMARIES.items()}
    assert {module for module, _ in cli.SUMMARIES.values()} == set(cli.COMMANDS)


def test_grasp_without_command_prints_help_and_exits_0(capsys):
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    for name in cli.SUMMARIES:
        assert name in out


def test_verbose_is_accepted_before_and_after_the_command():
    assert cli.build_parser("solve").parse_args(["-v", "solve"]).verbose == 1
    assert cli.build_parser("solve").parse_args(["solve", "-vv"]).verbose == 2
    assert cli.build_parser("solve").parse_args(["solve"]).verbose == 0
