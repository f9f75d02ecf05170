"""A Ferrari-Canny-style grasp quality with soft contacts: the minimum over directions.

The quality is the smallest, over unit directions ``u`` of the scaled wrench space
``ŵ = (f, m/L)`` (:mod:`grasp.quality.directions`), of the largest disturbance resisted
along ``u`` at the stated force budget (:func:`grasp.quality.disturbance.max_disturbance`):

    Q = min_{u ∈ S^5} ρ(u),   ρ(u) = max{s : s (u_f, L u_m) is resisted}      [N]

For a convex wrench set W containing the origin (point and fixed-patch contacts), Q is the
radius of the largest ball about the origin inside W (in the scaled space): the L1
(budget ``Σ f_z ≤ N``) or L∞ (``f_z ≤ f_max``) Ferrari-Canny metric with soft contacts.
With power-law patches W depends on the budget and is not convex (theory §5-6), so Q must be
read with its budget and units.

**Directions and the sampling error.** ``Q`` is estimated on ``n`` directions ``u_j``
(a deterministic spherical Fibonacci set on S^5, :func:`fibonacci_directions`):
``Q_n = min_j ρ(u_j) ≥ Q``. For a convex W two certified lower bounds follow:

- a priori, from the covering radius δ of the set: every support value
  ``h(v) ≥ ρ(u_j) cos∠(v, u_j)``, so ``Q ≥ Q_n cos δ``;
- a posteriori, and never weaker: the polytope ``conv{ρ(u_j) u_j}`` lies inside W, so its
  inradius about the origin (from its convex hull) is ``≤ Q``.

So ``Q ∈ [lower_bound, upper_bound = Q_n]``. For variable patches ``value`` is the minimum
of the sequential scheme's certified values, ``upper_bound`` the minimum of the outer
relaxation's values (``Q ≤ ρ(u_j) ≤`` that), and ``lower_bound`` the inradius bound of the
point-contact wrench set, which lies inside W (point-contact wrenches are admissible for
every patch).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.quality.directions import (
    covering_radius,
    fibonacci_covering_radius,
    fibonacci_directions,
    physical_direction,
)
from grasp.quality.disturbance import GraspEvaluator


@dataclass(frozen=True)
class WrenchSpaceQuality:
    """The minimum over directions of the largest resisted disturbance (module docstring).

    Attributes:
        value: ``Q_n = min_j ρ(u_j)`` [N] in the wrench space scaled by ``length_scale``
            (for variable patches: of the certified sequential values).
        lower_bound: Certified lower bound on the true ``Q`` [N].
        upper_bound: Upper bound on the true ``Q`` [N].
        direction: The scaled unit direction ``u`` of the minimum, (6,).
        wrench: The physical disturbance at the minimum, ``value·(u_f, L u_m)`` [N, N·m].
        values: (n,) ``ρ(u_j)`` [N] per direction.
        upper_values: (n,) per-direction upper bounds [N] (= values for convex models).
        n_directions: Number of directions.
        covering_radius: Covering radius δ [rad] of the direction set (None if not
            computed).
        a_priori_factor: ``cos δ``: ``Q ≥ cos δ · Q_n`` for convex models (None if not
            computed).
        length_scale: ``L`` [m] of the scaled wrench space ``(f, m/L)``.
        normal_force_budget: ``N_budget`` [N], or None.
        max_normal_force: ``f_max`` [N], or None.
        external_wrench: Fixed load [N, N·m] resisted together, or None.
        contact_models: Each contact's model description.
        model: ``"convex"`` or the variable-patch model names.
        method: How the directions were solved, and how the bounds were obtained.
        solve_time: Seconds for the whole evaluation.
    """

    value: float
    lower_bound: float
    upper_bound: float
    direction: NDArray[np.float64]
    wrench: NDArray[np.float64]
    values: NDArray[np.float64]
    upper_values: NDArray[np.float64]
    n_directions: int
    covering_radius: float | None
    a_priori_factor: float | None
    length_scale: float
    normal_force_budget: float | None
    max_normal_force: float | None
    external_wrench: NDArray[np.float64] | None
    contact_models: tuple[str, ...]
    model: str
    method: str
    solve_time: float

    @property
    def units(self) -> dict[str, str]:
        """Units of the fields."""
        return {
            "value": "N (scaled wrench space, moments / length_scale)",
            "lower_bound": "N",
            "upper_bound": "N",
            "wrench": "N, N*m",
            "covering_radius": "rad",
            "length_scale": "m",
            "normal_force_budget": "N",
            "max_normal_force": "N",
        }


def polytope_inradius(points: NDArray[np.float64]) -> float:
    """Distance [same units] from the origin to the boundary of ``conv(points)``; 0 if outside.

    0 too when the hull is degenerate (not full-dimensional).
    """
    P = np.asarray(points, dtype=float)
    if not np.all(np.isfinite(P)):
        return 0.0
    try:
        hull = ConvexHull(P)
    except QhullError:
        return 0.0
    return max(0.0, float(np.min(-hull.equations[:, -1])))


def wrench_space_quality(
    problem: GraspProblem,
    *,
    budget: float | None = None,
    f_max: float | None = None,
    n_directions: int = 200,
    directions: ArrayLike | None = None,
    length_scale: float | None = None,
    external_wrench: ArrayLike | None = None,
    certify: bool = True,
    settings: dict[str, Any] | None = None,
) -> WrenchSpaceQuality:
    """Ferrari-Canny-style quality of a grasp with soft contacts (module docstring).

    Args:
        problem: The grasp (contacts and models; loads and objective ignored).
        budget: ``N_budget`` [N] on ``Σ f_z`` (default: the problem's budget).
        f_max: ``f_max`` [N] on every contact.
        n_directions: Size of the Fibonacci direction set (ignored with ``directions``).
        directions: Optional (n, 6) unit directions of the scaled space instead.
        length_scale: ``L`` [m] of the scaled space (default: the grasp's length scale,
            the largest contact distance from the object origin).
        external_wrench: Fixed load [N, N·m] resisted together with the disturbance.
        certify: Compute the covering radius and the polytope bound (convex hulls in 6-D,
            ≈ 0.1 s for 200 directions).
        settings: Clarabel settings.
    """
    t0 = time.perf_counter()
    ev = GraspEvaluator(
        problem, budget=budget, f_max=f_max, external_wrench=external_wrench, settings=settings
    )
    L = ev.length_scale if length_scale is None else float(length_scale)
    if not L > 0.0 or not math.isfinite(L):
        raise ValidationError("length_scale", length_scale, "a length > 0 m")
    if directions is None:
        U = fibonacci_directions(n_directions)
        fib = True
    else:
        U = np.asarray(directions, dtype=float)
        if U.ndim != 2 or U.shape[1] != 6 or U.shape[0] < 1 or not np.all(np.isfinite(U)):
            raise ValidationError("directions", U.shape, "(n, 6) finite directions")
        U = U / np.linalg.norm(U, axis=1)[:, None]
        fib = False
    n = U.shape[0]
    values = np.empty(n)
    uppers = np.empty(n)
    inner = np.empty(n)
    for j in range(n):
        r = ev.evaluate(physical_direction(U[j], L))
        values[j] = r.scale if r.found else math.nan
        uppers[j] = r.upper_bound if r.found else math.nan
        inner[j] = ev.last_point_scale if not ev.convex else values[j]
    jmin = int(np.nanargmin(values)) if np.any(np.isfinite(values)) else 0
    value = float(np.nanmin(values)) if np.any(np.isfinite(values)) else math.nan
    delta = factor = None
    lower = 0.0
    if certify:
        if fib:
            delta = fibonacci_covering_radius(n)
        elif n > 6:
            delta = covering_radius(U)
        if delta is not None:
            factor = math.cos(delta) if delta < math.pi / 2 else 0.0
        if np.all(np.isfinite(inner)) and np.all(inner > 0.0) and n > 6:
            lower = polytope_inradius(inner[:, None] * U)
            if ev.convex and factor is not None:
                lower = max(lower, factor * value)
    upper = float(np.nanmin(uppers)) if np.any(np.isfinite(uppers)) else math.nan
    if ev.convex:
        method = (
            f"one SOCP per direction ({n} directions"
            + (", spherical Fibonacci set on S^5" if fib else "")
            + "); lower bound: inradius of conv{rho_j u_j} and cos(delta) Q_n"
        )
    else:
        method = (
            f"sequential conic scheme per direction ({n} directions); upper bound: outer "
            "relaxation (patches frozen at their largest force); lower bound: inradius of the "
            "point-contact polytope"
        )
    if not certify:
        method += "; bounds not certified (certify=False)"
    u = U[jmin]
    return WrenchSpaceQuality(
        value=value,
        lower_bound=min(lower, value) if math.isfinite(value) else 0.0,
        upper_bound=upper,
        direction=u.copy(),
        wrench=value * physical_direction(u, L),
        values=values,
        upper_values=uppers,
        n_directions=n,
        covering_radius=delta,
        a_priori_factor=factor,
        length_scale=L,
        normal_force_budget=ev.budget,
        max_normal_force=ev.f_max,
        external_wrench=ev.external_wrench,
        contact_models=tuple(m.describe() for m in ev.models),
        model=ev.model_label,
        method=method,
        solve_time=time.perf_counter() - t0,
    )
