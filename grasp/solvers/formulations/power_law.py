"""A hemisphere's disk ``a = c f^γ``: torsion arm ``e(f) = c_k c f^γ`` (theory §5); not convex."""

from __future__ import annotations

import math
from typing import Any

from grasp.solvers.formulations.base import MAX_SLOPE, Formulation, power_law_in_force_units
from grasp.solvers.formulations.fixed_patch import fixed_patch_spec
from grasp.solvers.spec import ContactSpec, leg_scale

#: Smallest scaling arm [m] of the free torsion in the relaxed outer approximation.
RELAXED_ARM = 1e-3


class PowerLawFormulation(Formulation):
    """The ellipsoidal limit surface with the arm ``e(f) = coefficient · f^γ``."""

    def in_force_units(self, model: Any, alpha: float) -> Any:
        """The patch law rewritten for ``N' = α N``."""
        return power_law_in_force_units(model, alpha)

    def relaxed_spec(self, model: Any) -> ContactSpec:
        """Unlimited torsion.

        The arm only scales the free torsion variable; it is kept at 1 mm or more, since a
        tiny patch's ``e(1 N)`` (1e-19 m for R = 1e-30 m) would make the program's torsion
        column vanish numerically and the outer approximation falsely infeasible.
        """
        arm = max(model.torsion_arm(1.0), RELAXED_ARM)
        return ContactSpec("relaxed", arm=arm, tip_x=0.0, tip_y=0.0)

    def frozen_spec(self, model: Any, f_top: float) -> ContactSpec:
        """The fixed patch at ``e(f_top)`` (the relaxation for an infinite ``f_top``)."""
        if not math.isfinite(f_top):
            return self.relaxed_spec(model)
        return fixed_patch_spec("ellipsoid", model.torsion_arm(max(float(f_top), 0.0)))

    def frozen_guess_spec(self, model: Any, f_ref: float) -> ContactSpec:
        """``‖(f_t, m_z/e(f_ref))‖ ≤ μ f`` in the restriction's form."""
        return ContactSpec("ccp", arm=model.torsion_arm(f_ref), fbar=f_ref)

    def point_spec(self, model: Any, floor: float) -> ContactSpec:
        """Point mode with the arm exponent γ."""
        slope = min(model.gamma, MAX_SLOPE)
        return ContactSpec("ccp", tip_x=0.0, fbar=floor, slope=slope, point_mode=True)

    def restriction_spec(
        self, model: Any, fbar: float, floor: float, fy: float = 0.0
    ) -> ContactSpec:
        """``e(f) ≥ e(f̄)(f/f̄)^γ`` (sequential.py, Eq. 2); point mode at or below ``floor``."""
        if fbar <= floor:
            return self.point_spec(model, floor)
        e = model.torsion_arm(fbar)
        return ContactSpec("ccp", arm=e, fbar=fbar, slope=min(model.gamma, MAX_SLOPE))

    def closure_cones(
        self, model: Any, v: Any, idx: dict, f: Any, ft: Any, t: Any, L: float
    ) -> tuple[list[Any], str]:
        """``‖f_t‖ ≤ μ f_z - t`` with ``m_z`` free: the limit of the cone at large forces.

        Force closure asks which wrench directions some forces resist; the torsion limit
        ``μ c_k c f^(1+γ)`` grows faster than the force, so along any direction with
        ``f_z > 0`` scaled up the torsion bound is eventually slack (the recession cone).
        """
        import cvxpy as cp

        return [cp.SOC(model.mu * f - t, ft)], f"{model.name}: |f_t| <= mu f_z, m_z free"

    def casadi_arm(self, model: Any, f: Any) -> Any:
        """``coefficient · f^γ``."""
        return model.coefficient * f**model.gamma

    def arm_arrays(self, model: Any, f: Any) -> tuple[Any, Any]:
        """``coefficient f^γ`` and ``γ/f``."""
        return model.coefficient * f**model.gamma, model.gamma / f

    def polish_constants(self, model: Any) -> tuple[float, float]:
        """``(γ, coefficient)``."""
        return model.gamma, model.coefficient

    def power_constants(self, model: Any) -> tuple[float, ...]:
        """``(c_k c, γ, μ²/σ, (μ²/σ)(1+2g), √(2g), √(1−2g), 2g μ²/σ, σ)``.

        ``g = min(γ, MAX_SLOPE)``; σ = :func:`~grasp.solvers.spec.leg_scale` of μ (the
        restriction's cones, :func:`grasp.solvers.conic.spec_arrays`).
        """
        g2 = 2.0 * min(model.gamma, MAX_SLOPE)
        sigma = leg_scale(model.mu)
        mu2 = model.mu * model.mu / sigma
        return (
            model.coefficient,
            model.gamma,
            mu2,
            mu2 * (1.0 + g2),
            math.sqrt(g2),
            math.sqrt(max(1.0 - g2, 0.0)),
            mu2 * g2,
            sigma,
        )
