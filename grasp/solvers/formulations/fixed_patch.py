"""A patch of fixed size: ``‖(f_t, m_z/e)‖ ≤ μ f_z`` (ellipsoid) or its linear twin; convex.

The formulation of the cone families ``"ellipsoid"`` and ``"linear"`` (one instance each,
:mod:`grasp.solvers.formulations`): every kind of those families (``fixed_patch``,
``fixed_patch_linear``, ``linear_torsion``) gives its constant torsion arm as ``model.arm``
[m].
"""

from __future__ import annotations

import functools
from typing import Any

from grasp.solvers.formulations.base import Formulation
from grasp.solvers.spec import ContactSpec


@functools.lru_cache(maxsize=256)
def fixed_patch_spec(coupling: str, arm: float) -> ContactSpec:
    """The (memoised) spec of a fixed patch with torsion arm ``arm`` [m]."""
    return ContactSpec("ellipsoid" if coupling == "ellipsoid" else "linear", arm=arm)


class FixedPatchFormulation(Formulation):
    """The ellipsoidal limit surface with a constant arm (or the linear coupling).

    Attributes:
        coupling: ``"ellipsoid"`` or ``"linear"``: the cone family this instance serves.
    """

    def __init__(self, coupling: str = "ellipsoid") -> None:
        self.coupling = coupling

    def convex_spec(self, model: Any, name: str = "") -> ContactSpec:
        """The ellipsoid (or linear) cone at the patch's arm."""
        return fixed_patch_spec(self.coupling, model.arm)

    def casadi_rows(self, model: Any, v: Any, fz: Any, tangential: Any, e_ref: float) -> list:
        """The smoothed ellipsoid, or the cone and ``|m_z| ≤ μ e f_z`` (linear)."""
        import casadi as ca

        ratio = e_ref / self.casadi_arm(model, fz)
        if self.coupling == "linear":
            return [
                model.mu * fz - ca.sqrt(tangential),
                fz * model.mu - ratio * v[5],
                fz * model.mu + ratio * v[5],
            ]
        return [model.mu * fz - ca.sqrt(tangential + (ratio * v[5]) ** 2)]

    def cvxpy_kind(self, model: Any) -> str:
        """``"fixed_patch"`` (the ellipsoid) or ``"fixed_patch_linear"``: the cvxpy cones."""
        return "fixed_patch" if self.coupling == "ellipsoid" else "fixed_patch_linear"

    def cvxpy_cones(self, mu: Any, rho: Any, f: Any, t: Any, i: int) -> list:
        """``‖(f_x, f_y, ρ t)‖ ≤ μ f_z``; linear: the cone and ``|ρ t| ≤ μ f_z``."""
        import cvxpy as cp

        fz = f[i, 2]
        if self.coupling == "ellipsoid":
            return [cp.SOC(mu * fz, cp.hstack([f[i, 0], f[i, 1], rho * t[i]]))]
        return [cp.SOC(mu * fz, f[i, :2]), cp.abs(rho * t[i]) <= mu * fz]

    def closure_cones(
        self, model: Any, v: Any, idx: dict, f: Any, ft: Any, t: Any, L: float
    ) -> tuple[list[Any], str]:
        """The ellipsoid, or the cone and the torsion bound (linear), margin ``t``."""
        import cvxpy as cp

        mz = v[idx[5]] * L / model.arm  # m_z / e
        if self.coupling == "ellipsoid":
            cons = [cp.SOC(model.mu * f - t, cp.hstack([ft, mz]))]
            return cons, f"{model.name}: |(f_t, m_z/e)| <= mu f_z"
        cons = [cp.SOC(model.mu * f - t, ft), cp.abs(mz) <= model.mu * f - t]
        return cons, f"{model.name}: |f_t| <= mu f_z, |m_z| <= mu e f_z"

    def slip_load(self, model: Any, w: Any, e: float) -> float:
        """The ellipsoid norm, or ``max(‖f_t‖, |m_z|/e)`` (linear)."""
        import math

        if self.coupling == "linear":
            return max(math.hypot(w[0], w[1]), abs(w[5]) / e)
        return super().slip_load(model, w, e)

    def arm_arrays(self, model: Any, f: Any) -> tuple[Any, Any] | None:
        """The constant arm (none for the linear coupling)."""
        import numpy as np

        if self.coupling == "linear":
            return None
        return np.full(np.shape(f), model.arm), np.zeros(np.shape(f))

    def polish_constants(self, model: Any) -> tuple[float, float] | None:
        """``(0, e)`` for the ellipsoid; the linear coupling is not polished."""
        return (0.0, model.arm) if self.coupling == "ellipsoid" else None
