"""lcom.api is the whole contract a plugin sees: the built-in plugins, the example plugin and the plugin
guide import from it alone, every name it exports is documented, and the hook specs match the hooks."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import pytest

import lcom.api as api
from lcom.plugin import hookspecs
from lcom.plugin.host import Registry, _registrar

ROOT = Path(__file__).resolve().parents[2]
PLUGIN_SOURCES = [ROOT / "plugins", ROOT / "examples"]


def core_imports(source: str, filename: str = "<src>") -> list[tuple[int, str, str]]:
    """``(line, module, name)`` for each import of lcom's core in ``source`` that is not a public API
    name: any module of lcom other than ``lcom.api``, or a name ``lcom.api`` does not export."""
    bad = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "lcom" or a.name.startswith("lcom."):
                    bad.append((node.lineno, a.name, "*"))
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            mod = node.module
            if mod != "lcom" and not mod.startswith("lcom."):
                continue
            for a in node.names:
                if mod != "lcom.api" or a.name not in api.__all__:
                    bad.append((node.lineno, mod, a.name))
    return bad


def python_files() -> list[Path]:
    return sorted(p for folder in PLUGIN_SOURCES for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def test_built_in_plugins_and_the_example_import_only_the_public_api():
    files = python_files()
    assert len(files) > 60 and any("lcom_example_detector" in str(p) for p in files)
    offenders = {str(p.relative_to(ROOT)): bad for p in files if (bad := core_imports(p.read_text(), str(p)))}
    assert offenders == {}


def test_the_import_check_sees_a_private_module_and_a_name_the_api_lacks():
    src = ("from lcom.api import Detector, GridMap\nfrom lcom.run.app import main\nimport lcom.model.grid\n"
           "from lcom.api import _private\nfrom lcom import api\nfrom lcom_plugins.shared import x\n")
    assert core_imports(src) == [(2, "lcom.run.app", "main"), (3, "lcom.model.grid", "*"),
                                 (4, "lcom.api", "_private"), (5, "lcom", "api")]


def _guide_code() -> str:
    text = (ROOT / "docs" / "plugin_guide.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    return "\n".join(blocks)


def test_the_plugin_guide_imports_only_the_public_api():
    lines = [ln.strip() for ln in _guide_code().splitlines() if re.match(r"\s*(from|import) lcom\b", ln)]
    assert lines, "the guide shows its imports"
    bad = [ln for ln in lines for _, mod, name in core_imports(ln)]
    assert bad == []


def test_every_api_name_exists_and_is_documented_in_the_module_docstring():
    assert len(api.__all__) == len(set(api.__all__))
    for name in api.__all__:
        assert hasattr(api, name), name
        assert f"``{name}``" in api.__doc__, f"lcom.api's docstring does not state the contract of {name}"


def test_every_api_class_and_function_carries_its_own_docstring():
    missing = []
    for name in api.__all__:
        obj = getattr(api, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else obj.__doc__
            # a dataclass without a docstring gets a generated signature line, not a contract
            if not doc or doc.startswith(f"{obj.__name__}("):
                missing.append(name)
    assert missing == []


def test_nothing_outside_all_is_public_in_the_api_module():
    public = {n for n, v in vars(api).items() if not n.startswith("_") and not inspect.ismodule(v)}
    assert public - {"annotations"} == set(api.__all__)


def _params(fn) -> list[tuple[str, object]]:
    return [(p.name, p.default) for p in inspect.signature(fn).parameters.values() if p.name != "self"]


def test_the_register_callback_has_the_signature_the_hook_spec_states():
    callback = _registrar(Registry("detector"), source="test")
    assert _params(callback) == _params(hookspecs.Register.__call__)
    # and the docstring's one-line signature is that signature
    doc_sig = re.search(r"``register\((.*?)\)``", hookspecs.Register.__doc__).group(1)
    assert [p.split("=")[0] for p in doc_sig.split(", ")] == [n for n, _ in _params(callback)]


def test_every_keyword_of_the_callback_reaches_the_registry():
    reg = Registry("detector")
    cfg, train = {"calibration": {}}, {"epochs": 1}
    _registrar(reg, "src")("mine", dict, "a detector", config=cfg, train_config=train)
    r = reg.get("mine")
    assert (r.factory, r.description, r.config, r.train_config, r.source) == (dict, "a detector", cfg, train, "src")


@pytest.mark.parametrize("hook", ["lcom_register_detectors", "lcom_register_planners", "lcom_register_environments"])
def test_each_built_in_hook_implementation_takes_what_the_spec_gives(hook):
    from lcom.plugin.host import get_plugin_host

    spec = inspect.signature(getattr(hookspecs, hook))
    impls = get_plugin_host().pm.hook.__dict__[hook].get_hookimpls()
    assert impls
    for impl in impls:
        assert set(inspect.signature(impl.function).parameters) <= set(spec.parameters), impl.plugin_name
