"""Prescribed kinematics in the model (dynamics.prescribed, build_model(prescribed=))."""
import math

import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.equations import joint_torques
from dynamics.prescribed import TRACKING_RATE, AngleSeries, Prescription

P_R3 = [33.92, 8.0, 1410.0, 21.0]


def test_series_derivatives_match_finite_differences():
    s = AngleSeries(0.1, (0.5, -0.2, 0.05), (0.3, 0.1, -0.02))
    t, h = np.linspace(0, 1, 7), 1e-5
    q, dq, ddq = s.derivatives(t)
    assert np.allclose(dq, (s(t + h) - s(t - h)) / (2 * h), atol=1e-7)
    assert np.allclose(ddq, (s(t + h) - 2 * q + s(t - h)) / h ** 2, atol=1e-3)


@pytest.mark.parametrize("basis, f", [("cos", np.cos), ("sin", np.sin)])
def test_harmonic_is_the_table_iv_form(basis, f):
    s = AngleSeries.harmonic(0.2, 0.9, -2.5, n=2, basis=basis)
    t = np.linspace(0, 1, 11)
    assert np.allclose(s(t), 0.2 + 0.9 * f(4 * np.pi * t - 2.5), atol=1e-14)


def test_samples_recover_a_known_series_and_bad_input_is_refused():
    s = AngleSeries(-0.3, (0.4, 0.0, 0.1), (0.2, -0.05, 0.0))
    t = np.arange(40) / 40 + 0.013
    p = Prescription.from_samples(t, {"psi": s(t)}, n_harmonics=5)
    got = p.get("psi")
    assert got.constant == pytest.approx(-0.3, abs=1e-12)
    assert np.allclose(got.cos[:3], s.cos, atol=1e-12) and np.allclose(got.sin[:3], s.sin, atol=1e-12)
    assert np.allclose(got.cos[3:], 0, atol=1e-12)
    with pytest.raises(ValueError, match="n_harmonics"):
        Prescription.from_samples(t, {"psi": s(t)}, n_harmonics=30)
    with pytest.raises(ValueError, match="among"):
        Prescription.from_samples(t, {"alpha": s(t)}, n_harmonics=3)
    with pytest.raises(ValueError, match="at least one"):
        Prescription(())


def test_csv_file(tmp_path):
    t = np.arange(50) / 50
    path = tmp_path / "k.csv"
    rows = "\n".join(f"{a},{70 * math.cos(2 * math.pi * a):.12f}" for a in t)
    path.write_text("# a comment\nt,phi_deg\n" + rows + "\n")
    p = Prescription.from_csv(path, n_harmonics=4)
    assert p.angles == ("phi",) and p.passive == ("theta", "psi")
    assert p.get("phi").cos[0] == pytest.approx(math.radians(70), rel=1e-9)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,stroke\n0,1\n")
    with pytest.raises(ValueError, match="needs one of"):
        Prescription.from_csv(bad)
    with pytest.raises(ValueError, match="cannot read"):
        Prescription.from_csv(tmp_path / "missing.csv")


def test_round_trip_and_freeing():
    p = Prescription.fourier(phi=AngleSeries.harmonic(0, 1.2, 0.3), psi=AngleSeries.harmonic(0, 0.8, -1.0))
    assert Prescription.from_dict(p.to_dict()) == p
    assert p.freeing("psi").angles == ("phi",)
    assert p.freeing("phi", "psi") is None
    with pytest.raises(ValueError, match="not prescribed"):
        p.freeing("theta")


def test_held_angles_are_zero_series():
    p = Prescription.held("theta", "psi")
    assert p.angles == ("theta", "psi") and p.passive == ("phi",)
    t = np.linspace(0, 1, 7)
    for q in p.samples(t).values():
        assert all(np.array_equal(np.broadcast_to(v, t.shape), np.zeros(7)) for v in q)
    assert Prescription.from_dict(p.to_dict()) == p
    with pytest.raises(ValueError, match="at least one angle"):
        Prescription.held()
    with pytest.raises(ValueError, match="must be among"):
        Prescription.held("alpha")


def test_inverse_of_a_free_model_gives_back_springs_and_input():
    model = build_model()
    x = np.array([0.3, 0.05, -0.4, 2.0, 0.3, -5.0])
    tau = np.array(model.inverse(x, 0.3, P_R3)[0]).ravel() / model.morphology.torque_scale
    expected = np.array(joint_torques(x[:3], 0.3, P_R3, Conventions().drive_factor)).astype(float).ravel()
    assert np.allclose(tau, expected, rtol=1e-9, atol=1e-9)


def test_prescribed_rows_follow_the_series_and_passive_rows_ignore_the_state():
    s = AngleSeries.harmonic(0.0, 1.2, 0.4)
    model = build_model(prescribed=Prescription.fourier(phi=s))
    t = 0.37
    q, dq, ddq = s.derivatives(t)
    x = model.rest_state()
    assert x[0] == pytest.approx(s(0.0)) and x[3] == pytest.approx(s.derivatives(0.0)[1])
    x_on = np.array([float(q), 0.1, 0.2, float(dq), 0.3, -1.0])
    xdot = np.array(model.rhs(x_on, t, P_R3)).ravel()
    assert xdot[0] == pytest.approx(float(dq)) and xdot[3] == pytest.approx(float(ddq))
    # off the series: the prescribed rows pull back at kappa, the passive rows do not change
    x_off = x_on.copy()
    x_off[0] += 0.1
    xdot_off = np.array(model.rhs(x_off, t, P_R3)).ravel()
    assert xdot_off[0] == pytest.approx(float(dq) - TRACKING_RATE * 0.1)
    assert np.allclose(xdot_off[[1, 2, 4, 5]], xdot[[1, 2, 4, 5]], rtol=0, atol=0)
    assert model.passive_states == (1, 2, 4, 5)


def test_free_pitch_in_vacuum_oscillates_at_the_springs_frequency():
    # stroke and deviation held at 0, no air (nor added mass), no gravity: I_yy psi'' = -k_r I_xx psi
    conv = Conventions(include_aerodynamics=False, include_gravity=False, added_mass="none")
    zero = AngleSeries(0.0, (), ())
    model = build_model(conv, prescribed=Prescription.fourier(phi=zero, theta=zero))
    m = model.morphology
    k_r = 8.0
    x = np.array([0, 0, 0.3, 0, 0, 0])
    xdot = np.array(model.rhs(x, 0.1, [0, k_r, 0, 0])).ravel()
    assert xdot[5] == pytest.approx(-k_r * 0.3 * m.I_xx / m.I_yy, rel=1e-12)


def test_inverse_dynamics_in_vacuum_is_inertia_times_acceleration():
    conv = Conventions(include_aerodynamics=False, include_gravity=False, added_mass="none")
    zero = AngleSeries(0.0, (), ())
    psi = AngleSeries.harmonic(0.0, 0.7, 0.2)
    model = build_model(conv, prescribed=Prescription.fourier(phi=zero, theta=zero, psi=psi))
    m = model.morphology
    t = 0.23
    q, dq, ddq = psi.derivatives(t)
    tau = np.array(model.inverse(model.prescription.state(t), t, [0, 0, 0, 0])[0]).ravel()
    assert tau[2] == pytest.approx(m.I_yy * m.f ** 2 * float(ddq), rel=1e-12)
    # the stroke joint holds d/dt(dT/dphi') = I_yz (psi'' cos psi - psi'^2 sin psi) (zxy, phi' = 0)
    q, dq, ddq = float(q), float(dq), float(ddq)
    assert abs(tau[0]) == pytest.approx(m.I_yz * m.f ** 2 * abs(ddq * math.cos(q) - dq ** 2 * math.sin(q)), rel=1e-9)
