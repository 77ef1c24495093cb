"""Bad command lines are refused before any computing: exit 2, one line, results untouched.

Each case runs a study as a user would (``python -m studies.X``) and checks that it exits
with status 2, prints exactly one line on stderr (no traceback), and leaves a results
folder that existed beforehand byte-identical.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]
OTHER_SETTINGS = {"study": "category_b", "quick": False, "options": {"c_in": [17.0, 27.0]},
                  "conventions": None, "package_version": "0"}


def _snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def results(tmp_path):
    """A results folder made by an earlier run (a fingerprint of other settings and a CSV)."""
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "fingerprint.json").write_text(json.dumps(OTHER_SETTINGS))
    (folder / "optima.csv").write_text("case,PL\nB3,0.41\n")
    (folder / "run.json").write_text("{}\n")
    return folder


def _cases(tmp_path: Path, results: Path):
    """(study, arguments) of every refused command line; files they need are made here."""
    a_file = tmp_path / "a_file.txt"
    a_file.write_text("not a folder")
    wrong = tmp_path / "wrong_columns.csv"
    pd.DataFrame({"x": [1.0], "y": [2.0]}).to_csv(wrong, index=False)
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    (legacy / "sweep.csv").write_text("k_r,k_d\n")  # results made before fingerprints
    fresh = ["--out", str(tmp_path / "fresh")]
    latin1 = tmp_path / "latin1.csv"
    latin1.write_bytes("target,feature,value,sigma,source\nR3,L,0.87,0.01,caf\u00e9\n".encode("latin-1"))
    far = tmp_path / "far_c_in.csv"
    far.write_text("target,feature,value,sigma\nR3,L,0.87,0.01\nR3,C_in,1e9,\n")
    too_many = str((os.cpu_count() or 1) + 1)
    return [
        ("category_b", ["--out", str(a_file), "--quick"]),                       # --out is a file
        ("sweep", ["--out", str(a_file)]),
        ("category_a", ["--out", "/proc/wingbeat-results", "--quick"]),          # cannot be created
        ("limit_cycles", ["--out", str(a_file / "sub"), "--quick"]),             # under a file
        ("reproduce", ["--out", "/proc", "--quick"]),                            # cannot be written
        ("category_b", ["--out", str(results), "--quick"]),                      # other settings
        ("cases", ["--out", str(results), "--quick"]),                           # another study's folder
        ("sweep", ["--out", str(legacy), "--quick"]),                            # results, no fingerprint
        ("category_b", [*fresh, "--quick", "--c-in", "1e300"]),
        ("category_a", [*fresh, "--quick", "--c-in", "-1"]),
        ("sweep", [*fresh, "--quick", "--c-in", "nan"]),
        ("category_b", [*fresh, "--quick", "--workers", "-1"]),
        ("category_b", [*fresh, "--quick", "--min-lift", "0"]),
        ("cases", [*fresh, "--quick", "--reading", "figurative"]),
        ("cases", [*fresh, "--quick", "--set", "no_such_field=1"]),
        ("sweep", [*fresh, "--quick", "--set", "smoothing=abc"]),
        ("limit_cycles", [*fresh, "--quick", "--set", "drive_reference"]),
        ("reproduce", [*fresh, "--quick", "--sweep-csv", str(tmp_path / "missing.csv")]),
        ("reproduce", [*fresh, "--quick", "--sweep-csv", str(wrong)]),
        ("reproduce", [*fresh, "--quick", "--min-lift-extra", "inf"]),
        ("sweep", [*fresh, "--quick", "--workers", "-1"]),
        ("sweep", [*fresh, "--quick", "--k-r", "5", "1", "1"]),
        ("category_a", [*fresh, "--quick", "--amplitude-bound", "200"]),
        ("cases", [*fresh, "--quick", "--set", "lift_wings=3"]),
        # resource bounds
        ("category_b", [*fresh, "--quick", "--workers", too_many]),
        ("sweep", [*fresh, "--quick", "--workers", too_many]),
        ("reproduce", [*fresh, "--quick", "--workers", too_many]),
        ("sweep", [*fresh, "--quick", "--k-r", "1", "1000", "1", "--k-d", "1", "1000", "1"]),
        ("cases", [*fresh, "--quick", "--set", "n_blade_elements=1000000000"]),
        ("sweep", [*fresh, "--quick", "--set", "smoothing=1e6"]),
        # nonsense that used to be accepted
        ("category_b", [*fresh, "--quick", "--c-in", "21", "17", "21"]),
        ("category_a", [*fresh, "--quick", "--other", str(tmp_path / "missing")]),
        ("category_a", [*fresh, "--quick", "--other", "/etc/passwd"]),
        ("category_b", [*fresh, "--quick", "--other", str(legacy)]),                # not a category's folder
        ("identify", [*fresh, "--quick", "--target", str(latin1)]),
        ("identify", [*fresh, "--quick", "--target", str(far)]),
    ]


WORDS = ["existing file", "existing file", "cannot write", "under the file", "cannot write", "other settings",
         "other settings", "no fingerprint.json", "--c-in must be", "--c-in must be", "--c-in must be",
         "--workers must be", "--min-lift must be", "--reading", "unknown field 'no_such_field'", "smoothing must be",
         "expects NAME=VALUE", "--sweep-csv", "lacks the column", "--min-lift-extra must be", "--workers must be",
         "STOP", "--amplitude-bound must lie in", "lift_wings must be one of",
         "--force-workers", "--force-workers", "--force-workers", "1000000 cases is more than 200000",
         "n_blade_elements must be an integer from 1 to 20000", "smoothing must be a finite number in [0, 0.1]",
         "--c-in must not repeat a value", "does not exist", "is not a folder", "holds no optima.csv",
         "latin1.csv: not UTF-8", "far_c_in.csv: C_in of target R3 must be"]


@pytest.mark.parametrize("i", range(len(WORDS)))
def test_refused_with_one_line_and_results_untouched(tmp_path, results, i):
    study, args = _cases(tmp_path, results)[i]
    before = _snapshot(results), _snapshot(tmp_path / "legacy")
    proc = subprocess.run([sys.executable, "-m", f"studies.{study}", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert WORDS[i] in lines[0], lines[0]
    assert (_snapshot(results), _snapshot(tmp_path / "legacy")) == before
    assert not (tmp_path / "fresh").exists()  # refused before the folder was made
    assert not Path("/proc/wingbeat-results").exists()


def test_the_message_names_what_differs(tmp_path, results):
    proc = subprocess.run([sys.executable, "-m", "studies.category_b", "--out", str(results), "--quick"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    line = proc.stderr.strip()
    assert "quick: false there, true here" in line and "--force" in line


def test_an_empty_out_is_refused_and_the_current_directory_untouched(tmp_path):
    # Path("") is ".": the study wrote its results among the files of the current directory
    here = tmp_path / "here"
    here.mkdir()
    proc = subprocess.run([sys.executable, "-m", "studies.cases", "--out", "", "--quick"], capture_output=True,
                          text=True, cwd=here, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "must name a folder" in lines[0], proc.stderr
    assert list(here.iterdir()) == []


def test_a_forced_worker_count_above_the_cores_is_accepted(tmp_path):
    from studies import category
    too_many = (os.cpu_count() or 1) + 1
    _, args = category.parse("B", ["--out", str(tmp_path / "out"), "--quick", "--workers", str(too_many),
                                   "--force-workers"])
    assert args.workers == too_many


def test_a_refusal_after_parsing_names_the_program_as_typed(tmp_path):
    # a ValueError that reaches run_main said "sweep.py: error: ...", unlike the parser's own errors
    from dynamics import Conventions, ModelSpec, insects
    from ocp.analysis import Analysis
    from studies import sweep
    from studies.records import FINGERPRINT, fingerprint
    out = tmp_path / "out"
    out.mkdir()
    analysis = Analysis.reading("paper-implied")
    record = fingerprint("sweep", True, ModelSpec(Conventions(), insects.get(insects.DEFAULT)),
                         sweep.fingerprint_options(sweep.sweep_options(True, "rk4", analysis)), analysis)
    (out / FINGERPRINT).write_text(json.dumps(record))  # the quick sweep's own: the folder is accepted
    (out / "sweep.csv").write_text("x,y\n1,2\n")  # not a sweep's rows: refused when the sweep opens it
    proc = subprocess.run([sys.executable, "-m", "studies.sweep", "--out", str(out), "--quick"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("python -m studies.sweep: error: ") and "sweep.csv has columns x,y" in last, last
