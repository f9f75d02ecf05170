"""The sequential method's constants, its restriction specs and their vectorised arrays.

The specs come from each contact kind's formulation (:mod:`grasp.solvers.formulations`);
:class:`Restrictions` loads the restriction (2) of :mod:`grasp.solvers.sequential` for every
contact and load case as arrays, without making spec objects.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp.solvers import conic
from grasp.solvers.formulations import MAX_SLOPE, formulation_of  # noqa: F401 (MAX_SLOPE)
from grasp.solvers.spec import ContactSpec

#: A contact whose normal force is below this fraction of the problem's force scale is held
#: as a point contact in the next step.
POINT_MODE_FRACTION = 1e-7

#: ... or below this fraction of the largest normal force of its load case: its torsion
#: capacity (∝ f^(1+γ)) is then negligible, and the restriction lets it drop to zero at once.
POINT_MODE_RELATIVE = 1e-4

#: A contact shrinking below this fraction of the largest force is tried as a point contact.
TRIAL_POINT_RELATIVE = 0.05

#: ... when its force fell below this factor of the previous iterate's in one step.
SHRINK_FACTOR = 0.99

#: A restricted program that stalls (Clarabel cannot solve it to tolerance) after a
#: decrease below this fraction of the objective ends the method as converged: the
#: programs are solved to a relative gap of 1e-9, so smaller decreases are at their noise.
SOLVER_FLOOR = 1e-8

#: Evaluations of the linearisation point's map used by the extrapolation (Anderson).
ANDERSON_MEMORY = 4


#: Clarabel settings of the restricted programs (every accepted iterate is checked against
#: the exact model anyway).
SEQUENTIAL_SETTINGS: dict[str, Any] = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}


#: Clarabel tolerances of the frozen-patch start: its point is only a linearisation point
#: (not an iterate), so it needs no more accuracy than the restriction's first step uses.
START_SETTINGS: dict[str, Any] = {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-7}


def frozen_guess_spec(model: Any, f_ref: float) -> ContactSpec:
    """The variable patch frozen at ``f_ref`` [N], in the restriction's form (``g = 0``).

    Not exact (a starting guess): the fixed patch ``‖(f_t, m_z/e(f_ref))‖ ≤ μ f``, with the
    hemicylinder's ``|m_y| ≤ a(f_ref) f``.
    """
    return formulation_of(model).frozen_guess_spec(model, f_ref)


def point_spec(model: Any, floor: float) -> ContactSpec:
    """A variable patch held as a point contact (m = 0), exact-feasible for every patch."""
    return formulation_of(model).point_spec(model, floor)


def restriction_spec(model: Any, fbar: float, floor: float, fy: float = 0.0) -> ContactSpec:
    """The restriction (2) of the module docstring at ``f̄ = fbar`` [N].

    Every point of it is feasible for the exact model, and it is tight at ``f̄`` (and at
    the tangential force ``fy`` [N] along y, which a hemicylinder's coupling rows are
    linearised at); at or below ``floor`` [N] the contact is held as a point contact
    (:func:`point_spec`).
    """
    return formulation_of(model).restriction_spec(model, fbar, floor, fy)


class Restrictions:
    """The restriction (2) of every contact and load case as conic spec arrays, vectorised.

    :meth:`arrays` gives what :func:`grasp.solvers.conic.spec_arrays` gives for the specs
    ``restriction_spec(model_i, max(F[k, i], 0), small[k])``, without making them: power-law
    patches in a few numpy expressions, other variable patches (hemicylinders) per contact,
    convex contacts as constants.

    Args:
        models: The contacts' models.
        n_cases: Number of load cases K.
        force_scale: The program's force scale [N] (the constant of point-mode cones).
    """

    def __init__(self, models: list, n_cases: int, force_scale: float) -> None:
        self.models = list(models)
        self.K = n_cases
        self.force_scale = float(force_scale)
        self.variable_index = [i for i, m in enumerate(models) if not m.convex]
        power = [formulation_of(m).power_constants(m) for m in models]
        self.other = [i for i in self.variable_index if power[i] is None]
        template = [restriction_spec(m, 1.0, 0.0) for m in models]
        base = conic.spec_arrays([template] * n_cases, self.models, self.force_scale)
        self._S0, self._C0 = base["S"], base["coef"]
        # per power-law contact: (index, c_k c, γ, μ²/σ, (μ²/σ)(1+2g), √(2g), √(1−2g),
        # 2g μ²/σ, σ) with σ the cones' leg scale (spec.leg_scale; the template's arrays
        # already hold σ)
        self._power = [(i, *p) for i, p in enumerate(power) if p is not None]

    def arrays(
        self,
        F: NDArray[np.float64],
        small: list[float],
        FY: NDArray[np.float64] | None = None,
    ) -> tuple[dict[str, NDArray[np.float64]], tuple[bool, ...]]:
        """Spec arrays at linearisation forces ``F`` (K, k) [N], and the point-mode pattern.

        ``FY`` (K, k) [N]: the tangential forces along y there (hemicylinders; 0 if None).
        ``small`` (K values) [N]: a variable patch at or below it is held as a point
        contact. The pattern has one entry per load case and variable patch. (Plain floats:
        with a handful of contacts this is several times faster than numpy expressions.)
        """
        S = self._S0.copy()
        C = self._C0.copy()
        fs = self.force_scale
        rows = F.tolist()
        fys = FY.tolist() if FY is not None else None
        point: list[bool] = []
        for kk in range(self.K):
            row, sm = rows[kk], small[kk]
            for i, coef, gam, mu2, a, r, q, t, sg in self._power:
                f = row[i] if row[i] > 0.0 else 0.0
                if f <= sm:
                    S[kk, i, 5] = 0.0
                    C[:5, kk, i] = (mu2, 0.0, 1.0, fs, fs)
                else:  # C0 ∓ 2g (μ²/σ) f̄ with C0 = σ f̄
                    S[kk, i, 5] = coef * f**gam
                    C[:5, kk, i] = (a, r, q, sg * f - t * f, sg * f + t * f)
            for i in self.other:
                m = self.models[i]
                f = row[i] if row[i] > 0.0 else 0.0
                spec = restriction_spec(m, f, sm, fys[kk][i] if fys is not None else 0.0)
                one = conic.spec_arrays([[spec]], [m], fs)
                S[kk, i] = one["S"][0, 0]
                C[:, kk, i] = one["coef"][:, 0, 0]
            point.extend((row[i] if row[i] > 0.0 else 0.0) <= sm for i in self.variable_index)
        return {"S": S, "coef": C}, tuple(point)


#: A hemicylinder's coupling row binds at an iterate when it is within this fraction of
#: ``μ f_z`` of zero.
COUPLING_BINDS = 1e-6


def coupling_binds(problem: Any, W: NDArray[np.float64]) -> bool:
    """Whether a hemicylinder's coupling row binds at wrenches ``W`` (K, k, 6)."""
    from grasp.contact.patch import rectangle_coupling_excess

    for i, c in enumerate(problem.contacts):
        m = c.wrench_model
        if m.name != "hemicylinder":
            continue
        for w in W[:, i]:
            f = float(w[2])
            if f > 0.0:
                excess = rectangle_coupling_excess(w, m.half_width(f), m.half_length, m.mu)
                if excess >= -COUPLING_BINDS * m.mu * f * m.half_length:
                    return True
    return False
