"""Exact variable patches by sequential convex programming with feasible iterates (theory §5).

The power-law soft finger ``‖(f_t, m_z/e(f_z))‖ ≤ μ f_z`` and the hemicylinder are not
convex. With the scaled torsion ``t = m_z/ē``, ``ē = e(f̄)`` the arm at the current normal
force ``f̄``, and a lower bound of the arm ``e(f) ≥ ē (f/f̄)^g`` (0 ≤ g < 1/2), the exact
limit surface is implied by (docs/solvers.md)

    ‖f_t‖² f^−(1−2g) f̄^−2g  +  t²/f  ≤  μ² f^(1+2g) f̄^−2g.                     (1)

Two bounds, each tight at ``f = f̄`` with the same gradient, give a convex restriction with
second-order cones only:

- weighted AM–GM, ``x^−s ≤ (1−s) + s/x`` for ``x = f/f̄`` and ``s = 1−2g``:
  ``f^−(1−2g) f̄^−2g ≤ 2g/f̄ + (1−2g)/f``;
- the right side of (1) is convex in ``f``, so its tangent at ``f̄`` is a lower bound:
  ``μ² f^(1+2g) f̄^−2g ≥ μ²((1+2g) f − 2g f̄)``.

Hence the restriction (two second-order cones, ``"ccp"`` in :mod:`grasp.solvers.conic`)

    2g ‖f_t‖²/f̄ + w ≤ μ²((1+2g) f − 2g f̄),      w f ≥ (1−2g)‖f_t‖² + t².       (2)
 Every point of (2) satisfies (1), hence the
exact model: **every iterate is feasible** for the exact model. The previous iterate
satisfies (2) (both bounds are tight at ``f̄``), so the objective never increases, and at
a fixed point the restriction has the exact constraint's value and gradient: the limit is
a KKT point of the exact problem (the convex-concave procedure). With ``g = 0``, (2) is
the fixed patch ``‖(f_t, t)‖ ≤ μ f`` exactly, and with ``g = 0`` and no torsion it is the
point contact; so the frozen-patch start, the point-contact holds and every step share
one program structure and are loaded with value-only updates. (The first version used a
generalised power cone for ``‖f_t‖² f^−(1−2g)``; it needs the same number of steps, and
each took about twice as long in Clarabel.)

- Power law: ``e = c_k c f^γ`` so ``g = γ`` and the bound is exact.
- Hemicylinder: ``e(f) = b·ratio(a(f)/b)``; ``ln e`` is convex in ``ln f``, so the tangent
  in log-log axes, slope ``g = d ln e / d ln f`` at ``f̄``, is a lower bound. Tipping
  ``|m_y| ≤ a(f) f = c f^(1+γ)`` (convex right side) is replaced by its tangent
  ``c f̄^γ((1+γ) f - γ f̄)``; ``|m_x| ≤ b f`` is convex and kept.
- A contact whose normal force has dropped to (almost) zero is held as a point contact
  (``m = 0``, ``‖f_t‖ ≤ μ f``), which is exact-feasible and first-order exact there (the
  torsion capacity grows as ``f^(1+γ)``).

The first iterate comes from the fixed-patch program at a reference force (cheap, not
exact); if the first restriction is infeasible, the conservative restriction "hold
``e = e(f_lo)`` with ``f ≥ f_lo``" supplies a feasible start. Infeasibility is certified
by outer approximations (:func:`grasp.solvers.clarabel.certify_infeasible`): torsion
unlimited, then every patch frozen at its size at the largest force it can carry.

Programs can be kept between solves in a :class:`ProgramCache` (one program per
structure; a program is checked out while a solve uses it, so one cache can serve several
threads).

The package: :mod:`.specs` (constants, the restriction's specs and arrays), :mod:`.cache`
(:class:`ProgramCache`), :mod:`.method` (the method as a state dataclass and one method
per phase), :mod:`.steps` (its restricted steps, a base class of the method) and
:mod:`.inner` (the start's conservative inner programs). Every name below is importable
from ``grasp.solvers.sequential``.
"""

from grasp.solvers.sequential.cache import ProgramCache
from grasp.solvers.sequential.method import (
    SequentialMethod,
    State,
    solve_sequential,
    solve_sequential_local,
)
from grasp.solvers.sequential.specs import (
    ANDERSON_MEMORY,
    MAX_SLOPE,
    POINT_MODE_FRACTION,
    POINT_MODE_RELATIVE,
    SEQUENTIAL_SETTINGS,
    SHRINK_FACTOR,
    SOLVER_FLOOR,
    START_SETTINGS,
    TRIAL_POINT_RELATIVE,
    Restrictions,
    frozen_guess_spec,
    point_spec,
    restriction_spec,
)

__all__ = [
    "ANDERSON_MEMORY",
    "MAX_SLOPE",
    "POINT_MODE_FRACTION",
    "POINT_MODE_RELATIVE",
    "SEQUENTIAL_SETTINGS",
    "SHRINK_FACTOR",
    "SOLVER_FLOOR",
    "START_SETTINGS",
    "TRIAL_POINT_RELATIVE",
    "ProgramCache",
    "Restrictions",
    "SequentialMethod",
    "State",
    "frozen_guess_spec",
    "point_spec",
    "restriction_spec",
    "solve_sequential",
    "solve_sequential_local",
]
