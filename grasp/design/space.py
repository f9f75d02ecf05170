"""Design points and design spaces: fingertip shape, size, material and friction.

A :class:`Design` is one fingertip that every contact of a task uses. A
:class:`DesignSpace` enumerates designs over a grid or draws seeded random samples; an
:class:`Envelope` is the size limit a design must fit (a design outside it is reported as
infeasible, never dropped silently).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasp import _validation as check
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.materials import material
from grasp.contact.patch import pressure_exponent
from grasp.contact.power_law import SHAPES, check_shape
from grasp.errors import ValidationError

#: Pressure profiles the design programs can write in closed form for both shapes.
DESIGN_PRESSURES: tuple[str, ...] = ("hertz", "uniform")


def _canonical(x: float) -> float:
    """Round to 12 significant digits so that keys survive float noise from grids."""
    return float(f"{x:.12g}")


@dataclass(frozen=True)
class Design:
    """One fingertip design.

    Attributes:
        shape: ``"hemisphere"`` or ``"hemicylinder"``.
        radius: Fingertip radius R [m].
        length: Hemicylinder length L [m] (patch half-length b = L/2); None for a hemisphere.
        material: Registered material name with a fitted law for ``shape`` (Table II).
        friction: Coulomb friction coefficient μ > 0.
        pressure: Pressure profile, ``"hertz"`` or ``"uniform"`` (theory §4).
    """

    shape: str
    radius: float
    length: float | None
    material: str
    friction: float
    pressure: str = "hertz"

    def __post_init__(self) -> None:
        check_shape(self.shape)
        object.__setattr__(self, "radius", _canonical(check.positive("radius", self.radius, "m")))
        if self.shape == "hemicylinder":
            if self.length is None:
                raise ValidationError("length", None, "a length > 0 m for a hemicylinder")
            length = _canonical(check.positive("length", self.length, "m"))
            object.__setattr__(self, "length", length)
        elif self.length is not None:
            raise ValidationError("length", self.length, "None for a hemisphere")
        object.__setattr__(self, "material", material(self.material).name)
        object.__setattr__(self, "friction", _canonical(check.positive("friction", self.friction)))
        if self.pressure not in DESIGN_PRESSURES:
            pressure_exponent(self.pressure)  # a bad name raises the usual error
            raise ValidationError("pressure", self.pressure, f"one of {DESIGN_PRESSURES}")
        self.fingertip()  # the material has a law for this shape

    def fingertip(self) -> Hemisphere | Hemicylinder:
        """The fingertip with the size scaling of theory §2 applied."""
        if self.shape == "hemisphere":
            return Hemisphere(self.radius, self.material, pressure=self.pressure)
        return Hemicylinder(self.radius, self.length, self.material, pressure=self.pressure)

    @property
    def key(self) -> str:
        """Canonical text key of the design (part of the database's primary key)."""
        return json.dumps(
            [self.shape, self.radius, self.length, self.material, self.friction, self.pressure]
        )

    def to_dict(self) -> dict[str, Any]:
        """The design's fields of a ``grasp design --json`` record (SI units, docs/formats.md)."""
        return {
            "shape": self.shape,
            "radius": self.radius,
            "length": self.length,
            "material": self.material,
            "friction": self.friction,
            "pressure": self.pressure,
        }


@dataclass(frozen=True)
class Envelope:
    """Size limits of a fingertip design.

    Attributes:
        radius: (min, max) radius R [m].
        length: (min, max) hemicylinder length L [m].
        max_footprint: Optional largest footprint [m²]: ``π R²`` for a hemisphere, ``2 R L``
            for a hemicylinder (the area the fingertip covers seen along the contact normal).
    """

    radius: tuple[float, float] = (1e-3, 0.05)
    length: tuple[float, float] = (1e-3, 0.1)
    max_footprint: float | None = None

    def __post_init__(self) -> None:
        for name in ("radius", "length"):
            lo, hi = (check.positive(f"envelope.{name}", v, "m") for v in getattr(self, name))
            if lo > hi:
                raise ValidationError(f"envelope.{name}", (lo, hi), "min <= max")
            object.__setattr__(self, name, (lo, hi))
        if self.max_footprint is not None:
            value = check.positive("envelope.max_footprint", self.max_footprint, "m²")
            object.__setattr__(self, "max_footprint", value)

    @staticmethod
    def footprint(shape: str, radius: float, length: float | None) -> float:
        """Footprint area [m²]: ``π R²`` (hemisphere) or ``2 R L`` (hemicylinder)."""
        return math.pi * radius**2 if shape == "hemisphere" else 2.0 * radius * float(length)

    def violation(self, design: Design) -> str | None:
        """Why ``design`` does not fit (a sentence with the numbers), or None if it fits."""
        tol = 1e-12
        lo, hi = self.radius
        if not lo * (1 - tol) <= design.radius <= hi * (1 + tol):
            return f"radius {design.radius:.6g} m outside the envelope [{lo:.6g}, {hi:.6g}] m"
        if design.shape == "hemicylinder":
            lo, hi = self.length
            if not lo * (1 - tol) <= design.length <= hi * (1 + tol):
                return f"length {design.length:.6g} m outside the envelope [{lo:.6g}, {hi:.6g}] m"
        if self.max_footprint is not None:
            area = self.footprint(design.shape, design.radius, design.length)
            if area > self.max_footprint * (1 + 1e-9):
                return (
                    f"footprint {area:.6g} m² exceeds the envelope's max_footprint "
                    f"{self.max_footprint:.6g} m²"
                )
        return None


@dataclass(frozen=True)
class DesignSpace:
    """Which designs a study evaluates.

    Attributes:
        shapes: Fingertip shapes.
        materials: Material names.
        friction: Friction coefficients μ.
        radius: Radii R [m] of the grid (with ``sampling="random"``: only min and max are used).
        length: Hemicylinder lengths L [m] (same rule).
        pressure: Pressure profile of every design.
        sampling: ``"grid"`` (every combination) or ``"random"`` (``samples`` draws of R and L,
            uniform in log between the min and max, per shape × material × friction).
        samples: Number of random draws per shape × material × friction.
        seed: Seed of the random draws.
    """

    shapes: tuple[str, ...] = SHAPES
    materials: tuple[str, ...] = ("RTV 23", "RTV 1701", "RTV 240")
    friction: tuple[float, ...] = (1.0,)
    radius: tuple[float, ...] = (7.6e-3,)
    length: tuple[float, ...] = (15.2e-3,)
    pressure: str = "hertz"
    sampling: str = "grid"
    samples: int = 16
    seed: int = 0
    extra: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.sampling not in ("grid", "random"):
            raise ValidationError("design.sampling", self.sampling, '"grid" or "random"')
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise ValidationError("design.samples", self.samples, "an integer >= 1")
        for name in ("shapes", "materials", "friction", "radius", "length"):
            if not getattr(self, name):
                raise ValidationError(f"design.{name}", getattr(self, name), "a non-empty list")

    def count(self) -> int:
        """Number of designs :meth:`designs` gives, computed without building them."""
        per = self.samples if self.sampling == "random" else len(self.radius)
        sizes = sum(
            per * (1 if shape == "hemisphere" or self.sampling == "random" else len(self.length))
            for shape in self.shapes
        )
        return sizes * len(self.materials) * len(self.friction)

    def designs(self) -> list[Design]:
        """Every design of the space, in a deterministic order."""
        out: list[Design] = []
        rng = np.random.default_rng(self.seed)
        for shape in self.shapes:
            for mat in self.materials:
                for mu in self.friction:
                    out.extend(self._sizes(shape, mat, mu, rng))
        return out

    def _sizes(self, shape: str, mat: str, mu: float, rng: np.random.Generator) -> list[Design]:
        def make(r: float, length: float | None) -> Design:
            return Design(shape, r, length, mat, mu, self.pressure)

        if self.sampling == "grid":
            if shape == "hemisphere":
                return [make(r, None) for r in self.radius]
            return [make(r, ell) for r in self.radius for ell in self.length]
        r_lo, r_hi = min(self.radius), max(self.radius)
        l_lo, l_hi = min(self.length), max(self.length)
        radii = _log_uniform(rng, r_lo, r_hi, self.samples)
        lengths = _log_uniform(rng, l_lo, l_hi, self.samples)
        if shape == "hemisphere":
            return [make(r, None) for r in radii]
        return [make(r, ell) for r, ell in zip(radii, lengths, strict=True)]


def _log_uniform(rng: np.random.Generator, lo: float, hi: float, n: int) -> Sequence[float]:
    return np.exp(rng.uniform(math.log(lo), math.log(hi), n)).tolist()
