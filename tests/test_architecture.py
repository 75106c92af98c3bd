"""Dependencies point one way: the core's layers (docs/architecture.md), no built-in plugin in the core, no cycle.

Read from the source with ``ast`` (no module is imported), so a test fails the day someone adds
``from lcom_plugins ...`` to the core or an import that closes a loop — also one inside a function.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"lcom": ROOT / "lcom", "lcom_plugins": ROOT / "plugins"}


def module_name(path: Path) -> str:
    for pkg, folder in PACKAGES.items():
        if folder in path.parents:
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            return ".".join([pkg, *parts])
    raise ValueError(path)


def imports_of(path: Path) -> set[str]:
    """Every module of our two packages that ``path`` imports, anywhere in the file (absolute and relative)."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            names = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out |= {n for n in names if n.split(".")[0] in PACKAGES}
    return out


def graph() -> dict[str, set[str]]:
    files = [p for folder in PACKAGES.values() for p in folder.rglob("*.py") if "__pycache__" not in p.parts]
    mods = {module_name(p): p for p in files}
    g = {}
    for m, p in mods.items():
        # an import of a.b.c names the module a.b.c if it exists, else its package a.b (``from a.b import c``)
        g[m] = {n if n in mods else n.rpartition(".")[0] for n in imports_of(p)} & set(mods) - {m}
    return g


def test_the_core_imports_no_built_in_plugin():
    offenders = {m: sorted(d for d in deps if d.startswith("lcom_plugins")) for m, deps in graph().items()
                 if m.startswith("lcom.") or m == "lcom"}
    assert not {m: d for m, d in offenders.items() if d}


def _cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``g`` (a module list ending where it starts), or None: depth-first search."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(g.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state and (found := visit(d)):
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(g):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_no_import_cycle_between_modules():
    # a package's __init__ re-exporting its own modules is not a cycle between modules: leave packages out
    g = graph()
    packages = {m for m in g if (PACKAGES[m.split(".")[0]] / Path(*m.split(".")[1:]) / "__init__.py").exists()}
    modules = {m: {d for d in deps if d not in packages} for m, deps in g.items() if m not in packages}
    assert _cycle(modules) is None, _cycle(modules)


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


#: who may import whom inside the core: each layer sees itself and the layers listed (docs/architecture.md).
#: model (the math) < plugin (the contract) < detect (detector support) < run (the application) < tools (CLIs);
#: the public API (lcom.api) gathers names from the layers a plugin may use, never from tools.
LAYERS = {
    "lcom.model": {"lcom.model"},
    "lcom.plugin": {"lcom.model", "lcom.plugin"},
    "lcom.detect": {"lcom.model", "lcom.plugin", "lcom.detect"},
    "lcom.run": {"lcom.model", "lcom.plugin", "lcom.run"},
    "lcom.tools": {"lcom.model", "lcom.plugin", "lcom.detect", "lcom.run", "lcom.tools"},
    "lcom.api": {"lcom.model", "lcom.plugin", "lcom.detect", "lcom.run", "lcom.api"},
}


def layer(module: str) -> str | None:
    return next((name for name in LAYERS if module == name or module.startswith(name + ".")), None)


def layer_violations(g: dict[str, set[str]]) -> dict[str, list[str]]:
    """Each core module's imports of lcom that its layer may not see (``lcom`` itself, the marker, is fine)."""
    out = {}
    for m, deps in g.items():
        if (mine := layer(m)) is None:
            continue
        bad = sorted(d for d in deps if d.startswith("lcom.") and layer(d) not in LAYERS[mine])
        if bad:
            out[m] = bad
    return out


def test_each_layer_imports_only_the_layers_below_it():
    assert layer_violations(graph()) == {}


def test_the_layer_check_sees_an_upward_import():
    g = {"lcom.model.grid": {"lcom.run.app"}, "lcom.run.app": {"lcom.model.grid"}, "lcom.tools.report": {"lcom.run.app"}}
    assert layer_violations(g) == {"lcom.model.grid": ["lcom.run.app"]}


def test_the_top_level_holds_the_sub_packages_and_only_entry_points():
    top = sorted(p.stem for p in (ROOT / "lcom").glob("*.py"))
    assert len(top) <= 15, top
    packages = {p.name for p in (ROOT / "lcom").iterdir() if (p / "__init__.py").exists()}
    assert packages >= {n.split(".")[1] for n in LAYERS} - {"api"}
    # every top-level module other than the package's own and the public API is a ``python -m lcom.<tool>``
    # shim into lcom.tools
    for name in set(top) - {"__init__", "__main__", "api"}:
        assert f'run_module("lcom.tools.{name}"' in (ROOT / "lcom" / f"{name}.py").read_text(), name


def module_names(doc: str) -> list[str]:
    """The paths the module tables of ``doc`` name: every backticked path in a table row's first cell, each
    time it appears (a package's ``__init__.py`` is named by its folder, ``lcom/model/``)."""
    out = []
    for line in doc.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            first = line.split("|")[1]
            out += [n for n in re.findall(r"`([^`]+)`", first) if n.startswith(("lcom/", "plugins/"))]
    return out


def naming_problems(doc: str, files: list[Path]) -> dict[str, list[str]]:
    """Modules the tables leave out, name more than once, or name though they do not exist."""
    names = module_names(doc)
    counts = {n: names.count(n) for n in set(names)}
    rels = [f.relative_to(ROOT).as_posix() for f in files]
    # a package's __init__.py may go by its path or by its folder
    aliases = {rel: {rel, rel.removesuffix("__init__.py")} if rel.endswith("/__init__.py") else {rel} for rel in rels}
    known = set().union(*aliases.values())
    return {
        "unnamed": sorted(rel for rel in rels if not aliases[rel] & counts.keys()),
        "named twice": sorted(rel for rel in rels if sum(counts.get(a, 0) for a in aliases[rel]) > 1),
        "no such module": sorted(n for n in counts if n not in known and not (ROOT / n).is_file()),
    }


def test_docs_architecture_names_every_module_once_the_plugins_included():
    files = [p for folder in PACKAGES.values() for p in folder.rglob("*.py") if "__pycache__" not in p.parts]
    assert len(files) > 100
    problems = naming_problems((ROOT / "docs" / "architecture.md").read_text(), files)
    assert problems == {"unnamed": [], "named twice": [], "no such module": []}


def test_the_naming_check_sees_a_module_left_out_named_twice_or_gone():
    lcom = ROOT / "lcom"
    files = [lcom / "model" / "grid.py", lcom / "model" / "__init__.py", lcom / "run" / "new.py"]
    doc = ("| `lcom/model/grid.py` | M |\n| `lcom/model/` | the package |\n| `lcom/model/grid.py`, `lcom/old.py` | again |"
           "\nlcom/run/new.py is mentioned outside a table: not a name")
    assert naming_problems(doc, files) == {"unnamed": ["lcom/run/new.py"], "named twice": ["lcom/model/grid.py"],
                                           "no such module": ["lcom/old.py"]}


def function_imports(source: str) -> list[str]:
    """Each import of lcom inside a function (or lambda) of ``source``, as ``"line: statement"``: what a module
    depends on is read from its top. Relative imports count as lcom's; a ``TYPE_CHECKING`` block is module level."""
    out = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if in_function and isinstance(child, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in child.names] if isinstance(child, ast.Import) else [child.module or ""]
                if getattr(child, "level", 0) or any(n == "lcom" or n.startswith("lcom.") for n in names):
                    out.append(f"{child.lineno}: {ast.unparse(child)}")
            visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

    visit(ast.parse(source), False)
    return out


def test_no_function_in_the_core_imports_an_lcom_module():
    files = sorted(p for p in (ROOT / "lcom").rglob("*.py") if "__pycache__" not in p.parts)
    offenders = {p.relative_to(ROOT).as_posix(): found for p in files if (found := function_imports(p.read_text()))}
    assert offenders == {}


def test_the_import_check_sees_an_import_inside_a_function():
    source = (
        "from typing import TYPE_CHECKING\nimport numpy as np\nfrom lcom.model.grid import Pose\n"
        "if TYPE_CHECKING:\n    from lcom.run.app import run\n"
        "def f():\n    import torch\n    from lcom.run.cli import fail\n    return fail\n"
        "class C:\n    def m(self):\n        def inner():\n            import lcom.model.fan\n        from . import sibling\n"
    )
    assert function_imports(source) == ["8: from lcom.run.cli import fail", "13: import lcom.model.fan",
                                        "14: from . import sibling"]
