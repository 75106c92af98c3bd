"""Small modules and short functions: no module of lcom/ over 500 lines, no function of lcom/ or plugins/
over 120 (a function's lines run from its ``def`` to its last line, nested functions inside it)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 120


def sources(*folders: str) -> list[Path]:
    return sorted(p for f in folders for p in (ROOT / f).rglob("*.py") if "__pycache__" not in p.parts)


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """``(qualified name, lines)`` of each function in ``source`` longer than ``limit`` lines."""
    out = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    n = child.end_lineno - child.lineno + 1
                    if n > limit:
                        out.append((name, n))
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return out


def test_no_module_of_the_core_exceeds_500_lines():
    files = sources("lcom")
    assert len(files) > 40
    long = {str(p.relative_to(ROOT)): n for p in files if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert long == {}


def test_no_function_of_the_core_or_the_plugins_exceeds_120_lines():
    found = {f"{p.relative_to(ROOT)}:{name}": n for p in sources("lcom", "plugins")
             for name, n in long_functions(p.read_text())}
    assert found == {}


def test_the_length_check_counts_a_function_from_def_to_its_last_line():
    body = "".join(f"        x{i} = {i}\n" for i in range(4))
    src = f"class A:\n    def f(self):\n{body}        return 1\n\n\ndef g():\n    pass\n"
    assert long_functions(src, limit=6) == [] and long_functions(src, limit=5) == [("A.f", 6)]  # def, 4 lines, return
    nested = "def outer():\n    def inner():\n        a = 1\n        b = 2\n        return a + b\n    return inner\n"
    assert long_functions(nested, limit=4) == [("outer", 6)]
