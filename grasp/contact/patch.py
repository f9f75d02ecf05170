"""Friction limits of a contact patch: torsion, tipping and the limit surface (theory §4).

All functions take SI values: forces in N, lengths in m, moments in N·m. ``a`` is the disk
radius (hemisphere) or the rectangle half-width across the cylinder axis; ``b`` the
rectangle half-length along it.

Pressure profiles across a disk follow the Xydas-Kao family
``p(r) = C_k N/(π a²) (1 - (r/a)^k)^(1/k)``: k = 2 is Hertz, k → ∞ uniform. Across a
rectangle's width the same profile is used in ``x``, uniform along ``y``.

One disk profile lies outside that family: the paraboloid ``p(r) = 2N/(π a²) (1 - r²/a²)``
(``"paraboloid"``), the pressure of a linear pressure field such as Drake's hydroelastic
contact of a sphere on a plane (docs/fidelity.md). Its torsion limit is ``m_max = (8/15) μ N a``
(derivation in :func:`disk_torsion_coefficient`). It is a disk profile only: a hemicylinder
refuses it.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate
from scipy.special import gammaln

from grasp import _validation as check
from grasp.errors import UnknownNameError, ValidationError

#: Worst ratio of the exact limit surface's radius to the ellipsoid's, over all directions:
#: a thin strip sliding across its length, m/m_max = 1 - (f/(μN))², gives √3/2 (*derived*,
#: theory §4). Disks are better (0.935 uniform, 0.940 Hertz), so this factor is safe for both.
GUARANTEED_INNER_FACTOR = math.sqrt(3.0) / 2.0

PRESSURE_NAMES = {"hertz": 2.0, "uniform": math.inf}

#: Name of the paraboloid disk profile ``p ∝ 1 - r²/a²`` (not a Xydas-Kao member).
PARABOLOID = "paraboloid"


def pressure_profile(pressure: Any) -> float | str:
    """The disk profile named by ``pressure``: the Xydas-Kao exponent k, or ``"paraboloid"``.

    Accepts ``"hertz"`` (k = 2), ``"uniform"`` (k = ∞), ``"paraboloid"`` (returned as the
    string :data:`PARABOLOID`) or a number k > 0; raises for anything else.
    """
    if isinstance(pressure, str):
        key = pressure.strip().lower()
        if key == PARABOLOID:
            return PARABOLOID
        if key not in PRESSURE_NAMES:
            raise UnknownNameError(
                "pressure profile", pressure, [*PRESSURE_NAMES, PARABOLOID, "<k > 0>"]
            )
    return pressure_exponent(pressure)


def pressure_exponent(pressure: Any) -> float:
    """Exponent k of the Xydas-Kao family for ``"hertz"`` (2), ``"uniform"`` (∞) or a number > 0.

    The paraboloid has no exponent k: it raises here (use :func:`pressure_profile` for disks).
    """
    if isinstance(pressure, str):
        key = pressure.strip().lower()
        if key == PARABOLOID:
            raise ValidationError(
                "pressure", pressure, "a Xydas-Kao profile here; the paraboloid is a disk profile"
            )
        if key not in PRESSURE_NAMES:
            raise UnknownNameError("pressure profile", pressure, [*PRESSURE_NAMES, "<k > 0>"])
        return PRESSURE_NAMES[key]
    if isinstance(pressure, bool):
        raise ValidationError("pressure", pressure, '"hertz", "uniform" or a number k > 0')
    try:
        k = float(pressure)
    except (TypeError, ValueError):
        raise ValidationError(
            "pressure", pressure, '"hertz", "uniform" or a number k > 0'
        ) from None
    if math.isnan(k) or k <= 0.0:
        raise ValidationError("pressure", pressure, '"hertz", "uniform" or a number k > 0')
    return k


def disk_pressure_coefficient(k: Any = "hertz") -> float:
    """Normalising constant ``C_k = 3k Γ(3/k) / (2 Γ(1/k) Γ(2/k))`` of the disk pressure.

    It tends to 1 (uniform pressure ``N/(π a²)``) as k → ∞. The paraboloid's is 2: its
    peak ``p_0`` carries ``N = ∫ p_0 (1 - r²/a²) 2π r dr = π a² p_0 / 2``.
    """
    k = pressure_profile(k)
    if k == PARABOLOID:
        return 2.0
    if math.isinf(k):
        return 1.0
    return 1.5 * k * math.exp(gammaln(3.0 / k) - gammaln(1.0 / k) - gammaln(2.0 / k))


def disk_torsion_coefficient(k: Any = "hertz") -> float:
    """``c_k = 3 Γ(3/k)² / (4 Γ(2/k) Γ(4/k))`` in ``m_max = c_k μ N a``.

    k = 1 gives 1/2, k = 2 (Hertz) 3π/16 = 0.58905, k → ∞ (uniform) 2/3 (Xydas & Kao).

    The paraboloid ``p = p_0 (1 - r²/a²)``, ``p_0 = 2N/(π a²)``, gives 8/15 = 0.5333: at full
    sliding about the centre ``m_max = μ ∫ p r dA = 2π μ p_0 ∫_0^a (r² - r⁴/a²) dr
    = 2π μ p_0 a³ (1/3 - 1/5) = (4π/15) μ p_0 a³ = (8/15) μ N a`` (docs/fidelity.md).
    """
    k = pressure_profile(k)
    if k == PARABOLOID:
        return 8.0 / 15.0
    if math.isinf(k):
        return 2.0 / 3.0
    return 0.75 * math.exp(2.0 * gammaln(3.0 / k) - gammaln(2.0 / k) - gammaln(4.0 / k))


def disk_pressure(r: ArrayLike, a: float, N: float, k: Any = "hertz") -> NDArray[np.float64]:
    """Pressure ``p(r)`` on a disk patch of radius ``a`` carrying ``N`` [Pa]; zero outside."""
    k = pressure_profile(k)
    a = check.positive("a", a, "m")
    r = np.abs(np.asarray(r, dtype=float)) / a
    inside = r <= 1.0
    base = check.nonnegative("N", N, "N") / (math.pi * a * a) * disk_pressure_coefficient(k)
    if k == PARABOLOID:
        shape = np.clip(1.0 - r * r, 0.0, None)
    elif math.isinf(k):
        shape = np.ones_like(r)
    else:
        shape = np.power(np.clip(1.0 - np.power(np.minimum(r, 1.0), k), 0.0, None), 1.0 / k)
    return np.where(inside, base * shape, 0.0)


def disk_torsion_limit(N: ArrayLike, a: ArrayLike, mu: float, k: Any = "hertz") -> Any:
    """Largest friction moment of a disk patch, ``m_max = c_k μ N a`` [N·m] (theory §4)."""
    mu = check.nonnegative("mu", mu)
    N = check.forces("N", N)
    out = disk_torsion_coefficient(k) * mu * N * np.asarray(a, dtype=float)
    return float(out) if out.ndim == 0 else out


def rectangle_mean_radius_uniform(a: float, b: float) -> float:
    """Mean distance from the centre of the rectangle |x| ≤ a, |y| ≤ b [m].

    ``r̄ = (1/3)[d + (a²/(2b)) ln((b+d)/a) + (b²/(2a)) ln((a+d)/b)]``, ``d = √(a²+b²)``
    (*derived*, theory §4); r̄ = 0.7652 a for a square. With uniform pressure
    ``m_max = μ N r̄``.
    """
    a = check.positive("a", a, "m")
    b = check.positive("b", b, "m")
    d = math.hypot(a, b)
    return (
        d + a * a / (2 * b) * math.log((b + d) / a) + b * b / (2 * a) * math.log((a + d) / b)
    ) / 3.0


def _strip_moment(x: NDArray[np.float64], b: float) -> NDArray[np.float64]:
    """``∫_{-b}^{b} √(x²+y²) dy = b d + x² ln((b+d)/|x|)`` with ``d = √(x²+b²)``."""
    d = np.sqrt(x * x + b * b)
    ax = np.abs(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_term = np.where(ax > 0.0, x * x * np.log((b + d) / np.where(ax > 0, ax, 1.0)), 0.0)
    return b * d + log_term


@lru_cache(maxsize=8)
def _gauss_sine_nodes(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nodes t = sin θ and weights cos²θ·w of Gauss-Legendre on θ ∈ [0, π/2]."""
    z, w = np.polynomial.legendre.leggauss(n)
    theta = (z + 1.0) * math.pi / 4.0
    return np.sin(theta), w * math.pi / 4.0 * np.cos(theta) ** 2


def rectangle_torsion_ratio(a: float, b: float, pressure: Any = "hertz") -> float:
    """``m_max / (μ N b)`` of the rectangle |x| ≤ a, |y| ≤ b (dimensionless).

    The pressure follows ``(1 - |x/a|^k)^(1/k)`` across the width and is uniform along
    the length. Tends to 1/2 as a/b → 0: a slender patch's torsion is set by its length.
    Values for Hertz: 0.5015, 0.5049, 0.5162, 0.5733, 0.7114 at a/b = 0.05 ... 1 (theory §4).
    Hertz uses 96-point Gauss-Legendre in x = a sin θ (error < 1e-10); other k use
    adaptive quadrature.
    """
    k = pressure_exponent(pressure)
    a = check.positive("a", a, "m")
    b = check.positive("b", b, "m")
    if math.isinf(k):
        return rectangle_mean_radius_uniform(a, b) / b
    if k == 2.0:
        t, w = _gauss_sine_nodes(96)
        return float(np.dot(w, _strip_moment(a * t, b)) / (2.0 * b * b * math.pi / 4.0))

    def weight(t: float) -> float:
        return (1.0 - t**k) ** (1.0 / k)

    top, _ = integrate.quad(
        lambda t: weight(t) * float(_strip_moment(np.array(a * t), b)),
        0.0,
        1.0,
        epsabs=0.0,
        epsrel=1e-12,
        limit=200,
    )
    bottom = math.exp(2.0 * gammaln(1.0 + 1.0 / k) - gammaln(1.0 + 2.0 / k))
    return top / (2.0 * b * b * bottom)


def rectangle_torsion_ratios(a: ArrayLike, b: float, pressure: Any = "hertz") -> NDArray:
    """:func:`rectangle_torsion_ratio` over an array of half-widths ``a > 0`` (same shape).

    Hertz and uniform pressure in numpy (the same 96-point rule and closed form, for the
    exact check of many wrenches at once); other pressures one value at a time.
    """
    a = np.asarray(a, dtype=float)
    k = pressure_exponent(pressure)
    b = check.positive("b", b, "m")
    if a.size and not np.all(a > 0.0):
        raise ValidationError("a", float(a.min()), "positive half-widths [m]")
    if math.isinf(k):
        d = np.hypot(a, b)
        r = (d + a * a / (2 * b) * np.log((b + d) / a) + b * b / (2 * a) * np.log((a + d) / b)) / 3
        return r / b
    if k == 2.0:
        t, w = _gauss_sine_nodes(96)
        x = a[..., None] * t
        return _strip_moment(x, b) @ w / (2.0 * b * b * math.pi / 4.0)
    flat = [rectangle_torsion_ratio(float(ai), b, pressure) for ai in a.ravel()]
    return np.array(flat).reshape(a.shape)


def _is_symbolic(x: Any) -> bool:
    return type(x).__module__.startswith("casadi")


def rectangle_torsion_arm(a: Any, b: Any, pressure: Any = "hertz") -> Any:
    """Torsion arm ``e = m_max/(μN) = b · ratio(a/b)`` [m] of the rectangle |x| ≤ a, |y| ≤ b.

    One formula for floats and CasADi expressions (IPOPT, the design optimiser): uniform
    pressure has the closed-form mean radius of :func:`rectangle_mean_radius_uniform`, Hertz
    the 96-point Gauss rule in ``x = a sin θ`` of :func:`rectangle_torsion_ratio`, written
    with the operations numpy and CasADi share (``sqrt``, ``log``, a weighted sum). Numbers
    go to :func:`rectangle_torsion_ratio` (which also takes other pressures and ``a = 0``).

    Raises:
        NotImplementedError: a symbolic arm for a pressure other than Hertz or uniform.
    """
    if not (_is_symbolic(a) or _is_symbolic(b)):
        return float(b) * rectangle_torsion_ratio(float(a), float(b), pressure)
    import casadi as ca

    k = pressure_exponent(pressure)
    if math.isinf(k):
        d = ca.sqrt(a * a + b * b)
        return (
            d + a * a / (2 * b) * ca.log((b + d) / a) + b * b / (2 * a) * ca.log((a + d) / b)
        ) / 3.0
    if k != 2.0:
        raise NotImplementedError("symbolic hemicylinder arms need 'hertz' or 'uniform' pressure")
    t, w = _gauss_sine_nodes(96)
    total = 0
    for tj, wj in zip(t.tolist(), w.tolist(), strict=True):
        x = a * tj
        d = ca.sqrt(x * x + b * b)
        total = total + wj * (b * d + x * x * ca.log((b + d) / x))
    return total / (b * math.pi / 2.0)


def rectangle_torsion_limit(
    N: ArrayLike, a: float, b: float, mu: float, pressure: Any = "hertz"
) -> Any:
    """Largest friction moment of a rectangular patch, ``μ N b · ratio(a/b)`` [N·m]."""
    mu = check.nonnegative("mu", mu)
    N = check.forces("N", N)
    out = rectangle_torsion_ratio(a, b, pressure) * mu * b * N
    return float(out) if out.ndim == 0 else out


def rectangle_tipping_limits(N: ArrayLike, a: float, b: float) -> tuple[Any, Any]:
    """Centre-of-pressure limits ``(|m_x|max, |m_y|max) = (b N, a N)`` of a rectangle [N·m].

    Frame as in theory §1: y along the cylinder axis (half-length b), x across (half-width a).
    """
    N = check.forces("N", N)
    a = check.nonnegative("a", a, "m")
    b = check.nonnegative("b", b, "m")
    mx, my = b * N, a * N
    if N.ndim == 0:
        return float(mx), float(my)
    return mx, my


#: Signs ``(s1, s2, σ)`` of the contact wrench cone's eight coupling rows
#: (:func:`rectangle_coupling_rows`): σ = −1 the four lower torsion bounds, σ = +1 the upper.
COUPLING_SIGNS = tuple(
    (s1, s2, sg) for sg in (-1.0, 1.0) for s1 in (1.0, -1.0) for s2 in (1.0, -1.0)
)


def rectangle_coupling_rows(a: Any, b: Any, mu: Any) -> list[tuple[Any, ...]]:
    """Coefficients of the eight rows ``c · (f_x, f_y, f_z, m_x, m_y, m_z) ≤ 0`` [m, 1].

    The rows of the rectangle's contact wrench cone (Caron, Pham & Nakamura, ICRA 2015)
    that couple torsion to the tipping moments, one per sign ``(s1, s2, σ)`` of
    :data:`COUPLING_SIGNS`:

        s1 b f_x + s2 a f_y − μ (a + b) f_z + σ (s1 μ m_x + s2 μ m_y + m_z) ≤ 0,

    i.e. ``|b f_x − μ m_x| + |a f_y − μ m_y| − μ(a+b) f_z ≤ m_z`` (σ = −1) and
    ``m_z ≤ μ(a+b) f_z − |b f_x + μ m_x| − |a f_y + μ m_y|`` (σ = +1). Each row is in
    N·m. The cone's other rows (``|f_x|, |f_y| ≤ μ f_z``, ``|m_x| ≤ b f_z``,
    ``|m_y| ≤ a f_z``) are not here. ``a``, ``b`` and ``mu`` may be floats, numpy arrays
    (broadcast) or CasADi expressions: this is the one place of the algebra, which the exact
    check, the conic programs, IPOPT and the polish all read.

    Args:
        a: Patch half-width across the axis [m] (at this normal force).
        b: Patch half-length along the axis [m].
        mu: Friction coefficient.
    """
    return [
        (s1 * b, s2 * a, -mu * (a + b), sg * s1 * mu, sg * s2 * mu, sg)
        for s1, s2, sg in COUPLING_SIGNS
    ]


def rectangle_coupling_excess(wrench: ArrayLike, a: float, b: float, mu: float) -> float:
    """Largest of the eight coupling rows of :func:`rectangle_coupling_rows` [N·m]; ≤ 0 inside."""
    w = [float(v) for v in np.asarray(wrench, dtype=float).reshape(6)]
    return max(
        sum(c * x for c, x in zip(row, w, strict=True))
        for row in rectangle_coupling_rows(float(a), float(b), float(mu))
    )


def rectangle_wrench_excess(wrench: ArrayLike, a: float, b: float, mu: float) -> float:
    """How far a wrench lies outside every wrench a rigid ``2a × 2b`` rectangle can apply.

    The set of wrenches ``(f, m)`` (contact frame, about the patch centre; x across the
    width a, y along the length b, z the normal) that some pressure ``p ≥ 0`` with Coulomb
    friction on the rectangle produces lies inside the contact wrench cone of the
    rectangle with friction pyramids (Caron, Pham & Nakamura, ICRA 2015; the pyramid holds
    the circular cone, so that cone is an outer bound):

        |f_x| ≤ μ f_z,   |f_y| ≤ μ f_z,   |m_x| ≤ b f_z,   |m_y| ≤ a f_z,
        −μ(a+b) f_z + |b f_x − μ m_x| + |a f_y − μ m_y| ≤ m_z
                       ≤ μ(a+b) f_z − |b f_x + μ m_x| − |a f_y + μ m_y|.

    The last pair (the eight rows of :func:`rectangle_coupling_rows`) couples torsion to
    the tipping moments: at a tipping limit all the pressure is on one edge, where it gives
    little torsion. Returns the largest violation of these rows [N·m; forces times ``b``],
    ≤ 0 inside (a wrench outside is not realisable by any pressure).

    Args:
        wrench: ``(f_x, f_y, f_z, m_x, m_y, m_z)`` [N, N·m].
        a: Patch half-width [m] (at this normal force).
        b: Patch half-length [m].
        mu: Friction coefficient.
    """
    fx, fy, fz, mx, my, mz = (float(v) for v in np.asarray(wrench, dtype=float).reshape(6))
    a, b, mu = float(a), float(b), float(mu)
    rows = (
        b * (abs(fx) - mu * fz),
        b * (abs(fy) - mu * fz),
        abs(mx) - b * fz,
        abs(my) - a * fz,
        rectangle_coupling_excess((fx, fy, fz, mx, my, mz), a, b, mu),
    )
    return max(rows)


def disk_tipping_limit(N: ArrayLike, a: ArrayLike) -> Any:
    """Centre-of-pressure limit of a disk: ``‖(m_x, m_y)‖ ≤ a N`` [N·m]."""
    out = check.forces("N", N) * np.asarray(a, dtype=float)
    return float(out) if out.ndim == 0 else out


def limit_surface_value(
    f_t: ArrayLike,
    m_z: ArrayLike,
    mu: float,
    N: ArrayLike,
    m_max: ArrayLike,
    *,
    inner: bool = False,
    factor: float = GUARANTEED_INNER_FACTOR,
) -> Any:
    """Ellipsoidal limit surface ``(|f_t|/(μN))² + (m_z/m_max)²`` (Xydas & Kao): ≤ 1 holds.

    With ``inner=True`` both semi-axes are scaled by ``factor`` (default √3/2, the worst
    case of theory §4), so that ≤ 1 guarantees the load lies inside the exact surface.

    Args:
        f_t: Tangential force magnitude(s) [N].
        m_z: Torsional moment(s) about the normal [N·m].
        mu: Friction coefficient.
        N: Normal force(s) [N], > 0.
        m_max: Torsion limit(s) at N [N·m], > 0.
    """
    mu = check.positive("mu", mu)
    scale = check.in_range("factor", factor, 0.0, 1.0) if inner else 1.0
    N = np.asarray(N, dtype=float)
    m_max = np.asarray(m_max, dtype=float)
    ft = np.abs(np.asarray(f_t, dtype=float)) / (scale * mu * N)
    mz = np.asarray(m_z, dtype=float) / (scale * m_max)
    out = ft * ft + mz * mz
    return float(out) if out.ndim == 0 else out


#: Quadrature of :func:`disk_limit_point`: Gauss-Legendre nodes in r, uniform in θ (the
#: inner factors converge to 1e-6 against 400 x 1024 nodes).
_DISK_QUADRATURE = (160, 256)


@lru_cache(maxsize=8)
def _disk_nodes(k: Any) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Nodes ``x, y`` and weights (the pressure's share of the load) of the unit disk."""
    n_r, n_t = _DISK_QUADRATURE
    u, wu = np.polynomial.legendre.leggauss(n_r)
    r, wr = 0.5 * (u + 1.0), 0.5 * wu
    theta = (np.arange(n_t) + 0.5) * (2.0 * math.pi / n_t)
    R, T = np.meshgrid(r, theta, indexing="ij")
    w = np.outer(wr, np.full(n_t, 2.0 * math.pi / n_t)) * R * disk_pressure(R, 1.0, 1.0, k)
    return (R * np.cos(T)).ravel(), (R * np.sin(T)).ravel(), (w / w.sum()).ravel()


def disk_limit_point(d: float, pressure: Any = "hertz") -> tuple[float, float]:
    """A point of the exact limit surface of a sliding disk: ``(|f_t|/(μN), |m_z|/m_max)``.

    The disk (radius a, load N, friction μ) turns about the point at distance ``d·a`` from
    its centre; each area element's friction opposes its velocity. ``d = 0`` is pure
    torsion ``(0, 1)``, ``d → ∞`` pure sliding ``(1, 0)``; ``m_max = c_k μ N a``
    (:func:`disk_torsion_coefficient`).

    Args:
        d: Distance of the centre of rotation from the disk's centre, in disk radii (≥ 0).
        pressure: A disk pressure profile (:func:`pressure_profile`).
    """
    k = pressure_profile(pressure)
    x, y, w = _disk_nodes(k)
    vx, vy = -(y - d), x
    speed = np.hypot(vx, vy)
    speed = np.where(speed > 0.0, speed, 1.0)
    f = math.hypot(float(w @ (vx / speed)), float(w @ (vy / speed)))
    m = abs(float(w @ ((x * vy - y * vx) / speed)))
    return f, m / disk_torsion_coefficient(k)


@lru_cache(maxsize=8)
def disk_inner_factor(pressure: Any = "hertz") -> float:
    """Worst ratio of the exact limit surface's radius to the ellipsoid's, for a disk.

    The exact surface (:func:`disk_limit_point`) runs from ``(1, 0)`` (sliding) to
    ``(0, 1)`` (torsion) inside the ellipsoid ``(|f_t|/(μN))² + (m_z/m_max)² = 1`` that the
    solvers use (theory §4). The smallest radius of that curve is returned: the ellipsoid
    scaled by it lies inside the exact surface, so a grasp solved with
    ``friction_safety_factor ≥ 1 / disk_inner_factor(pressure)`` holds for the exact limit
    surface of its disks too. 0.9342 (uniform), 0.9400 (Hertz), 0.9436 (paraboloid),
    0.9488 (k = 1); the thin strip's √3/2 (:data:`GUARANTEED_INNER_FACTOR`) is below every
    disk's.

    Args:
        pressure: A disk pressure profile (:func:`pressure_profile`).
    """
    from scipy.optimize import minimize_scalar

    k = pressure_profile(pressure)

    def radius(t: float) -> float:  # d = t / (1 - t) maps (0, 1) onto (0, ∞)
        return math.hypot(*disk_limit_point(t / (1.0 - t), k))

    best = minimize_scalar(radius, bounds=(1e-6, 1.0 - 1e-6), method="bounded")
    return float(best.fun)
