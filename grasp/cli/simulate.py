"""``grasp simulate PROBLEM|DIR``: solve problem files, then check the answers in MuJoCo."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

from grasp.cli import write_json
from grasp.errors import ProblemFileError, ValidationError


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="solve a problem file and check in MuJoCo that the forces hold the object",
        description=(
            "Solve the problem, build a MuJoCo scene of the object and the fingertips "
            "(pinches and tripods: fingertips on slide joints pushed with the solved normal "
            "forces; hands: the hand under joint impedance control, each joint a position "
            "actuator of the joint stiffness at its target q + K^-1 tau), apply the load "
            "with gravity on and report whether the object is held. --protocol six-axis "
            "runs the benchmarks' six disturbance trials instead. Given a folder, simulate "
            "every problem file in it. Needs the sim extra: pip install 'grasp[sim]'. Exit "
            "code 0 when held, 1 when it slips or the problem has no optimal answer, 2 on "
            "bad input."
        ),
        epilog="Units: translation in mm, rotation in degrees. A min_normal_force optimum "
        "holds at --scale 1 only with margin: add [problem] friction_safety_factor (the "
        "bundled hand problems ask for 1.2).",
    )
    p.add_argument(
        "problem",
        nargs="?",
        metavar="PROBLEM|DIR",
        help="problem file (TOML), name of a bundled problem (grasp solve --list), or a "
        "folder: every *.toml in it; default: allegro-sphere, as for grasp solve",
    )
    p.add_argument(
        "--scale",
        type=float,
        default=1.0,
        metavar="S",
        help="factor on the commanded squeeze (solved normal forces, or joint torques); default 1",
    )
    p.add_argument(
        "--protocol",
        choices=("load", "six-axis"),
        default="load",
        help="load: the problem's own load (default); six-axis: one grip against m*10 N "
        "along +-x, +-y, +-z in turn, no gravity (DexGraspBench)",
    )
    p.add_argument(
        "--no-gravity",
        action="store_true",
        help="protocol load: MuJoCo's gravity off, the whole load (weight included) applied "
        "at the object",
    )
    p.add_argument(
        "--threshold",
        action="store_true",
        help="also bisect the smallest scale that holds (between 0.8 and 1.25, the low end "
        "halved down to 0.1 while the grasp still holds there; one file, protocol load)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    p.add_argument(
        "--save-xml", type=Path, metavar="OUT.xml", help="write the MJCF scene (one file)"
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="with a folder: worker processes (default: the number of CPUs)",
    )
    p.add_argument(
        "--out",
        type=Path,
        metavar="SUMMARY.json",
        help="with a folder: write the JSON summary there, updated as each problem finishes",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve, simulate, report (one problem, or every problem of a folder)."""
    from grasp import _validation as check
    from grasp.sim import require_mujoco

    require_mujoco()  # a clear message before any solving when the extra is missing
    scale = check.positive("--scale", args.scale)
    if args.problem is not None and Path(args.problem).is_dir():
        return _run_folder(args, scale)
    if args.jobs is not None or args.out is not None:
        where = args.problem or "allegro-sphere"
        raise ProblemFileError("--jobs and --out need a folder", path=where)
    if args.save_xml is not None and not args.save_xml.parent.exists():
        raise ProblemFileError("the output folder does not exist", path=args.save_xml)
    from grasp.cli.solve import problem_path

    path = problem_path(args.problem)
    if args.protocol == "six-axis":
        _no_gravity_needs_load(args)
        return _run_six_axis(args, path, scale)
    return _run_load(args, path, scale)


#: ``--threshold`` halves the bracket's low end (0.8) down to this scale while the grasp
#: still holds there (a margin larger than 1/0.8).
THRESHOLD_LOWEST = 0.1


def _no_gravity_needs_load(args: argparse.Namespace) -> None:
    """``--no-gravity`` belongs to protocol ``load``: six-axis runs without gravity always."""
    if args.no_gravity:
        raise ValidationError(
            "--no-gravity",
            "with --protocol six-axis",
            "--protocol load",
            detail="the six-direction trials run without gravity already (a force of "
            "m x 10 m/s^2 along each direction instead)",
        )


def _run_load(args: argparse.Namespace, path: Path, scale: float) -> int:
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.sim import SimOptions, build_scene, simulate, threshold
    from grasp.solvers import solve

    spec = read_problem_file(path)
    solution = solve(build_problem(spec, path))  # path: errors name the file
    record: dict[str, Any] = {"problem": spec.name, "status": solution.status}
    if not solution.found:
        record["message"] = solution.message
        _print(args, record)
        return 1
    options = SimOptions(gravity=not args.no_gravity)
    if args.save_xml is not None:
        args.save_xml.write_text(
            build_scene(spec.object, solution, scale=scale, options=options), encoding="utf-8"
        )
    result = simulate(spec.object, solution, scale=scale, options=options)
    record.update(result.to_dict())
    record["protocol"] = "load"
    record["holding_margin"] = solution.to_dict()["holding_margin"]
    if args.threshold:
        try:
            record["threshold"] = threshold(
                spec.object, solution, options=options, lowest=THRESHOLD_LOWEST
            )
        except ValidationError as exn:  # the bracket's ends, in the command line's words
            end = "slips even at" if exn.name == "high" else "holds already at"
            raise ValidationError(
                "--threshold",
                exn.value,
                f"a grasp that slips at some scale from {THRESHOLD_LOWEST:g} to 0.8 times "
                "the solved forces and holds at 1.25 times",
                detail=f"the grasp {end} {exn.value:g} times the solved forces, so the "
                "threshold is outside the range --threshold searches; try --scale",
            ) from exn
    _print(args, record)
    if args.save_xml is not None:
        print(f"wrote {args.save_xml}", file=sys.stderr if args.json else sys.stdout)
    return 0 if result.held else 1


def _run_six_axis(args: argparse.Namespace, path: Path, scale: float) -> int:
    from grasp.errors import ValidationError
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.sim import six_axis

    if args.threshold:
        raise ValidationError("--threshold", "with --protocol six-axis", "--protocol load")
    spec = read_problem_file(path)
    result = six_axis(
        spec.object, build_problem(spec, path), scale=scale, keep_scene=args.save_xml is not None
    )
    record: dict[str, Any] = {"problem": spec.name, "status": result.grip["status"]}
    record.update(result.to_dict())
    if args.save_xml is not None and result.scene is not None:
        args.save_xml.write_text(result.scene, encoding="utf-8")
    _print_six_axis(args, record)
    if args.save_xml is not None and result.scene is not None:
        print(f"wrote {args.save_xml}", file=sys.stderr if args.json else sys.stdout)
    return 0 if result.held else 1


def _run_folder(args: argparse.Namespace, scale: float) -> int:
    from grasp.errors import ValidationError
    from grasp.sim.batch import problem_files, run_folder, summary

    if args.threshold or args.save_xml is not None:
        raise ValidationError("--threshold/--save-xml", "with a folder", "one problem file")
    if args.protocol == "six-axis":
        _no_gravity_needs_load(args)
    files = problem_files(args.problem)
    jobs = (os.cpu_count() or 1) if args.jobs is None else int(args.jobs)
    if jobs < 1:
        raise ValidationError("--jobs", args.jobs, "an integer >= 1")
    if args.out is not None:
        if not Path(args.out).parent.exists():
            raise ProblemFileError("the output folder does not exist", path=args.out)
    records: list[dict[str, Any]] = []
    bar = _progress(len(files))
    if not args.json:
        print(_ROW.format("problem", "status", "held", "trials", "moved mm", "turned deg"))
        print("-" * 78)
    for record in run_folder(files, args.protocol, scale, jobs, gravity=not args.no_gravity):
        records.append(record)
        if not args.json:
            if bar is not None:
                bar.clear()
            print(_row(record), flush=True)
        if bar is not None:
            bar.update(1)
        if args.out is not None:
            write_json(args.out, summary(args.problem, args.protocol, scale, records))
    if bar is not None:
        bar.close()
    result = summary(args.problem, args.protocol, scale, records)
    if args.json:
        json.dump(result, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        _print_folder_summary(result)
    return 0 if result["held"] == result["problems"] else 1


_ROW = "{:<34} {:<11} {:<5} {:>6} {:>9} {:>10}"


def _row(r: dict[str, Any]) -> str:
    status = "error" if "error" in r else str(r.get("status", "-"))
    trials = "-"
    if "trials" in r:
        trials = f"{sum(t['held'] for t in r['trials'])}/6"
    moved = "-" if r.get("translation_mm") is None else f"{r['translation_mm']:.3g}"
    turned = "-" if r.get("rotation_deg") is None else f"{r['rotation_deg']:.3g}"
    return _ROW.format(
        r["problem"][:34], status[:11], "yes" if r.get("held") else "NO", trials, moved, turned
    )


def _print_folder_summary(s: dict[str, Any]) -> None:
    rate = "-" if s["success_rate"] is None else f"{100.0 * s['success_rate']:.1f} %"
    unit = "of the trials" if s["protocol"] == "six-axis" else "of the problems"
    print(f"\nheld      {s['held']} of {s['problems']} problems; success rate {rate} {unit}")
    for f in s["failures"]:
        if "error" in f:
            print(f"failed    {f['problem']}: {f['error']}")
        elif "direction" in f or "case" in f:
            where = f"direction {f['direction']}" if "direction" in f else f"case {f['case']}"
            print(
                f"slips     {f['problem']}, {where}: {f['translation_mm']:.3g} mm, "
                f"{f['rotation_deg']:.3g} deg"
            )
        else:
            print(f"no answer {f['problem']}: {f.get('status')} {f.get('message') or ''}")


def _progress(total: int) -> Any:
    """A tqdm bar on stderr when stderr is a terminal, else None."""
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="problem", file=sys.stderr, leave=False)


def _grip_words(g: dict[str, Any]) -> str:
    """How the six-axis grip was made, in words (docs/simulate.md)."""
    kind = g.get("grip")
    if g.get("scale") is None:
        return "no direction solves"
    if kind == "stiffness":
        return (
            "the least squeeze that holds "
            + ", ".join(g["directions"])
            + " through the grasp's stiffness"
        )
    if kind == "floor":
        return "each contact at least its hardest push over the directions that solve"
    cut = ", cut at a joint's torque limit" if g.get("torque_limited") else ""
    return f"mean of the solved cases x {g['scale']:.3g}{cut}"


def _print_six_axis(args: argparse.Namespace, record: dict[str, Any]) -> None:
    if args.json:
        json.dump(record, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return
    m, g = record["mujoco"], record["grip"]
    lines = [
        f"problem   {record['problem']}",
        f"protocol  six-axis: a force of m x 10 m/s^2 along each of +-x, +-y, +-z for "
        f"{m['duration'] - m['settle']:g} s, no gravity",
        f"grip      {g['status']}, one grip for the six trials ({_grip_words(g)})"
        + f", scale {record['scale']:g}",
    ]
    if g.get("grip") == "stiffness":
        lines.append(
            f"model     holds {', '.join(g['model_held']) or 'none'} "
            f"(each g + the grasp's elastic response inside every limit)"
        )
    for u in g.get("unsolved", []):
        lines.append(f"unsolved  {u['direction']}: {u['status']}: {u['message']}")
    for t in record["trials"]:
        lines.append(
            f"  {t['direction']}  {'held ' if t['held'] else 'slips'}  "
            f"{t['translation_mm']:.3g} mm, {t['rotation_deg']:.3g} deg"
        )
    n = sum(t["held"] for t in record["trials"])
    lines += [
        f"success   {n}/6 (held: < {m['held_translation_mm']:g} mm and "
        f"< {m['held_rotation_deg']:g} deg)",
        f"mujoco    timestep {m['timestep']:g} s, cone elliptic, condim {_condim(m)}, "
        f"impratio {m['impratio']:g}, noslip_iterations {m['noslip_iterations']}",
    ]
    lines += [f"note      {n_}" for n_ in record["notes"]]
    print("\n".join(lines))


def _condim(mujoco: dict[str, Any]) -> str:
    """The scene's condim: one number, or one per contact when they differ."""
    c = mujoco["condim"]
    return " ".join(str(v) for v in c) + " (per contact)" if isinstance(c, list) else str(c)


def _print(args: argparse.Namespace, record: dict[str, Any]) -> None:
    if args.json:
        json.dump(record, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return
    lines = [f"problem   {record['problem']}", f"status    {record['status']}"]
    if "held" not in record:
        lines.append(f"message   {record.get('message', '')}")
        print("\n".join(lines))
        return
    m = record["mujoco"]
    lines += [
        f"scale     {record['scale']:g} x the commanded squeeze",
        f"gravity   {'on' if record['gravity'] else 'off (the weight is applied at the object)'}",
        f"held      {'yes' if record['held'] else 'NO: the object slips'}",
        f"moved     {record['translation_mm']:.3g} mm, {record['rotation_deg']:.3g} deg "
        f"(held: <= {m['held_translation_mm']:g} mm and <= {m['held_rotation_deg']:g} deg)",
    ]
    if len(record["cases"]) > 1:
        for k, c in enumerate(record["cases"]):
            lines.append(
                f"  case {k}: {'held' if c['held'] else 'slips'}, {c['translation_mm']:.3g} mm, "
                f"{c['rotation_deg']:.3g} deg"
            )
    if "threshold" in record:
        lines.append(f"threshold {record['threshold']:.4f} (smallest scale that holds)")
    hm = record["holding_margin"]
    lines.append(
        f"margin    friction x{hm['friction']:.4g}, load x{hm['load']:.4g} (from the solve)"
        if hm["friction"] is not None and hm["load"] is not None
        else "margin    -"
    )
    lines.append(
        f"mujoco    timestep {m['timestep']:g} s, {m['duration']:g} s, cone elliptic, "
        f"condim {_condim(m)}, impratio {m['impratio']:g}, "
        f"noslip_iterations {m['noslip_iterations']}"
    )
    lines += [f"note      {n}" for n in record["notes"]]
    if not record["held"] and hm["friction"] is not None and hm["friction"] < 1.0 + 1e-6:
        lines.append(
            "hint      the solve has no friction margin (x1): its optimum is on the friction "
            "limit, where the contacts creep from the first instant; give [problem] "
            "friction_safety_factor (1.2 holds the bundled hand problems)"
        )
    print("\n".join(lines))
