"""Regenerate docs/figures/margin_torsion.png (needs MuJoCo: pip install 'grasp[sim]').

Run: python docs/figures/margin_figure.py [OUT.png]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from grasp.paper.margin import margin_figure, margin_sweep  # noqa: E402

OUT = Path(__file__).resolve().parent / "margin_torsion.png"

if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    sweep = margin_sweep()
    fig = margin_figure(sweep)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    for T, N, N5, S in zip(
        sweep["torsion"], sweep["power_law"], sweep["frozen"], sweep["mujoco_scale"], strict=True
    ):
        print(f"T = {T:.4g} N·m: N* = {N:.4g} N, frozen {N5:.4g} N ({N5 / N:.3f}), MuJoCo {S:.4f}")
    print("wrote", out)
