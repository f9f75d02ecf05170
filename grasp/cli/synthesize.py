"""``grasp synthesize PROBLEM.toml --n 16 --out DIR``: choose grasps (docs/synthesis.md).

PROBLEM is a problem file whose ``[hand]`` gives ``name`` and ``fingers`` but no ``q``,
``position`` or ``rpy`` (the synthesis chooses them). The starts run in chunks of
:data:`CHUNK` (:func:`grasp.synthesis.synthesize_tables` on each); after each chunk the
best distinct grasps so far are written to DIR as ``grasp-00.toml``, ``grasp-01.toml``, …
(each a problem file that ``grasp solve`` reproduces) with ``summary.json`` (schema:
``grasp schema synthesis``). A rerun with the same file and options skips the chunks that
``summary.json`` lists as done. At the end a gallery of the best grasps (``gallery.png``)
and, with ``--view``, a 3D HTML view of the best (``grasp-00.html``).

With ``--objects DIR`` the problem file gives the hand, fingers, fingertip and loads, and
every ``DIR/*.toml`` an ``[object]``: each object is one Dask task (a ``LocalCluster`` of
``--workers`` processes, or the scheduler at ``--scheduler``) writing its own resumable
folder ``OUT/<file stem>/``, and ``OUT/dataset.json`` lists them.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from grasp.cli import write_json
from grasp.errors import (
    GraspError,
    MissingDependencyError,
    ProblemFileError,
    UnknownNameError,
)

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
    p.add_argument(
        "file",
        type=Path,
        help="problem file (TOML) without contacts or q, or a bundled one by name",
    )
    p.add_argument("--n", type=int, default=16, metavar="N", help="most grasps (default 16)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--starts", type=int, default=None, metavar="S", help="starts (default max(2N, 8))"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the starts (default 0)")
    p.add_argument(
        "--max-iter", type=int, default=60, metavar="M", help="search iterations (default 60)"
    )
    p.add_argument(
        "--no-closure",
        action="store_true",
        help="also keep grasps not in force closure (e.g. cradles under the weight alone)",
    )
    p.add_argument(
        "--no-six-axis",
        action="store_true",
        help="also keep grasps whose contacts cannot resist a six-axis protocol direction",
    )
    p.add_argument(
        "--edge-clearance",
        type=float,
        default=None,
        metavar="M",
        help="least distance [m] of each contact to an edge of a box or cylinder face or "
        "a mesh's crease (default: half the tip radius; 0: off)",
    )
    p.add_argument("--view", action="store_true", help="also write grasp-00.html (3D view)")
    p.add_argument("--no-gallery", action="store_true", help="do not draw gallery.png")
    p.add_argument("--json", action="store_true", help="print summary.json and nothing else")
    p.add_argument(
        "--objects",
        type=Path,
        default=None,
        metavar="DIR",
        help="synthesise for every object file DIR/*.toml (its [object]) on Dask",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks (or, with --objects, the objects) on this Dask scheduler",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="run the chunks of starts on W processes (default 1; worth it from about 4 "
        "chunks: each process takes seconds to start); with --objects: the LocalCluster's "
        "workers (default 2)",
    )
    p.set_defaults(func=run)


def _read(path: Path) -> tuple[dict[str, Any], Any, str]:
    from grasp import _tomlfile
    from grasp.synthesis.inputs import absolute_mesh_file, check_tables

    def parse(data: Any, _p: Any) -> tuple[dict[str, Any], Any]:
        tables = absolute_mesh_file(data, path.parent)  # a mesh file relative to PROBLEM
        return tables, check_tables(tables)

    text = path.read_text(encoding="utf-8") if path.is_file() else ""
    tables, spec = _tomlfile.read(path, parse)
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
    from grasp.synthesis.inputs import dump_toml, grasp_tables, relative_mesh_file

    tables = relative_mesh_file(tables, out)  # a mesh file relative to each grasp file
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
    from grasp.synthesis.core import check_edge_clearance

    n = int(check.positive("--n", args.n))
    if args.out.exists() and not args.out.is_dir():
        raise ProblemFileError("is not a folder (--out)", path=args.out)
    from grasp.cli.solve import problem_path

    args.file = problem_path(args.file)  # a file, or a bundled problem by name
    tables, spec, text = _read(args.file)
    n_starts = args.starts if args.starts is not None else max(2 * n, 8)
    check.positive("--starts", n_starts)
    options = {
        "n": n,
        "starts": n_starts,
        "seed": args.seed,
        "max_iter": args.max_iter,
        "require_closure": not args.no_closure,
        "require_six_axis": not args.no_six_axis,
        "edge_clearance": check_edge_clearance(args.edge_clearance, "--edge-clearance"),
    }
    if args.objects is not None:
        args.workers = 2 if args.workers is None else args.workers
        check.positive("--workers", args.workers)
        return _run_objects(args, tables, text, options)
    workers = 1 if args.workers is None else int(check.positive("--workers", args.workers))
    ran: dict[str, int] = {}
    try:
        summary = synthesize_folder(
            tables,
            text,
            str(args.file),
            args.out,
            options,
            not args.json,
            ran,
            workers=workers,
            scheduler=args.scheduler,
        )
    except UnknownNameError as exn:  # an unknown finger, found when the hand is built
        raise exn.at(path=args.file) from exn
    written = _figures(args, tables, spec, summary["grasps"])
    _report(args, summary, written, ran["chunks"])
    return 0 if summary["grasps"] else 1


def synthesize_folder(
    tables: dict,
    text: str,
    name: str,
    out: Path,
    options: dict,
    bar: bool = False,
    ran: dict[str, int] | None = None,
    workers: int = 1,
    scheduler: str | None = None,
) -> dict:
    """One problem's synthesis into ``out`` (grasp files, ``summary.json``), resumable.

    ``text`` is what the resume hash covers (with ``options``); ``name`` goes into the
    summary's ``problem``. ``ran``, when given, gets ``"chunks"``: how many chunks this
    call searched (0 when an earlier run had done them all). The chunks run one by one
    here, on ``workers`` spawned processes, or on the Dask scheduler at ``scheduler``;
    each is written as it finishes, and the grasps are merged in chunk order (the same
    answer as one by one). Returns the summary.
    """
    from grasp._version import __version__
    from grasp.grasping.build import mounted_hand
    from grasp.synthesis.inputs import check_tables
    from grasp.synthesis.starts import make_starts

    spec = check_tables(tables)
    n, n_starts = options["n"], options["starts"]
    hand = mounted_hand(spec)  # bad fingers are refused before anything is written
    key = hashlib.sha256((text + json.dumps(options, sort_keys=True)).encode()).hexdigest()
    path = out / "summary.json"
    summary = _resume(path, key) or {
        "schema_version": SUMMARY_VERSION,
        "grasp_version": __version__,
        "problem": name,
        "input_sha256": key,
        "options": options,
        "chunks": -(-n_starts // CHUNK),
        "chunks_done": [],
        "complete": False,
        "seconds": 0.0,
        "outcomes": {},
        "grasps": [],
    }
    starts = make_starts(
        hand, spec.object, n_starts, spec.gravity, options["seed"], spec.hand.fingers
    )
    todo = [c for c in range(summary["chunks"]) if c not in summary["chunks_done"]]
    if ran is not None:
        ran["chunks"] = len(todo)
    jobs = [(tables, starts[c * CHUNK : (c + 1) * CHUNK], n, options) for c in todo]
    if scheduler is not None:
        results = _dask_completed(_chunk_job, jobs, scheduler, 1)
    elif workers > 1 and len(jobs) > 1:
        from grasp._parallel import completed

        results = completed(_chunk_job, jobs, workers)
    else:
        results = ((i, _chunk_job(*job)) for i, job in enumerate(jobs))
    base, got = summary["grasps"], {}
    progress = _bar(len(todo), quiet=not bar)
    for i, (grasps, outcomes, seconds) in results:
        got[todo[i]] = grasps
        # merged in chunk order whatever order they finish in: the serial run's answer
        merged = base
        for c in sorted(got):
            merged = _merge(merged, got[c], n)
        summary["grasps"] = merged
        _add(summary["outcomes"], outcomes)
        summary["chunks_done"] = sorted(summary["chunks_done"] + [todo[i]])
        summary["seconds"] += seconds
        summary["complete"] = len(summary["chunks_done"]) == summary["chunks"]
        out.mkdir(parents=True, exist_ok=True)  # once a chunk is done: a failure leaves none
        _write_grasps(out, tables, spec, summary["grasps"])
        write_json(path, summary)  # after the grasp files: what it lists exists
        if progress is not None:
            progress.update(1)
    if progress is not None:
        progress.close()
    return summary


def _chunk_job(tables: dict, starts: list, n: int, options: dict) -> tuple[list, dict, float]:
    """One chunk of starts (a worker's job): its grasps' records, outcomes and seconds."""
    from grasp.synthesis import synthesize_tables

    gs = synthesize_tables(
        tables,
        n_grasps=n,
        starts=starts,
        max_iter=options["max_iter"],
        require_closure=options.get("require_closure", True),
        require_six_axis=options.get("require_six_axis", True),
        edge_clearance=options.get("edge_clearance"),
    )
    return [g.to_dict() for g in gs], gs.outcomes, gs.seconds


def _object_job(tables: dict, text: str, name: str, out: str, options: dict) -> dict:
    """One object of ``--objects`` (a Dask task): its folder's synthesis, a dataset row."""
    try:
        summary = synthesize_folder(tables, text, name, Path(out), options)
    except GraspError as exn:  # a bad object file is that object's answer, not the run's
        return {"object": name, "folder": Path(out).name, "error": str(exn), "grasps": 0}
    best = summary["grasps"][0]["objective"] if summary["grasps"] else None
    return {
        "object": name,
        "folder": Path(out).name,
        "grasps": len(summary["grasps"]),
        "best_objective": best,
        "complete": summary["complete"],
        "seconds": summary["seconds"],
    }


def _object_tables(base: dict, path: Path) -> tuple[dict, str]:
    """The problem's tables with the ``[object]`` of the file ``path``; the hashed text."""
    from grasp import _tomlfile
    from grasp.synthesis.inputs import absolute_mesh_file

    data = _tomlfile.read(path, lambda d, _p: dict(d))
    if "object" not in data or not isinstance(data["object"], dict):
        raise ProblemFileError("has no [object] table (--objects)", path=path)
    tables = dict(base)
    tables["object"] = absolute_mesh_file(data, path.parent)["object"]
    # the grasps are this object's: named after it, not after the template's own object
    head = dict(base.get("problem", {}))
    template = head.get("name", "synthesis")
    head["name"] = f"{template}-{path.stem}"
    head["description"] = (
        f"The hand, fingertip and loads of {template} on the object of {path.name} "
        "(grasp synthesize --objects)."
    )
    tables["problem"] = head
    return tables, json.dumps(tables, sort_keys=True, default=str)


def _run_objects(args: argparse.Namespace, tables: dict, text: str, options: dict) -> int:
    """``--objects DIR``: every ``*.toml`` object file of DIR, one Dask task each."""
    folder = args.objects
    if not folder.is_dir():
        raise ProblemFileError("is not a folder (--objects)", path=folder)
    files = sorted(folder.glob("*.toml"))
    if not files:
        raise ProblemFileError("has no *.toml object files (--objects)", path=folder)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = []
    for f in files:
        t, obj_text = _object_tables(tables, f)
        jobs.append((t, text + obj_text, f.stem, str(args.out / f.stem), options))
    bar = _bar(len(jobs), quiet=False)
    rows = []
    for _i, row in _dask_completed(_object_job, jobs, args.scheduler, args.workers):
        rows.append(row)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    rows.sort(key=lambda r: r["object"])
    index = {"problem": str(args.file), "options": options, "objects": rows}
    write_json(args.out / "dataset.json", index)
    if args.json:
        json.dump(index, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        for r in rows:
            what = r.get("error") or (
                f"{r['grasps']} {_plural('grasp', r['grasps'])}, best {r['best_objective']:.6g} N"
                if r["grasps"]
                else "no grasp (reasons in its summary.json)"
            )
            print(f"{r['object']:20s} {what}")
        print(f"wrote     {args.out / 'dataset.json'}")
    return 0 if all(r["grasps"] for r in rows) else 1


def _dask_completed(fn, jobs: list, scheduler: str | None, workers: int):
    """``(i, fn(*jobs[i]))`` as they finish on Dask.

    On the cluster at ``scheduler``, else on a LocalCluster of ``workers`` processes.
    """
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exn:  # pragma: no cover - depends on the install
        what = "--scheduler" if scheduler else "--objects DIR"
        raise MissingDependencyError(what, "dask", "dask") from exn
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)
        client = Client(cluster)
    try:
        futures = [client.submit(fn, *job, pure=False) for job in jobs]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            yield index[fut.key], fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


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
        width = 4.6 * len(shown) + 1.2
        fig = Figure(figsize=(width, 4.8))
        fig.subplots_adjust(left=0.0, right=1.0 - 1.3 / width, top=0.84, bottom=0.0, wspace=0.05)
        for i, g in enumerate(shown):
            ax = fig.add_subplot(1, len(shown), i + 1, projection="3d")
            scene = _scene(tables, spec, g)
            viz.draw(scene, ax, colorbar=False)
            # short (side by side), at the figure's top edge, clear of the top axis label
            ax.set_title("")
            box = ax.get_position()
            head = f"{scene.title}\n{g['start_class']}"
            fig.text(0.5 * (box.x0 + box.x1), 0.99, head, ha="center", va="top", fontsize=9)
        # one bar for every panel, in its own strip at the right
        viz.utilisation_colorbar(fig, cax=fig.add_axes((1.0 - 0.7 / width, 0.2, 0.12 / width, 0.6)))
        fig.savefig(args.out / "gallery.png", dpi=110, bbox_inches="tight")
        written.append(str(args.out / "gallery.png"))
    if args.view:
        from grasp import viz

        viz.write_html(_scene(tables, spec, grasps[0]), args.out / "grasp-00.html")
        written.append(str(args.out / "grasp-00.html"))
    return written


def _plural(what: str, k: int) -> str:
    """``"2 grasps"``, ``"1 grasp"``; reasons ("torque limits", "unused") stay as they are."""
    return f"{what}s" if k != 1 and what in ("grasp", "duplicate") else what


def _report(args: argparse.Namespace, summary: dict, written: list[str], ran: int) -> None:
    if args.json:
        json.dump(summary, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return
    done = summary["chunks"] - ran  # chunks an earlier, interrupted or equal run had done
    when = (
        "all resumed from an earlier run's summary.json"
        if not ran
        else f"{done} of {summary['chunks']} chunks resumed"
        if done
        else "this run"
    )
    lines = [
        f"problem   {summary['problem']}",
        f"grasps    {len(summary['grasps'])} distinct, verified "
        f"({summary['seconds']:.1f} s of search, {when})",
    ]
    for g in summary["grasps"]:
        opt = g["optimality"]
        lines.append(
            f"  {g['file']}  sum f_z {g['objective']:.6g} N  {g['start_class']}"
            f"  local optimum {'yes' if opt['local_optimum'] else 'not certified'}"
        )
    for klass, counts in summary["outcomes"].items():
        parts = ", ".join(f"{k} {_plural(what, k)}" for what, k in counts.items() if k)
        lines.append(f"starts    {klass}: {parts}")
    lines += [f"wrote     {w}" for w in [str(args.out / "summary.json"), *written]]
    print("\n".join(lines))
