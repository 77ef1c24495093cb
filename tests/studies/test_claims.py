"""studies.claims: the verdict rules on synthetic typed measurements (known answers)."""
import math
from dataclasses import replace

import pytest

from ocp.analysis import Analysis
from studies import claims, paper
from studies.claims import NOT, NOT_MEASURED, PARTLY, REPRODUCED
from studies.measurements import (CategoryMeasures, Measurements, OptimumMeasures, TableIIMeasures,
                                  TransientMeasures, UnknownMeasurement)


def _one(claim_id, m):
    c = next(c for c in claims.CLAIMS if c.id == claim_id)
    return claims.decide([c], m)[0]


def _halves(mean_1, mean_2, case="R3"):
    return Measurements(transients={case: TransientMeasures(mean_1=mean_1, mean_2=mean_2, status="ok")})


def _at21(min_lift=math.nan, **by_category):
    """Measurements with one optimum per category at C_in 21: {"A": dict(PL=...), ...}."""
    return Measurements(categories={c: CategoryMeasures(optima={21.0: OptimumMeasures(status="ok", **o)})
                                    for c, o in by_category.items()}, min_lift=min_lift)


def _means(min_lift=math.nan, **by_category):
    """Measurements with category means: {"A": dict(mean_PL_L1=..., mean_PL=...), ...}."""
    return Measurements(categories={c: CategoryMeasures(**v) for c, v in by_category.items()}, min_lift=min_lift)


def test_closeness_bands():
    assert claims.closeness(1.05, 1.0) == REPRODUCED
    assert claims.closeness(1.5, 1.0) == PARTLY
    assert claims.closeness(0.4, 1.0) == NOT
    assert claims.closeness(-1.0, 1.0) == NOT
    assert claims.closeness(math.nan, 1.0) == NOT_MEASURED
    assert claims.worst([REPRODUCED, PARTLY]) == PARTLY


def test_lift_in_both_half_strokes_rule():
    assert _one("III.R3_both_halves", _halves(0.1, 0.2))["verdict"] == REPRODUCED
    assert _one("III.R3_both_halves", _halves(0.1, -0.2))["verdict"] == PARTLY
    assert _one("III.R3_both_halves", _halves(-0.1, -0.2))["verdict"] == NOT
    assert _one("III.R3_both_halves", Measurements())["verdict"] == NOT_MEASURED
    assert _one("III.R3_both_halves", _halves(0.1, 0.2, case="R2"))["verdict"] == NOT_MEASURED


def test_table_ii_claim_uses_the_paper_numbers():
    ref = paper.table_ii().loc["R3"]
    assert _one("III.R3", Measurements(table_ii={"R3": TableIIMeasures(ref["L"], ref["PL"])}))["verdict"] == REPRODUCED
    row = _one("III.R3", Measurements(table_ii={"R3": TableIIMeasures(0.09, ref["PL"])}))
    assert row["verdict"] == NOT and "1.56" in row["evidence"]


def test_relaxed_lift_bound_caps_section_iv_claims_at_partly():
    m = _at21(A=dict(PL=0.45), B=dict(PL=0.49))
    assert _one("IV.deviation_improves", replace(m, min_lift=1.0))["verdict"] == REPRODUCED
    relaxed = _one("IV.deviation_improves", replace(m, min_lift=0.08))
    assert relaxed["verdict"] == PARTLY and "min_lift = 0.08" in relaxed["evidence"]
    assert _one("IV.deviation_improves", _at21(1.0, A=dict(PL=0.5), B=dict(PL=0.4)))["verdict"] == NOT


def test_mean_pl_is_decided_under_l_ge_1_only():
    row = _one("IV.mean_PL", _means(0.08, A=dict(mean_PL_L1=math.nan, mean_PL=0.48),
                                    B=dict(mean_PL_L1=math.nan, mean_PL=0.50)))
    assert row["verdict"] == NOT and "no feasible optimum" in row["evidence"] and "+4.2 %" in row["evidence"]
    ok = _one("IV.mean_PL", _means(1.0, A=dict(mean_PL_L1=paper.MEAN_PL["A"]), B=dict(mean_PL_L1=paper.MEAN_PL["B"])))
    assert ok["verdict"] == REPRODUCED


def test_threshold_claim_not_measured_when_not_searched():
    assert _one("IV.C_in_16.8", Measurements())["verdict"] == NOT_MEASURED
    assert _one("IV.C_in_16.8", Measurements(B_threshold_C_in=17.5, B_threshold_status="ok"))["verdict"] == REPRODUCED
    assert _one("IV.C_in_16.8", Measurements(B_threshold_status="searched: failed"))["verdict"] == NOT


def test_survival_names_the_choices_that_break_a_claim():
    qual = [c for c in claims.CLAIMS if c.id == "III.R3_both_halves"]
    per = {"default": _halves(0.1, 0.1), "chord_side=1": _halves(-0.1, -0.1), "x=1": Measurements()}
    row = claims.survival(qual, per)[0]
    assert row["survives"] is False and row["broken_by"] == "chord_side=1" and row["not_measured"] == "x=1"
    assert row["n_holds"] == 1 and row["n_measured"] == 2
    per.pop("chord_side=1")
    assert claims.survival(qual, per)[0]["survives"] is True


def test_every_claim_decides_on_empty_measurements():
    rows = claims.decide(claims.CLAIMS, Measurements())
    assert len(rows) == len(claims.CLAIMS)
    assert all(r["verdict"] in claims.VERDICTS for r in rows)
    assert {r["id"] for r in rows} >= set(claims.QUALITATIVE)


# --------------------------------------------------------------- typed measurements

def test_the_flat_dict_path_is_gone():
    """A flat dict of the old string keys is refused, a misspelt one included: it cannot read as not measured."""
    for flat in ({}, {"B21_max_L": 1.5}, {"B21_max_l": 1.5}):
        with pytest.raises(TypeError, match="Measurements"):
            claims.decide(claims.CLAIMS, flat)
    with pytest.raises(TypeError, match="Measurements"):
        claims.survival(claims.CLAIMS[:1], {"default": {"R3_mean_1": 0.1}})


def test_a_rule_reading_a_field_that_does_not_exist_fails_loudly():
    bad = claims.Claim("x", "III", "typo in a rule", lambda m: (REPRODUCED, str(m.transient("R3").mean1)))
    with pytest.raises(AttributeError):
        claims.decide([bad], _halves(0.1, 0.2))
    wrong_case = claims.Claim("y", "III", "typo in a case", lambda m: (REPRODUCED, str(m.transient("R 3").mean_1)))
    with pytest.raises(UnknownMeasurement):
        claims.decide([wrong_case], _halves(0.1, 0.2))


def test_the_optimum_claims_read_the_optima_by_name():
    f = {"phi_0_deg": 0.001, "psi_0_deg": -0.002, "A_phi1_deg": 56.0, "phi_base_harmonic": 1,
         "psi_base_harmonic": 1, "theta_base_harmonic": 2}
    m = _at21(1.0, A=dict(PL=0.30, fourier=f), B=dict(PL=0.35, max_L=1.5, lift_active=True, fourier=f,
                                                        deviation_amp_deg=6.1))
    by = {r["id"]: r for r in claims.decide(claims.CLAIMS, m)}
    assert by["IV.twice_frequency"]["verdict"] == REPRODUCED and by["IV.on_L1"]["verdict"] == REPRODUCED
    assert by["IV.symmetric"]["verdict"] == REPRODUCED and by["IV.A_phi1"]["verdict"] == REPRODUCED
    assert by["IV.B_deviation"]["verdict"] == REPRODUCED and "6.1 deg" in by["IV.B_deviation"]["evidence"]
    assert by["IV.deviation_improves"]["verdict"] == REPRODUCED
    assert by["IV.k_s_linear"]["verdict"] == NOT_MEASURED  # no line: fewer than 3 optima
    assert by["IV.mean_PL"]["verdict"] == NOT_MEASURED  # the L >= 1 means were not computed
    # the same optima one C_in off: not measured, never a pass
    off = Measurements(categories={c: CategoryMeasures(optima={23.0: m.optimum(c, 21)}) for c in ("A", "B")},
                       min_lift=1.0)
    assert all(claims.decide([c], off)[0]["verdict"] == NOT_MEASURED
               for c in claims.CLAIMS if c.id in ("IV.twice_frequency", "IV.on_L1", "IV.A_phi1", "IV.B_deviation"))


def _optima():
    from ocp.optimize.problem import OptimumResult
    from studies.reproduction import optima_measures
    fourier = {"phi_0_deg": 0.001, "psi_0_deg": -0.002, "A_phi1_deg": 56.0, "phi_base_harmonic": 1,
               "psi_base_harmonic": 1, "theta_base_harmonic": 2, "gamma_phi_deg": -140.0}
    results = [OptimumResult(case=f"B{i}", category="B", C_in=c, method="collocation", status="ok", k_s=2 * c,
                             k_r=4.0, k_d=100.0, PL=0.35, L=1.0, stable=True, deviation_amp_deg=6.1,
                             extra={"max_L": 1.5, "lift_active": True, "fourier": {**fourier, "gamma_phi_deg": -160 + c},
                                    "periodic": _Periodic()})
               for i, c in enumerate((17.0, 21.0, 25.0), start=1)]
    return optima_measures(results, Analysis(), mean_PL_L1=0.35)


class _Periodic:
    success = True


def test_claims_read_what_the_producers_measure():
    from studies.measurements import CycleMeasures
    from studies.reproduction import map_statistics
    stats = map_statistics([dict(k_r=k_r, k_d=k_d, L=0.1 * k_r + 0.001 * k_d, PL=0.2 * k_r, status="ok",
                                 stroke_amp_deg=30.0, rotation_amp_deg=30.0, deviation_min_deg=0.0,
                                 deviation_max_deg=1.0) for k_r in (2.0, 4.0, 6.0) for k_d in (30.0, 50.0)])
    hs = {f"{k}_{i}": 0.1 for k in ("mean", "peak_pos", "early", "late_min", "fraction") for i in (1, 2)}
    m = Measurements(
        table_ii={"R3": TableIIMeasures(1.56, 0.3141)},
        transients={"R3": TransientMeasures(**hs, asymmetry=0.0, effectiveness=0.9, L=1.0, PL=0.3, stroke_amp_deg=72.0,
                                            rotation_amp_deg=64.0, deviation_min_deg=-1.0, deviation_max_deg=8.0,
                                            status="ok")},
        cycles={"R3": CycleMeasures(status="ok", success=True, L=1.5, PL=0.3, stable="True",
                                    max_floquet=0.3, residual=1e-9)},
        map=stats, categories={"B": _optima()}, min_lift=1.0, resonant_k_s=33.92, B_threshold_C_in=16.9,
        B_threshold_status="ok", opt_status="ok")
    assert m.optimum("B", 21.0).row("A_phi1_deg") == 56.0 and m.optimum("B", 21).lift_active is True
    assert m.B.gamma_phi_by_C_in == {17.0: -143.0, 21.0: -139.0, 25.0: -135.0}
    assert m.map.largest_region in (1, 2, 3, 4) and m.map.share[3] == stats.share[3]
    assert m.cycle("R3").stable is True and m.transient("R3").stroke_amp_deg == 72.0
    assert m.optimum("A", 21.0).status == "not optimized" and m.A.mean_PL_L1 is None
    by = {r["id"]: r["verdict"] for r in claims.decide(claims.CLAIMS, m)}
    assert by["IV.phase_lag"] == REPRODUCED and by["IV.twice_frequency"] == REPRODUCED
    assert by["IV.k_s_linear"] == REPRODUCED and by["IV.on_L1"] == REPRODUCED
    assert by["III.R3_periodic"] == REPRODUCED and by["III.R3"] == REPRODUCED
    assert by["IV.mean_PL"] == NOT_MEASURED  # category A's L >= 1 problem was not run
    assert by["IV.C_in_16.8"] == REPRODUCED


def test_mean_pl_not_run_is_not_measured_and_run_without_optimum_is_not():
    assert _one("IV.mean_PL", Measurements())["verdict"] == NOT_MEASURED
    assert _one("IV.mean_PL", _means(A=dict(mean_PL_L1=math.nan), B=dict(mean_PL_L1=0.35)))["verdict"] == NOT


def test_claims_side_by_side_have_a_column_per_reading():
    per = {"paper-implied": _halves(0.1, 0.2), "literal": _halves(-0.1, -0.2)}
    rows = claims.decide_readings(claims.CLAIMS, per)
    assert [r["id"] for r in rows] == [c.id for c in claims.CLAIMS]
    row = next(r for r in rows if r["id"] == "III.R3_both_halves")
    assert row["verdict paper-implied"] == REPRODUCED and row["verdict literal"] == NOT
    assert "-0.1" in row["evidence literal"]
    counts = claims.verdict_counts(rows, "literal")
    assert set(counts) == set(claims.VERDICTS) and sum(counts.values()) == len(claims.CLAIMS)
    assert counts == claims.verdict_counts(claims.decide(claims.CLAIMS, per["literal"]))
