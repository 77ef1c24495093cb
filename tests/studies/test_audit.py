"""studies.audit: the energy bound in closed form, the paper's cases under both readings, units, tables."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy import integrate

from dynamics import Conventions, Morphology
from dynamics.morphology import G_ACCEL
from studies import audit
from studies.audit import (AuditCase, as_case, audit_frame, audit_markdown, drive_torque, harmonic_mean_power,
                       max_mean_power, paper_cases, paper_power, phase_audit, power_audit)

MORPH = Morphology.fruit_fly()
OMEGA = 2 * math.pi * MORPH.f


def _mean_power(tau_0, phi_dot, n=20001):
    """Cycle mean of tau_0 sin(w t) phi'(t) by Simpson's rule over one period [W]."""
    t = np.linspace(0.0, 1.0 / MORPH.f, n)
    return integrate.simpson(tau_0 * np.sin(OMEGA * t) * phi_dot(t), x=t) * MORPH.f


# ------------------------------------------------------------------ the bound in closed form

def test_stroke_velocity_in_phase_with_the_torque_meets_the_bound():
    tau_0, Phi = 5e-8, math.radians(72.2)
    # phi = Phi sin(w t - pi/2): phi' = Phi w cos(w t - pi/2) = Phi w sin(w t), in phase
    P = _mean_power(tau_0, lambda t: Phi * OMEGA * np.cos(OMEGA * t - math.pi / 2))
    assert P == pytest.approx(max_mean_power(tau_0, Phi, OMEGA), rel=1e-10)
    assert P == pytest.approx(harmonic_mean_power(tau_0, Phi, -math.pi / 2, OMEGA, "sin"), rel=1e-10)


def test_a_60_degree_lag_delivers_cos_60_of_the_bound():
    tau_0, Phi = 5e-8, math.radians(55.0)
    lag = math.radians(60.0)
    P = _mean_power(tau_0, lambda t: Phi * OMEGA * np.cos(OMEGA * t - math.pi / 2 - lag))
    assert P / max_mean_power(tau_0, Phi, OMEGA) == pytest.approx(0.5, rel=1e-10)


@pytest.mark.parametrize("basis", ["sin", "cos"])
def test_only_the_first_harmonic_carries_power(basis):
    """Higher harmonics of any size add nothing, so the first-harmonic bound holds for any stroke."""
    tau_0, A1, g1 = 3e-8, 0.9, math.radians(-144.9)
    dtrig = (lambda x: np.cos(x)) if basis == "sin" else (lambda x: -np.sin(x))

    def phi_dot(t):
        x = OMEGA * t
        out = A1 * OMEGA * dtrig(x + g1)
        for n, (a, g) in {2: (0.3, 0.4), 3: (0.5, -1.0), 5: (0.2, 2.0)}.items():
            out = out + n * a * OMEGA * dtrig(n * x + g)
        return out

    P = _mean_power(tau_0, phi_dot)
    assert P == pytest.approx(harmonic_mean_power(tau_0, A1, g1, OMEGA, basis), rel=1e-9)
    assert P <= max_mean_power(tau_0, A1, OMEGA)
    with pytest.raises(ValueError, match="basis"):
        harmonic_mean_power(tau_0, A1, g1, OMEGA, "tan")


# ------------------------------------------------------------------ units and the paper's numbers

def test_units_by_hand():
    # Table I: I_xx = 6.77e-6 g mm^2 = 6.77e-15 kg m^2, f = 240 Hz; body 2 mg
    I_xx = 6.77e-6 * 1e-3 * 1e-6
    assert drive_torque(21.0, "literal") == pytest.approx(21.0 * I_xx * 240.0 ** 2, rel=1e-12)  # N m
    assert drive_torque(21.0, "paper-implied") == pytest.approx(21.0 * I_xx * 240.0 * (2 * math.pi * 240.0),
                                                                rel=1e-12)  # C_in I_xx f omega
    assert drive_torque(21.0, Conventions.reading("literal")) == drive_torque(21.0, "literal")
    # N per wing / (s/m) = W
    assert paper_power(1.56, 0.3141) == pytest.approx(1.56 * 2e-6 * G_ACCEL / 2 / 0.3141, rel=1e-12)
    assert paper_power(1.56, 0.3141, lift_wings=1) == pytest.approx(2 * paper_power(1.56, 0.3141), rel=1e-12)
    # N m x rad x rad/s = W
    assert max_mean_power(2.0, 0.5, 100.0) == 50.0


def test_dimensions_scale_with_frequency():
    """P_max goes as f^3 under both readings (tau_0 ~ f^2 or f omega, times omega); P_paper does not
    depend on f: the audit is dimensionally consistent."""
    case = [("x", 21.0, 60.0, 1.0, 0.3)]
    a, b = power_audit(case)[0], power_audit(case, MORPH.with_(f=480.0))[0]
    assert b["P_paper_W"] == a["P_paper_W"]
    for s in ("literal", "paper_implied"):
        assert b[f"P_max_W_{s}"] == pytest.approx(8 * a[f"P_max_W_{s}"], rel=1e-12)


@pytest.fixture(scope="module")
def rows():
    return {r["case"]: r for r in power_audit()}


def test_paper_cases_are_table_ii_and_table_iv():
    cases = paper_cases()
    assert [c.name for c in cases] == ["R1", "R2", "R3", "R4"] + [f"A{i}" for i in range(1, 7)] + \
        [f"B{i}" for i in range(1, 7)]
    by = {c.name: c for c in cases}
    r3 = by["R3"]
    assert (r3.C_in, r3.stroke_amp_deg, r3.L, r3.PL, r3.amplitude) == (21.0, 72.2, 1.56, 0.3141, "half_peak_to_peak")
    assert all(by[n].amplitude == "not_given" and math.isnan(by[n].stroke_amp_deg) for n in ("R1", "R2", "R4"))
    assert by["A3"].C_in == 21.0 and by["A3"].stroke_amp_deg == 55.76 and by["A3"].gamma_phi_deg == -144.90
    for c in cases[4:]:
        assert c.amplitude == "first_harmonic" and c.L == 1.0
        assert c.PL == {"A": 0.3306, "B": 0.3541}[c.name[0]]
        assert "L = 1" in c.L_PL_source and "mean" in c.L_PL_source


def test_r3_is_impossible_under_the_literal_drive(rows):
    r3 = rows["R3"]
    assert r3["P_paper_W"] == pytest.approx(paper_power(1.56, 0.3141), rel=1e-15)
    P_max = max_mean_power(drive_torque(21.0, "literal"), math.radians(72.2), OMEGA)
    assert r3["P_max_W_literal"] == pytest.approx(P_max, rel=1e-15)
    assert r3["ratio_literal"] == pytest.approx(r3["P_paper_W"] / P_max, rel=1e-15)
    assert r3["ratio_literal"] > 1
    assert r3["verdict_literal"] == f"impossible: needs {r3['ratio_literal']:.1f} times the bound"
    # even a square-wave stroke of that half peak-to-peak (first harmonic 4/pi larger) would not do
    assert r3["ratio_floor_literal"] == pytest.approx(r3["ratio_literal"] * math.pi / 4, rel=1e-15)
    assert r3["ratio_floor_literal"] > 1


def test_the_readings_ratios_differ_by_exactly_2pi(rows):
    for name, r in rows.items():
        assert r["tau0_Nm_paper_implied"] == pytest.approx(2 * math.pi * r["tau0_Nm_literal"], rel=1e-15)
        assert r["Phi_needed_deg_literal"] == pytest.approx(2 * math.pi * r["Phi_needed_deg_paper_implied"],
                                                            rel=1e-14)
        if r["amplitude"] != "not_given":
            assert r["ratio_literal"] == pytest.approx(2 * math.pi * r["ratio_paper_implied"], rel=1e-14), name
    r3 = rows["R3"]
    assert r3["verdict_paper_implied"] == ("possible" if r3["ratio_paper_implied"] <= 1
                                           else f"impossible: needs {r3['ratio_paper_implied']:.1f} times the bound")


def test_verdicts_follow_the_ratio(rows):
    for r in rows.values():
        for s in ("literal", "paper_implied"):
            v, ratio = r[f"verdict_{s}"], r[f"ratio_{s}"]
            if r["amplitude"] == "not_given":
                assert math.isnan(ratio) and math.isnan(r[f"P_max_W_{s}"])
                needed = r[f"Phi_needed_deg_{s}"]
                assert v.startswith("impossible") == (needed > audit.MAX_FIRST_HARMONIC_DEG)
                assert v.startswith(("impossible: needs a stroke amplitude", "undecided: possible only if"))
            else:
                assert (v == "possible") == (ratio <= 1)
                # the needed amplitude is the one that makes the bound equal P_paper
                assert r[f"Phi_needed_deg_{s}"] == pytest.approx(ratio * r["Phi_deg"], rel=1e-12)


def test_phase_audit_is_exact_and_reading_scaled():
    ph = phase_audit()
    assert [r["case"] for r in ph] == [f"{c}{i}" for c in "AB" for i in range(1, 7)]
    for r in ph:
        tau = drive_torque(r["C_in"], "paper-implied")
        A, g = math.radians(r["A_phi1_deg"]), math.radians(r["gamma_phi_deg"])
        assert r["P_delivered_W_paper_implied_cos"] == pytest.approx(-0.5 * tau * A * OMEGA * math.cos(g), rel=1e-14)
        assert r["P_delivered_W_paper_implied_sin"] == pytest.approx(-0.5 * tau * A * OMEGA * math.sin(g), rel=1e-14)
        for basis in ("sin", "cos"):
            assert r[f"ratio_literal_{basis}"] == pytest.approx(2 * math.pi * r[f"ratio_paper_implied_{basis}"],
                                                                rel=1e-14)
    # Table II has no phases
    assert phase_audit([("R3", 21.0, 72.2, 1.56, 0.3141)]) == []


# ------------------------------------------------------------------ inputs and outputs

def test_cases_as_tuples_and_bad_cases():
    c = as_case(("R3", 21, 72.2, 1.56, 0.3141))
    assert c == AuditCase("R3", 21.0, 72.2, 1.56, 0.3141, "half_peak_to_peak")
    assert as_case(("R1", 21, None, 1.35, 0.1573)).amplitude == "not_given"
    assert as_case(c) is c
    with pytest.raises(ValueError, match="PL"):
        as_case(("x", 21, 72.2, 1.0, 0.0))
    with pytest.raises(ValueError, match="amplitude"):
        AuditCase("x", 21.0, 72.2, 1.0, 0.3, "rms")
    with pytest.raises(ValueError, match="not_given"):
        AuditCase("x", 21.0, math.nan, 1.0, 0.3, "first_harmonic")
    with pytest.raises(ValueError, match="unknown reading"):
        power_audit([c], readings=("exact",))


def test_the_audit_runs_no_model():
    assert not hasattr(audit, "build_model") and not hasattr(audit, "Simulator")


def test_frame_and_markdown(rows):
    df = audit_frame()
    assert isinstance(df, pd.DataFrame) and len(df) == 16 and list(df["case"]) == list(rows)
    for col in audit.AUDIT_MD_COLUMNS:
        assert col in df.columns
    md = audit_markdown()
    lines = md.splitlines()
    assert lines[0].startswith("| case | C_in | Phi_deg |") and lines[1].startswith("|---|")
    for name in rows:
        assert any(line.startswith(f"| {name} |") for line in lines), name
    assert f"impossible: needs {rows['R3']['ratio_literal']:.1f} times the bound" in md
    assert "category A mean" in md and "ratio_paper_implied_cos" in md
