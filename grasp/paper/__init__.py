"""Reproduce the seed paper's results section (§5) from the model.

:func:`reproduce_paper` redraws Figs 5-13 (see :mod:`grasp.paper.figures`) and computes two
checks of the theory against the paper's own numbers:

- the Table II cross-check (theory §2): one material has one stress exponent n, so the
  hemicylinder exponent ``γ_cy = n/(n+1)`` (Eq. 18) predicts the hemisphere exponent
  ``γ_sph = n/(2n+1)`` (Eq. 1); the prediction is compared with the measured γ_sph;
- the critical force ``N_C`` (Eq. 29) of a linear finger (γ = 1/2) and the viscoelastic
  finger (γ = 0.0495): the paper's 0.0059 N.

All numbers are computed from the materials registry, none is copied from the paper.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from grasp.contact.materials import material
from grasp.contact.power_law import critical_force, gamma_from_n, n_from_gamma
from grasp.errors import OutputError
from grasp.paper import figures
from grasp.paper.figures import HARD_GAMMA, SILICONES

#: Columns of :func:`crosscheck_table` and of ``table2_crosscheck.csv``.
TABLE_COLUMNS: tuple[str, ...] = (
    "material",
    "gamma_cy_measured",
    "n",
    "gamma_sph_predicted",
    "gamma_sph_measured",
    "error_percent",
)

#: The viscoelastic finger whose N_C the paper quotes (§5).
VISCOELASTIC = "viscoelastic"


def crosscheck_table(names: tuple[str, ...] = SILICONES) -> list[dict[str, Any]]:
    """Table II cross-check: γ_sph predicted from γ_cy vs measured (theory §2).

    For each material: ``n = γ_cy/(1-γ_cy)`` (inverse of Eq. 18), ``γ_sph = n/(2n+1)``
    (Eq. 1) and ``error_percent = 100 (predicted - measured)/measured``.

    Args:
        names: Registered materials with both exponents measured.

    Returns:
        One dict per material with the keys of :data:`TABLE_COLUMNS` (exponents and n are
        dimensionless).
    """
    rows = []
    for name in names:
        mat = material(name)
        g_cy = mat.gamma("hemicylinder")
        n = n_from_gamma(g_cy, "hemicylinder")
        predicted = gamma_from_n(n, "hemisphere")
        measured = mat.gamma("hemisphere")
        rows.append(
            {
                "material": mat.name,
                "gamma_cy_measured": g_cy,
                "n": n,
                "gamma_sph_predicted": predicted,
                "gamma_sph_measured": measured,
                "error_percent": 100.0 * (predicted - measured) / measured,
            }
        )
    return rows


def viscoelastic_critical_force() -> dict[str, float]:
    """``N_C`` [N] (Eq. 29) of the linear finger (γ = 1/2) vs the viscoelastic one."""
    gamma2 = material(VISCOELASTIC).gamma("hemicylinder")
    return {"gamma1": HARD_GAMMA, "gamma2": gamma2, "N_C": critical_force(HARD_GAMMA, gamma2)}


def format_crosscheck(rows: list[dict[str, Any]], nc: dict[str, float]) -> str:
    """The cross-check table and N_C as readable text."""
    head = (
        f"{'material':<10} {'γ_cy':>7} {'n':>7} {'γ_sph pred':>10} {'γ_sph meas':>10} {'error':>8}"
    )
    lines = ["Table II cross-check: γ_sph predicted from γ_cy via n (Eq. 1, Eq. 18)", head]
    for r in rows:
        lines.append(
            f"{r['material']:<10} {r['gamma_cy_measured']:>7.4f} {r['n']:>7.4f} "
            f"{r['gamma_sph_predicted']:>10.4f} {r['gamma_sph_measured']:>10.4f} "
            f"{r['error_percent']:>7.2f} %"
        )
    lines.append(
        f"critical force (Eq. 29), γ1 = {nc['gamma1']:g}, γ2 = {nc['gamma2']:g}: "
        f"N_C = {nc['N_C']:.4g} N"
    )
    return "\n".join(lines)


def write_crosscheck_csv(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """Write :func:`crosscheck_table` rows as CSV with a header of :data:`TABLE_COLUMNS`."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=TABLE_COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def reproduce_paper(outdir: str | Path) -> dict[str, Any]:
    """Redraw Figs 5-13 into ``outdir`` and compute the Table II cross-check and N_C.

    Args:
        outdir: Folder for ``fig05_....png`` … ``fig13_....png`` and
            ``table2_crosscheck.csv``; created if missing.

    Raises:
        ProblemFileError: the folder or a file in it cannot be written.

    Returns:
        ``{"figures": {stem: path}, "table": rows of crosscheck_table(),
        "table_csv": path, "critical_force": {"gamma1", "gamma2", "N_C" [N]}}``.
    """
    out = Path(outdir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            stem: str(figures.save(fig, out / f"{stem}.png"))
            for stem, fig in figures.all_figures().items()
        }
        rows = crosscheck_table()
        table_csv = write_crosscheck_csv(rows, out / "table2_crosscheck.csv")
    except OSError as exn:
        raise OutputError(f"cannot write into {out}: {exn.strerror or exn}") from exn
    return {
        "figures": paths,
        "table": rows,
        "table_csv": str(table_csv),
        "critical_force": viscoelastic_critical_force(),
    }


__all__ = [
    "crosscheck_table",
    "format_crosscheck",
    "reproduce_paper",
    "viscoelastic_critical_force",
    "write_crosscheck_csv",
]
