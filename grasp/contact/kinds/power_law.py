"""The ``"power_law"`` kind: the disk ``a = c f_z^γ`` of a hemisphere (theory §4-5).

With a hemicylinder fingertip the same name gives the hemicylinder's rectangle
(:mod:`grasp.contact.kinds.hemicylinder`), as files have always read it.
"""

from __future__ import annotations

from typing import Any

from grasp.contact.fingertips import Hemicylinder
from grasp.contact.kinds.registry import ContactKind, patch_torsion, register
from grasp.contact.models import ContactModel, HemicylinderPatch, PowerLawPatch


def _build(mu: float, fingertip: Any, params: dict, where: str) -> ContactModel:
    if isinstance(fingertip, Hemicylinder):
        return HemicylinderPatch(mu, fingertip)
    return PowerLawPatch(mu, fingertip)


POWER_LAW = register(
    ContactKind(
        name="power_law",
        summary="a hemisphere's growing disk",
        cone="power_law",
        build=_build,
        mujoco_torsion=patch_torsion,
        equation="‖(f_x, f_y, m_z/e(f_z))‖ ≤ μ f_z, e(f_z) = c_k c f_z^γ",
    )
)
