"""``grasp fit DATA.csv``: fit ``a = c N^γ`` to measured (force, half-width) pairs.

The CSV has two columns (or more, with ``--columns`` picking two), normal force in N and
half-width (hemicylinder) or patch radius (hemisphere) in the unit given by ``--units``; a
header row is detected automatically, blank lines and lines starting with ``#`` are
skipped, and the delimiter may be a comma, semicolon, tab or whitespace (with ';' or tab,
decimal commas such as ``2,5`` are read too). The fit is :func:`grasp.contact.fitting.fit_power_law`
(theory §3, Eq. 21-26 of the seed).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from grasp.contact.fitting import CONFIDENCE, METHODS, PowerLawFit, fit_power_law
from grasp.contact.power_law import SHAPES
from grasp.errors import OutputError, ProblemFileError, ValidationError

#: Metres per unit of the half-width column.
UNITS: dict[str, float] = {"mm": 1e-3, "m": 1.0}

_COLUMNS = ("force [N]", "half-width")
_DECIMAL_COMMA = re.compile(r"[+-]?\d*,\d+([eE][+-]?\d+)?")


def _delimiter(lines: list[str]) -> str | None:
    """The column delimiter: ';', tab or ',' if a data line has one (in that order).

    None means whitespace. A ';' or tab file may then use decimal commas.
    """
    for sep in (";", "\t", ","):
        if any(sep in line for line in lines):
            return sep
    return None


def _cells(line: str, sep: str | None) -> list[str]:
    if sep is None:
        return line.split()
    return [cell.strip() for cell in next(csv.reader([line], delimiter=sep))]


def _number(cell: str, decimal_comma: bool) -> float | None:
    if decimal_comma and _DECIMAL_COMMA.fullmatch(cell):
        cell = cell.replace(",", ".")
    try:
        return float(cell)
    except ValueError:
        return None


def _pick(spec: str | None, header: list[str] | None, width: int, path: Path) -> tuple[int, int]:
    """0-based (force, half-width) columns from ``--columns`` (1-based numbers or names)."""
    names = f" ({', '.join(repr(h) for h in header)})" if header else ""
    if spec is None:
        if width != 2:
            raise ProblemFileError(
                f"the file has {width} columns{names}; pick the force and half-width columns "
                "with --columns FORCE,WIDTH (numbers from 1, or header names)",
                path=path,
            )
        return 0, 1
    parts = [p.strip() for p in spec.split(",")]
    if len(parts) != 2:
        raise ProblemFileError(
            f"--columns {spec!r}: expected two columns, FORCE,WIDTH (numbers from 1 or header "
            "names)",
            path=path,
        )
    out = []
    for part in parts:
        if header is not None and part in header:
            out.append(header.index(part))
        elif part.isdigit() and 1 <= int(part) <= width:
            out.append(int(part) - 1)
        else:
            raise ProblemFileError(
                f"--columns {spec!r}: no column {part!r}; the file has {width} columns{names}",
                path=path,
            )
    if out[0] == out[1]:
        raise ProblemFileError(f"--columns {spec!r}: two different columns needed", path=path)
    return out[0], out[1]


def read_csv(
    path: str | Path, units: str, columns: str | None = None
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Read ``(N [N], a [m], row numbers)`` from a CSV (see :func:`read_columns`)."""
    N, a, rows, _ = read_columns(path, units, columns)
    return N, a, rows


def read_columns(
    path: str | Path, units: str, columns: str | None = None
) -> tuple[np.ndarray, np.ndarray, list[int], tuple[int, int]]:
    """Read ``(N [N], a [m], row numbers, (force column, half-width column))`` from a CSV.

    ``units`` is the half-width column's; the columns are numbered from 1.

    The delimiter is ';', tab, ',' or whitespace (see :func:`_delimiter`; cells are split by
    :mod:`csv`, so quoted cells work); with ';' or tab, decimal commas (``2,5``) are read
    as decimal points. Rows are named by their line number in the file (1-based). A first
    non-blank, non-comment line none of whose cells is a number is taken as a header.

    Args:
        path: The CSV file.
        units: ``"mm"`` or ``"m"``, the unit of the half-width column.
        columns: ``"FORCE,WIDTH"``: the two columns to fit, numbers from 1 or header names;
            needed when the file has more than two columns.

    Raises:
        ProblemFileError: the file cannot be read, a row has another number of columns
            than the first, a used cell is not a number, no data rows, or bad ``columns``.
    """
    path = Path(path)
    if units not in UNITS:
        raise ProblemFileError(f"unknown units {units!r}; known: {sorted(UNITS)}", path=path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exn:
        raise ProblemFileError(f"cannot read: {exn.strerror or exn}", path=path) from exn
    except UnicodeDecodeError as exn:
        raise ProblemFileError(f"not a text file: {exn}", path=path) from exn
    lines = [
        (lineno, raw.strip())
        for lineno, raw in enumerate(text.splitlines(), start=1)
        if raw.strip() and not raw.strip().startswith("#")
    ]
    sep = _delimiter([line for _, line in lines])
    decimal_comma = sep in (";", "\t")
    header: list[str] | None = None
    if lines:
        first = _cells(lines[0][1], sep)
        if all(_number(cell, decimal_comma) is None for cell in first):
            header = first
            lines = lines[1:]
    if not lines:
        raise ProblemFileError("no data rows (expected: force [N], half-width)", path=path)
    width = len(header) if header is not None else len(_cells(lines[0][1], sep))
    fcol, acol = _pick(columns, header, width, path)
    labels = {fcol: "force", acol: "half-width"}
    forces: list[float] = []
    rows: list[int] = []
    widths: list[float] = []
    for lineno, line in lines:
        cells = _cells(line, sep)
        if len(cells) != width:
            raise ProblemFileError(
                f"row {lineno}: expected {width} columns ({', '.join(_COLUMNS)}"
                f"{' and others' if width > 2 else ''}), got {len(cells)}: {line!r}",
                path=path,
            )
        values = {}
        for col in (fcol, acol):
            value = _number(cells[col], decimal_comma)
            if value is None or not math.isfinite(value):
                raise ProblemFileError(
                    f"row {lineno}, column {col + 1} ({labels[col]}): {cells[col]!r} is not a "
                    "finite number",
                    path=path,
                )
            values[col] = value
        rows.append(lineno)
        forces.append(values[fcol])
        widths.append(values[acol] * UNITS[units])
    return np.array(forces), np.array(widths), rows, (fcol + 1, acol + 1)


def format_table(fit: PowerLawFit) -> str:
    """A readable multi-line summary of ``fit`` (c in m and mm·N^-γ, γ, errors, R², n)."""
    pct = f"{CONFIDENCE * 100:.0f} %"
    lo, hi = fit.c_ci
    glo, ghi = fit.gamma_ci
    rows = [
        ("method", fit.method, ""),
        ("shape", fit.shape or "-", ""),
        ("n", f"{fit.n_points}", "points"),
        ("c", f"{fit.c:.6g} ± {fit.c_stderr:.2g}", "m·N^-γ"),
        ("c", f"{fit.c_mm:.5f} ± {fit.c_stderr * 1e3:.2g}", "mm·N^-γ"),
        (f"c {pct} CI", f"[{lo * 1e3:.5f}, {hi * 1e3:.5f}]", "mm·N^-γ"),
        ("γ", f"{fit.gamma:.5f} ± {fit.gamma_stderr:.2g}", ""),
        (f"γ {pct} CI", f"[{glo:.5f}, {ghi:.5f}]", ""),
        ("R² (in a)", f"{fit.r_squared:.6f}", ""),
        ("rms residual", f"{fit.rms * 1e3:.4g}", "mm"),
    ]
    width = max(len(r[0]) for r in rows)
    lines = ["power-law fit  a = c N^γ"]
    lines += [f"  {name:<{width}}  {value}  {unit}".rstrip() for name, value, unit in rows]
    if fit.warning:
        lines.append(f"  warning: {fit.warning}")
    return "\n".join(lines)


def plot_fit(fit: PowerLawFit, path: str | Path, *, title: str = "") -> Path:
    """Save data and fitted curve (linear axes, and log-log) as an image at 200 dpi.

    Uses matplotlib's object API (no pyplot, no global backend change).
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    path = Path(path)
    N, a = fit.forces, fit.half_widths
    grid = np.linspace(0.0, float(N.max()) * 1.05, 400)
    log_grid = np.geomspace(float(N.min()) / 1.2, float(N.max()) * 1.2, 200)
    label = f"fit ({fit.method}): a = {fit.c_mm:.4f} N^{fit.gamma:.4f} mm"
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax_lin, ax_log = fig.subplots(1, 2)
    for ax, xs in ((ax_lin, grid), (ax_log, log_grid)):
        ax.plot(N, a * 1e3, "o", ms=4, color="C0", label=f"data (n = {fit.n_points})")
        ax.plot(xs, fit.predict(xs) * 1e3, "-", color="C3", label=label)
        ax.set_xlabel("normal force N [N]")
        ax.set_ylabel("half-width a [mm]")
        ax.grid(True, which="both", alpha=0.3)
    ax_log.set_xscale("log")
    ax_log.set_yscale("log")
    # Plain numbers on the log axes; the force axis spans decades, so only label those.
    ax_log.xaxis.set_major_formatter(ScalarFormatter())
    ax_log.xaxis.set_minor_formatter(NullFormatter())
    ax_log.yaxis.set_major_formatter(ScalarFormatter())
    ax_log.yaxis.set_minor_formatter(ScalarFormatter())
    ax_lin.set_xlim(left=0.0)
    ax_lin.set_ylim(bottom=0.0)
    ax_lin.set_title("linear axes")
    ax_log.set_title(f"log-log axes: slope γ = {fit.gamma:.4f}, R² = {fit.r_squared:.4f}")
    ax_lin.legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title)
    try:
        fig.savefig(path, dpi=200)
    except OSError as exn:
        if not Path(path).parent.is_dir():  # a missing folder is bad input (exit 2)
            raise ProblemFileError(
                f"cannot write the plot: {exn.strerror or exn}", path=path
            ) from exn
        raise OutputError(f"cannot write the plot {path}: {exn.strerror or exn}") from exn
    return path


def run(args: argparse.Namespace) -> int:
    """Fit the file and print the table (or JSON); exit code 0."""
    N, a, rows, (fcol, acol) = read_columns(args.data, args.units, args.columns)
    hint = "did you mean --units mm?" if args.units == "m" else ""
    try:
        fit = fit_power_law(N, a, method=args.method, shape=args.shape, unit_hint=hint)
    except ValidationError as exn:
        # The fitter names the point by index ("a[3]"); name the file's row instead.
        found = re.fullmatch(r"(N|a)\[(\d+)\]", exn.name)
        where = ""
        if found:
            i = int(found.group(2))
            if found.group(1) == "N":
                where = f"row {rows[i]}, column {fcol} (force) = {N[i]:g} N: "
            else:
                value = a[i] / UNITS[args.units]
                where = f"row {rows[i]}, column {acol} (half-width) = {value:g} {args.units}: "
        raise ProblemFileError(f"{where}{exn}", path=args.data) from exn
    plot = None
    if args.plot:
        plot = str(plot_fit(fit, args.plot, title=Path(args.data).name))
    if args.json:
        out: dict[str, Any] = fit.to_dict()
        out["data"] = str(args.data)
        out["units"] = args.units
        out["plot"] = plot
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.data}: {fit.n_points} points, half-width column in {args.units}")
        print(format_table(fit))
        if plot:
            print(f"plot: {plot}")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``fit`` subcommand."""
    p = subparsers.add_parser(
        "fit",
        help="fit a = c N^γ to (force, half-width) data from a CSV file",
        description="Fit the power law a = c N^γ (Eq. 18 of the seed) to measured pairs "
        "(normal force [N], half-width or patch radius) read from a two-column CSV file. "
        "A header row is detected automatically; lines starting with '#' are skipped.",
    )
    p.add_argument(
        "data", help="CSV file: column 1 force in N, column 2 half-width (or see --columns)"
    )
    p.add_argument(
        "--units",
        required=True,
        choices=sorted(UNITS),
        help="unit of the half-width column (required, no default): mm (as in the paper's "
        "Table II) or m",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="weighted",
        help="plain: least squares in ln a (Eq. 24); weighted: W = diag(a_i) (Eq. 26, "
        "default); nonlinear: least squares in a, started from the weighted fit",
    )
    p.add_argument(
        "--shape",
        choices=SHAPES,
        default=None,
        help="fingertip shape; checks γ against the theory's range (hemisphere [0, 1/3], "
        "hemicylinder [0, 1/2]); default: none, range [0, 1/2]",
    )
    p.add_argument(
        "--columns",
        metavar="FORCE,WIDTH",
        help="the two columns to fit, numbers from 1 or header names (needed when the file "
        "has more than two columns)",
    )
    p.add_argument("--plot", metavar="OUT.png", help="save data and fitted curve to this image")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=run)
