"""The package's layers, read from its own imports.

Every module of ``wbc/`` belongs to a layer; a module may import from its
own layer package and from lower layers only, never from a higher layer
or from a sibling layer of the same rank, and no import cycle exists
among the modules. Imports inside functions count too.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "wbc"

#: Rank of each layer, lowest first. The top-level ``wbc/__init__.py``
#: is the public API and may import everything.
LAYERS = {
    "exceptions": 0,
    "geometry": 1,
    "schema": 1,
    "model": 2,
    "planning": 3,
    "control": 4,
    "simulation": 5,
    "views": 6,
    "paper": 6,
    "app": 7,
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """Absolute name of the module a ``from ... import`` names."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str, path: Path, known: set[str]) -> set[str]:
    """Modules of ``wbc`` that a module imports (anywhere in its body)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    is_package = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, is_package, node)
            # "from pkg import mod" imports pkg.mod when it is a module
            names = [f"{target}.{a.name}" if f"{target}.{a.name}" in known
                     else target for a in node.names]
        else:
            continue
        for name in names:
            if name == "wbc" or name.startswith("wbc."):
                out.add(name)
    out.discard(module)
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {m: imports_of(m, p, known) for m, p in mods.items()}


def test_every_module_has_a_layer():
    unknown = sorted(m for m in _modules() if m != "wbc"
                     and _layer(m) not in LAYERS)
    assert not unknown, (
        f"modules outside the known layers {sorted(LAYERS)}: {unknown}")


def test_no_upward_or_sideways_import():
    bad = []
    for mod, deps in _graph().items():
        if mod == "wbc":
            continue
        here = _layer(mod)
        for dep in deps:
            there = _layer(dep)
            if there is None or there == here:
                if there is None and dep == "wbc":
                    bad.append(f"{mod} -> wbc (the public API, top)")
                continue
            if LAYERS[there] >= LAYERS[here]:
                bad.append(f"{mod} ({here}, rank {LAYERS[here]}) -> {dep} "
                           f"({there}, rank {LAYERS[there]})")
    assert not bad, "imports against the layers:\n" + "\n".join(sorted(bad))


def test_no_import_cycle():
    graph = _graph()
    # Tarjan's strongly connected components
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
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
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_upward_imports_and_cycles(tmp_path):
    """The parser resolves relative imports, lazy imports and packages."""
    pkg = tmp_path / "wbc"
    (pkg / "control").mkdir(parents=True)
    (pkg / "control" / "__init__.py").write_text("")
    (pkg / "control" / "a.py").write_text(
        "def f():\n    from ..app import cli\n")
    (pkg / "control" / "b.py").write_text("from . import a\n")
    known = {"wbc.control", "wbc.control.a", "wbc.control.b", "wbc.app",
             "wbc.app.cli"}
    assert imports_of("wbc.control.a", pkg / "control" / "a.py",
                      known) == {"wbc.app.cli"}
    assert imports_of("wbc.control.b", pkg / "control" / "b.py",
                      known) == {"wbc.control.a"}


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_layer_exists(layer):
    assert (ROOT / f"{layer}.py").is_file() or (ROOT / layer).is_dir()


def test_the_wheel_ships_every_layer_and_the_robots():
    """pyproject's package list is the tree's (a wheel misses nothing)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    pyproject = tomllib.loads((ROOT.parent / "pyproject.toml").read_text())
    setup = pyproject["tool"]["setuptools"]
    tree = {_module_name(p.parent) for p in ROOT.rglob("__init__.py")}
    assert set(setup["packages"]) == tree | {"wbc.robots"}
    assert setup["package-dir"]["wbc.robots"] == "robots"
    shipped = setup["package-data"]["wbc.robots"]
    assert "*.toml" in shipped
