"""How one contact appears in the conic program: the :class:`ContactSpec` vocabulary.

A spec names a block of cones (:data:`KINDS`) and its numbers; each contact kind's
formulation (:mod:`grasp.solvers.formulations`) says which spec it takes in each role, and
:mod:`grasp.solvers.conic` turns specs into rows. This module imports neither.
"""

from __future__ import annotations

from dataclasses import dataclass

KINDS = ("point", "ellipsoid", "linear", "ccp", "relaxed")

#: Friction coefficients in this range keep the ``"ccp"`` restriction's cones in their
#: plain form (leg scale 1); outside it the legs are balanced by μ (:func:`leg_scale`).
PLAIN_MU_RANGE = (0.1, 10.0)


def leg_scale(mu: float) -> float:
    """The scale σ of the ``"ccp"`` cones' legs for friction coefficient ``mu``.

    The restriction's cones (:mod:`grasp.solvers.conic`) are written in ``ω = w/σ`` with
    the constant ``σ f̄``; any σ > 0 gives the same set. Their legs are of the sizes
    ``μ² f/σ`` and ``σ f``: balanced (both the friction force μ f) for ``σ = μ``, which is
    used outside :data:`PLAIN_MU_RANGE` (a pinch at μ = 1e6 would otherwise need the
    difference of two numbers 1e12 apart); inside it σ = 1, the plain form.
    """
    lo, hi = PLAIN_MU_RANGE
    return 1.0 if lo <= mu <= hi else float(mu)


@dataclass(frozen=True)
class ContactSpec:
    """How one contact appears in the conic program (values may change between solves).

    Attributes:
        kind: One of :data:`KINDS`.
        arm: Scaling arm ``e_s`` [m] of the torsion variable, ``m_z = e_s t``; for
            ``"ellipsoid"``/``"linear"`` it is the patch's torsion arm. 0 switches the
            torsion off (``m_z = 0``).
        tip_x: Hemicylinder: scale ``b`` [m] with ``m_x = b u_x`` and ``|u_x| ≤ f_z``.
        tip_y: Hemicylinder: scale ``s_y`` [m] with ``m_y = s_y u_y``.
        tip_slope: Hemicylinder: ``|u_y| ≤ tip_slope f_z + tip_offset`` (N).
        tip_offset: See ``tip_slope`` [N].
        fbar: ``"ccp"``: linearisation point ``f̄`` [N] (or a force scale in point mode).
        slope: ``"ccp"``: exponent ``g`` of the arm's lower bound ``e(f) ≥ e_s (f/f̄)^g``.
        point_mode: ``"ccp"``: the contact is restricted to a point contact (m_z = 0).
        couple_kappa: Hemicylinder: ``κ`` of the coupling rows (the contact wrench cone's,
            :func:`grasp.contact.patch.rectangle_coupling_rows` over ``b``) written with
            ``a = κ b``: ``s1 f_x + s2 κ f_y − μ(1+κ) f_z + σ(s1 μ u_x + s2 μ u_y
            + (e_s/b) t) + couple_offset ≤ 0``.
        couple_offset: See ``couple_kappa`` [N].
        couple_v: ``"ccp"`` hemicylinder: per sign ``s2 = +1, −1`` the coefficients of the
            unknowns ``v_s2 ≥ p_s2²/f_z`` (``p_s2 = μ f_z − s2 f_y``) in its coupling rows.
        couple_u: The same for the unknown ``u ≥ f̄²/f_z`` (one per sign).
        couple_fbar: ``f̄`` [N] of the cone ``u f_z ≥ f̄²`` (0: no bound on ``u``).
    """

    kind: str
    arm: float = 0.0
    tip_x: float = 0.0
    tip_y: float = 0.0
    tip_slope: float = 1.0
    tip_offset: float = 0.0
    fbar: float = 1.0
    slope: float = 0.0
    point_mode: bool = False
    couple_kappa: float = 0.0
    couple_offset: float = 0.0
    couple_v: tuple[float, float] = (0.0, 0.0)
    couple_u: tuple[float, float] = (0.0, 0.0)
    couple_fbar: float = 0.0
