"""What a synthesis starts from: the tables of a problem file whose contacts are left out.

A synthesis is described by the tables of a problem file (docs/formats.md) with a
``[hand]`` that gives ``name`` and ``fingers`` but no ``q``, ``position`` or ``rpy``:
:func:`tables_from_arguments` builds them from :func:`grasp.synthesize`'s arguments and
``grasp synthesize`` reads them from a file. Each grasp found is the same tables with
``[hand] q, position, rpy`` filled in (:func:`grasp_tables`), so its problem file is
exactly what :func:`grasp.solve` was given (:func:`dump_toml` writes floats with
``repr``, which reads back bit for bit).
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from grasp import _validation as check
from grasp.errors import ValidationError
from grasp.geometry import Box, Cylinder, GraspObject, Sphere, contact_frame
from grasp.grasping.problem import Contact, GraspProblem
from grasp.grasping.problem_file import ProblemSpec, parse_problem

#: ``[hand]`` keys a synthesis fills in itself (a file that gives them is refused).
PLACED_KEYS = ("q", "position", "rpy")


def object_table(obj: GraspObject) -> dict[str, Any]:
    """The ``[object]`` table of ``obj`` (sphere, cylinder, box or mesh).

    A :class:`~grasp.geometry.mesh.MeshObject` must come from
    :meth:`~grasp.geometry.mesh.MeshObject.from_file`: its table names the file (absolute
    here; :func:`relative_mesh_file` makes it relative to the problem file written), the
    length factor the file was read with as ``scale`` (the unit folded in), its mass [kg]
    and ``repair = true`` when it was repaired on reading. Reading the table back rebuilds
    the same object (same file, factor, centre-of-mass shift and pose).
    """
    table: dict[str, Any] = {"shape": obj.shape}
    if obj.shape == "mesh":
        info = getattr(obj, "_file", None)
        if info is None:
            raise ValidationError(
                "obj",
                "a MeshObject built from arrays",
                "a mesh read with MeshObject.from_file (its problem file names the file)",
            )
        path, factor, _digest, repair = info
        table["file"] = str(Path(path).resolve())
        table["scale"] = float(factor)
        if repair:
            table["repair"] = True
    elif isinstance(obj, Sphere):
        table["radius"] = float(obj.radius)
    elif isinstance(obj, Cylinder):
        table["radius"], table["height"] = float(obj.radius), float(obj.height)
    elif isinstance(obj, Box):
        table["size"] = [float(s) for s in obj.size]
    else:
        raise ValidationError("obj", type(obj).__name__, "a Sphere, Cylinder, Box or MeshObject")
    table["mass"] = float(obj.mass)
    table["position"] = [float(v) for v in obj.position]
    table["rpy"] = [float(v) for v in obj.rpy]
    return table


def absolute_mesh_file(tables: Mapping[str, Any], folder: str | Path | None) -> dict[str, Any]:
    """``tables`` (a copy) with a mesh ``[object] file`` made absolute from ``folder``.

    ``folder`` is that of the problem file the tables were read from (a relative ``file``
    is relative to it, docs/formats.md); other objects are returned unchanged.
    """
    out = dict(tables)
    obj = out.get("object")
    if isinstance(obj, Mapping) and obj.get("shape") == "mesh" and isinstance(obj.get("file"), str):
        f = Path(obj["file"])
        if not f.is_absolute() and folder is not None:
            out["object"] = {**obj, "file": str((Path(folder) / f).resolve())}
    return out


def relative_mesh_file(tables: Mapping[str, Any], folder: str | Path) -> dict[str, Any]:
    """``tables`` (a copy) with a mesh ``[object] file`` written relative to ``folder``.

    ``folder`` is that of the problem file about to be written, so the file (and the mesh
    beside it, moved together) reads back from any working directory. A mesh on another
    drive (no relative path) stays absolute.
    """
    out = dict(tables)
    obj = out.get("object")
    if isinstance(obj, Mapping) and obj.get("shape") == "mesh" and isinstance(obj.get("file"), str):
        f = Path(obj["file"])
        if f.is_absolute():
            try:
                rel = os.path.relpath(f, Path(folder).resolve())
            except ValueError:
                return out
            out["object"] = {**obj, "file": Path(rel).as_posix()}
    return out


def _load_table(loads: Mapping[str, Any] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """``[load]`` and the object keys (``mass`` range, ``center_of_mass``) of ``loads``."""
    if loads is None:
        return {"gravity": [0.0, 0.0, -9.81]}, {}
    if not isinstance(loads, Mapping):
        raise ValidationError(
            "loads", loads, "a mapping like a problem file's [load] table (gravity, wrench(es))"
        )
    allowed = ("gravity", "wrench", "wrenches", "mass", "center_of_mass")
    for key in loads:
        if key not in allowed:
            raise ValidationError(f"loads[{key!r}]", key, f"one of {', '.join(allowed)}")
    out: dict[str, Any] = {}
    out["gravity"] = check.vector("loads['gravity']", loads.get("gravity", (0, 0, -9.81)), 3)
    if "wrench" in loads and "wrenches" in loads:
        raise ValidationError("loads", sorted(loads), "either 'wrench' or 'wrenches', not both")
    if "wrench" in loads:
        out["wrench"] = check.vector("loads['wrench']", loads["wrench"], 6)
    if "wrenches" in loads:
        cases = loads["wrenches"]
        if isinstance(cases, str) or not isinstance(cases, Sequence) or len(cases) == 0:
            raise ValidationError("loads['wrenches']", cases, "a non-empty list of 6-vectors")
        out["wrenches"] = [
            check.vector(f"loads['wrenches'][{i}]", w, 6) for i, w in enumerate(cases)
        ]
    out = {key: _plain(v) for key, v in out.items()}
    extra = {key: _plain(loads[key]) for key in ("mass", "center_of_mass") if key in loads}
    return out, extra


def _plain(value: Any) -> Any:
    """Numpy values as plain floats and lists (TOML-writable)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.floating | np.integer):
        return value.item()
    return value


def tables_from_arguments(
    hand_name: str,
    obj: GraspObject,
    fingers: Sequence[str],
    loads: Mapping[str, Any] | None,
    fingertip: Mapping[str, Any] | None,
    default_radius: float,
    *,
    torque_limit: Any = None,
    name: str = "synthesis",
) -> dict[str, Any]:
    """The problem tables (no contacts, no placement) of :func:`grasp.synthesize`'s arguments."""
    load, extra = _load_table(loads)
    tip = {
        "shape": "hemisphere",
        "radius": float(default_radius),
        "material": "RTV 1701",
        "friction": 1.0,
        "model": "power_law",
    }
    if fingertip is not None:
        if not isinstance(fingertip, Mapping):
            raise ValidationError(
                "fingertip", fingertip, "a mapping like a problem file's [fingertip] table"
            )
        tip.update(_plain(dict(fingertip)))
    obj_table = object_table(obj)
    obj_table.update(extra)
    hand: dict[str, Any] = {"name": hand_name, "fingers": list(fingers)}
    if torque_limit is not None:
        hand["torque_limit"] = _plain(torque_limit)
    return {
        "problem": {"name": name, "objective": "min_normal_force"},
        "fingertip": tip,
        "object": obj_table,
        "load": load,
        "hand": hand,
    }


def check_tables(tables: Mapping[str, Any]) -> ProblemSpec:
    """Validate synthesis tables (a problem file without contacts); the parsed spec.

    Raises:
        ProblemFileError: a bad table, as for any problem file.
        ValidationError: no ``[hand]``, a ``[hand]`` that already gives ``q``, ``position``
            or ``rpy``, a fingertip that is neither a hemisphere nor a hemicylinder, a
            hemicylinder on a sphere (no straight line on its surface for the tip's line
            contact), or an objective other than ``min_normal_force``.
    """
    if "hand" not in tables:
        raise ValidationError(
            "hand", None, "a [hand] table with name and fingers (synthesis places the hand)"
        )
    placed = [key for key in PLACED_KEYS if key in tables["hand"]]
    if placed:
        raise ValidationError(
            f"hand.{placed[0]}", tables["hand"][placed[0]], "no value: synthesis chooses it"
        )
    spec = parse_problem(tables)
    if spec.fingertip.shape not in ("hemisphere", "hemicylinder"):
        raise ValidationError("fingertip.shape", spec.fingertip.shape, "hemisphere or hemicylinder")
    if spec.fingertip.shape == "hemicylinder" and spec.object.shape == "sphere":
        raise ValidationError(
            "object.shape",
            "sphere",
            "an object with a straight line on its surface (a box, a cylinder, a mesh): "
            "a hemicylinder needs a straight line on the surface for its line contact",
        )
    if spec.objective != "min_normal_force":
        raise ValidationError(
            "problem.objective", spec.objective, "min_normal_force (the synthesis objective)"
        )
    return spec


def grasp_tables(
    tables: Mapping[str, Any], q: np.ndarray, position: np.ndarray, rpy: np.ndarray, name: str
) -> dict[str, Any]:
    """The tables of one grasp: the synthesis tables with ``[hand] q, position, rpy``."""
    out = copy.deepcopy(dict(tables))
    out["problem"] = dict(out.get("problem", {}))
    out["problem"]["name"] = name
    hand = dict(out["hand"])
    hand["position"] = [float(v) for v in position]
    hand["rpy"] = [float(v) for v in rpy]
    hand["q"] = [float(v) for v in q]
    out["hand"] = hand
    return out


def template(spec: ProblemSpec) -> GraspProblem:
    """A problem without hand data with the spec's contact models and loads.

    What :func:`grasp.solvers.batch.solve_contact_sets` solves for every start; its points
    and frames are placeholders (each call gives its own).
    """
    from grasp.grasping.build import _contact

    k = len(spec.hand.fingers)
    o = spec.object.origin_world
    contacts: list[Contact] = []
    for i, f in enumerate(spec.hand.fingers):
        ang = 2.0 * math.pi * i / k
        n = np.array([math.cos(ang), math.sin(ang), 0.0])
        contacts.append(_contact(f, o + 0.01 * n, contact_frame(-n), spec.fingertip))
    wrench = spec.external_wrenches() if spec.has_load_set else spec.wrenches
    return GraspProblem(
        contacts=contacts,
        origin_world=o,
        wrench=wrench,
        mass=0.0 if spec.has_load_set else spec.object.mass,
        gravity=spec.gravity,
        objective="min_normal_force",
        name=spec.name,
        friction_safety_factor=spec.friction_safety_factor,
    )


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValidationError("value", v, "a finite number (TOML file)")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise ValidationError("value", v, "a number, string, list or table (TOML file)")


def _key(k: str) -> str:
    bare = k.replace("_", "").replace("-", "").isalnum() and k.isascii()
    return k if bare else json.dumps(k)


def dump_toml(tables: Mapping[str, Any], header: str = "") -> str:
    """TOML text of problem tables (one ``[table]`` each; nested values inline).

    Floats are written with ``repr``: they read back to the same double.
    """
    lines = [f"# {line}" for line in header.splitlines()]
    for name, table in tables.items():
        if lines:
            lines.append("")
        lines.append(f"[{name}]")
        for key, v in _plain(table).items():
            lines.append(f"{_key(key)} = {_value(v)}")
    return "\n".join(lines) + "\n"
