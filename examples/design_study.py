"""Run the bundled design study, then optimise the winner's radius and length.

    python examples/design_study.py [OUT_DIR]

Writes OUT_DIR/results.sqlite and the three design_*.png plots (default OUT_DIR:
./pinch-and-twist-design), prints the ten best designs, the continuous optimum and the
equivalent hemisphere radius of a few hemicylinders (theory §2, §4).
"""

import sys
from pathlib import Path

from grasp.contact.fingertips import Hemicylinder
from grasp.design import equivalent_sphere_radius, read_study, run_study
from grasp.design.report import table

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("pinch-and-twist-design")
    study = read_study(ROOT / "problems" / "studies" / "pinch-and-twist.toml")
    report = run_study(study, out, executor="process", optimize=True)
    print(table(report.ranked, top=10))
    opt = report.optimum
    d = opt["design"]
    print(
        f"\ncontinuous optimum ({opt['status']}): {d['shape']} {d['material']}, "
        f"R = {d['radius'] * 1e3:.2f} mm, L = {d['length'] and d['length'] * 1e3:.2f} mm: "
        f"{opt['grip_force']:.3f} N (best grid point {opt['start_grip_force']:.3f} N)"
    )
    N = study.settings.reference_force
    print(f"\nequivalent hemisphere radius at N = {N:g} N (R = 7.6 mm hemicylinders):")
    for mat in ("RTV 23", "RTV 1701", "RTV 240"):
        for L in (0.0152, 0.03):
            R_eq = equivalent_sphere_radius(Hemicylinder(0.0076, L, mat), N)
            print(f"  {mat:9s} L = {L * 1e3:4.1f} mm -> R_eq = {R_eq * 1e3:5.1f} mm")
    print(f"\ndatabase: {report.database}")


if __name__ == "__main__":  # the process pool spawns workers that re-import this file
    main()
