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
SHARED = {"errors", "_validation", "_tomlfile", "_version", "plausibility", "resources"}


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
