"""studies.validation_data: the peer's and the measured numbers as shipped, and our sign of the pitch."""
import numpy as np
import pytest

from dynamics import build_model
from studies import validation_data as vd


def test_numbers_as_shipped():
    assert vd.hinge_stiffness() == pytest.approx(2281e-12, rel=1e-3)
    assert vd.reported_peak_pitch() == pytest.approx(70.67, abs=0.01)
    k, psi = vd.fig6a()
    assert k.size == psi.size == 13 and np.all(np.diff(k) > 0) and np.all(np.diff(psi) < 0)
    m = vd.measured_series()
    assert set(m) == {"phi", "psi"} and m["phi"].n_harmonics == 4 and m["psi"].n_harmonics == 8


def test_measured_pitch_sign_puts_the_leading_edge_first():
    """With psi = psi_exp, the wing meets the air leading edge first in mid-stroke (alpha < 90 deg)
    in both half strokes; with the other sign it would be trailing edge first (alpha > 90 deg)."""
    pres = vd.measured_prescription()
    model = build_model(prescribed=pres)
    t = np.arange(400) / 400
    X = np.column_stack([pres.state(tk) for tk in t])
    alpha = np.degrees(np.array(model.outputs.map(t.size)(X, t, [0, 0, 0, 0])[2]).ravel())
    dphi = pres.get("phi").derivatives(t)[1]
    for half in (dphi > 0, dphi < 0):
        mid = half & (np.abs(dphi) > 0.8 * np.abs(dphi).max())
        assert np.all(alpha[mid] < 90), alpha[mid].max()
    # the other sign: the model reads prescribed angles from their series, so build it anew
    from dynamics.prescribed import AngleSeries, Prescription

    m = vd.measured_series()
    neg = AngleSeries(-m["psi"].constant, [-c for c in m["psi"].cos], [-c for c in m["psi"].sin])
    other = Prescription.fourier(phi=m["phi"], theta=AngleSeries(0.0, (), ()), psi=neg)
    a2 = np.degrees(np.array(build_model(prescribed=other).outputs.map(t.size)(X, t, [0, 0, 0, 0])[2]).ravel())
    assert np.all(a2[np.abs(dphi) > 0.8 * np.abs(dphi).max()] > 90)


# The source's lists as its notebook prints them (FlyRanch/flycity, workbook_20140412.ipynb, "##free flight fits"):
# [constant, cos_1, sin_1, cos_2, sin_2, ...] [deg], series in 2 pi t over one wingbeat.
P_AMP_FREE = [3.9, 65.0445, 4.2642, 3.5806, -2.9492, 0.1319, 0.3639, 0.7844, 0.2098]
P_ROT_FREE = [4.2936, 1.8536, 59.6529, 5.1852, 1.6095, -8.4569, 9.8057, 3.9562, 5.8064, -3.0337, -2.8749, -2.8771,
              0.6686, 0.8649, -0.6137, 0.0771, -1.0007]
P_DEV_FREE = [-6.173, 6.5682, 3.7788, 6.1335, 0.8717, -0.352, -0.6606, 0.0447, 1.2816, 0.5257, 0.3556, -0.3202,
              -0.2039, -0.2993, 0.1891, 0.0221, 0.0379]
PHASES = np.array([0.0, 0.13, 0.25, 0.5, 0.77, 0.9])


def _flylib_fourier(t, p):
    """The source's series (flylib.fourier) [deg] at t [wingbeats]."""
    x = 2 * np.pi * np.asarray(t)
    return p[0] + sum(p[2 * n - 1] * np.cos(n * x) + p[2 * n] * np.sin(n * x) for n in range(1, (len(p) - 1) // 2 + 1))


def test_measured_deviation_as_shipped():
    theta = vd.measured_deviation()
    assert theta.n_harmonics == 8
    assert np.degrees(theta.constant) == pytest.approx(-6.173, abs=1e-12)
    assert np.degrees(theta.cos[0]) == pytest.approx(6.5682, abs=1e-12)
    assert np.degrees(theta.sin[0]) == pytest.approx(3.7788, abs=1e-12)
    assert np.degrees(theta.sin[7]) == pytest.approx(0.0379, abs=1e-12)
    np.testing.assert_allclose(np.degrees(theta(PHASES)), _flylib_fourier(PHASES, P_DEV_FREE), rtol=0, atol=1e-12)


def test_the_deviation_source_is_the_measured_wingbeat():
    """Its stroke and rotation are measured_kinematics.csv's (Ke et al.'s copy of Muijres et al. 2014)
    to the printed 4 decimals, but the stroke's constant, which it rounds to 3.9 (3.9008)."""
    src, ke = vd.deviation_source_series(), vd.measured_series()
    for angle in ("phi", "psi"):
        a, b = src[angle], ke[angle]
        assert a.n_harmonics == b.n_harmonics
        np.testing.assert_allclose(np.degrees(a.cos), np.degrees(b.cos), rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.degrees(a.sin), np.degrees(b.sin), rtol=0, atol=1e-9)
    assert np.degrees(src["psi"].constant) == pytest.approx(np.degrees(ke["psi"].constant), abs=1e-9)
    assert np.degrees(ke["phi"].constant - src["phi"].constant) == pytest.approx(0.0008, abs=1e-9)
    np.testing.assert_allclose(np.degrees(src["phi"](PHASES)), _flylib_fourier(PHASES, P_AMP_FREE), atol=1e-12)
    np.testing.assert_allclose(np.degrees(src["psi"](PHASES)), _flylib_fourier(PHASES, P_ROT_FREE), atol=1e-12)


def test_the_prescribed_deviation_is_the_sources_series():
    """measured_prescription(deviation=True): theta and its rate on the source's series at a few phases
    (rates by a central difference of the source's series); stroke as before; the pitch passive
    with free_pitch; without ``deviation`` theta stays 0."""
    pres = vd.measured_prescription(free_pitch=True, deviation=True)
    assert pres.passive == ("psi",)
    h = 1e-6
    for t in PHASES:
        x = pres.state(float(t))
        assert np.degrees(x[1]) == pytest.approx(_flylib_fourier(t, P_DEV_FREE), abs=1e-10)
        rate = (_flylib_fourier(t + h, P_DEV_FREE) - _flylib_fourier(t - h, P_DEV_FREE)) / (2 * h)
        assert np.degrees(x[4]) == pytest.approx(rate, rel=1e-6, abs=1e-6)
        assert x[0] == pytest.approx(float(vd.measured_series()["phi"](t)), abs=1e-15)
    held = vd.measured_prescription(free_pitch=True)
    assert all(held.state(float(t))[1] == 0.0 and held.state(float(t))[4] == 0.0 for t in PHASES)
    # and a model built with it moves the wing on that deviation
    model = build_model(prescribed=pres)
    x = pres.state(0.3)
    assert np.array(model.rhs(x, 0.3, [0, 1, 0, 0])).ravel()[1] == pytest.approx(x[4], rel=1e-12)
