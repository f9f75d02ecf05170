"""Six-direction hold rate of synthesised grasps (issue 26; needs ``grasp[sim]``).

    python benchmarks/synthesis_hold.py [--json FILE] [--starts 8] [--n 8]
                                        [--objects sphere,cylinder,box]
                                        [--hands allegro3,allegro4] [--loads weight,six]
                                        [--no-closure] [--no-six-axis]
                                        [--edge-clearance M] [--trifinger]

For each object of the benchmark object set (:data:`benchmarks.synthesis.OBJECTS`) and
Allegro hand case, :func:`grasp.synthesis.synthesize_tables` is run under a load set, and
every returned grasp goes through the six-direction protocol of ``grasp simulate
--protocol six-axis`` (:func:`grasp.sim.protocol.six_axis`: one grip solved for a force
``m · 10 m/s²`` along each of ±x, ±y, ±z, then six MuJoCo trials without gravity).

``--trifinger`` adds TriFinger on the bundled ``trifinger-cube`` object (65 mm, 94 g cube,
0.36 N·m joints; the file's placement left out) under the same load sets, the weight
being the file's own load.

Load sets the search optimises for:

- ``weight``: the object's weight alone (the benchmark's first load of path (j));
- ``six``: the protocol's own six load cases (``m · 10 m/s²`` along ±x, ±y, ±z, no gravity),
  i.e. the grasp is chosen for the disturbances it is then tested against.

The protocol replaces the problem's load by its own (the extra wrench of load case 0 plus
each disturbance), so for ``six`` the problem handed to it has a zero extra wrench.
The synthesis keeps only grasps in force closure unless ``--no-closure`` (the
weight-only optimum is then often a cradle), and only grasps whose contacts hold each
of the six protocol loads within the force bounds and torque limits unless
``--no-six-axis`` (:func:`grasp.synthesis.core.resists_six_directions`). Per grasp:
trials held of 6 and whether a contact's patch reaches past an edge of the object (the
solution's edge warning); per case and overall: the rate (held trials / trials) and the
grasps with such an edge contact.
Nothing is asserted; ``tests/synthesis/test_hold.py`` asserts one case.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from synthesis import HANDS, OBJECTS, TIP  # noqa: E402

from grasp._tomlfile import tomllib  # noqa: E402
from grasp.grasping.build import build_problem  # noqa: E402
from grasp.grasping.problem_file import parse_problem  # noqa: E402
from grasp.sim.protocol import DISTURBANCE_ACCELERATION, six_axis  # noqa: E402
from grasp.synthesis import inputs, synthesize_tables  # noqa: E402

LOADS = ("weight", "six")


def six_direction_wrenches(mass: float) -> list[list[float]]:
    """The protocol's six disturbance wrenches [N] as load cases (world, about the origin)."""
    out = []
    for k in range(6):
        w = [0.0] * 6
        w[k // 2] = (1.0 if k % 2 == 0 else -1.0) * mass * DISTURBANCE_ACCELERATION
        out.append(w)
    return out


def load_table(obj, load: str) -> dict:
    """A ``[load]`` table for a load set of :data:`LOADS`."""
    if load == "weight":
        return {"gravity": [0.0, 0.0, -9.81]}
    if load == "six":
        return {"gravity": [0.0, 0.0, 0.0], "wrenches": six_direction_wrenches(obj.mass)}
    raise ValueError(f"load {load!r}: expected one of {LOADS}")


def trifinger_tables(load: str) -> dict:
    """``problems/trifinger-cube.toml`` without its placement, under a load set of :data:`LOADS`."""
    from grasp import resources

    t = tomllib.loads(resources.problem_path("trifinger-cube").read_text(encoding="utf-8"))
    t["hand"].pop("q", None)
    t["hand"].pop("position", None)
    if load == "six":
        t["load"] = {
            "gravity": [0.0, 0.0, 0.0],
            "wrenches": six_direction_wrenches(t["object"]["mass"]),
        }
    elif load != "weight":
        raise ValueError(f"load {load!r}: expected one of {LOADS}")
    return t


def case_tables(hand: str, obj, load: str) -> dict:
    if hand == "trifinger":
        return trifinger_tables(load)
    name, fingers, radius, _ = HANDS[hand]
    tip = dict(TIP, radius=radius)
    return inputs.tables_from_arguments(name, obj, fingers, load_table(obj, load), tip, radius)


def hold(grasp) -> dict:
    """Six-direction protocol on one synthesised grasp; a JSON-ready record."""
    spec = parse_problem(tomllib.loads(grasp.to_toml()))
    problem = build_problem(spec)
    problem = dataclasses.replace(problem, wrench=np.zeros(6))  # the protocol's load only
    r = six_axis(spec.object, problem)
    return {
        "rank": grasp.rank,
        "objective": grasp.objective,
        "local_optimum": grasp.optimality.local_optimum,
        "success_rate": r.success_rate,
        "held": r.held,
        # a contact whose patch reaches past an edge of the object (the solution's warning)
        "edge_contact": any("edge of the object" in w for w in grasp.solution.warnings),
        "grip": {k: r.grip[k] for k in ("status", "scale", "normal_forces")},
        "unsolved": [u["direction"] for u in r.grip.get("unsolved", [])],
        "unsolved_messages": [u["message"] for u in r.grip.get("unsolved", [])],
        "trials": [
            {k: t[k] for k in ("direction", "held", "translation_mm", "rotation_deg")}
            for t in r.trials
        ],
    }


def run_case(
    obj_name: str,
    hand: str,
    load: str,
    starts: int,
    n: int,
    closure: bool = True,
    six_axis_check: bool = True,
    edge_clearance: float | None = None,
) -> dict:
    obj = OBJECTS.get(obj_name)
    t0 = time.perf_counter()
    tables = case_tables(hand, obj, load)
    extra = {} if edge_clearance is None else {"edge_clearance": edge_clearance}
    gs = synthesize_tables(
        tables,
        n_grasps=n,
        starts=starts,
        require_closure=closure,
        require_six_axis=six_axis_check,
        **extra,
    )
    t1 = time.perf_counter()
    grasps = [hold(g) for g in gs]
    trials = 6 * len(grasps)
    held = sum(round(6 * g["success_rate"]) for g in grasps)
    return {
        "object": obj_name,
        "hand": hand,
        "load": load,
        "require_closure": closure,
        "require_six_axis": six_axis_check,
        "grasps": len(grasps),
        "held_trials": held,
        "trials": trials,
        "success_rate": held / trials if trials else None,
        "edge_grasps": sum(g["edge_contact"] for g in grasps),
        "synthesis_s": t1 - t0,
        "simulate_s": time.perf_counter() - t1,
        "outcomes": gs.outcomes,
        "per_grasp": grasps,
    }


def _line(r: dict) -> str:
    rate = "-" if r["success_rate"] is None else f"{100 * r['success_rate']:.1f} %"
    per = " ".join(f"{round(6 * g['success_rate'])}" for g in r["per_grasp"])
    return (
        f"{r['object']:8s} {r['hand']:8s} {r['load']:6s} grasps {r['grasps']:2d} "
        f"held {r['held_trials']:3d}/{r['trials']:3d} = {rate:7s} per grasp [{per}] "
        f"edge {r['edge_grasps']} "
        f"({r['synthesis_s']:.0f} s + {r['simulate_s']:.0f} s)"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None, help="write the records to this file")
    ap.add_argument("--starts", type=int, default=8, help="starts per synthesis (default 8)")
    ap.add_argument("--n", type=int, default=8, help="most grasps per synthesis (default 8)")
    ap.add_argument("--objects", default=",".join(OBJECTS))
    ap.add_argument("--hands", default="allegro3,allegro4")
    ap.add_argument("--loads", default=",".join(LOADS))
    ap.add_argument(
        "--no-closure", action="store_true", help="keep grasps not in force closure too"
    )
    ap.add_argument(
        "--no-six-axis",
        action="store_true",
        help="keep grasps whose contacts cannot resist a protocol direction too",
    )
    ap.add_argument(
        "--trifinger",
        action="store_true",
        help="also TriFinger on the bundled trifinger-cube object",
    )
    ap.add_argument(
        "--edge-clearance",
        type=float,
        default=None,
        metavar="M",
        help="synthesize's edge_clearance [m] (default: its own, R/2; 0: off)",
    )
    args = ap.parse_args(argv)
    rows = []
    for load in args.loads.split(","):
        pairs = [(o, h) for o in args.objects.split(",") for h in args.hands.split(",") if o and h]
        if args.trifinger:
            pairs.append(("trifinger-cube", "trifinger"))
        for obj_name, hand in pairs:
            r = run_case(
                obj_name,
                hand,
                load,
                args.starts,
                args.n,
                not args.no_closure,
                not args.no_six_axis,
                args.edge_clearance,
            )
            rows.append(r)
            print(_line(r), flush=True)
            if args.json:
                args.json.write_text(json.dumps({"cases": rows}, indent=2) + "\n")
    for load in args.loads.split(","):
        sel = [r for r in rows if r["load"] == load]
        h, t = sum(r["held_trials"] for r in sel), sum(r["trials"] for r in sel)
        e, g = sum(r["edge_grasps"] for r in sel), sum(r["grasps"] for r in sel)
        print(
            f"load {load}: held {h}/{t} trials = {100 * h / t if t else 0:.1f} %, "
            f"{e} of {g} grasps with an edge contact"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
