"""benchmarks/disturbance.py runs (one grasp, one round) and reports every case verified."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_disturbance_benchmark_smoke(tmp_path):
    out = tmp_path / "disturbance.json"
    script = ROOT / "benchmarks" / "disturbance.py"
    cmd = [sys.executable, str(script), "--grasps", "1", "--rounds", "1", "--repeat", "1"]
    run = subprocess.run([*cmd, "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    data = json.loads(out.read_text())["trees"]["this"]
    for model in ("power_law", "hemicylinder"):
        row = data[model]
        assert row["cases"] == 24  # 12 directions, without and with the fixed load
        assert row["optimal"] == 24
        assert 0.0 <= row["max_residual"] <= 1e-7
        assert row["median_us"] > 0.0 and row["median_programs"] >= 2
