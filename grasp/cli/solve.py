"""``grasp solve [PROBLEM]``: optimal grip forces for a problem file or a bundled problem.

PROBLEM is a TOML problem file (format: docs/formats.md, ``grasp schema problem``) or the
name of a bundled problem (``grasp solve --list``), found inside the installed package.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from grasp.errors import ProblemFileError

#: The bundled default: an Allegro hand holding a ball.
DEFAULT_PROBLEM = "allegro-sphere.toml"

#: Exit code per status: a feasible but unconverged point is not a success (issue 16).
EXIT_CODES = {"optimal": 0, "infeasible": 1, "failed": 1, "feasible": 3}


def problems_dir() -> Path:
    """The bundled ``problems/`` folder, inside the installed package (any working folder)."""
    from grasp.resources import problems_dir as bundled

    return bundled()


def problem_path(problem: str | Path | None) -> Path:
    """The file to solve: an existing file, else a bundled problem by name, else an error.

    Args:
        problem: A path to a problem file, the name of a bundled problem (``allegro-sphere``
            or ``allegro-sphere.toml``), or None for the bundled default.

    Raises:
        ProblemFileError: Neither a file nor a bundled problem (the message lists the
            bundled names), or a folder (the message says so).
    """
    from grasp.resources import find_problem

    try:
        return find_problem(DEFAULT_PROBLEM if problem is None else problem)
    except ProblemFileError as exn:
        if problem is None:  # the installation lacks its data
            reason = exn.reason.replace("no such file", "the bundled default problem", 1)
            raise ProblemFileError(reason, path=exn.path) from exn
        raise


def register(sub: Any) -> None:
    """Add the ``solve`` subcommand."""
    from grasp.solvers import METHODS

    p = sub.add_parser(
        "solve",
        help="optimal grip forces and joint torques for a problem file",
        description=(
            "Find the contact wrenches (and joint torques, for a hand) that hold the object "
            "under its load with the least squeeze (or the objective the file names), with the "
            "soft-contact laws of the fingertips. PROBLEM is a problem file or the name of a "
            "bundled problem (grasp solve --list); without it, solves the bundled default "
            f"problem ({DEFAULT_PROBLEM[: -len('.toml')]}: an Allegro hand holding a ball). "
            "Exit code 0 when optimal, 1 when infeasible or failed, 2 on bad input, 3 when "
            "feasible but not certified optimal."
        ),
        epilog="Units: forces in N, moments and torques in N·m, lengths in mm in the table "
        "(m in --json). Bundled problems: grasp solve --list. File format and JSON output: "
        "grasp schema problem|solution.",
    )
    p.add_argument(
        "file",
        nargs="?",
        metavar="PROBLEM",
        help="problem file (TOML) or name of a bundled problem; default: "
        f"{DEFAULT_PROBLEM[: -len('.toml')]}",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    p.add_argument(
        "--plot",
        type=Path,
        metavar="OUT.png",
        help="write a figure (PNG/PDF/SVG by extension): object, contacts, forces",
    )
    p.add_argument(
        "--view",
        type=Path,
        metavar="OUT.html",
        help="write a standalone 3D HTML view (opens offline in a browser)",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="auto",
        help="solver (default auto: Clarabel for convex models, sequential conic "
        "programming for power-law patches)",
    )
    p.add_argument("--list", action="store_true", help="list the bundled problems and exit")
    p.set_defaults(func=run)


def _list() -> int:
    """Print each bundled problem's name and description; exit code 1 when none is found."""
    from grasp.grasping.problem_file import read_problem_file
    from grasp.resources import problem_files

    found = problem_files()
    if not found:
        print(
            f"grasp solve: no bundled problems found in {problems_dir()} "
            "(the installation lacks its data: reinstall grasp)",
            file=sys.stderr,
        )
        return 1
    width = max(len(name) for name in found)
    for name, path in found.items():
        spec = read_problem_file(path)
        print(f"{name:{width}s}  {spec.description}")
    return 0


def _mm(x: float | None) -> str:
    return "-" if x is None else f"{1e3 * x:.2f}"


def _num(x: float | None, fmt: str = ".4g") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def format_table(solution: Any) -> str:
    """A readable summary of a Solution: status, contacts, joint torques, residuals."""
    d = solution.to_dict()
    p = solution.problem
    lines = [
        f"problem   {p.name or '-'}  ({p.n_contacts} contacts, {p.n_cases} load case"
        f"{'s' if p.n_cases > 1 else ''}, objective {p.objective})",
        f"status    {d['status']}" + (f": {d['message']}" if d.get("message") else ""),
        f"solver    {d['solver']}, {d['iterations']} iteration(s)"
        + (f" + {d['newton']['iterations']} Newton steps" if d.get("newton") else "")
        + f", {1e3 * (d['timings']['build'] + d['timings']['solve']):.1f} ms",
    ]
    if not solution.has_point:
        return "\n".join(lines)
    lines.append(f"objective {_num(d['objective'])}")
    if d.get("margin") is not None:
        lines.append(f"margin    {_num(d['margin'])} (scale of the load resisted)")
    mw = max([12] + [len(c["model"]) for c in d["contacts"]])  # linear_torsion: 14
    header = (
        f"{'contact':10s} {'model':{mw}s} {'f_z [N]':>9s} {'|f_t| [N]':>9s} "
        f"{'m_z [N·m]':>10s} {'m_max':>9s} {'a [mm]':>7s} {'b [mm]':>7s} {'use':>5s}"
    )
    lines += ["", header, "-" * len(header)]
    for c, cr in zip(d["contacts"], solution.cases[0].contacts, strict=True):
        f = c["wrench_local"]
        lines.append(
            f"{c['name'][:10]:10s} {c['model']:{mw}s} {f[2]:9.4f} {math.hypot(f[0], f[1]):9.4f} "
            f"{f[5]:10.2e} {_num(c['torsion_limit'], '9.2e'):>9s} {_mm(c['half_width']):>7s} "
            f"{_mm(c['half_length']):>7s} {cr.utilisation:5.2f}"
        )
    lines.append("use = ‖(f_t, m_z/e)‖/(μ f_z): 1 is on the friction limit")
    lines += _margin_lines(d)
    if d.get("joint_torques") is not None:
        # the limits apply to the whole torque: contacts plus the links' weight, if reported
        total = d.get("joint_torques_total")
        tau, lim = total or d["joint_torques"], d["torque_limits"]
        hand = d.get("hand") or {}
        names = hand.get("joint_names") or [f"joint {j}" for j in range(len(tau))]
        worst = max(range(len(tau)), key=lambda j: abs(tau[j]) / lim[j])
        what = "joint torques, contacts + links' weight" if total else "joint torques"
        lines += [
            "",
            f"{what} [N·m]: largest |τ|/τ_max = {abs(tau[worst]) / lim[worst]:.3f} "
            f"({names[worst]})",
        ]
        lines += [
            f"  {n:12s} {t:+.4f}  (limit {m:g})" for n, t, m in zip(names, tau, lim, strict=True)
        ]
    if p.n_cases > 1:
        lines.append(f"\n{p.n_cases} load cases resisted; table shows case 0 (see --json)")
    r = d["residuals"]
    lines += [
        "",
        f"check     equilibrium {r['equilibrium']:.1e} N, contact {r['contact']:.1e}, "
        f"torque {r['torque']:.1e} (exact model)",
    ]
    return "\n".join(lines)


def _margin_lines(d: dict[str, Any]) -> list[str]:
    """The holding margin (grasp.solvers.margin) and the warnings, for the table."""
    m = d.get("holding_margin") or {}
    k = m.get("friction_safety_factor")
    out = [
        "",
        f"margin    friction x{_num(m.get('friction'))}, load x{_num(m.get('load'))} "
        f"(safety factor {k if not isinstance(k, float) else format(k, 'g')}): friction may "
        "be that much lower, or the load that much larger",
    ]
    out += [f"warning   {w}" for w in d.get("warnings", [])]
    return out


def _render(spec: Any, solution: Any, plot: Path | None, view: Path | None) -> list[str]:
    from grasp import viz

    meshes, tips = (), ()
    if spec.hand is not None and solution.problem.hand is not None:
        from grasp.grasping.build import mounted_hand
        from grasp.hands.registry import load_models

        info = solution.problem.hand
        base = {"position": info["base_position"], "rpy": info["base_rpy"]}
        model, _collision, visual = load_models(spec.hand.name)
        meshes = viz.hand_meshes(model, visual, info["q"], base)
        # the solver's hand (the model is cached), at the solution's q
        tips = viz.hand_tip_views(mounted_hand(spec), info["q"], base)
    record = solution.to_dict()
    for c in record["contacts"]:  # no result: draw the contacts without forces
        if c["wrench_local"] is None:
            c["wrench_local"] = [0.0] * 6
    scene = viz.scene_from_dict(
        record,
        spec.object,
        meshes,
        title=f"{spec.name}: {solution.status}",
        tips=tips,
    )
    written = []
    if plot is not None:
        viz.draw(scene, plot)
        written.append(f"wrote {plot}")
    if view is not None:
        viz.write_html(scene, view)
        written.append(f"wrote {view}")
    return written


def _check_surrounded(problem: Any, spec: Any) -> None:
    """A placed hand that cannot squeeze the object: a placement failure (exit 2), not a status.

    Raises:
        KinematicsError: the placed contacts admit no squeeze
            (:func:`grasp.grasping.surround.can_squeeze`).
    """
    from grasp.errors import KinematicsError
    from grasp.grasping.surround import can_squeeze, not_surrounded_message

    if not can_squeeze(problem.contacts):
        raise KinematicsError(not_surrounded_message(problem, spec.object))


def _cli_words(solution: Any) -> Any:
    """``solution`` with Python's ``method='ipopt'`` written as ``--method ipopt``."""
    import dataclasses

    from grasp.cli import cli_words

    words = cli_words(solution.message or "")
    if words == (solution.message or ""):
        return solution
    return dataclasses.replace(solution, message=words)


def _torque_words(solution: Any) -> Any:
    """``solution`` with its "torque limits too low" message naming joints and torques.

    :func:`grasp.solvers.torque_shortfall.torque_shortfall`: the joint, the torque it needs
    at least and its limit, in the command line's words (issue 23); the solver's message is
    kept when no joint or factor is found.
    """
    import dataclasses

    from grasp.solvers.torque_shortfall import torque_shortfall

    p = solution.problem
    if "no contact moves" in solution.message:  # already names joints and torques
        return solution
    found = torque_shortfall(p)
    if found is None:
        return solution
    words = found.message(p.external_wrenches[found.case])
    return dataclasses.replace(solution, message=words)


def _check_output_kinds(args: argparse.Namespace) -> None:
    """Refuse a ``--plot`` or ``--view`` of the wrong file kind before solving, by option."""
    from grasp._validation import FIGURE_SUFFIXES
    from grasp.errors import ValidationError

    if args.plot is not None and args.plot.suffix.lower() not in FIGURE_SUFFIXES:
        kinds = f"{', '.join(FIGURE_SUFFIXES[:-1])} or {FIGURE_SUFFIXES[-1]}"
        raise ValidationError("--plot", str(args.plot), f"a file ending in {kinds}")
    if args.view is not None and args.view.suffix.lower() not in (".html", ".htm"):
        raise ValidationError("--view", str(args.view), "a file name ending in .html")


def run(args: argparse.Namespace) -> int:
    """Solve, print, and optionally draw."""
    if args.list:
        return _list()
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.solvers import solve

    _check_output_kinds(args)
    path = problem_path(args.file)
    spec = read_problem_file(path)
    problem = build_problem(spec, path)
    solution = solve(problem, method=args.method)
    if solution.status == "infeasible" and spec.hand is not None and spec.hand.q is None:
        _check_surrounded(problem, spec)
    if solution.status == "infeasible" and solution.message.startswith("torque limits too low"):
        solution = _torque_words(solution)
    solution = _cli_words(solution)
    for out in (args.plot, args.view):
        if out is not None and not out.parent.exists():
            raise ProblemFileError("the output folder does not exist", path=out)
    notes = _render(spec, solution, args.plot, args.view) if (args.plot or args.view) else []
    if args.json:
        json.dump(solution.to_dict(), sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        for note in notes:
            print(note, file=sys.stderr)
    else:
        print(format_table(solution))
        for note in notes:
            print(note)
    return EXIT_CODES.get(solution.status, 1)
