"""``grasp design STUDY``: sweep a fingertip design study, rank it, plot it.

Reads a study file (:mod:`grasp.design.study`) or a bundled study by name
(``pinch-and-twist``, found inside the installed package), evaluates every design × task
into a SQLite database (resuming what is stored), prints the ranking table (or, with
``--json``, one JSON object in the format of docs/formats.md, ``grasp schema design``) and
writes the plots into ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from grasp.design.report import table
from grasp.design.study import DEFAULT_MAX_ROWS, read_study, run_study
from grasp.design.sweep import DEFAULT_EXECUTOR, EXECUTORS
from grasp.errors import ValidationError

#: The bundled study ``grasp design`` runs without an argument (as ``grasp solve``'s problem).
DEFAULT_STUDY = "pinch-and-twist"


def study_path(study: str | Path) -> Path:
    """The study to run: :func:`grasp.resources.find_study` (a file, else a bundled name)."""
    from grasp.resources import find_study

    return find_study(study)


def run(args: argparse.Namespace) -> int:
    """Run the study; exit code 0 if some design is feasible, 1 if none is."""
    if args.top < 1:  # before anything is computed (issue 25)
        raise ValidationError("--top", args.top, "a number of table rows >= 1")
    if args.workers is not None and args.workers < 1:  # named as the user typed it
        raise ValidationError("--workers", args.workers, "an integer >= 1")
    if args.max_rows < 0:
        raise ValidationError("--max-rows", args.max_rows, "an integer >= 0 (0: no limit)")
    study = read_study(study_path(args.study))
    out = Path(args.out) if args.out else Path(f"{study.name}-design")
    report = run_study(
        study,
        out,
        database=args.database,
        executor=args.executor,
        workers=args.workers,
        optimize=args.optimize,
        plots=not args.no_plots,
        progress=not args.quiet,
        max_rows=args.max_rows,
    )
    if args.json:
        print(json.dumps(report.to_json(), indent=2, allow_nan=False))
    else:
        print(
            f"study {study.name!r}: {len(report.ranked)} designs x {len(study.tasks)} tasks, "
            f"ranked by {study.rank_by}; reference force {study.settings.reference_force:g} N, "
            f"budget {study.settings.force_budget:g} N{_uncertainty(study.settings)}"
        )
        print(table(report.ranked, top=args.top))
        if report.optimum:
            o = report.optimum
            d = o.get("design") or {}
            length = "" if d.get("length") is None else f", L = {d['length'] * 1e3:.2f} mm"
            nominal, r = o.get("nominal_grip_force"), o.get("robust_grip_force")
            parts = [] if nominal is None else [f"nominal {nominal:.4g} N"]
            parts += [] if r is None else [f"robust {r:.4g} N"]
            parts.append(f"start {o['start_grip_force']:.4g} N")
            print(
                f"continuous optimum ({o['status']}, minimising "
                f"{o.get('objective', 'grip_force')}): {d.get('shape')} {d.get('material')} "
                f"R = {d.get('radius', 0) * 1e3:.2f} mm{length}, grip {o['grip_force']:.4g} N "
                f"({', '.join(parts)})"
            )
        print(f"database: {report.database}")
        for p in report.plots:
            print(f"plot: {p}")
    return 0 if report.best is not None else 1


def register(subparsers: Any) -> None:
    """Add the ``design`` subcommand."""
    p = subparsers.add_parser(
        "design",
        help="sweep a fingertip design study (shape, size, material, friction) over tasks",
        description="Evaluate every design of a study file on its tasks with the exact "
        "power-law contact model, store each row in a SQLite database (a rerun resumes), "
        "print the ranking and write plots (grip force vs size, torsion vs force, "
        "equivalent sphere radius). SI units; the table shows mm and N·mm.",
    )
    p.add_argument(
        "study",
        nargs="?",
        default=DEFAULT_STUDY,
        help="study file (TOML; see docs/design.md) or the name of a bundled study; "
        f"default: the bundled {DEFAULT_STUDY}",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="folder for plots and database (default: ./<study name>-design)",
    )
    p.add_argument(
        "--database",
        metavar="FILE",
        help="SQLite file (default: DIR/results.sqlite or the study's [study] database)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="parallel workers (default: CPUs, at most 8)",
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=DEFAULT_EXECUTOR,
        help="serial (default: the fastest for short evaluations), process pool, thread pool, "
        "or dask (grasp[dask])",
    )
    p.add_argument(
        "--max-rows",
        type=int,
        default=DEFAULT_MAX_ROWS,
        metavar="N",
        help=f"refuse a study of more than N designs x tasks (default {DEFAULT_MAX_ROWS}; "
        "0: no limit)",
    )
    p.add_argument(
        "--optimize",
        action="store_true",
        help="also optimise R (and L) continuously from the best design (CasADi)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--top", type=int, default=20, metavar="K", help="rows of the table shown")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _uncertainty(settings: Any) -> str:
    """``"; law uncertainty c ±10 %, γ ±0.02"`` of a study that sets one, else ``""``."""
    u_c, u_g = settings.law_uncertainty
    if not (u_c or u_g):
        return ""
    return f"; law uncertainty c ±{100 * u_c:g} %, γ ±{u_g:g}"
