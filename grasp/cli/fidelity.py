"""``grasp fidelity``: the soft-contact model against an independent engine (Drake or MuJoCo)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

HELP = "check the soft-contact model against Drake's hydroelastic contact (or MuJoCo)"


def register(sub: Any) -> None:
    """Add the ``fidelity`` subcommand."""
    from grasp.sim.fidelity import DEFAULT_FORCES

    p = sub.add_parser(
        "fidelity",
        help=HELP,
        description=(
            "Press a compliant hemisphere tip on a rigid plate at several normal forces and "
            "compare the engine with the library: the patch radius against the force, fitted "
            "by the library's own fitter (Drake's linear pressure field predicts gamma = 1/4), "
            "the torsional friction at a slow steady spin against the library's torsion limit "
            "with the paraboloid pressure of that field (8/15 mu a N), and a pinch of a "
            "weighted, twisted box squeezed with the library's optimum and 0.9 of it. "
            "Drake (hydroelastic contact, SAP) needs pip install 'grasp[drake]'; MuJoCo "
            "(constant torsion per contact: condim 4) needs 'grasp[sim]'. Exit code 0 when "
            "every check agrees within its tolerance, 1 when one does not (the report is "
            "printed either way), 2 on bad input or a missing engine. The library's "
            "ellipsoidal limit surface lies outside the exact one for a mixed force and "
            "twist, so with the default twisted load its optimum slips in Drake, which holds "
            "from about 1.016 of it as the exact surface predicts; that shortfall is "
            "checked, and the pinch solved inside the exact surface (friction safety factor "
            "1/0.9436) must hold and slip at 0.9 of it. --twist 0 loads the weight alone."
        ),
        epilog="Units: SI (N, m, Pa, kg, N·m); the table prints mm and mN·m. "
        "See docs/fidelity.md for the measured tables and what each engine can show.",
    )
    p.add_argument(
        "--engine",
        choices=("drake", "mujoco"),
        default="drake",
        help="drake: hydroelastic contact (the patch grows); mujoco: a constant torsion "
        "coefficient (default drake)",
    )
    p.add_argument(
        "--forces",
        type=float,
        nargs="+",
        default=list(DEFAULT_FORCES),
        metavar="N",
        help="normal forces of the press [N], at least 3 (default 0.5 1 2 5 10 20)",
    )
    p.add_argument("--radius", type=float, default=7.6e-3, help="tip radius [m] (0.0076)")
    p.add_argument("--modulus", type=float, default=1.0e6, help="hydroelastic modulus [Pa] (1e6)")
    p.add_argument(
        "--resolution",
        type=float,
        default=None,
        help="Drake's mesh resolution hint of the tip [m] (0.0005); --engine drake only",
    )
    p.add_argument("--friction", type=float, default=1.0, help="friction coefficient mu (1)")
    p.add_argument("--mass", type=float, default=0.1, help="mass of the pinched box [kg] (0.1)")
    p.add_argument(
        "--twist",
        type=float,
        default=3e-4,
        help="twist on the box about the pinch axis [N·m] (0.0003)",
    )
    p.add_argument(
        "--no-threshold",
        action="store_true",
        help="skip bisecting Drake's hold threshold (up to 7 pinches fewer)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the engine, print the report, return 0 when every check agrees."""
    from grasp.errors import ValidationError
    from grasp.sim.drake import DrakeOptions
    from grasp.sim.fidelity import PinchLoad, run_fidelity

    if args.engine == "mujoco" and args.resolution is not None:
        raise ValidationError(
            "--resolution",
            args.resolution,
            "no --resolution with --engine mujoco",
            detail="it is Drake's mesh resolution hint of the tip; MuJoCo's tip is an "
            "analytic sphere",
        )
    resolution = 5e-4 if args.resolution is None else args.resolution
    if args.engine == "drake":
        from grasp.sim.drake import require_drake

        require_drake()
    else:
        from grasp.sim.simulate import require_mujoco

        require_mujoco()
    options = DrakeOptions(
        radius=args.radius,
        modulus=args.modulus,
        resolution=resolution,
        friction=args.friction,
    )
    load = PinchLoad(mass=args.mass, twist=args.twist)
    report = run_fidelity(
        args.engine,
        forces=args.forces,
        options=options,
        load=load,
        threshold=not args.no_threshold,
    )
    record = report.to_dict()
    if args.json:
        json.dump(record, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(_table(record))
    return 0 if record["agrees"] else 1


def _table(r: dict[str, Any]) -> str:
    lines = [
        f"engine    {r['engine']}",
        f"patch     a = c N^gamma: gamma {r['gamma']:.4f} (engine's theory "
        f"{r['gamma_theory']:g}), c {1e3 * r['c']:.4g} mm N^-gamma",
        "  force N   radius mm   theory mm   torsion mN·m   library mN·m   ratio"
        + ("   field mN·m" if "field" in r["torsion"][0] else ""),
    ]
    for p, t in zip(r["patch"], r["torsion"], strict=True):
        lines.append(
            f"  {p['force']:7.3g}   {1e3 * p['radius']:9.4f}   {1e3 * p['theory']:9.4f}   "
            f"{1e3 * t['torsion']:12.5g}   {1e3 * t['library']:12.5g}   {t['ratio']:.4f}"
            + (f"   {1e3 * t['field']:10.5g}" if "field" in t else "")
        )
    pinch = r["pinch"]
    lines.append(
        f"pinch     {1e3 * pinch['mass']:g} g box, twist {1e3 * pinch['twist']:g} mN·m: "
        f"library optimum N = {pinch['normal_force']:.4g} N per tip"
    )
    for run in pinch["runs"]:
        lines.append(
            f"  x{run['scale']:<7.5g} {'held ' if run['held'] else 'slips'}  "
            f"{run['translation_mm']:.3g} mm, {run['rotation_deg']:.3g} deg"
        )
    if pinch.get("threshold") is not None:
        lines.append(
            f"  holds from x{pinch['threshold']:.4f} in {r['engine']}; the exact disk limit "
            f"surface predicts x{pinch['exact_scale']:.4f} (the ellipsoid: x1)"
        )
    inner = pinch.get("inner")
    if inner is not None:
        lines.append(
            f"  solved inside the exact surface (friction_safety_factor "
            f"{inner['friction_safety_factor']:.4f}): N = {inner['normal_force']:.4g} N per tip"
        )
        for run in inner["runs"]:
            lines.append(
                f"  x{run['scale']:<7.5g} {'held ' if run['held'] else 'slips'}  "
                f"{run['translation_mm']:.3g} mm, {run['rotation_deg']:.3g} deg"
            )
    checks = ", ".join(f"{k} {'ok' if v else 'DISAGREES'}" for k, v in r["checks"].items())
    lines.append(f"checks    {checks}")
    lines += [f"note      {n}" for n in r["notes"]]
    return "\n".join(lines)
