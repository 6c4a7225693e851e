"""The import graph of the code (read from the source, imports inside functions included): no
circle between modules or between packages, h5py only in pipeline/store, numba only in
dem/kernels.py, and dem never imports pipeline."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted([*(ROOT / "pipeline").rglob("*.py"), *(ROOT / "dem").rglob("*.py")]):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _imported(path: Path) -> set[str]:
    """Every module name an import statement of the file names (top level or not)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _ours(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports; a package and its own modules are one unit
    (an ``__init__`` that re-exports its modules is no circle)."""
    graph = {}
    for module, path in MODULES.items():
        targets = {_ours(n) for n in _imported(path)} - {None, module}
        graph[module] = {t for t in targets if not t.startswith(module + ".") and not module.startswith(t + ".")}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one member (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            members = []
            while True:
                w = stack.pop()
                members.append(w)
                if w == v:
                    break
            if len(members) > 1:
                circles.append(sorted(members))

    for v in graph:
        if v not in index:
            visit(v)
    return circles


def _package(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "pipeline" and len(parts) > 1 else parts[0]


def test_no_module_imports_itself_around_a_circle():
    assert _circles(_graph()) == []


def test_no_package_imports_itself_around_a_circle():
    packages: dict[str, set[str]] = {}
    for module, targets in _graph().items():
        packages.setdefault(_package(module), set()).update(_package(t) for t in targets)
    for name, targets in packages.items():
        targets.discard(name)
    assert _circles(packages) == []


def test_h5py_numba_and_dem_stay_where_they_belong():
    uses = {lib: sorted(m for m, p in MODULES.items() if any(n.split(".")[0] == lib for n in _imported(p)))
            for lib in ("h5py", "numba")}
    assert uses["h5py"] and all(m.startswith("pipeline.store") for m in uses["h5py"]), uses["h5py"]
    assert uses["numba"] == ["dem.kernels"], uses["numba"]
    assert not [m for m in MODULES if m.split(".")[0] == "dem" and any(
        n.split(".")[0] == "pipeline" for n in _imported(MODULES[m]))]


def test_the_graph_is_read_at_all():
    """A graph that found nothing would pass the tests above: the pipeline's known edges exist."""
    graph = _graph()
    assert "pipeline.store.run_file" in graph["pipeline.store.dem"]
    assert "pipeline.calibrations" in graph["pipeline.manifest"]
    assert len(MODULES) > 100
