"""ocp.timing: stroke and pitch reversals and the lead of one over the other, against closed forms."""
import csv
import math
from importlib import resources

import numpy as np
import pytest

from ocp.timing import ReversalLead, pitch_reversals, reversal_lead, stroke_reversals


def _grid(n_periods=3, per_period=200, t0=0.3, period=1.0):
    """Uniform samples of whole periods, end point excluded."""
    return t0 + period * np.arange(n_periods * per_period) / per_period


@pytest.mark.parametrize("d_deg", [-40.0, -5.0, 0.0, 12.5, 60.0])
@pytest.mark.parametrize("b", [0.9, -0.7])
def test_lead_of_a_phase_shifted_pitch(d_deg, b):
    """phi = A cos(2 pi t), psi = B sin(2 pi t + d): psi crosses zero d/(2 pi) periods before each reversal."""
    t = _grid()
    d = math.radians(d_deg)
    res = reversal_lead(t, 1.1 * np.cos(2 * np.pi * t), b * np.sin(2 * np.pi * t + d))
    assert isinstance(res, ReversalLead)
    assert res.period == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(res.lead_deg, d_deg, atol=1e-9)
    assert res.mean_lead_deg == pytest.approx(d_deg, abs=1e-9)
    assert res.dorsal_lead_deg == pytest.approx(d_deg, abs=1e-9)
    assert res.ventral_lead_deg == pytest.approx(d_deg, abs=1e-9)
    # reversals: phi maxima (dorsal) at whole periods, minima (ventral) half-way, in the record [0.3, 3.3)
    np.testing.assert_allclose(res.stroke_times, [0.5, 1.0, 1.5, 2.0, 2.5, 3.0], atol=1e-12)
    assert res.stroke_kinds == ("ventral", "dorsal") * 3
    np.testing.assert_allclose(res.pitch_times, res.stroke_times - d / (2 * np.pi), atol=1e-12)
    # first harmonics, A sin(2 pi t + gamma): A cos x = A sin(x + 90 deg)
    assert res.phi_amp == pytest.approx(1.1, rel=1e-12) and res.phi_phase_deg == pytest.approx(90.0, abs=1e-9)
    assert res.psi_amp == pytest.approx(abs(b), rel=1e-12)
    gamma = d_deg if b > 0 else d_deg - 180.0
    assert math.cos(math.radians(res.psi_phase_deg - gamma)) == pytest.approx(1.0, abs=1e-12)
    assert math.cos(math.radians(res.delta_psi_deg - (gamma - 90.0))) == pytest.approx(1.0, abs=1e-12)
    assert res.first_harmonic_lead_deg == pytest.approx(d_deg, abs=1e-9)


def test_sign_convention_positive_means_pitch_first():
    """Advanced rotation: the wing passes the vertical before the stroke reverses, and the lead is positive."""
    t = _grid(n_periods=1, per_period=360)
    res = reversal_lead(t, np.cos(2 * np.pi * t), np.sin(2 * np.pi * t + math.radians(20.0)))
    assert np.all(res.pitch_times < res.stroke_times)
    assert np.all(res.lead_deg > 0)
    late = reversal_lead(t, np.cos(2 * np.pi * t), np.sin(2 * np.pi * t - math.radians(20.0)))
    assert np.all(late.pitch_times > late.stroke_times) and np.all(late.lead_deg < 0)


def test_non_sinusoidal_stroke_in_seconds():
    """phi = cos u + 0.2 cos 2u, u = 2 pi (t - tau)/T: dphi = -(2 pi/T) sin u (1 + 0.8 cos u) vanishes at u = 0, pi only."""
    T, tau = 1 / 188.7, 0.37 / 188.7
    t = _grid(n_periods=2, per_period=256, t0=0.01, period=T)
    u = 2 * np.pi * (t - tau) / T
    rev = stroke_reversals(t, np.degrees(np.cos(u) + 0.2 * np.cos(2 * u)))
    assert rev.record == pytest.approx(2 * T, rel=1e-12)
    k = np.round((rev.times - tau) / (T / 2))
    np.testing.assert_allclose(rev.times, tau + k * T / 2, rtol=0, atol=1e-12 * T)
    assert len(rev.times) == 4 and np.all(rev.times >= t[0]) and np.all(rev.times < t[0] + 2 * T)
    for kind, value, kk in zip(rev.kinds, rev.values, k):
        assert kind == ("dorsal" if kk % 2 == 0 else "ventral")
        assert value == pytest.approx(math.degrees(1.2 if kind == "dorsal" else -0.8), abs=1e-9)


def test_pitch_reversal_directions():
    t = _grid(n_periods=1, per_period=100, t0=0.0)
    rev = pitch_reversals(t, 0.3 + np.sin(2 * np.pi * t))    # offset: the zeros are not half a period apart
    z = math.asin(-0.3) / (2 * np.pi)
    np.testing.assert_allclose(rev.times, [0.5 - z, 1 + z], atol=1e-12)
    assert rev.kinds == ("falling", "rising")
    np.testing.assert_array_equal(rev.values, 0.0)


def test_given_period_and_offset_pitch():
    t = _grid(n_periods=2, per_period=300)
    phi, psi = np.cos(2 * np.pi * t), 0.25 + np.sin(2 * np.pi * t + 0.2)
    res = reversal_lead(t, phi, psi)
    assert reversal_lead(t, phi, psi, period=1.0).lead_deg == pytest.approx(res.lead_deg, abs=1e-12)
    # the pitch offset makes the dorsal and ventral leads differ, symmetrically about the harmonic lead
    shift = math.degrees(math.asin(0.25))
    assert res.dorsal_lead_deg == pytest.approx(math.degrees(0.2) + shift, abs=1e-9)
    assert res.ventral_lead_deg == pytest.approx(math.degrees(0.2) - shift, abs=1e-9)
    assert res.first_harmonic_lead_deg == pytest.approx(math.degrees(0.2), abs=1e-9)


def test_bad_records_are_rejected():
    t = _grid(n_periods=1, per_period=64)
    with pytest.raises(ValueError, match="uniformly"):
        reversal_lead(np.r_[t[:-1], t[-1] + 0.5], np.cos(2 * np.pi * t), np.sin(2 * np.pi * t))
    with pytest.raises(ValueError, match="same length"):
        stroke_reversals(t, np.cos(2 * np.pi * t[:-1]))
    with pytest.raises(ValueError, match="never crosses zero"):
        reversal_lead(t, np.cos(2 * np.pi * t), 2 + np.sin(2 * np.pi * t))
    with pytest.raises(ValueError, match="dorsal and ventral"):
        reversal_lead(t, np.zeros_like(t), np.sin(2 * np.pi * t))


def _measured():
    """Fourier coefficients [deg] of studies/data/ke2021/measured_kinematics.csv, and its omega [rad/s]."""
    folder = resources.files("studies") / "data" / "ke2021"
    coef = {}
    lines = (folder / "measured_kinematics.csv").read_text().splitlines()
    for row in csv.DictReader(ln for ln in lines if ln and not ln.startswith("#")):
        coef.setdefault(row["angle"], {})[int(row["harmonic"])] = (float(row["cos_deg"]), float(row["sin_deg"]))
    lines = (folder / "parameters.csv").read_text().splitlines()
    p = {r["name"]: float(r["value"]) for r in csv.DictReader(ln for ln in lines if ln and not ln.startswith("#"))}
    return coef, p["omega"], p["t_start"]


def _series(c, t, w, order=0):
    return sum((n * w) ** order * (a * np.cos(n * w * t + order * np.pi / 2) + b * np.sin(n * w * t + order * np.pi / 2))
               for n, (a, b) in c.items())


def _brute_zeros(t, y):
    """Sign changes of dense samples, by linear interpolation."""
    i = np.flatnonzero(y[:-1] * y[1:] < 0)
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def test_measured_muijres_kinematics():
    coef, w, t0 = _measured()
    T = 2 * np.pi / w                       # the period of the series (the peer rounds w; 1/f differs by 3e-5)
    t = t0 + T * np.arange(2000) / 2000
    res = reversal_lead(t, _series(coef["phi"], t, w), _series(coef["psi"], t, w))
    print(f"\nMuijres et al. 2014 kinematics (Ke et al. 2021 fit, pitch psi_exp): pitch-reversal lead "
          f"dorsal {res.dorsal_lead_deg:+.3f} deg, ventral {res.ventral_lead_deg:+.3f} deg, mean {res.mean_lead_deg:+.3f} deg "
          f"(positive = advanced); first harmonics A sin(w t + gamma), t the peer's time: phi A = {res.phi_amp:.4f} deg, "
          f"gamma = {res.phi_phase_deg:.4f} deg; psi A = {res.psi_amp:.4f} deg, gamma = {res.psi_phase_deg:.4f} deg; "
          f"delta_psi = {res.delta_psi_deg:.4f} deg; first-harmonic lead {res.first_harmonic_lead_deg:+.4f} deg")
    assert res.period == pytest.approx(T, rel=1e-12)
    assert res.stroke_kinds == ("dorsal", "ventral")
    # an independent estimate: dense samples of the exact derivative, linear interpolation
    dense = t0 + T * np.arange(200001) / 200000
    strokes = _brute_zeros(dense, _series(coef["phi"], dense, w, order=1))
    pitch = _brute_zeros(dense, _series(coef["psi"], dense, w))
    np.testing.assert_allclose(res.stroke_times, strokes, rtol=0, atol=1e-6 * T)
    near = [pitch[np.argmin(np.abs((pitch - s + T / 2) % T - T / 2))] for s in strokes]
    brute = 360 * (((strokes - near) + T / 2) % T - T / 2) / T
    np.testing.assert_allclose(res.lead_deg, brute, atol=1e-3)
    # the first harmonics are the table's harmonic-1 coefficients: a cos x + b sin x = A sin(x + atan2(a, b))
    for angle, amp, phase in (("phi", res.phi_amp, res.phi_phase_deg), ("psi", res.psi_amp, res.psi_phase_deg)):
        a, b = coef[angle][1]
        assert amp == pytest.approx(math.hypot(a, b), rel=1e-10)
        assert phase == pytest.approx(math.degrees(math.atan2(a, b)), abs=1e-8)
    # the peer's ODE state is -psi_exp: the same zeros, so the same lead
    flipped = reversal_lead(t, _series(coef["phi"], t, w), -_series(coef["psi"], t, w))
    np.testing.assert_allclose(flipped.lead_deg, res.lead_deg, atol=1e-9)
