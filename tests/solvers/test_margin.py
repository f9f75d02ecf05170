"""Safety factors, uncertainty sets and the holding margin of every answer (THEORY §9)."""

import math
from pathlib import Path

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.errors import PlausibilityWarning, ProblemFileError, ValidationError
from grasp.grasping.build import build_problem, load_problem
from grasp.grasping.problem import pinch
from grasp.grasping.problem_file import read_problem_file
from grasp.grasping.uncertainty import PowerLawRegion, Range, load_vertices
from grasp.solvers import solve
from grasp.solvers.margin import friction_margin, load_margin

PROBLEMS = Path(__file__).parents[2] / "problems"
TORSION = (PROBLEMS / "pinch-torsion-power-law.toml").read_text()
WEIGHT = (PROBLEMS / "pinch-weight-point.toml").read_text()


def _file(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _with_factor(text, k):
    return text.replace(
        'objective = "min_normal_force"',
        f'objective = "min_normal_force"\nfriction_safety_factor = {k}',
        1,
    )


@pytest.mark.parametrize("k", [1.1, 1.5])
def test_safety_factor_matches_closed_form_and_reports_its_margin(tmp_path, k):
    # Torsion-only pinch: 2 c_k (mu/k) c N^(1+gamma) = T (THEORY §4), N per finger.
    sol = solve(load_problem(_file(tmp_path, _with_factor(TORSION, k))))
    assert sol.is_optimal()
    tip = Hemisphere(0.0076, "RTV 23")
    ck, c, g = tip.torsion_coefficient, tip.law.c, tip.gamma
    N = (0.02 / (2.0 * ck * (1.0 / k) * c)) ** (1.0 / (1.0 + g))
    np.testing.assert_allclose(sol.normal_forces[0], [N, N], rtol=1e-6)
    d = sol.to_dict()
    # friction may be k times lower; the torsion load k times larger at these forces
    assert d["holding_margin"]["friction"] == pytest.approx(k, rel=1e-6)
    assert d["holding_margin"]["load"] == pytest.approx(k, rel=1e-5)
    assert d["holding_margin"]["friction_safety_factor"] == pytest.approx(k)
    assert not any("margin" in w for w in d["warnings"])
    assert d["contacts"][0]["friction"] == pytest.approx(1.0)  # nominal mu reported


def test_bare_optimum_warns_that_it_has_no_margin(tmp_path):
    d = solve(load_problem(_file(tmp_path, TORSION))).to_dict()
    assert d["holding_margin"]["friction"] == pytest.approx(1.0, abs=1e-6)
    assert d["holding_margin"]["load"] == pytest.approx(1.0, abs=1e-5)
    assert any(w.startswith("no friction margin") for w in d["warnings"])
    fp = d["fingertips"][0]
    tip = Hemisphere(0.0076, "RTV 23")
    assert fp["c"] == pytest.approx(tip.law.c) and fp["gamma"] == pytest.approx(tip.gamma)
    assert fp["c_k"] == pytest.approx(3 * math.pi / 16) and fp["pressure"] == "hertz"
    assert fp["radius"] == pytest.approx(0.0076)


def test_point_pinch_margins_follow_the_friction_cone():
    # Point pinch holding weight W with normal forces N (fixed): load capacity 2 mu N.
    prob = pinch(0.06, friction=0.5, mass=0.1, friction_safety_factor=1.25)
    sol = solve(prob)
    N = sol.normal_forces[0]
    np.testing.assert_allclose(N, 0.1 * 9.81 / (2 * 0.5 / 1.25), rtol=1e-7)
    assert friction_margin(prob, sol.wrenches_local) == pytest.approx(1.25, rel=1e-7)
    W = sol.wrenches_local.copy()
    W[0, :, 2] *= 1.3  # more squeeze: the load margin grows with it, 2 mu N / (m g)
    expected = 2 * 0.5 * W[0, 0, 2] / (0.1 * 9.81)
    assert load_margin(prob, W) == pytest.approx(expected, rel=1e-5)


def test_a_hand_problem_reports_tip_links_and_centres():
    prob = load_problem(PROBLEMS / "allegro-sphere.toml")
    d = solve(prob).to_dict()
    links, centres = d["hand"]["tip_links"], d["hand"]["tip_centres"]
    assert len(links) == len(centres) == prob.n_contacts
    R = 0.012  # fingertip radius of the file: the centre sits R behind the contact point
    for c, centre in zip(prob.contacts, centres, strict=True):
        expected = c.point_world - R * c.frame_world[:, 2]
        np.testing.assert_allclose(centre, expected, atol=2e-4)


def test_patch_past_the_measured_range_is_flagged():
    tip = Hemisphere(0.002, "RTV 23")  # a tiny, very soft tip: a/R > 0.7 at a few N
    prob = pinch(0.05, friction=1.0, model="power_law", fingertip=tip, wrench=[0, 0, 0, 0.01, 0, 0])
    with pytest.warns(PlausibilityWarning, match="exceeds the fingertip radius R = 2 mm"):
        d = solve(prob).to_dict()
    a = d["contacts"][0]["half_width"]
    assert a / 0.002 > 0.7
    assert any("past the measured range" in w for w in d["warnings"])


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), True, "big"])
def test_bad_safety_factor_is_a_named_error(bad):
    with pytest.raises(ValidationError, match="friction_safety_factor"):
        pinch(0.06, friction=0.5, mass=0.1, friction_safety_factor=bad)


@pytest.mark.parametrize("text", ["0", "-1.5", "nan", '"high"'])
def test_bad_safety_factor_in_a_file_names_the_key(tmp_path, text):
    with pytest.raises(ProblemFileError, match=r"problem\.friction_safety_factor"):
        read_problem_file(_file(tmp_path, _with_factor(WEIGHT, text)))


def test_friction_range_solves_at_its_minimum(tmp_path):
    ranged = WEIGHT.replace("friction = 0.5", "friction = {min = 0.4, max = 0.7}")
    prob = load_problem(_file(tmp_path, ranged))
    sol = solve(prob)
    np.testing.assert_allclose(sol.normal_forces[0], 0.1 * 9.81 / (2 * 0.4), rtol=1e-7)
    assert sol.to_dict()["uncertainty"]["friction"] == [{"min": 0.4, "max": 0.7}]


@pytest.mark.parametrize(
    "value, match",
    [
        ("{min = 0.8, max = 0.4}", "max >= min"),
        ("{min = 0.4}", "missing"),
        ("{min = 0.0, max = 0.4}", "> 0"),
    ],
)
def test_bad_friction_range_is_a_named_error(tmp_path, value, match):
    bad = WEIGHT.replace("friction = 0.5", f"friction = {value}")
    with pytest.raises(ProblemFileError, match=match) as info:
        read_problem_file(_file(tmp_path, bad))
    assert "fingertip.friction" in str(info.value)


def test_mass_and_com_ranges_become_load_vertices_that_cover_the_set(tmp_path, seed=3):
    ranged = WEIGHT.replace(
        "mass = 0.1",
        "mass = {min = 0.05, max = 0.1}\ncenter_of_mass = {min = [-0.005, -0.005, 0.0], "
        "max = [0.005, 0.005, 0.0]}",
    ).replace('model = "point"', 'model = "fixed_patch"\npatch_force = 2.0')
    spec = read_problem_file(_file(tmp_path, ranged))
    prob = build_problem(spec)
    assert prob.n_cases == 2 * 4  # two masses x four corners (z range is one value)
    sol = solve(prob)
    assert sol.is_optimal()
    # Convex models: any load of the set is a convex combination of the vertex loads, and
    # the same combination of the vertex wrenches holds it (exact robust counterpart).
    rng = np.random.default_rng(seed)
    V = prob.external_wrenches
    for _ in range(5):
        m = rng.uniform(0.05, 0.1)
        com = np.array([rng.uniform(-0.005, 0.005), rng.uniform(-0.005, 0.005), 0.0])
        f = m * np.array([0, 0, -9.81])
        load = np.concatenate([f, np.cross(com, f)])
        tm, tx, ty = (m - 0.05) / 0.05, (com[0] + 0.005) / 0.01, (com[1] + 0.005) / 0.01
        theta = _corner_weights(tm, tx, ty)
        np.testing.assert_allclose(theta @ V, load, atol=1e-12)
        W = np.tensordot(theta, sol.wrenches_local, axes=1)
        res = prob.equilibrium_residual(W, 0) - V[0] + load
        assert np.max(np.abs(res)) < 1e-9
        worst = max(c.wrench_model.violation(w) for c, w in zip(prob.contacts, W, strict=True))
        assert worst < 1e-9


def _corner_weights(tm, tx, ty):
    """Bilinear weights of the vertices, in load_vertices' order (mass outer, com inner)."""
    weights = []
    for wm in (1 - tm, tm):
        for wx in (1 - tx, tx):
            for wy in (1 - ty, ty):
                weights.append(wm * wx * wy)
    return np.array(weights)


def test_load_vertices_bad_ranges(tmp_path):
    bad = WEIGHT.replace("mass = 0.1", "mass = {min = 0.2, max = 0.1}")
    with pytest.raises(ProblemFileError, match="object.mass"):
        read_problem_file(_file(tmp_path, bad))
    with pytest.raises(ValidationError, match="max >= min"):
        load_vertices(np.zeros(6), [0, 0, -9.81], Range(1.0, 0.5, "mass"))


def test_power_law_region_minimum_and_chord_are_safe():
    region = PowerLawRegion(Range(2e-3, 3e-3, "c"), Range(0.18, 0.25, "gamma"))
    N = np.geomspace(0.05, 50.0, 400)
    brute = np.min(
        [c * N**g for c in np.linspace(2e-3, 3e-3, 11) for g in np.linspace(0.18, 0.25, 15)],
        axis=0,
    )
    np.testing.assert_allclose(region.min_half_width(N), brute, rtol=1e-12)
    c, g = region.conservative_law(0.2, 20.0)
    inside = N[(N >= 0.2) & (N <= 20.0)]
    assert np.all(c * inside**g <= region.min_half_width(inside) * (1 + 1e-12))
    np.testing.assert_allclose(c * np.array([0.2, 20.0]) ** g, region.min_half_width([0.2, 20.0]))


def _with_region(text, c, g):
    line = (
        f"power_law_range = {{c = {{min = {c[0]!r}, max = {c[1]!r}}}, "
        f"gamma = {{min = {g[0]!r}, max = {g[1]!r}}}}}"
    )
    return text.replace('model = "power_law"', f'model = "power_law"\n{line}', 1)


@pytest.mark.parametrize("torque, worst_gamma", [(0.02, "min"), (0.001, "max")])
def test_power_law_box_solves_at_the_smallest_patch(tmp_path, torque, worst_gamma):
    tip = Hemisphere(0.0076, "RTV 23")
    c, g = tip.law.c, tip.gamma
    cr, gr = (0.9 * c, 1.1 * c), (g - 0.02, g + 0.02)
    text = _with_region(TORSION, cr, gr).replace(
        "wrench = [0.0, 0.0, 0.0, 0.02, 0.0, 0.0]", f"wrench = [0.0, 0.0, 0.0, {torque}, 0.0, 0.0]"
    )
    sol = solve(load_problem(_file(tmp_path, text)))
    assert sol.is_optimal()
    # one force range: N > 1 N takes gamma_min, N < 1 N gamma_max; c_min either way
    gw = gr[0] if worst_gamma == "min" else gr[1]
    N = (torque / (2 * tip.torsion_coefficient * cr[0])) ** (1 / (1 + gw))
    assert (N > 1.0) == (worst_gamma == "min")
    np.testing.assert_allclose(sol.normal_forces[0], [N, N], rtol=1e-5)
    # the forces hold for every law of the box (a grid, exact model per law)
    from grasp.contact.models import PowerLawPatch
    from grasp.solvers.robust import with_law

    worst = 0.0
    for cc in np.linspace(*cr, 5):
        for gg in np.linspace(*gr, 5):
            model = PowerLawPatch(1.0, with_law(tip, cc, gg))
            worst = max(worst, *(model.violation(w) for w in sol.wrenches_local[0]))
    assert worst < 1e-7
    record = sol.to_dict()["uncertainty"]["power_law_worst_case"]
    assert record["violation"] < 1e-7 and record["c"]["min"] == pytest.approx(cr[0])


def test_power_law_fit_file_gives_the_box(tmp_path):
    import json

    from grasp.contact.fitting import fit_power_law

    rng = np.random.default_rng(1)
    N = np.linspace(0.5, 20.0, 12)
    a = 3.4e-3 * N**0.2 * (1 + 0.01 * rng.standard_normal(N.size))
    fit = fit_power_law(N, a)
    (tmp_path / "fit.json").write_text(json.dumps(fit.to_dict()))
    text = TORSION.replace('model = "power_law"', 'model = "power_law"\npower_law_fit = "fit.json"')
    spec = read_problem_file(_file(tmp_path, text))
    assert spec.power_law_region.c.low == pytest.approx(fit.c_ci[0])
    assert spec.power_law_region.gamma.high == pytest.approx(fit.gamma_ci[1])
    assert solve(build_problem(spec)).is_optimal()


@pytest.mark.parametrize(
    "line, match",
    [
        (
            "power_law_range = {c = {min = 0.004, max = 0.003}, gamma = {min = 0.2, max = 0.2}}",
            "max >= min",
        ),
        ("power_law_range = {c = {min = 0.003, max = 0.004}}", "gamma"),
        ('power_law_fit = "missing.json"', "cannot read"),
    ],
)
def test_bad_power_law_box_is_a_named_error(tmp_path, line, match):
    text = TORSION.replace('model = "power_law"', f'model = "power_law"\n{line}')
    with pytest.raises(ProblemFileError, match=match) as info:
        read_problem_file(_file(tmp_path, text))
    assert "fingertip.power_law" in str(info.value)
