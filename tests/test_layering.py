"""The package's layering, read from the import graph of every module under ``qpsoft/``.

    base (errors, params, compiled) ← lie ← interface ← robots ← solvers ← control ← experiments ← cli

``sim`` sits beside ``solvers`` and ``control``: it uses lie, robots and the base modules
(interface, errors, params, compiled), never solvers, control or experiments. A layer may import
its own modules and any layer below it. Every import counts, including those inside functions.
"""

from __future__ import annotations

import ast
import importlib
from dataclasses import dataclass
from pathlib import Path

import pytest

import qpsoft

PACKAGE_DIR = Path(qpsoft.__file__).resolve().parent
BASE = frozenset({"errors", "params", "compiled", "lie", "interface"})

# what each layer may import besides itself (a top-level name: subpackage or module of qpsoft)
ALLOWED: dict[str, frozenset[str]] = {
    "errors": frozenset(),
    "params": frozenset({"errors"}),
    "compiled": frozenset({"errors"}),
    "lie": frozenset({"errors"}),
    "interface": frozenset({"errors", "params", "compiled", "lie"}),
    "robots": BASE,
    "solvers": BASE | {"robots"},
    "sim": BASE | {"robots"},
    "control": BASE | {"robots", "solvers"},
    "experiments": BASE | {"robots", "solvers", "control", "sim"},
    "viz": BASE | {"robots", "solvers", "control", "sim", "experiments"},
    "cli": BASE | {"robots", "solvers", "control", "sim", "experiments", "viz"},
    "__main__": frozenset({"cli"}),
    "__init__": BASE | {"robots", "solvers", "control", "sim", "experiments", "viz", "cli"},
}

@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    imported: str  # dotted module name inside qpsoft
    line: int

    @property
    def where(self) -> str:
        return f"{self.importer} (line {self.line}) imports {self.imported}"


def _module_name(path: Path) -> str:
    parts = ("qpsoft", *path.relative_to(PACKAGE_DIR).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE_DIR.rglob("*.py"))}


def _resolve(importer: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` names, relative levels resolved against ``importer``."""
    if node.level == 0:
        return node.module or ""
    base = importer.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(name: str, path: Path) -> list[Import]:
    """Every import of a qpsoft module in the module ``name`` (``from x import submodule`` included)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = _resolve(name, path.name == "__init__.py", node)
            # `from . import delta` names the submodule; `from .delta import Delta` names the module
            targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in MODULES else module
                       for a in node.names]
        else:
            continue
        out += [Import(name, t, node.lineno) for t in dict.fromkeys(targets)
                if t == "qpsoft" or t.startswith("qpsoft.")]
    return out


def layer(module: str) -> str:
    """The layer of a qpsoft module: its top-level name under the package (``__init__`` for the package)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def forbidden(imp: Import) -> bool:
    """True when ``imp`` goes against the rules (an import inside one layer is always allowed)."""
    own, target = layer(imp.importer), layer(imp.imported)
    assert own in ALLOWED, f"{imp.importer}: a new top-level module or subpackage; give it a layer in ALLOWED"
    return target != own and target not in ALLOWED[own]


def violations() -> list[Import]:
    return [imp for name, path in MODULES.items() for imp in imports_of(name, path) if forbidden(imp)]


def test_the_import_graph_was_read() -> None:
    graph = {name: imports_of(name, path) for name, path in MODULES.items()}
    assert {"qpsoft", "qpsoft.lie", "qpsoft.robots", "qpsoft.robots.hpn", "qpsoft.cli"} <= set(graph)
    unresolved = [imp.where for imps in graph.values() for imp in imps if imp.imported not in MODULES]
    assert not unresolved, f"imports that resolved to no module: {unresolved}"
    assert sum(map(len, graph.values())) > 100


def test_layers_import_only_downwards() -> None:
    found = list(violations())
    message = "\n".join(
        f"  {imp.where}: layer '{layer(imp.importer)}' may import only "
        f"{sorted(ALLOWED[layer(imp.importer)])} and itself" for imp in found)
    assert not found, "imports against the layering:\n" + message


def test_relative_imports_resolve_and_an_upward_one_is_caught_with_its_line(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("from .. import lie\nfrom . import delta\nfrom ..params import tag\n\n\n"
                     "def late():\n    from ..control import controller\n", encoding="utf-8")
    found = imports_of("qpsoft.robots.probe", probe)
    assert [(imp.imported, imp.line) for imp in found] == [
        ("qpsoft.lie", 1), ("qpsoft.robots.delta", 2), ("qpsoft.params", 3), ("qpsoft.control.controller", 7)]
    assert [forbidden(imp) for imp in found] == [False, False, False, True]
    assert found[-1].where == "qpsoft.robots.probe (line 7) imports qpsoft.control.controller"
    package_init = tmp_path / "__init__.py"
    package_init.write_text("from .hpn import HPNArm\nfrom ..solvers import qp\n", encoding="utf-8")
    assert [imp.imported for imp in imports_of("qpsoft.robots", package_init)] == [
        "qpsoft.robots.hpn", "qpsoft.solvers.qp"]


@pytest.mark.parametrize("package", ["qpsoft", "qpsoft.robots"])
def test_every_exported_name_resolves(package: str) -> None:
    module = importlib.import_module(package)
    assert module.__doc__ and module.__all__
    missing = [name for name in module.__all__ if not hasattr(module, name)]
    assert not missing, f"{package}.__all__ names what it does not export: {missing}"
