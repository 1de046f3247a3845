"""The source tree's shape: no import cycle between its units, no module over 500 lines and no
function over 80."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

SOURCE = Path(__file__).resolve().parents[1] / "slicer"
PACKAGE = "tpslice"
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80


def _modules() -> dict[str, Path]:
    """Dotted module name → file, for every module under the source folder."""
    found = {}
    for path in sorted(SOURCE.rglob("*.py")):
        parts = list(path.relative_to(SOURCE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join([PACKAGE, *parts])] = path
    return found


def _unit(module: str) -> str:
    """The top-level unit of a dotted module name: its subpackage or top-level module
    (``tpslice`` itself for the package's ``__init__``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else PACKAGE


def _imported(module: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Every ``tpslice`` module that ``module`` imports (absolute or relative, at any depth
    of the file, ``from X import name`` counting as X.name when that is a module)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    targets = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            targets.add(source)
            targets |= {f"{source}.{alias.name}" for alias in node.names
                        if f"{source}.{alias.name}" in modules}
    return {t for t in targets if t == PACKAGE or t.startswith(PACKAGE + ".")}


def unit_graph() -> nx.DiGraph:
    """Units as nodes; an edge a → b when a module of a imports one of b."""
    modules = _modules()
    graph = nx.DiGraph()
    for module, path in modules.items():
        graph.add_node(_unit(module))
        for target in _imported(module, path, modules):
            if _unit(target) != _unit(module):
                graph.add_edge(_unit(module), _unit(target))
    return graph


def test_the_units_import_each_other_without_a_cycle() -> None:
    graph = unit_graph()
    assert {"electrical", "gcode", "pipeline", "cli"} <= set(graph)
    cycles = sorted(" → ".join([*cycle, cycle[0]]) for cycle in nx.simple_cycles(graph))
    assert not cycles, "import cycles between units: " + "; ".join(cycles[:20])


def test_no_module_is_over_500_lines() -> None:
    long = {str(path.relative_to(SOURCE.parent)): lines for path in _modules().values()
            if (lines := len(path.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def test_no_function_is_over_80_lines() -> None:
    long = []
    for path in _modules().values():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(SOURCE.parent)}:{node.lineno} "
                                f"{node.name} ({lines} lines)")
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: " + ", ".join(sorted(long))
