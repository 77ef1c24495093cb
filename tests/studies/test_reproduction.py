"""studies.reproduction: one-at-a-time choices, wingbeat measurements, scale fits, tables (known answers)."""
import math

import numpy as np
import pytest

from dynamics import Conventions
from ocp.analysis import Analysis, reading
from ocp.optimize.problem import OptimumResult
from studies.measurements import REGIONS, Measurements, TableIIMeasures
from studies.reproduction import (SCALE_VARIANTS, asymmetry, beside, fit_log_scale, force_effectiveness, half_strokes,
                                  map_statistics, one_at_a_time, optima_measures, rms_log_error, run_sensitivity,
                                  scaled_params, table_ii_max_change, table_ii_shift)


def _differing(a, b) -> list[str]:
    return [n for n in a.field_names() if getattr(a, n) != getattr(b, n)]


def test_one_at_a_time_flips_exactly_one_field_and_covers_every_alternative():
    base, an = Conventions(), Analysis(fourier_basis="sin")
    choices = one_at_a_time(base, analysis=an)
    assert choices[0].label == "default" and (choices[0].conventions, choices[0].analysis) == (base, an)
    expected = sum(len(v) - 1 for v in [*Conventions.choices().values(), *Analysis.choices().values()]) + 1
    assert len(choices) == 1 + expected  # + smoothing 0
    seen = set()
    for ch in choices[1:]:
        assert _differing(ch.conventions, base) + _differing(ch.analysis, an) == [ch.name]
        flipped = ch.conventions if ch.name in Conventions.field_names() else ch.analysis
        original = base if ch.name in Conventions.field_names() else an
        assert getattr(flipped, ch.name) == ch.value != getattr(original, ch.name)
        seen.add((ch.name, ch.value))
    for cls, ref in ((Conventions, base), (Analysis, an)):
        for name, allowed in cls.choices().items():
            for v in allowed:
                if v != getattr(ref, name):
                    assert (name, v) in seen
    assert ("smoothing", 0.0) in seen
    assert len({c.label for c in choices}) == len(choices)


def test_one_at_a_time_skips_an_extra_flip_equal_to_the_base():
    base = Conventions(smoothing=0.0)
    assert all(c.name != "smoothing" for c in one_at_a_time(base))


def test_run_sensitivity_returns_a_row_per_choice_and_keeps_refusals():
    choices = one_at_a_time()

    def measure(conv, analysis):
        if analysis.amplitude_definition == "first_harmonic":
            raise ValueError("the optimizer bounds half peak-to-peak amplitudes only")
        return Measurements(table_ii={"R3": TableIIMeasures(L=analysis.lift_wings)})

    rows = run_sensitivity(choices, measure)
    assert [r.choice for r in rows] == choices
    by = {r.choice.label: r for r in rows}
    assert by["lift_wings=1"].measured.case("R3").L == 1 and by["default"].measured.case("R3").L == 2
    refused = by["amplitude_definition=first_harmonic"]
    assert refused.status.startswith("refused: the optimizer") and refused.measured is None
    assert all(r.status == "ok" for c, r in by.items() if c != "amplitude_definition=first_harmonic")
    # the table's rows: bookkeeping, the flattened measurements, status and wall time
    flat = by["lift_wings=1"].flat()
    assert list(flat) == ["choice", "field", "value", "L_R3", "PL_R3", "status", "wall_s"]
    assert (flat["choice"], flat["field"], flat["value"], flat["L_R3"]) == ("lift_wings=1", "lift_wings", 1, 1.0)
    assert list(refused.flat()) == ["choice", "field", "value", "status", "wall_s"]


def _ramps(n=400):
    """dphi = cos(2 pi t): half 1 (dphi >= 0) from t = 0.75; lift ramps 0 -> 2 in it, 0 -> -1 in half 2."""
    t = (np.arange(n) + 0.5) / n  # no sample on a reversal
    dphi = np.cos(2 * np.pi * t)
    tau = (t - 0.75) % 1.0
    lift = np.where(tau < 0.5, 2 * tau / 0.5, -(tau - 0.5) / 0.5)
    return dphi, lift


def test_half_strokes_of_known_ramps():
    dphi, lift = _ramps()
    hs = half_strokes(dphi, lift)
    assert hs["fraction_1"] == pytest.approx(0.5, abs=0.01) and hs["fraction_2"] == pytest.approx(0.5, abs=0.01)
    assert hs["mean_1"] == pytest.approx(1.0, abs=0.02)
    assert hs["mean_2"] == pytest.approx(-0.5, abs=0.02)
    assert hs["peak_pos_1"] == pytest.approx(1.0, abs=0.02)   # increasing: peak at the end
    assert hs["peak_pos_2"] == pytest.approx(0.0, abs=0.02)   # decreasing: peak at the start
    assert hs["early_1"] == pytest.approx(0.5, abs=0.02)      # mean of the ramp's first half
    assert hs["late_min_1"] == pytest.approx(1.5, abs=0.02)   # last quarter starts at 1.5
    assert hs["late_min_2"] == pytest.approx(-1.0, abs=0.02)


def test_half_strokes_do_not_depend_on_where_the_samples_start():
    dphi, lift = _ramps()
    a = half_strokes(dphi, lift)
    b = half_strokes(np.roll(dphi, 37), np.roll(lift, 37))
    for k in a:
        assert b[k] == pytest.approx(a[k], abs=1e-12)


def test_half_strokes_without_reversal_are_nan_and_bad_shapes_raise():
    hs = half_strokes(np.ones(10), np.ones(10))
    assert all(math.isnan(v) for v in hs.values())
    with pytest.raises(ValueError, match="same length"):
        half_strokes(np.ones(10), np.ones(9))


def test_asymmetry_and_force_effectiveness_closed_forms():
    assert asymmetry(1.0, 1.0) == 0.0
    assert asymmetry(1.0, 0.0) == 1.0
    assert asymmetry(3.0, 1.0) == pytest.approx(0.5)
    vertical = np.vstack([np.zeros(5), np.zeros(5), np.full(5, 2.0)])
    horizontal = np.vstack([np.full(5, 2.0), np.zeros(5), np.zeros(5)])
    assert force_effectiveness(vertical) == pytest.approx(1.0)
    assert force_effectiveness(horizontal) == pytest.approx(0.0)
    diagonal = np.vstack([np.ones(5), np.zeros(5), np.ones(5)])
    assert force_effectiveness(diagonal) == pytest.approx(1 / math.sqrt(2))


def _map_rows():
    rows = []
    for i, k_r in enumerate((2.0, 4.0, 6.0)):
        for j, k_d in enumerate((30.0, 50.0)):
            L = 0.1 * (i + 1) + 0.01 * j
            rows.append(dict(k_r=k_r, k_d=k_d, L=L, PL=2 * L + 0.1, status="ok", stroke_amp_deg=30.0,
                             rotation_amp_deg=30.0, deviation_min_deg=0.0, deviation_max_deg=1.0))
    return rows


def test_map_statistics_correlation_and_maxima():
    st = map_statistics(_map_rows())
    assert st.L_PL_corr == pytest.approx(1.0)
    assert (st.L_max_k_r, st.L_max_k_d) == (6.0, 50.0)
    assert (st.PL_max_k_r, st.PL_max_k_d) == (6.0, 50.0)
    assert st.n_ok == 6 and st.largest_region in (1, 2, 3, 4)
    assert tuple(st.share) == REGIONS and sum(st.share.values()) == pytest.approx(1.0)


def test_map_statistics_below_three_ok_cases_has_no_maxima_and_no_map_no_region():
    two = map_statistics(_map_rows()[:2])
    assert two.n_ok == 2 and math.isnan(two.L_PL_corr) and two.L_max_k_r is None
    empty = map_statistics([])
    assert empty.largest_region is None and empty.n_ok == 0 and all(math.isnan(v) for v in empty.share.values())


def test_rms_log_error_known_values():
    paper = [(1.0, 0.5), (2.0, 0.1)]
    assert rms_log_error(paper, paper) == 0.0
    e = math.e
    assert rms_log_error([(e, 0.5 * e), (2 / e, 0.1 / e)], paper) == pytest.approx(1.0)
    # a failed or negative value is a large error, never a pass
    assert rms_log_error([(-1.0, 0.5), (2.0, math.nan)], paper) > 5
    with pytest.raises(ValueError, match="same shape"):
        rms_log_error([(1.0, 1.0)], paper)


@pytest.mark.parametrize("true_scale", [0.7, 3.7, 21.0])
def test_fit_log_scale_recovers_a_known_scale(true_scale):
    fit = fit_log_scale(lambda s: (math.log(s) - math.log(true_scale)) ** 2 + 0.25, (0.25, 64.0), xatol=1e-5)
    assert fit.scale == pytest.approx(true_scale, rel=1e-3)
    assert fit.error == pytest.approx(0.25, abs=1e-6)
    assert fit.status == "ok"
    assert fit.n_evaluations == len(fit.history)


def test_fit_log_scale_finds_the_better_of_two_basins_and_flags_a_bound():
    # two minima: 0.5 (depth 0.3) and 10 (depth 0.1); the scan must pick the deeper one
    f = lambda s: min((math.log(s / 0.5)) ** 2 + 0.3, (math.log(s / 10.0)) ** 2 + 0.1)  # noqa: E731
    assert fit_log_scale(f, (0.25, 64.0), n_scan=9, xatol=1e-5).scale == pytest.approx(10.0, rel=1e-3)
    edge = fit_log_scale(lambda s: -math.log(s), (0.25, 64.0))
    assert edge.status == "at bound" and edge.scale == pytest.approx(64.0, rel=1e-2)
    with pytest.raises(ValueError, match="bounds"):
        fit_log_scale(lambda s: s, (2.0, 1.0))


def test_scaled_params_variants():
    p = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
    assert scaled_params(p, "C_in", 2.0) == {**p, "C_in": 42.0}
    assert scaled_params(p, "inertia", 2.0) == {k: 2 * v for k, v in p.items()}
    assert scaled_params(p, "aero", 2.0) == p
    assert set(SCALE_VARIANTS) == {"C_in", "inertia", "aero"}
    with pytest.raises(ValueError, match="variant"):
        scaled_params(p, "mass", 2.0)


def test_beside_differences_are_ours_minus_paper():
    df = beside([dict(section="II", quantity="L R3", paper=1.56, ours=0.09),
                 dict(section="II", quantity="x", paper=0.0, ours=1.0, unit="s/m", note="n")])
    assert df.loc[0, "difference"] == pytest.approx(0.09 - 1.56)
    assert df.loc[0, "ratio"] == pytest.approx(0.09 / 1.56)
    assert math.isnan(df.loc[1, "ratio"]) and df.loc[1, "unit"] == "s/m"


def _table(values: dict) -> Measurements:
    """Measurements of Table II from {case: (L, PL)}."""
    return Measurements(table_ii={c: TableIIMeasures(L, PL) for c, (L, PL) in values.items()})


def test_table_ii_shift_is_the_rms_log_change():
    base = {c: (v, v) for c, v in zip(("R1", "R2", "R3", "R4"), (1.0, 2.0, 3.0, 4.0))}
    ref = _table(base)
    moved = _table({c: (L * math.exp(0.1), PL * math.exp(0.1)) for c, (L, PL) in base.items()})
    assert table_ii_shift(moved, ref) == pytest.approx(0.1)
    assert table_ii_shift(ref, ref) == 0.0
    assert math.isnan(table_ii_shift(_table({**base, "R1": (-1.0, 1.0)}), ref))
    assert math.isnan(table_ii_shift(None, ref))  # a refused choice measured nothing


def test_optima_measures_fits_k_s_and_means_only_feasible_optima():
    results = [OptimumResult(case=f"B{i}", category="B", C_in=c, method="collocation", status="ok", k_s=2 * c + 1,
                             k_r=4.0, k_d=100.0, PL=0.4 + 0.01 * i, L=0.08, extra={"max_L": 0.1 * c})
               for i, c in enumerate((17.0, 21.0, 25.0))]
    results.append(OptimumResult(case="B4", category="B", C_in=27.0, method="collocation",
                                 status="infeasible: max L = 0.2 < 1", k_s=500.0, PL=9.0, extra={"max_L": 0.2}))
    m = optima_measures(results, Analysis())
    assert m.k_s_slope == pytest.approx(2.0) and m.k_s_r2 == pytest.approx(1.0)
    assert m.mean_PL == pytest.approx(0.41)
    assert math.isnan(m.at(27).PL) and m.at(27).max_L == 0.2 and m.at(21).max_L == pytest.approx(2.1)
    assert m.at(27).status.startswith("infeasible") and m.at(27).lift_active is None
    assert m.at(19).status == "not optimized" and m.mean_PL_L1 is None
    assert optima_measures(results[:2], Analysis()).k_s_slope is None  # no line through 2 points


def test_table_ii_max_change_handles_sign_flips():
    base = {c: (1.0, 1.0) for c in ("R1", "R2", "R3", "R4")}
    ref = _table(base)
    assert table_ii_max_change(ref, ref) == (0.0, "L_R1")
    flipped = _table({**base, "R3": (1.0, -1.0), "R2": (1.5, 1.0)})
    assert table_ii_max_change(flipped, ref) == (pytest.approx(2.0), "PL_R3")
    assert math.isnan(table_ii_max_change(_table({**base, "R4": (math.nan, 1.0)}), ref)[0])


# ------------------------------------------------------------- readings side by side

def test_readings_beside_puts_the_primary_first_then_the_other_named_readings():
    from studies.reproduction import readings_beside
    assert [lab for lab, *_ in readings_beside(Conventions())] == ["paper-implied", "paper-pitch", "literal"]
    lit = readings_beside(*reading("literal"))
    assert [lab for lab, *_ in lit] == ["literal", "paper-implied", "paper-pitch"]
    assert lit[1][1:] == reading("paper-implied") and lit[2][1:] == reading("paper-pitch")
    assert lit[0][2] == Analysis(fourier_basis="sin")  # each reading measured in its own basis
    assert readings_beside(*reading("paper-pitch"))[0][1].rotational_coefficient == "thin_airfoil"
    custom = readings_beside(Conventions(), Analysis(lift_wings=1))
    assert [lab for lab, *_ in custom] == ["custom", "paper-implied", "paper-pitch", "literal"]
    assert custom[0][1:] == (Conventions(), Analysis(lift_wings=1))


def _t2(L_R3, stroke):
    import pandas as pd
    return pd.DataFrame([dict(case="R3", L=L_R3, PL=0.3, L_paper=1.56, PL_paper=0.3141, stroke_amp_deg=stroke,
                              rotation_amp_deg=60.0, deviation_min_deg=-1.0, deviation_max_deg=7.0)])


def test_table_ii_beside_has_the_paper_and_a_column_per_reading():
    from studies.reproduction import TABLE_II_QUANTITIES, beside_readings, table_ii_rows
    quoted = {("R3", "stroke_amp_deg"): ("=", 72.2)}
    df = beside_readings({"paper-implied": table_ii_rows(_t2(1.2, 70.0), quoted),
                          "literal": table_ii_rows(_t2(0.09, 25.0), quoted)}, ("case", "quantity"))
    assert list(df["quantity"]) == [q for q, _ in TABLE_II_QUANTITIES]
    row = df.set_index("quantity")
    assert row.loc["L", "paper"] == 1.56 and row.loc["L", "paper-implied"] == 1.2 and row.loc["L", "literal"] == 0.09
    assert row.loc["stroke_amp_deg", "paper"] == 72.2 and row.loc["stroke_amp_deg", "relation"] == "="
    assert math.isnan(row.loc["rotation_amp_deg", "paper"]) and row.loc["rotation_amp_deg", "relation"] == ""
    assert row.loc["PL", "unit"] == "s/m"


def test_beside_readings_leaves_a_row_one_model_lacks_blank():
    from studies.reproduction import beside_readings
    df = beside_readings({"a": [dict(k="x", paper=1.0, ours=2.0)],
                          "b": [dict(k="x", paper=1.0, ours=3.0), dict(k="y", paper=5.0, ours=4.0)]}, ("k",))
    assert list(df["k"]) == ["x", "y"] and list(df["b"]) == [3.0, 4.0]
    assert df.loc[0, "a"] == 2.0 and math.isnan(df.loc[1, "a"]) and df.loc[1, "paper"] == 5.0


def test_line_fit_through_two_points_is_exact_and_has_no_r2():
    from studies.reproduction import line_fit
    two = line_fit([19.0, 21.0], [70.0, 86.0])
    assert two["slope"] == pytest.approx(8.0) and two["intercept"] == pytest.approx(-82.0)
    assert math.isnan(two["r2"]) and two["n"] == 2
    three = line_fit([1.0, 2.0, 3.0, math.nan], [2.0, 4.0, 6.0, 1.0])
    assert three["slope"] == pytest.approx(2.0) and three["r2"] == pytest.approx(1.0) and three["n"] == 3
    flat = line_fit([1.0, 2.0, 3.0], [20.0, 20.0, 20.0])
    assert flat["slope"] == 0.0 and math.isnan(flat["r2"])
    assert math.isnan(line_fit([1.0], [1.0])["slope"])


def _paper_iv():
    import pandas as pd
    return pd.DataFrame({"B2": [55.0, 179.0, -108.0, 0.5], "B3": [56.0, -150.0, -107.0, 9.5]},
                        index=["A_phi1_deg", "gamma_phi_deg", "delta_psi_deg", "delta_theta_deg"])


def _opt(case, C_in, PL, k_s, fourier, status="ok", stable=True, lift_active=True):
    return OptimumResult(case=case, category=case[0], C_in=C_in, method="collocation", status=status, k_s=k_s,
                         k_r=5.0, k_d=100.0, PL=PL, L=1.0, stable=stable,
                         extra={"fourier": fourier, "lift_active": lift_active, "max_L": 1.5})


def test_table_iv_means_wrap_phases_onto_the_papers_branch():
    from studies.reproduction import table_iv_means
    opts = [_opt("B2", 19.0, 0.3, 70.0, {"gamma_phi_deg": -179.0, "A_phi1_deg": 70.0}),
            _opt("B3", 21.0, 0.3, 86.0, {"gamma_phi_deg": -148.0, "A_phi1_deg": 72.0})]
    g = table_iv_means(opts, _paper_iv(), "gamma_phi_deg")
    # -179 is 2 deg past 179; -148 is 2 deg past -150
    assert g["diff"] == pytest.approx(2.0) and g["paper"] == pytest.approx(14.5) and g["ours"] == pytest.approx(16.5)
    a = table_iv_means(opts, _paper_iv(), "A_phi1_deg")
    assert a["ours"] == pytest.approx(71.0) and a["paper"] == pytest.approx(55.5) and a["n"] == 2
    assert table_iv_means([], _paper_iv(), "A_phi1_deg")["n"] == 0


def test_section_iv_rows_count_verified_optima_only():
    from studies.reproduction import section_iv_rows
    from ocp.optimize.threshold import ThresholdResult
    f = {"A_phi1_deg": 70.0, "gamma_phi_deg": -140.0, "delta_psi_deg": -118.0, "delta_theta_deg": -15.0}
    results = {"A": [_opt("A2", 19.0, 0.30, 60.0, f), _opt("A3", 21.0, 0.32, 70.0, f)],
               "B": [_opt("B2", 19.0, 0.33, 70.0, f), _opt("B3", 21.0, 0.9, 99.0, f, stable=False)]}
    thr = {"A": None, "B": ThresholdResult(14.6, (14.1, 14.6), 1.0, (), "ok")}
    rows = section_iv_rows(results, thr, _paper_iv(), {"A": 0.3306, "B": 0.3541}, {"B": 16.8}, 55.0)
    by = {(r["category"], r["quantity"]): r for r in rows}
    assert by[("B", "verified optima / C_in")]["ours"] == "1/2"  # the unstable B3 does not count
    assert by[("A", "verified optima / C_in")]["ours"] == "2/2"
    assert by[("B", "mean PL")]["ours"] == pytest.approx(0.33) and by[("B", "mean PL")]["paper"] == 0.3541
    assert by[("A", "k_s vs C_in: slope")]["ours"] == pytest.approx(5.0)
    assert math.isnan(by[("B", "k_s vs C_in: slope")]["ours"])  # one verified optimum: no line
    assert by[("B", "smallest C_in with max L >= 1")]["ours"] == 14.6
    assert math.isnan(by[("A", "smallest C_in with max L >= 1")]["ours"])
    assert by[("A", "A_phi1 (text)")]["paper"] == 55.0 and by[("A", "A_phi1 (text)")]["ours"] == 70.0
    assert ("A", "delta_theta_deg (Table IV mean)") not in by and ("B", "delta_theta_deg (Table IV mean)") in by
    change = by[("A -> B", "mean PL change (deviation gain)")]
    assert change["ours"] == pytest.approx(100 * (0.33 / 0.31 - 1)) and change["paper"] == pytest.approx(7.11, abs=0.01)


def test_section_iv_measures_decide_on_lift_one_when_both_categories_have_an_optimum():
    from studies.reproduction import lift_one_decides, section_iv_measures
    f = {"A_phi1_deg": 56.0}
    l1 = {"A": [_opt("A3", 21.0, 0.31, 60.0, f)], "B": [_opt("B3", 21.0, 0.33, 70.0, f)]}
    relaxed = {"A": [_opt("A3", 21.0, 0.5, 20.0, f)], "B": [_opt("B3", 21.0, 0.6, 20.0, f)]}
    assert lift_one_decides(l1)
    m = section_iv_measures(l1, {}, Analysis(), 5, 0.08)
    assert m.min_lift == 1.0 and m.optimum("B", 21).PL == 0.33 and m.A.mean_PL_L1 == 0.31
    assert m.B_threshold_status == "not searched" and math.isnan(m.B_threshold_C_in)
    l1["A"] = [_opt("A3", 21.0, math.nan, 60.0, f, status="infeasible: max L = 0.1 < 1", stable=None)]
    assert not lift_one_decides(l1)
    m = section_iv_measures(l1, relaxed, Analysis(), 5, 0.08, searched_threshold=True)
    assert m.min_lift == 0.08 and m.optimum("B", 21).PL == 0.6 and math.isnan(m.A.mean_PL_L1)
    assert m.B_threshold_status == "searched: failed"
    empty = section_iv_measures({}, {}, Analysis(), 5, 0.08)
    assert empty.categories == {} and math.isnan(empty.min_lift)


def test_optima_measures_take_the_optimizers_own_fourier_column():
    class Orbit:
        success = True
    res = _opt("B3", 21.0, 0.33, 70.0, {"A_phi1_deg": 56.5, "phi_0_deg": 0.0, "gamma_phi_deg": -137.0})
    res.extra["periodic"] = Orbit()  # would fail if it were re-analysed
    m = optima_measures([res], Analysis())
    assert m.at(21).row("A_phi1_deg") == 56.5 and m.gamma_phi_by_C_in == {21.0: -137.0}


def test_section_iv_rows_add_the_relaxed_optima_as_extra_rows():
    from studies.reproduction import section_iv_rows
    f = {"A_phi1_deg": 30.0}
    infeasible = dict(status="infeasible: max L = 0.1 < 1", stable=None)
    l1 = {c: [_opt(f"{c}3", 21.0, math.nan, 20.0, f, **infeasible)] for c in ("A", "B")}
    relaxed = {"A": [_opt("A3", 21.0, 0.39, 38.0, f)], "B": [_opt("B3", 21.0, 0.40, 20.0, f)]}
    rows = section_iv_rows(l1, {}, _paper_iv(), {"A": 0.3306, "B": 0.3541}, {}, 55.0, relaxed, 0.08)
    by = {(r["category"], r["quantity"]): r for r in rows}
    assert by[("B", "verified optima / C_in")]["ours"] == "0/1" and math.isnan(by[("B", "mean PL")]["ours"])
    assert by[("B", "EXTRA at min_lift 0.08: verified optima / C_in")]["ours"] == "1/1"
    assert by[("A", "EXTRA at min_lift 0.08: mean PL")]["ours"] == 0.39
    extra = by[("A -> B", "EXTRA at min_lift 0.08: mean PL change")]
    assert extra["ours"] == pytest.approx(100 * (0.40 / 0.39 - 1)) and math.isnan(extra["paper"])
    assert math.isnan(by[("A -> B", "mean PL change (deviation gain)")]["ours"])
    assert not any(r["quantity"].startswith("EXTRA") for r in section_iv_rows(l1, {}, _paper_iv(), {}, {}, 55.0))


def test_an_optimum_off_periodicity_is_not_verified():
    from studies.reproduction import is_verified

    def result(residual):
        r = OptimumResult(case="B4", category="B", C_in=23.0, method="collocation", status="ok", k_s=100.0, k_r=5.0,
                          k_d=57.0, PL=0.48, L=1.0, stable=True)
        if residual is not None:
            r.extra["periodicity_residual"] = residual
        return r

    assert is_verified(result(1e-8)) and is_verified(result(None))
    assert not is_verified(result(0.034))  # the collocation orbit kept when its refinement failed
