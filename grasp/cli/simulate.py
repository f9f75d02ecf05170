"""``grasp simulate FILE``: solve a problem file, then check the answer in MuJoCo."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from grasp.errors import ProblemFileError, ValidationError


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="solve a problem file and check in MuJoCo that the forces hold the object",
        description=(
            "Solve the problem, build a MuJoCo scene of the object and the fingertips "
            "(pinches and tripods: fingertips on slide joints pushed with the solved normal "
            "forces; hands: the hand with feed-forward joint torques and a weak PD about the "
            "solved q), apply the load for about 2 s and report whether the object is held. "
            "Needs the sim extra: pip install 'grasp[sim]'. Exit code 0 when held, 1 when it "
            "slips or the problem has no optimal answer, 2 on bad input."
        ),
        epilog="Units: translation in mm, rotation in degrees. A min_normal_force optimum "
        "holds at --scale 1 and slips just below: add [problem] friction_safety_factor "
        "for margin.",
    )
    p.add_argument("file", type=Path, help="problem file (TOML)")
    p.add_argument(
        "--scale",
        type=float,
        default=1.0,
        metavar="S",
        help="factor on the solved normal forces (and joint torques); default 1",
    )
    p.add_argument(
        "--threshold",
        action="store_true",
        help="also bisect the smallest scale that holds (between 0.8 and 1.25)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    p.add_argument("--save-xml", type=Path, metavar="OUT.xml", help="write the MJCF scene")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve, simulate, report."""
    from grasp import _validation as check
    from grasp.sim import SimOptions, build_scene, require_mujoco, simulate, threshold

    require_mujoco()  # a clear message before any solving when the extra is missing
    scale = check.positive("--scale", args.scale)
    if args.save_xml is not None and not args.save_xml.parent.exists():
        raise ProblemFileError("the output folder does not exist", path=args.save_xml)
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.solvers import solve

    spec = read_problem_file(args.file)
    solution = solve(build_problem(spec))
    record: dict[str, Any] = {"problem": spec.name, "status": solution.status}
    if not solution.found:
        record["message"] = solution.message
        _print(args, record)
        return 1
    options = SimOptions()
    if args.save_xml is not None:
        args.save_xml.write_text(
            build_scene(spec.object, solution, scale=scale, options=options), encoding="utf-8"
        )
    result = simulate(spec.object, solution, scale=scale, options=options)
    record.update(result.to_dict())
    record["holding_margin"] = solution.to_dict()["holding_margin"]
    if args.threshold:
        try:
            record["threshold"] = threshold(spec.object, solution, options=options)
        except ValidationError as exn:  # the bracket's ends, in the command line's words
            end = "slips even at" if exn.name == "high" else "holds already at"
            raise ValidationError(
                "--threshold",
                exn.value,
                "a grasp that slips at 0.8 times the solved forces and holds at 1.25 times",
                detail=f"the grasp {end} {exn.value:g} times the solved forces, so the "
                "threshold is outside the range --threshold searches; try --scale",
            ) from exn
    _print(args, record)
    if args.save_xml is not None:
        print(f"wrote {args.save_xml}", file=sys.stderr if args.json else sys.stdout)
    return 0 if result.held else 1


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
        f"scale     {record['scale']:g} x the solved normal forces",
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
        f"condim 4, impratio {m['impratio']:g}, noslip_iterations {m['noslip_iterations']}"
    )
    lines += [f"note      {n}" for n in record["notes"]]
    print("\n".join(lines))
