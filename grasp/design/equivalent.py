"""The hemisphere that matches a hemicylinder's torsion: the "equivalent sphere radius".

The seed claims that a hemicylinder gives the contact of a *larger* hemisphere in a smaller
finger. With the size scaling of theory §2 this has a number. A hemisphere of radius R
carries at most ``m_sph(R, N) = c_k μ c_sph(R) N^(1+γ_s)`` with
``c_sph(R) = c_ref (R/R_ref)^(1-2γ_s)`` (theory §4). Setting it equal to the hemicylinder's
``m_cyl(N) = μ N e_cyl(N)`` and solving for R gives the closed form (*derived*)::

    R_eq(N) = R_ref · [ e_cyl(N) / (c_k c_ref N^γ_s) ]^(1/(1-2γ_s))

μ cancels (same friction on both), and the power is defined because γ_s ≤ 1/3 < 1/2.
For a slender patch ``e_cyl → b/2`` (theory §4), so
``R_eq ≈ R_ref [b / (2 c_k c_ref N^γ_s)]^(1/(1-2γ_s))``: it grows faster than linearly
with the cylinder's length (exponent 1/(1-2γ_s) = 1.4-1.7 for the seed's silicones) and
falls slowly as N grows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from grasp import _validation as check
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.materials import Material, material
from grasp.contact.patch import disk_torsion_coefficient


def _sphere_law(
    mat: Material | str | None, cylinder: Hemicylinder
) -> tuple[Material, float, float]:
    m = cylinder.material if mat is None else material(mat)
    law = m.law("hemisphere")
    return m, law.c, law.gamma


def equivalent_sphere_radius(
    cylinder: Hemicylinder,
    N: ArrayLike,
    *,
    sphere_material: Material | str | None = None,
    sphere_pressure: Any = "hertz",
) -> Any:
    """Radius [m] of the hemisphere whose torsion limit equals ``cylinder``'s at force ``N``.

    ``R_eq = R_ref [e_cyl(N) / (c_k c_ref N^γ_s)]^(1/(1-2γ_s))`` (module docstring; theory
    §2 and §4). The hemisphere is of ``sphere_material`` (default: the cylinder's) with
    pressure profile ``sphere_pressure`` (its c_k).

    Args:
        cylinder: The hemicylinder.
        N: Normal force(s) [N], > 0.
        sphere_material: Material of the hemisphere (needs a hemisphere law).
        sphere_pressure: Its pressure profile, ``"hertz"`` (c_k = 3π/16) by default.
    """
    N_arr = check.forces("N", N)
    if np.any(N_arr <= 0.0):
        check.positive("N", float(N_arr.flat[int(np.argmin(N_arr))]), "N")
    m, c_ref, g = _sphere_law(sphere_material, cylinder)
    ck = disk_torsion_coefficient(sphere_pressure)
    e = np.asarray(cylinder.torsion_arm(N_arr), dtype=float)
    out = m.reference_radius * (e / (ck * c_ref * N_arr**g)) ** (1.0 / (1.0 - 2.0 * g))
    return float(out) if out.ndim == 0 else out


def slender_equivalent_radius(
    half_length: float,
    N: ArrayLike,
    sphere_material: Material | str,
    *,
    sphere_pressure: Any = "hertz",
) -> Any:
    """Slender-patch limit of :func:`equivalent_sphere_radius`, ``e_cyl = b/2`` [m].

    ``R_eq ≈ R_ref [b / (2 c_k c_ref N^γ_s)]^(1/(1-2γ_s))`` (theory §4: m_max ≈ μ N b/2).

    Args:
        half_length: Hemicylinder half-length b = L/2 [m].
        N: Normal force(s) [N], > 0.
        sphere_material: Material of the hemisphere.
        sphere_pressure: Its pressure profile.
    """
    b = check.positive("half_length", half_length, "m")
    N_arr = check.forces("N", N)
    m = material(sphere_material)
    law = m.law("hemisphere")
    ck = disk_torsion_coefficient(sphere_pressure)
    g = law.gamma
    out = m.reference_radius * (0.5 * b / (ck * law.c * N_arr**g)) ** (1.0 / (1.0 - 2.0 * g))
    return float(out) if out.ndim == 0 else out


def equivalent_sphere(
    cylinder: Hemicylinder, N: float, *, sphere_pressure: Any = "hertz"
) -> Hemisphere:
    """The :class:`Hemisphere` of radius :func:`equivalent_sphere_radius` (same material)."""
    R = equivalent_sphere_radius(cylinder, N, sphere_pressure=sphere_pressure)
    return Hemisphere(R, cylinder.material, pressure=sphere_pressure)
