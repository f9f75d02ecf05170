"""What a designer reads: per-design summaries, the ranking table and the plots.

A design's summary aggregates its rows over the task set: it is feasible if every task is,
its ``grip_force`` is the *largest* over tasks of the least total normal force (the grip
the hand must deliver for the hardest task), its ``disturbance_scale`` the smallest over
tasks. Plots use matplotlib's object API (Agg, no pyplot) with SI axes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from grasp.contact.fingertips import Hemicylinder
from grasp.contact.materials import REFERENCE_HALF_LENGTH, REFERENCE_RADIUS
from grasp.design.equivalent import equivalent_sphere_radius, slender_equivalent_radius
from grasp.design.evaluate import DesignResult, Settings
from grasp.design.space import Design
from grasp.errors import OutputError, ProblemFileError

DPI = 150
PLOT_NAMES = ("design_grip_vs_size", "design_torsion_vs_force", "design_equivalent_radius")
_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
_STYLES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1)))


def summarize(results: Sequence[DesignResult]) -> list[dict[str, Any]]:
    """One record per design (``grasp design --json`` fields, docs/formats.md), input order."""
    by_design: dict[str, list[DesignResult]] = {}
    for r in results:
        by_design.setdefault(r.design_key, []).append(r)
    out = []
    for rows in by_design.values():
        d = rows[0].design
        feasible = all(r.feasible for r in rows)
        bad = [r for r in rows if not r.feasible]
        worst = max((r for r in rows if r.feasible), key=lambda r: r.grip_force, default=None)
        dist = [r.disturbance_scale for r in rows]
        robust = [r.robust_grip_force for r in rows]
        rec = d.to_dict()
        rec.update(
            {
                "feasible": feasible,
                "status": "optimal" if feasible else bad[0].status,
                "reason": "" if feasible else f"{bad[0].task}: {bad[0].reason}",
                "grip_force": worst.grip_force if feasible and worst else None,
                "robust_grip_force": (
                    max(robust) if feasible and all(v is not None for v in robust) else None
                ),
                "peak_force": max(r.peak_force for r in rows) if feasible else None,
                "half_width": worst.half_width if feasible and worst else None,
                "half_length": rows[0].half_length,
                "torsion_capacity": rows[0].torsion_capacity,
                "reference_force": rows[0].reference_force,
                "equivalent_radius": rows[0].equivalent_radius,
                "disturbance_scale": None if any(v is None for v in dist) else min(dist),
                "force_budget": rows[0].force_budget,
                "extrapolated": rows[0].extrapolated,
                "warning": rows[0].warning,
                "worst_task": worst.task if feasible and worst else None,
                "peak_joint_torque": max(
                    (r.peak_joint_torque for r in rows if r.peak_joint_torque is not None),
                    default=None,
                ),
                "tasks": {
                    r.task: {
                        "status": r.status,
                        "grip_force": r.grip_force,
                        "robust_grip_force": r.robust_grip_force,
                        "peak_joint_torque": r.peak_joint_torque,
                        "joint_torque_ratio": r.joint_torque_ratio,
                    }
                    for r in rows
                },
            }
        )
        out.append(rec)
    return out


def rank(summaries: Sequence[dict[str, Any]], by: str = "grip_force") -> list[dict[str, Any]]:
    """Feasible designs best first by ``by``, then the infeasible ones.

    Grip forces (nominal and robust) rank ascending; torsion capacity and disturbance scale
    descending. A design without the value (a robust grip the worst-case law cannot hold)
    ranks after those with one.
    """

    def score(s: dict[str, Any]) -> float:
        value = s["disturbance_scale" if by == "disturbance" else by]
        if value is None:
            return math.inf
        return value if by in ("grip_force", "robust_grip_force") else -value

    feasible = sorted((s for s in summaries if s["feasible"]), key=score)
    return feasible + [s for s in summaries if not s["feasible"]]


def _mm(x: float | None) -> str:
    return "-" if x is None else f"{x * 1e3:.1f}"


def table(ranked: Sequence[dict[str, Any]], top: int | None = 20) -> str:
    """Plain-text ranking table (sizes in mm, forces in N, moments in N·mm)."""
    head = (
        f"{'#':>3} {'shape':<12} {'R mm':>6} {'L mm':>6} {'material':<9} {'mu':>4} "
        f"{'grip N':>8} {'robust N':>8} {'peak N':>7} {'a mm':>5} {'m_max N·mm':>10} "
        f"{'R_eq mm':>7} {'alpha':>7} {'extrap':>6}  status"
    )
    lines = [head, "-" * len(head)]
    shown = ranked if top is None else ranked[:top]
    for i, s in enumerate(shown, start=1):
        grip = "-" if s["grip_force"] is None else f"{s['grip_force']:.3f}"
        robust = "-" if s["robust_grip_force"] is None else f"{s['robust_grip_force']:.3f}"
        peak = "-" if s["peak_force"] is None else f"{s['peak_force']:.3f}"
        alpha = "-" if s["disturbance_scale"] is None else f"{s['disturbance_scale']:.4g}"
        status = s["status"] if s["feasible"] else f"{s['status']}: {s['reason']}"
        lines.append(
            f"{i:>3} {s['shape']:<12} {_mm(s['radius']):>6} {_mm(s['length']):>6} "
            f"{s['material']:<9} {s['friction']:>4.2g} {grip:>8} {robust:>8} {peak:>7} "
            f"{_mm(s['half_width']):>5} {s['torsion_capacity'] * 1e3:>10.3f} "
            f"{_mm(s['equivalent_radius']):>7} {alpha:>7} {'yes' if s['extrapolated'] else '':>6}"
            f"  {status[:70]}"
        )
    if top is not None and len(ranked) > top:
        lines.append(f"... {len(ranked) - top} more designs (see the database or --json)")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ plots
def plot_grip_vs_size(summaries: Sequence[dict[str, Any]]) -> Figure:
    """Required grip force [N] against radius [mm], one panel per shape.

    One colour per material; hemicylinder lengths as line styles; extrapolated points hollow.
    """
    fig = Figure(figsize=(11, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    materials = sorted({s["material"] for s in summaries})
    for ax, shape in zip(axes, ("hemisphere", "hemicylinder"), strict=True):
        rows = [s for s in summaries if s["shape"] == shape and s["feasible"]]
        lengths = sorted({s["length"] for s in rows}, key=lambda v: -1 if v is None else v)
        for ci, mat in enumerate(materials):
            for li, length in enumerate(lengths):
                pts = sorted(
                    (s["radius"], s["grip_force"], s["extrapolated"])
                    for s in rows
                    if s["material"] == mat and s["length"] == length
                )
                if not pts:
                    continue
                r, g, ex = (np.array(v) for v in zip(*pts, strict=True))
                label = mat if length is None else f"{mat}, L = {length * 1e3:.0f} mm"
                color = _COLORS[ci % len(_COLORS)]
                ax.plot(r * 1e3, g, linestyle=_STYLES[li % len(_STYLES)], color=color, label=label)
                ax.scatter(r[~ex] * 1e3, g[~ex], color=color, s=18)
                ax.scatter(r[ex] * 1e3, g[ex], facecolors="none", edgecolors=color, s=28)
        ax.axvline(REFERENCE_RADIUS * 1e3, color="0.6", lw=0.8)
        ax.set_title(f"{shape}s")
        ax.set_xlabel("fingertip radius R [mm]")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a panel with no design: no legend
            ax.legend(fontsize=7)
    axes[0].set_ylabel("required grip force, worst task [N]")
    fig.suptitle(
        "Grip force versus size (hollow: extrapolated size scaling; grey: R = 7.6 mm)", fontsize=10
    )
    fig.tight_layout()
    return fig


def _representative(designs: Sequence[Design]) -> list[Design]:
    """One hemisphere and one hemicylinder per material, closest to the calibration size."""
    out = []
    for shape in ("hemisphere", "hemicylinder"):
        for mat in sorted({d.material for d in designs}):
            pool = [d for d in designs if d.shape == shape and d.material == mat]
            if pool:
                out.append(
                    min(
                        pool,
                        key=lambda d: (
                            abs(math.log(d.radius / REFERENCE_RADIUS))
                            + (
                                abs(math.log(d.length / (2 * REFERENCE_HALF_LENGTH)))
                                if d.length
                                else 0.0
                            )
                        ),
                    )
                )
    return out


def plot_torsion_vs_force(designs: Sequence[Design], settings: Settings) -> Figure:
    """Torsional capacity m_max [N·m] against normal force [N] (log-log, theory §4)."""
    fig = Figure(figsize=(6.5, 4.5))
    ax = fig.subplots()
    N = np.geomspace(0.1, max(settings.max_force, 10 * settings.reference_force), 60)
    mats = sorted({d.material for d in designs})
    for d in _representative(designs):
        tip = d.fingertip()
        m = np.asarray(tip.torsion_limit(N, d.friction))
        size = f"R {d.radius * 1e3:.1f} mm" + (f", L {d.length * 1e3:.0f} mm" if d.length else "")
        ax.loglog(
            N,
            m,
            color=_COLORS[mats.index(d.material) % len(_COLORS)],
            linestyle="-" if d.shape == "hemisphere" else "--",
            label=f"{d.shape} {d.material}, {size}",
        )
    ax.axvline(settings.reference_force, color="0.6", lw=0.8)
    ax.set_xlabel("normal force N [N]")
    ax.set_ylabel("torsional capacity m_max [N·m]")
    ax.set_title("Torsion limit: hemisphere ∝ N^(1+γ), hemicylinder ≈ μ N b/2", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_equivalent_radius(designs: Sequence[Design], settings: Settings) -> Figure:
    """Equivalent sphere radius R_eq [mm] of hemicylinders against their length [mm].

    Solid: the closed form at the study's reference force; dotted: the slender limit
    ``e = b/2``; the shaded band is the calibration range R_ref/2 ... 2 R_ref.
    """
    fig = Figure(figsize=(6.5, 4.5))
    ax = fig.subplots()
    N = settings.reference_force
    cyl = [d for d in designs if d.shape == "hemicylinder"]
    radii = sorted({d.radius for d in cyl})
    radius = (
        min(radii, key=lambda r: abs(math.log(r / REFERENCE_RADIUS)))
        if radii
        else (REFERENCE_RADIUS)
    )
    lengths = [d.length for d in cyl] or [2 * REFERENCE_HALF_LENGTH]
    L = np.geomspace(min(lengths) / 1.5, max(lengths) * 1.5, 40)
    mats = sorted({d.material for d in designs})
    for i, mat in enumerate(mats):
        color = _COLORS[i % len(_COLORS)]
        R_eq = [equivalent_sphere_radius(Hemicylinder(radius, ell, mat), N) for ell in L]
        slim = [slender_equivalent_radius(ell / 2.0, N, mat) for ell in L]
        ax.plot(L * 1e3, np.asarray(R_eq) * 1e3, color=color, label=f"{mat}")
        ax.plot(L * 1e3, np.asarray(slim) * 1e3, color=color, linestyle=":")
    ax.plot(
        L * 1e3,
        np.full_like(L, radius * 1e3),
        color="k",
        lw=0.8,
        label=f"cylinder radius {radius * 1e3:.1f} mm",
    )
    ax.axhspan(REFERENCE_RADIUS * 0.5e3, REFERENCE_RADIUS * 2e3, color="0.9", zorder=0)
    ax.set_xlabel("hemicylinder length L [mm]")
    ax.set_ylabel("equivalent hemisphere radius R_eq [mm]")
    ax.set_title(
        f"Hemisphere with the same torsion limit at N = {N:g} N (dotted: slender limit b/2)",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def write_plots(
    summaries: Sequence[dict[str, Any]],
    designs: Sequence[Design],
    settings: Settings,
    out: str | Path,
) -> list[Path]:
    """Write the three plots as PNG files in ``out``; returns their paths."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exn:
        raise OutputError(f"cannot create the output folder {out}: {exn}") from exn
    figures = (
        plot_grip_vs_size(summaries),
        plot_torsion_vs_force(designs, settings),
        plot_equivalent_radius(designs, settings),
    )
    paths = []
    for name, fig in zip(PLOT_NAMES, figures, strict=True):
        path = out / f"{name}.png"
        try:
            fig.savefig(path, dpi=DPI)
        except OSError as exn:
            raise ProblemFileError(f"cannot write the plot: {exn}", path=path) from exn
        paths.append(path)
    return paths
