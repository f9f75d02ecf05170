"""Shared test setup: headless plotting, and a run that passes nothing fails."""

import os

import matplotlib

os.environ.setdefault("MPLBACKEND", "Agg")
matplotlib.use("Agg")

_PASSED = {"n": 0}

#: Tests of ten seconds or more on the 2-core test machine (the hand placements, the paper's
#: figures, the browser, the docs build, the random-grasp agreement): marked ``slow`` so that
#: ``pytest -m "not slow"`` is the everyday subset (README). A name without ``[...]`` marks
#: every parameter set. CI runs everything.
SLOW_TESTS = (
    "tests/paper/test_paper.py::",
    "tests/hands/test_hemicylinder_axial.py::test_allegro_hemicylinder_placement_centres_every_contact",
    "tests/hands/test_hemicylinder_axial.py::test_placement_raises_when_the_axial_tolerance_cannot_be_met",
    "tests/hands/test_placement.py::test_allegro_cube_between_the_sampled_sizes_thumb_plus_3",
    "tests/hands/test_placement.py::test_allegro_places_thumb_and_fingers_on_object",
    "tests/solvers/test_random_grasps.py::test_sequential_on_200_random_grasps_and_ipopt_agreement",
    "tests/solvers/test_infeasible_and_convex.py::test_allegro_torque_limits_are_optimal_or_certified_infeasible",
    "tests/solvers/test_batch.py::test_benchmark_smoke",
    "tests/examples/test_examples.py::test_example_runs[design_study.py]",
    "tests/examples/test_examples.py::test_example_runs[allegro_grasp.py]",
    "tests/examples/test_tutorial.py::test_tutorial_blocks_run",
    "tests/viz/test_tips_and_torsion.py::test_hemicylinder_page_from_the_cli_loads_and_shows_the_tips",
    "tests/docs/test_docs_build.py::test_docs_build_strict",
)


def pytest_collection_modifyitems(config, items):
    import pytest

    for item in items:
        node = item.nodeid
        if any(
            node == s or node.split("[")[0] == s or (s.endswith("::") and node.startswith(s))
            for s in SLOW_TESTS
        ):
            item.add_marker(pytest.mark.slow)


def pytest_runtest_logreport(report):
    if report.when == "call" and report.passed:
        _PASSED["n"] += 1


def pytest_sessionfinish(session, exitstatus):
    # A run in which no test passed (nothing collected, all skipped or deselected) is a failure.
    if exitstatus == 0 and _PASSED["n"] == 0:
        session.exitstatus = 5
