"""The ``"linear_torsion"`` kind: a constant torsional coefficient μ_t, as MuJoCo assumes.

The soft contact of MuJoCo's elliptic cone with ``condim = 4`` (and of Dexonomy): the
torsion capacity grows linearly with the normal force, ``|m_z| ≤ μ_t f_z``, coupled with
sliding in the ellipsoid (MuJoCo documentation, "Contact"; theory §4-5 for the limit
surface)

    ‖(f_x/μ, f_y/μ, m_z/μ_t)‖ ≤ f_z,        (LT)

i.e. ``‖(f_x, f_y, m_z/e)‖ ≤ μ f_z`` with the constant torsion arm ``e = μ_t/μ`` [m]. (LT)
is a second-order cone: the solvers take it as the ``"ellipsoid"`` cone family (the fixed
patch's cone at arm e), convex, in the batched engine, and a MuJoCo scene gives the pair
``condim = 4`` with torsional friction μ_t. In a file::

    [fingertip]
    model = "linear_torsion"
    torsion_coefficient = 0.002   # μ_t [m]

A contact's ``friction_safety_factor`` k divides μ_t like μ (both are friction), so the arm
``e`` is unchanged by k. This file is the whole kind (plus its line in
:mod:`grasp.contact.kinds`); its test is ``tests/contact/test_linear_torsion.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from grasp import _validation as check
from grasp.contact.kinds.registry import ContactKind, Parameter, register
from grasp.contact.models import ContactModel, friction_coefficient


@dataclass(frozen=True)
class LinearTorsion(ContactModel):
    """The elliptic cone (LT) of the module docstring, constant μ_t.

    Attributes:
        mu: Friction coefficient μ (dimensionless, > 0).
        torsion_coefficient: Torsional friction coefficient μ_t [m], > 0:
            ``m_max = μ_t f_z``.
    """

    mu: float
    torsion_coefficient: float
    name: ClassVar[str] = "linear_torsion"
    selection: ClassVar[tuple[int, ...]] = (0, 1, 2, 5)
    convex: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", friction_coefficient("friction", self.mu))
        mt = check.positive("torsion_coefficient", self.torsion_coefficient, "m")
        object.__setattr__(self, "torsion_coefficient", mt)

    @property
    def arm(self) -> float:
        """The constant torsion arm ``e = μ_t/μ`` [m] of (LT)."""
        return self.torsion_coefficient / self.mu

    def torsion_arm(self, f_z: float) -> float:
        """``e = μ_t/μ`` [m], whatever the force."""
        return self.arm

    def ellipsoid_arm(self) -> float:
        """``e = μ_t/μ`` [m]: (LT) is the ellipsoid at a constant arm."""
        return self.arm

    def _violation(self, w: list[float]) -> float:
        """``max(0, ‖(f_x, f_y, m_z/e)‖ - μ f_z, -f_z, stray)`` [N] (torsion over e)."""
        fx, fy, fz, mx, my, mz = w
        e = self.arm
        t = mz / e
        v = math.sqrt(fx * fx + fy * fy + t * t) - self.mu * fz
        return max(0.0, v, -fz, max(abs(mx), abs(my)) / e)

    def describe(self) -> str:
        """One-line human description."""
        return f"linear_torsion (mu = {self.mu:g}, mu_t = {self.torsion_coefficient:g} m)"


def _build(mu: float, fingertip: Any, params: dict, where: str) -> LinearTorsion:
    return LinearTorsion(mu, params["torsion_coefficient"])


def mujoco_torsion(model: Any, friction: float, normal_force: float) -> float:
    """μ_t [m] at the contact's nominal friction: ``friction · e`` (= μ_t when k = 1)."""
    return float(friction * model.arm)


LINEAR_TORSION = register(
    ContactKind(
        name="linear_torsion",
        summary="a constant torsional coefficient mu_t, MuJoCo's condim 4",
        cone="ellipsoid",
        build=_build,
        parameters=(
            Parameter(
                "torsion_coefficient",
                "m",
                "torsional friction coefficient mu_t of linear_torsion (|m_z| <= mu_t f_z)",
                required=True,
                friction_scaled=True,
            ),
        ),
        needs_fingertip=False,
        mujoco_torsion=mujoco_torsion,
        equation="‖(f_x/μ, f_y/μ, m_z/μ_t)‖ ≤ f_z",
    )
)
