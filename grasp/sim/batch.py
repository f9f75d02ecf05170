"""Simulating every problem file of a folder (``grasp simulate DIR``), in parallel processes.

Each file is read, solved and simulated in a worker process (:func:`simulate_file`, spawned
clean: no solver state is shared); the records come back as they finish, and
:func:`summary` folds them into the folder's result: ``success_rate`` and the ``failures``
(which problem, in which direction or load case, how far the object went, or why it could
not be simulated).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from grasp._parallel import completed
from grasp.errors import GraspError, ProblemFileError

#: The protocols: the problem's own load (``simulate``) or the six-direction trials.
PROTOCOLS = ("load", "six-axis")


def problem_files(folder: str | Path) -> list[Path]:
    """The problem files (``*.toml``) directly in ``folder``, sorted by name.

    Raises:
        ProblemFileError: the folder holds none.
    """
    files = sorted(p for p in Path(folder).glob("*.toml") if p.is_file())
    if not files:
        raise ProblemFileError("the folder holds no problem files (*.toml)", path=folder)
    return files


def simulate_file(
    path: str | Path, protocol: str = "load", scale: float = 1.0, gravity: bool = True
) -> dict[str, Any]:
    """Read, solve and simulate one problem file; a JSON-ready record, never raises.

    ``gravity`` False (protocol ``load``): the whole load applied at the object.

    Keys: ``problem``, ``file``, ``status`` (of the solve), ``held``, ``translation_mm``,
    ``rotation_deg`` (the worst over cases or trials), and the protocol's own result
    (``cases``; or ``success_rate`` and ``trials``). A file that cannot be read or solved
    gets ``held`` False and an ``error``.
    """
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import read_problem_file
    from grasp.sim.protocol import six_axis
    from grasp.sim.scene import SimOptions
    from grasp.sim.simulate import simulate
    from grasp.solvers import solve

    record: dict[str, Any] = {"problem": Path(path).stem, "file": str(path)}
    try:
        spec = read_problem_file(path)
        record["problem"] = spec.name
        problem = build_problem(spec, path)  # path: errors name the file
        if protocol == "six-axis":
            result = six_axis(spec.object, problem, scale=scale).to_dict()
            record["status"] = result["grip"]["status"]
            trials = result["trials"]
            record.update(
                held=result["held"],
                translation_mm=max((t["translation_mm"] for t in trials), default=None),
                rotation_deg=max((t["rotation_deg"] for t in trials), default=None),
                success_rate=result["success_rate"],
                trials=trials,
                grip=result["grip"],
            )
            return record
        solution = solve(problem)
        record["status"] = solution.status
        if not solution.found:
            record.update(held=False, message=solution.message)
            return record
        r = simulate(spec.object, solution, scale=scale, options=SimOptions(gravity=gravity))
        record.update(
            held=r.held,
            translation_mm=r.translation_mm,
            rotation_deg=r.rotation_deg,
            cases=list(r.cases),
        )
    except GraspError as exn:
        record.update(held=False, error=f"{type(exn).__name__}: {exn}")
    except Exception as exn:  # noqa: BLE001 - one bad file must not stop the folder's run
        record.update(held=False, error=f"unexpected {type(exn).__name__}: {exn}")
    return record


def run_folder(
    files: Sequence[Path],
    protocol: str = "load",
    scale: float = 1.0,
    jobs: int = 1,
    gravity: bool = True,
) -> Iterator[dict[str, Any]]:
    """The records of :func:`simulate_file`, in the order they finish.

    ``jobs`` > 1 runs them in that many spawned processes; 1 runs them here, one by one.
    """
    if protocol not in PROTOCOLS:
        raise ValueError(protocol)
    if jobs <= 1 or len(files) <= 1:
        for path in files:
            yield simulate_file(path, protocol, scale, gravity)
        return
    work = [(str(p), protocol, scale, gravity) for p in files]
    for _i, record in completed(simulate_file, work, jobs):
        yield record


def _failures(record: dict[str, Any]) -> list[dict[str, Any]]:
    """What went wrong in one record: one entry per slipping trial or case, or the error."""
    name = record["problem"]
    if "error" in record:
        return [{"problem": name, "error": record["error"]}]
    if "trials" in record:
        out = [
            {
                "problem": name,
                "direction": t["direction"],
                "translation_mm": t["translation_mm"],
                "rotation_deg": t["rotation_deg"],
            }
            for t in record["trials"]
            if not t["held"]
        ]
        if not record["trials"]:
            out.append({"problem": name, "status": record.get("status"), "message": "no grip"})
        return out
    if "cases" not in record:
        return [{"problem": name, "status": record.get("status"), "message": record.get("message")}]
    return [
        {
            "problem": name,
            "case": k,
            "translation_mm": c["translation_mm"],
            "rotation_deg": c["rotation_deg"],
        }
        for k, c in enumerate(record["cases"])
        if not c["held"]
    ]


def summary(
    folder: str | Path, protocol: str, scale: float, records: Sequence[dict[str, Any]]
) -> dict[str, Any]:
    """The folder's JSON summary of the records so far (sorted by file).

    ``success_rate``: held problems over problems (``load``), or held trials over
    six per problem (``six-axis``; a problem without a grip counts six failures).
    """
    records = sorted(records, key=lambda r: r["file"])
    if protocol == "six-axis":
        total = 6 * len(records)
        held = sum(sum(t["held"] for t in r.get("trials", [])) for r in records)
    else:
        total = len(records)
        held = sum(bool(r.get("held")) for r in records)
    return {
        "folder": str(folder),
        "protocol": protocol,
        "scale": scale,
        "problems": len(records),
        "held": sum(bool(r.get("held")) for r in records),
        "success_rate": held / total if total else None,
        "failures": [f for r in records for f in _failures(r)],
        "results": records,
    }
