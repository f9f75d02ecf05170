"""The documentation builds with no broken link or reference: the README's command, verbatim."""

import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).parents[2]


def readme_docs_command() -> str:
    """The ``python -m mkdocs ...`` command of the README's Documentation section, as written."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    found = re.findall(r"(python -m mkdocs build[^\n#&|;]*)", text)
    assert len(found) == 1, found
    return found[0].strip()


def test_readme_states_the_strict_build():
    assert readme_docs_command() == "python -m mkdocs build --strict"


def test_docs_build_with_the_readmes_command_exactly():
    argv = shlex.split(readme_docs_command())
    started = time.time() - 1.0
    assert argv[0] == "python"
    proc = subprocess.run(
        [sys.executable, *argv[1:]],  # `python` is this interpreter; nothing added or removed
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-3000:]
    site = ROOT / "build" / "site"  # mkdocs.yml's site_dir
    for page in ("index.html", "theory/index.html"):
        assert (site / page).is_file(), page
        assert (site / page).stat().st_mtime >= started, f"{page} was not rebuilt"  # not stale
