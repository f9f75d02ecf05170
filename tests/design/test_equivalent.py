import warnings

import numpy as np
import pytest
from scipy.optimize import brentq

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.design.equivalent import (
    equivalent_sphere,
    equivalent_sphere_radius,
    slender_equivalent_radius,
)
from grasp.errors import PlausibilityWarning, ValidationError


@pytest.mark.parametrize("material", ["RTV 23", "RTV 1701", "RTV 240"])
@pytest.mark.parametrize("N", [0.5, 5.0, 40.0])
@pytest.mark.parametrize(("R", "L"), [(0.0076, 0.0152), (0.004, 0.03)])
def test_closed_form_is_the_root_of_the_torsion_equation(material, N, R, L):
    cyl = Hemicylinder(R, L, material)
    mu = 0.7
    target = cyl.torsion_limit(N, mu)
    with warnings.catch_warnings():
        # the root search probes spheres up to 1 m: their "very large fingertip" warnings
        # are expected there and not what this test checks
        warnings.simplefilter("ignore", PlausibilityWarning)
        root = brentq(
            lambda r: Hemisphere(r, material).torsion_limit(N, mu) - target,
            1e-4,  # the bracket stays within plausible fingertip sizes (0.1 mm to 1 m)
            1.0,
            xtol=1e-15,
            rtol=1e-13,
        )
    assert equivalent_sphere_radius(cyl, N) == pytest.approx(root, rel=1e-10)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PlausibilityWarning)
        sphere = equivalent_sphere(cyl, N)
    # an equivalent sphere over 0.1 m is flagged as an implausible fingertip, and only then
    flagged = [w for w in caught if issubclass(w.category, PlausibilityWarning)]
    assert bool(flagged) == (root > 0.1)
    assert all("very large fingertip" in str(w.message) for w in flagged)
    assert sphere.torsion_limit(N, mu) == pytest.approx(target, rel=1e-10)


def test_slender_limit_mmax_is_mu_n_b_over_2():
    with pytest.warns(PlausibilityWarning, match="length = 0.2 m is a very large"):
        cyl = Hemicylinder(0.004, 0.2, "RTV 23")  # a/b < 0.05 at 5 N: long on purpose
    N, mu = 5.0, 0.9
    assert cyl.half_width(N) / cyl.half_length < 0.05
    assert cyl.torsion_limit(N, mu) == pytest.approx(mu * N * cyl.half_length / 2, rel=2e-3)
    assert equivalent_sphere_radius(cyl, N) == pytest.approx(
        slender_equivalent_radius(cyl.half_length, N, "RTV 23"), rel=5e-3
    )


def test_seed_claim_has_a_number():
    # A 7.6 mm x 15.2 mm RTV 23 hemicylinder twists like a hemisphere twice its radius.
    R_eq = equivalent_sphere_radius(Hemicylinder(0.0076, 0.0152, "RTV 23"), 5.0)
    assert 2.0 < R_eq / 0.0076 < 2.5
    # longer cylinders need larger spheres; more force shrinks the sphere's deficit
    longer = equivalent_sphere_radius(Hemicylinder(0.0076, 0.03, "RTV 23"), 5.0)
    assert longer > R_eq
    R_N = equivalent_sphere_radius(Hemicylinder(0.0076, 0.0152, "RTV 23"), np.array([1.0, 10.0]))
    assert R_N[0] > R_N[1]


def test_bad_force_rejected():
    with pytest.raises(ValidationError):
        equivalent_sphere_radius(Hemicylinder(0.0076, 0.0152, "RTV 23"), 0.0)
