"""The margin figure: grip force against torsion load, the model, MuJoCo and a frozen patch.

Two soft hemispheres pinch a box and resist a torsion T about the pinch axis (the bundled
``pinch-torsion-power-law`` problem, RTV 23, R = 7.6 mm, μ = 1). For each load the sweep
records:

- the power-law optimum ``N*(T)``, per finger; its closed form is
  ``N* = (T/(2 c_k μ c))^(1/(1+γ))`` (theory §4), a line of slope ``1/(1+γ)`` in log-log;
- MuJoCo's threshold: the smallest scale S of the optimum's normal forces that still holds
  in the simulation (:func:`grasp.sim.threshold`), drawn as ``S N*``; the scene uses the
  optimum's patch, so a threshold of 1 says the solver's forces are exactly the least that
  hold;
- a patch frozen at 5 N (GraspIt's choice, the ``fixed_patch`` model): its optimum
  ``N_5(T)`` grows with slope 1. The real (power-law) patch at ``N_5`` is smaller than the
  frozen one below 5 N, so those forces slip; above 5 N it is larger, so they over-squeeze.
  The ratio ``N_5/N*`` is ``(N*/5 N)^γ``-like: below 1 at small loads, above 1 at large.

:func:`margin_sweep` computes the numbers, :func:`margin_figure` draws them with the ratio
panel. ``docs/figures/margin_figure.py`` writes the figure of the docs (MuJoCo needed:
``pip install 'grasp[sim]'``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from grasp.contact.fingertips import Hemisphere
from grasp.geometry import Box
from grasp.grasping.problem import pinch

#: The frozen patch's normal force [N] (GraspIt's choice).
FROZEN_FORCE = 5.0

#: Torsion loads [N·m] of the docs' figure.
TORSION_LOADS = tuple(float(t) for t in np.geomspace(2e-3, 0.3, 9))


def _problem(torsion: float, model: str, tip: Hemisphere) -> Any:
    return pinch(
        0.05,
        friction=1.0,
        model=model,
        fingertip=tip,
        patch_force=FROZEN_FORCE if model == "fixed_patch" else None,
        wrench=[0.0, 0.0, 0.0, torsion, 0.0, 0.0],
    )


def margin_sweep(
    torsion_loads: Sequence[float] = TORSION_LOADS,
    *,
    material: str = "RTV 23",
    radius: float = 0.0076,
    simulate: bool = True,
    tol: float = 1e-3,
) -> dict[str, Any]:
    """Grip forces against torsion load (module docstring).

    Args:
        torsion_loads: Torsion loads T [N·m] about the pinch axis.
        material: Fingertip material.
        radius: Fingertip radius [m].
        simulate: Also bisect MuJoCo's threshold at each load (needs ``grasp[sim]``).
        tol: Bisection tolerance on the scale.

    Returns:
        ``{"torsion", "power_law", "frozen", "mujoco_scale", "gamma", "c", "c_k"}``:
        loads [N·m], per-finger normal forces [N] of the power-law and frozen-patch optima,
        the bisected scales (None without ``simulate``) and the law's parameters.
    """
    from grasp.solvers import solve

    tip = Hemisphere(radius, material)
    obj = Box((0.05, 0.05, 0.05))
    power, frozen, scales = [], [], []
    for T in torsion_loads:
        sol = solve(_problem(float(T), "power_law", tip))
        power.append(float(sol.normal_forces[0, 0]))
        frozen.append(float(solve(_problem(float(T), "fixed_patch", tip)).normal_forces[0, 0]))
        if simulate:
            from grasp.sim import threshold

            scales.append(threshold(obj, sol, low=0.9, high=1.1, tol=tol))
    return {
        "torsion": [float(t) for t in torsion_loads],
        "power_law": power,
        "frozen": frozen,
        "mujoco_scale": scales if simulate else None,
        "gamma": tip.gamma,
        "c": tip.law.c,
        "c_k": tip.torsion_coefficient,
        "material": material,
        "radius": radius,
    }


def margin_figure(sweep: dict[str, Any]) -> Any:
    """Grip force against torsion (log-log) and the ratios to the power-law optimum."""
    import matplotlib.pyplot as plt

    T = np.asarray(sweep["torsion"])
    N = np.asarray(sweep["power_law"])
    N5 = np.asarray(sweep["frozen"])
    fig, (ax, ratio) = plt.subplots(
        2, 1, figsize=(6.4, 6.4), sharex=True, gridspec_kw={"height_ratios": [2, 1]}
    )
    ax.loglog(
        T,
        N,
        "-",
        color="C0",
        label=f"power-law optimum (slope 1/(1+γ) = {1 / (1 + sweep['gamma']):.3f})",
    )
    ax.loglog(T, N5, "--", color="C3", label=f"patch frozen at {FROZEN_FORCE:g} N (slope 1)")
    if sweep.get("mujoco_scale"):
        S = np.asarray(sweep["mujoco_scale"])
        ax.loglog(T, S * N, "o", color="k", mfc="none", label="MuJoCo: least force that holds")
        ratio.semilogx(T, S, "o", color="k", mfc="none", label="MuJoCo threshold / optimum")
    ax.axhline(FROZEN_FORCE, color="0.7", lw=0.8)
    ax.set_ylabel("normal force per finger N [N]")
    ax.set_title(f"{sweep['material']} hemispheres, R = {1e3 * sweep['radius']:.1f} mm, μ = 1")
    ax.legend(fontsize=8)
    ratio.semilogx(T, N5 / N, "--", color="C3", label="frozen patch / optimum")
    ratio.axhline(1.0, color="C0", lw=1.0)
    ratio.set_xlabel("torsion load T [N·m]")
    ratio.set_ylabel("force / optimum")
    ratio.text(T[0], 0.97 * min(1.0, float(np.min(N5 / N))), "below 1: slips", fontsize=8)
    ratio.legend(fontsize=8)
    fig.tight_layout()
    return fig
