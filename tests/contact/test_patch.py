import math

import numpy as np
import pytest
from scipy import integrate

from grasp.contact import patch
from grasp.errors import UnknownNameError, ValidationError

KS = [1.0, 1.5, 2.0, 3.0, 8.0, "hertz", "uniform"]


def _k(k):
    return patch.pressure_exponent(k)


@pytest.mark.parametrize("k", KS)
def test_disk_pressure_integrates_to_normal_force(k):
    a, N = 4e-3, 7.0
    total, _ = integrate.quad(
        lambda r: patch.disk_pressure(r, a, N, k) * 2 * math.pi * r, 0, a, epsabs=0, epsrel=1e-12
    )
    assert total == pytest.approx(N, rel=1e-8)


@pytest.mark.parametrize("k", KS)
def test_disk_torsion_limit_matches_quadrature(k):
    a, N, mu = 3e-3, 5.0, 0.8
    # m_max = mu * ∫ p(r) r dA: full sliding about the centre
    moment, _ = integrate.quad(
        lambda r: patch.disk_pressure(r, a, N, k) * r * 2 * math.pi * r,
        0,
        a,
        epsabs=0,
        epsrel=1e-12,
    )
    assert patch.disk_torsion_limit(N, a, mu, k) == pytest.approx(mu * moment, rel=1e-8)


def test_disk_torsion_coefficient_special_values():
    assert patch.disk_torsion_coefficient(2) == pytest.approx(3 * math.pi / 16, rel=1e-14)
    assert patch.disk_torsion_coefficient("hertz") == pytest.approx(0.58905, abs=5e-6)
    assert patch.disk_torsion_coefficient("uniform") == 2.0 / 3.0
    assert patch.disk_torsion_coefficient(1e7) == pytest.approx(2.0 / 3.0, rel=1e-6)
    assert patch.disk_torsion_coefficient(1) == pytest.approx(0.5, rel=1e-14)
    ks = [0.5, 1, 2, 4, 16, 256]
    values = [patch.disk_torsion_coefficient(k) for k in ks]
    assert all(np.diff(values) > 0)  # flatter pressure puts more load at the rim


@pytest.mark.parametrize("a,b", [(1e-3, 7.6e-3), (3e-3, 3e-3), (5e-3, 2e-3), (0.2, 1.0)])
def test_rectangle_uniform_mean_radius_matches_dblquad(a, b):
    val, _ = integrate.dblquad(
        lambda y, x: math.hypot(x, y), 0, a, 0, b, epsabs=0, epsrel=1e-10
    )  # one quadrant, by symmetry
    assert patch.rectangle_mean_radius_uniform(a, b) == pytest.approx(val / (a * b), rel=1e-8)


def test_rectangle_uniform_square_value():
    assert patch.rectangle_mean_radius_uniform(1.0, 1.0) == pytest.approx(0.7652, abs=5e-5)


@pytest.mark.parametrize("ratio", [0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0])
@pytest.mark.parametrize("k", [2.0, 3.0])
def test_rectangle_torsion_ratio_matches_2d_quadrature(ratio, k):
    b = 7.6e-3
    a = ratio * b

    def w(x):
        return (1.0 - abs(x / a) ** k) ** (1.0 / k)

    top, _ = integrate.dblquad(
        lambda y, x: w(x) * math.hypot(x, y), 0, a, 0, b, epsabs=0, epsrel=1e-10
    )  # one quadrant, by symmetry
    bottom, _ = integrate.quad(w, 0, a, epsabs=0, epsrel=1e-12)
    expected = top / (bottom * b) / b
    assert patch.rectangle_torsion_ratio(a, b, k) == pytest.approx(expected, rel=1e-8)


def test_rectangle_torsion_ratio_theory_table():
    # THEORY §4, Hertz across the width
    table = {0.05: 0.5015, 0.1: 0.5049, 0.2: 0.5162, 0.5: 0.5733, 1.0: 0.7114}
    for ratio, value in table.items():
        assert patch.rectangle_torsion_ratio(ratio, 1.0) == pytest.approx(value, abs=1.5e-4)
    assert patch.rectangle_torsion_ratio(1e-5, 1.0) == pytest.approx(0.5, abs=1e-6)
    assert patch.rectangle_torsion_ratio(1e-5, 1.0, "uniform") == pytest.approx(0.5, abs=1e-4)


def test_rectangle_torsion_limit_scales_with_force_and_friction():
    a, b = 2e-3, 7.6e-3
    m1 = patch.rectangle_torsion_limit(1.0, a, b, 1.0)
    np.testing.assert_allclose(
        patch.rectangle_torsion_limit([1.0, 3.0], a, b, 0.5), [0.5 * m1, 1.5 * m1], rtol=1e-14
    )


def test_tipping_limits():
    mx, my = patch.rectangle_tipping_limits(2.0, 1e-3, 5e-3)
    assert (mx, my) == (pytest.approx(1e-2), pytest.approx(2e-3))
    assert patch.disk_tipping_limit(3.0, 2e-3) == pytest.approx(6e-3)


def test_limit_surface_ellipsoid_and_inner_variant():
    mu, N, m_max = 0.8, 5.0, 0.01
    assert patch.limit_surface_value(mu * N, 0.0, mu, N, m_max) == pytest.approx(1.0)
    assert patch.limit_surface_value(0.0, m_max, mu, N, m_max) == pytest.approx(1.0)
    on = patch.limit_surface_value(mu * N / math.sqrt(2), m_max / math.sqrt(2), mu, N, m_max)
    assert on == pytest.approx(1.0)
    inner = patch.limit_surface_value(0.0, m_max, mu, N, m_max, inner=True)
    assert inner == pytest.approx(1.0 / patch.GUARANTEED_INNER_FACTOR**2)
    # the inner ellipsoid lies inside the strip's exact curve m/m_max = 1 - (f/(mu N))^2
    s = np.linspace(0, 1, 2001)
    f, m = s * mu * N, (1 - s**2) * m_max
    theta = np.arctan2(m / m_max, f / (mu * N))
    r_exact = np.hypot(m / m_max, f / (mu * N))
    assert np.min(r_exact) == pytest.approx(math.sqrt(3) / 2, abs=1e-6)
    assert np.all(r_exact >= patch.GUARANTEED_INNER_FACTOR - 1e-9)
    assert theta.size == s.size


def test_bad_pressure_and_sizes():
    with pytest.raises(UnknownNameError, match="hertz"):
        patch.pressure_exponent("parabolic")
    for bad in (0, -2.0, float("nan"), True, None):
        with pytest.raises(ValidationError):
            patch.pressure_exponent(bad)
    with pytest.raises(ValidationError, match="-1"):
        patch.rectangle_torsion_ratio(-1.0, 1.0)
    with pytest.raises(ValidationError, match="-0.5"):
        patch.disk_torsion_limit(-0.5, 1e-3, 1.0)


def test_the_disks_inner_factor_is_the_exact_surfaces_smallest_radius():
    from scipy import integrate
    from scipy.optimize import minimize_scalar

    from grasp.contact.patch import GUARANTEED_INNER_FACTOR, disk_inner_factor

    # a second, adaptive quadrature of the uniform disk turning about (0, d)
    def load(d: float) -> tuple[float, float]:
        def part(i: int):
            def f(r: float, t: float) -> float:
                x, y = r * np.cos(t), r * np.sin(t)
                vx, vy = -(y - d), x
                s = np.hypot(vx, vy) or 1.0
                return r * (vx / s, vy / s, (x * vy - y * vx) / s)[i] / np.pi

            return integrate.dblquad(f, 0, 2 * np.pi, 0, 1, epsabs=1e-10, epsrel=1e-10)[0]

        return float(np.hypot(part(0), part(1))), abs(part(2))

    m_max = 2.0 / 3.0  # the uniform disk's m_max/(μ N a)
    best = minimize_scalar(
        lambda d: np.hypot(load(d)[0], load(d)[1] / m_max), bounds=(0.3, 1.5), method="bounded"
    )
    assert disk_inner_factor("uniform") == pytest.approx(best.fun, abs=2e-6)
    # the pressure profiles in order, all above the thin strip's sqrt(3)/2
    values = [disk_inner_factor(k) for k in ("uniform", "hertz", "paraboloid", 1.0)]
    assert values == sorted(values)
    assert values[1] == pytest.approx(0.9400, abs=5e-5)  # Hertz (theory §4)
    assert GUARANTEED_INNER_FACTOR < values[0] < 1.0
