"""Files shipped inside the package: bundled problems, studies, hand READMEs, JSON Schemas.

Found with :mod:`importlib.resources`, so they are there from any folder, after
``pip install .`` (a wheel) as after ``pip install -e .`` (a source checkout).

The repository keeps them at the top level (``problems/``, ``problems/studies/``,
``hands/<name>/README.md``); the build maps those folders into the package as
``grasp.resources.problems`` and ``grasp.resources.hands`` (``setup.py``), and the JSON
Schemas live here in ``schemas/``. Names are file stems: ``"allegro-sphere"`` is
``problems/allegro-sphere.toml``. (The functions are named ``*_files`` and ``*_dir``: the
sub-packages ``problems`` and ``hands`` take those two names.)
"""

from __future__ import annotations

import json
from importlib import resources
from importlib.abc import Traversable
from pathlib import Path
from typing import Any

from grasp.errors import ProblemFileError, UnknownNameError

#: The JSON Schemas shipped with the package (``grasp schema NAME`` prints one).
SCHEMAS: tuple[str, ...] = (
    "problem",
    "solution",
    "study",
    "design",
    "fidelity",
    "synthesis",
    "simulate",
)


def _folder(package: str, *parts: str) -> Traversable:
    """A folder inside the installed package (raises a clear error when it is missing)."""
    try:
        root = resources.files(package)
    except ModuleNotFoundError as exn:  # pragma: no cover - a broken install
        raise UnknownNameError("bundled resource folder", package, ()) from exn
    return root.joinpath(*parts)


def _as_path(item: Traversable) -> Path:
    """A Traversable of an installed folder as a file-system path (pip installs unpacked)."""
    if isinstance(item, Path):
        return item
    return Path(str(item))  # pragma: no cover - MultiplexedPath / zip installs


def _tomls(folder: Traversable) -> dict[str, Path]:
    if not folder.is_dir():
        return {}
    found = {
        item.name[: -len(".toml")]: _as_path(item)
        for item in folder.iterdir()
        if item.name.endswith(".toml") and item.is_file()
    }
    return dict(sorted(found.items()))


def _lookup(kind: str, name: str, known: dict[str, Path]) -> Path:
    key = str(name).strip()
    key = key[: -len(".toml")] if key.endswith(".toml") else key
    if key not in known:
        raise UnknownNameError(kind, name, known)
    return known[key]


def problems_dir() -> Path:
    """The bundled ``problems/`` folder (``studies/`` is inside it)."""
    return _as_path(_folder("grasp.resources.problems"))


def problem_files() -> dict[str, Path]:
    """Every bundled problem file, by name (file stem), sorted by name."""
    return _tomls(_folder("grasp.resources.problems"))


def problem_path(name: str) -> Path:
    """The bundled problem file ``name`` (``"allegro-sphere"`` or ``"allegro-sphere.toml"``).

    Raises:
        UnknownNameError: No bundled problem has that name (the error lists the known ones).
    """
    return _lookup("bundled problem", name, problem_files())


def study_files() -> dict[str, Path]:
    """Every bundled design-study file, by name (file stem), sorted by name."""
    return _tomls(_folder("grasp.resources.problems", "studies"))


def study_path(name: str) -> Path:
    """The bundled study file ``name`` (``"pinch-and-twist"``).

    Raises:
        UnknownNameError: No bundled study has that name (the error lists the known ones).
    """
    return _lookup("bundled study", name, study_files())


def _find(kind: str, given: str | Path, known: dict[str, Path], hint: str = "") -> Path:
    """``given`` if it is a file, else the bundled ``kind`` of that name, else an error."""
    if Path(given).is_file():
        return Path(given)
    if Path(given).is_dir():
        inside = sorted(p.name for p in Path(given).glob("*.toml"))[:5]
        holds = f" (it holds {', '.join(inside)})" if inside else ""
        raise ProblemFileError(
            f"is a folder, not a {kind} file: expected a {kind} file (.toml) or the name of a "
            f"bundled {kind}{holds}",
            path=given,
        )
    try:
        return _lookup(f"bundled {kind}", str(given), known)
    except UnknownNameError as exn:
        listed = ", ".join(known) or "none found: the installation lacks its data"
        raise ProblemFileError(
            f"no such file, and not the name of a bundled {kind} (bundled: {listed}){hint}",
            path=given,
        ) from exn


def find_problem(problem: str | Path) -> Path:
    """The problem file to read: an existing file, else a bundled problem by name.

    ``grasp.load_problem`` and every command that reads a problem file resolve their
    argument with it, so ``load_problem("allegro-sphere")`` works from any folder; a file
    of that name in the working folder wins over the bundled one.

    Raises:
        ProblemFileError: Neither a file nor a bundled problem (the message lists the
            bundled names), or a folder (the message says so).
    """
    return _find("problem", problem, problem_files())


def find_study(study: str | Path) -> Path:
    """The study file to read: an existing file, else a bundled study by name.

    Raises:
        ProblemFileError: Neither a file nor a bundled study (the message lists the bundled
            studies and says when the name is a bundled problem), or a folder.
    """
    stem = str(study).removesuffix(".toml")
    hint = (
        f"; {stem!r} is a bundled problem: solve it with 'grasp solve {stem}', or name "
        f'it in a study\'s [[tasks]] as problem = "{stem}"'
        if stem in problem_files()
        else ""
    )
    return _find("study", study, study_files(), hint)


def hands_dir() -> Path:
    """The bundled ``hands/`` folder: one sub-folder per hand with its README."""
    return _as_path(_folder("grasp.resources.hands"))


def schema_path(name: str) -> Path:
    """The JSON Schema file ``name`` (one of :data:`SCHEMAS`).

    Raises:
        UnknownNameError: ``name`` is not one of :data:`SCHEMAS`.
    """
    if name not in SCHEMAS:
        raise UnknownNameError("schema", name, SCHEMAS)
    return _as_path(_folder("grasp.resources", "schemas", f"{name}.schema.json"))


def schema(name: str) -> dict[str, Any]:
    """The JSON Schema ``name`` (one of :data:`SCHEMAS`) as a dictionary."""
    return json.loads(schema_path(name).read_text(encoding="utf-8"))
