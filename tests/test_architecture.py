"""The layers import downward only: dynamics -> ocp -> studies (docs/architecture.md, section 1).

Every module under ``dynamics/`` and ``ocp/`` is parsed with :mod:`ast` (not imported, so a
module that fails to import is still checked) and every import it makes, at module level or
inside a function, is collected: ``import x``, ``from x import y``, relative imports resolved
against the module's package, and ``importlib.import_module`` / ``__import__`` calls whose
name starts with a literal. ``dynamics`` may import neither ``ocp``, ``studies``,
``benchmarks`` nor ``tests``; ``ocp`` neither ``studies``, ``benchmarks`` nor ``tests``.

The modules of ``ocp/`` and ``studies/`` are also held to two rules of their records:
no class-level field annotated ``object`` (a record says what it holds), and no decision on a
status prefix (``.startswith("ok")``, ``("failed")``, ``("infeasible")``: ``ocp.status.Status.parse``
reads the kind).
"""
import ast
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


TYPED_LAYERS = ("ocp", "studies")
"""The layers whose records must be typed and whose code must not read status prefixes."""
STATUS_WORDS = ("ok", "failed", "infeasible")
"""Status kinds whose text prefix must not be tested (``ocp.status.Status.parse`` reads them)."""


def _is_object(annotation) -> bool:
    return (isinstance(annotation, ast.Name) and annotation.id == "object") or \
        (isinstance(annotation, ast.Constant) and annotation.value == "object")


def _status_prefix(call) -> bool:
    """``call`` is ``<x>.startswith(...)`` with a status word (or a tuple holding one) as its prefix."""
    if not (isinstance(call.func, ast.Attribute) and call.func.attr == "startswith" and call.args):
        return False
    arg = call.args[0]
    texts = arg.elts if isinstance(arg, ast.Tuple) else [arg]
    return any(isinstance(t, ast.Constant) and isinstance(t.value, str) and t.value.startswith(STATUS_WORDS)
               for t in texts)


def untyped_or_prefix_reads(source: str, where: str) -> list[str]:
    """``"where:line ..."`` for every class-level field annotated ``object`` (the bare name or the
    string) and every ``.startswith`` of a status word in ``source``."""
    bad = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ClassDef):
            bad += [f"{where}:{stmt.lineno} {node.name}.{ast.unparse(stmt.target)}: object"
                    for stmt in node.body if isinstance(stmt, ast.AnnAssign) and _is_object(stmt.annotation)]
        elif isinstance(node, ast.Call) and _status_prefix(node):
            bad.append(f"{where}:{node.lineno} {ast.unparse(node)}: decide on ocp.status.Status, not a prefix")
    return sorted(bad, key=lambda b: (b.split(":")[0], int(b.split(":")[1].split()[0])))


def test_the_record_rules_find_what_they_forbid():
    src = ("from dataclasses import dataclass\n"
           "@dataclass\n"
           "class R:\n"
           "    a: object\n"
           "    b: 'object' = None\n"
           "    c: object | None = None\n"  # a union names what else it is: not the bare name
           "    d: int = 0\n"
           "    class Inner:\n"
           "        e: object = 1\n"
           "    def f(self, s):\n"
           "        x: object = s\n"  # a local, not a field
           "        return s.startswith('ok') or s.startswith(('failed', 'x')) or s.startswith('infeasible:')\n"
           "def g(s):\n"
           "    return s.startswith('identifiable') or s.startswith(('a', 'b'))\n")
    assert untyped_or_prefix_reads(src, "m.py") == [
        "m.py:4 R.a: object", "m.py:5 R.b: object", "m.py:9 Inner.e: object",
        "m.py:12 s.startswith('ok'): decide on ocp.status.Status, not a prefix",
        "m.py:12 s.startswith(('failed', 'x')): decide on ocp.status.Status, not a prefix",
        "m.py:12 s.startswith('infeasible:'): decide on ocp.status.Status, not a prefix"]
    assert untyped_or_prefix_reads("class S:\n    a: float = 0.0\n", "m.py") == []


@pytest.mark.parametrize("layer", TYPED_LAYERS)
def test_records_are_typed_and_no_status_prefix_is_read(layer):
    modules = package_modules(ROOT / layer, layer)
    assert len(modules) > 5  # an empty walk would check nothing
    bad = []
    for _, path, _ in modules:
        bad += untyped_or_prefix_reads(path.read_text(), str(path.relative_to(ROOT)))
    assert bad == []
