"""Plausibility: unit slips and absurd values give a named error or a PlausibilityWarning."""

import warnings

import numpy as np
import pytest

import grasp
from grasp import plausibility
from grasp.contact.fitting import fit_power_law
from grasp.contact.materials import material
from grasp.errors import PlausibilityWarning, ValidationError
from grasp.grasping.problem import Contact, GraspProblem, contact_frame, pinch
from grasp.solvers import solve


@pytest.mark.parametrize("shape", ["hemisphere", "hemicylinder"])
def test_fingertip_in_mm_as_metres_is_an_error_that_suggests_mm(shape):
    with pytest.raises(ValidationError, match=r"did you mean mm\? 10 mm = 0.01 m") as info:
        if shape == "hemisphere":
            grasp.Hemisphere(radius=10, material="RTV 23")
        else:
            grasp.Hemicylinder(radius=10, length=20, material="RTV 23")
    assert info.value.name == "radius"
    assert info.value.value == 10.0


@pytest.mark.parametrize(
    ("radius", "words"), [(0.5, "very large fingertip"), (5e-5, "below 0.1 mm")]
)
def test_implausible_fingertip_sizes_warn_with_value_and_reason(radius, words):
    with pytest.warns(PlausibilityWarning, match=words) as record:
        grasp.Hemisphere(radius=radius, material="RTV 23")
    assert f"{radius:g} m" in str(record[0].message)
    assert record[0].filename == __file__  # points at the caller's line


def test_mm_hint_only_where_mm_make_a_fingertip():
    assert "did you mean mm? 10 mm = 0.01 m" in plausibility._mm_hint(10.0)
    assert plausibility._mm_hint(0.5) == ""  # 0.5 mm is no fingertip either
    assert plausibility._mm_hint(500.0) == ""


def test_hemicylinder_length_is_checked_too():
    with pytest.warns(PlausibilityWarning, match="length = 0.3 m"):
        grasp.Hemicylinder(radius=0.01, length=0.3, material="RTV 23")


def test_ordinary_fingertips_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        grasp.Hemisphere(radius=7.6e-3, material="RTV 23")
        grasp.Hemicylinder(radius=4e-3, length=32e-3, material="RTV 1701")


def test_problem_file_with_mm_radius_names_the_key(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(
        '[fingertip]\nshape = "hemisphere"\nradius = 12\nmaterial = "RTV 23"\nfriction = 1.0\n'
        'model = "power_law"\n[object]\nshape = "sphere"\nradius = 0.03\n'
        '[hand]\nname = "parallel_gripper"\nfingers = ["left", "right"]\n',
        encoding="utf-8",
    )
    with pytest.raises(grasp.ProblemFileError, match="did you mean mm") as info:
        grasp.load_problem(path)
    assert info.value.key == "fingertip.radius"


@pytest.mark.parametrize(
    ("wrench", "mass", "words"),
    [
        ([0, 0, 0, 0, 0, 0], 2000.0, "external force 1.962e\\+04 N"),
        ([2e4, 0, 0, 0, 0, 0], 0.0, "above 10000 N"),
        ([0, 0, 0, 0, 0, 1e6], 0.0, "external moment 1e\\+06 N·m"),
    ],
)
def test_loads_beyond_a_hand_warn(wrench, mass, words):
    with pytest.warns(PlausibilityWarning, match=words):
        pinch(0.05, mass=mass, wrench=wrench)


def test_ordinary_load_does_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pinch(0.05, mass=1.0, wrench=[0, 0, 0, 0.1, 0, 0])


def test_torsion_needing_a_patch_larger_than_the_fingertip_warns():
    # A 1 mm hemisphere: the twist needs a patch radius beyond 1 mm. The solution is the
    # model's answer (checked here against the closed form), and the warning says it
    # leaves the law's range.
    tip = grasp.Hemisphere(radius=1e-3, material="RTV 23")
    twist = 0.05
    problem = pinch(0.05, model="power_law", fingertip=tip, wrench=[0, 0, 0, twist, 0, 0])
    with pytest.warns(PlausibilityWarning, match="exceeds the fingertip radius R = 1 mm") as rec:
        sol = solve(problem)
    assert sol.status == "optimal"
    law, ck = tip.law, tip.torsion_coefficient
    N = (twist / (2 * ck * law.c)) ** (1 / (1 + law.gamma))  # each finger half the twist, μ=1
    assert sol.normal_forces[0, 0] == pytest.approx(N, rel=1e-5)
    assert law.half_width(N) > tip.radius
    assert "'left'" in str(rec[0].message) or "'right'" in str(rec[0].message)


def test_patch_inside_the_fingertip_does_not_warn():
    tip = grasp.Hemisphere(radius=7.6e-3, material="RTV 23")
    problem = pinch(0.05, model="power_law", fingertip=tip, wrench=[0, 0, 0, 0, 0, 0.0])
    problem = GraspProblem(
        [
            Contact(c.name, c.point_world, c.frame_world, model="power_law", fingertip=tip)
            for c in problem.contacts
        ],
        wrench=[0, 0, 0, 0.02, 0, 0],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = solve(problem)
    assert sol.status == "optimal"
    assert max(c.half_width for c in sol.contacts) < tip.radius


def test_fit_of_mm_data_as_metres_warns_or_refuses():
    law = material("RTV 23").law("hemicylinder")
    N = np.geomspace(1.0, 100.0, 12)
    a_mm = np.asarray(law.half_width(N)) * 1e3  # about 2-7: "metres" above 1 m
    with pytest.raises(ValidationError, match="did you mean mm"):
        fit_power_law(N, a_mm)
    with pytest.warns(PlausibilityWarning, match="above 0.1 m") as rec:
        fit = fit_power_law(N, a_mm / 10)  # 0.2-0.7 "m"
    assert fit.warning is not None and "above 0.1 m" in fit.warning
    assert len(rec) == 1


def test_fit_with_falling_widths_or_no_fit_warns():
    N = np.geomspace(1.0, 100.0, 12)
    with pytest.warns(PlausibilityWarning, match="gamma = -0.2 <= 0"):
        fit_power_law(N, 3e-3 * N**-0.2)
    noise = np.full(N.size, 1e-4)
    noise[6] = 5e-2  # one wild point: no power law comes near it
    with pytest.warns(PlausibilityWarning, match="rms residual"):
        fit = fit_power_law(N, noise, method="plain")
    assert fit.rms > noise.mean()


def test_good_fit_does_not_warn():
    law = material("RTV 23").law("hemicylinder")
    N = np.geomspace(1.0, 100.0, 12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = fit_power_law(N, law.half_width(N))
    assert fit.warning is None
    assert fit.gamma == pytest.approx(law.gamma, rel=1e-9)


def test_thresholds_are_the_documented_ones():
    assert plausibility.TIP_SIZE_ERROR == 1.0
    assert plausibility.SIZE_LOW == 1e-4
    assert plausibility.LOAD_FORCE_HIGH == 1e4
    _ = contact_frame  # imported for symmetry with the problem API


def test_solve_logs_what_it_decided(caplog):
    import logging

    tip = grasp.Hemisphere(radius=7.6e-3, material="RTV 23")
    problem = pinch(0.05, model="power_law", fingertip=tip, wrench=[0, 0, 0, 0.01, 0, 0])
    with caplog.at_level(logging.INFO, logger="grasp.solvers"):
        sol = solve(problem)
    (record,) = [r for r in caplog.records if r.name == "grasp.solvers"]
    text = record.getMessage()
    assert "2 contacts (variable patches)" in text
    assert f"method auto -> {sol.solver}: {sol.status}" in text


def test_object_in_mm_as_metres_warns_through_its_contacts():
    with pytest.warns(PlausibilityWarning, match="25 m from the object's origin") as rec:
        pinch(50.0)  # a 50 mm pinch typed as 50 m
    assert "did you mean mm? 25 mm = 0.025 m" in str(rec[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pinch(0.05)


# --- object sizes typed in millimetres (issue 23) -------------------------------------------


@pytest.mark.parametrize(
    ("make", "key"),
    [
        (lambda: grasp.Sphere(20), "radius"),
        (lambda: grasp.Cylinder(0.03, 100), "height"),
        (lambda: grasp.Box((40, 0.04, 0.04)), "size[0]"),
    ],
)
def test_object_in_mm_as_metres_is_an_error_that_suggests_mm(make, key):
    with pytest.raises(ValidationError, match=r"did you mean mm\?") as info:
        make()
    assert info.value.name == key
    assert f"{info.value.value:g} mm = {info.value.value * 1e-3:g} m" in str(info.value)


def test_objects_up_to_10_m_are_accepted_and_the_hint_fits_mm():
    assert grasp.Sphere(10.0).radius == 10.0  # the limit itself
    assert plausibility.object_mm_hint(grasp.Sphere(0.035)) == ""
    hint = plausibility.object_mm_hint(grasp.Box((3.0, 0.04, 0.04)))
    assert "size[0] is 3 m" in hint and "3 mm = 0.003 m" in hint
    assert plausibility.object_mm_hint(grasp.Sphere(1.0)) == ""  # not above 1 m


def _pinch_file(tmp_path, radius):
    path = tmp_path / "p.toml"
    path.write_text(
        '[fingertip]\nshape = "hemisphere"\nradius = 0.0076\nmaterial = "RTV 1701"\n'
        'friction = 0.5\nmodel = "point"\n'
        f'[object]\nshape = "sphere"\nradius = {radius}\nmass = 0.1\n'
        "[load]\ngravity = [0.0, 0.0, -9.81]\n"
        '[[contacts]]\nname = "l"\npoint = [-0.03, 0.0, 0.0]\nnormal = [1.0, 0.0, 0.0]\n'
        '[[contacts]]\nname = "r"\npoint = [0.03, 0.0, 0.0]\nnormal = [-1.0, 0.0, 0.0]\n'
    )
    return path


@pytest.mark.parametrize(("radius", "key"), [(30, "object.radius"), (3, "contacts[0].point")])
def test_problem_file_with_an_object_in_mm_says_so(tmp_path, capsys, radius, key):
    from grasp.cli import main

    assert main(["solve", str(_pinch_file(tmp_path, radius))]) == 2
    err = capsys.readouterr().err
    assert f"[{key}]" in err and f"did you mean mm? {radius} mm = {radius * 1e-3:g} m" in err, err


@pytest.mark.slow  # a failed Allegro placement on a 3 m ball: about 25 s of CPU
def test_a_hand_that_cannot_be_placed_on_an_object_in_mm_says_so(tmp_path, capsys):
    from grasp.cli import main
    from grasp.resources import problem_path

    text = problem_path("allegro-sphere").read_text().replace("radius = 0.035", "radius = 3")
    path = tmp_path / "ball.toml"
    path.write_text(text)
    assert main(["solve", str(path)]) == 2
    err = capsys.readouterr().err
    assert "allegro_right" in err and "the object's radius is 3 m" in err, err
    assert "did you mean mm? 3 mm = 0.003 m" in err, err
