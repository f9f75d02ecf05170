"""``grasp hands`` and ``grasp materials``: what the registries hold."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from grasp.errors import ValidationError


def register(sub: Any) -> None:
    """Add the ``hands`` and ``materials`` subcommands."""
    p = sub.add_parser(
        "hands",
        help="list the hands of the registry (fingers, joints, torque limits, sources)",
        description="List the registered hands, or describe one: finger names to use in "
        "problem files, joints in Pinocchio order, default torque limits and their source.",
    )
    p.add_argument("name", nargs="?", help="a hand to describe (default: list all)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--urdf",
        metavar="FILE",
        help="inspect a URDF instead: fingers, tips, pads, limits, couplings, overlapping "
        "links, and a [hand] table to paste into a problem file",
    )
    p.add_argument("--root", metavar="FRAME", help="with --urdf: the frame the hand hangs from")
    p.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="with --urdf: a folder to resolve package:// mesh URIs in (repeatable)",
    )
    p.add_argument("--plot", metavar="OUT.png", help="with --urdf: draw the hand, tips and pads")
    p.set_defaults(func=run_hands)
    m = sub.add_parser(
        "materials",
        help="list the fingertip materials (power laws at the reference size, sources)",
        description="List the registered fingertip materials: the fitted laws a = c N^γ for "
        "each shape at the reference size R = b = 7.6 mm (c printed in mm·N^-γ), "
        "exponent-only records, and where each number comes from.",
    )
    m.add_argument("--json", action="store_true", help="print JSON instead of text")
    m.set_defaults(func=run_materials)


def _hand_record(name: str) -> dict[str, Any]:
    from grasp.hands.registry import hand

    d = hand(name)
    return {
        "name": d.name,
        "source": d.source,
        "fingers": dict(d.fingers),
        "opposing": d.opposing,
        "joints": list(d.joint_names),
        "torque_limit_nm": list(d.torque_limit_nm),
        "torque_limit_source": d.torque_limit_source,
        "default_tip": {"shape": d.tip.shape, "radius_m": d.tip.radius, "length_m": d.tip.length},
        "licence": d.licence,
    }


def _run_inspect(args: argparse.Namespace) -> int:
    """``grasp hands --urdf FILE``: what the URDF offers as a hand."""
    from grasp._validation import figure_path
    from grasp.hands.inspector import inspect_urdf

    if args.plot:  # bad input before the (slow) inspection: exit code 2, nothing computed
        figure_path("--plot", args.plot)
    report = inspect_urdf(args.urdf, root=args.root, package_dirs=args.package_dir)
    if args.plot:
        from grasp.hands.plotting import plot_inspection

        plot_inspection(report, args.plot)
    record = report.to_dict()
    if args.json:
        json.dump(record, sys.stdout, indent=2)
        print()
        return 0
    print(f"{args.urdf}" + (f", below {report.root}" if report.root else ""))
    print(f"  base frame: {report.base_frame}; {len(report.joints)} joints")
    for f in report.fingers:
        off = ", ".join(f"{x * 1e3:.1f}" for x in f.tip_offset)
        pole = ", ".join(f"{x:.2f}" for x in f.tip_pole)
        print(
            f"  finger {f.name!r}: tip frame {f.tip_frame}, {len(f.joints)} joints; tip "
            f"R = {f.tip_radius * 1e3:.1f} mm at ({off}) mm, pad ({pole}) [{f.geometry}]"
        )
    for j in record["joints"]:
        print(f"  joint {j['name']}: [{j['lower']:.4g}, {j['upper']:.4g}], effort {j['effort']:g}")
    for m in report.mimic:
        print(f"  coupling: {m[0]} = {m[2]:g} * {m[1]} + {m[3]:g}")
    for a, b, d in report.excluded_pairs:
        print(f"  excluded: {a} and {b} overlap by {-d * 1e3:.2f} mm at the pre-shape")
    hold = ", ".join(f"{x * 1e3:.1f}" for x in report.hold_point)
    print(f"  suggested base pose: the object's centre at ({hold}) mm in the base frame")
    if report.object_radius is not None:
        print(
            f"  suggested object: a sphere of radius {report.object_radius * 1e3:g} mm "
            "fits the pre-shape"
        )
    for note in report.notes:
        print(f"  note: {note}")
    if args.plot:
        print(f"  figure: {args.plot}")
    print("\n# paste into a problem file in this folder (add [fingertip], [object]):")
    print(report.hand_toml(), end="")
    return 0


def run_hands(args: argparse.Namespace) -> int:
    """Print the hands."""
    from grasp.hands.registry import hands

    if args.urdf:
        if args.name:
            raise ValidationError("name", args.name, "no hand name with --urdf (one or the other)")
        return _run_inspect(args)
    for option, value in (
        ("--root", args.root),
        ("--package-dir", args.package_dir),
        ("--plot", args.plot),
    ):
        if value:
            raise ValidationError(option, value, "--urdf FILE too (it applies to a URDF only)")

    names = [args.name] if args.name else list(hands())
    records = [_hand_record(n) for n in names]
    if args.json:
        json.dump(records if not args.name else records[0], sys.stdout, indent=2)
        print()
        return 0
    for r in records:
        limits = sorted(set(r["torque_limit_nm"]))
        lim = f"{limits[0]:g}" if len(limits) == 1 else f"{limits[0]:g}..{limits[-1]:g}"
        print(
            f"{r['name']}: {len(r['joints'])} joints, fingers {', '.join(r['fingers'])}"
            f"{' (opposing: ' + r['opposing'] + ')' if r['opposing'] else ''}; "
            f"torque limit {lim} per joint; {r['source']}"
        )
        if args.name:
            print(f"  torque limits: {r['torque_limit_source']}")
            print(f"  joints (Pinocchio order): {', '.join(r['joints'])}")
            tip = r["default_tip"]
            print(f"  default tip: {tip['shape']}, R = {tip['radius_m'] * 1e3:g} mm")
            for finger, frame in r["fingers"].items():
                print(f"  finger {finger!r}: tip frame {frame}")
    return 0


def run_materials(args: argparse.Namespace) -> int:
    """Print the materials."""
    from grasp.contact.materials import materials

    records = []
    for m in materials():
        rec: dict[str, Any] = {"name": m.name, "source": m.source}
        for shape in ("hemisphere", "hemicylinder"):
            law = getattr(m, shape)
            gamma = getattr(m, f"gamma_{shape}")
            rec[shape] = (
                None if gamma is None else {"c_m": None if law is None else law.c, "gamma": gamma}
            )
        records.append(rec)
    if args.json:
        json.dump(records, sys.stdout, indent=2)
        print()
        return 0
    print(
        f"{'material':20s} {'hemisphere c [mm·N^-γ]':>23s} {'γ_sph':>7s} "
        f"{'hemicylinder c':>15s} {'γ_cy':>7s}  source"
    )
    for r in records:
        cells = []
        for shape in ("hemisphere", "hemicylinder"):
            v = r[shape]
            c = "-" if v is None or v["c_m"] is None else f"{v['c_m'] * 1e3:.4f}"
            g = "-" if v is None else f"{v['gamma']:.4f}"
            cells += [c, g]
        print(
            f"{r['name'][:20]:20s} {cells[0]:>23s} {cells[1]:>7s} {cells[2]:>15s} "
            f"{cells[3]:>7s}  {r['source'][:60]}"
        )
    print("c at the reference size R = b = 7.6 mm; other sizes scale as in docs/theory.md")
    return 0
