"""studies/plots and the studies around it: figures need no backend, no study switches one, no import cycle.

The studies draw with matplotlib's object API (``matplotlib.figure.Figure``), which renders with
the Agg canvas on savefig whatever the backend: a study imported into a notebook or a GUI
session must not change that session's backend, and a headless run needs none.
"""
import ast
import os
import subprocess
import sys

from tests._imports import imported_modules, package_folder, package_modules
from tests.studies._figures import PNG_MAGIC

ROOT = package_folder("studies")


def backend_uses(source: str) -> list[str]:
    """``line N: ...`` for every pyplot import and every ``matplotlib.use(...)`` call in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [f"line {node.lineno}: import {a.name}" for a in node.names if a.name == "matplotlib.pyplot"]
        elif isinstance(node, ast.ImportFrom):
            if node.module == "matplotlib.pyplot" or (node.module == "matplotlib"
                                                      and any(a.name == "pyplot" for a in node.names)):
                found.append(f"line {node.lineno}: from {node.module} import ...")
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use"
              and isinstance(node.func.value, ast.Name) and node.func.value.id in ("matplotlib", "mpl")):
            found.append(f"line {node.lineno}: {node.func.value.id}.use(...)")
    return sorted(found, key=lambda s: int(s.split()[1].rstrip(":")))


def first_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import cycle of ``graph`` (module -> the modules it imports), or [] when it has none."""
    state, stack = {}, []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for d in sorted(graph[n]):
            if state.get(d) == "open":
                return stack[stack.index(d):] + [d]
            if d not in state and (cycle := visit(d)):
                return cycle
        stack.pop()
        state[n] = "done"
        return []

    for n in sorted(graph):
        if n not in state and (cycle := visit(n)):
            return cycle
    return []


def test_the_checkers_find_what_they_look_for():
    src = ("import matplotlib\nmatplotlib.use('Agg')\nimport matplotlib.pyplot as plt\n"
           "from matplotlib import pyplot\nfrom matplotlib.figure import Figure\nimport matplotlib.ticker\n")
    assert [s.split(":")[0] for s in backend_uses(src)] == ["line 2", "line 3", "line 4"]
    assert first_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert first_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_no_study_imports_pyplot_or_switches_the_backend():
    found = {p.relative_to(ROOT).as_posix(): backend_uses(p.read_text()) for p in ROOT.rglob("*.py")}
    assert "plots/category.py" in found  # the figure modules are scanned too
    assert {name: hits for name, hits in found.items() if hits} == {}


def test_the_studies_import_no_module_of_theirs_in_a_cycle():
    mods = {name: (path, is_package) for name, path, is_package in package_modules(ROOT, "studies")}
    assert {"studies.cli", "studies.records", "studies.atomic", "studies.plots.cases"} <= set(mods)
    graph = {n: {d for d in imported_modules(p.read_text(), n, pkg, at_import=True) if d in mods and d != n}
             for n, (p, pkg) in mods.items()}
    # the split's layering: atomic imports no study module, records only atomic, cli only records
    assert graph["studies.atomic"] == set()
    assert graph["studies.records"] == {"studies.atomic"}
    assert graph["studies.cli"] == {"studies.records"}
    assert first_cycle(graph) == []


def test_importing_and_drawing_every_study_leaves_pyplot_unloaded(tmp_path):
    # a fresh interpreter: the test session itself may have loaded pyplot
    code = f"""
import importlib, pkgutil, sys
import matplotlib
import studies
names = sorted(m.name for m in pkgutil.walk_packages(studies.__path__, "studies."))
for name in names:
    importlib.import_module(name)
from matplotlib.figure import Figure
from studies.atomic import save_figure
fig = Figure(figsize=(2, 2))
fig.subplots().plot([0, 1], [1, 0])
save_figure(fig, {str(tmp_path / "f.png")!r})
print(len(names), "matplotlib.pyplot" in sys.modules, matplotlib.rcParams._get_backend_or_none())
"""
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}  # nothing chosen from outside either
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=env).stdout.split()
    n, pyplot_loaded, backend = out
    assert int(n) >= 20  # every study module was imported, figure modules included
    assert pyplot_loaded == "False"
    assert backend == "None"  # matplotlib.use("Agg") at import made this "agg"
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG_MAGIC
