"""No import cycles between the modules of grasp/ (imports inside functions included).

A module imports only from its own layer or below (docs/architecture.md): then every module
can be read, imported and tested without the ones above it. The scan parses every file
with ``ast`` and follows ``import grasp.x`` / ``from grasp.x import y`` / relative imports
to the module they name (``y`` when it is a submodule, else the package ``x``); a package's
``__init__`` importing its own submodules is an edge like any other.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "grasp"

#: Cycles known and not yet removed, each as its sorted modules, with the reason. Empty
#: when there are none; a cycle not listed here fails the test, and so does a listed one
#: that is gone (remove it from the list).
KNOWN_CYCLES: dict[tuple[str, ...], str] = {
    ("grasp.geometry.mesh", "grasp.geometry.objects"): (
        "object_from_dict parses shape = 'mesh' with mesh.MeshObject, a GraspObject of "
        "objects.py; to go: the file parser above both (it is public in grasp.geometry)"
    ),
    ("grasp.sim.fidelity", "grasp.sim.fidelity_mujoco"): (
        "run_fidelity('mujoco') calls the MuJoCo press, which reuses fidelity.py's records "
        "and loads; to go: the shared records in a module below both"
    ),
}


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module → the modules of the package at ``root`` it imports (anywhere in the file)."""
    top = root.name
    files = {_module_name(p, root): p for p in sorted(root.rglob("*.py"))}

    def owner(name: str) -> str | None:
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for mod, path in files.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        out = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                out |= {owner(a.name) for a in node.names if a.name.split(".")[0] == top}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    full = ".".join(base + ([node.module] if node.module else []))
                else:
                    full = node.module or ""
                if full.split(".")[0] != top:
                    continue
                for a in node.names:
                    sub = f"{full}.{a.name}"
                    out.add(sub if sub in files else owner(full))
        graph[mod] = out - {mod, None}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected components of more than one module, each sorted (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(tuple(sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def _describe(graph: dict[str, set[str]], cycle: tuple[str, ...]) -> str:
    members = set(cycle)
    return "; ".join(f"{m} -> {sorted(graph[m] & members)}" for m in cycle)


def test_grasp_has_no_import_cycles():
    graph = import_graph()
    found = cycles(graph)
    new = [c for c in found if c not in KNOWN_CYCLES]
    gone = [c for c in KNOWN_CYCLES if c not in found]
    assert not new, "import cycles: " + " | ".join(_describe(graph, c) for c in new)
    assert not gone, f"cycles listed in KNOWN_CYCLES but gone (remove them): {gone}"


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_scan_sees_a_cycle_through_a_lazy_import(tmp_path):
    root = tmp_path / "grasp"
    _write(
        root,
        {
            "__init__.py": "",
            "a.py": "from grasp.b import g\n",
            "b.py": "def g():\n    from grasp.sub import c\n",
            "sub/__init__.py": "",
            "sub/c.py": "from ..a import x\n",
            "d.py": "import grasp.a\n",
        },
    )
    graph = import_graph(root)
    assert graph["grasp.sub.c"] == {"grasp.a"}
    assert graph["grasp.b"] == {"grasp.sub.c"}
    assert cycles(graph) == [("grasp.a", "grasp.b", "grasp.sub.c")]


def test_the_scan_sees_a_package_init_in_a_cycle(tmp_path):
    root = tmp_path / "grasp"
    _write(
        root,
        {
            "__init__.py": "",
            "p/__init__.py": "from grasp.p.m import f\n",
            "p/m.py": "def f():\n    from grasp.p import g\n",
            "q.py": "from grasp.p import m\n",
        },
    )
    graph = import_graph(root)
    assert graph["grasp.q"] == {"grasp.p.m"}
    assert cycles(graph) == [("grasp.p", "grasp.p.m")]
