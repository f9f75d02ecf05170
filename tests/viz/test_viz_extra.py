"""meshcat is the optional `grasp[viz]` extra: without it, --view says what to install."""

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).parents[2]

BLOCK_MESHCAT = textwrap.dedent(
    """
    import sys

    class _NoMeshcat:  # behave as if meshcat were not installed
        def find_spec(self, name, path=None, target=None):
            if name == "meshcat" or name.startswith("meshcat."):
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None

    sys.meta_path.insert(0, _NoMeshcat())
    """
)


def test_write_html_without_meshcat_names_the_extra(tmp_path):
    out = tmp_path / "v.html"
    code = BLOCK_MESHCAT + textwrap.dedent(
        f"""
        from grasp.errors import MissingDependencyError
        from grasp.viz.demo import demo_scenes
        from grasp.viz.html import write_html
        scene = next(iter(demo_scenes().values()))
        try:
            write_html(scene, {str(out)!r})
        except MissingDependencyError as exn:
            print(exn.extra, exn.name, isinstance(exn, ImportError))
            print(exn)
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    lines = proc.stdout.splitlines()
    assert lines[0] == "viz meshcat True"
    assert "pip install 'grasp[viz]'" in lines[1]
    assert not out.exists()


def test_solve_view_without_meshcat_exits_2_with_the_fix(tmp_path):
    out = tmp_path / "v.html"
    problem = ROOT / "problems" / "pinch-weight-point.toml"
    code = BLOCK_MESHCAT + textwrap.dedent(
        f"""
        from grasp.cli import main
        raise SystemExit(main(["solve", {str(problem)!r}, "--view", {str(out)!r}, "--json"]))
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'grasp[viz]'" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_core_dependencies_leave_meshcat_out():
    from grasp._tomlfile import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(d.startswith("meshcat") for d in project["dependencies"])
    assert any(d.startswith("meshcat") for d in project["optional-dependencies"]["viz"])
    assert "viz" in project["optional-dependencies"]["test"][0]
