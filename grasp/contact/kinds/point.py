"""The ``"point"`` kind: force only, ``‖(f_x, f_y)‖ ≤ μ f_z`` (theory §5)."""

from __future__ import annotations

from typing import Any

from grasp.contact.kinds.registry import ContactKind, register
from grasp.contact.models import PointContact


def _build(mu: float, fingertip: Any, params: dict, where: str) -> PointContact:
    return PointContact(mu)


POINT = register(
    ContactKind(
        name="point",
        summary="a point contact with friction, no moment",
        cone="point",
        build=_build,
        needs_fingertip=False,
        equation="‖(f_x, f_y)‖ ≤ μ f_z",
    )
)
