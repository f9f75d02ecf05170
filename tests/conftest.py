"""Shared test setup: headless plotting, and a run that passes nothing fails."""

import os

import matplotlib
import scipy.linalg  # noqa: F401
import scipy.optimize  # noqa: F401

# scipy's own OpenBLAS loaded here, before a test imports grasp.cli, whose default of one
# BLAS thread (set for the command line's small least squares) would otherwise reach it:
# the suite runs the libraries as a Python user has them (SLSQP's path in the independent
# checker differs with one thread: tests/reliability/test_reliability_release.py).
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
    "tests/docs/test_docs_build.py::",
    "tests/test_packaging.py::",
    "tests/paper/test_margin_figure.py::",
    "tests/examples/test_examples.py::test_example_runs[refine_grasp.py]",
    "tests/examples/test_examples.py::test_example_runs[planner_loop.py]",
    "tests/viz/test_tips_and_torsion.py::test_tip_views_are_rigid_and_centred_on_the_hands_tips",
    "tests/viz/test_html.py::test_screenshot_shows_the_scene",
    "tests/viz/test_html.py::test_screenshot_of_an_empty_scene_has_no_arrows_but_the_object",
    "tests/cli/test_schema_cli.py::test_every_solve_json_validates[allegro-cylinder-hemicylinder]",
    "tests/grasping/test_bundled_problems.py::test_every_bundled_problem_gives_a_checked_answer[allegro-cylinder-hemicylinder]",
    "tests/grasping/test_bundled_problems.py::test_allegro_hemicylinder_contacts_are_line_contacts_on_the_side",
    "tests/design/test_sweep.py::test_process_pool_matches_serial",
    "tests/hands/test_placement.py::test_unreachable_object_raises_kinematics_error",
    "tests/cli/test_startup.py::test_public_name_loads_on_first_use",
    "tests/design/test_guards.py::test_ctrl_c_keeps_the_rows_computed",
    "tests/examples/test_examples.py::test_example_runs[synthesize_grasps.py]",
    "tests/cli/test_synthesize_cli.py::test_writes_problem_files_summary_and_gallery_that_grasp_solve_reproduces",
    "tests/cli/test_synthesize_cli.py::test_a_rerun_resumes_and_an_interrupted_run_redoes_only_the_missing_chunk",
    "tests/cli/test_synthesize_cli.py::test_objects_folder_runs_on_dask_one_resumable_folder_each",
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
