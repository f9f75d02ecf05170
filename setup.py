"""Packaging hook: the repository's top-level data folders become package data.

``pyproject.toml`` holds the project's metadata. This file adds what it cannot state: the
top-level ``problems/`` and ``hands/`` folders (kept where they are) are mapped into the
package as ``grasp.resources.problems`` and ``grasp.resources.hands``, so a wheel ships them
and an editable install finds them in the checkout (``grasp/resources/__init__.py``).
"""

from setuptools import find_packages, setup

#: Package name -> repository folder, for the data folders that live outside ``grasp/``.
BUNDLED = {
    "grasp.resources.problems": "problems",
    "grasp.resources.hands": "hands",
}

setup(
    packages=find_packages(include=["grasp", "grasp.*"]) + list(BUNDLED),
    package_dir=BUNDLED,
)
