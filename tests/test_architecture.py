"""The package's layers, read from its own imports.

Every module of ``wbc/`` belongs to a layer; a module may import from its
own layer package and from lower layers only, never from a higher layer
or from a sibling layer of the same rank, and no import cycle exists
among the modules. Imports inside functions count too.
"""

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "wbc"

#: Rank of each layer, lowest first. The top-level ``wbc/__init__.py``
#: is the public API and may import everything.
LAYERS = {
    "exceptions": 0,
    "geometry": 1,
    "schema": 1,
    "terrain": 2,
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


# -- names of modules in the prose -------------------------------------

REPO = ROOT.parent
#: A dotted ``wbc.<module>`` name (not inside a longer name).
_DOTTED = re.compile(r"(?<![\w./-])wbc(?:\.\w+)+")
#: ``wbc/a/b.py``, or a layer-relative ``control/tasks.py`` as the docs'
#: module tables write them.
_PATH = re.compile(
    r"(?<![\w./-])((?:wbc/)?(?:" + "|".join(
        sorted(n for n in LAYERS if (ROOT / n).is_dir()))
    + r")/[\w/]+\.py|wbc/\w+\.py)(?!\w)")


def _prose() -> list[tuple[str, str]]:
    """(where, text): every docstring of the repository's Python files,
    the docs and the README."""
    out = []
    for folder in ("wbc", "benchmarks", "scripts", "tests"):
        for path in sorted((REPO / folder).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, (ast.Module, ast.ClassDef,
                                     ast.FunctionDef, ast.AsyncFunctionDef)):
                    doc = ast.get_docstring(node, clean=False)
                    if doc:
                        line = getattr(node, "lineno", 1)
                        out.append((f"{path.relative_to(REPO)}:{line}", doc))
    for path in sorted((REPO / "docs").glob("*.md")) + [REPO / "README.md"]:
        out.append((str(path.relative_to(REPO)), path.read_text()))
    return out


def _missing(dotted: str) -> str:
    """Why a dotted name ``wbc.<module>.<name>`` names nothing, or ``""``.

    The longest prefix that is a module of the tree (``wbc.robots``: the
    shipped descriptions, ``robots/``), then the next name must be one of
    that module's attributes (deeper names, methods and attributes of a
    class, are not checked).
    """
    parts = dotted.split(".")
    if parts[:2] == ["wbc", "robots"]:
        return "" if (REPO / "robots").is_dir() else "no robots/ folder"
    for k in range(len(parts), 0, -1):
        rel = REPO.joinpath(*parts[:k])
        if rel.with_suffix(".py").is_file() or (rel / "__init__.py").is_file():
            break
    if k == len(parts):
        return ""
    module = importlib.import_module(".".join(parts[:k]))
    if not hasattr(module, parts[k]):
        return f"module {module.__name__} has no {parts[k]!r}"
    return ""


def test_every_module_named_in_docstrings_and_docs_exists():
    """Dotted ``wbc.<module>`` names and ``wbc/<module>.py`` paths in
    docstrings, docs/ and the README point at modules (and their
    top-level names) that exist."""
    bad = set()
    for where, text in _prose():
        for name in _DOTTED.findall(text):
            why = _missing(name.rstrip("."))
            if why:
                bad.add(f"{where}: {name}: {why}")
        for path in _PATH.findall(text):
            full = path if path.startswith("wbc/") else f"wbc/{path}"
            if not (REPO / full).is_file():
                bad.add(f"{where}: {path}: no such file")
    assert not bad, "names of missing modules:\n" + "\n".join(sorted(bad))


def test_the_name_checker_sees_missing_modules_and_names():
    assert _missing("wbc.control.walking_controller.WalkingController."
                    "replan") == ""
    assert _missing("wbc.robots") == ""
    assert _missing("wbc.task_space_qp.TaskSpaceQp") == (
        "module wbc has no 'task_space_qp'")
    assert _missing("wbc.paper.PAPER") == "module wbc.paper has no 'PAPER'"
    assert _PATH.findall("see `control/tasks.py` and wbc/geometry.py") == [
        "control/tasks.py", "wbc/geometry.py"]


# -- the module table of docs/architecture.md ---------------------------


def table_modules(text: str) -> tuple[set[str], list[str]]:
    """The modules a module table names, and its malformed rows.

    A row's first cell holds back-quoted paths relative to ``wbc/``
    (``control/tasks.py``), a later name in the same cell taking the
    folder of the one before it (``model/checks.py``, ``soles.py``).
    """
    named: set[str] = set()
    bad = []
    for row in text.splitlines():
        if not row.startswith("| `"):
            continue
        cells = row.split("|")
        items = re.findall(r"`([^`]+)`", cells[1])
        folder = ""
        for item in items:
            if "/" in item:
                folder = item.rsplit("/", 1)[0] + "/"
                named.add(item)
            else:
                named.add(folder + item)
        if not items:
            bad.append(row)
    return named, bad


def _tree_modules() -> set[str]:
    """Every public module of ``wbc/``: each ``.py`` but ``__init__`` and
    private (``_``) files, relative to ``wbc/``."""
    return {p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py")
            if not p.name.startswith("_")}


def test_the_module_table_names_every_module_and_only_modules():
    """docs/architecture.md's "What each module owns" holds a row for
    every module of ``wbc/``, and every module it names exists."""
    text = (REPO / "docs" / "architecture.md").read_text()
    section = text.split("## What each module owns", 1)[1].split("\n## ")[0]
    named, bad = table_modules(section)
    tree = _tree_modules()
    assert not bad, f"rows naming no module: {bad}"
    assert not tree - named, (
        f"modules of wbc/ missing from the table: {sorted(tree - named)}")
    assert not named - tree, (
        f"modules in the table that wbc/ does not have: "
        f"{sorted(named - tree)}")


def test_the_table_reader_sees_grouped_rows_and_packages():
    named, bad = table_modules(
        "| `model/checks.py`, `soles.py` | x |\n"
        "| `app/campaign/spec.py` | files (`spec`) |\n"
        "| `geometry.py` | y |\n| `` | z |")
    assert named == {"model/checks.py", "model/soles.py",
                     "app/campaign/spec.py", "geometry.py"}
    assert bad == ["| `` | z |"]


# -- private attributes ------------------------------------------------


def _foreign_private_writes(tree: ast.AST) -> list[str]:
    """``obj._name = ...`` where ``obj`` is not ``self``/``cls`` and the
    class around it does not declare ``_name`` itself."""
    out = []

    def own(cls: ast.ClassDef) -> set[str]:
        names = set()
        for node in ast.walk(cls):
            if isinstance(node, ast.AnnAssign) and isinstance(
                    node.target, ast.Name):
                names.add(node.target.id)
            targets = node.targets if isinstance(node, ast.Assign) else [
                node.target] if isinstance(node, (ast.AnnAssign,
                                                  ast.AugAssign)) else []
            for t in targets:
                if isinstance(t, ast.Attribute) and isinstance(
                        t.value, ast.Name) and t.value.id == "self":
                    names.add(t.attr)
        return names

    def visit(node: ast.AST, declared: set[str]) -> None:
        if isinstance(node, ast.ClassDef):
            declared = declared | own(node)
        targets: list[ast.AST] = []
        if isinstance(node, ast.Assign):
            targets = list(node.targets)
        elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
            targets = [node.target]
        while targets:
            t = targets.pop()
            if isinstance(t, (ast.Tuple, ast.List)):
                targets.extend(t.elts)
            elif (isinstance(t, ast.Attribute) and t.attr.startswith("_")
                  and not t.attr.startswith("__")
                  and not (isinstance(t.value, ast.Name)
                           and t.value.id in ("self", "cls"))
                  and t.attr not in declared):
                out.append(f"line {t.lineno}: {ast.unparse(t)}")
        for child in ast.iter_child_nodes(node):
            visit(child, declared)

    visit(tree, set())
    return out


def test_no_private_attribute_written_across_classes():
    """A class writes only its own private attributes (a step adapter
    once wrote the controller's polygon cache)."""
    bad = []
    for mod, path in _modules().items():
        tree = ast.parse(path.read_text(), filename=str(path))
        bad += [f"{mod} {w}" for w in _foreign_private_writes(tree)]
    assert not bad, "\n".join(bad)


def test_the_private_write_checker_sees_one():
    tree = ast.parse(
        "class A:\n"
        "    _x: int\n"
        "    @classmethod\n"
        "    def make(cls):\n"
        "        a = cls(); a._x = 1; return a\n"
        "class B:\n"
        "    def poke(self, ctl):\n"
        "        self._y = 1\n"
        "        ctl._polygon = None\n")
    assert _foreign_private_writes(tree) == ["line 9: ctl._polygon"]


# -- the compiled core ----------------------------------------------------


def test_the_core_headers_hold_no_python_and_the_table_names_every_file():
    """``src/core/*.hpp`` include neither pybind11 nor Python (the core is
    a C++ library; ``src/bindings.cpp`` is its one bindings file), and
    docs/architecture.md's "The compiled core" table names every source
    file of ``src/`` (the vendored ``src/third_party`` aside) and only
    those."""
    src = REPO / "src"
    headers = sorted((src / "core").glob("*.hpp"))
    assert headers
    for h in headers:
        includes = re.findall(r"^\s*#\s*include\s*[<\"]([^>\"]+)[>\"]",
                              h.read_text(), flags=re.M)
        assert not [i for i in includes if "pybind11" in i
                    or i.startswith("Python")], (h.name, includes)
        assert "py::" not in h.read_text(), h.name
    files = {p.relative_to(REPO).as_posix() for p in src.rglob("*")
             if p.suffix in (".cpp", ".hpp")
             and "third_party" not in p.parts}
    text = (REPO / "docs" / "architecture.md").read_text()
    section = text.split("## The compiled core", 1)[1].split("\n## ")[0]
    named = set()
    for row in section.splitlines():
        if row.startswith("| `"):
            named.update(re.findall(r"`(src/[^`]+)`", row.split("|")[1]))
    assert named == files, (sorted(files - named), sorted(named - files))
