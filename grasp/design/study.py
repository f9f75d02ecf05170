"""Study files (TOML): a design space, size envelope, settings and a task set.

Every key is validated; an error names the file and the dotted key (``design.radius``,
``tasks[1].contacts[0].axis``), like :mod:`grasp.grasping.problem_file`. The format::

    [study]
    name = "pinch-and-twist"
    reference_force = 5.0          # N: torsional capacity and equivalent radius here
    force_budget = 20.0            # N: total normal force of the disturbance metric
    disturbance = [0, 0, 0, 0, 0, 1]   # wrench direction, world, about the object origin
    max_force = 100.0              # N per contact
    min_force = 0.01               # N per contact
    rank_by = "robust_grip_force"  # or "grip_force", "torsion_capacity", "disturbance"
    law_uncertainty = {c = 0.1, gamma = 0.02}  # optional: widens the robust grip's laws
    database = "results.sqlite"    # relative to the output folder

    [design]
    shapes = ["hemisphere", "hemicylinder"]
    materials = ["RTV 23", "RTV 1701", "RTV 240"]
    friction = [0.8]
    radius = {min = 0.004, max = 0.016, num = 5}   # m; or a list of values
    length = [0.008, 0.016, 0.03]                  # m, hemicylinders
    pressure = "hertz"
    sampling = "grid"              # or "random" (with samples, seed)

    [envelope]                     # optional; default: the design ranges
    radius = [0.004, 0.016]
    length = [0.008, 0.03]
    max_footprint = 4.0e-4         # m², π R² or 2 R L

    [[tasks]]                      # a problem file (explicit contacts or a hand) ...
    problem = "../pinch-torsion-power-law.toml"   # or a bundled name: "allegro-sphere"
    [[tasks]]                      # ... or inline, in the problem-file format
    name = "tripod"
    object = {shape = "cylinder", radius = 0.03, height = 0.1, mass = 0.2}
    load = {gravity = [0, 0, -9.81], wrench = [0, 0, 0, 0, 0, 0.05]}
    contacts = [{point = [...], normal = [...], axis = [...]}, ...]
    [[tasks]]                      # ... a hand instead of contacts: the design's fingertip
    name = "gripper"               # is mounted on the fingers and placed on the object
    object = {shape = "box", size = [0.04, 0.04, 0.04], mass = 0.1}
    hand = {name = "parallel_gripper", fingers = ["left", "right"]}
    synthesize = {starts = 8}      # optional: grasp.synthesize chooses the grasp per design
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grasp import _tomlfile
from grasp.contact.power_law import SHAPES
from grasp.design.evaluate import Settings, evaluate
from grasp.design.space import DESIGN_PRESSURES, Design, DesignSpace, Envelope
from grasp.design.sweep import DEFAULT_EXECUTOR
from grasp.design.tasks import Task, hand_tasks, tasks_from_problem
from grasp.errors import GraspError, ProblemFileError, UnknownNameError, ValidationError
from grasp.grasping.problem_file import parse_problem
from grasp.plausibility import TIP_SIZE_ERROR

RANKINGS = ("robust_grip_force", "grip_force", "torsion_capacity", "disturbance")

#: Largest study (designs × tasks) :func:`run_study` starts without being asked
#: (``max_rows=`` / ``grasp design --max-rows``). The bundled study has 180 rows; a row
#: takes 10-100 ms, so this is a few minutes to a few hours on one core.
DEFAULT_MAX_ROWS = 20_000

#: Largest number of values of one range ``{min, max, num}`` or of ``samples``: beyond it
#: the grid alone would fill the memory before any guard could count the rows.
MAX_VALUES = 100_000

_TABLES = ("study", "design", "envelope", "tasks")
_STUDY_KEYS = (
    "name",
    "description",
    "reference_force",
    "force_budget",
    "disturbance",
    "max_force",
    "min_force",
    "rank_by",
    "database",
    "polish",
    "law_uncertainty",
)
_DESIGN_KEYS = (
    "shapes",
    "materials",
    "friction",
    "radius",
    "length",
    "pressure",
    "sampling",
    "samples",
    "seed",
)
_ENVELOPE_KEYS = ("radius", "length", "max_footprint")
_TASK_KEYS = (
    "name",
    "problem",
    "object",
    "load",
    "contacts",
    "hand",
    "description",
    "synthesize",
)
#: Keys of a task's ``synthesize`` table (or ``synthesize = true``: these defaults).
_SYNTHESIZE_KEYS = {"starts": 8, "max_iter": 60, "seed": 0}


def _synthesis_options(value: Any, where: str) -> dict[str, int] | None:
    """A task's ``synthesize``: None (absent or false), or its options."""
    if value is None or value is False:
        return None
    if value is True:
        return dict(_SYNTHESIZE_KEYS)
    if not isinstance(value, Mapping):
        raise _fail(f"expected true or a table {{starts, max_iter, seed}}, got {value!r}", where)
    out = dict(_SYNTHESIZE_KEYS)
    for key, v in value.items():
        if key not in _SYNTHESIZE_KEYS:
            raise _fail(
                f"unknown key; expected one of {', '.join(_SYNTHESIZE_KEYS)}", f"{where}.{key}"
            )
        low = 0 if key == "max_iter" else (1 if key == "starts" else None)
        if isinstance(v, bool) or not isinstance(v, int) or (low is not None and v < low):
            bound = "" if low is None else f" >= {low}"
            raise _fail(f"expected an integer{bound}, got {v!r}", f"{where}.{key}")
        out[key] = v
    return out


@dataclass(frozen=True)
class Study:
    """A validated study file.

    Attributes:
        name: Study name.
        description: Free text.
        space: The design space.
        envelope: Size limits.
        settings: Reference force, budget, disturbance, force limits.
        tasks: The task set.
        rank_by: Ranking metric, one of :data:`RANKINGS`.
        database: Database file name (relative to the output folder unless absolute).
        path: The file it was read from.
    """

    name: str
    space: DesignSpace
    envelope: Envelope
    settings: Settings
    tasks: tuple[Task, ...]
    rank_by: str = "robust_grip_force"
    database: str = "results.sqlite"
    description: str = ""
    path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def designs(self) -> list[Design]:
        """Every design of the study's space."""
        return self.space.designs()

    @property
    def rows(self) -> int:
        """Rows the study's sweep computes: designs × tasks (without building the designs)."""
        return self.space.count() * len(self.tasks)

    def check_size(self, max_rows: int | None = DEFAULT_MAX_ROWS) -> None:
        """Refuse a study larger than ``max_rows`` rows (None or 0: no limit).

        Raises:
            ValidationError: ``designs × tasks > max_rows``; the message gives both
                numbers, the file and how to run it anyway.
        """
        if not max_rows or self.rows <= max_rows:
            return
        where = f"{self.path}: " if self.path is not None else ""
        raise ValidationError(
            "study rows (designs x tasks)",
            self.rows,
            f"at most max_rows = {max_rows}",
            detail=f"{where}{self.space.count()} designs x {len(self.tasks)} tasks; fewer "
            "values in [design], or grasp design --max-rows N (0: no limit) to run it anyway",
        )


_fail = _tomlfile.fail
_check_keys = _tomlfile.check_keys


def _is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _positive(table: Mapping[str, Any], key: str, where: str, default: float) -> float:
    if key not in table:
        return default
    v = table[key]
    if not _is_number(v) or v <= 0:
        raise _fail(f"expected a number > 0, got {v!r}", f"{where}.{key}")
    return float(v)


def _law_uncertainty(table: Any) -> tuple[float, float]:
    """``[study] law_uncertainty = {c = u_c, gamma = u_γ}`` (both optional, default 0)."""
    where = "study.law_uncertainty"
    if not isinstance(table, Mapping):
        raise _fail(f"expected a table {{c = 0.1, gamma = 0.02}}, got {table!r}", where)
    for key in table:
        if key not in ("c", "gamma"):
            raise _fail(f"unknown key {key!r}; allowed: c, gamma", f"{where}.{key}")
    out = []
    for key, top, what in (("c", 1.0, "a fraction of c"), ("gamma", 0.5, "absolute")):
        v = table.get(key, 0.0)
        if not _is_number(v) or not 0.0 <= v < top:
            raise _fail(f"expected a number in [0, {top:g}) ({what}), got {v!r}", f"{where}.{key}")
        out.append(float(v))
    return out[0], out[1]


def _str(table: Mapping[str, Any], key: str, where: str, default: str) -> str:
    v = table.get(key, default)
    if not isinstance(v, str):
        raise _fail(f"expected a string, got {v!r}", f"{where}.{key}")
    return v


def _values(value: Any, key: str) -> tuple[float, ...]:
    """A positive list, a number, or ``{min, max, num[, spacing]}`` [m or 1]."""
    if _is_number(value):
        value = [value]
    if isinstance(value, Mapping):
        _check_keys(value, ("min", "max", "num", "spacing"), key)
        for k in ("min", "max", "num"):
            if k not in value:
                raise _fail(f"missing key {k!r} of a range {{min, max, num}}", f"{key}.{k}")
        lo, hi, num = value["min"], value["max"], value["num"]
        if not (_is_number(lo) and _is_number(hi) and 0 < lo <= hi):
            raise _fail(f"expected 0 < min <= max, got min={lo!r}, max={hi!r}", key)
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise _fail(f"expected an integer >= 1, got {num!r}", f"{key}.num")
        if num > MAX_VALUES:
            raise _fail(f"expected at most {MAX_VALUES} values, got num = {num}", f"{key}.num")
        spacing = value.get("spacing", "linear")
        if spacing == "linear":
            grid = np.linspace(lo, hi, num)
        elif spacing == "log":
            grid = np.geomspace(lo, hi, num)
        else:
            raise _fail(f"expected 'linear' or 'log', got {spacing!r}", f"{key}.spacing")
        return tuple(float(v) for v in grid)
    if not isinstance(value, list) or not value:
        raise _fail(f"expected a number, a non-empty list or {{min, max, num}}, got {value!r}", key)
    for i, v in enumerate(value):
        if not _is_number(v) or v <= 0:
            raise _fail(f"expected numbers > 0, got {v!r}", f"{key}[{i}]")
    return tuple(float(v) for v in value)


def _names(value: Any, key: str, known: Sequence[str] | None = None) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise _fail(f"expected a non-empty list of names, got {value!r}", key)
    if len(set(value)) != len(value):
        raise _fail(f"a name is listed twice in {value!r}", key)
    for i, v in enumerate(value):
        if known is not None and v not in known:
            raise UnknownNameError(key.rsplit(".", 1)[-1].rstrip("s"), v, known, key=f"{key}[{i}]")
    return tuple(value)


def _space(table: Mapping[str, Any]) -> DesignSpace:
    where = "design"
    table = _check_keys(table, _DESIGN_KEYS, where)
    shapes = _names(table.get("shapes", list(SHAPES)), f"{where}.shapes", SHAPES)
    mats = _names(table.get("materials", ["RTV 1701"]), f"{where}.materials")
    for i, m in enumerate(mats):
        for shape in shapes:
            try:
                Design(shape, 7.6e-3, 15.2e-3 if shape == "hemicylinder" else None, m, 1.0)
            except UnknownNameError as exn:
                key = f"{where}.materials[{i}]"
                raise exn.at(key=key) from None
            except GraspError as exn:
                raise _fail(str(exn), f"{where}.materials[{i}]") from exn
    friction = _values(table.get("friction", 1.0), f"{where}.friction")
    radius = _values(table.get("radius", 7.6e-3), f"{where}.radius")
    length = _values(table.get("length", 15.2e-3), f"{where}.length")
    for key, sizes in (("radius", radius), ("length", length)):  # named at read time (issue 25)
        for i, v in enumerate(sizes):
            if v > TIP_SIZE_ERROR:
                raise _fail(
                    f"expected a fingertip size in metres, at most {TIP_SIZE_ERROR:g} m, got {v!r}",
                    f"{where}.{key}[{i}]"
                    if len(sizes) > 1 or isinstance(table.get(key), list)
                    else f"{where}.{key}",
                )
    pressure = _str(table, "pressure", where, "hertz")
    if pressure not in DESIGN_PRESSURES:
        raise UnknownNameError(
            "pressure profile", pressure, DESIGN_PRESSURES, key=f"{where}.pressure"
        )
    sampling = _str(table, "sampling", where, "grid")
    if sampling not in ("grid", "random"):
        raise UnknownNameError("sampling", sampling, ("grid", "random"), key=f"{where}.sampling")
    samples = table.get("samples", 16)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise _fail(f"expected an integer >= 1, got {samples!r}", f"{where}.samples")
    if samples > MAX_VALUES:
        raise _fail(f"expected at most {MAX_VALUES} samples, got {samples}", f"{where}.samples")
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail(f"expected an integer >= 0, got {seed!r}", f"{where}.seed")
    return DesignSpace(
        shapes=shapes,
        materials=mats,
        friction=friction,
        radius=radius,
        length=length,
        pressure=pressure,
        sampling=sampling,
        samples=samples,
        seed=seed,
    )


def _pair(table: Mapping[str, Any], key: str, default: tuple[float, float]) -> tuple[float, float]:
    if key not in table:
        return default
    v = table[key]
    ok = isinstance(v, list) and len(v) == 2 and all(_is_number(x) and x > 0 for x in v)
    if not ok or v[0] > v[1]:
        raise _fail(f"expected [min, max] with 0 < min <= max (m), got {v!r}", f"envelope.{key}")
    return (float(v[0]), float(v[1]))


def _envelope(table: Mapping[str, Any], space: DesignSpace) -> Envelope:
    table = _check_keys(table, _ENVELOPE_KEYS, "envelope")
    radius = _pair(table, "radius", (min(space.radius), max(space.radius)))
    length = _pair(table, "length", (min(space.length), max(space.length)))
    footprint = None
    if "max_footprint" in table:
        footprint = _positive(table, "max_footprint", "envelope", 0.0)
    return Envelope(radius=radius, length=length, max_footprint=footprint)


def _rekey(exn: ProblemFileError, where: str) -> ProblemFileError:
    key = f"{where}.{exn.key}" if exn.key else where
    return ProblemFileError(exn.reason, key=key)


def _task_problem(ref: str, base: Path | None) -> Path:
    """A task's ``problem``: a file (relative to the study's folder), else a bundled problem.

    A name that is no file but a bundled problem (``"allegro-sphere"``, ``grasp solve
    --list``) is that problem, as for ``grasp solve``; otherwise the path as written, so
    that reading it names the missing file.

    Raises:
        ProblemFileError: a bare name that is neither a file next to the study nor a bundled
            problem (the message lists the bundled ones).
    """
    path = Path(ref) if base is None or Path(ref).is_absolute() else base / ref
    if path.exists() or Path(ref).is_absolute() or len(Path(ref).parts) != 1:
        return path
    from grasp.resources import problem_files

    bundled = problem_files().get(ref.removesuffix(".toml"))
    if bundled is None:  # a bare name that is neither: say both, as grasp solve does
        raise ProblemFileError(
            f"{ref}: no such file next to the study, and not the name of a bundled problem "
            f"(bundled: {', '.join(problem_files())})"
        )
    return bundled


def _mesh_path_absolute(data: Any, folder: Path | None) -> Any:
    """The tables with a mesh object's relative ``file`` made absolute (from ``folder``).

    A hand task keeps its tables and parses them again later, in a design's solve, without
    the file they came from: the mesh must be found from there too.
    """
    obj = data.get("object") if isinstance(data, Mapping) else None
    if not isinstance(obj, Mapping) or obj.get("shape") != "mesh" or folder is None:
        return data
    file = obj.get("file")
    if not isinstance(file, str) or Path(file).is_absolute():
        return data
    return {**data, "object": {**obj, "file": str((folder / file).resolve())}}


def _tasks(items: Any, base: Path | None, need_axes: bool) -> tuple[Task, ...]:
    if not isinstance(items, list) or not items:
        raise _fail("expected one or more [[tasks]] tables", "tasks")
    out: list[Task] = []
    for i, table in enumerate(items):
        where = f"tasks[{i}]"
        table = _check_keys(table, _TASK_KEYS, where)
        name = table.get("name")
        if name is not None and not isinstance(name, str):
            raise _fail(f"expected a string, got {name!r}", f"{where}.name")
        if "problem" in table:
            for key in ("object", "load", "contacts", "hand"):
                if key in table:
                    raise _fail("give either problem or an inline task, not both", f"{where}.{key}")
            ref = table["problem"]
            if not isinstance(ref, str):
                raise _fail(f"expected a file path, got {ref!r}", f"{where}.problem")
            try:  # one read gives both the raw tables (for hand tasks) and the spec
                path = _task_problem(ref, base)
                data, spec = _tomlfile.read(
                    path, lambda d, p: (d, parse_problem(d, p, fingertip_required=False))
                )
            except ProblemFileError as exn:
                raise _fail(str(exn), f"{where}.problem") from exn
            data = _mesh_path_absolute(data, path.parent)
        else:
            if name is None:
                raise _fail("an inline task needs a name", f"{where}.name")
            data = {k: table[k] for k in ("object", "load", "contacts", "hand") if k in table}
            data["problem"] = {"name": name}
            data = _mesh_path_absolute(data, base)
            try:
                spec = parse_problem(data, fingertip_required=False)
            except ProblemFileError as exn:
                raise _rekey(exn, where) from exn
            except UnknownNameError as exn:
                key = f"{where}.{exn.key}" if exn.key else where
                raise exn.at(key=key) from None
            except ValidationError as exn:
                raise _fail(str(exn), f"{where}.{exn.name}") from exn
        synthesis = _synthesis_options(table.get("synthesize"), f"{where}.synthesize")
        if synthesis is not None and spec.hand is None:
            raise _fail("a synthesis task needs a [hand] (it chooses where it goes)", where)
        if need_axes and spec.hand is None:
            for j, c in enumerate(spec.contacts):
                if c.axis is None:
                    raise _fail(
                        "the study has hemicylinders: every contact needs its axis",
                        f"{where}.contacts[{j}].axis",
                    )
        try:
            if spec.hand is not None:
                out.extend(hand_tasks(data, name or spec.name, synthesis))
            else:
                out.extend(tasks_from_problem(spec, name))
        except UnknownNameError as exn:  # an unknown hand or finger
            key = f"{where}.hand" if spec.hand is not None else where
            raise exn.at(key=f"{where}.{exn.key}" if exn.key else key) from None
        except ValidationError as exn:
            raise _fail(str(exn), where) from exn
    names = [t.name for t in out]
    if len(set(names)) != len(names):
        raise _fail(f"task names must be unique, got {names!r}", "tasks")
    return tuple(out)


def parse_study(data: Mapping[str, Any], path: Path | None = None) -> Study:
    """Validate the tables of a study already parsed from TOML (see the module docstring)."""
    for key in data:
        if key not in _TABLES:
            raise _fail(f"unknown table; allowed: {', '.join(_TABLES)}", key)
    head = _check_keys(data.get("study", {}), _STUDY_KEYS, "study")
    space = _space(data.get("design", {}))
    envelope = _envelope(data.get("envelope", {}), space)
    disturbance = head.get("disturbance", [0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    if (
        not isinstance(disturbance, list)
        or len(disturbance) != 6
        or not all(_is_number(v) for v in disturbance)
        or not any(disturbance)
    ):
        raise _fail(
            f"expected a non-zero list of 6 numbers (N, N·m), got {disturbance!r}",
            "study.disturbance",
        )
    polish = head.get("polish", False)
    if not isinstance(polish, bool):
        raise _fail(f"expected true or false, got {polish!r}", "study.polish")
    values = {
        k: _positive(head, k, "study", d)
        for k, d in (
            ("reference_force", 5.0),
            ("force_budget", 20.0),
            ("max_force", 100.0),
            ("min_force", 0.01),
        )
    }
    if values["min_force"] >= values["max_force"]:
        raise _fail(
            f"min_force {values['min_force']} must be < max_force {values['max_force']}",
            "study.min_force",
        )
    settings = Settings(
        disturbance=tuple(disturbance),
        polish=polish,
        law_uncertainty=_law_uncertainty(head.get("law_uncertainty", {})),
        **values,
    )
    rank_by = _str(head, "rank_by", "study", "robust_grip_force")
    if rank_by not in RANKINGS:
        raise UnknownNameError("ranking", rank_by, RANKINGS, key="study.rank_by")
    if "tasks" not in data:
        raise _fail("missing [[tasks]]", "tasks")
    tasks = _tasks(data["tasks"], path.parent if path else None, "hemicylinder" in space.shapes)
    return Study(
        name=_str(head, "name", "study", path.stem if path else "study"),
        description=_str(head, "description", "study", ""),
        space=space,
        envelope=envelope,
        settings=settings,
        tasks=tasks,
        rank_by=rank_by,
        database=_str(head, "database", "study", "results.sqlite"),
        path=path,
    )


def read_study(path: str | Path) -> Study:
    """Read and validate a study file, or a bundled study by name (``"pinch-and-twist"``).

    Raises:
        ProblemFileError: unreadable file, malformed TOML, a missing, unknown or bad key
            (the message names the file and the key).
        UnknownNameError: an unknown shape, material, pressure, sampling or ranking.
    """
    from grasp.resources import find_study

    return _tomlfile.read(find_study(path), parse_study)


@dataclass
class StudyReport:
    """Everything :func:`run_study` computed.

    Attributes:
        study: The study.
        results: One row per design × task.
        ranked: Per-design summaries, best first (:func:`grasp.design.report.rank`).
        database: The SQLite file.
        plots: PNG files written (empty without an output folder).
        optimum: Continuous optima per ``shape/material/friction`` of the best designs.
    """

    study: Study
    results: list[Any]
    ranked: list[dict[str, Any]]
    database: Path
    plots: list[Path] = field(default_factory=list)
    optimum: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> dict[str, Any] | None:
        """The best feasible design's summary, or None if none is feasible."""
        return self.ranked[0] if self.ranked and self.ranked[0]["feasible"] else None

    def to_json(self) -> dict[str, Any]:
        """The ``grasp design --json`` object (docs/formats.md, ``grasp schema design``).

        Undefined values (an infeasible design's grip force) are None; non-finite floats
        become None and ``-0.0`` prints as ``0.0``.
        """
        from grasp._version import __version__

        def plain(x: Any) -> Any:
            if isinstance(x, Mapping):
                return {str(k): plain(v) for k, v in x.items()}
            if isinstance(x, list | tuple):
                return [plain(v) for v in x]
            if isinstance(x, float | np.floating):
                v = float(x)
                return (v if v != 0.0 else 0.0) if math.isfinite(v) else None
            if isinstance(x, np.integer):
                return int(x)
            return x

        return plain(
            {
                "grasp_version": __version__,
                "schema_version": 1,
                "study": self.study.name,
                "rank_by": self.study.rank_by,
                "designs": self.ranked,
                "best": self.best,
                "database": str(self.database),
                "plots": [str(p) for p in self.plots],
                "optimum": self.optimum,
                "rows": len(self.results),
            }
        )


def run_study(
    study: Study,
    out: str | Path | None = None,
    *,
    database: str | Path | None = None,
    executor: str = DEFAULT_EXECUTOR,
    workers: int | None = None,
    client: Any = None,
    optimize: bool = False,
    plots: bool = True,
    progress: bool = True,
    max_rows: int | None = DEFAULT_MAX_ROWS,
) -> StudyReport:
    """Sweep the study (resuming from its database), rank, plot, optionally optimise.

    Args:
        study: The study.
        out: Output folder for the database and plots (default: the current folder).
        database: Database path (default: ``study.database`` inside ``out``).
        executor: ``"serial"`` (default), ``"process"``, ``"thread"`` or ``"dask"``.
        workers: Pool size.
        client: Dask client for ``executor="dask"``.
        optimize: Also run :func:`grasp.design.optimize.optimize_design` for the best
            design's shape, material and friction, started from it; it minimises the
            robust grip when the study ranks by ``robust_grip_force``, else the nominal one.
        plots: Write the PNG plots into ``out``.
        progress: tqdm bar on stderr.
        max_rows: Refuse a study of more than this many designs × tasks (None or 0: no
            limit), before building any design (:meth:`Study.check_size`).

    Raises:
        ValidationError: the study is larger than ``max_rows``.
    """
    study.check_size(max_rows)
    from grasp.design.optimize import optimize_design
    from grasp.design.report import rank, summarize, write_plots
    from grasp.design.sweep import run_sweep

    folder = Path(out) if out is not None else Path.cwd()
    db = Path(database) if database is not None else Path(study.database)
    if not db.is_absolute():
        db = folder / db
    if db.parent != folder and not db.parent.is_dir():  # the output folder alone is made
        raise ProblemFileError(
            f"the folder {db.parent} of the results database does not exist (create it, or "
            "give a database in an existing folder or in the output folder)",
            key="database" if database is not None else "study.database",
        )
    designs = study.designs()
    results = run_sweep(
        designs,
        study.tasks,
        study.settings,
        db,
        envelope=study.envelope,
        executor=executor,
        workers=workers,
        client=client,
        progress=progress,
    )
    summaries = summarize(results)
    report = StudyReport(study, results, rank(summaries, study.rank_by), db)
    if plots:
        report.plots = write_plots(summaries, designs, study.settings, folder)
    if optimize and report.best is not None:
        b = report.best
        start = Design(
            b["shape"], b["radius"], b["length"], b["material"], b["friction"], b["pressure"]
        )
        opt = optimize_design(
            study.tasks,
            study.settings,
            study.envelope,
            shape=start.shape,
            material_name=start.material,
            friction=start.friction,
            pressure=start.pressure,
            start=start,
            robust=study.rank_by == "robust_grip_force",
        )
        report.optimum = opt.to_dict()
        report.optimum["robust_grip_force"] = None
        report.optimum["nominal_grip_force"] = None
        if opt.status == "optimal" and opt.design is not None:  # both, as a sweep row's
            rows = [evaluate(opt.design, t, study.settings) for t in study.tasks]
            robust = [r.robust_grip_force for r in rows]
            if all(v is not None for v in robust):
                report.optimum["robust_grip_force"] = max(robust)
            nominal = [r.grip_force for r in rows]
            if all(v is not None for v in nominal):
                report.optimum["nominal_grip_force"] = max(nominal)
    return report
