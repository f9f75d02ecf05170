"""Every script in examples/ runs on its own and prints what it promises.

Each script runs as a subprocess with this interpreter, in a temporary working directory
(outputs land there), with MPLBACKEND=Agg. A new script in examples/ without an entry in
CASES fails the test, so nothing there goes untested.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# script -> (extra argv, with {tmp} for the temporary folder; regexes the output must match)
CASES = {
    "pinch_closed_form.py": (
        [],
        [r"closed-form agreement: relative error", r"^OK worst relative error \d\.\de-\d\d$"],
    ),
    "allegro_grasp.py": (
        ["{tmp}/allegro.png"],
        [
            r"sequential: optimal",
            r"joint_15\.0 [+-]\d\.\d{4}",
            r"same grasp from allegro-sphere\.toml: objective (\S+) N vs \1 N",
            r"wrote .*allegro\.png",
        ],
    ),
    "fit_contact_data.py": (
        ["0"],
        [r"^weighted\s+2\.8\d+ ±", r"fitted γ within \d\.\d standard errors"],
    ),
    "planner_loop.py": (
        ["40"],
        [r"40 candidate grasps: 40 optimal", r"solve_contact_sets: +\d", r"statuses match"],
    ),
    "refine_grasp.py": (
        ["{tmp}/refine.png", "12"],
        [
            r"sphere: step 12  J = ",
            r"sphere: 12\.970199 N -> [0-9.]+ N in 12 steps; verified optimum optimal, "
            r"grasp\.solve gives [0-9.]+ N \(residuals ok: True\)",
            r"sphere: monotone decrease: True",
            r"box: .*verified optimum optimal",
            r"box: monotone decrease: True",
            r"wrote .*refine\.png",
        ],
    ),
    "synthesize_grasps.py": (
        ["{tmp}/best.toml", "6"],
        [
            r"place_fingertips \+ solve: optimal, sum of normal forces \d\.\d{4} N",
            r"synthesize: [1-6] distinct verified grasps from 6 starts",
            r"rank 0: \d\.\d{4} N .* local optimum True",
            r"^  starts from [a-z ]+: \d+ grasps?\b",
            r"\A(?![\s\S]*^  starts .*\b(\d{2,}|[02-9]) grasp(,|$))",  # "4 grasps", "1 grasp"
            r"best / today's force: 0\.[0-7]\d\d",
            r"grasp\.solve of it: optimal",
            r"same grasp from the file: relative difference (0\.0e\+00|\d\.\de-(1\d|09))",
        ],
    ),
    "design_study.py": (
        ["{tmp}/design"],
        [r"continuous optimum \(optimal\): hemicylinder", r"R_eq =\s+\d+\.\d mm"],
    ),
}


def test_every_example_is_covered():
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert scripts == sorted(CASES), "add the new example to CASES in this file"


@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs(script, tmp_path):
    argv, patterns = CASES[script]
    args = [a.format(tmp=tmp_path) for a in argv]
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONHASHSEED": "0"}
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, f"{script} exited {result.returncode}:\n{result.stderr}"
    for pattern in patterns:
        assert re.search(pattern, result.stdout, re.MULTILINE), (
            f"{script}: no match for {pattern!r} in:\n{result.stdout}"
        )
    if script == "allegro_grasp.py":
        assert (tmp_path / "allegro.png").stat().st_size > 10_000
