"""What every contact kind provides to the solvers (the :class:`Formulation` protocol).

A solver asks a contact's formulation (:func:`grasp.solvers.formulations.formulation_of`)
how the contact enters a program; it never asks what the contact's model is. The roles:

- conic specs (:class:`~grasp.solvers.spec.ContactSpec`): the exact convex form
  (:meth:`convex_spec`, convex kinds only), the outer relaxation (:meth:`relaxed_spec`), the
  patch frozen at a force (:meth:`frozen_spec`, an outer approximation below that force;
  :meth:`frozen_guess_spec`, the sequential method's starting guess), and the sequential
  method's inner restrictions (:meth:`restriction_spec`, :meth:`point_spec`);
- CasADi rows of the exact constraints (:meth:`casadi_rows`, used by IPOPT) and the torsion
  arm as an expression (:meth:`casadi_arm`);
- the cvxpy model's cones (:meth:`cvxpy_kind`), the force-closure cones
  (:meth:`closure_cones`), the friction load of a slip margin (:meth:`slip_load`) and the
  constants of the Newton polish (:meth:`polish_constants`).

A convex kind returns its :meth:`convex_spec` in every conic role (base-class default).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from grasp.errors import SolverError
from grasp.solvers.spec import ContactSpec

#: Largest exponent ``g`` of the restriction's arm bound (the cone needs ``2g < 1``).
MAX_SLOPE = 0.5 - 1e-9


@dataclass(frozen=True)
class PolishLaw:
    """How the Newton polish (:mod:`grasp.solvers.polish`) writes one contact's exact limits.

    Attributes:
        form: The form of the symbolic arm (with the formulation, part of the key of the
            polish's compiled function; contacts of one form share it).
        params: Three numbers the symbolic arm and tipping limits take as inputs
            (:meth:`Formulation.polish_arm`, :meth:`Formulation.polish_tipping`).
        zero_arm: The torsion arm ``lim e(f)`` as ``f → 0`` [m] (0 if the torsion capacity
            vanishes to first order, as for a power-law disk): the feasible directions of a
            released contact are ``‖(f_t, m_z/zero_arm)‖ ≤ μ f_z``.
        torsion: Whether the contact transmits ``m_z``.
        tipping: Whether it transmits ``m_x, m_y`` (variables ``u = m/b``, limits
            ``|u_x| ≤ lim_x(f)``, ``|u_y| ≤ lim_y(f)``).
    """

    form: str
    params: tuple[float, float, float]
    zero_arm: float
    torsion: bool
    tipping: bool = False


#: The ``"power"`` polish laws made so far, by their numbers (:meth:`Formulation.polish_law`).
_POWER_LAWS: dict[tuple, PolishLaw] = {}


class Formulation:
    """How one contact kind enters the solvers. Subclasses: one per model type, one file each.

    Attributes:
        tipping: Whether the kind transmits tipping moments ``m_x, m_y`` (then the conic
            program has the variables ``u_x = m_x/b``, ``u_y = m_y/s_y``).
        polish_arm_is_cheap: Whether the polish writes :meth:`polish_arm` inline.
    """

    tipping: ClassVar[bool] = False

    #: Whether :meth:`polish_arm` is a short expression (written inline in the polish's
    #: KKT system) rather than an expensive one (entered through its value and
    #: derivatives at the current point).
    polish_arm_is_cheap: ClassVar[bool] = True

    # --- conic specs ------------------------------------------------------------------

    def convex_spec(self, model: Any, name: str = "") -> ContactSpec:
        """The exact conic form of a convex kind (raises :class:`SolverError` otherwise)."""
        raise SolverError(
            f"contact {name!r}: model {model.name!r} is not convex; use method='sequential'"
        )

    def relaxed_spec(self, model: Any) -> ContactSpec:
        """Outer approximation: a convex kind as it is, a patch with unlimited torsion."""
        return self.convex_spec(model)

    def frozen_spec(self, model: Any, f_top: float) -> ContactSpec:
        """The patch frozen at its size at ``f_top`` [N]: outer for forces ``≤ f_top``."""
        return self.convex_spec(model)

    def frozen_guess_spec(self, model: Any, f_ref: float) -> ContactSpec:
        """The patch frozen at ``f_ref`` [N] in the restriction's form (a starting guess)."""
        return self.convex_spec(model)

    def point_spec(self, model: Any, floor: float) -> ContactSpec:
        """The patch held as a point contact (``m = 0``), exact-feasible for every patch."""
        return self.convex_spec(model)

    def restriction_spec(
        self, model: Any, fbar: float, floor: float, fy: float = 0.0
    ) -> ContactSpec:
        """Inner restriction of the sequential method at ``f̄ = fbar`` [N] (tight at f̄).

        ``fy`` [N]: the linearisation point's tangential force along y (a hemicylinder's
        coupling rows use it).
        """
        return self.convex_spec(model)

    # --- other backends ---------------------------------------------------------------

    def casadi_arm(self, model: Any, f: Any) -> Any:
        """Torsion arm ``e(f)`` [m] at a (symbolic) normal force ``f`` [N].

        The default is a convex kind's constant arm. A kind whose arm varies with the force
        must write its own (a constant one would make IPOPT solve another model), so the
        default refuses a non-convex kind instead of choosing for it.
        """
        if not model.convex:
            raise SolverError(
                f"contact kind {model.name!r}: its formulation gives no casadi_arm (the "
                "torsion arm e(f) of a non-convex kind is not a constant)"
            )
        return model.torsion_arm(1.0)

    def casadi_rows(self, model: Any, v: Any, fz: Any, tangential: Any, e_ref: float) -> list:
        """Exact constraints ``g ≥ 0`` on the IPOPT variables ``v`` of one contact.

        ``v = (f_x, f_y, f_z, m_x/b, m_y/b, m_z/e_ref)``; ``tangential`` is
        ``f_x² + f_y² + δ²`` (the smoothed cone).

        The default is the ellipsoid ``‖(f_t, m_z/e(f))‖ ≤ μ f_z`` at :meth:`casadi_arm`:
        exact for a convex kind whose :meth:`convex_spec` is an ``"ellipsoid"`` and for a
        non-convex kind that writes its arm. Any other convex cone raises: the ellipsoid
        would be another set (inside a linear coupling's, say), and IPOPT's optimum of it
        would be reported as the kind's.
        """
        import casadi as ca

        if model.convex and self.convex_spec(model).kind != "ellipsoid":
            raise SolverError(
                f"contact kind {model.name!r}: its formulation gives no casadi_rows for its "
                f"{self.convex_spec(model).kind!r} cone (the default is the ellipsoid's)"
            )
        ratio = e_ref / self.casadi_arm(model, fz)  # (m_z/e)² = (ratio · v_5)²
        return [model.mu * fz - ca.sqrt(tangential + (ratio * v[5]) ** 2)]

    def cvxpy_kind(self, model: Any) -> str | None:
        """The cone family of the cvxpy model (``None``: not for the cvxpy path)."""
        return None

    def cvxpy_cones(self, mu: Any, rho: Any, f: Any, t: Any, i: int) -> list:
        """The cones of contact ``i`` in the cvxpy model (:mod:`grasp.solvers.cvxpy_model`).

        ``mu``, ``rho`` its friction and arm-ratio parameters, ``f`` (k, 3) the forces and
        ``t`` (k,) the scaled torsions ``m_z = e₀ t`` of one load case. Only the kinds with a
        :meth:`cvxpy_kind` take the cvxpy path; the default refuses.
        """
        raise SolverError("this contact kind does not take the cvxpy path (method='sequential')")

    def closure_cones(
        self, model: Any, v: Any, idx: dict, f: Any, ft: Any, t: Any, L: float
    ) -> tuple[list[Any], str]:
        """Force-closure cones of one contact ``(constraints, description)`` (cvxpy).

        ``v`` holds the free components (``idx``: component -> position), moments over
        ``L`` [m]; ``f``, ``ft`` the normal and tangential force, ``t`` the margin.
        """
        import cvxpy as cp

        if model.has_torsion:  # a torsion limit is the kind's to write, never a free m_z
            raise SolverError(
                f"contact kind {model.name!r}: its formulation gives no force-closure cones "
                "for its torsion (the default would leave m_z free)"
            )
        return [cp.SOC(model.mu * f - t, ft)], f"{model.name}: |f_t| <= mu f_z"

    def slip_load(self, model: Any, w: Any, e: float) -> float:
        """Friction load [N] of a local wrench ``w`` compared with ``μ f_z``; ``e`` the arm."""
        import math

        from grasp.contact.models import ellipsoid_norm

        if model.has_torsion and e > 0.0:
            return ellipsoid_norm(w, e)
        if model.has_torsion and w[5] != 0.0:
            return math.inf
        return math.hypot(w[0], w[1])

    def polish_constants(self, model: Any) -> tuple[float, float] | None:
        """``(γ, coefficient)`` of the arm ``e(f) = coefficient f^γ`` (Newton polish).

        ``None`` if the polish does not handle the kind.
        """
        return None

    def polish_law(self, model: Any) -> PolishLaw | None:
        """The polish's description of the contact (from :meth:`polish_constants`), or None.

        The default is the arm ``e(f) = coefficient f^γ`` (``"power"``); its zero-force
        arm is the fixed arm when ``γ = 0`` and 0 otherwise.
        """
        consts = self.polish_constants(model)
        if consts is None:
            return None
        gamma, coef = consts
        torsion = model.has_torsion
        zero = coef if (gamma == 0.0 and torsion) else 0.0
        key = (coef, gamma, zero, torsion)
        law = _POWER_LAWS.get(key)
        if law is None:  # equal laws are shared (immutable; most grasps repeat fingertips)
            if len(_POWER_LAWS) >= 1024:
                _POWER_LAWS.clear()
            law = _POWER_LAWS[key] = PolishLaw("power", (coef, gamma, 0.0), zero, torsion)
        return law

    def arm_of_float(self, model: Any) -> Any:
        """``model.torsion_arm`` as a callable of a float force [N] -> float [m]."""
        torsion_arm = model.torsion_arm
        return lambda f: float(torsion_arm(f))

    def polish_arm(self, form: str, f: Any, params: Any) -> Any:
        """The symbolic torsion arm ``e(f)`` [m] of :meth:`polish_law`'s ``form``."""
        return params[0] * f ** params[1]

    def polish_arm_of_float(self, form: str, params: Any) -> Any:
        """:meth:`polish_arm` as a callable of a float force ``f`` > 0 [N], a float [m].

        The same numbers as ``float(polish_arm(form, f, params))``; a subclass that
        overrides :meth:`polish_arm` gets that call (this default writes the power law's
        ``coefficient f^γ`` directly, for the polish's start).
        """
        if type(self).polish_arm is not Formulation.polish_arm:
            arm = self.polish_arm
            return lambda f: float(arm(form, f, params))
        c, g = float(params[0]), float(params[1])
        return lambda f: c * f**g

    def polish_arm_derivatives(self, form: str, f: Any, params: Any) -> tuple[Any, Any, Any]:
        """``(e, de/df, d²e/df²)`` at ``f`` (symbolic; by CasADi's AD of :meth:`polish_arm`)."""
        import casadi as ca

        fs = ca.SX.sym("f")
        e = self.polish_arm(form, fs, params)
        d1 = ca.gradient(e, fs)
        d2 = ca.gradient(d1, fs)
        return tuple(ca.substitute(ca.vertcat(e, d1, d2), fs, f)[j] for j in range(3))

    def polish_tipping(self, form: str, f: Any, params: Any) -> tuple[Any, Any] | None:
        """Symbolic limits ``(lim_x, lim_y)`` [N] on ``(m_x/b, m_y/b)``; None without tipping."""
        return None

    def polish_coupling(self, form: str, f: Any, params: Any, mu: Any, w: Any) -> list:
        """Symbolic rows ``≤ 0`` [N] coupling torsion and tipping; ``[]`` without tipping.

        At the local wrench ``w`` (six entries) and normal force ``f``. A kind with tipping
        gives eight rows (``COUPLING_ROWS`` of ``grasp.solvers.polish.newton``).
        """
        return []

    def arm_arrays(self, model: Any, f: Any) -> tuple[Any, Any] | None:
        """``(e(f), d ln e / d f)`` at positive normal forces ``f`` (array) [m, 1/N].

        For kinds whose torsion enters the ellipsoid ``‖(f_t, m_z/e(f))‖ ≤ μ f_z``; ``None``
        for the others (no torsion, or a linear torsion bound).
        """
        return None

    def power_constants(self, model: Any) -> tuple[float, ...] | None:
        """Constants of the vectorised restriction (power-law disks only), else ``None``."""
        return None

    def in_force_units(self, model: Any, alpha: float) -> Any:
        """The model in force units ``f' = α f`` (:mod:`grasp.solvers.scaling`).

        A kind whose limits are homogeneous of degree one in the force (point, fixed patch)
        is unchanged; a power-law patch ``a = c N^γ`` becomes ``a = c α^−γ N'^γ``.
        """
        return model


def power_law_in_force_units(model: Any, alpha: float) -> Any:
    """A patch model whose fingertip's law ``a = c N^γ`` is rewritten for ``N' = α N``."""
    import copy

    from grasp.contact.power_law import PowerLaw

    tip = copy.copy(model.fingertip)
    law = tip.law
    object.__setattr__(tip, "law", PowerLaw(law.c * alpha ** (-law.gamma), law.gamma))
    return type(model)(model.mu, tip)
