"""``grasp synthesize PROBLEM.toml --n 16 --out DIR``: choose grasps (docs/synthesis.md).

PROBLEM is a problem file whose ``[hand]`` gives ``name`` and ``fingers`` but no ``q``,
``position`` or ``rpy`` (the synthesis chooses them). The starts run in chunks of
:data:`CHUNK` (:func:`grasp.synthesis.synthesize_tables` on each); after each chunk the
best distinct grasps so far are written to DIR as ``grasp-00.toml``, ``grasp-01.toml``, …
(each a problem file that ``grasp solve`` reproduces) with ``summary.json`` (schema:
``grasp schema synthesis``). A rerun with the same file and options skips the chunks that
``summary.json`` lists as done. At the end a gallery of the best grasps (``gallery.png``)
and, with ``--view``, a 3D HTML view of the best (``grasp-00.html``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from grasp.errors import ProblemFileError

#: Starts per chunk (what an interruption can lose).
CHUNK = 8
#: Grasps drawn in the gallery.
GALLERY = 4
#: Version of ``summary.json``'s layout.
SUMMARY_VERSION = 1


def register(sub: Any) -> None:
    """Add the ``synthesize`` subcommand."""
    p = sub.add_parser(
        "synthesize",
        help="choose grasps that need the least grip force (soft contacts)",
        description=(
            "Search hand poses and joint configurations around the object for the grasps "
            "that need the least total normal force under the file's loads, with the exact "
            "soft-contact model; write one problem file per grasp, summary.json and a "
            "gallery. Exit code 0 with at least one grasp, 1 with none (the reasons are "
            "printed), 2 on bad input."
        ),
        epilog="The problem file gives [hand] name and fingers, no q, position or rpy.",
    )
    p.add_argument("file", type=Path, help="problem file (TOML) without contacts or q")
    p.add_argument("--n", type=int, default=16, metavar="N", help="most grasps (default 16)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--starts", type=int, default=None, metavar="S", help="starts (default max(2N, 8))"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the starts (default 0)")
    p.add_argument(
        "--max-iter", type=int, default=60, metavar="M", help="search iterations (default 60)"
    )
    p.add_argument("--view", action="store_true", help="also write grasp-00.html (3D view)")
    p.add_argument("--no-gallery", action="store_true", help="do not draw gallery.png")
    p.add_argument("--json", action="store_true", help="print summary.json and nothing else")
    p.set_defaults(func=run)


def _read(path: Path) -> tuple[dict[str, Any], Any, str]:
    from grasp import _tomlfile
    from grasp.synthesis.inputs import check_tables

    text = path.read_text(encoding="utf-8") if path.is_file() else ""
    tables, spec = _tomlfile.read(path, lambda data, _p: (dict(data), check_tables(data)))
    return tables, spec, text


def _distance(a: dict[str, Any], b: dict[str, Any]) -> float:
    """The pose/joint distance of :func:`grasp.synthesis.core._distance` on two records."""
    import numpy as np

    from grasp.geometry import rpy_to_matrix
    from grasp.synthesis import DISTINCT_ANGLE, DISTINCT_JOINT, DISTINCT_POSITION

    dp = np.linalg.norm(np.subtract(a["base_position"], b["base_position"])) / DISTINCT_POSITION
    R = rpy_to_matrix(a["base_rpy"]).T @ rpy_to_matrix(b["base_rpy"])
    ang = float(np.arccos(np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0))) / DISTINCT_ANGLE
    dq = float(np.max(np.abs(np.subtract(a["q"], b["q"])))) / DISTINCT_JOINT
    return max(float(dp), ang, dq)


def _merge(old: list[dict], new: list[dict], n: int) -> list[dict]:
    kept: list[dict] = []
    for g in sorted(old + new, key=lambda r: r["objective"]):
        if len(kept) < n and all(_distance(g, k) >= 1.0 for k in kept):
            kept.append(g)
    return kept


def _write_grasps(out: Path, tables: dict, spec: Any, grasps: list[dict]) -> None:
    """One problem file per kept grasp, by rank (stale files removed)."""
    from grasp.synthesis.inputs import dump_toml, grasp_tables

    for old in out.glob("grasp-*.toml"):
        old.unlink()
    for rank, g in enumerate(grasps):
        g["rank"] = rank
        g["file"] = f"grasp-{rank:02d}.toml"
        t = grasp_tables(tables, g["q"], g["base_position"], g["base_rpy"], f"{spec.name}-{rank}")
        header = (
            f"Synthesised grasp {rank} of {spec.name}: sum of normal forces "
            f"{g['objective']:.6g} N (grasp synthesize)."
        )
        (out / g["file"]).write_text(dump_toml(t, header), encoding="utf-8")


def _add(total: dict, outcomes: dict) -> None:
    for klass, counts in outcomes.items():
        mine = total.setdefault(klass, {})
        for what, k in counts.items():
            mine[what] = mine.get(what, 0) + int(k)


def run(args: argparse.Namespace) -> int:
    """Synthesise in chunks, writing as it goes; print the summary."""
    from grasp import _validation as check
    from grasp._version import __version__
    from grasp.grasping.build import mounted_hand
    from grasp.synthesis import synthesize_tables
    from grasp.synthesis.starts import make_starts

    n = int(check.positive("--n", args.n))
    if args.out.exists() and not args.out.is_dir():
        raise ProblemFileError("is not a folder (--out)", path=args.out)
    tables, spec, text = _read(args.file)
    n_starts = args.starts if args.starts is not None else max(2 * n, 8)
    check.positive("--starts", n_starts)
    args.out.mkdir(parents=True, exist_ok=True)
    options = {"n": n, "starts": n_starts, "seed": args.seed, "max_iter": args.max_iter}
    key = hashlib.sha256((text + json.dumps(options, sort_keys=True)).encode()).hexdigest()
    path = args.out / "summary.json"
    summary = _resume(path, key) or {
        "schema_version": SUMMARY_VERSION,
        "grasp_version": __version__,
        "problem": str(args.file),
        "input_sha256": key,
        "options": options,
        "chunks": -(-n_starts // CHUNK),
        "chunks_done": [],
        "complete": False,
        "seconds": 0.0,
        "outcomes": {},
        "grasps": [],
    }
    hand = mounted_hand(spec)
    starts = make_starts(hand, spec.object, n_starts, spec.gravity, args.seed)
    todo = [c for c in range(summary["chunks"]) if c not in summary["chunks_done"]]
    bar = _bar(len(todo), quiet=args.json)
    for c in todo:
        chunk = starts[c * CHUNK : (c + 1) * CHUNK]
        gs = synthesize_tables(tables, n_grasps=n, starts=chunk, max_iter=args.max_iter)
        summary["grasps"] = _merge(summary["grasps"], [g.to_dict() for g in gs], n)
        _add(summary["outcomes"], gs.outcomes)
        summary["chunks_done"].append(c)
        summary["seconds"] += gs.seconds
        summary["complete"] = len(summary["chunks_done"]) == summary["chunks"]
        _write_grasps(args.out, tables, spec, summary["grasps"])
        _dump(path, summary)  # after the grasp files: what it lists exists
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    written = _figures(args, tables, spec, summary["grasps"])
    _report(args, summary, written)
    return 0 if summary["grasps"] else 1


def _resume(path: Path, key: str) -> dict | None:
    """The summary of an interrupted run with the same input and options, else None."""
    if not path.is_file():
        return None
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = isinstance(old, dict) and old.get("input_sha256") == key
    return old if ok and old.get("schema_version") == SUMMARY_VERSION else None


def _dump(path: Path, summary: dict) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)


def _bar(total: int, quiet: bool):
    """A tqdm bar over the chunks on a terminal, else None."""
    if quiet or total <= 1 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="chunk", desc="synthesize", file=sys.stderr)


def _scene(tables: dict, spec: Any, g: dict):
    """The 3D scene of one written grasp (its own problem file, solved again)."""
    from grasp import viz
    from grasp.grasping.build import build_problem, mounted_hand
    from grasp.grasping.problem_file import parse_problem
    from grasp.hands.registry import load_models
    from grasp.solvers import solve
    from grasp.synthesis.inputs import grasp_tables

    t = grasp_tables(tables, g["q"], g["base_position"], g["base_rpy"], spec.name)
    s = parse_problem(t)
    sol = solve(build_problem(s))
    base = {"position": g["base_position"], "rpy": g["base_rpy"]}
    model, _collision, visual = load_models(s.hand.name)
    # a built-in hand (parallel gripper) has no visual meshes: its tips only
    meshes = viz.hand_meshes(model, visual, g["q"], base) if visual is not None else ()
    tips = viz.hand_tip_views(mounted_hand(s), g["q"], base)
    title = f"grasp {g['rank']}: {g['objective']:.4g} N"
    return viz.scene_from_dict(sol.to_dict(), s.object, meshes, title=title, tips=tips)


def _figures(args: argparse.Namespace, tables: dict, spec: Any, grasps: list[dict]) -> list[str]:
    """``gallery.png`` (the best grasps side by side) and, with ``--view``, the HTML view."""
    written = []
    if not grasps:
        return written
    if not args.no_gallery:
        from matplotlib.figure import Figure

        from grasp import viz

        shown = grasps[:GALLERY]
        fig = Figure(figsize=(4.6 * len(shown), 4.4))
        for i, g in enumerate(shown):
            ax = fig.add_subplot(1, len(shown), i + 1, projection="3d")
            scene = _scene(tables, spec, g)
            viz.draw(scene, ax)
            ax.set_title(f"{scene.title}\n{g['start_class']}", fontsize=9)  # short: side by side
        fig.savefig(args.out / "gallery.png", dpi=110, bbox_inches="tight")
        written.append(str(args.out / "gallery.png"))
    if args.view:
        from grasp import viz

        viz.write_html(_scene(tables, spec, grasps[0]), args.out / "grasp-00.html")
        written.append(str(args.out / "grasp-00.html"))
    return written


def _report(args: argparse.Namespace, summary: dict, written: list[str]) -> None:
    if args.json:
        json.dump(summary, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return
    lines = [
        f"problem   {summary['problem']}",
        f"grasps    {len(summary['grasps'])} distinct, verified ({summary['seconds']:.1f} s)",
    ]
    for g in summary["grasps"]:
        opt = g["optimality"]
        lines.append(
            f"  {g['file']}  sum f_z {g['objective']:.6g} N  {g['start_class']}"
            f"  local optimum {'yes' if opt['local_optimum'] else 'not certified'}"
        )
    for klass, counts in summary["outcomes"].items():
        parts = ", ".join(f"{k} {what}" for what, k in counts.items() if k)
        lines.append(f"starts    {klass}: {parts}")
    lines += [f"wrote     {w}" for w in [str(args.out / "summary.json"), *written]]
    print("\n".join(lines))
