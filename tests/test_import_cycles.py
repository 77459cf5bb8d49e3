"""No import cycles between cognav's modules, counting imports inside functions and under
``TYPE_CHECKING`` too: a module graph with a cycle means two modules that cannot be
understood (or loaded) one without the other."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "cognav"


def _module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute module a relative ``from ... import`` in ``module`` names."""
    if level == 0:
        return target or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def import_graph(root: Path = SRC, package: str = PACKAGE) -> nx.DiGraph:
    """Module -> module edges for every import statement anywhere in a module's source.

    ``from pkg import name`` points at ``pkg.name`` when that is a module, else at ``pkg``.
    A package's ``__init__`` is a node of its own (importing ``cognav.x.y`` runs
    ``cognav.x``'s ``__init__`` first, but that is not an edge of the importing module)."""
    files = {_module_name(p, root): p for p in root.joinpath(package).rglob("*.py")}
    graph = nx.DiGraph()
    graph.add_nodes_from(files)
    for name, path in files.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, is_package, node.level, node.module)
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in files else base)
            for target in targets:
                if target in files and target != name and not target.startswith(name + "."):
                    graph.add_edge(name, target)  # (a package re-exporting its own modules
    return graph  # is not an edge: importing the module runs the package first anyway)


def test_the_graph_sees_the_package() -> None:
    graph = import_graph()
    assert "cognav.cli" in graph
    assert graph.has_edge("cognav.cli", "cognav.core.errors")  # a top-level import
    assert graph.number_of_edges() > 100


def cycles(graph: nx.DiGraph) -> list[list[str]]:
    return sorted(nx.simple_cycles(graph), key=len)


def test_no_import_cycles() -> None:
    found = cycles(import_graph())
    shown = ["  " + " -> ".join([*c, c[0]]) for c in found[:10]]
    assert not found, f"{len(found)} import cycle(s), e.g.:\n" + "\n".join(shown)


def test_a_cycle_inside_functions_is_found(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from pkg.sub.b import g\n")
    (pkg / "a.py").write_text("def f():\n    from .sub import b\n    return b\n")
    (pkg / "sub" / "b.py").write_text("def g():\n    from ..a import f\n    return f\n")
    graph = import_graph(tmp_path, "pkg")
    assert graph.has_edge("pkg.a", "pkg.sub.b") and graph.has_edge("pkg.sub.b", "pkg.a")
    assert not graph.has_edge("pkg.sub", "pkg.sub.b")  # a package's own re-export
    assert cycles(graph) == [["pkg.a", "pkg.sub.b"]] or cycles(graph) == [["pkg.sub.b", "pkg.a"]]
