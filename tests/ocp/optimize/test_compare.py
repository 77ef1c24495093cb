"""ocp.optimize.compare: comparison rows of two methods' OptimumResults (synthetic results, known answers)."""
import math

import numpy as np
import pytest

from ocp.optimize import compare
from ocp.optimize.problem import OptimumResult
from ocp.periodic.problem import PeriodicResult
from ocp.optimize.solvers import Attempt

TARGET = (0.005, 50.0)
"""(pl_rtol, min_speedup) of these known answers: the caller's numbers, compare sets none."""


def coll(C_in, PL, L, solve_s, iterations=(10, 20), status="ok", category="A", **extra):
    attempts = [Attempt(f"s{i}", "max_PL", PeriodicResult(status="ok", success=True, iterations=n,
                                                         solve_s=0.01 * n)) for i, n in enumerate(iterations)]
    return OptimumResult(case=f"{category}@{C_in:g}", category=category, C_in=C_in, method="collocation",
                         status=status, PL=PL, L=L, solve_s=solve_s, n_evaluations=len(attempts),
                         extra=dict(attempts=attempts, **extra))


def base(C_in, PL, L, solve_s, n_evaluations=200, status="ok", category="A", history=()):
    return OptimumResult(case=f"{category}@{C_in:g}", category=category, C_in=C_in, method="ga-nm", status=status,
                         PL=PL, L=L, solve_s=solve_s, n_evaluations=n_evaluations, history=list(history))


def by(rows, method, C_in):
    return next(r for r in rows if r["method"] == method and r["C_in"] == C_in)


def test_rows_pair_methods_by_c_in_with_ratio_and_differences():
    rows = compare.comparison_rows([coll(23.0, 0.41, 0.2, 2.0), coll(21.0, 0.40, 0.1, 4.0, iterations=(7, 8, 9))],
                                   [base(21.0, 0.398, 0.11, 300.0, 321), base(23.0, 0.42, 0.2, 40.0)], *TARGET)
    assert [(r["C_in"], r["method"]) for r in rows] == [(21.0, "collocation"), (21.0, "ga-nm"),
                                                        (23.0, "collocation"), (23.0, "ga-nm")]
    assert all(set(r) == set(compare.METHODS_COLUMNS) for r in rows)
    c, b = by(rows, "collocation", 21.0), by(rows, "ga-nm", 21.0)
    assert c["n_evaluations"] == 7 + 8 + 9 and c["n_solves"] == 3 and c["evaluation_unit"] == "NLP iterations"
    assert b["n_evaluations"] == 321 and b["evaluation_unit"] == "model evaluations"
    assert c["nlp_s"] == pytest.approx(0.01 * (7 + 8 + 9)) and math.isnan(b["nlp_s"])
    for r in (c, b):  # pair columns repeated on both rows
        assert r["wall_ratio"] == pytest.approx(300.0 / 4.0)
        assert r["PL_diff"] == pytest.approx(0.40 - 0.398)
        assert r["PL_diff_percent"] == pytest.approx(100 * 0.002 / 0.398)
        assert r["L_diff"] == pytest.approx(0.1 - 0.11)
        assert r["compared"] == "PL" and r["target_met"] is True
    # 23: collocation 20x faster but 2.4 % worse: the target fails on both counts
    c23 = by(rows, "collocation", 23.0)
    assert c23["wall_ratio"] == pytest.approx(20.0) and c23["PL_diff_percent"] == pytest.approx(100 * -0.01 / 0.42)
    assert c23["target_met"] is False
    text = compare.summary_text(rows, *TARGET)
    assert "The baseline found a better optimum at A@23" in text and "met at 1/2 C_in" in text


@pytest.mark.parametrize("pl_coll, ratio, met", [(0.398 * (1 - 0.004), 60.0, True), (0.398 * (1 - 0.006), 60.0, False),
                                                (0.5, 49.0, False), (0.5, 50.0, True)])
def test_target_edges(pl_coll, ratio, met):
    rows = compare.comparison_rows([coll(21.0, pl_coll, 1.0, 1.0)], [base(21.0, 0.398, 1.0, ratio)], *TARGET)
    assert rows[0]["target_met"] is met


def test_both_infeasible_compares_best_lift_and_mixed_compares_nothing():
    rows = compare.comparison_rows(
        [coll(21.0, 0.35, 0.1152, 2.0, status="infeasible: max L = 0.1152 < 1"),
         coll(23.0, 0.5, 1.0, 2.0)],
        [base(21.0, 0.356, 0.1150, 200.0, status="infeasible: best L = 0.115 < 1"),
         base(23.0, 0.3, 0.9, 200.0, status="infeasible: best L = 0.9 < 1")], *TARGET)
    r = by(rows, "ga-nm", 21.0)
    assert r["compared"] == "best L (both infeasible)" and r["target_met"] is True
    assert r["L_diff_percent"] == pytest.approx(100 * 0.0002 / 0.115)
    m = by(rows, "collocation", 23.0)
    assert m["compared"].startswith("none") and m["target_met"] is False
    assert "infeasible for both (1 C_in)" in compare.summary_text(rows, *TARGET)


def test_missing_partner_row_alone_and_bad_input():
    rows = compare.comparison_rows([coll(21.0, 0.4, 0.1, 1.0)], [base(19.0, 0.4, 0.1, 50.0)], *TARGET)
    assert [(r["C_in"], r["method"]) for r in rows] == [(19.0, "ga-nm"), (21.0, "collocation")]
    assert all(math.isnan(r["wall_ratio"]) and r["target_met"] is False for r in rows)
    assert compare.summary_text(rows, *TARGET).startswith("No C_in was solved by both")
    with pytest.raises(ValueError, match="expected method 'collocation'"):
        compare.comparison_rows([base(21.0, 0.4, 0.1, 1.0)], [], *TARGET)
    with pytest.raises(ValueError, match="one result per category and C_in"):
        compare.comparison_rows([coll(21.0, 0.4, 0.1, 1.0), coll(21.0, 0.4, 0.1, 1.0)], [], *TARGET)


def test_categories_are_not_paired_with_each_other():
    rows = compare.comparison_rows([coll(21.0, 0.4, 0.1, 1.0, category="A")],
                                   [base(21.0, 0.4, 0.1, 50.0, category="B")], *TARGET)
    assert all(math.isnan(r["wall_ratio"]) for r in rows)


def test_nlp_iterations_count_the_rejected_backward_pass():
    r = coll(21.0, 0.4, 0.1, 1.0, iterations=(5, 6), backward_iterations=30)
    assert compare.nlp_iterations(r) == 41
    assert compare.work(r) == (41, 2)
    assert compare.work(base(21.0, 0.4, 0.1, 1.0, n_evaluations=77)) == (77, 1)


def test_baseline_curve_is_carried_to_the_end_of_the_run():
    h = [(0.5, 1, 0.2, 0.05, False), (3.0, 20, 0.3, 0.09, True)]
    cur = compare.baseline_curve(base(21.0, 0.3, 0.09, 10.0, n_evaluations=150, history=h))
    np.testing.assert_array_equal(cur["wall_s"], [0.5, 3.0, 10.0])
    np.testing.assert_array_equal(cur["n_evaluations"], [1, 20, 150])
    np.testing.assert_array_equal(cur["PL"], [0.2, 0.3, 0.3])
    np.testing.assert_array_equal(cur["feasible"], [False, True, True])
    assert compare.baseline_curve(base(21.0, 0.3, 0.09, 10.0))["wall_s"].size == 0


def test_optimize_ratio_leaves_the_checks_out():
    # collocation 4 s in all, 1.5 s of it optimizing: 150 s of baseline is 37.5x all, 100x optimizing
    c = coll(21.0, 0.40, 0.1, 4.0, optimize_s=1.5, check_s=2.4)
    rows = compare.comparison_rows([c], [base(21.0, 0.40, 0.1, 150.0)], *TARGET)
    rc, rb = by(rows, "collocation", 21.0), by(rows, "ga-nm", 21.0)
    assert (rc["optimize_s"], rc["check_s"]) == (1.5, 2.4)
    assert (rb["optimize_s"], rb["check_s"]) == (150.0, 0.0)  # the baseline verifies nothing
    for r in (rc, rb):
        assert r["wall_ratio"] == pytest.approx(150.0 / 4.0) and r["optimize_ratio"] == pytest.approx(150.0 / 1.5)
        assert r["target_met"] is False and r["target_met_optimize"] is True
    assert "optimizers alone" in compare.summary_text(rows, *TARGET) and "at 1/1 for the optimizers alone" in \
        compare.summary_text(rows, *TARGET)
    # a worse PL fails both; a result without the split has no optimize ratio
    rows = compare.comparison_rows([coll(21.0, 0.39, 0.1, 4.0, optimize_s=1.5, check_s=2.4)],
                                   [base(21.0, 0.40, 0.1, 150.0)], *TARGET)
    assert rows[0]["target_met_optimize"] is False
    rows = compare.comparison_rows([coll(21.0, 0.40, 0.1, 4.0)], [base(21.0, 0.40, 0.1, 150.0)], *TARGET)
    assert math.isnan(rows[0]["optimize_ratio"]) and rows[0]["target_met_optimize"] is False
    assert all(math.isnan(v) for v in compare.time_split(coll(21.0, 0.4, 0.1, 1.0)))


def test_the_target_is_the_callers_and_the_summary_quotes_it():
    pair = [coll(21.0, 0.398 * (1 - 0.004), 1.0, 1.0)], [base(21.0, 0.398, 1.0, 60.0)]
    assert compare.comparison_rows(*pair, 0.005, 50.0)[0]["target_met"] is True
    assert compare.comparison_rows(*pair, 0.005, 100.0)[0]["target_met"] is False  # not fast enough
    assert compare.comparison_rows(*pair, 0.001, 50.0)[0]["target_met"] is False   # not good enough
    text = compare.summary_text(compare.comparison_rows(*pair, 0.02, 7.0), 0.02, 7.0)
    assert "(target >= 7x)" in text and "at least as good to 2 % and >= 7x faster" in text
    with pytest.raises(TypeError):
        compare.comparison_rows(*pair)  # no default target
