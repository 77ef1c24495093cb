"""Fourier fits recover the amplitudes and phases of synthetic signals in both bases."""
import math

import numpy as np
import pytest

from ocp import FourierSeries, fit_fourier
from ocp.fourier import TABLE_IV_ROWS, fourier_table, wrap_deg

AMPS = np.array([0.8, 0.0, 0.25, 0.05, 0.01])
PHASES = np.array([0.3, 0.0, -2.5, 3.0, -0.7])


def _signal(t, basis, constant=0.12, amps=AMPS, phases=PHASES):
    f = np.sin if basis == "sin" else np.cos
    n = np.arange(1, len(amps) + 1)
    return constant + f(2 * np.pi * np.outer(t, n) + phases) @ amps


def _same_angle(a, b):
    return np.allclose(np.cos(a - b), 1.0, atol=1e-12)


@pytest.mark.parametrize("basis", ["sin", "cos"])
@pytest.mark.parametrize("t0", [0.0, 30.0])
def test_recovers_constant_amplitudes_and_phases(basis, t0):
    t = t0 + np.arange(0, 400) / 100.0  # four whole wingbeats, end point excluded
    fit = fit_fourier(t, _signal(t, basis), n_harmonics=5, basis=basis)
    assert isinstance(fit, FourierSeries) and fit.basis == basis
    assert fit.constant == pytest.approx(0.12, abs=1e-13)
    np.testing.assert_allclose(fit.amplitudes, AMPS, atol=1e-13)
    nonzero = AMPS > 0
    assert _same_angle(fit.phases[nonzero], PHASES[nonzero])
    assert np.all(fit.phases > -math.pi) and np.all(fit.phases <= math.pi)
    assert fit.residual_rms < 1e-13
    assert fit.base_harmonic == 1
    np.testing.assert_allclose(fit(t), _signal(t, basis), atol=1e-13)


def test_bases_differ_by_a_quarter_turn():
    t = np.arange(0, 200) / 100.0
    y = _signal(t, "sin")
    s, c = fit_fourier(t, y, 5, "sin"), fit_fourier(t, y, 5, "cos")
    np.testing.assert_allclose(c.amplitudes, s.amplitudes, atol=1e-13)
    nonzero = AMPS > 0
    assert _same_angle(c.phases[nonzero], s.phases[nonzero] - math.pi / 2)


def test_higher_harmonics_do_not_leak_into_the_fitted_ones():
    """Over whole periods, harmonics above n_harmonics are orthogonal to the fitted ones."""
    t = np.arange(0, 300) / 100.0
    y = _signal(t, "sin") + 0.3 * np.sin(2 * np.pi * 8 * t + 1.0)
    fit = fit_fourier(t, y, 5, "sin")
    np.testing.assert_allclose(fit.amplitudes, AMPS, atol=1e-12)
    assert fit.residual_rms == pytest.approx(0.3 / math.sqrt(2), rel=1e-10)


def test_base_harmonic_is_the_largest():
    t = np.arange(0, 100) / 100.0
    amps = np.array([0.01, 0.4, 0.02])
    fit = fit_fourier(t, _signal(t, "sin", amps=amps, phases=np.zeros(3)), 3)
    assert fit.base_harmonic == 2


@pytest.mark.parametrize("kwargs, match", [(dict(basis="tan"), "basis"), (dict(n_harmonics=0), "n_harmonics")])
def test_bad_arguments_raise(kwargs, match):
    t = np.arange(0, 100) / 100.0
    with pytest.raises(ValueError, match=match):
        fit_fourier(t, np.sin(2 * np.pi * t), **kwargs)


def test_wrap_deg():
    np.testing.assert_allclose(wrap_deg([190.0, -190.0, 180.0, -180.0, 30.0, 725.0]),
                               [-170.0, 170.0, 180.0, 180.0, 30.0, 5.0])


@pytest.mark.parametrize("mode", ["raw", "per_harmonic"])
def test_fourier_table_closed_form(mode):
    t = np.arange(200) / 200
    w = 2 * np.pi * t
    phi = np.radians(-0.3 + 55.0 * np.sin(w - np.radians(140.0)) + 2.0 * np.sin(3 * w + 0.4))
    psi = np.radians(0.2 + 53.0 * np.sin(w - np.radians(140.0 + 104.0)))
    theta = np.radians(2.5 + 3.8 * np.sin(2 * w + np.radians(50.0)) + 0.5 * np.sin(w))
    row = fourier_table(t, np.vstack([phi, theta, psi]), "sin", mode, n_harmonics=5)
    assert set(TABLE_IV_ROWS) <= set(row)
    assert row["phi_0_deg"] == pytest.approx(-0.3, abs=1e-10)
    assert row["psi_0_deg"] == pytest.approx(0.2, abs=1e-10)
    assert row["theta_0_deg"] == pytest.approx(2.5, abs=1e-10)
    assert row["A_phi1_deg"] == pytest.approx(55.0, rel=1e-10)
    assert row["A_psi1_deg"] == pytest.approx(53.0, rel=1e-10)
    assert row["A_theta_deg"] == pytest.approx(3.8, rel=1e-10)  # the base (2nd) harmonic, not the 1st
    assert row["theta_base_harmonic"] == 2 and row["phi_base_harmonic"] == 1
    assert row["gamma_phi_deg"] == pytest.approx(-140.0, abs=1e-8)
    assert row["delta_psi_deg"] == pytest.approx(-104.0, abs=1e-8)
    expected = 50.0 - (-140.0) if mode == "raw" else 50.0 - 2 * (-140.0)
    assert row["delta_theta_deg"] == pytest.approx(wrap_deg(expected), abs=1e-8)


def test_an_absent_harmonic_has_no_phase():
    # a held angle (theta = 0) has no phase: its offsets are NaN, not arctan2(0, 0) = 0 minus gamma_phi
    t = np.arange(200) / 200
    phi = np.radians(55.0 * np.sin(2 * np.pi * t - np.radians(140.0)))
    psi = np.radians(53.0 * np.sin(2 * np.pi * t - np.radians(244.0)))
    row = fourier_table(t, np.vstack([phi, 0 * t, psi]), "sin", "raw", n_harmonics=5)
    assert row["A_theta_deg"] == 0.0 and math.isnan(row["delta_theta_deg"]) and math.isnan(row["gamma_theta_deg"])
    assert row["delta_psi_deg"] == pytest.approx(-104.0, abs=1e-8)
    # a held rotation likewise
    row = fourier_table(t, np.vstack([phi, 0 * t, 0 * t]), "sin", "raw", n_harmonics=5)
    assert math.isnan(row["delta_psi_deg"]) and math.isnan(row["gamma_psi_deg"])
    assert row["gamma_phi_deg"] == pytest.approx(-140.0, abs=1e-8)
