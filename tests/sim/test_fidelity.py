"""The paraboloid pressure profile (fast, no Drake) and the fidelity checks in Drake/MuJoCo."""

import math

import numpy as np
import pytest
from scipy import integrate

from grasp.contact import Hemisphere, patch
from grasp.errors import UnknownNameError, ValidationError


@pytest.mark.parametrize("a,N", [(2.3e-3, 0.5), (5.7e-3, 20.0), (1.0, 1.0)])
def test_paraboloid_pressure_integrates_to_normal_force(a, N):
    total, _ = integrate.quad(
        lambda r: patch.disk_pressure(r, a, N, "paraboloid") * 2 * math.pi * r,
        0,
        a,
        epsabs=0,
        epsrel=1e-12,
    )
    assert total == pytest.approx(N, rel=1e-10)


def test_paraboloid_pressure_shape():
    a, N = 4e-3, 3.0
    r = np.array([0.0, 0.5 * a, a, 1.5 * a])
    p = patch.disk_pressure(r, a, N, "paraboloid")
    p0 = 2 * N / (math.pi * a * a)
    np.testing.assert_allclose(p, [p0, 0.75 * p0, 0.0, 0.0], rtol=1e-14, atol=1e-9)


@pytest.mark.parametrize("a,N,mu", [(3e-3, 5.0, 0.8), (6e-3, 20.0, 1.0), (2e-3, 0.5, 0.3)])
def test_paraboloid_torsion_limit_matches_integral(a, N, mu):
    # m_max = ∫ μ p(r) r dA at full sliding about the centre, integrated in 2-D (r, θ)
    moment, _ = integrate.dblquad(
        lambda r, th: mu * patch.disk_pressure(r, a, N, "paraboloid") * r * r,
        0,
        2 * math.pi,
        0,
        a,
        epsabs=0,
        epsrel=1e-11,
    )
    assert patch.disk_torsion_limit(N, a, mu, "paraboloid") == pytest.approx(moment, rel=1e-9)
    assert moment / (mu * N * a) == pytest.approx(8 / 15, rel=1e-9)


def test_paraboloid_coefficients_and_names():
    assert patch.disk_torsion_coefficient("paraboloid") == 8 / 15
    assert patch.disk_torsion_coefficient(" Paraboloid ") == 8 / 15
    assert patch.disk_pressure_coefficient("paraboloid") == 2.0
    # between the cone (k = 1, 1/2) and Hertz (3π/16): more load at the centre than Hertz
    assert 0.5 < patch.disk_torsion_coefficient("paraboloid") < patch.disk_torsion_coefficient(2)
    assert patch.pressure_profile("paraboloid") == patch.PARABOLOID
    assert patch.pressure_profile("hertz") == 2.0
    with pytest.raises(UnknownNameError, match="paraboloid"):
        patch.pressure_profile("parabola")
    with pytest.raises(ValidationError, match="paraboloid"):
        patch.pressure_exponent("paraboloid")  # not a Xydas-Kao member


def test_hemisphere_with_paraboloid_pressure():
    tip = Hemisphere(7.6e-3, "RTV 240", pressure="paraboloid")
    N, mu = np.array([0.5, 2.0, 20.0]), 0.9
    a = tip.half_width(N)
    np.testing.assert_allclose(tip.torsion_limit(N, mu), 8 / 15 * mu * a * N, rtol=1e-14)
    assert tip.torsion_coefficient == 8 / 15
    with pytest.raises(ValidationError, match="paraboloid"):
        from grasp.contact import Hemicylinder

        Hemicylinder(7.6e-3, 20e-3, "RTV 240", pressure="paraboloid")
