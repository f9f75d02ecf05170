"""Direction sets on the unit sphere S^5 of the scaled wrench space, and their covering radius.

Wrenches ``w = (f, m)`` [N, N·m] are compared in the *scaled* wrench space
``ŵ = (f, m/L)`` [N], with a characteristic length ``L`` [m] (by default the grasp's
:attr:`~grasp.grasping.problem.GraspProblem.length_scale`, the largest contact distance from
the object origin). A unit direction ``u ∈ S^5`` of that space is the physical disturbance
direction ``d = (u_f, L u_m)`` (theory §6).

:func:`fibonacci_directions` is a generalised spherical Fibonacci set: a Kronecker (golden
ratio type) sequence in the unit cube ``[0, 1)^5`` — the ``R_5`` sequence, the
five-dimensional generalisation of the golden-angle spiral — mapped onto ``S^5`` by a
measure-preserving map. The map writes ``S^5 ⊂ C^3`` as ``z_k = √x_k e^{iθ_k}`` with
``(x_1, x_2, x_3)`` uniform on the 2-simplex and the phases ``θ_k`` uniform: that is exactly
the uniform measure on ``S^5``. Points are deterministic; the same ``n`` gives the same set.

:func:`covering_radius` computes the covering radius ``δ`` (the largest angle from any point
of the sphere to its nearest direction) *exactly*: it is ``arccos`` of the smallest facet
offset of the convex hull of the points. For a convex wrench set containing the origin,
``min_j ρ(u_j) · cos δ`` bounds the true minimum of the radial function from below
(:mod:`grasp.quality.ferrari_canny`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

from grasp.errors import ValidationError

#: Dimension of the wrench space.
WRENCH_DIM = 6


def _r5_alphas() -> NDArray[np.float64]:
    """Increments of the R_5 sequence: ``1/φ^k``, φ the root of ``x^6 = x + 1``."""
    phi = 2.0
    for _ in range(200):
        phi = (1.0 + phi) ** (1.0 / 6.0)
    return np.array([phi ** -(k + 1) for k in range(5)])


@lru_cache(maxsize=16)
def _directions(n: int) -> NDArray[np.float64]:
    u = (0.5 + np.outer(np.arange(1, n + 1), _r5_alphas())) % 1.0
    r = np.sqrt(u[:, 0])
    v = u[:, 1]
    # (u, v) in the unit square -> uniform on the simplex {x ≥ 0, Σx = 1} (area preserving)
    x = np.column_stack([1.0 - r, r * (1.0 - v), r * v])
    rad = np.sqrt(np.clip(x, 0.0, None))
    th = 2.0 * math.pi * u[:, 2:5]
    pts = np.column_stack(
        [
            rad[:, 0] * np.cos(th[:, 0]),
            rad[:, 0] * np.sin(th[:, 0]),
            rad[:, 1] * np.cos(th[:, 1]),
            rad[:, 1] * np.sin(th[:, 1]),
            rad[:, 2] * np.cos(th[:, 2]),
            rad[:, 2] * np.sin(th[:, 2]),
        ]
    )
    pts /= np.linalg.norm(pts, axis=1)[:, None]
    pts.setflags(write=False)
    return pts


def fibonacci_directions(n: int) -> NDArray[np.float64]:
    """``n`` deterministic, evenly spread unit vectors on S^5, shape (n, 6) (module docstring).

    The order of the components is ``(f_x, f_y, f_z, m_x/L, m_y/L, m_z/L)`` when used as
    scaled-wrench directions. Needs ``n ≥ 12`` (fewer points cannot surround the origin).
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 12:
        raise ValidationError("n_directions", n, "an integer >= 12")
    return _directions(int(n)).copy()


@lru_cache(maxsize=16)
def _covering_radius_of_set(n: int) -> float:
    return covering_radius(_directions(n))


def covering_radius(directions: NDArray[np.float64]) -> float:
    """Exact covering radius δ [rad] of unit vectors on a sphere (module docstring).

    δ = arccos(min facet offset of the convex hull); π if the hull does not contain the
    origin in its interior (then some half-sphere is empty and δ ≥ π/2 anyway).
    """
    P = np.asarray(directions, dtype=float)
    if P.ndim != 2 or P.shape[0] <= P.shape[1]:
        raise ValidationError("directions", P.shape, "(n, dim) unit vectors with n > dim")
    norms = np.linalg.norm(P, axis=1)
    if np.max(np.abs(norms - 1.0)) > 1e-9:
        raise ValidationError("directions", float(np.max(np.abs(norms - 1.0))), "unit vectors")
    hull = ConvexHull(P)
    offset = float(np.min(-hull.equations[:, -1]))
    if offset <= 0.0:
        return math.pi
    return math.acos(min(offset, 1.0))


def fibonacci_covering_radius(n: int) -> float:
    """Covering radius δ [rad] of :func:`fibonacci_directions` ``(n)`` (cached per n).

    Computed from the convex hull in 6-D: about 0.1 s for n = 200, 0.4 s for 500, 2.5 s for
    1000. Measured: δ = 45.8° (n = 200), 40.7° (500), 36.8° (1000), 33.6° (2000).
    """
    fibonacci_directions(n)
    return _covering_radius_of_set(int(n))


def physical_direction(u: NDArray[np.float64], length: float) -> NDArray[np.float64]:
    """Physical wrench direction ``d = (u_f, L u_m)`` [N, N·m] of a scaled direction ``u``."""
    u = np.asarray(u, dtype=float).reshape(WRENCH_DIM)
    return np.concatenate([u[:3], length * u[3:]])


def scaled_norm(wrench: NDArray[np.float64], length: float) -> float:
    """``‖(f, m/L)‖`` [N], the norm of a wrench in the scaled wrench space."""
    w = np.asarray(wrench, dtype=float).reshape(WRENCH_DIM)
    return float(np.linalg.norm(np.concatenate([w[:3], w[3:] / length])))
