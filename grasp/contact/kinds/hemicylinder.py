"""The ``"hemicylinder"`` kind: a hemicylinder's rectangle ``2a(f_z) × 2b`` (theory §4-5).

In MuJoCo the tip is a row of spheres with condim 3 (the row carries torsion and tipping),
so the kind has no torsional coefficient of its own there.
"""

from __future__ import annotations

from typing import Any

from grasp.contact.fingertips import Hemicylinder
from grasp.contact.kinds.registry import ContactKind, register
from grasp.contact.models import HemicylinderPatch
from grasp.errors import ValidationError


def _build(mu: float, fingertip: Any, params: dict, where: str) -> HemicylinderPatch:
    if not isinstance(fingertip, Hemicylinder):
        raise ValidationError(
            where, "hemicylinder", "a Hemicylinder fingertip for the hemicylinder model"
        )
    return HemicylinderPatch(mu, fingertip)


HEMICYLINDER = register(
    ContactKind(
        name="hemicylinder",
        summary="a hemicylinder's growing rectangle, with tipping limits",
        cone="hemicylinder",
        build=_build,
        mujoco_torsion=None,
        mujoco_row=True,
        in_files=False,
        equation=(
            "‖(f_x, f_y, m_z/e(f_z))‖ ≤ μ f_z, |m_x| ≤ b f_z, |m_y| ≤ a(f_z) f_z, "
            "and the rectangle's contact wrench cone (Caron et al. 2015)"
        ),
    )
)
