"""What the import-structure tests share: where a package's sources are, its modules by dotted
name, and the modules a source imports, read with :mod:`ast` (nothing is imported to find them,
so a module that fails to import is still read)."""
from __future__ import annotations

import ast
from importlib import resources
from pathlib import Path

DYNAMIC_IMPORTERS = {"import_module", "__import__"}
"""Functions whose first argument names a module to import (``importlib.import_module``, ``__import__``)."""


def package_folder(package: str) -> Path:
    """The folder of the installed package ``package`` (its ``__init__.py`` runs to find it)."""
    return Path(str(resources.files(package)))


def package_modules(folder: Path, package: str) -> list[tuple[str, Path, bool]]:
    """``(dotted name, path, is_package)`` of every module under ``folder``, the sources of ``package``.

    A package's ``__init__.py`` is named as the package (``is_package`` True).
    """
    out = []
    for path in sorted(folder.rglob("*.py")):
        parts = [package, *path.relative_to(folder).with_suffix("").parts]
        is_package = parts[-1] == "__init__"
        out.append((".".join(parts[:-1] if is_package else parts), path, is_package))
    return out


def _literal_prefix(node) -> str | None:
    """The literal start of a string argument: ``"a.b"`` -> "a.b", ``f"a.{x}"`` -> "a."."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
        return str(node.values[0].value)
    return None


def imported_modules(source: str, module: str, is_package: bool = False, *, at_import: bool = False) -> list[str]:
    """Every module name ``source`` (the text of module ``module``) imports, absolute.

    Parameters
    ----------
    source : str
        Python source.
    module : str
        Its dotted name (``ocp.optimize.starts``), against which relative imports resolve.
    is_package : bool
        The source is a package's ``__init__.py`` (``from . import x`` then means ``module.x``).
    at_import : bool
        Only the imports that run when the module is imported: its top-level ``import`` and
        ``from`` statements (not a function's, nor one in an ``if`` or ``try`` block, nor an
        ``importlib.import_module`` call). Default False: every import anywhere, those calls
        included when their name starts with a literal.

    Returns
    -------
    list of str
        ``from x import y`` gives ``x`` and ``x.y`` (the name may be a module).
    """
    package = module.split(".") if is_package else module.split(".")[:-1]
    tree = ast.parse(source)
    names = []
    for node in (tree.body if at_import else ast.walk(tree)):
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
