"""A hemicylinder's rectangle ``2a(f) × 2b``: torsion and tipping (theory §4-5); not convex."""

from __future__ import annotations

import math
from typing import Any

from grasp.contact import patch
from grasp.solvers.formulations.base import (
    MAX_SLOPE,
    Formulation,
    PolishLaw,
    power_law_in_force_units,
)
from grasp.solvers.formulations.power_law import RELAXED_ARM
from grasp.solvers.spec import ContactSpec

#: Coefficient of the restriction's unknowns ``v_±``, ``u`` in the coupling rows where
#: they carry no bound (point mode, the frozen guess): it keeps them bounded in the conic
#: program (``v_± ≤ 4μ² f_z`` makes the term at most 4e-9 μ² f_z).
IDLE_COUPLING = 1e-9

#: Step in ``ln f`` of :meth:`HemicylinderPatch.arm_log_slope`'s central difference.
_LOG_STEP = 1e-4


def _fast_arm(model: Any, clamp: bool = True) -> Any:
    """``model.torsion_arm`` as a callable of a float force [N] -> float [m], bit for bit.

    The Hertz rectangle's arm ``b · ratio(c f^γ / b)`` with the same floating-point
    operations as :meth:`grasp.contact.fingertips.Hemicylinder.torsion_arm` (the 96-point
    Gauss rule of :func:`grasp.contact.patch.rectangle_torsion_ratios`, its ``(1, 96) @ w``
    product), without the array API's checks: a fourth of its time, which was a third of
    a one-by-one hemicylinder solve. ``clamp=False`` gives the fingertip's own arm (no
    floor on ``f``, for ``f > 0``). Other models or pressures get their own method.
    """
    from grasp.contact.fingertips import Hemicylinder
    from grasp.contact.models import MIN_PATCH_FORCE, HemicylinderPatch
    from grasp.contact.power_law import PowerLaw

    tip = getattr(model, "fingertip", None)
    if not (
        type(model).torsion_arm is HemicylinderPatch.torsion_arm
        and type(tip).torsion_arm is Hemicylinder.torsion_arm
        and type(tip.law).half_width is PowerLaw.half_width
        and patch.pressure_exponent(tip.pressure) == 2.0
    ):
        torsion_arm = model.torsion_arm if clamp else tip.torsion_arm
        return lambda f: float(torsion_arm(f))
    import numpy as np

    c, g, b = tip.law.c, tip.law.gamma, tip.half_length
    t, w = patch._gauss_sine_nodes(96)
    bb = b * b
    scale = 2.0 * b * b * math.pi / 4.0
    floor = MIN_PATCH_FORCE if clamp else 0.0

    def arm(f: float) -> float:
        a = c * np.power(max(float(f), floor), g)
        if not a > 0.0:
            return 0.5 * b
        x = (a * t)[None, :]
        d = np.sqrt(x * x + bb)
        return float(b * ((b * d + x * x * np.log((b + d) / x)) @ w / scale)[0])

    return arm


def _arm_and_slope(model: Any, f: float) -> tuple[float, float]:
    """``(model.torsion_arm(f), model.arm_log_slope(f))`` by :func:`_fast_arm` [m, 1]."""
    from grasp.contact.models import MIN_PATCH_FORCE, HemicylinderPatch

    if type(model).arm_log_slope is not HemicylinderPatch.arm_log_slope:
        return model.torsion_arm(f), model.arm_log_slope(f)
    tip_arm = _fast_arm(model, clamp=False)
    f = max(float(f), MIN_PATCH_FORCE)
    hi, lo = tip_arm(f * math.exp(_LOG_STEP)), tip_arm(f * math.exp(-_LOG_STEP))
    return tip_arm(f), max(0.0, math.log(hi / lo) / (2.0 * _LOG_STEP))


class HemicylinderFormulation(Formulation):
    """Ellipsoid in ``(f_t, m_z/e(f))``, ``|m_x| ≤ b f``, ``|m_y| ≤ a(f) f``."""

    tipping = True
    polish_arm_is_cheap = False  # the Hertz rectangle's arm is a 96-point Gauss rule

    def arm_of_float(self, model: Any) -> Any:
        """``model.torsion_arm`` over floats, bit for bit, faster (:func:`_fast_arm`)."""
        return _fast_arm(model)

    def in_force_units(self, model: Any, alpha: float) -> Any:
        """The patch law rewritten for ``N' = α N``."""
        return power_law_in_force_units(model, alpha)

    def relaxed_spec(self, model: Any) -> ContactSpec:
        """Unlimited torsion and free ``m_y``."""
        b = model.half_length
        arm = max(model.torsion_arm(1.0), RELAXED_ARM)  # a scaling only (power_law.py)
        return ContactSpec("relaxed", arm=arm, tip_x=b, tip_y=b)

    def frozen_spec(self, model: Any, f_top: float) -> ContactSpec:
        """The rectangle frozen at ``a(f_top)``: outer for ``f ≤ f_top``."""
        if not math.isfinite(f_top):
            return self.relaxed_spec(model)
        f_top = max(float(f_top), 0.0)
        b = model.half_length
        e = _fast_arm(model)(f_top)
        kappa = model.half_width(f_top) / b  # the coupling rows loosen as a grows: outer
        return ContactSpec(
            "ellipsoid", arm=e, tip_x=b, tip_y=b, tip_slope=kappa, couple_kappa=kappa
        )

    def frozen_guess_spec(self, model: Any, f_ref: float) -> ContactSpec:
        """The rectangle at ``a(f_ref)`` in the restriction's form."""
        e = _fast_arm(model)(f_ref)
        b = model.half_length
        kappa = model.half_width(f_ref) / b
        return ContactSpec(
            "ccp",
            arm=e,
            tip_x=b,
            tip_y=b,
            tip_slope=kappa,
            fbar=f_ref,
            couple_kappa=kappa,
            couple_v=(IDLE_COUPLING, IDLE_COUPLING),
            couple_u=(IDLE_COUPLING, IDLE_COUPLING),
        )

    def point_spec(self, model: Any, floor: float) -> ContactSpec:
        """Point mode (slope 1/4), ``|m_x| ≤ b f`` kept; the coupling rows with ``a = 0``."""
        b = model.half_length
        return ContactSpec(
            "ccp",
            tip_x=b,
            fbar=floor,
            slope=min(0.25, MAX_SLOPE),
            point_mode=True,
            couple_v=(IDLE_COUPLING, IDLE_COUPLING),
            couple_u=(IDLE_COUPLING, IDLE_COUPLING),
        )

    def restriction_spec(
        self, model: Any, fbar: float, floor: float, fy: float = 0.0
    ) -> ContactSpec:
        """Arm bound with the log-slope of ``e`` at ``f̄``, ``|m_y|`` under the tangent of a f.

        The coupling rows (:func:`grasp.contact.patch.rectangle_coupling_rows` over b) hold
        ``a(f)`` in the term ``−κ(f) p``, ``κ = a/b = κ̄ r^γ``, ``r = f/f̄``,
        ``p = μ f_z − s2 f_y ≥ 0``. Two bounds, each tight at ``f = f̄``, ``p = p̄`` (the
        linearisation point, ``f_y`` its tangential force along the axis) with the same
        gradient, give a lower bound of ``κ(f) p`` that is concave:

        - ``r^γ ≥ 1 + γ − γ/r`` (equal at r = 1, where its derivative in r changes sign),
          so ``κ(f) p ≥ κ̄ ((1+γ) p − γ f̄ p/f)``;
        - AM–GM, ``p/f ≤ (p²/(β f) + β/f)/2`` with ``β = p̄`` (equal where ``p = β``).

        With the unknowns ``v_s2 ≥ p_s2²/f`` and ``u ≥ f̄²/f`` (rotated cones) the rows get
        ``s2 κ̄(1+γ) f_y − μ κ̄(1+γ) f_z + (κ̄γ f̄/(2β)) v_s2 + (κ̄γβ/(2f̄)) u`` for the
        ``a`` terms: every point satisfies the exact rows (an inner restriction), and at a
        fixed point the restriction has their value and gradient.
        """
        if fbar <= floor:
            return self.point_spec(model, floor)
        e, log_slope = _arm_and_slope(model, fbar)
        g = model.gamma
        b = model.half_length
        kappa = model.fingertip.law.c * fbar**g / b
        mu = model.mu
        # β = p̄ per sign s2 = +1, −1, floored so that a contact at its cone's edge keeps
        # finite coefficients (any β > 0 gives an inner bound)
        beta = [max(mu * fbar - s2 * fy, 1e-3 * mu * fbar) for s2 in (1.0, -1.0)]
        cv = tuple(kappa * g * fbar / (2.0 * bt) for bt in beta)
        cu = tuple(kappa * g * bt / (2.0 * fbar) for bt in beta)
        return ContactSpec(
            "ccp",
            arm=e,
            tip_x=b,
            tip_y=b,
            tip_slope=kappa * (1.0 + g),
            tip_offset=-kappa * g * fbar,
            fbar=fbar,
            slope=min(log_slope, MAX_SLOPE),
            couple_kappa=kappa * (1.0 + g),
            couple_v=(cv[0], cv[1]),
            couple_u=(cu[0], cu[1]),
            couple_fbar=fbar,
        )

    def arm_arrays(self, model: Any, f: Any) -> tuple[Any, Any]:
        """The rectangle's arm and its log-slope over ``f``, element by element."""
        import numpy as np

        e = np.vectorize(model.torsion_arm)(f)
        return e, np.vectorize(model.arm_log_slope)(f) / f

    def casadi_arm(self, model: Any, f: Any) -> Any:
        """``e(f) = b · ratio(a(f)/b)`` (:func:`grasp.contact.patch.rectangle_torsion_arm`)."""
        tip = model.fingertip
        a = tip.law.c * f**tip.gamma
        return patch.rectangle_torsion_arm(a, tip.half_length, tip.pressure)

    def casadi_rows(self, model: Any, v: Any, fz: Any, tangential: Any, e_ref: float) -> list:
        """The ellipsoid, the tipping bounds and the coupling rows.

        Tipping ``|u_x| ≤ f``, ``|u_y| ≤ a(f) f / b``; the eight coupling rows of
        :func:`grasp.contact.patch.rectangle_coupling_rows` at the exact ``a(f)``, over ``b``.
        """
        rows = super().casadi_rows(model, v, fz, tangential, e_ref)
        a_f = model.fingertip.law.c * fz**model.gamma
        bb = model.half_length
        w = (v[0], v[1], fz, bb * v[3], bb * v[4], e_ref * v[5])
        coupling = [
            -sum(c * x for c, x in zip(row, w, strict=True)) / bb
            for row in patch.rectangle_coupling_rows(a_f, bb, model.mu)
        ]
        return rows + [fz - v[3], fz + v[3], a_f * fz / bb - v[4], a_f * fz / bb + v[4], *coupling]

    def closure_cones(
        self, model: Any, v: Any, idx: dict, f: Any, ft: Any, t: Any, L: float
    ) -> tuple[list[Any], str]:
        """``‖f_t‖ ≤ μ f_z``, ``|m_x| ≤ b f_z`` (margin ``t``); ``m_y``, ``m_z`` free."""
        import cvxpy as cp

        b = model.half_length
        cons = [cp.SOC(model.mu * f - t, ft), cp.abs(v[idx[3]] * L / b) <= f - t]
        return cons, "hemicylinder: |f_t| <= mu f_z, |m_x| <= b f_z, m_y, m_z free"

    def polish_law(self, model: Any) -> PolishLaw | None:
        """``(c, γ, b)`` of ``a = c f^γ``, the zero-force arm ``b/2`` (a line contact).

        None for pressures other than Hertz and uniform (no symbolic arm).
        """
        tip = model.fingertip
        k = patch.pressure_exponent(tip.pressure)
        if k != 2.0 and not math.isinf(k):
            return None
        b = tip.half_length
        form = "rectangle-uniform" if math.isinf(k) else "rectangle-hertz"
        return PolishLaw(form, (tip.law.c, tip.gamma, b), 0.5 * b, True, True)

    def polish_arm(self, form: str, f: Any, params: Any) -> Any:
        """``b · ratio(a(f)/b)`` (:func:`grasp.contact.patch.rectangle_torsion_arm`)."""
        pressure = "uniform" if form == "rectangle-uniform" else "hertz"
        return patch.rectangle_torsion_arm(params[0] * f ** params[1], params[2], pressure)

    def polish_arm_derivatives(self, form: str, f: Any, params: Any) -> tuple[Any, Any, Any]:
        """``(e, e', e'')`` in f; for Hertz from the Gauss rule's own derivatives.

        Each node of :func:`grasp.contact.patch.rectangle_torsion_arm` contributes
        ``T(x) = b d + x² ln((b+d)/x)``, ``d = √(x² + b²)``, ``x = a t_j``, whose derivatives
        are ``T' = 2x ln((b+d)/x)`` and ``T'' = 2 ln((b+d)/x) − 2b/d``; then the chain rule
        through ``a = c f^γ``. About a seventh of the operations of the AD expression.
        """
        if form != "rectangle-hertz":
            return super().polish_arm_derivatives(form, f, params)
        import casadi as ca

        c, g, b = params[0], params[1], params[2]
        a = c * f**g
        nodes, weights = patch._gauss_sine_nodes(96)
        s0 = s1 = s2 = 0
        for tj, wj in zip(nodes.tolist(), weights.tolist(), strict=True):
            x = a * tj
            d = ca.sqrt(x * x + b * b)
            log = ca.log((b + d) / x)
            s0 = s0 + wj * (b * d + x * x * log)
            s1 = s1 + (wj * tj) * (2.0 * x * log)
            s2 = s2 + (wj * tj * tj) * (2.0 * log - 2.0 * b / d)
        norm = b * math.pi / 2.0
        e, e_a, e_aa = s0 / norm, s1 / norm, s2 / norm
        a_f = g * a / f
        a_ff = g * (g - 1.0) * a / (f * f)
        return e, e_a * a_f, e_aa * a_f * a_f + e_a * a_ff

    def polish_coupling(self, form: str, f: Any, params: Any, mu: Any, w: Any) -> list:
        """The eight coupling rows over ``b`` [N] at the exact ``a(f) = c f^γ``.

        :func:`grasp.contact.patch.rectangle_coupling_rows`.
        """
        c, g, b = params[0], params[1], params[2]
        return [
            sum(ci * wi for ci, wi in zip(row, w, strict=True)) / b
            for row in patch.rectangle_coupling_rows(c * f**g, b, mu)
        ]

    def polish_tipping(self, form: str, f: Any, params: Any) -> tuple[Any, Any]:
        """``(f, a(f) f / b)``: ``|m_x| ≤ b f``, ``|m_y| ≤ a(f) f``."""
        return f, params[0] * f ** params[1] * f / params[2]
