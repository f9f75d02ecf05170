"""Every contact kind's exact violation sees both signs of every moment (issue 25, item 7).

Flipping ``abs(w[5])`` to ``w[5]`` in the fixed patch's torsion violation passed the model
and formulation tests: they only pressed positive moments. Here every kind (point, fixed
patch with ellipsoidal and linear coupling, power law, hemicylinder) gets each moment
component of either sign just inside and just outside its limit, from the limit's closed
form (``μ e f_z`` for torsion, ``b f_z`` and ``a(f_z) f_z`` for tipping, 0 for a moment the
model cannot carry), and the scalar ``violation`` is compared with the vectorised
``violations`` on the same wrenches.
"""

import itertools

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.models import (
    POINT_REFERENCE_LENGTH,
    FixedPatch,
    HemicylinderPatch,
    PointContact,
    PowerLawPatch,
    violations,
)

MU = 0.8
FZ = 3.0
MODELS = {
    "point": PointContact(MU),
    "fixed_patch": FixedPatch(MU, 2e-3),
    "fixed_patch_linear": FixedPatch(MU, 2e-3, coupling="linear"),
    "power_law": PowerLawPatch(MU, Hemisphere(0.0076, "RTV 23")),
    "hemicylinder": HemicylinderPatch(MU, Hemicylinder(0.008, 0.02, "RTV 23")),
}


def _limit(model, j: int) -> float:
    """Largest ``|m_j|`` [N·m] at ``FZ`` with no tangential force; 0 if not carried."""
    if j not in model.selection:
        return 0.0
    if j == 5:
        return model.torsion_limit(FZ)
    mx, my = model.tipping_limits(FZ)
    return mx if j == 3 else my


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("j", [3, 4, 5])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_each_moment_of_either_sign_inside_and_outside_its_limit(name, j, sign):
    m = MODELS[name]
    lim = _limit(m, j)
    w = np.zeros(6)
    w[2] = FZ
    if lim > 0.0:
        w[j] = sign * 0.99 * lim
        assert m.violation(w) == 0.0, (name, j, sign)
        w[j] = sign * 1.01 * lim
        v = m.violation(w)
        # the excess over the limit, in N: 1 % of the limit over the arm it is divided by
        assert v > 0.0, (name, j, sign)
    else:
        w[j] = sign * 1e-4  # a moment the model cannot transmit, of either sign
        v = m.violation(w)
        assert v >= 1e-4 / max(POINT_REFERENCE_LENGTH, 1.0) * 0.99, (name, j, sign)
    # both signs are judged alike (every limit is symmetric in the moment)
    w_flip = w.copy()
    w_flip[j] = -w[j]
    assert m.violation(w_flip) == pytest.approx(v, rel=1e-12)


@pytest.mark.parametrize("name", ["fixed_patch", "fixed_patch_linear", "power_law"])
def test_torsion_excess_has_its_closed_form_for_both_signs(name):
    # (|m_z| - μ e f_z)/e for the linear coupling; ‖(0, 0, m_z/e)‖ - μ f_z for the ellipsoid
    m = MODELS[name]
    e = m.torsion_arm(FZ)
    for sign in (1.0, -1.0):
        w = np.array([0.0, 0.0, FZ, 0.0, 0.0, sign * 1.2 * MU * e * FZ])
        assert m.violation(w) == pytest.approx(0.2 * MU * FZ, rel=1e-9)


def test_scalar_and_vectorised_violations_agree_for_every_sign_pattern():
    models = list(MODELS.values())
    rng = np.random.default_rng(25)
    k = len(models)
    rows = []
    for signs in itertools.product((1.0, -1.0), repeat=3):
        for scale in (0.3, 0.99, 1.01, 3.0):
            W = np.zeros((k, 6))
            for i, m in enumerate(models):
                W[i, 2] = FZ * rng.uniform(0.5, 1.5)
                W[i, :2] = rng.uniform(-0.3, 0.3, 2) * MU * W[i, 2]
                for j, s in zip((3, 4, 5), signs, strict=True):
                    lim = _limit(m, j)
                    if lim > 0.0:
                        W[i, j] = s * scale * lim
                    elif scale > 1.0:  # a moment the model cannot carry, in half the rows
                        W[i, j] = s * scale * 1e-5
            rows.append(W)
    W = np.array(rows)  # (n, k, 6)
    vec = violations(models, W)
    scalar = np.array([[m.violation(w) for m, w in zip(models, Wn, strict=True)] for Wn in W])
    np.testing.assert_allclose(vec, scalar, rtol=1e-12, atol=1e-15)
    # the table is not trivial: both admissible and violated wrenches of every kind
    assert np.all((scalar > 0.0).any(axis=0)) and np.all((scalar == 0.0).any(axis=0))
