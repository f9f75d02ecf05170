"""Contact wrench models: what a contact can transmit, exactly (theory §4-5).

A contact wrench is written in its contact frame about the contact point,
``λ = (f_x, f_y, f_z, m_x, m_y, m_z)`` (theory §1: z is the inward normal). A model selects
the components it can transmit (:attr:`ContactModel.selection`) and says which of them are
admissible. Every model offers an exact :meth:`ContactModel.violation` in newtons, which the
solvers' results are checked against, whatever approximation the solver used.

- :class:`PointContact` (``"point"``): f; ``‖(f_x, f_y)‖ ≤ μ f_z``; convex.
- :class:`FixedPatch` (``"fixed_patch"``): f, m_z; ``‖(f_x, f_y, m_z/e)‖ ≤ μ f_z``; convex.
- :class:`FixedPatch` (``"fixed_patch_linear"``): f, m_z; ``‖f_t‖ ≤ μ f_z`` and
  ``|m_z| ≤ μ e f_z``; convex.
- :class:`PowerLawPatch` (``"power_law"``): f, m_z; the ellipsoid with
  ``e(f_z) = c_k c f_z^γ``; not convex.
- :class:`HemicylinderPatch` (``"hemicylinder"``): f, m; the ellipsoid with
  ``e(a(f_z), b)`` and tipping limits; not convex.

The "ellipsoid" is the Xydas-Kao limit surface ``(‖f_t‖/(μ f_z))² + (m_z/m_max)² ≤ 1`` with
``m_max = μ e f_z`` (theory §4), i.e. the second-order cone ``‖(f_x, f_y, m_z/e)‖ ≤ μ f_z``.

**Units of a violation.** Force excesses are in N. A moment excess is turned into newtons by
dividing by the model's reference length: the torsion arm ``e`` for torsion (that is what the
cone does), the half-length ``b`` for the hemicylinder's tipping moments. Components a model
cannot transmit must be zero; a non-zero one counts as its magnitude, moments divided by the
reference length (1 mm for a point contact, :data:`POINT_REFERENCE_LENGTH`).

The names, parameters and builders of the models are the contact kinds' registry
(:mod:`grasp.contact.kinds`, with ``make_model``); this module holds the model classes of the
built-in kinds.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.patch import rectangle_coupling_rows
from grasp.errors import UnknownNameError, ValidationError

#: Length [m] that turns a stray moment on a point contact into newtons in a violation.
POINT_REFERENCE_LENGTH = 1e-3

#: Smallest normal force [N] at which a variable patch is evaluated; below it the patch
#: is treated as this small (its torsion arm tends to 0 with f_z anyway).
MIN_PATCH_FORCE = 1e-12

#: A contact whose normal force is below this [N] (solver round-off on a released finger)
#: reports utilisation 0 when it also carries no tangential load (< this, or < this·1 cm
#: of torsion), instead of the ratio of two round-off numbers.
RELEASED_FORCE = 1e-9


def _wrench(w: ArrayLike) -> NDArray[np.float64]:
    if type(w) is np.ndarray and w.shape == (6,) and w.dtype == np.float64:
        return w  # the solvers' rows: no conversion (this is on every exact check)
    arr = np.asarray(w, dtype=float).reshape(-1)
    if arr.size != 6:
        raise ValidationError("wrench_local", w, "6 numbers (f_x, f_y, f_z, m_x, m_y, m_z)")
    return arr


def _floats(w: ArrayLike) -> list[float]:
    """The six components as Python floats.

    Scalar arithmetic on them is several times faster than on numpy scalars, and the exact
    checks run on every solve.
    """
    if type(w) is list and len(w) == 6 and all(type(x) is float for x in w):
        return w  # already floats (the exact checks pass rows of ``W.tolist()``)
    return _wrench(w).tolist()


def ellipsoid_norm(wrench_local: ArrayLike, arm: float) -> float:
    """``‖(f_x, f_y, m_z/e)‖`` [N], the left side of the soft-finger cone (theory §5)."""
    w = wrench_local if type(wrench_local) is list else _floats(wrench_local)
    if arm > 0.0:
        return math.sqrt(w[0] ** 2 + w[1] ** 2 + (w[5] / arm) ** 2)
    if w[5] != 0.0:
        return math.inf
    return math.hypot(w[0], w[1])


@functools.cache
def _unselected(selection: tuple[int, ...]) -> tuple[int, ...]:
    """Wrench components not in ``selection`` (cached: this is on every exact check)."""
    return tuple(j for j in range(6) if j not in selection)


class ContactModel(ABC):
    """What one contact can transmit. Subclasses are frozen dataclasses.

    Attributes:
        mu: Coulomb friction coefficient (dimensionless, > 0).
        name: Model name, one of ``grasp.contact.kinds.names()`` (the kind registry).
        selection: Indices into ``(f_x, f_y, f_z, m_x, m_y, m_z)`` of the transmitted
            components.
        convex: Whether the admissible set is convex (then conic solvers are exact).
    """

    mu: float
    name: ClassVar[str]
    selection: ClassVar[tuple[int, ...]]
    convex: ClassVar[bool]

    @property
    def dim(self) -> int:
        """Number of transmitted wrench components."""
        return len(self.selection)

    @property
    def has_torsion(self) -> bool:
        """Whether the model transmits a moment ``m_z`` about the normal."""
        return 5 in self.selection

    def torsion_arm(self, f_z: float) -> float:
        """``e = m_max/(μ f_z)`` [m] at normal force ``f_z`` [N]; 0 without torsion."""
        return 0.0

    def torsion_limit(self, f_z: float) -> float:
        """Largest torsion ``m_max = μ e(f_z) f_z`` [N·m] at ``f_z`` [N] (theory §4)."""
        f = max(float(f_z), 0.0)
        return self.mu * self.torsion_arm(f) * f

    def half_width(self, f_z: float) -> float | None:
        """Patch half-width (hemisphere: radius) [m] at ``f_z`` [N], or None (point)."""
        return None

    @property
    def half_length(self) -> float | None:
        """Patch half-length ``b`` [m] (hemicylinder only), else None."""
        return None

    def _stray(self, w: NDArray[np.float64], length: float) -> float:
        """Magnitude of components the model cannot transmit, moments over ``length``."""
        out = 0.0
        for j in _unselected(self.selection):
            out = max(out, abs(float(w[j])) / (length if j >= 3 else 1.0))
        return out

    def violation(self, wrench_local: ArrayLike) -> float:
        """Exact constraint violation of a local wrench, ≥ 0 and 0 when admissible [N]."""
        return self._violation(_floats(wrench_local))

    @abstractmethod
    def _violation(self, w: list[float]) -> float:
        """:meth:`violation` of the six components given as Python floats.

        No checks: the exact checks of every solve call it on rows of ``W.tolist()``.
        """

    def friction_utilisation(self, wrench_local: ArrayLike) -> float:
        """``‖f_t‖/(μ f_z)``: 1 means sliding by force alone (inf when f_z ≤ 0, f_t ≠ 0)."""
        w = _wrench(wrench_local)
        ft = math.hypot(w[0], w[1])
        if w[2] <= RELEASED_FORCE:
            return 0.0 if ft <= RELEASED_FORCE else math.inf
        return ft / (self.mu * w[2])

    def torsion_ratio(self, wrench_local: ArrayLike) -> float | None:
        """``|m_z|/m_max(f_z)`` (how close to the torsion limit), None without torsion."""
        if not self.has_torsion:
            return None
        w = _wrench(wrench_local)
        lim = self.torsion_limit(w[2])
        if lim <= 0.0:
            return 0.0 if w[5] == 0.0 else math.inf
        return abs(w[5]) / lim

    def utilisation(self, wrench_local: ArrayLike) -> float:
        """Combined friction load: ``‖(f_t, m_z/e)‖/(μ f_z)`` (≤ 1 admissible)."""
        w = _wrench(wrench_local)
        if w[2] <= RELEASED_FORCE:
            idle = math.hypot(w[0], w[1]) <= RELEASED_FORCE and abs(w[5]) <= RELEASED_FORCE * 1e-2
            return 0.0 if idle else math.inf
        return ellipsoid_norm(w, self.torsion_arm(w[2])) / (self.mu * w[2])

    def describe(self) -> str:
        """One-line human description."""
        return f"{self.name} (mu = {self.mu:g})"

    def ellipsoid_arm(self) -> float | None:
        """The constant arm e [m] of a model whose cone is ``‖(f_t, m_z/e)‖ ≤ μ f_z``, else None.

        :func:`violations` evaluates such models in numpy, all at once.
        """
        return None


#: Friction coefficients the solvers are tested on (``tests/reliability``: pinches and
#: three-finger grasps of every model against closed forms and an independent NLP). Outside
#: it the conic programs lose accuracy (μ = 1e9 put a pinch 0.6 % off its closed form,
#: μ = 1e12 150 %; μ = 1e-12 needs forces 1e12 times the load), so such values are refused.
FRICTION_RANGE = (1e-3, 1e6)


def friction_coefficient(name: str, value: Any) -> float:
    """``value`` as a friction coefficient in :data:`FRICTION_RANGE`, or a ValidationError."""
    mu = check.positive(name, value)
    lo, hi = FRICTION_RANGE
    if not lo <= mu <= hi:
        raise ValidationError(
            name,
            value,
            f"a friction coefficient in [{lo:g}, {hi:g}] (the range the solvers are tested on)",
        )
    return mu


def _mu(value: Any) -> float:
    return friction_coefficient("friction", value)


@dataclass(frozen=True)
class PointContact(ContactModel):
    """Point contact with friction: force only, ``‖(f_x, f_y)‖ ≤ μ f_z`` (theory §5).

    Attributes:
        mu: Friction coefficient, > 0.
    """

    mu: float
    name: ClassVar[str] = "point"
    selection: ClassVar[tuple[int, ...]] = (0, 1, 2)
    convex: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", _mu(self.mu))

    def _violation(self, w: list[float]) -> float:
        """``max(0, ‖f_t‖ - μ f_z, -f_z, stray)`` [N], moments over 1 mm."""
        fx, fy, fz, mx, my, mz = w
        stray = max(abs(mx), abs(my), abs(mz)) / POINT_REFERENCE_LENGTH
        return max(0.0, math.sqrt(fx * fx + fy * fy) - self.mu * fz, -fz, stray)


@dataclass(frozen=True)
class FixedPatch(ContactModel):
    """Soft finger with a patch frozen at a fixed torsion arm ``e`` (theory §5).

    ``coupling="ellipsoid"``: ``‖(f_x, f_y, m_z/e)‖ ≤ μ f_z`` (MuJoCo condim 4, elliptic).
    ``coupling="linear"``: ``‖f_t‖ ≤ μ f_z`` and ``|m_z| ≤ μ e f_z`` separately (the
    "fixed_patch_linear" model; it over-estimates the coupled capacity, theory §4).

    Attributes:
        mu: Friction coefficient, > 0.
        arm: Torsion arm ``e = m_max/(μN)`` [m], > 0.
        coupling: ``"ellipsoid"`` or ``"linear"``.
        patch_force: Normal force [N] at which the patch was frozen (metadata), or None.
        width: Patch half-width (radius) [m] at ``patch_force`` (metadata), or None.
        length: Patch half-length [m] (hemicylinder, metadata), or None.
    """

    mu: float
    arm: float
    coupling: str = "ellipsoid"
    patch_force: float | None = None
    width: float | None = None
    length: float | None = None
    selection: ClassVar[tuple[int, ...]] = (0, 1, 2, 5)
    convex: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", _mu(self.mu))
        object.__setattr__(self, "arm", check.positive("arm", self.arm, "m"))
        if self.coupling not in ("ellipsoid", "linear"):
            raise UnknownNameError("torsion coupling", self.coupling, ("ellipsoid", "linear"))

    @property
    def name(self) -> str:  # type: ignore[override]
        """``"fixed_patch"`` or ``"fixed_patch_linear"``."""
        return "fixed_patch" if self.coupling == "ellipsoid" else "fixed_patch_linear"

    def torsion_arm(self, f_z: float) -> float:
        """The fixed arm ``e`` [m]."""
        return self.arm

    def half_width(self, f_z: float) -> float | None:
        """Half-width of the frozen patch [m] (metadata), or None if not known."""
        return self.width

    @property
    def half_length(self) -> float | None:
        """Half-length of the frozen patch [m] (metadata), or None."""
        return self.length

    def _violation(self, w: list[float]) -> float:
        """Exact violation [N]: torsion excess divided by ``e``."""
        e = self.arm
        if self.coupling == "ellipsoid":
            v = ellipsoid_norm(w, e) - self.mu * w[2]
        else:
            v = max(math.hypot(w[0], w[1]) - self.mu * w[2], (abs(w[5]) - self.mu * e * w[2]) / e)
        return max(0.0, v, -w[2], self._stray(w, e))

    def ellipsoid_arm(self) -> float | None:
        """The arm ``e`` [m] of the ellipsoidal coupling, None for the linear one."""
        return self.arm if self.coupling == "ellipsoid" else None

    def utilisation(self, wrench_local: ArrayLike) -> float:
        """Ellipsoid: ``‖(f_t, m_z/e)‖/(μ f_z)``; linear: the larger of the two ratios."""
        if self.coupling == "ellipsoid":
            return super().utilisation(wrench_local)
        w = _wrench(wrench_local)
        return max(self.friction_utilisation(w), self.torsion_ratio(w) or 0.0)


@dataclass(frozen=True)
class PowerLawPatch(ContactModel):
    """Soft hemispherical finger whose disk grows as ``a = c f_z^γ`` (theory §4-5).

    ``‖(f_x, f_y, m_z/e(f_z))‖ ≤ μ f_z`` with ``e(f_z) = c_k a(f_z) = c_k c f_z^γ``, i.e. the
    ellipsoidal limit surface with ``m_max = c_k μ c f_z^(1+γ)``. Not convex (theory §5).

    Attributes:
        mu: Friction coefficient, > 0.
        fingertip: The :class:`~grasp.contact.fingertips.Hemisphere` giving c, γ and c_k.
    """

    mu: float
    fingertip: Hemisphere
    coefficient: float = field(init=False, repr=False)
    name: ClassVar[str] = "power_law"
    selection: ClassVar[tuple[int, ...]] = (0, 1, 2, 5)
    convex: ClassVar[bool] = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", _mu(self.mu))
        if not isinstance(self.fingertip, Hemisphere):
            raise ValidationError(
                "fingertip",
                self.fingertip,
                "a Hemisphere for the power_law model",
                detail="use HemicylinderPatch for hemicylinders",
            )
        tip = self.fingertip
        object.__setattr__(self, "coefficient", tip.torsion_coefficient * tip.law.c)

    @property
    def gamma(self) -> float:
        """Power-law exponent γ of the patch radius."""
        return self.fingertip.gamma

    def torsion_arm(self, f_z: float) -> float:
        """``e(f_z) = c_k c f_z^γ`` [m]."""
        f = max(float(f_z), 0.0)
        return self.coefficient * f**self.gamma if f > 0.0 else 0.0

    def arm_log_slope(self, f_z: float) -> float:
        """``d ln e / d ln f_z = γ`` (exact for a power law)."""
        return self.gamma

    def half_width(self, f_z: float) -> float | None:
        """Disk radius ``a = c f_z^γ`` [m]."""
        f = max(float(f_z), 0.0)
        law = self.fingertip.law  # f is a checked float: skip the array API's validation
        return law.c * f**law.gamma if f > 0.0 else 0.0

    def _violation(self, w: list[float]) -> float:
        """``max(0, ‖(f_t, m_z/e(f_z))‖ - μ f_z, -f_z)`` [N], torsion over ``e(f_z)``."""
        fx, fy, fz, mx, my, mz = w
        e = self.coefficient * max(fz, MIN_PATCH_FORCE) ** self.fingertip.gamma
        t = mz / e
        v = math.sqrt(fx * fx + fy * fy + t * t) - self.mu * fz
        return max(0.0, v, -fz, max(abs(mx), abs(my)) / e)

    def describe(self) -> str:
        """One-line human description."""
        return f"power_law (mu = {self.mu:g}, e = {self.coefficient:.4g} f^{self.gamma:.4g} m)"


@dataclass(frozen=True)
class HemicylinderPatch(ContactModel):
    """Soft hemicylindrical finger, rectangle ``2a(f_z) × 2b`` (theory §4-5).

    Constraints on ``(f, m)`` in the contact frame (y along the cylinder axis):

    - limit surface ``‖(f_x, f_y, m_z/e(f_z))‖ ≤ μ f_z``, ``e = b · ratio(a(f_z)/b)`` from
      :meth:`Hemicylinder.torsion_arm`;
    - tipping (centre of pressure on the patch) ``|m_x| ≤ b f_z``, ``|m_y| ≤ a(f_z) f_z``;
    - the coupling of torsion and tipping of the rectangle's contact wrench cone (Caron,
      Pham & Nakamura, ICRA 2015), eight rows
      ``s1 b f_x + s2 a f_y − μ(a+b) f_z + σ(s1 μ m_x + s2 μ m_y + m_z) ≤ 0``
      (:func:`grasp.contact.patch.rectangle_coupling_rows`, ``a = a(f_z)``): torsion needs
      pressure spread over the patch, which a centre of pressure at a corner does not have.

    Attributes:
        mu: Friction coefficient, > 0.
        fingertip: The :class:`~grasp.contact.fingertips.Hemicylinder`.
    """

    mu: float
    fingertip: Hemicylinder
    name: ClassVar[str] = "hemicylinder"
    selection: ClassVar[tuple[int, ...]] = (0, 1, 2, 3, 4, 5)
    convex: ClassVar[bool] = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", _mu(self.mu))
        if not isinstance(self.fingertip, Hemicylinder):
            raise ValidationError("fingertip", self.fingertip, "a Hemicylinder")

    @property
    def gamma(self) -> float:
        """Power-law exponent γ_cy of the half-width."""
        return self.fingertip.gamma

    @property
    def half_length(self) -> float:
        """``b = L/2`` [m]."""
        return self.fingertip.half_length

    def half_width(self, f_z: float) -> float:
        """``a(f_z) = c f_z^γ`` [m]."""
        f = max(float(f_z), 0.0)
        law = self.fingertip.law  # f is a checked float: skip the array API's validation
        return law.c * f**law.gamma if f > 0.0 else 0.0

    def torsion_arm(self, f_z: float) -> float:
        """``e(f_z) = b · ratio(a(f_z)/b)`` [m]; tends to b/2 for a slender patch."""
        f = max(float(f_z), MIN_PATCH_FORCE)
        return float(self.fingertip.torsion_arm(f))

    def arm_log_slope(self, f_z: float, step: float = 1e-4) -> float:
        """``d ln e / d ln f_z`` by a central difference in ``ln f_z`` (dimensionless).

        ``ln e`` is convex in ``ln f_z`` (checked numerically for the built-in materials),
        so ``e(f) ≥ e(f̄) (f/f̄)^slope`` for all f: the sequential solver relies on it.
        """
        f = max(float(f_z), MIN_PATCH_FORCE)
        hi = self.fingertip.torsion_arm(f * math.exp(step))
        lo = self.fingertip.torsion_arm(f * math.exp(-step))
        return max(0.0, math.log(hi / lo) / (2.0 * step))

    def tipping_limits(self, f_z: float) -> tuple[float, float]:
        """``(b f_z, a(f_z) f_z)`` [N·m], the limits on ``(|m_x|, |m_y|)``."""
        f = max(float(f_z), 0.0)
        return self.half_length * f, self.half_width(f) * f

    def _violation(self, w: list[float]) -> float:
        """Largest of the limit-surface excess, the tipping and the coupling excesses [N].

        Moments over ``b``: the tipping excesses and the coupling rows' largest.
        """
        b = self.half_length
        e = self.torsion_arm(max(w[2], MIN_PATCH_FORCE))
        mx_lim, my_lim = self.tipping_limits(w[2])
        a = self.half_width(w[2])
        coupling = max(
            sum(c * x for c, x in zip(row, w, strict=True))
            for row in rectangle_coupling_rows(a, b, self.mu)
        )
        return max(
            0.0,
            ellipsoid_norm(w, e) - self.mu * w[2],
            -w[2],
            (abs(w[3]) - mx_lim) / b,
            (abs(w[4]) - my_lim) / b,
            coupling / b,
        )

    def tipping_ratio(self, wrench_local: ArrayLike) -> float:
        """Larger of ``|m_x|/(b f_z)`` and ``|m_y|/(a f_z)`` (1: pressure centre on the edge)."""
        w = _wrench(wrench_local)
        mx_lim, my_lim = self.tipping_limits(w[2])
        out = 0.0
        for m, lim in ((w[3], mx_lim), (w[4], my_lim)):
            if lim > 0.0:
                out = max(out, abs(m) / lim)
            elif m != 0.0:
                out = math.inf
        return out


def violations(models: Sequence[ContactModel], W: NDArray[np.float64]) -> NDArray[np.float64]:
    """Exact violations of many wrenches ``W`` (..., k, 6) under ``models`` (k): (..., k) [N].

    Element ``[..., i]`` equals ``models[i].violation(W[..., i, :])``. Point contacts, models
    with a constant ellipsoid arm (:meth:`ContactModel.ellipsoid_arm`: the fixed ellipsoidal
    patch, ``linear_torsion``) and power-law patches are evaluated in numpy over all leading axes
    (the batch functions check thousands of grasps at once); other models one by one.
    """
    W = np.asarray(W, dtype=float)
    lead = W.shape[:-2]
    flat = W.reshape(-1, W.shape[-2], 6)
    out = np.zeros(flat.shape[:2])
    fast = []
    for i, m in enumerate(models):
        if type(m) in (PointContact, PowerLawPatch) or m.ellipsoid_arm() is not None:
            fast.append(i)
        elif type(m) is HemicylinderPatch:
            out[:, i] = _hemicylinder_violations(m, flat[:, i])
        else:
            out[:, i] = [m.violation(w) for w in flat[:, i]]
    if fast:
        ms = [models[i] for i in fast]
        w = flat[:, fast, :]
        fz = w[..., 2]
        point = np.array([type(m) is PointContact for m in ms])
        power = np.array([type(m) is PowerLawPatch for m in ms])
        coef = np.array([m.coefficient if type(m) is PowerLawPatch else 0.0 for m in ms])
        gam = np.array([m.gamma if type(m) is PowerLawPatch else 0.0 for m in ms])
        arm = np.array([m.ellipsoid_arm() or POINT_REFERENCE_LENGTH for m in ms])
        # the torsion arm: fixed, or c_k c max(f_z, MIN_PATCH_FORCE)^γ; 1 mm for a point's
        # stray moments
        e = np.where(power, coef * np.maximum(fz, MIN_PATCH_FORCE) ** gam, arm)
        t2 = np.where(point, 0.0, (w[..., 5] / e) ** 2)
        v = np.sqrt(w[..., 0] ** 2 + w[..., 1] ** 2 + t2) - np.array([m.mu for m in ms]) * fz
        stray = np.maximum(np.abs(w[..., 3]), np.abs(w[..., 4]))
        stray = np.where(point, np.maximum(stray, np.abs(w[..., 5])), stray) / e
        out[:, fast] = np.maximum(np.maximum(v, 0.0), np.maximum(-fz, stray))
    return out.reshape(*lead, W.shape[-2])


def _hemicylinder_violations(m: HemicylinderPatch, w: NDArray[np.float64]) -> NDArray:
    """:meth:`HemicylinderPatch.violation` of many wrenches ``w`` (M, 6) at once [N]."""
    fz = w[:, 2]
    b = m.half_length
    e = np.asarray(m.fingertip.torsion_arm(np.maximum(fz, MIN_PATCH_FORCE)), dtype=float)
    f = np.maximum(fz, 0.0)
    law = m.fingertip.law
    a = np.where(f > 0.0, law.c * f**law.gamma, 0.0)
    ell = np.sqrt(w[:, 0] ** 2 + w[:, 1] ** 2 + (w[:, 5] / e) ** 2)
    coupling = np.max(
        [
            sum(c * w[:, j] for j, c in enumerate(row))
            for row in rectangle_coupling_rows(a, b, m.mu)
        ],
        axis=0,
    )
    parts = (
        ell - m.mu * fz,
        -fz,
        (np.abs(w[:, 3]) - b * f) / b,
        (np.abs(w[:, 4]) - a * f) / b,
        coupling / b,
    )
    return np.maximum(0.0, np.max(np.stack(parts), axis=0))
