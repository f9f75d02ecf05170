"""Soft fingertips: hemispheres and hemicylinders of a given size and material.

A fingertip turns a normal force into a patch (power law, Eq. 18) and a patch into friction
limits (theory §4). The material's law is measured at R = b = 7.6 mm; other sizes use the
*derived* scaling of theory §2:

- hemisphere: ``c_sph(R) = c_ref (R/R_ref)^(1-2γ)``;
- hemicylinder: ``c_cy(R, b) = c_ref (R/R_ref)^(1-γ) (b/b_ref)^(-γ)``.

**On a curved object** (an extrapolation beyond the seed, which measured patches on a flat
plate; off unless ``object_curvature`` is given): the object's curvature at the contact
shrinks the gap between the surfaces, as if the tip were smaller. The size scaling is applied
with the tip radius replaced by the Hertz effective radius (Johnson, *Contact Mechanics*,
§4.2):

- hemisphere, object principal curvatures ``κ1, κ2``:
  ``1/R*² = (1/R + κ1)(1/R + κ2)`` (the geometric mean of the relative curvatures; on a
  sphere of radius ``R_o`` this is ``1/R* = 1/R + 1/R_o``), and
  ``c = c_sph(R*) = c_sph(R) (R*/R)^(1-2γ)``;
- hemicylinder, object normal curvature ``κ_x`` across the tip's axis (contact ``x``):
  ``1/R*_x = 1/R + κ_x`` and ``c = c_cy(R, b) (R*_x/R)^(1-γ)``. The patch length stays
  ``2b = L``: the curvature along the axis ``κ_y`` is kept for the record but not used (the
  law has no way to shorten the line contact), so a hemicylinder across a curved surface
  is credited its full length; ``extrapolation_warning`` says so when ``κ_y b`` exceeds
  :data:`AXIAL_BEND`.

At linear elasticity (n = 1, γ_sph = 1/3) the hemisphere's rule is Hertz's
``a ∝ (N R*)^(1/3)``. Concave curvatures (``κ < 0``, a hollow) are taken as flat: the
correction only ever shrinks the patch below the measured flat-plate one, never credits a
larger patch or more torsion than the seed measured.

A size above 1 m is refused and one above 0.1 m or below 0.1 mm draws a
:class:`~grasp.errors.PlausibilityWarning` (:mod:`grasp.plausibility`: most often
millimetres typed as metres). Both scalings are extrapolations away from the reference
size; ``extrapolation_warning``
(:attr:`Hemisphere.extrapolation_warning`, :attr:`Hemicylinder.extrapolation_warning`)
says so when a size is more than a factor :data:`EXTRAPOLATION_FACTOR` from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from grasp import _validation as check
from grasp import plausibility
from grasp.contact import patch
from grasp.contact.materials import Material, material
from grasp.contact.power_law import PowerLaw

#: Sizes within this factor of the calibration size are not flagged as extrapolated.
EXTRAPOLATION_FACTOR = 2.0
#: A hemicylinder on an object that turns by more than this [rad] along its axis over the
#: half-length is flagged (its line contact is credited the full length, module docstring).
AXIAL_BEND = 0.1


def _curvature(value: Any) -> tuple[float, float] | None:
    """``object_curvature``: None (off) or two finite curvatures [1/m]."""
    if value is None:
        return None
    k = check.vector("object_curvature", value, 2)
    return (float(k[0]), float(k[1]))


def _shrink(radius: float, kappa: float) -> float:
    """``1 + R max(κ, 0)`` = ``R (1/R + κ)``: a hollow counts as flat (module docstring)."""
    return 1.0 + radius * max(kappa, 0.0)


def _c_range(own: float, linear: float) -> tuple[float, float]:
    """The two scalings' ``c`` in order (the same value, to rounding, at the reference size)."""
    return (min(own, linear), max(own, linear))


def _ratios_warning(kind: str, ratios: dict[str, float]) -> str | None:
    far = {
        k: v
        for k, v in ratios.items()
        if not 1.0 / EXTRAPOLATION_FACTOR <= v <= EXTRAPOLATION_FACTOR
    }
    if not far:
        return None
    parts = ", ".join(f"{k} is {v:.2g}x the reference" for k, v in far.items())
    return (
        f"{kind}: {parts}; the size scaling is calibrated at R = b = 7.6 mm "
        "(theory §2) and this is an extrapolation"
    )


@dataclass(frozen=True)
class Hemisphere:
    """A hemispherical soft fingertip; its patch is a disk of radius ``a = c_sph(R) N^γ``.

    Attributes:
        radius: Fingertip radius R [m].
        material: A :class:`Material` or its registered name; needs a hemisphere law.
        pressure: Pressure profile on the disk, ``"hertz"``, ``"uniform"``,
            ``"paraboloid"`` (a linear pressure field, docs/fidelity.md) or k > 0.
        object_curvature: The object's principal curvatures ``(κ1, κ2)`` [1/m] at the
            contact (> 0 convex), or None (default): the flat-plate law of the seed. Given,
            the law is that of the effective radius ``R*`` (module docstring).
    """

    radius: float
    material: Material | str
    pressure: Any = "hertz"
    object_curvature: tuple[float, float] | None = None
    law: PowerLaw = field(init=False, repr=False, compare=False)

    shape = "hemisphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check.positive("radius", self.radius, "m"))
        plausibility.tip_size("radius", self.radius)
        object.__setattr__(self, "object_curvature", _curvature(self.object_curvature))
        mat = material(self.material)
        object.__setattr__(self, "material", mat)
        patch.pressure_profile(self.pressure)
        ref = mat.law("hemisphere")
        scale = (self.radius / mat.reference_radius) ** (1.0 - 2.0 * ref.gamma)
        scale *= self.curvature_factor_for(ref.gamma)
        object.__setattr__(self, "law", PowerLaw(ref.c * scale, ref.gamma, "hemisphere"))

    @property
    def effective_radius(self) -> float:
        """Hertz effective radius ``R*`` [m]: ``1/R*² = (1/R + κ1)(1/R + κ2)``; R when flat."""
        if self.object_curvature is None:
            return self.radius
        k1, k2 = self.object_curvature
        return self.radius / math.sqrt(_shrink(self.radius, k1) * _shrink(self.radius, k2))

    def curvature_factor_for(self, gamma: float) -> float:
        """``(R*/R)^(1-2γ)``: the patch on the object over the patch on a flat plate."""
        return (self.effective_radius / self.radius) ** (1.0 - 2.0 * gamma)

    @property
    def gamma(self) -> float:
        """Power-law exponent γ_sph."""
        return self.law.gamma

    @property
    def torsion_coefficient(self) -> float:
        """``c_k`` of the pressure profile: ``m_max = c_k μ N a``."""
        return patch.disk_torsion_coefficient(self.pressure)

    def half_width(self, N: ArrayLike) -> Any:
        """Patch radius ``a = c N^γ`` [m] at normal force ``N`` [N]."""
        return self.law.half_width(N)

    def patch_area(self, N: ArrayLike) -> Any:
        """Patch area ``π a²`` [m²]."""
        a = np.asarray(self.half_width(N))
        out = math.pi * a * a
        return float(out) if out.ndim == 0 else out

    def torsion_arm(self, N: ArrayLike) -> Any:
        """``e = m_max/(μN) = c_k a(N)`` [m], the length that scales torsion in the cone."""
        a = np.asarray(self.half_width(N))
        out = self.torsion_coefficient * a
        return float(out) if out.ndim == 0 else out

    def torsion_limit(self, N: ArrayLike, mu: float) -> Any:
        """Largest torsion ``m_max = c_k μ c N^(1+γ)`` [N·m] (theory §4)."""
        return patch.disk_torsion_limit(N, self.half_width(N), mu, self.pressure)

    def tipping_limit(self, N: ArrayLike) -> Any:
        """Largest rolling moment ``‖(m_x, m_y)‖ ≤ a N`` [N·m]."""
        return patch.disk_tipping_limit(N, self.half_width(N))

    @property
    def extrapolation_warning(self) -> str | None:
        """A message if R is far from the calibration radius, else None."""
        return _ratios_warning("hemisphere", {"R": self.radius / self.material.reference_radius})

    @property
    def c_range(self) -> tuple[float, float]:
        """``(low, high)`` of ``c`` [m·N^-γ] at this size over the two size scalings.

        The law's own: ``c ∝ R*^(1-2γ)``, derived for a power-law material (module
        docstring); a linear-elastic (Hertz) one: ``c ∝ R*^(1/3)``, with the same γ. Both
        start from the material's ``c`` at its reference radius, so the range is one point
        there and widens away from it; its low end is the worst case of an extrapolated size
        (the smallest patch at every force).
        """
        ref = self.material.law("hemisphere")
        ratio = self.effective_radius / self.material.reference_radius
        return _c_range(self.law.c, ref.c * ratio ** (1.0 / 3.0))


@dataclass(frozen=True)
class Hemicylinder:
    """A hemicylindrical soft fingertip; its patch is the rectangle ``2a × 2b``, ``b = L/2``.

    Attributes:
        radius: Cylinder radius R [m].
        length: Cylinder length L [m]; the patch half-length is ``b = L/2``.
        material: A :class:`Material` or its registered name; needs a hemicylinder law.
        pressure: Pressure profile across the width: ``"hertz"``, ``"uniform"`` or k > 0.
        object_curvature: The object's normal curvatures ``(κ_x, κ_y)`` [1/m] at the
            contact across (contact ``x``) and along (``y``) the tip's axis, or None
            (default): the flat-plate law. Given, the width follows ``R*_x``; ``κ_y`` is not
            used (module docstring).
    """

    radius: float
    length: float
    material: Material | str
    pressure: Any = "hertz"
    object_curvature: tuple[float, float] | None = None
    law: PowerLaw = field(init=False, repr=False, compare=False)

    shape = "hemicylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check.positive("radius", self.radius, "m"))
        object.__setattr__(self, "length", check.positive("length", self.length, "m"))
        plausibility.tip_size("radius", self.radius)
        plausibility.tip_size("length", self.length)
        object.__setattr__(self, "object_curvature", _curvature(self.object_curvature))
        mat = material(self.material)
        object.__setattr__(self, "material", mat)
        patch.pressure_exponent(self.pressure)
        ref = mat.law("hemicylinder")
        g = ref.gamma
        scale = (self.radius / mat.reference_radius) ** (1.0 - g) * (
            self.half_length / mat.reference_half_length
        ) ** (-g)
        scale *= self.curvature_factor_for(g)
        object.__setattr__(self, "law", PowerLaw(ref.c * scale, g, "hemicylinder"))

    @property
    def effective_radius(self) -> float:
        """Effective radius across the axis ``R*_x`` [m]: ``1/R*_x = 1/R + κ_x``; R when flat."""
        if self.object_curvature is None:
            return self.radius
        return self.radius / _shrink(self.radius, self.object_curvature[0])

    def curvature_factor_for(self, gamma: float) -> float:
        """``(R*_x/R)^(1-γ)``: the half-width on the object over that on a flat plate."""
        return (self.effective_radius / self.radius) ** (1.0 - gamma)

    @property
    def half_length(self) -> float:
        """Patch half-length ``b = L/2`` [m], fixed by the cylinder's length."""
        return 0.5 * self.length

    @property
    def gamma(self) -> float:
        """Power-law exponent γ_cy."""
        return self.law.gamma

    def half_width(self, N: ArrayLike) -> Any:
        """Patch half-width ``a = c N^γ`` [m] across the axis at normal force ``N`` [N]."""
        return self.law.half_width(N)

    def patch_area(self, N: ArrayLike) -> Any:
        """Patch area ``4 a b`` [m²]."""
        out = 4.0 * np.asarray(self.half_width(N)) * self.half_length
        return float(out) if out.ndim == 0 else out

    def torsion_arm(self, N: ArrayLike) -> Any:
        """``e = m_max/(μN) = b · ratio(a/b)`` [m] (theory §4); e → b/2 for a slender patch."""
        a = np.atleast_1d(np.asarray(self.half_width(N), dtype=float))
        b = self.half_length
        out = np.full(a.shape, 0.5 * b)
        pos = a > 0
        if np.any(pos):
            out[pos] = b * patch.rectangle_torsion_ratios(a[pos], b, self.pressure)
        return float(out[0]) if np.ndim(N) == 0 else out

    def torsion_limit(self, N: ArrayLike, mu: float) -> Any:
        """Largest torsion ``m_max = μ N e(a(N), b)`` [N·m] (theory §4)."""
        mu = check.nonnegative("mu", mu)
        N_arr = check.forces("N", N)
        out = mu * N_arr * np.asarray(self.torsion_arm(N_arr))
        return float(out) if out.ndim == 0 else out

    def tipping_limits(self, N: ArrayLike) -> tuple[Any, Any]:
        """Centre-of-pressure limits ``(b N, a(N) N)`` on ``(|m_x|, |m_y|)`` [N·m]."""
        N_arr = check.forces("N", N)
        a = np.asarray(self.half_width(N_arr))
        mx, my = self.half_length * N_arr, a * N_arr
        if N_arr.ndim == 0:
            return float(mx), float(my)
        return mx, my

    @property
    def extrapolation_warning(self) -> str | None:
        """A message if the size or the object's curvature is an extrapolation, else None.

        Flagged: R or b far from the calibration size, or an object that curves along the
        axis by more than :data:`AXIAL_BEND` over the half-length.
        """
        m = self.material
        size = _ratios_warning(
            "hemicylinder",
            {
                "R": self.radius / m.reference_radius,
                "b": self.half_length / m.reference_half_length,
            },
        )
        bend = self.axial_bend
        if bend <= AXIAL_BEND:
            return size
        note = (
            f"hemicylinder: the object curves along its axis (κ_y b = {bend:.2g} rad over the "
            f"half-length b); the patch is still credited its full length 2b = "
            f"{2e3 * self.half_length:.3g} mm, which overstates its torsion"
        )
        return note if size is None else f"{size}; {note}"

    @property
    def c_range(self) -> tuple[float, float]:
        """``(low, high)`` of ``c`` [m·N^-γ] at this size over the two size scalings.

        The law's own: ``c ∝ R*^(1-γ) b^(-γ)``, derived for a power-law material (module
        docstring); a linear-elastic (Hertz) one: ``c ∝ (R*/b)^(1/2)``, with the same γ.
        Both start from the material's ``c`` at its reference size, so the range is one
        point there; its low end is the worst case of an extrapolated size.
        """
        m = self.material
        ref = m.law("hemicylinder")
        ratio = (self.effective_radius / m.reference_radius) / (
            self.half_length / m.reference_half_length
        )
        return _c_range(self.law.c, ref.c * ratio**0.5)

    @property
    def axial_bend(self) -> float:
        """``max(κ_y, 0) b`` [rad]: how far the object turns along the axis over b (0 flat)."""
        if self.object_curvature is None:
            return 0.0
        return max(self.object_curvature[1], 0.0) * self.half_length


Fingertip = Hemisphere | Hemicylinder


def contact_curvatures(shape: str, tensor: ArrayLike, frame: ArrayLike) -> tuple[float, float]:
    """The ``object_curvature`` of a fingertip of ``shape`` at a contact [1/m].

    Args:
        shape: ``"hemisphere"`` or ``"hemicylinder"``.
        tensor: The object's shape operator at the contact point, world axes (3×3,
            :meth:`grasp.geometry.GraspObject.curvature_tensor`).
        frame: The contact frame (columns x, y, z in the world; a hemicylinder's axis is y).

    Returns:
        A hemisphere's principal curvatures ``(κ1, κ2)`` (the eigenvalues of the tensor on
        the contact's tangent plane, ``κ1 ≥ κ2``); a hemicylinder's normal curvatures
        ``(κ_x, κ_y)`` across and along its axis.
    """
    s = np.asarray(tensor, dtype=float)
    f = np.asarray(frame, dtype=float)
    x, y = f[:, 0], f[:, 1]
    sxx, sxy, syy = x @ s @ x, x @ s @ y, y @ s @ y
    if shape == "hemicylinder":
        return (float(sxx), float(syy))
    mean, rad = 0.5 * (sxx + syy), math.sqrt(0.25 * (sxx - syy) ** 2 + sxy * sxy)
    return (float(mean + rad), float(mean - rad))
