"""Fit the contact-size power law a = c N^γ to noisy data, three ways.

Synthetic "measurements": 30 forces from 1 to 100 N, half-widths from RTV 23's hemicylinder
law in Table II of the seed (c = 2.8779 mm·N^-γ, γ = 0.2427), plus 0.1 mm of Gaussian noise
(the paper's measurement error). Then fit with the plain log-log fit, the seed's weighted
fit and the nonlinear least-squares fit (theory §3), and compare with the true law.

Run:  python examples/fit_contact_data.py [SEED]
"""

import sys

import numpy as np

import grasp


def main(seed: int) -> int:
    truth = grasp.material("RTV 23").hemicylinder  # PowerLaw, c in m·N^-γ
    rng = np.random.default_rng(seed)
    N = np.geomspace(1.0, 100.0, 30)  # N
    a = truth.half_width(N) + rng.normal(0.0, 0.1e-3, N.size)  # m

    print(f"true law: c = {1e3 * truth.c:.4f} mm·N^-γ, γ = {truth.gamma:.4f}")
    print(f"{'method':10s} {'c [mm·N^-γ]':>18s} {'γ':>16s} {'R²':>8s} {'rms [mm]':>9s}")
    worst = 0.0
    for method in ("plain", "weighted", "nonlinear"):
        fit = grasp.fit_power_law(N, a, method=method, shape="hemicylinder")
        print(
            f"{method:10s} {fit.c_mm:9.4f} ± {1e3 * fit.c_stderr:6.4f} "
            f"{fit.gamma:7.4f} ± {fit.gamma_stderr:6.4f} {fit.r_squared:8.5f} "
            f"{1e3 * fit.rms:9.4f}"
        )
        # How many standard errors is the fitted exponent from the truth?
        worst = max(worst, abs(fit.gamma - truth.gamma) / fit.gamma_stderr)

    # One material has one stress exponent n: the fitted γ_cy predicts γ_sph (Eq. 1, Eq. 18).
    fit = grasp.fit_power_law(N, a, method="weighted", shape="hemicylinder")
    predicted = grasp.predict_gamma(fit.gamma, "hemicylinder", "hemisphere")
    measured = grasp.material("RTV 23").hemisphere.gamma
    print(f"predicted hemisphere exponent {predicted:.4f} (Table II measured {measured:.4f})")
    print(f"fitted γ within {worst:.1f} standard errors of the true law")
    return 0 if worst < 4.0 else 1


if __name__ == "__main__":
    raise SystemExit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 0))
