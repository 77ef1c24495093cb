"""studies/__init__.py: only the studies run; ``python -m`` on any other module of the package is
refused with one line and exit status 2 instead of running nothing and exiting 0."""
import ast
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

import studies

ROOT = Path(str(resources.files("studies")))


def _has_main_guard(path: Path) -> bool:
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test):
            return True
    return False


def test_the_studies_are_exactly_the_modules_that_run():
    by_ast = tuple(sorted(p.stem for p in ROOT.glob("*.py") if _has_main_guard(p)))
    assert studies.runnable() == by_ast
    assert {"category_a", "category_b", "sweep", "validate"} <= set(by_ast)
    assert not {"cli", "records", "atomic", "paper", "category"} & set(by_ast)
    assert not any(_has_main_guard(p) for p in (ROOT / "plots").glob("*.py"))


@pytest.mark.parametrize("module", ["studies.cli", "studies.records", "studies.paper", "studies.plots.category",
                                    "studies"])
def test_a_module_that_is_not_a_study_is_refused_with_one_line(module, tmp_path):
    afile = tmp_path / "results.txt"
    afile.write_text("mine")
    run = subprocess.run([sys.executable, "-m", module, "--out", str(afile)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and f"python -m {module}: not a study" in lines[0] and "studies.category_b" in lines[0]
    assert run.stdout == "" and afile.read_text() == "mine"


@pytest.mark.parametrize("argv", [["python", "-m", "pytest", "-m", "studies.cli"], ["python", "-c", "x", "-m", "studies.cli"],
                                  ["python", "script.py", "-m", "studies.cli"], ["python", "-m", "studies.category_b"],
                                  ["python", "-X", "dev", "-m", "studies.sweep"], ["python"]])
def test_other_command_lines_pass(argv):
    studies._refuse_non_study(argv)  # returns: no SystemExit


def test_interpreter_options_before_m_are_skipped():
    with pytest.raises(SystemExit) as exc:
        studies._refuse_non_study(["python", "-X", "dev", "-B", "-m", "studies.cli", "--out", "f"])
    assert exc.value.code == 2
