"""Every file a study writes goes through the atomic writers of studies.atomic.

A crash mid-write then leaves the previous results whole. This reads the sources of
studies/ and its subpackages (studies/plots/): a direct ``to_csv``, ``savefig``, ``write_text``
or ``open(..., "w")`` outside ``atomic.py`` would write in place.
"""
import ast

import pytest

from tests._imports import package_folder

ROOT = package_folder("studies")
WRITERS = "atomic.py"
"""The one module that writes files itself (to a temporary beside the target, then renames it)."""
STUDIES = sorted(name for name in (p.relative_to(ROOT).as_posix() for p in ROOT.rglob("*.py")) if name != WRITERS)
DIRECT = {"to_csv", "savefig", "write_text", "write_bytes"}


def direct_writes(source: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in DIRECT:
            found.append(f"line {node.lineno}: .{node.func.attr}(...)")
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "open":
            modes = [a.value for a in node.args[1:2] if isinstance(a, ast.Constant)]
            modes += [k.value.value for k in node.keywords if k.arg == "mode" and isinstance(k.value, ast.Constant)]
            if any(set(m) & set("wax+") for m in modes):
                found.append(f"line {node.lineno}: open(..., {modes[0]!r})")
    return found


def test_the_checker_finds_direct_writes():
    src = 'df.to_csv("a.csv")\nfig.savefig(p)\nopen(p, "w")\nopen(p)\nopen(p, mode="a")\n'
    assert [s.split(":")[0] for s in direct_writes(src)] == ["line 1", "line 2", "line 3", "line 5"]


@pytest.mark.parametrize("name", STUDIES)
def test_study_writes_only_through_the_atomic_writers(name):
    source = (ROOT / name).read_text()
    assert direct_writes(source) == [], f"studies/{name} writes in place; use studies.atomic's writers"


def test_the_figure_modules_are_checked_too():
    # a scan of studies/*.py alone would miss every figure, now in studies/plots/
    assert {"plots/category.py", "cli.py", "records.py"} <= set(STUDIES) and WRITERS not in STUDIES
