"""docs/architecture.md names only what exists, so that it cannot drift silently.

Every backticked ``path/to/module.py`` (and every other backticked path under one of the
repository's folders, ``*`` as a glob) must exist; every backticked dotted name that starts
with one of the packages (``dynamics``, ``ocp``, ``studies``) must resolve: its longest
importable prefix is imported and the rest is looked up attribute by attribute (a dataclass
field without a default counts as its class's attribute); a call's arguments are ignored
(``ocp.parallel.sweep.run_sweep(cases, ...)`` names ``run_sweep``). Every ``python -m X`` names an
importable module.
"""
import dataclasses
import importlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
PACKAGES = ("dynamics", "ocp", "studies")
FOLDERS = ("dynamics", "ocp", "studies", "tests", "benchmarks", "docs")
DOTTED = re.compile(r"^([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)(?:\(.*\))?$")
RUN = re.compile(r"python -m ([\w.]+)")


def spans(text: str) -> list[str]:
    """The backticked spans of ``text`` (inline code; fenced blocks left out)."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    return re.findall(r"`([^`\n]+)`", " ".join(text.split("\n")))


def named_paths(text: str) -> list[str]:
    """Backticked paths under the repository's folders (``.py`` files anywhere)."""
    out = []
    for s in spans(text):
        s = s.rstrip(",.")
        if " " in s or "<" in s or "/" not in s:
            continue
        if s.endswith(".py") or s.split("/")[0] in FOLDERS:
            out.append(s)
    return out


def named_objects(text: str) -> list[str]:
    """Backticked dotted names that start with one of :data:`PACKAGES`, without call arguments."""
    out = []
    for s in spans(text):
        m = DOTTED.match(s.strip())
        if m and m.group(1).split(".")[0] in PACKAGES:
            out.append(m.group(1))
    return out


def run_modules(text: str) -> list[str]:
    return [m for s in spans(text) for m in RUN.findall(s) if not m.endswith(".X")]


def path_exists(path: str) -> bool:
    return any(ROOT.glob(path)) if "*" in path else (ROOT / path).exists()


def resolves(name: str) -> bool:
    """Whether ``name`` is a module, or an attribute chain on one (see the module docstring).

    An existing module that fails to import raises (that is a broken module, not a stale name).
    """
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        module = ".".join(parts[:cut])
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:  # a parent is not a package: a shorter prefix is the module
            found = False
        if not found:
            continue
        obj = importlib.import_module(module)  # a module that exists but fails to import is an error, raised
        for attr in parts[cut:]:
            if hasattr(obj, attr):
                obj = getattr(obj, attr)
            elif dataclasses.is_dataclass(obj) and attr in {f.name for f in dataclasses.fields(obj)}:
                obj = None  # a field without a class-level default: it exists, nothing further to follow
            else:
                return False
        return True
    return False


def test_the_scanner_finds_paths_and_names_and_refuses_missing_ones():
    text = ("See `ocp/optimize/starts.py` and `ocp.optimize.starts.Starts.recovery`, "
            "`ocp.parallel.sweep.run_sweep(cases, path)`, `studies/data/*.csv`, `python -m studies.cases`,\n"
            "`ocp/no_such_module.py`, `ocp.optimize.starts.Starts.no_such_method`, `dynamics.nowhere`, "
            "`Checks.verify` and `~/.cache/wingbeat/nlp`.\n```\nocp/fenced.py `ocp.fenced`\n```\n")
    assert named_paths(text) == ["ocp/optimize/starts.py", "studies/data/*.csv", "ocp/no_such_module.py"]
    assert named_objects(text) == ["ocp.optimize.starts.Starts.recovery", "ocp.parallel.sweep.run_sweep",
                                   "ocp.optimize.starts.Starts.no_such_method", "dynamics.nowhere"]
    assert run_modules(text) == ["studies.cases"]
    assert [path_exists(p) for p in named_paths(text)] == [True, True, False]
    assert [resolves(n) for n in named_objects(text)] == [True, True, False, False]


def test_a_dataclass_field_without_a_default_resolves():
    assert resolves("ocp.optimize.problem.OptimumResult.case")
    assert not resolves("ocp.optimize.problem.OptimumResult.no_such_field")


def test_the_document_names_enough_to_check():
    text = DOC.read_text()
    # a scanner that silently found nothing would pass the tests below
    assert len(named_paths(text)) > 20 and len(named_objects(text)) > 40


def test_every_path_the_document_names_exists():
    missing = [p for p in named_paths(DOC.read_text()) if not path_exists(p)]
    assert missing == []


def test_every_dotted_name_the_document_names_exists():
    missing = sorted({n for n in named_objects(DOC.read_text()) if not resolves(n)})
    assert missing == []


@pytest.mark.parametrize("module", sorted(set(run_modules(DOC.read_text()))))
def test_every_command_names_a_module(module):
    importlib.import_module(module)
