"""The package layers run one way (docs/architecture.md), and each package's __all__ imports."""

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "grasp"

#: Which grasp packages each package may import (lazy imports inside functions included).
ALLOWED = {
    "geometry": set(),
    "contact": {"geometry"},
    "hands": {"contact", "geometry"},
    "grasping": {"contact", "geometry", "hands"},
    "solvers": {"contact", "geometry", "grasping", "hands"},
    "quality": {"contact", "geometry", "grasping", "solvers"},
}
#: Modules at the top of grasp/ that every layer may use (they import only grasp.errors).
SHARED = {
    "errors",
    "_validation",
    "_tomlfile",
    "_version",
    "_parallel",
    "plausibility",
    "resources",
}


def _grasp_imports(path: Path) -> set[str]:
    """The grasp packages/modules (second name of ``grasp.X...``) a file imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if node.module == "grasp":
                names = [f"grasp.{a.name}" for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "grasp" and len(parts) > 1:
                out.add(parts[1])
    return out


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_lower_layers(package):
    bad = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        used = _grasp_imports(path) - SHARED - {package}
        extra = used - ALLOWED[package]
        if extra:
            bad[str(path.relative_to(ROOT))] = sorted(extra)
    assert not bad, f"imports against the layer order: {bad}"


def test_the_scan_sees_an_upward_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from grasp.grasping.problem import GraspProblem\n")
    assert _grasp_imports(f) == {"grasping"}


@pytest.mark.parametrize("package", ["contact", "geometry", "grasping", "hands", "quality"])
def test_package_all_is_sorted_and_imports(package):
    mod = importlib.import_module(f"grasp.{package}")
    names = mod.__all__
    assert names == sorted(names) and len(set(names)) == len(names)
    for name in names:
        assert getattr(mod, name) is not None, name


# --- grasp/quality has no loop of its own for restricted programs (issue 15) ------------

QUALITY = ROOT / "quality"
#: The one file of grasp/quality allowed to build each kind of program: the Clarabel
#: disturbance program (exact SOCP of convex models, outer relaxation) and the cvxpy
#: force-closure SOCP. The restricted programs are the sequential method's.
PROGRAM_FILES = {"ClarabelProgram": "program.py", "cvxpy": "closure.py", "clarabel": None}
#: Names of the sequential method's machinery a quality measure must not use directly: it
#: runs the method (SequentialMethod.refine) instead of a copy of its loop and constants.
SEQUENTIAL_INTERNALS = {
    "restriction_spec",
    "frozen_guess_spec",
    "Restrictions",
    "ANDERSON_MEMORY",
    "POINT_MODE_FRACTION",
    "POINT_MODE_RELATIVE",
    "SEQUENTIAL_SETTINGS",
    "SHRINK_FACTOR",
    "SOLVER_FLOOR",
    "START_SETTINGS",
    "TRIAL_POINT_RELATIVE",
}


def _program_uses(tree: ast.AST) -> set[str]:
    """Which of PROGRAM_FILES' keys a module imports or names."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names} & set(PROGRAM_FILES)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out |= {node.module.split(".")[0]} & set(PROGRAM_FILES)
            out |= {a.name for a in node.names} & set(PROGRAM_FILES)
        elif isinstance(node, ast.Name | ast.Attribute):
            name = node.id if isinstance(node, ast.Name) else node.attr
            if name == "ClarabelProgram":
                out.add(name)
    return out


def _sequential_internals(tree: ast.AST) -> set[str]:
    """SEQUENTIAL_INTERNALS a module imports or names."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            out |= {a.name for a in node.names} & SEQUENTIAL_INTERNALS
        elif isinstance(node, ast.Name):
            out |= {node.id} & SEQUENTIAL_INTERNALS
        elif isinstance(node, ast.Attribute):
            out |= {node.attr} & SEQUENTIAL_INTERNALS
    return out


def _solves_in_loops(tree: ast.AST) -> list[int]:
    """Lines of ``.solve(...)`` calls inside a ``for`` / ``while`` loop or a comprehension."""
    lines = []
    loops = (ast.For, ast.AsyncFor, ast.While, ast.ListComp, ast.GeneratorExp, ast.SetComp)
    for loop in ast.walk(tree):
        if isinstance(loop, loops):
            for node in ast.walk(loop):
                if (
                    isinstance(node, ast.Call)
                    and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "solve"
                ):
                    lines.append(node.lineno)
    return sorted(set(lines))


def test_quality_builds_each_kind_of_program_in_one_named_file():
    bad = {}
    for path in sorted(QUALITY.rglob("*.py")):
        for used in _program_uses(ast.parse(path.read_text())):
            if PROGRAM_FILES[used] != path.name:
                bad.setdefault(path.name, []).append(used)
    assert not bad, f"programs built outside their file in grasp/quality: {bad}"


def test_quality_has_no_restricted_loop_of_its_own():
    bad = {}
    for path in sorted(QUALITY.rglob("*.py")):
        tree = ast.parse(path.read_text())
        internals = _sequential_internals(tree)
        loops = _solves_in_loops(tree)
        if internals or loops:
            bad[path.name] = {"sequential internals": sorted(internals), "solve in loop": loops}
    assert not bad, (
        "grasp/quality must run the sequential method (SequentialMethod.refine), not a "
        f"loop or constants of its own: {bad}"
    )


def test_the_quality_scans_see_a_loop_and_a_program(tmp_path):
    src = (
        "from grasp.solvers.sequential import restriction_spec, TRIAL_POINT_RELATIVE\n"
        "from grasp.solvers.clarabel import ClarabelProgram\n"
        "import cvxpy as cp\n"
        "def f(prog, W):\n"
        "    while True:\n"
        "        prog.set_specs([restriction_spec(m, w, 0.0) for m, w in W])\n"
        "        raw = prog.solve()\n"
    )
    tree = ast.parse(src)
    assert _program_uses(tree) == {"ClarabelProgram", "cvxpy"}
    assert _sequential_internals(tree) == {"restriction_spec", "TRIAL_POINT_RELATIVE"}
    assert _solves_in_loops(tree) == [7]
    assert _solves_in_loops(ast.parse("def g(p):\n    return p.solve()\n")) == []


# --- no function in grasp/ over 150 lines (issue 15) -------------------------------------

MAX_FUNCTION_LINES = 150


def _long_functions(tree: ast.AST, limit: int) -> dict[str, int]:
    """``{name: lines}`` of the functions (methods, nested ones) longer than ``limit``."""
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            lines = node.end_lineno - node.lineno + 1
            if lines > limit:
                out[node.name] = lines
    return out


def test_no_function_in_grasp_is_over_150_lines():
    bad = {}
    for path in sorted(ROOT.rglob("*.py")):
        for name, lines in _long_functions(ast.parse(path.read_text()), MAX_FUNCTION_LINES).items():
            bad[f"{path.relative_to(ROOT)}::{name}"] = lines
    assert not bad, f"functions over {MAX_FUNCTION_LINES} lines: {bad}"


def test_the_length_scan_sees_a_long_function():
    src = "def f():\n" + "    x = 1\n" * 150 + "\ndef g():\n    pass\n"
    assert _long_functions(ast.parse(src), MAX_FUNCTION_LINES) == {"f": 151}


# --- no file in grasp/solvers/ over 600 lines (issue 24) ----------------------------------

MAX_SOLVERS_FILE_LINES = 600


def _long_files(root: Path, limit: int) -> dict[str, int]:
    """``{path: lines}`` of the ``.py`` files under ``root`` longer than ``limit`` lines."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        lines = len(path.read_text().splitlines())
        if lines > limit:
            out[str(path.relative_to(root))] = lines
    return out


def test_no_solvers_file_is_over_600_lines():
    bad = _long_files(ROOT / "solvers", MAX_SOLVERS_FILE_LINES)
    assert not bad, f"grasp/solvers files over {MAX_SOLVERS_FILE_LINES} lines: {bad}"


def test_the_file_scan_sees_a_long_file(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n" * 601)
    (tmp_path / "b.py").write_text("x = 1\n" * 600)
    assert _long_files(tmp_path, MAX_SOLVERS_FILE_LINES) == {"a.py": 601}
