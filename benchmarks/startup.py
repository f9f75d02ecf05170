"""Start-up time: `import grasp` and `grasp --help` against a bare interpreter.

Each command runs in a fresh interpreter, interleaved with the bare baseline
(`python -c pass`) so that machine load hits both alike. Reports medians and the
excess over the baseline; the targets (issue 11) are an excess of at most 0.5 s for
`import grasp` and 0.7 s for `grasp --help`.

    python benchmarks/startup.py [--n 15] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

CASES = {
    "bare interpreter": [sys.executable, "-c", "pass"],
    "import grasp": [sys.executable, "-c", "import grasp"],
    "grasp --help": [sys.executable, "-m", "grasp", "--help"],
    "import grasp; grasp.solve": [sys.executable, "-c", "import grasp; grasp.solve"],
}
TARGETS = {"import grasp": 0.5, "grasp --help": 0.7}


def _once(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=15, help="runs per command")
    ap.add_argument("--json", metavar="FILE", help="also write the medians as JSON")
    args = ap.parse_args()
    for cmd in CASES.values():  # warm the file cache
        _once(cmd)
    times: dict[str, list[float]] = {name: [] for name in CASES}
    for _ in range(args.n):
        for name, cmd in CASES.items():
            times[name].append(_once(cmd))
    base = statistics.median(times["bare interpreter"])
    rows = {}
    print(f"{'command':<28} {'median [s]':>10} {'excess [s]':>10} {'ratio':>7} {'target':>8}")
    for name, ts in times.items():
        med = statistics.median(ts)
        target = TARGETS.get(name)
        rows[name] = {"median_s": med, "excess_s": med - base, "ratio": med / base}
        mark = "" if target is None else f"{target:.1f} {'ok' if med - base <= target else 'MISS'}"
        print(f"{name:<28} {med:>10.3f} {med - base:>10.3f} {med / base:>7.1f} {mark:>8}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"n": args.n, "python": sys.version.split()[0], "cases": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
