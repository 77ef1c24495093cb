"""studies.claims: the verdict rules on synthetic measurements (known answers)."""
import math

from studies import claims, paper
from studies.claims import NOT, NOT_MEASURED, PARTLY, REPRODUCED


def _one(claim_id, m):
    c = next(c for c in claims.CLAIMS if c.id == claim_id)
    return claims.decide([c], m)[0]


def test_closeness_bands():
    assert claims.closeness(1.05, 1.0) == REPRODUCED
    assert claims.closeness(1.5, 1.0) == PARTLY
    assert claims.closeness(0.4, 1.0) == NOT
    assert claims.closeness(-1.0, 1.0) == NOT
    assert claims.closeness(math.nan, 1.0) == NOT_MEASURED
    assert claims.worst([REPRODUCED, PARTLY]) == PARTLY


def test_lift_in_both_half_strokes_rule():
    assert _one("III.R3_both_halves", {"R3_mean_1": 0.1, "R3_mean_2": 0.2})["verdict"] == REPRODUCED
    assert _one("III.R3_both_halves", {"R3_mean_1": 0.1, "R3_mean_2": -0.2})["verdict"] == PARTLY
    assert _one("III.R3_both_halves", {"R3_mean_1": -0.1, "R3_mean_2": -0.2})["verdict"] == NOT
    assert _one("III.R3_both_halves", {})["verdict"] == NOT_MEASURED


def test_table_ii_claim_uses_the_paper_numbers():
    ref = paper.table_ii().loc["R3"]
    assert _one("III.R3", {"L_R3": ref["L"], "PL_R3": ref["PL"]})["verdict"] == REPRODUCED
    row = _one("III.R3", {"L_R3": 0.09, "PL_R3": ref["PL"]})
    assert row["verdict"] == NOT and "1.56" in row["evidence"]


def test_relaxed_lift_bound_caps_section_iv_claims_at_partly():
    m = {"A21_PL": 0.45, "B21_PL": 0.49}
    assert _one("IV.deviation_improves", {**m, "min_lift": 1.0})["verdict"] == REPRODUCED
    relaxed = _one("IV.deviation_improves", {**m, "min_lift": 0.08})
    assert relaxed["verdict"] == PARTLY and "min_lift = 0.08" in relaxed["evidence"]
    assert _one("IV.deviation_improves", {"A21_PL": 0.5, "B21_PL": 0.4, "min_lift": 1.0})["verdict"] == NOT


def test_mean_pl_is_decided_under_l_ge_1_only():
    row = _one("IV.mean_PL", {"mean_PL_A_L1": math.nan, "mean_PL_B_L1": math.nan, "mean_PL_A": 0.48,
                              "mean_PL_B": 0.50, "min_lift": 0.08})
    assert row["verdict"] == NOT and "no feasible optimum" in row["evidence"] and "+4.2 %" in row["evidence"]
    ok = _one("IV.mean_PL", {"mean_PL_A_L1": paper.MEAN_PL["A"], "mean_PL_B_L1": paper.MEAN_PL["B"], "min_lift": 1.0})
    assert ok["verdict"] == REPRODUCED


def test_threshold_claim_not_measured_when_not_searched():
    assert _one("IV.C_in_16.8", {})["verdict"] == NOT_MEASURED
    assert _one("IV.C_in_16.8", {"B_threshold_C_in": 17.5})["verdict"] == REPRODUCED
    assert _one("IV.C_in_16.8", {"B_threshold_C_in": math.nan,
                                 "B_threshold_C_in_status": "searched: failed"})["verdict"] == NOT


def test_survival_names_the_choices_that_break_a_claim():
    qual = [c for c in claims.CLAIMS if c.id == "III.R3_both_halves"]
    per = {"default": {"R3_mean_1": 0.1, "R3_mean_2": 0.1}, "chord_side=1": {"R3_mean_1": -0.1, "R3_mean_2": -0.1},
           "x=1": {}}
    row = claims.survival(qual, per)[0]
    assert row["survives"] is False and row["broken_by"] == "chord_side=1" and row["not_measured"] == "x=1"
    assert row["n_holds"] == 1 and row["n_measured"] == 2
    per.pop("chord_side=1")
    assert claims.survival(qual, per)[0]["survives"] is True


def test_every_claim_decides_on_empty_measurements():
    rows = claims.decide(claims.CLAIMS, {})
    assert len(rows) == len(claims.CLAIMS)
    assert all(r["verdict"] in claims.VERDICTS for r in rows)
    assert {r["id"] for r in rows} >= set(claims.QUALITATIVE)
