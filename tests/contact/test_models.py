import math

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.kinds import make_model
from grasp.contact.models import (
    FixedPatch,
    HemicylinderPatch,
    PointContact,
    PowerLawPatch,
)
from grasp.errors import UnknownNameError, ValidationError

TIP = Hemisphere(0.0076, "RTV 23")
CYL = Hemicylinder(0.0076, 0.0152, "RTV 23")


def test_point_contact_violation_in_newtons():
    m = PointContact(0.5)
    assert m.violation([0.3, 0.4, 1.0, 0, 0, 0]) == pytest.approx(0.0, abs=1e-15)
    assert m.violation([0.3, 0.4, 0.9, 0, 0, 0]) == pytest.approx(0.5 - 0.45, abs=1e-12)
    assert m.violation([0.0, 0.0, -2.0, 0, 0, 0]) == pytest.approx(2.0)
    # a moment a point contact cannot transmit counts over 1 mm
    assert m.violation([0, 0, 1.0, 0, 0, 1e-4]) == pytest.approx(0.1)


def test_fixed_patch_ellipsoid_and_linear():
    e = 0.002
    ell = FixedPatch(1.0, e)
    lin = FixedPatch(1.0, e, "linear")
    # on the ellipsoid: (0.6)^2 + (0.8)^2 = 1
    w = [0.6, 0.0, 1.0, 0, 0, 0.8 * e]
    assert ell.violation(w) == pytest.approx(0.0, abs=1e-12)
    assert lin.violation(w) == pytest.approx(0.0, abs=1e-12)
    w2 = [0.9, 0.0, 1.0, 0, 0, 0.9 * e]  # inside the linear box, outside the ellipsoid
    assert lin.violation(w2) == 0.0
    assert ell.violation(w2) == pytest.approx(math.hypot(0.9, 0.9) - 1.0, rel=1e-12)
    assert ell.torsion_limit(2.0) == pytest.approx(2.0 * e)
    assert ell.utilisation(w) == pytest.approx(1.0)


def test_power_law_torsion_limit_and_arm():
    m = PowerLawPatch(0.8, TIP)
    N = 3.0
    ck, c, g = TIP.torsion_coefficient, TIP.law.c, TIP.gamma
    assert m.torsion_limit(N) == pytest.approx(ck * 0.8 * c * N ** (1 + g), rel=1e-12)
    assert m.torsion_limit(N) == pytest.approx(TIP.torsion_limit(N, 0.8), rel=1e-12)
    # at the limit of pure torsion the violation is zero; 1 % more is 1 % of mu N
    w = np.array([0, 0, N, 0, 0, m.torsion_limit(N)])
    assert m.violation(w) == pytest.approx(0.0, abs=1e-12)
    w[5] *= 1.01
    assert m.violation(w) == pytest.approx(0.01 * 0.8 * N, rel=1e-9)
    assert m.torsion_ratio(w) == pytest.approx(1.01)


def test_power_law_is_not_convex():
    # THEORY §5: the midpoint of two admissible pure-torsion wrenches is not admissible
    m = PowerLawPatch(1.0, TIP)
    a = np.array([0, 0, 1.0, 0, 0, m.torsion_limit(1.0)])
    b = np.array([0, 0, 2.0, 0, 0, m.torsion_limit(2.0)])
    assert m.violation(a) < 1e-12 and m.violation(b) < 1e-12
    assert m.violation(0.5 * (a + b)) > 1e-4


def test_hemicylinder_tipping_and_torsion():
    m = HemicylinderPatch(1.0, CYL)
    N = 2.0
    b = CYL.half_length
    a = CYL.half_width(N)
    assert m.tipping_limits(N) == pytest.approx((b * N, a * N))
    assert m.torsion_arm(N) == pytest.approx(CYL.torsion_arm(N))
    ok = [0, 0, N, b * N, a * N, 0]
    assert m.violation(ok) == pytest.approx(0.0, abs=1e-12)
    over = [0, 0, N, 0, a * N + 1e-3 * b, 0]
    assert m.violation(over) == pytest.approx(1e-3, rel=1e-9)
    assert m.tipping_ratio(ok) == pytest.approx(1.0)
    # the log-log slope of the arm is between 0 and gamma
    s = m.arm_log_slope(N)
    assert 0.0 < s < CYL.gamma


def test_make_model_names_and_errors():
    assert isinstance(make_model("point", 1.0), PointContact)
    fp = make_model("fixed_patch", 1.0, TIP, patch_force=2.0)
    assert fp.arm == pytest.approx(TIP.torsion_arm(2.0))
    assert isinstance(make_model("power_law", 1.0, CYL), HemicylinderPatch)
    assert isinstance(make_model("power_law", 1.0, TIP), PowerLawPatch)
    with pytest.raises(UnknownNameError, match="soft"):
        make_model("soft", 1.0, TIP)
    with pytest.raises(ValidationError, match="patch_force"):
        make_model("fixed_patch", 1.0, TIP)
    with pytest.raises(ValidationError, match="friction"):
        make_model("point", -0.5)
    with pytest.raises(ValidationError, match="fingertip"):
        make_model("power_law", 1.0)


def test_released_contact_reports_zero_utilisation():
    from grasp import Hemisphere
    from grasp.contact.kinds import make_model
    from grasp.contact.models import RELEASED_FORCE

    m = make_model("power_law", 0.8, Hemisphere(7.6e-3, "RTV 1701"))
    # round-off on a released finger: not a ratio of two tiny numbers
    assert m.utilisation([7e-12, 0.0, 1e-11, 0.0, 0.0, 1e-14]) == 0.0
    assert m.friction_utilisation([7e-12, 0.0, 1e-11, 0.0, 0.0, 0.0]) == 0.0
    # a real tangential load without normal force is unbounded
    assert m.utilisation([1e-3, 0.0, 0.0, 0.0, 0.0, 0.0]) == float("inf")
    # above the threshold the ratio is the exact one
    w = [0.3, 0.4, 1.0, 0.0, 0.0, 0.0]
    assert m.friction_utilisation(w) == pytest.approx(0.5 / 0.8)
    assert RELEASED_FORCE < 1e-6
