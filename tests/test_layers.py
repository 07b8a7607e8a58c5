"""The package's layers hold: no module imports from a layer above its own, lazy imports
inside functions included (read from every module's source with ast)."""

from __future__ import annotations

import ast
from pathlib import Path

import sfc_pin

ROOT = Path(sfc_pin.__file__).parent
#: The layers, lowest first: a module may import its own layer's and lower layers' modules
#: (``fuzzy`` and ``model`` sit side by side; so do ``runs`` and ``viz``, and ``campaign``
#: and ``identify``).
LAYERS = ({"errors", "files", "kernels", "outputs", "stops", "_kernels", "values",
           "blas_threads"}, {"fuzzy", "model"},
          {"control"}, {"simulation"}, {"runs", "viz"}, {"campaign", "fork_server", "identify"},
          {"app"})
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _imports(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, sfc_pin subpackage or module) of every import of the package in ``tree``."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            parts = node.module.split(".")
            if parts[0] != "sfc_pin":
                continue
            targets = [parts[1]] if len(parts) > 1 else [a.name for a in node.names]
            found += [(node.lineno, t) for t in targets]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name.split(".")[1]) for a in node.names
                      if a.name.startswith("sfc_pin.")]
    return found


def _violations(root: Path = ROOT) -> list[str]:
    bad = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.name == "__main__.py" or rel == Path("__init__.py"):
            continue  # entry points and the public API sit above every layer
        own = rel.parts[0].removesuffix(".py")
        for line, target in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            if target in RANK and RANK[target] > RANK[own]:
                bad.append(f"{rel}:{line} ({own}) imports {target}")
    return bad


def test_no_module_imports_from_a_higher_layer():
    """Every import of the package points to the module's own layer or a lower one."""
    assert _violations() == []


def test_the_check_sees_an_upward_import(tmp_path):
    """The check itself fails on a lazy upward import (a copy of the package with one
    added inside a function of the control layer)."""
    import shutil

    copy = tmp_path / "sfc_pin"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    laws = copy / "control" / "laws.py"
    laws.write_text(laws.read_text() + "\n\ndef _late():\n    from sfc_pin.app import cli\n")
    assert [v for v in _violations(copy) if "imports app" in v] == [
        f"control/laws.py:{len(laws.read_text().splitlines())} (control) imports app"]
