"""The build_model contract, and the equations of motion checked in SI units by hand."""
import math

import casadi as ca
import numpy as np
import pytest

from dynamics import Conventions, Model, Morphology, build_model, frames
from dynamics.morphology import G_ACCEL

P_R3 = [33.92, 8.0, 1410.0, 21.0]


def _drive_scale(conv, morph):
    """tau_0 / C_in [N m] written out from each reading's definition, not from drive_factor:
    I_xx f omega (omega = 2 pi f) for "f_omega", I_xx f^2 for the literal "f_squared"."""
    f = morph.f
    return morph.I_xx * f * {"f_omega": 2 * math.pi * f, "f_squared": f}[conv.drive_reference]


@pytest.fixture(scope="module")
def model():
    return build_model()


def test_build_model_contract(model):
    assert isinstance(model, Model)
    assert model.rhs.name_in() == ["x", "t", "p"] and model.rhs.name_out() == ["xdot"]
    assert [model.rhs.size1_in(i) for i in range(3)] == [6, 1, 4]
    assert model.rhs.size1_out(0) == 6
    assert model.outputs.name_in() == ["x", "t", "p"]
    assert {"lift", "power", "alpha"} <= set(model.outputs.name_out())
    for name in ("lift", "power", "alpha", "aero_power", "energy"):
        assert model.outputs.size_out(name) == (1, 1)
    assert model.state_names == ("phi", "theta", "psi", "dphi", "dtheta", "dpsi")
    assert model.param_names == ("k_s", "k_r", "k_d", "C_in")
    assert model.conventions == Conventions() and model.morphology == Morphology.fruit_fly()


def test_build_model_rejects_wrong_types():
    with pytest.raises(TypeError, match="conventions"):
        build_model(conventions={"chord_side": 1})
    with pytest.raises(TypeError, match="morphology"):
        build_model(morphology="fruit fly")


def test_rates_are_the_derivative_of_the_angles(model):
    x = np.array([0.1, -0.2, 0.3, 1.5, -2.5, 3.5])
    np.testing.assert_array_equal(np.array(model.rhs(x, 0.4, P_R3)).ravel()[:3], x[3:])


def test_ode_and_dae_forms_agree_with_rhs(model):
    rng = np.random.default_rng(8)
    for _ in range(4):
        x = np.r_[rng.uniform(-0.7, 0.7, 3), rng.uniform(-6, 6, 3)]
        t = rng.uniform(0, 1)
        xdot = np.array(model.rhs(x, t, P_R3)).ravel()
        ode = model.ode(t=t, x=x, p=P_R3)
        np.testing.assert_allclose(np.array(ode["ode"]).ravel(), xdot, rtol=1e-13)
        out = model.outputs(x, t, P_R3)
        np.testing.assert_allclose(np.array(ode["quad"]).ravel(), [float(out[0]), float(out[1]), float(out[3])],
                                   rtol=1e-14)
        # DAE: the algebraic residual vanishes at the accelerations of the ODE form
        dae = model.dae(t=t, x=x, z=xdot[3:], p=P_R3)
        assert np.abs(np.array(dae["alg"])).max() < 1e-9 * np.abs(xdot).max()
        np.testing.assert_allclose(np.array(dae["ode"]).ravel(), xdot, rtol=1e-13)


def _np(expr):
    return np.array(ca.DM(expr))


@pytest.mark.parametrize("conv", [Conventions(), Conventions(chord_side=1, euler_sequence="zyx"),
                                  Conventions(joint_torques="vector_sum", aoa_range="folded"),
                                  Conventions.reading("literal")],
                         ids=["default", "side+1_zyx", "vector_sum_folded", "literal"])
def test_equations_of_motion_in_si_units(conv):
    """q'' from rhs satisfies J^T (I w' + w x I w - M_aero - M_g) = B tau I_xx f^2 in SI units.

    w = f J q', w' = f^2 (J q'' + J' q') with J' by central differences; M_g = r_com x (-m_w g e_Z).
    """
    morph = Morphology.fruit_fly()
    model = build_model(conv, morph)
    f, sigma = morph.f, conv.chord_side
    I = np.array([[morph.I_xx, 0, 0], [0, morph.I_yy, -sigma * morph.I_yz], [0, -sigma * morph.I_yz, morph.I_zz]])
    r_com = np.array([0.0, morph.y_com, sigma * morph.z_com])
    rng = np.random.default_rng(9)
    for _ in range(4):
        x = np.r_[rng.uniform(-0.7, 0.7, 3), rng.uniform(-6, 6, 3)]
        t = rng.uniform(0, 1)
        q, dq = x[:3], x[3:]
        ddq = np.array(model.rhs(x, t, P_R3)).ravel()[3:]
        J = _np(frames.euler_axes(ca.DM(q), conv.euler_sequence))
        h = 1e-6
        Jdot = (_np(frames.euler_axes(ca.DM(q + h * dq), conv.euler_sequence))
                - _np(frames.euler_axes(ca.DM(q - h * dq), conv.euler_sequence))) / (2 * h)
        w = f * J @ dq
        dw = f ** 2 * (J @ ddq + Jdot @ dq)
        out = model.outputs(x, t, P_R3)
        M_aero = np.array(out[6]).ravel()
        np.testing.assert_allclose(np.array(out[7]).ravel(), w, rtol=1e-14)
        e_Z = _np(frames.rotation_matrix(ca.DM(q), conv.euler_sequence)).T @ [0, 0, 1]
        M_g = np.cross(r_com, -morph.m_w * G_ACCEL * e_Z)
        lhs = J.T @ (I @ dw + np.cross(w, I @ w) - M_aero - M_g)
        k_s, k_r, k_d, C_in = P_R3
        scale = morph.I_xx * f ** 2
        # springs in units of I_xx f^2 under every reading; the drive in its reading's own unit
        tau = np.array([_drive_scale(conv, morph) / scale * C_in * math.sin(2 * math.pi * t) - k_s * q[0],
                        -k_d * q[1], -k_r * q[2]])
        B = np.eye(3) if conv.joint_torques == "generalized" else J.T @ J
        rhs = scale * B @ tau
        np.testing.assert_allclose(lhs, rhs, rtol=1e-6, atol=1e-6 * np.abs(rhs).max())


@pytest.mark.parametrize("reading", ["paper-implied", "literal"])
def test_outputs_are_consistent(reading):
    model = build_model(Conventions.reading(reading))
    morph = model.morphology
    x = np.array([0.4, 0.1, -0.6, 3.0, 1.0, -4.0])
    t = 0.15
    out = dict(zip(model.outputs.name_out(), model.outputs(x, t, P_R3)))
    F_body = np.array(out["F_body"]).ravel()
    assert float(out["lift"]) == pytest.approx(F_body[2], rel=1e-14)
    tau_in = P_R3[3] * math.sin(2 * math.pi * t) * _drive_scale(model.conventions, morph)
    assert float(out["power"]) == pytest.approx(tau_in * morph.f * x[3], rel=1e-14)
    M, w = np.array(out["M_aero"]).ravel(), np.array(out["omega"]).ravel()
    assert float(out["aero_power"]) == pytest.approx(M @ w, rel=1e-14)
    R = _np(frames.rotation_matrix(ca.DM(x[:3])))
    # |F| is frame independent
    F_wing = R.T @ F_body
    assert np.linalg.norm(F_wing) == pytest.approx(np.linalg.norm(F_body), rel=1e-14)


def test_dimensionless_dynamics_do_not_depend_on_frequency_without_gravity():
    """In wingbeat time with torques over I_xx f^2, inertia, springs and quadratic air loads all
    scale out; only gravity (m g r / I_xx f^2) keeps the frequency."""
    conv = Conventions(include_gravity=False)
    a = build_model(conv, Morphology.fruit_fly())
    b = build_model(conv, Morphology.fruit_fly().with_(f=150.0))
    x = np.array([0.3, -0.1, 0.5, 4.0, -2.0, 6.0])
    np.testing.assert_allclose(np.array(a.rhs(x, 0.3, P_R3)), np.array(b.rhs(x, 0.3, P_R3)), rtol=1e-12)
    c = build_model(Conventions(), Morphology.fruit_fly().with_(f=150.0))
    assert not np.allclose(np.array(a.rhs(x, 0.3, P_R3)), np.array(c.rhs(x, 0.3, P_R3)), rtol=1e-9, atol=0)


@pytest.mark.parametrize("reading", ["paper-implied", "literal"])
def test_at_rest_the_wing_hangs_and_the_drive_starts_the_stroke(reading):
    """At rest, vertical wing, t = 1/4: the only loads are the drive tau_0 and gravity (no added mass:
    M0 below is the rigid wing's)."""
    x = np.zeros(6)
    no_grav = build_model(Conventions.reading(reading).with_(include_gravity=False, added_mass="none"))
    xdot = np.array(no_grav.rhs(x, 0.25, P_R3)).ravel()
    # M0 q'' = (tau_0 / I_xx f^2, 0, 0) with M0 the q = 0 mass matrix
    m = no_grav.morphology
    prod = m.I_yz  # chord at z < 0: -int y z dm = +I_yz
    M0 = np.array([[m.I_zz, 0, prod], [0, m.I_xx, 0], [prod, 0, m.I_yy]]) / m.I_xx
    drive = P_R3[3] * _drive_scale(no_grav.conventions, m) / m.torque_scale
    np.testing.assert_allclose(xdot[3:], np.linalg.solve(M0, [drive, 0, 0]), rtol=1e-6)


@pytest.mark.parametrize("chord_side, stable", [(-1, True), (1, False)])
def test_gravity_makes_the_vertical_wing_hang_or_topple(chord_side, stable):
    """With no springs, the energy at small pitch psi rises (chord below the leading edge,
    stable) or falls (chord above) like m_w g z_com (1 - cos psi)."""
    model = build_model(Conventions(chord_side=chord_side, include_aerodynamics=False))
    m = model.morphology
    E = lambda psi: float(model.outputs([0, 0, psi, 0, 0, 0], 0.0, [0, 0, 0, 0])[4])
    dE = E(0.1) - E(0.0)
    assert (dE > 0) == stable
    assert abs(dE) == pytest.approx(m.m_w * G_ACCEL * m.z_com * (1 - math.cos(0.1)) / m.torque_scale, rel=1e-12)
