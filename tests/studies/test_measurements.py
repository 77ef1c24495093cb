"""studies.measurements: named fields (a typo raises), explicit not-measured defaults, flatten and its inverse."""
import io
import math

import numpy as np
import pandas as pd
import pytest

from ocp.analysis import Analysis
from ocp.optimize.problem import OptimumResult
from studies.measurements import (REGIONS, CategoryMeasures, CycleMeasures, MapStatistics, Measurements,
                                  OptimumMeasures, TableIIMeasures, TransientMeasures, UnknownMeasurement, flatten)
from studies.reproduction import map_statistics, optima_measures, section_iv_measures


class _Orbit:
    success = True


def _result(C_in, k_s, status="ok", fourier=True):
    f = {"phi_0_deg": 0.001, "A_phi1_deg": 56.0, "phi_base_harmonic": 1, "gamma_phi_deg": -160.0 + C_in}
    extra = {"max_L": 1.5, "lift_active": True}
    if fourier:
        extra.update(fourier=f, periodic=_Orbit())
    return OptimumResult(case="B3", category="B", C_in=C_in, method="collocation", status=status, k_s=k_s, k_r=4.0,
                         k_d=100.0, PL=0.35 if status == "ok" else 9.0, L=1.0, stable=True, deviation_amp_deg=6.1,
                         extra=extra)


def _map():
    return map_statistics([dict(k_r=k_r, k_d=k_d, L=0.1 * k_r + 0.001 * k_d, PL=0.2 * k_r, status="ok",
                                stroke_amp_deg=30.0, rotation_amp_deg=30.0, deviation_min_deg=0.0,
                                deviation_max_deg=1.0) for k_r in (2.0, 4.0, 6.0) for k_d in (30.0, 50.0)])


def _measurements() -> Measurements:
    """Every kind of measurement, made by the producers where they are pure functions."""
    hs = {f"{k}_{i}": 0.1 * i for k in ("mean", "peak_pos", "early", "late_min", "fraction") for i in (1, 2)}
    results = [_result(17.0, 34.0), _result(21.0, 43.0), _result(25.0, 50.0, fourier=False),
               _result(27.0, 500.0, status="infeasible: max L = 0.2 < 1")]
    return Measurements(
        table_ii={"R1": TableIIMeasures(), "R2": TableIIMeasures(0.12, 0.07), "R3": TableIIMeasures(1.2, 0.3),
                  "R4": TableIIMeasures(0.5, 0.1)},
        transients={"R1": TransientMeasures(status="failed: left the model's range: stroke 251 deg"),
                    "R3": TransientMeasures(**hs, asymmetry=0.3, effectiveness=0.8, L=1.2, PL=0.3, stroke_amp_deg=72.0,
                                            rotation_amp_deg=64.0, deviation_min_deg=-1.0, deviation_max_deg=8.0,
                                            status="ok")},
        cycles={"R3": CycleMeasures(status="ok", success=True, L=1.1, PL=0.3, stable=None,
                                    max_floquet=0.4, residual=1e-9)},
        map=_map(), categories={"B": optima_measures(results, Analysis(), mean_PL_L1=0.35),
                                "A": optima_measures(results[:2], Analysis())},
        resonant_k_s=33.92, min_lift=1.0, B_threshold_C_in=16.9, B_threshold_status="ok", opt_status="ok")


def _same(a: dict, b: dict):
    assert list(a) == list(b)
    for k in a:
        x, y = a[k], b[k]
        assert x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)), k


# ---------------------------------------------------------------- named, not strings

def test_a_misspelt_field_raises_attribute_error():
    m = _measurements()
    with pytest.raises(AttributeError):
        m.optimum("B", 21).max_l
    with pytest.raises(AttributeError):
        m.map.shares
    with pytest.raises(AttributeError):
        m.transient("R3").mean1
    with pytest.raises(AttributeError):
        m.B.k_s_slop


@pytest.mark.parametrize("read", [lambda m: m.transient("R5"), lambda m: m.case("r3"), lambda m: m.cycle("R3 "),
                                  lambda m: m.category("C"), lambda m: m.optimum("b", 21),
                                  lambda m: m.optimum("B", 21).row("A_phi_1_deg"), lambda m: m.map.share[5],
                                  lambda m: m.map.share["3"]])
def test_a_misspelt_case_category_region_or_row_raises(read):
    with pytest.raises(KeyError):
        read(_measurements())
    assert issubclass(UnknownMeasurement, KeyError)


def test_unknown_names_are_refused_when_built():
    with pytest.raises(UnknownMeasurement, match="R5"):
        Measurements(table_ii={"R5": TableIIMeasures()})
    with pytest.raises(UnknownMeasurement, match="C"):
        Measurements(categories={"C": CategoryMeasures()})
    with pytest.raises(UnknownMeasurement, match="region"):
        MapStatistics(share={5: 0.1})
    with pytest.raises(TypeError):
        TransientMeasures(mean1=0.1)


def test_not_measured_is_explicit():
    m = Measurements()
    assert m.map is None and m.opt_status is None and m.A.mean_PL is None and m.B.k_s_slope is None
    assert math.isnan(m.case("R3").L) and m.transient("R3").status == "not run" and m.cycle("R3").success is None
    o = m.optimum("B", 21)
    assert o.status == "not optimized" and math.isnan(o.max_L) and o.deviation_amp_deg is None
    assert math.isnan(o.row("A_phi1_deg"))
    assert flatten(m) == {}


def test_fields_are_coerced_to_their_types():
    c = CycleMeasures(success=np.bool_(True), stable="False", max_floquet=np.float64(0.5), L=None)
    assert c.success is True and c.stable is False and type(c.max_floquet) is float and math.isnan(c.L)
    assert CycleMeasures(stable=math.nan).stable is None
    assert MapStatistics(largest_region=np.int64(3)).largest_region == 3
    with pytest.raises(ValueError, match="TableIIMeasures.L must be float"):
        TableIIMeasures(L="high")


# ------------------------------------------------------------------------- flatten

def test_flatten_names_are_the_sensitivity_tables_columns():
    flat = flatten(_measurements())
    names = list(flat)
    assert names[:4] == ["resonant_k_s", "L_R1", "PL_R1", "R1_status"]  # a failed transient: its status only
    assert names[4:7] == ["L_R2", "PL_R2", "L_R3"]  # R2 has no transient here
    assert names[names.index("PL_R3") + 1:names.index("PL_R3") + 4] == ["R3_mean_1", "R3_peak_pos_1", "R3_early_1"]
    assert [f"map_share_{r}" for r in REGIONS] == [n for n in names if n.startswith("map_share_")]
    b21 = [n[4:] for n in names if n.startswith("B21_")]
    assert b21 == ["status", "max_L", "PL", "L", "k_s", "k_r", "k_d", "lift_active", "phi_0_deg", "A_phi1_deg",
                   "phi_base_harmonic", "gamma_phi_deg", "deviation_amp_deg"]
    assert [n[4:] for n in names if n.startswith("B25_")][-1] == "lift_active"  # no orbit: no Fourier rows
    assert "B_k_s_slope" in flat and "A_k_s_slope" not in flat  # 3 feasible optima in B, 2 in A
    assert flat["B_gamma_phi_by_C_in"] == {17.0: -143.0, 21.0: -139.0}
    assert names[-4:] == ["mean_PL_B_L1", "B_threshold_C_in", "B_threshold_C_in_status", "opt_status"]
    assert flat["map_share_3"] == _measurements().map.share[3] and flat["B21_max_L"] == 1.5
    assert flat["B27_status"].startswith("infeasible") and math.isnan(flat["B27_PL"])


def test_flatten_round_trip():
    m = _measurements()
    flat = flatten(m)
    back = Measurements.from_flat(flat)
    _same(flatten(back), flat)
    assert back.optimum("B", 21) == m.optimum("B", 21) and back.transient("R3") == m.transient("R3")
    assert back.map.share == m.map.share and back.B.gamma_phi_by_C_in == m.B.gamma_phi_by_C_in
    # through a CSV file, as the sensitivity table stores it (mappings left out, text read back)
    row = {k: v for k, v in flat.items() if not isinstance(v, dict)}
    csv = pd.read_csv(io.StringIO(pd.DataFrame([row]).to_csv(index=False))).iloc[0].to_dict()
    again = Measurements.from_flat(csv)
    assert again.optimum("B", 21).lift_active is True and again.cycle("R3").stable is None
    assert again.map.largest_region == m.map.largest_region and again.B.k_s_slope == pytest.approx(m.B.k_s_slope)
    assert again.transient("R1").status == m.transient("R1").status
    _same({k: v for k, v in flatten(again).items() if not isinstance(v, dict)}, row)


def test_section_iv_measurements_flatten_and_come_back():
    f = [_result(21.0, 43.0)]
    m = section_iv_measures({"A": f, "B": f}, {}, Analysis(), 5, 0.08)
    back = Measurements.from_flat(flatten(m))
    assert back.min_lift == 1.0 and back.A.mean_PL_L1 == 0.35 and back.optimum("B", 21).PL == 0.35
    _same(flatten(back), flatten(m))


@pytest.mark.parametrize("key", ["R3_mean1", "B21_max_l", "mean_PL_A_l1", "map_largst_region", "R3_cycle_stabel",
                                 "B21_A_phi_deg", "resonant_ks", "A_k_s_slop", "L_R5", "map_share_5"])
def test_from_flat_refuses_a_misspelt_name(key):
    with pytest.raises(UnknownMeasurement):
        Measurements.from_flat({key: 1.0})


def test_flatten_takes_measurements_only():
    with pytest.raises(TypeError, match="Measurements"):
        flatten({"L_R3": 1.0})
    assert OptimumMeasures(fourier={"A_phi1_deg": "56.5"}).row("A_phi1_deg") == 56.5
