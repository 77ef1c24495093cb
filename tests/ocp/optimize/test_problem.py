"""The Section IV problem and its result (ocp.optimize.problem): validation, the optima.csv row and the
typed details every method fills."""
import math

import numpy as np
import pytest

from ocp.optimize.problem import (METHOD_DETAILS, OPTIMA_COLUMNS, CMAESDetails, CollocationDetails, GANelderMeadDetails,
                                  OptimumDetails, OptimumResult, SearchDetails, StiffnessProblem, as_details,
                                  details_class)

BOUNDS = {"k_s": (10.0, 1000.0), "k_r": (0.0, 4.0), "k_d": (1.0, 100.0)}
"""Bounds of no paper: the problem has none of its own."""


def test_problem_validates_and_names_its_free_stiffnesses():
    assert StiffnessProblem("A", 21.0, BOUNDS, k_d_fixed=5.0).free == ("k_s", "k_r")
    assert StiffnessProblem("B", 21.0, BOUNDS).free == ("k_s", "k_r", "k_d")
    assert StiffnessProblem("B", 21.0, BOUNDS).bounds == BOUNDS
    with pytest.raises(ValueError, match="category"):
        StiffnessProblem("C", 21.0, BOUNDS)
    with pytest.raises(ValueError, match="C_in"):
        StiffnessProblem("A", math.nan, BOUNDS, k_d_fixed=5.0)
    with pytest.raises(ValueError, match="bounds"):
        StiffnessProblem("A", 21.0, bounds={**BOUNDS, "k_s": (50.0, 20.0)}, k_d_fixed=5.0)


def test_the_bounds_and_category_as_fixed_k_d_are_the_callers():
    with pytest.raises(TypeError):
        StiffnessProblem("B", 21.0)  # no default range of stiffnesses
    for bad in (None, 0.0, -1.0, math.inf, "stiff"):
        with pytest.raises(ValueError, match="category A holds k_d fixed: give k_d_fixed"):
            StiffnessProblem("A", 21.0, BOUNDS, k_d_fixed=bad)
    a = StiffnessProblem("A", 21.0, BOUNDS, k_d_fixed=5.0)
    assert a.full_params({"k_s": 30.0, "k_r": 2.0}) == {"k_s": 30.0, "k_r": 2.0, "k_d": 5.0, "C_in": 21.0}
    b = StiffnessProblem("B", 21.0, BOUNDS, k_d_fixed=5.0)  # unused where k_d is free
    assert b.full_params({"k_s": 30.0, "k_r": 2.0, "k_d": 7.0})["k_d"] == 7.0


def test_the_default_case_names_category_and_c_in_only():
    # the paper's A1..B6 are the studies' names (studies.paper.case_name), not the library's
    assert StiffnessProblem("B", 21.0, BOUNDS).default_case == "B@C_in=21"
    assert StiffnessProblem("A", 17.5, BOUNDS, k_d_fixed=5.0).default_case == "A@C_in=17.5"


def test_the_middle_of_the_bounds_is_geometric_and_arithmetic_from_zero():
    m = StiffnessProblem("B", 21.0, BOUNDS).middle()
    assert m == pytest.approx({"k_s": 100.0, "k_r": 2.0, "k_d": 10.0}, rel=1e-15)
    assert set(StiffnessProblem("A", 21.0, BOUNDS, k_d_fixed=5.0).middle()) == {"k_s", "k_r"}


def test_row_has_the_optima_columns_in_order():
    res = OptimumResult(case="A3", category="A", C_in=21.0, method="collocation", status="ok", PL=0.3, L=1.0)
    row = res.row()
    assert list(row)[:len(OPTIMA_COLUMNS)] == list(OPTIMA_COLUMNS)
    assert row["PL"] == 0.3 and row["status"] == "ok" and res.success
    assert not OptimumResult(case="A3", category="A", C_in=21.0, method="collocation", status="failed: x").success


def test_details_are_named_and_a_misspelt_name_fails_where_it_is_written():
    d = CollocationDetails(max_L=1.2)
    assert d["max_L"] == 1.2 and d.get("max_L") == 1.2 and "max_L" in d
    assert "fourier" not in d and d.get("fourier", {}) == {}  # a field never set reads as absent
    with pytest.raises(KeyError):
        d["fourier"]
    for misuse in (lambda: d.get("max_l"), lambda: d["fourrier"], lambda: "lift_activ" in d,
                   lambda: d.__setitem__("chek_s", 1.0), lambda: d.update(optimise_s=1.0)):
        with pytest.raises(KeyError, match="no field"):
            misuse()
    d.update(check_s=2.0, lift_active=True)
    assert d.keys() == ["check_s", "lift_active", "max_L"]
    with pytest.raises(TypeError):
        CollocationDetails(maxL=1.0)  # the constructor's own refusal


def test_each_method_has_its_details_and_another_methods_field_is_not_written():
    assert details_class("collocation") is CollocationDetails and details_class("ga-nm") is GANelderMeadDetails
    assert details_class("cma-es") is CMAESDetails and details_class("elsewhere") is OptimumDetails
    assert issubclass(GANelderMeadDetails, SearchDetails) and issubclass(CMAESDetails, SearchDetails)
    shared = {"optimize_s", "check_s"}
    assert set(OptimumDetails.names()) == shared
    # every field has one owner: the methods' own fields do not overlap
    own = {c: set(c.names()) - shared for c in METHOD_DETAILS}
    assert own[CollocationDetails].isdisjoint(own[GANelderMeadDetails] | own[CMAESDetails])
    assert own[CMAESDetails] == set(SearchDetails.names()) - shared < own[GANelderMeadDetails]
    ga = GANelderMeadDetails(n_failed=2)
    # reading another method's field: absent, so code reading every method's rows asks one question
    assert ga.get("periodic") is None and "lift_active" not in ga and ga.get("max_L", 0.5) == 0.5
    with pytest.raises(KeyError, match="GANelderMeadDetails has no field 'periodic' \\(another method's field\\)"):
        ga["periodic"] = 1.0
    with pytest.raises(KeyError, match="another method's field"):
        ga.update(fourier={})
    with pytest.raises(KeyError, match="no field 'perodic' \\(misspelt\\?\\)"):
        ga.get("perodic")
    with pytest.raises(TypeError):
        CollocationDetails(ga_best={})
    assert repr(ga) == "GANelderMeadDetails(n_failed)"


def test_the_methods_details_name_the_methods_results():
    from ocp.optimize import baseline, cmaes, stiffness
    assert [c.METHOD for c in METHOD_DETAILS] == [stiffness.METHOD, baseline.METHOD, cmaes.METHOD]


def test_a_result_turns_a_mapping_of_details_into_its_methods_details():
    res = OptimumResult(case="B3", category="B", C_in=21.0, method="ga-nm", status="ok", extra={"n_failed": 2})
    assert type(res.extra) is GANelderMeadDetails and res.extra.n_failed == 2
    res.extra = dict(orbit={"accepted": None}, optimize_s=1.0)
    assert type(res.extra) is GANelderMeadDetails and res.extra["optimize_s"] == 1.0 and "n_failed" not in res.extra
    assert type(OptimumResult(case="B3", category="B", C_in=21.0, method="collocation", status="ok").extra) is \
        CollocationDetails
    with pytest.raises(KeyError, match="no field 'maxL'"):
        OptimumResult(case="B3", category="B", C_in=21.0, method="collocation", status="ok", extra={"maxL": 0.2})
    with pytest.raises(KeyError, match="GANelderMeadDetails has no field 'max_L'"):
        OptimumResult(case="B3", category="B", C_in=21.0, method="ga-nm", status="ok", extra={"max_L": 0.2})
    with pytest.raises(TypeError, match="'ga-nm' result holds GANelderMeadDetails, not CollocationDetails"):
        OptimumResult(case="B3", category="B", C_in=21.0, method="ga-nm", status="ok", extra=CollocationDetails())
    with pytest.raises(KeyError, match="no field"):
        as_details({"nope": 1}, CollocationDetails)
    assert type(as_details({"best": {}}, CMAESDetails)) is CMAESDetails


def test_a_mapping_replacing_details_keeps_the_results_class():
    from dataclasses import replace
    res = OptimumResult(case="x", category="B", C_in=21.0, method="cma-es", status="ok",
                        extra=CMAESDetails(n_failed=1))
    new = replace(res, extra={"best": {"k_s": 1.0}})
    assert type(new.extra) is CMAESDetails and new.extra["best"] == {"k_s": 1.0} and "n_failed" not in new.extra
    with pytest.raises(KeyError, match="CMAESDetails has no field 'ga_best'"):
        res.extra = {"ga_best": {}}
    copy = replace(res, extra=replace(res.extra))
    assert type(copy.extra) is CMAESDetails and copy.extra is not res.extra and copy.extra["n_failed"] == 1


def test_an_undriven_problem_is_refused_saying_why():
    # the objective PL = lift / input power is undefined at every point of C_in = 0
    for c in (0.0, -1.0):
        with pytest.raises(ValueError, match="C_in must be a finite number > 0: at C_in = 0 the wing is undriven"):
            StiffnessProblem("B", c, BOUNDS)


def _ok(**numbers):
    values = dict(status="ok", k_s=40.0, k_r=8.0, k_d=1000.0, PL=0.3, L=1.0, stroke_amp_deg=70.0,
                  rotation_amp_deg=60.0, deviation_amp_deg=5.0)
    return OptimumResult(case="B3", category="B", C_in=21.0, method="collocation", **{**values, **numbers})


def test_ok_is_held_to_every_reported_number():
    assert _ok().confirm_ok().status == "ok"
    assert _ok(PL=math.nan).confirm_ok().status == "failed: PL is not finite"
    assert _ok(L=math.inf, k_d=math.nan).confirm_ok().status == "failed: k_d, L are not finite"
    # the checks' numbers count once they are reported: NaN before the checks ran (check=False) is no answer
    assert _ok().confirm_ok().success  # stable None, no transient: not assessed
    assert _ok(stable=True).confirm_ok().status == "failed: max_floquet_modulus is not finite"
    verified = _ok(stable=True, max_floquet_modulus=0.5, extra={"transient": object()})
    assert verified.confirm_ok().status == "failed: PL_transient, L_transient are not finite"
    # any other status is left as it is
    assert _ok(PL=math.nan, status="infeasible: max L = 0.5 < 1").confirm_ok().status == "infeasible: max L = 0.5 < 1"


def test_ok_is_held_to_the_reported_orbit_staying_in_the_models_range():
    from types import SimpleNamespace

    t = np.linspace(0, 1, 5)
    x = np.zeros((6, 5))
    assert _ok(extra={"periodic": SimpleNamespace(t=t, x=x)}).confirm_ok().success
    x[0, 1] = np.radians(190)
    assert _ok(extra={"periodic": SimpleNamespace(t=t, x=x)}).confirm_ok().status == \
        "failed: the orbit left the model's range: stroke 190 deg"
    # refined: the shooting orbit is the one reported
    refined = _ok(extra={"periodic": SimpleNamespace(t=t, x=x), "refined": True,
                         "refined_periodic": SimpleNamespace(t=t, x=np.zeros((6, 5)))})
    assert refined.confirm_ok().success
    # a search's reported orbit is the one found through its optimum's transient
    search = OptimumResult(case="B3", category="B", C_in=21.0, method="ga-nm", status="ok", k_s=40.0, k_r=8.0,
                           k_d=1000.0, PL=0.3, L=1.0, stroke_amp_deg=70.0, rotation_amp_deg=60.0,
                           deviation_amp_deg=5.0, extra={"orbit_result": SimpleNamespace(t=t, x=x)})
    assert search.confirm_ok().status == "failed: the orbit left the model's range: stroke 190 deg"


def test_unset_details_stay_unset_through_pickling_and_copying():
    import copy
    import pickle
    d = CollocationDetails(lift_active=True)
    for twin in (pickle.loads(pickle.dumps(d)), copy.deepcopy(d), copy.copy(d)):
        assert "lift_active" in twin and twin["lift_active"] is True
        assert "periodic" not in twin and twin.get("attempts", "none") == "none"
    res = OptimumResult(case="x", category="A", C_in=21.0, method="collocation", status="ok")
    assert "periodic" not in pickle.loads(pickle.dumps(res)).extra
