"""studies/data/columns.csv: every column of every CSV the studies write has a unit and a
meaning, and no entry names a column that is gone.

The quick runs of the cheap studies write their files into a tmp folder; the category and
reproduce smoke runs are checked by tests/studies/test_category.py and test_reproduce.py on the
folders their fixtures already wrote. A dictionary entry may be an fnmatch pattern (a file
``sweep_*.csv``, a column ``[AB][1-6]``): each written column must match exactly one entry.
"""
import fnmatch

import pytest
from tests.studies import _regression as regression
from tests.studies._columns import check_folder, dictionary, entries

from studies import cases, category, limit_cycles, sweep


def test_patterns_match_what_they_should():
    d = dictionary()
    assert len(entries(d, "reproduce/sweep_literal.csv")) == len(entries(d, "reproduce/sweep.csv"))
    assert not len(entries(d, "reproduce/nothing.csv"))
    cols = set(entries(d, "category/table_iv.csv").column)
    assert any(fnmatch.fnmatchcase("B6", c) for c in cols) and not any(fnmatch.fnmatchcase("C1", c) for c in cols)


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
    assert module.main(["--quick", "--out", str(tmp_path / study)]) == 0
    check_folder(tmp_path, study)
    regression.check(tmp_path / study, f"{study}_quick")


@pytest.mark.slow
def test_limit_cycles_quick_outputs_are_all_described(tmp_path):
    assert limit_cycles.main(["--quick", "--out", str(tmp_path / "limit_cycles")]) == 0
    check_folder(tmp_path, "limit_cycles")
    regression.check(tmp_path / "limit_cycles", "limit_cycles_quick")


def test_category_kinematics_columns_are_described():
    d = dictionary()
    have = list(d.loc[d.file == "category/kinematics.csv", "column"])
    assert have == list(category.KINEMATICS_COLUMNS)
