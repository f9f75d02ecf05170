"""Packaging hook: the repository's top-level data folders become package data.

``pyproject.toml`` holds the project's metadata. This file adds what it cannot state: the
top-level ``problems/`` and ``hands/`` folders (kept where they are) are mapped into the
package as ``grasp.resources.problems`` and ``grasp.resources.hands``, so a wheel ships them
and an editable install finds them in the checkout (``grasp/resources/__init__.py``).

Their data-only subfolders (one per hand, ``problems/studies``, ``problems/meshes``,
``grasp/resources/schemas``) are listed as packages too, so setuptools installs them without
its "package would be ignored" warnings; ``pyproject.toml`` names the files each holds
(``problems/meshes`` also ships ``make_meshes.py``, the script that made its meshes).
"""

from pathlib import Path

from setuptools import find_packages, setup

#: Package name -> repository folder, for the data folders that live outside ``grasp/``.
BUNDLED = {
    "grasp.resources.problems": "problems",
    "grasp.resources.hands": "hands",
}

#: Folders of data files only (no ``__init__.py``), as package names.
DATA = [
    "grasp.resources.schemas",
    "grasp.resources.problems.studies",
    "grasp.resources.problems.meshes",
] + [f"grasp.resources.hands.{d.name}" for d in sorted(Path("hands").iterdir()) if d.is_dir()]

setup(
    packages=find_packages(include=["grasp", "grasp.*"]) + list(BUNDLED) + DATA,
    package_dir=BUNDLED,
)
