"""The direction of imports, read from the source (every import, lazy ones inside functions included):
no module imports itself back through others, and each package imports only the packages below it
(docs/architecture.md)."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("app", "web_tablet", "learner", "robot", "bench", "recording")
# what each package must not import: the learner is domain independent (the paper's claim), the game and
# the robot do not know each other, the recording and the bench know nothing of the workstation (the
# recording's speed section reports through the bench's `Measurement`; the bench never imports it)
FORBIDDEN = {
    "learner": {"web_tablet", "robot", "app", "bench", "recording"},
    "web_tablet": {"robot", "app", "bench", "recording"},
    "robot": {"web_tablet", "app", "bench", "recording"},
    "recording": {"app", "web_tablet"},
    "bench": {"app", "recording"},
}


def module_files(root: Path, packages=PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every .py of the packages (a package is its __init__)."""
    mods = {}
    for pkg in packages:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = f.relative_to(root).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return mods


def imported(name: str, path: Path) -> set[str]:
    """Every dotted name `path` imports, relative imports resolved, `from a import b` as a and a.b."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return out


def import_graph(root: Path, packages=PACKAGES) -> dict[str, set[str]]:
    mods = module_files(root, packages)
    return {m: {x for x in imported(m, f) if x in mods and x != m} for m, f in mods.items()}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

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
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_circle_finder_names_a_circle(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import x\n")
    (pkg / "b.py").write_text("def f():\n    from . import c\n")
    (pkg / "c.py").write_text("import pkg.a\n")
    (pkg / "d.py").write_text("from pkg import a\n")
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.b"] == {"pkg", "pkg.c"} and graph["pkg.d"] == {"pkg", "pkg.a"}
    assert circles(graph) == [["pkg.a", "pkg.b", "pkg.c"]]


def test_no_import_circles():
    found = circles(import_graph(ROOT))
    assert not found, "import circles: " + "; ".join(" <-> ".join(c) for c in found)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_a_package_imports_nothing_above_it(package):
    mods = module_files(ROOT, (package,))
    wrong = sorted(f"{m} imports {x}" for m, f in mods.items() for x in imported(m, f)
                   if x.split(".")[0] in FORBIDDEN[package])
    assert not wrong, "; ".join(wrong)


def test_the_architecture_doc_names_real_modules():
    import importlib
    import re

    text = (ROOT / "docs" / "architecture.md").read_text()
    named = set(re.findall(r"`((?:%s)(?:\.\w+)+)" % "|".join(PACKAGES), text))
    mods = module_files(ROOT)
    missing = []
    for name in sorted(named):
        parts = name.split(".")
        n = max((i for i in range(1, len(parts) + 1) if ".".join(parts[:i]) in mods), default=0)
        obj = importlib.import_module(".".join(parts[:n])) if n > 1 else None
        for attr in parts[n:] if obj is not None else ():
            obj = getattr(obj, attr, None)
        if obj is None:
            missing.append(name)
    assert len(named) > 20 and not missing, f"docs/architecture.md names what is not there: {missing}"
