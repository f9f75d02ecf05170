"""Every ```python block of README.md and docs/ runs as written (issue 23).

The blocks of one page run in order as one script (a later block may use an earlier
block's names), as a file in a temporary working folder that holds ``problems/`` (a link to
the repository's), as in a fresh clone. A block needing an optional extra or a long run is
marked by an HTML comment on the line before it::

    <!-- slow: why (e.g. "needs the dask extra", "a 60-design study") -->

Marked blocks run only in the slow test (``pytest -m slow``), which runs every block of
every page; the quick test runs each page without its marked blocks, so an unmarked
block must not need a marked one. Each page is a new Python process (10-20 s with its
solves), so only README.md is in the everyday subset (``-m "not slow"``); the other pages
run in the slow tests. ``docs/tutorial.md`` is run (and its printed output
compared) by ``tests/examples/test_tutorial.py``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: Pages whose blocks another test runs (and checks more closely).
ELSEWHERE = {"docs/tutorial.md": "tests/examples/test_tutorial.py"}
BLOCK = re.compile(r"^```python\n(.*?)^```$", re.MULTILINE | re.DOTALL)
MARK = re.compile(r"<!--\s*slow:\s*(.+?)\s*-->\s*\n*$")


def _pages() -> list[str]:
    pages = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").rglob("*.md"))]
    return [p for p in pages if BLOCK.search((ROOT / p).read_text(encoding="utf-8"))]


def blocks(page: str) -> list[tuple[str, str | None]]:
    """``(code, slow reason or None)`` of each python block of ``page``, in order."""
    text = (ROOT / page).read_text(encoding="utf-8")
    out = []
    for m in BLOCK.finditer(text):
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = MARK.search(before + "\n")
        out.append((m.group(1), mark.group(1) if mark else None))
    return out


PAGES = [p for p in _pages() if p not in ELSEWHERE]


def _run(page: str, tmp_path: Path, slow: bool) -> None:
    code = [body for body, mark in blocks(page) if slow or mark is None]
    assert code, page
    (tmp_path / "problems").symlink_to(ROOT / "problems", target_is_directory=True)
    script = tmp_path / "page.py"
    script.write_text("\n\n".join(code), encoding="utf-8")
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, f"{page}:\n{result.stderr[-4000:]}"


def test_every_page_with_python_blocks_is_run_somewhere():
    assert "README.md" in PAGES and "docs/planner.md" in PAGES
    for page, test in ELSEWHERE.items():
        assert blocks(page) and (ROOT / test).is_file()
    for page in PAGES:  # a mark is a reason, not an empty comment
        assert all(mark is None or mark.strip() for _, mark in blocks(page))


@pytest.mark.parametrize(
    "page",
    [
        p if p == "README.md" else pytest.param(p, marks=pytest.mark.slow)
        for p in PAGES
        if any(m is None for _, m in blocks(p))
    ],
)
def test_unmarked_blocks_run(page, tmp_path):
    _run(page, tmp_path, slow=False)


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in PAGES if any(m for _, m in blocks(p))])
def test_every_block_runs(page, tmp_path):
    _run(page, tmp_path, slow=True)
