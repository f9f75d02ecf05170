"""Uncertainty sets and their worst cases: friction ranges, power-law regions, load ranges.

A robust grip force holds for every value in a stated set (theory §9). Each set here comes
with the worst case the solver uses, and whether that worst case is exact or a bound:

- **Friction** ``μ ∈ [μ_min, μ_max]`` (:class:`Range`): every contact constraint tightens as
  μ falls, so solving with ``μ_min`` is the exact worst case. A friction safety factor ``k``
  then divides ``μ_min`` (:attr:`grasp.grasping.problem.Contact.friction_safety_factor`).
- **Power law** ``(c, γ)`` in a box ``[c_min, c_max] × [γ_min, γ_max]``
  (:class:`PowerLawRegion`): the patch ``a(N) = c N^γ`` is smallest at ``c_min`` and at
  ``γ_max`` for ``N < 1 N`` or ``γ_min`` for ``N > 1 N``: the pointwise minimum
  ``a_min(N)`` over the box is exact. It is not a power law, so the solve uses the power law
  through ``a_min`` at the ends of the force range it reaches (the log-log chord); since
  ``ln a_min`` is concave in ``ln N`` the chord lies below ``a_min`` on that range: a bound
  (conservative), checked against ``a_min`` afterwards.
- **Load** (:func:`load_vertices`): an object mass ``m ∈ [m_min, m_max]`` and a centre of
  mass in a box give the gravity wrench ``[m g; (R c) × m g]``, bilinear in ``(m, c)``, so
  every load of the set is a convex combination of the vertices' loads. The vertices become
  load cases. For convex contact models (point, fixed patch) holding every vertex means
  holding every load of the set (exact); for variable patches (power law, hemicylinder)
  the admissible set is not convex and only the vertices are guaranteed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp.errors import ValidationError


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValidationError(where, value, "a finite number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValidationError(where, value, "a finite number") from None
    if not math.isfinite(x):
        raise ValidationError(where, value, "a finite number")
    return x


@dataclass(frozen=True)
class Range:
    """A closed interval ``[low, high]`` of a scalar (``low == high`` is a single value).

    Attributes:
        low: Smallest value.
        high: Largest value (≥ low).
        name: What the range is of, for messages (``"fingertip.friction"``).
    """

    low: float
    high: float
    name: str = "range"

    def __post_init__(self) -> None:
        lo = _number(f"{self.name}.min", self.low)
        hi = _number(f"{self.name}.max", self.high)
        if hi < lo:
            raise ValidationError(
                f"{self.name}.max",
                hi,
                f"max >= min = {lo:g}",
                detail="swap them, or give one number for a known value",
            )
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    @classmethod
    def parse(cls, where: str, value: Any, *, positive: bool = False) -> Range:
        """A number (a single value) or a table/dict ``{min = .., max = ..}``."""
        if isinstance(value, dict):
            missing = [k for k in ("min", "max") if k not in value]
            extra = [k for k in value if k not in ("min", "max")]
            if missing or extra:
                raise ValidationError(
                    where,
                    value,
                    "a range {min = ..., max = ...}",
                    detail=f"missing {missing}" if missing else f"unknown keys {extra}",
                )
            r = cls(value["min"], value["max"], where)
        else:
            x = _number(where, value)
            r = cls(x, x, where)
        if positive and r.low <= 0.0:
            raise ValidationError(f"{where}.min", r.low, "a number > 0")
        return r

    def to_dict(self) -> dict[str, float]:
        """``{"min": low, "max": high}``."""
        return {"min": self.low, "max": self.high}


@dataclass(frozen=True)
class PowerLawRegion:
    """A box of power-law parameters ``c ∈ [c_min, c_max]`` [m·N^-γ], ``γ ∈ [γ_min, γ_max]``.

    The half-width ``a = c N^γ`` is uncertain within the box; :meth:`min_half_width` is its
    exact pointwise minimum, :meth:`conservative_law` a power law below it on a force range.
    """

    c: Range
    gamma: Range

    def __post_init__(self) -> None:
        if self.c.low <= 0.0:
            raise ValidationError(f"{self.c.name}.min", self.c.low, "c > 0 m·N^-γ")
        if self.gamma.low < 0.0 or self.gamma.high > 1.0:
            raise ValidationError(
                self.gamma.name, self.gamma.to_dict(), "exponents in [0, 1] (theory §2)"
            )

    @classmethod
    def from_fit(cls, fit: Any) -> PowerLawRegion:
        """The box of a fit's 95 % confidence intervals.

        ``fit`` is a :class:`~grasp.contact.fitting.PowerLawFit` or its ``to_dict()``.
        """
        c_ci = fit["c_ci"] if isinstance(fit, dict) else fit.c_ci
        g_ci = fit["gamma_ci"] if isinstance(fit, dict) else fit.gamma_ci
        return cls(Range(c_ci[0], c_ci[1], "c"), Range(g_ci[0], g_ci[1], "gamma"))

    def min_half_width(self, N: ArrayLike) -> NDArray[np.float64]:
        """``a_min(N) = min_{(c, γ) in the box} c N^γ`` [m] at normal forces N > 0 [N] (exact)."""
        N = np.asarray(N, dtype=float)
        lnN = np.log(N)
        g = np.where(lnN < 0.0, self.gamma.high, self.gamma.low)
        return self.c.low * np.exp(g * lnN)

    def conservative_law(self, f_low: float, f_high: float) -> tuple[float, float]:
        """``(c, γ)`` of the log-log chord of :meth:`min_half_width` over ``[f_low, f_high]``.

        ``ln a_min`` is concave in ``ln N`` (a minimum of linear functions), so the chord is
        ≤ ``a_min`` on the interval (equal at its ends): a power law that is safe there.
        """
        lo, hi = float(f_low), float(f_high)
        if not 0.0 < lo <= hi:
            raise ValidationError("force range", (lo, hi), "0 < f_low <= f_high [N]")
        a_lo, a_hi = self.min_half_width([lo, hi])
        if hi / lo < 1.0 + 1e-12:
            return float(a_lo / lo**self.gamma.low), float(self.gamma.low)
        gamma = float(np.log(a_hi / a_lo) / np.log(hi / lo))
        return float(a_lo / lo**gamma), gamma

    def to_dict(self) -> dict[str, Any]:
        """``{"c": {min, max}, "gamma": {min, max}}`` (c in m·N^-γ)."""
        return {"c": self.c.to_dict(), "gamma": self.gamma.to_dict()}


def load_vertices(
    wrenches: ArrayLike,
    gravity: ArrayLike,
    mass: Range,
    center_of_mass: Sequence[Range] | None = None,
    rotation: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Load cases at the vertices of a mass and centre-of-mass box (module docstring).

    Args:
        wrenches: (K, 6) extra wrenches [N, N·m], world, about the object origin.
        gravity: Gravity acceleration [m/s²], world.
        mass: Object mass range [kg].
        center_of_mass: Three ranges [m], the centre of mass in the object's frame relative
            to its origin (None: at the origin).
        rotation: 3×3 object rotation in the world (columns: object axes), identity if None.

    Returns:
        (K · V, 6) total external wrenches (gravity included) about the object origin,
        world frame; V = 2 × 8 vertices (fewer when a range is a single value).
    """
    W = np.atleast_2d(np.asarray(wrenches, dtype=float))
    g = np.asarray(gravity, dtype=float).reshape(3)
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    com = center_of_mass if center_of_mass is not None else [Range(0.0, 0.0)] * 3
    masses = sorted({mass.low, mass.high})
    corners = list(itertools.product(*[sorted({r.low, r.high}) for r in com]))
    out = []
    for w in W:
        for m in masses:
            for c in corners:
                f = m * g
                out.append(w + np.concatenate([f, np.cross(R @ np.asarray(c), f)]))
    unique: list[NDArray[np.float64]] = []
    for w in out:  # a single-valued range gives each vertex twice
        if not any(np.array_equal(w, u) for u in unique):
            unique.append(w)
    return np.array(unique)
