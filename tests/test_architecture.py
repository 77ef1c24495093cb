"""The layers import downward only: dynamics -> ocp -> studies (docs/architecture.md, section 1).

Every module under ``dynamics/`` and ``ocp/`` is parsed with :mod:`ast` (not imported, so a
module that fails to import is still checked) and every import it makes, at module level or
inside a function, is collected: ``import x``, ``from x import y``, relative imports resolved
against the module's package, and ``importlib.import_module`` / ``__import__`` calls whose
name starts with a literal. ``dynamics`` may import neither ``ocp``, ``studies``,
``benchmarks`` nor ``tests``; ``ocp`` neither ``studies``, ``benchmarks`` nor ``tests``.
"""
from pathlib import Path

import pytest

from tests._imports import imported_modules, package_modules

ROOT = Path(__file__).resolve().parents[1]

FORBIDDEN = {
    "dynamics": {"ocp", "studies", "benchmarks", "tests"},
    "ocp": {"studies", "benchmarks", "tests"},
}
"""Layer -> the top-level packages its modules must not import (the layers above it)."""


def upward_imports(layer: str) -> list[str]:
    """``"module imports name"`` for every import of ``layer`` into a layer above it."""
    bad = []
    for name, path, is_package in package_modules(ROOT / layer, layer):
        for imported in imported_modules(path.read_text(), name, is_package):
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
    # what runs when the module is imported: neither the function's imports nor the calls
    assert sorted(imported_modules(src, "dynamics.model", at_import=True)) == sorted(
        ["numpy", "ocp.status", "ocp.status.Status", "dynamics.frames", "dynamics.frames.euler_axes", "studies",
         "importlib"])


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
        names = [n for n, _, _ in package_modules(ROOT / layer, layer)]
        assert layer in names and len(names) > 5, names


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_no_layer_imports_a_layer_above_it(layer):
    assert upward_imports(layer) == []
