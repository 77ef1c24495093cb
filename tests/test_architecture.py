"""The layers import downward only: dynamics -> ocp -> studies (docs/architecture.md, section 1).

Every module under ``dynamics/`` and ``ocp/`` is parsed with :mod:`ast` (not imported, so a
module that fails to import is still checked) and every import it makes, at module level or
inside a function, is collected: ``import x``, ``from x import y``, relative imports resolved
against the module's package, and ``importlib.import_module`` / ``__import__`` calls whose
name starts with a literal. ``dynamics`` may import neither ``ocp``, ``studies``,
``benchmarks`` nor ``tests``; ``ocp`` neither ``studies``, ``benchmarks`` nor ``tests``.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

FORBIDDEN = {
    "dynamics": {"ocp", "studies", "benchmarks", "tests"},
    "ocp": {"studies", "benchmarks", "tests"},
}
"""Layer -> the top-level packages its modules must not import (the layers above it)."""

DYNAMIC_IMPORTERS = {"import_module", "__import__"}


def _literal_prefix(node) -> str | None:
    """The literal start of a string argument: ``"a.b"`` -> "a.b", ``f"a.{x}"`` -> "a."."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
        return str(node.values[0].value)
    return None


def imported_modules(source: str, module: str, is_package: bool = False) -> list[str]:
    """Every module name ``source`` (the text of module ``module``) imports, absolute.

    Parameters
    ----------
    source : str
        Python source.
    module : str
        Its dotted name (``ocp.optimize.starts``), against which relative imports resolve.
    is_package : bool
        The source is a package's ``__init__.py`` (``from . import x`` then means ``module.x``).
    """
    package = module.split(".") if is_package else module.split(".")[:-1]
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - (node.level - 1)] if node.level else []
            source_module = base + (node.module.split(".") if node.module else [])
            if source_module:
                names.append(".".join(source_module))
            # ``from .. import studies``: the names may be modules themselves
            names += [".".join(source_module + [a.name]) for a in node.names if a.name != "*"]
        elif isinstance(node, ast.Call) and node.args:
            fn = node.func
            called = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", None)
            if called in DYNAMIC_IMPORTERS:
                prefix = _literal_prefix(node.args[0])
                if prefix:
                    names.append(prefix.rstrip("."))
    return names


def layer_modules(layer: str) -> list[tuple[str, Path]]:
    """``(dotted name, path)`` of every module of the package ``layer``."""
    out = []
    for path in sorted((ROOT / layer).rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((".".join(parts), path))
    return out


def upward_imports(layer: str) -> list[str]:
    """``"module imports name"`` for every import of ``layer`` into a layer above it."""
    bad = []
    for name, path in layer_modules(layer):
        for imported in imported_modules(path.read_text(), name, path.name == "__init__.py"):
            if imported.split(".")[0] in FORBIDDEN[layer]:
                bad.append(f"{name} imports {imported}")
    return bad


def test_the_walker_finds_every_kind_of_import():
    src = ("import numpy\n"
           "from ocp.status import Status\n"
           "def f():\n"
           "    from studies import paper\n"
           "    import benchmarks.bench_jit as b\n"
           "from .frames import euler_axes\n"
           "from .. import studies\n"
           "import importlib\n"
           "importlib.import_module('studies.audit')\n"
           "importlib.import_module(f'tests.{x}')\n"
           "__import__('ocp.cache')\n")
    found = imported_modules(src, "dynamics.model")
    assert sorted(found) == sorted(["numpy", "ocp.status", "ocp.status.Status", "studies", "studies.paper",
                                    "benchmarks.bench_jit", "dynamics.frames", "dynamics.frames.euler_axes",
                                    "studies", "importlib", "studies.audit", "tests", "ocp.cache"])


def test_relative_imports_resolve_against_the_package():
    assert imported_modules("from . import insects\n", "dynamics", is_package=True) == ["dynamics",
                                                                                         "dynamics.insects"]
    assert imported_modules("from .model import Model\n", "dynamics.spec") == ["dynamics.model", "dynamics.model.Model"]
    assert imported_modules("from ..status import Status\n", "ocp.optimize.starts") == ["ocp.status",
                                                                                       "ocp.status.Status"]
    assert imported_modules("from .. import status\n", "ocp.optimize.starts") == ["ocp", "ocp.status"]


def test_every_layer_has_modules_to_check():
    # an empty walk would pass the layer tests below without checking anything
    for layer in FORBIDDEN:
        names = [n for n, _ in layer_modules(layer)]
        assert layer in names and len(names) > 5, names


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_no_layer_imports_a_layer_above_it(layer):
    assert upward_imports(layer) == []
