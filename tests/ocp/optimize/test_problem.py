"""The Section IV problem and its result (ocp.optimize.problem): validation, the optima.csv row and the
typed details every method fills."""
import math

import pytest

from ocp.optimize.problem import (OPTIMA_COLUMNS, TABLE_III_BOUNDS, OptimumDetails, OptimumResult, StiffnessProblem,
                         as_details)


def test_problem_validates_and_names_its_free_stiffnesses():
    assert StiffnessProblem("A", 21.0).free == ("k_s", "k_r")
    assert StiffnessProblem("B", 21.0).free == ("k_s", "k_r", "k_d")
    assert StiffnessProblem("B", 21.0).bounds == TABLE_III_BOUNDS
    with pytest.raises(ValueError, match="category"):
        StiffnessProblem("C", 21.0)
    with pytest.raises(ValueError, match="C_in"):
        StiffnessProblem("A", math.nan)
    with pytest.raises(ValueError, match="bounds"):
        StiffnessProblem("A", 21.0, bounds={**TABLE_III_BOUNDS, "k_s": (50.0, 20.0)})


def test_row_has_the_optima_columns_in_order():
    res = OptimumResult(case="A3", category="A", C_in=21.0, method="collocation", status="ok", PL=0.3, L=1.0)
    row = res.row()
    assert list(row)[:len(OPTIMA_COLUMNS)] == list(OPTIMA_COLUMNS)
    assert row["PL"] == 0.3 and row["status"] == "ok" and res.success
    assert not OptimumResult(case="A3", category="A", C_in=21.0, method="collocation", status="failed: x").success


def test_details_are_named_and_a_misspelt_name_fails_where_it_is_written():
    d = OptimumDetails(max_L=1.2)
    assert d["max_L"] == 1.2 and d.get("max_L") == 1.2 and "max_L" in d
    assert "fourier" not in d and d.get("fourier", {}) == {}  # a field never set reads as absent
    with pytest.raises(KeyError):
        d["fourier"]
    for misuse in (lambda: d.get("max_l"), lambda: d["fourrier"], lambda: "lift_activ" in d,
                   lambda: d.__setitem__("chek_s", 1.0), lambda: d.update(optimise_s=1.0)):
        with pytest.raises(KeyError, match="no field"):
            misuse()
    d.update(check_s=2.0, lift_active=True)
    assert d.keys() == ["lift_active", "check_s", "max_L"]


def test_a_result_turns_a_mapping_of_details_into_the_typed_details():
    res = OptimumResult(case="B3", category="B", C_in=21.0, method="ga-nm", status="ok", extra={"max_L": 0.2})
    assert isinstance(res.extra, OptimumDetails) and res.extra.max_L == 0.2
    res.extra = dict(orbit={"accepted": None}, optimize_s=1.0)
    assert isinstance(res.extra, OptimumDetails) and res.extra["optimize_s"] == 1.0 and "max_L" not in res.extra
    with pytest.raises(KeyError, match="no field 'maxL'"):
        OptimumResult(case="B3", category="B", C_in=21.0, method="ga-nm", status="ok", extra={"maxL": 0.2})
    with pytest.raises(KeyError, match="no field"):
        as_details({"nope": 1})
