"""The package's layers import only downwards, no module imports itself back through others, and the core loads
neither torch nor OMPL. Every import counts, those inside functions too."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "fbnt_ompl"
LAYERS = ("core", "field", "descent", "train", "evaluate", "pipeline", "ompl", "bench", "sweep", "cli")
"""Subpackages from the bottom up: a module may import its own layer and those before it."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    """Module -> the names it imports (absolute; every import statement in the file)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
                names.update(f"{node.module}.{a.name}" for a in node.names)
        out[_module_name(path)] = names
    return out


IMPORTS = _imports()


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def _internal(names: set[str]) -> set[str]:
    """The package's modules among ``names`` (``from pkg import name`` counts as the module when it is one)."""
    return {n for n in names if n in IMPORTS}


def test_every_module_is_in_a_layer():
    loose = [m for m in IMPORTS if m != "fbnt_ompl" and _layer(m) is None]
    assert not loose, f"modules outside the layers {LAYERS}: {loose}"


@pytest.mark.parametrize("module", sorted(m for m in IMPORTS if _layer(m) is not None))
def test_imports_go_only_downwards(module):
    up = sorted(n for n in _internal(IMPORTS[module]) if (_layer(n) or 0) > _layer(module))
    assert not up, f"{module} imports a layer above its own: {up}"


def test_no_import_circles():
    graph = {m: _internal(names) - {m} for m, names in IMPORTS.items()}
    graph = {m: {n for n in deps if not m.startswith(n + ".")} for m, deps in graph.items()}  # a package's own init
    state, circles = {}, []

    def visit(m, stack):
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                circles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n, stack + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not circles, f"import circles: {circles}"


@pytest.mark.parametrize("module", sorted(m for m in IMPORTS if _layer(m) == 0))
def test_the_core_loads_neither_torch_nor_ompl(module):
    heavy = sorted(n for n in IMPORTS[module] if n.split(".")[0] in ("torch", "ompl") or n.startswith("fbnt_ompl.ompl"))
    assert not heavy, f"{module} imports {heavy}"
