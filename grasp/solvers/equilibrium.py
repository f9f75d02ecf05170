"""What the equilibrium rows and the exact check need from a grasp (theory §6).

:class:`Geometry` holds a grasp's vectorised grasp-map blocks, length scale and loads;
:func:`largest_wrench` is the one norm of an equilibrium error or a load (force norm, moment
norm over a length). Both the conic programs (:mod:`grasp.solvers.conic`) and the exact
check (:mod:`grasp.solvers.solution`) build on this module, which imports neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem


def grasp_maps(
    points: NDArray[np.float64], frames: NDArray[np.float64], origin: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``G_i`` for (..., k) contacts: (..., k, 6, 6) (theory §6, vectorised).

    The same blocks as :func:`grasp.geometry.grasp_map.contact_wrench_map`.
    """
    return _grasp_maps_of_arms(points - origin, frames)


#: The cross-product matrix [r]_× = [[0, -r_z, r_y], [r_z, 0, -r_x], [-r_y, r_x, 0]] as a
#: linear map of r: ``[r]_×`` (row-major) ``= r @ _SKEW`` (3 × 9, entries 0 and ±1, so each
#: entry is exactly ±r_j).
_SKEW = np.zeros((3, 9))
_SKEW[2, 1], _SKEW[1, 2], _SKEW[2, 3] = -1.0, 1.0, 1.0
_SKEW[0, 5], _SKEW[1, 6], _SKEW[0, 7] = -1.0, -1.0, 1.0
_SKEW.flags.writeable = False


def _grasp_maps_of_arms(r: NDArray[np.float64], frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """``G_i`` from the arms ``r = p_i - o`` (..., k, 3) and frames (..., k, 3, 3)."""
    lead = r.shape[:-1]
    G = np.zeros((*lead, 6, 6))
    G[..., :3, :3] = frames
    G[..., 3:, 3:] = frames
    # column j of the moment block: r × R e_j
    np.matmul((r @ _SKEW).reshape(*lead, 3, 3), frames, out=G[..., 3:, :3])
    return G


@dataclass
class Geometry:
    """What the equilibrium rows need from a grasp.

    Attributes:
        G: (k, 6, 6) grasp-map blocks ``G_i``.
        length_scale: ``L`` [m] dividing the moment rows and residuals.
        loads: (K, 6) loads ``w_k`` [N, N·m] (for ``max_margin``: scaled by ``s``).
        fixed: (K, 6) loads not scaled by the margin (``max_margin`` only), or None:
            equilibrium ``Σ_i G_i λ_i + s w_k + w_fixed = 0``.
    """

    G: NDArray[np.float64]
    length_scale: float
    loads: NDArray[np.float64]
    fixed: NDArray[np.float64] | None = None

    @classmethod
    def of(cls, problem: GraspProblem) -> Geometry:
        """The geometry of ``problem`` (vectorised grasp maps)."""
        contacts = problem.contacts
        r = np.array([c.point_world for c in contacts]) - problem.origin_world
        R = np.array([c.frame_world for c in contacts])
        L = max(math.sqrt(max([x * x + y * y + z * z for x, y, z in r.tolist()])), 1e-3)
        return cls(_grasp_maps_of_arms(r, R), L, problem.external_wrenches)


def largest_wrench(rows: list[list[float]], length: float) -> float:
    """``max_k max(‖f^k‖, ‖m^k‖/length)`` of wrenches ``(f, m)`` given as rows of 6 floats.

    Force norms [N] and moment norms over a length [m]; plain floats, for a handful of load
    cases (the exact check's equilibrium error, the force scale of the conic programs).
    """
    out = 0.0
    for fx, fy, fz, mx, my, mz in rows:
        out = max(
            out,
            math.sqrt(fx * fx + fy * fy + fz * fz),
            math.sqrt(mx * mx + my * my + mz * mz) / length,
        )
    return out


def force_scale_of(problem: GraspProblem, geometry: Geometry | None = None) -> float:
    """A force scale [N] (≥ 1 N) from the loads: the largest force or moment/length."""
    geo = geometry or Geometry.of(problem)
    return max(largest_wrench(geo.loads.tolist(), geo.length_scale), 1.0)
