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
