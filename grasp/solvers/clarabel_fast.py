"""Old name of :mod:`grasp.solvers.clarabel` (the Clarabel backend); every name forwards."""

from typing import Any

from grasp.solvers import clarabel as _clarabel


def __getattr__(name: str) -> Any:
    return getattr(_clarabel, name)
