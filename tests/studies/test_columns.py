"""studies/data/columns.csv: every column of every CSV the studies write has a unit and a
meaning, and no entry names a column that is gone.

The quick runs of the cheap studies write their files into a tmp folder; the category and
reproduce smoke runs are checked by tests/studies/test_category.py and test_reproduce.py on the
folders their fixtures already wrote. A dictionary entry may be an fnmatch pattern (a file
``sweep_*.csv`` or ``category_[ab]/optima.csv``, a column ``[AB][1-6]``): each written column must
match exactly one entry. Files are named by the folder the user sees under ``results/`` (the
study's default ``--out``, ``studies.cli.default_out``), JSON keys by their dotted path.
"""
import fnmatch
import importlib
import json
import pkgutil

import pandas as pd
import pytest
from tests.studies import _regression as regression
from tests.studies._columns import check_folder, dictionary, entries, json_keys, undescribed, unused

import studies
from studies import cases, category, limit_cycles, paper, sweep
from studies.atomic import strict_json
from studies.cli import default_out


def test_patterns_match_what_they_should():
    d = dictionary()
    assert len(entries(d, "reproduce/sweep_literal.csv")) == len(entries(d, "reproduce/sweep.csv"))
    assert not len(entries(d, "reproduce/nothing.csv"))
    # one set of entries for the files both category folders hold, none under the module's name
    assert list(entries(d, "category_a/optima.csv").column) == list(entries(d, "category_b/optima.csv").column)
    assert len(entries(d, "category_a/optima.csv")) > 20 and not len(entries(d, "category/optima.csv"))
    assert not len(entries(d, "category_c/optima.csv"))
    cols = set(entries(d, "category_b/table_iv.csv").column)
    assert any(fnmatch.fnmatchcase("B6", c) for c in cols) and not any(fnmatch.fnmatchcase("C1", c) for c in cols)
    # a C_in outside Table IV names its column category@C_in (studies.paper.case_name)
    assert [c for c in cols if fnmatch.fnmatchcase(paper.case_name("B", 40.0), c)] == ["[AB]@C_in=*"]


def test_dictionary_is_well_formed():
    d = dictionary()
    assert list(d.columns) == ["file", "column", "unit", "meaning"]
    assert not d.duplicated(["file", "column"]).any()
    assert (d.unit != "").all() and (d.meaning != "").all()
    # one angle unit per column, said in its name
    for _, r in d[d.unit.isin(["deg", "rad"])].iterrows():
        if r.column.endswith(("_deg", "_rad")):
            assert r.column.endswith("_" + r.unit), (r.file, r.column)


@pytest.mark.parametrize("study, module", [("sweep", sweep), ("cases", cases)])
def test_quick_outputs_are_all_described(tmp_path, study, module):
    # paper-pitch: the regression records hold the numbers of the paper's rotational coefficient
    assert module.main(["--quick", "--reading", "paper-pitch", "--out", str(tmp_path / study)]) == 0
    check_folder(tmp_path, study)
    regression.check(tmp_path / study, f"{study}_quick")


@pytest.mark.parametrize("study, module", [("sweep", sweep), ("cases", cases)])
def test_quick_outputs_under_the_default_are_those_recorded(tmp_path, study, module):
    # the default model (rotational coefficient 0.775), recorded when it became the default
    assert module.main(["--quick", "--out", str(tmp_path / study)]) == 0
    regression.check(tmp_path / study, f"{study}_quick_default")


@pytest.mark.slow
def test_limit_cycles_quick_outputs_are_all_described(tmp_path):
    # paper-pitch: the regression record holds the numbers of the paper's rotational coefficient
    assert limit_cycles.main(["--quick", "--reading", "paper-pitch", "--out", str(tmp_path / "limit_cycles")]) == 0
    check_folder(tmp_path, "limit_cycles")
    regression.check(tmp_path / "limit_cycles", "limit_cycles_quick")


def test_category_kinematics_columns_are_described():
    d = dictionary()
    have = list(entries(d, "category_a/kinematics.csv").column)
    assert have == list(category.KINEMATICS_COLUMNS)


class _Named(Exception):
    """Raised by the spy of :func:`study_folders` with the study name a parser was made for."""


def study_folders(monkeypatch) -> set[str]:
    """The default output folder (under results/) of every runnable study ``python -m studies.X``:
    the name each one's ``main`` gives ``make_parser``, through ``default_out``."""
    mods = [importlib.import_module(f"studies.{m.name}") for m in pkgutil.iter_modules(studies.__path__)
            if not m.name.startswith("_")]

    def spy(study, *args, **kwargs):
        raise _Named(study)

    for mod in mods:
        if hasattr(mod, "make_parser"):
            monkeypatch.setattr(mod, "make_parser", spy)
    folders = set()
    for mod in (m for m in mods if callable(getattr(m, "main", None))):
        with pytest.raises(_Named) as named:
            mod.main([])
        folders.add(default_out(named.value.args[0], quick=False).name)
    return folders


def test_every_file_is_named_by_the_folder_a_study_writes(monkeypatch):
    folders = study_folders(monkeypatch)
    assert {"category_a", "category_b", "sweep", "cases", "reproduce"} <= folders
    d = dictionary()
    for file in sorted(set(d.file)):
        folder, sep, name = file.partition("/")
        assert sep and name and "/" not in name, file
        matched = {f for f in folders if fnmatch.fnmatchcase(f, folder)}
        assert matched, f"columns.csv: {file!r} is under no study's folder (folders: {sorted(folders)})"
        if "[" in folder:  # a pattern names exactly the folders that write the file, here both category ones
            assert matched == {"category_a", "category_b"}, file


def _optima(cat: str, k_s, status) -> pd.DataFrame:
    """A small optima.csv frame of category ``cat`` (the columns summarize reads)."""
    n = len(k_s)
    return pd.DataFrame(dict(case=[f"{cat}{i + 1}" for i in range(n)], method="collocation", status=status,
                             C_in=[17.0 + 2 * i for i in range(n)], k_s=k_s, PL=[0.30 + 0.01 * i for i in range(n)],
                             L=1.0, max_L=[1.2 + 0.1 * i for i in range(n)], stable=True, lift_active=True,
                             residual_ok=True, max_floquet_modulus=0.9))


def test_summary_json_keys_are_the_documented_ones():
    # A with k_s pinned at one value (k_s_fit "constant"), B with a line and one infeasible row;
    # the threshold of B only: A's is null (the two shapes of categories.X.threshold)
    frames = {"A": _optima("A", [20.0, 20.0, 20.0], "ok"),
              "B": _optima("B", [40.0, 45.0, 51.0, 60.0], ["ok", "ok", "ok", "infeasible: max L = 0.9 < 1"])}
    ref = paper.table("table_iv_fourier").set_index("row")
    tables = {cat: ref[[c for c in ref.columns if c.startswith(cat)][:3]] + 1.0 for cat in frames}
    # the dict studies.category.main_for writes per category searched (a ThresholdResult's fields)
    thresholds = {"B": dict(C_in=16.2, bracket=[15.9, 16.2], target=1.0, status="ok", k_s=40.0, k_r=8.0,
                            k_d=900.0, path=[[17.0, 1.1, "ok"], [16.2, 1.0, "ok"]])}
    summ = category.summarize(frames, thresholds, 1.0, tables)
    summ["thresholds"] = thresholds  # as main_for adds it before writing summary.json
    # and, with --strategy continuation, the branches (one branch, one crossing, one failed seed)
    from types import SimpleNamespace
    branch = SimpleNamespace(name="B1@17", seed_C_in=17.0, c_range=(17.0, 21.0), points=[SimpleNamespace(verified=True)],
                             ipopt_solves=3, ends=["minimum step"], verification_changes=[(19.0, 19.5, False)],
                             changes=["lift inactive"])
    cross = SimpleNamespace(C_in=20.0, PL=0.4, first="B1@17", second="B3@21", bracket=(19.5, 20.5), above="B3@21",
                            verified=True)
    cont = SimpleNamespace(ipopt_solves=5, wall_s=1.0, branches=[branch], crossings=[cross],
                           failed_seeds=[SimpleNamespace(C_in=23.0, outcome="failed: no start converged")])
    summ["continuation"] = category.continuation_summary(cont)
    keys = json_keys(json.loads(strict_json(summ)))
    assert "categories.A.k_s_fit.constant" in keys and "categories.A.threshold" in keys
    assert "categories.B.kinematics.delta_theta_deg.mean_diff" in keys and "thresholds.B.path" in keys
    e = entries(dictionary(), "category_b/summary.json")
    assert len(e), "columns.csv documents no key of summary.json"
    assert not undescribed(e, keys), f"keys without exactly one entry (key, entries): {undescribed(e, keys)}"
    assert not unused(e, keys, plain_only=False), f"documented keys summarize does not write: {unused(e, keys, False)}"
    assert list(entries(dictionary(), "category_a/summary.json").column) == list(e.column)


def test_json_keys_are_leaf_paths():
    assert json_keys({"a": 1, "b": {"c": [1, 2], "d": None, "e": {}}}) == ["a", "b.c", "b.d"]
