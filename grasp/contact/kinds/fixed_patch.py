"""The ``"fixed_patch"`` and ``"fixed_patch_linear"`` kinds: a patch frozen at a force.

``"fixed_patch"``: ``‖(f_x, f_y, m_z/e)‖ ≤ μ f_z`` with the arm ``e`` of the fingertip's
patch at ``patch_force``; ``"fixed_patch_linear"``: ``‖f_t‖ ≤ μ f_z`` and
``|m_z| ≤ μ e f_z`` (theory §4-5).
"""

from __future__ import annotations

from typing import Any

from grasp.contact.fingertips import Hemicylinder
from grasp.contact.kinds.registry import ContactKind, Parameter, patch_torsion, register
from grasp.contact.models import FixedPatch

PATCH_FORCE = Parameter(
    "patch_force", "N", "normal force at which a fixed patch is frozen", required=True
)


def _builder(coupling: str):
    def build(mu: float, fingertip: Any, params: dict, where: str) -> FixedPatch:
        N = params["patch_force"]
        return FixedPatch(
            mu,
            float(fingertip.torsion_arm(N)),
            coupling,
            patch_force=N,
            width=float(fingertip.half_width(N)),
            length=fingertip.half_length if isinstance(fingertip, Hemicylinder) else None,
        )

    return build


FIXED_PATCH = register(
    ContactKind(
        name="fixed_patch",
        summary="the patch frozen at patch_force, elliptic limit surface",
        cone="ellipsoid",
        build=_builder("ellipsoid"),
        parameters=(PATCH_FORCE,),
        mujoco_torsion=patch_torsion,
        equation="‖(f_x, f_y, m_z/e)‖ ≤ μ f_z, e = e(patch_force)",
    )
)

FIXED_PATCH_LINEAR = register(
    ContactKind(
        name="fixed_patch_linear",
        summary="the patch frozen at patch_force, torsion bounded apart from sliding",
        cone="linear",
        build=_builder("linear"),
        parameters=(PATCH_FORCE,),
        batched=False,
        mujoco_torsion=patch_torsion,
        in_files=False,
        equation="‖(f_x, f_y)‖ ≤ μ f_z and |m_z| ≤ μ e f_z, e = e(patch_force)",
    )
)
