import dataclasses
import math

import numpy as np
import pytest

from grasp.contact.fitting import METHODS, PowerLawFit, fit_power_law
from grasp.contact.materials import material
from grasp.contact.power_law import PowerLaw
from grasp.errors import PlausibilityWarning, UnknownNameError, ValidationError

SILICONES = ("RTV 23", "RTV 1701", "RTV 240")
SHAPES = ("hemicylinder", "hemisphere")

# The paper's measurement accuracies (§3.3): ±0.01 N on the force, ±0.1 mm on the width.
# Used here as the standard deviations of Gaussian noise (a conservative reading of "±").
SD_FORCE = 0.01  # N
SD_WIDTH = 0.1e-3  # m
N_TRUE = np.geomspace(1.0, 100.0, 30)  # 30 forces over 1-100 N, as in the experiments

# Absolute tolerances for one seeded data set. With this noise the standard error is about
# 0.025-0.03 mm·N^-γ on c and 0.0025-0.0055 on γ (measured over replicates, see
# test_standard_errors_match_replicate_spread), so 4 standard errors stay below these.
TOL_C = 0.15e-3  # m·N^-γ (about 5 % of c)
TOL_GAMMA = 0.025


def noisy(law, seed, N=N_TRUE):
    rng = np.random.default_rng(seed)
    N_meas = N + rng.normal(0.0, SD_FORCE, N.size)
    a_meas = np.asarray(law.half_width(N)) + rng.normal(0.0, SD_WIDTH, N.size)
    return N_meas, a_meas


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("name", SILICONES)
def test_recovers_table_ii_law_from_noisy_data(name, shape, method):
    law = material(name).law(shape)
    N, a = noisy(law, seed=[2024, SILICONES.index(name), SHAPES.index(shape)])
    fit = fit_power_law(N, a, method=method, shape=shape)
    assert abs(fit.c - law.c) <= 4.0 * fit.c_stderr
    assert abs(fit.c - law.c) <= TOL_C
    assert abs(fit.gamma - law.gamma) <= 4.0 * fit.gamma_stderr
    assert abs(fit.gamma - law.gamma) <= TOL_GAMMA
    assert fit.warning is None
    assert fit.n_points == N.size
    assert fit.method == method
    # R² of a good fit with 0.1 mm noise on 3-9 mm patches.
    assert 0.99 < fit.r_squared < 1.0
    # Residual rms is the injected noise level (within a factor that 30 points allow).
    assert 0.6 * SD_WIDTH < fit.rms < 1.4 * SD_WIDTH


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("name", SILICONES)
def test_exact_data_recovered(name, shape, method):
    law = material(name).law(shape)
    N = np.linspace(0.5, 100.0, 17)
    fit = fit_power_law(N, law.half_width(N), method=method, shape=shape)
    assert fit.c == pytest.approx(law.c, rel=1e-10)
    assert fit.gamma == pytest.approx(law.gamma, abs=1e-10)
    assert np.max(np.abs(fit.residuals)) < 1e-12
    assert fit.r_squared == pytest.approx(1.0, abs=1e-12)
    assert fit.c_stderr < 1e-12 and fit.gamma_stderr < 1e-10


def test_weighted_matches_independent_lstsq_on_weighted_system():
    law = material("RTV 1701").law("hemicylinder")
    N, a = noisy(law, seed=11)
    A = np.column_stack([np.ones_like(N), np.log(N)])
    W = np.diag(a)  # THEORY §3: W = diag(e^(y_i)) = diag(a_i)
    x, *_ = np.linalg.lstsq(W @ A, W @ np.log(a), rcond=None)
    fit = fit_power_law(N, a, method="weighted")
    assert math.log(fit.c) == pytest.approx(x[0], abs=1e-12)
    assert fit.gamma == pytest.approx(x[1], abs=1e-12)


def test_plain_matches_polyfit_in_log_space():
    law = material("RTV 240").law("hemisphere")
    N, a = noisy(law, seed=12)
    slope, intercept = np.polyfit(np.log(N), np.log(a), 1)
    fit = fit_power_law(N, a, method="plain")
    assert fit.gamma == pytest.approx(slope, abs=1e-12)
    assert fit.c == pytest.approx(math.exp(intercept), rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_nonlinear_minimises_residual_in_a(seed):
    law = material("RTV 23").law("hemicylinder")
    N, a = noisy(law, seed=[99, seed])
    fits = {m: fit_power_law(N, a, method=m) for m in METHODS}
    nl = fits["nonlinear"]
    assert nl.residual_norm <= fits["weighted"].residual_norm * (1.0 + 1e-12)
    assert nl.residual_norm <= fits["plain"].residual_norm * (1.0 + 1e-12)
    # Stationarity: the gradient J^T r of 1/2 |r|^2 in (c, γ) vanishes.
    g = N**nl.gamma
    J = np.column_stack([g, nl.c * g * np.log(N)])
    grad = J.T @ nl.residuals
    scale = np.linalg.norm(J, axis=0) * nl.residual_norm
    assert np.all(np.abs(grad) <= 1e-8 * scale)
    # The weighted fit approximates it (THEORY §3): the two differ by much less than 1 SE.
    assert abs(nl.gamma - fits["weighted"].gamma) < 0.5 * nl.gamma_stderr


@pytest.mark.parametrize(
    ("method", "rel"),
    [
        ("weighted", 0.15),
        ("nonlinear", 0.15),
        # The plain fit's errors assume constant noise in ln a; here it is constant in a,
        # so its error bars are only good to the 30 % the brief allows.
        ("plain", 0.30),
    ],
)
@pytest.mark.parametrize("shape", SHAPES)
def test_standard_errors_match_replicate_spread(method, rel, shape):
    law = material("RTV 1701").law(shape)
    fits = [fit_power_law(*noisy(law, seed=[7, k]), method=method) for k in range(400)]
    c = np.array([f.c for f in fits])
    g = np.array([f.gamma for f in fits])
    c_se = np.array([f.c_stderr for f in fits])
    g_se = np.array([f.gamma_stderr for f in fits])
    # 400 replicates pin the spread to about 4 %, so these bounds are not noise-limited.
    assert np.sqrt(np.mean(c_se**2)) == pytest.approx(np.std(c, ddof=1), rel=rel)
    assert np.sqrt(np.mean(g_se**2)) == pytest.approx(np.std(g, ddof=1), rel=rel)
    # And the estimators are unbiased to well within one standard error.
    assert abs(np.mean(c) - law.c) < 0.3 * np.std(c)
    assert abs(np.mean(g) - law.gamma) < 0.3 * np.std(g)


@pytest.mark.parametrize("method", ["weighted", "nonlinear"])
def test_confidence_intervals_cover_the_truth_95_percent(method):
    law = material("RTV 23").law("hemisphere")
    hits_c = hits_g = 0
    reps = 400
    for k in range(reps):
        fit = fit_power_law(*noisy(law, seed=[8, k]), method=method)
        hits_c += fit.c_ci[0] <= law.c <= fit.c_ci[1]
        hits_g += fit.gamma_ci[0] <= law.gamma <= fit.gamma_ci[1]
    # Binomial sd of the coverage over 400 replicates is 1.1 %; allow about 3 sd.
    assert 0.915 <= hits_c / reps <= 0.985
    assert 0.915 <= hits_g / reps <= 0.985


def test_intervals_bracket_the_estimate_and_c_interval_is_positive():
    law = material("RTV 240").law("hemicylinder")
    for method in METHODS:
        fit = fit_power_law(*noisy(law, seed=3), method=method)
        assert 0.0 < fit.c_ci[0] < fit.c < fit.c_ci[1]
        assert fit.gamma_ci[0] < fit.gamma < fit.gamma_ci[1]
        # 95 % two-sided with 28 dof: t = 2.048 standard errors each side for γ.
        half = 0.5 * (fit.gamma_ci[1] - fit.gamma_ci[0])
        assert half == pytest.approx(2.0484 * fit.gamma_stderr, rel=1e-3)


def test_residuals_are_data_minus_model_in_metres():
    law = material("RTV 23").law("hemicylinder")
    N, a = noisy(law, seed=4)
    fit = fit_power_law(N, a, method="nonlinear")
    np.testing.assert_allclose(fit.residuals, a - fit.c * N**fit.gamma, atol=1e-18)
    ss_res = np.sum(fit.residuals**2)
    ss_tot = np.sum((a - a.mean()) ** 2)
    assert fit.r_squared == pytest.approx(1.0 - ss_res / ss_tot, rel=1e-12)


def test_law_passes_shape_through():
    law = material("RTV 23").law("hemisphere")
    N = np.linspace(1.0, 50.0, 10)
    fit = fit_power_law(N, law.half_width(N), shape="hemisphere")
    out = fit.law
    assert isinstance(out, PowerLaw)
    assert out.shape == "hemisphere"
    assert out.c == pytest.approx(law.c, rel=1e-10)
    assert fit_power_law(N, law.half_width(N)).law.shape is None


def test_gamma_outside_theory_range_warns_but_keeps_fit():
    N = np.linspace(1.0, 50.0, 10)
    a = 2e-3 * N**0.45  # fine for a cylinder (≤ 1/2), impossible for a sphere (≤ 1/3)
    sphere = fit_power_law(N, a, shape="hemisphere")
    assert sphere.gamma == pytest.approx(0.45, abs=1e-10)
    assert sphere.warning is not None and "0.45" in sphere.warning
    assert "hemisphere" in sphere.warning
    with pytest.raises(ValidationError, match="0.45"):
        _ = sphere.law
    assert fit_power_law(N, a, shape="hemicylinder").warning is None
    above = fit_power_law(N, 2e-3 * N**0.6)
    assert above.warning is not None and "0.6" in above.warning
    with pytest.warns(PlausibilityWarning, match=r"gamma = -0\.1 <= 0"):
        below = fit_power_law(N, 2e-3 * N**-0.1)
    assert below.warning is not None and "-0.1" in below.warning


def test_result_is_frozen_and_serialisable():
    N = np.linspace(1.0, 50.0, 10)
    fit = fit_power_law(N, 3e-3 * N**0.25)
    assert isinstance(fit, PowerLawFit)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.c = 1.0  # type: ignore[misc]
    d = fit.to_dict()
    assert d["c_mm"] == pytest.approx(3.0, rel=1e-10)
    assert d["gamma"] == pytest.approx(0.25, abs=1e-10)
    assert len(d["residuals"]) == 10


GOOD_N = [1.0, 2.0, 5.0, 10.0]
GOOD_A = [3e-3, 3.5e-3, 4.2e-3, 5e-3]


@pytest.mark.parametrize(
    ("N", "a", "shown"),
    [
        ([1.0, 0.0, 5.0, 10.0], GOOD_A, "0.0"),
        ([1.0, -2.5, 5.0, 10.0], GOOD_A, "-2.5"),
        (GOOD_N, [3e-3, 0.0, 4.2e-3, 5e-3], "0.0"),
        (GOOD_N, [3e-3, -0.0042, 4.2e-3, 5e-3], "-0.0042"),
        ([1.0, float("nan"), 5.0, 10.0], GOOD_A, "nan"),
        ([1.0, 2.0, float("inf"), 10.0], GOOD_A, "inf"),
        (GOOD_N, [3e-3, 3.5e-3, float("-inf"), 5e-3], "-inf"),
        (GOOD_N, GOOD_A[:3], "3"),  # mismatched lengths: 3 half-widths for 4 forces
        ([1.0, 2.0], [3e-3, 3.5e-3], "2"),  # fewer than 3 points
        ([4.0, 4.0, 4.0], [3e-3, 3.1e-3, 2.9e-3], "4.0"),  # one distinct force
        (["x", 1.0, 2.0], GOOD_A[:3], "x"),
    ],
)
def test_bad_inputs_raise_validation_error_naming_value(N, a, shown):
    with pytest.raises(ValidationError) as info:
        fit_power_law(N, a)
    assert shown in str(info.value)


def test_bad_input_message_names_the_point():
    with pytest.raises(ValidationError, match=r"a\[2\] = -1\.0"):
        fit_power_law([1.0, 2.0, 3.0], [1e-3, 2e-3, -1.0])


def test_unknown_method_or_shape():
    with pytest.raises(UnknownNameError, match="weighted"):
        fit_power_law(GOOD_N, GOOD_A, method="robust")
    with pytest.raises(UnknownNameError, match="hemisphere"):
        fit_power_law(GOOD_N, GOOD_A, shape="cube")


def test_three_points_is_enough():
    N = np.array([1.0, 10.0, 100.0])
    a = np.array([2e-3, 3.9e-3, 8e-3])
    fit = fit_power_law(N, a, method="nonlinear")
    assert fit.n_points == 3
    assert math.isfinite(fit.c_stderr) and fit.c_stderr > 0.0
    # c and γ (issue 25): the least-squares optimum in a, found again by a brute-force
    # grid over γ with the optimal c of each γ in closed form (c = Σ a N^γ / Σ N^2γ)
    grid = np.linspace(0.2, 0.4, 200001)
    P = N[None, :] ** grid[:, None]
    c_of = (P @ a) / np.einsum("gi,gi->g", P, P)
    cost = np.sum((c_of[:, None] * P - a[None, :]) ** 2, axis=1)
    g_best = grid[int(np.argmin(cost))]
    assert fit.gamma == pytest.approx(g_best, abs=2e-6)
    assert fit.c == pytest.approx(float(c_of[int(np.argmin(cost))]), rel=1e-4)
    # and it is the minimum: the gradient of the residual norm in (c, γ) vanishes
    r = fit.c * N**fit.gamma - a
    grad = [np.sum(r * N**fit.gamma), np.sum(r * fit.c * N**fit.gamma * np.log(N))]
    assert np.max(np.abs(grad)) < 1e-9
