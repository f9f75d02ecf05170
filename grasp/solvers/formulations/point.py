"""Point contact with friction: ``‖(f_x, f_y)‖ ≤ μ f_z`` (theory §5); convex."""

from __future__ import annotations

from typing import Any

from grasp.solvers.formulations.base import Formulation
from grasp.solvers.spec import ContactSpec

_POINT = ContactSpec("point")


class PointFormulation(Formulation):
    """A friction cone, no moment."""

    def convex_spec(self, model: Any, name: str = "") -> ContactSpec:
        """The friction cone."""
        return _POINT

    def casadi_rows(self, model: Any, v: Any, fz: Any, tangential: Any, e_ref: float) -> list:
        """``μ f_z - √(f_x² + f_y² + δ²) ≥ 0``."""
        import casadi as ca

        return [model.mu * fz - ca.sqrt(tangential)]

    def cvxpy_kind(self, model: Any) -> str:
        """``"point"``."""
        return "point"

    def cvxpy_cones(self, mu: Any, rho: Any, f: Any, t: Any, i: int) -> list:
        """``‖(f_x, f_y)‖ ≤ μ f_z`` and no torsion (``t = 0``)."""
        import cvxpy as cp

        return [cp.SOC(mu * f[i, 2], f[i, :2]), t[i] == 0]

    def closure_cones(
        self, model: Any, v: Any, idx: dict, f: Any, ft: Any, t: Any, L: float
    ) -> tuple[list[Any], str]:
        """``‖f_t‖ ≤ μ f_z - t``."""
        import cvxpy as cp

        return [cp.SOC(model.mu * f - t, ft)], "point: |f_t| <= mu f_z"

    def polish_constants(self, model: Any) -> tuple[float, float]:
        """No torsion: ``(0, 1)``."""
        return 0.0, 1.0
