"""Added mass (``Conventions.added_mass``) against closed forms, blade elements and conservation."""
import math

import casadi as ca
import numpy as np
import pytest
import scipy.integrate

from dynamics import Conventions, Morphology, build_model, contributions, frames
from dynamics.added_mass import FlatPlateAddedMass, NoMunkAddedMass, added_mass_tensor
from dynamics.equations import Dynamics, inertia_tensor

ON = Conventions(added_mass="flat_plate")
NO_MUNK = Conventions(added_mass="flat_plate_no_munk")
IDEAL = ON.with_(include_aerodynamics=False)  # added mass alone: a wing in an ideal fluid
P_R3 = [33.92, 8.0, 1410.0, 21.0]


def span_integral(morph, a, b, weight=lambda x0: 1.0):
    """``int r^a c(r)^b weight(x0(r)) dr`` over ``[r0, r0 + R]`` [m^(a+b+1)] by adaptive quadrature of
    the chord and the pitch axis (not the chord moments)."""
    def f(rh):
        x0 = float(morph.pitch_axis(rh))
        return (morph.r0 + rh * morph.R) ** a * float(morph.chord(rh)) ** b * weight(x0) * morph.R
    val, _ = scipy.integrate.quad(f, 0.0, 1.0, limit=200, epsabs=0.0, epsrel=1e-12)
    return val


def tensor_by_quadrature(morph, chord_side):
    """``(A, P-coefficients (p_y, p_z))`` of the module docstring, strip by strip by quadrature [kg m^2, kg m]."""
    m, s = math.pi / 4 * morph.rho_air, chord_side
    a_yy = m * span_integral(morph, 0, 4, lambda x0: (0.5 - x0) ** 2 + 1 / 32)
    a_yz = -m * s * span_integral(morph, 1, 3, lambda x0: 0.5 - x0)
    a_zz = m * span_integral(morph, 2, 2)
    A = np.array([[0, 0, 0], [0, a_yy, a_yz], [0, a_yz, a_zz]])
    return A, (m * s * span_integral(morph, 0, 3, lambda x0: 0.5 - x0), -m * span_integral(morph, 1, 2))


def test_option_default_and_validation():
    assert Conventions().added_mass == "none"
    assert Conventions.choices()["added_mass"] == ("none", "flat_plate", "flat_plate_no_munk",
                                                   "flat_plate_axis_acceleration")
    with pytest.raises(ValueError, match="added_mass"):
        Conventions(added_mass="potential")
    assert Conventions.reading("paper-implied").added_mass == "none"  # the paper's model has none


def _element_load(omega, omega_dot, r, dr, c, morph=None, conv=ON, term=FlatPlateAddedMass):
    morph = morph or Morphology.fruit_fly()
    w = ca.SX.sym("w", 3)
    motion = contributions.WingMotion(w, morph, conv)
    load = term(morph, conv).element(motion, contributions.SpanElement(r, dr, c, morph.x0_hat, {}))
    fn = ca.Function("e", [w, motion.omega_dot], [load.F, load.M, load.energy])
    return [np.array(v).ravel() for v in fn(omega, omega_dot)]


@pytest.mark.parametrize("term", [FlatPlateAddedMass, NoMunkAddedMass])
@pytest.mark.parametrize("chord_side", [-1, 1])
def test_a_strip_accelerating_normal_to_itself_carries_the_flat_plates_added_mass(chord_side, term):
    """Pure translation of one strip from rest: force = -(pi/4) rho c^2 dr a, normal to it."""
    morph = Morphology.fruit_fly()
    r, dr, c, a = 2e-3, 1e-5, 0.8e-3, 350.0  # m, m, m, m/s^2 along +x
    F, M, E = _element_load([0, 0, 0], [0, 0, -a / r], r, dr, c, conv=ON.with_(chord_side=chord_side), term=term)
    m = math.pi / 4 * morph.rho_air * c ** 2 * dr
    np.testing.assert_allclose(F, [-m * a, 0.0, 0.0], rtol=1e-14, atol=1e-30)
    assert E[0] == 0.0
    # the force acts at mid-chord, (0, r, chord_side c / 2)
    np.testing.assert_allclose(M, np.cross([0, r, chord_side * c / 2], F), rtol=1e-14, atol=1e-30)


@pytest.mark.parametrize("term", [FlatPlateAddedMass, NoMunkAddedMass])
def test_a_strip_pitching_about_mid_chord_carries_the_plates_pitch_inertia(term):
    """Pitch about mid-chord (x0_hat = 1/2) from rest: no force, moment -(pi/128) rho c^4 dr w_y'."""
    morph = Morphology.fruit_fly().with_(x0_hat=0.5)
    r, dr, c, wd = 2e-3, 1e-5, 0.8e-3, 4e5
    F, M, _ = _element_load([0, 0, 0], [0, wd, 0], r, dr, c, morph=morph, term=term)
    np.testing.assert_allclose(F, 0.0, atol=1e-30)
    np.testing.assert_allclose(M, [0, -math.pi / 128 * morph.rho_air * c ** 4 * dr * wd, 0], rtol=1e-14, atol=1e-30)


@pytest.mark.parametrize("x0_hat", [0.0, 0.5])
@pytest.mark.parametrize("chord_side", [-1, 1])
def test_stroke_acceleration_of_the_vertical_plate_through_the_model(chord_side, x0_hat):
    """At rest at q = 0 the plate is vertical and the drive accelerates the stroke. Every strip
    then accelerates normal to itself (plus the pitch the mid-chord offset couples in), so
    ``M_z = -(pi/4) rho f^2 phi'' int r^2 c^2 dr`` (+ the pitch coupling), the normal force is
    ``(pi/4) rho f^2 phi'' int r c^2 dr`` (+ coupling) and lift is zero; the model's own
    accelerations and outputs must say so. With the pitch axis at mid-chord (x0_hat = 1/2) the
    coupling vanishes and the strips are in pure translation."""
    morph = Morphology.fruit_fly().with_(x0_hat=x0_hat)
    conv = IDEAL.with_(chord_side=chord_side, include_gravity=False)
    model = build_model(conv, morph)
    x, t = np.zeros(6), 0.25  # the drive at its maximum
    ddq = np.array(model.rhs(x, t, P_R3)).ravel()[3:]
    assert abs(ddq[0]) > 10  # rad per wingbeat^2: the stroke accelerates
    out = model.outputs(x, t, P_R3)
    lift, F_body, M = float(out[0]), np.array(out[5]).ravel(), np.array(out[6]).ravel()
    k = 0.5 - morph.x0_hat
    phi_dd = morph.f ** 2 * ddq[0]  # rad/s^2, about wing z (= body Z here)
    psi_dd = morph.f ** 2 * ddq[2]  # about wing y
    m = math.pi / 4 * morph.rho_air
    # z: stroke inertia of the air, plus its coupling to pitch through the mid-chord offset
    expected_Mz = -m * (span_integral(morph, 2, 2) * phi_dd - chord_side * k * span_integral(morph, 1, 3) * psi_dd)
    assert M[2] == pytest.approx(expected_Mz, rel=1e-9)
    assert M[0] == pytest.approx(0.0, abs=1e-15 * abs(M[2]))
    assert lift == pytest.approx(0.0, abs=1e-15)
    # body X is wing x at q = 0: the normal force
    F_x = -m * (chord_side * k * span_integral(morph, 0, 3) * psi_dd - span_integral(morph, 1, 2) * phi_dd)
    np.testing.assert_allclose(F_body, [F_x, 0.0, 0.0], rtol=1e-9, atol=1e-12 * abs(F_x))
    if x0_hat == 0.5:  # pure translation of every strip
        assert M[2] == pytest.approx(-m * phi_dd * span_integral(morph, 2, 2), rel=1e-9)
        assert F_body[0] == pytest.approx(m * phi_dd * span_integral(morph, 1, 2), rel=1e-9)
        # the rigid wing's product of inertia still pitches it: the air resists with its pitch inertia
        assert M[1] == pytest.approx(-m / 32 * psi_dd * span_integral(morph, 0, 4), rel=1e-9)


def _mass_matrix(conv, morph, x):
    d = Dynamics(morph, conv)
    return np.array(ca.Function("M", [d.x], [d.mass_matrix])(x))


@pytest.mark.parametrize("x0_hat", [0.0, 0.25])
@pytest.mark.parametrize("chord_side", [-1, 1])
def test_mass_matrix_is_rigid_plus_the_added_mass_tensor(x0_hat, chord_side):
    """M(q) = J^T (I + A) J / I_xx, A from quadratures of the chord; symmetric positive definite."""
    morph = Morphology.fruit_fly().with_(x0_hat=x0_hat)
    conv = ON.with_(chord_side=chord_side)
    m, k, s = math.pi / 4 * morph.rho_air, 0.5 - x0_hat, chord_side
    A = m * np.array([[0, 0, 0],
                      [0, (k ** 2 + 1 / 32) * span_integral(morph, 0, 4), -s * k * span_integral(morph, 1, 3)],
                      [0, -s * k * span_integral(morph, 1, 3), span_integral(morph, 2, 2)]])
    np.testing.assert_allclose(np.array(ca.DM(added_mass_tensor(morph, conv))), A, rtol=1e-9, atol=1e-30)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = rng.uniform(-1, 1, 6) * [1.2, 0.5, 1.5, 20, 8, 30]
        J = np.array(ca.DM(frames.euler_axes(ca.DM(x[:3]))))
        M_on, M_off = _mass_matrix(conv, morph, x), _mass_matrix(conv.with_(added_mass="none"), morph, x)
        np.testing.assert_allclose(M_on - M_off, J.T @ A @ J / morph.I_xx, rtol=1e-9, atol=1e-12)
        assert np.array_equal(M_on, M_on.T) or np.allclose(M_on, M_on.T, rtol=1e-15, atol=1e-15)
        assert np.all(np.linalg.eigvalsh(M_on) > 0)


def _loads_fn(conv, morph, term=FlatPlateAddedMass):
    w = ca.SX.sym("w", 3)
    motion = contributions.WingMotion(w, morph, conv)
    load = contributions.assemble([term(morph, conv)], motion)
    return ca.Function("l", [w, motion.omega_dot], [ca.vertcat(load.F, load.M, load.energy)])


@pytest.mark.parametrize("term", [FlatPlateAddedMass, NoMunkAddedMass])
@pytest.mark.parametrize("x0_hat,chord_side,r0", [(0.0, -1, 0.0), (0.25, 1, 0.0), (0.5, -1, 0.0), (0.25, -1, 0.6e-3)])
def test_closed_form_agrees_with_blade_elements(x0_hat, chord_side, r0, term):
    """The closed-form load (Kirchhoff's, or without the Munk terms) is the sum of the strips'
    loads: the blade-element sum converges to it, for every component of F, M and the energy,
    whatever the pitch axis and the root offset."""
    morph = Morphology.fruit_fly().with_(x0_hat=x0_hat, r0=r0)
    conv = ON.with_(chord_side=chord_side)
    omega, omega_dot = [350.0, -260.0, 610.0], [2e5, -3e5, 4e5]
    exact = np.array(_loads_fn(conv, morph, term)(omega, omega_dot)).ravel()
    # F (3), M (3), energy: Kirchhoff's has every component but F_y, F_z at some axes; without the
    # Munk terms the force is normal (F_y = F_z = 0) and M_x = 0 (A has no x row)
    assert np.all(np.abs(exact[[0, 3, 4, 5, 6] if term is FlatPlateAddedMass else [0, 4, 5, 6]]) > 0)
    if term is NoMunkAddedMass:
        assert exact[1] == exact[2] == exact[3] == 0.0
    errs = []
    for n in (8, 16, 32, 64):
        be = np.array(_loads_fn(conv.with_(span_integration="blade_element", n_blade_elements=n), morph, term)
                      (omega, omega_dot)).ravel()
        errs.append(np.max(np.abs(be - exact) / (np.abs(exact) + 1e-30 + 1e-12 * np.abs(exact).max())))
    assert np.all(np.diff(errs) < 0), errs
    assert errs[-1] < 3e-3, errs


def test_the_air_takes_no_net_work_its_power_is_the_rate_of_its_energy():
    """M . omega = -d/dt (1/2 omega . A omega) at any omega, omega' (an inertia does no net work)."""
    morph = Morphology.fruit_fly()
    fn = _loads_fn(ON, morph)
    A = np.array(ca.DM(added_mass_tensor(morph, ON)))
    rng = np.random.default_rng(3)
    for _ in range(5):
        w, wd = rng.normal(size=3) * 500, rng.normal(size=3) * 3e5
        out = np.array(fn(w, wd)).ravel()
        assert out[3:6] @ w == pytest.approx(-(w @ A @ wd), rel=1e-12)
        assert out[6] == pytest.approx(0.5 * w @ A @ w, rel=1e-14)


def _integrate(model, x0, p, t_grid, tol):
    opts = dict(abstol=tol, reltol=tol, max_num_steps=10 ** 6, linear_multistep_method="adams")
    integ = ca.integrator("I", "cvodes", model.ode, float(t_grid[0]), list(t_grid[1:]), opts)
    return np.hstack([np.asarray(x0, dtype=float)[:, None], np.array(integ(x0=x0, p=p)["xf"])])


def test_energy_with_the_airs_kinetic_energy_is_conserved_in_an_ideal_fluid():
    """Added mass alone (no circulatory or dissipative air, no drive): T + T_a + springs + gravity
    is conserved along a CVODES transient, while the rigid energy alone is not."""
    model, rigid = build_model(IDEAL), build_model(IDEAL.with_(added_mass="none"))
    x0 = np.array([0.3, 0.05, -0.4, 1.0, -0.5, 2.0])
    p = P_R3[:3] + [0.0]
    t = np.linspace(0.0, 10.0, 1001)
    drifts = []
    for tol in (1e-10, 1e-12):
        X = _integrate(model, x0, p, t, tol)
        E = np.array(model.outputs.map(X.shape[1])(X, t, p)[4]).ravel()
        drifts.append(np.max(np.abs(E - E[0])) / abs(E[0]))
    assert drifts[-1] < 1e-8 and drifts[-1] < drifts[0]
    E_rigid = np.array(rigid.outputs.map(X.shape[1])(X, t, p)[4]).ravel()
    assert np.max(np.abs(E_rigid - E_rigid[0])) / abs(E_rigid[0]) > 1e-2  # T_a is a real part of it


def test_dae_and_ode_agree_with_added_mass():
    """IDAS's residual vanishes at the ODE's accelerations, and its quadratures are the ODE's."""
    model = build_model(ON)
    rng = np.random.default_rng(11)
    for _ in range(3):
        x = rng.uniform(-1, 1, 6) * [1.2, 0.5, 1.5, 20, 8, 30]
        t = float(rng.uniform())
        ode = model.ode(t=t, x=x, p=P_R3)
        z = np.array(ode["ode"]).ravel()[3:]
        dae = model.dae(t=t, x=x, z=z, p=P_R3)
        np.testing.assert_allclose(np.array(dae["alg"]).ravel(), 0.0, atol=1e-9 * np.abs(z).max())
        np.testing.assert_allclose(np.array(dae["quad"]).ravel(), np.array(ode["quad"]).ravel(), rtol=1e-10)


@pytest.mark.parametrize("conv", [ON, NO_MUNK, ON.with_(span_integration="blade_element", n_blade_elements=12)],
                         ids=["kirchhoff", "no_munk", "blade_elements"])
def test_symbolic_fields_reach_the_added_mass(conv):
    """build_model(symbolic=...) keeps working with added mass on: at the nominal values it is the
    numeric model, and a doubled rho_air (and another pitch axis) is the numeric model of them."""
    morph = Morphology.fruit_fly()
    names = ("rho_air", "C_rd", "x0_hat", "I_yy")
    sym = build_model(conv, morph, symbolic=names)
    x, t = np.array([0.3, 0.1, -0.5, 5.0, -2.0, 10.0]), 0.3
    for changes in ({}, {"rho_air": 2 * morph.rho_air, "x0_hat": 0.2}):
        m = morph.with_(**changes)
        num = build_model(conv, m)
        extra = [getattr(m, n) for n in names]
        np.testing.assert_allclose(np.array(sym.rhs(x, t, P_R3 + extra)), np.array(num.rhs(x, t, P_R3)), rtol=1e-12)
        np.testing.assert_allclose(float(sym.outputs(x, t, P_R3 + extra)[4]), float(num.outputs(x, t, P_R3)[4]),
                                   rtol=1e-12)


def test_R3_transient_with_added_mass_is_plausibly_different():
    """The air's inertia adds to the stroke's: at R3's k_s, resonant for the rigid wing alone,
    the stroke is detuned below resonance and its amplitude falls; the run stays in range."""
    from ocp import Simulator

    off = Simulator(build_model()).run(*P_R3)
    on = Simulator(build_model(ON)).run(*P_R3)
    assert off.status == "ok" and on.status == "ok"
    assert on.stroke_amp < 0.9 * off.stroke_amp
    assert abs(on.L / off.L - 1) > 0.05 and abs(on.PL / off.PL - 1) > 0.05
    assert 0.2 < on.L / off.L < 5 and 0.2 < on.PL / off.PL < 5
    # an inertia does no work over a cycle: the air's mean power is still what the drive puts in
    assert on.mean_aero_power == pytest.approx(-on.mean_power, rel=1e-3)


# --- Kirchhoff's load and the load without its Munk terms ("flat_plate_no_munk") ----------------------
@pytest.mark.parametrize("x0_hat,chord_side,r0", [(0.0, -1, 0.0), (0.25, 1, 0.0), (0.5, -1, 0.5e-3)])
def test_the_two_forms_differ_by_exactly_the_munk_terms(x0_hat, chord_side, r0):
    """Kirchhoff minus no-Munk is ``-(omega x A omega)`` in the moment and ``-(omega x P)`` in the
    force, with A and P by quadrature of the strips; the pitching moments are the module
    docstring's, side by side; the normal forces and the energies are the same."""
    morph = Morphology.fruit_fly().with_(x0_hat=x0_hat, r0=r0)
    conv = ON.with_(chord_side=chord_side)
    A, (p_y, p_z) = tensor_by_quadrature(morph, chord_side)
    a_yy, a_yz, a_zz = A[1, 1], A[1, 2], A[2, 2]
    kirchhoff, no_munk = _loads_fn(conv, morph, FlatPlateAddedMass), _loads_fn(conv, morph, NoMunkAddedMass)
    rng = np.random.default_rng(17)
    for _ in range(5):
        w, wd = rng.normal(size=3) * 500, rng.normal(size=3) * 3e5
        K, N = (np.array(f(w, wd)).ravel() for f in (kirchhoff, no_munk))
        munk_M = -np.cross(w, A @ w)
        munk_F = -np.cross(w, [p_y * w[1] + p_z * w[2], 0.0, 0.0])
        scale_M, scale_F = np.abs(K[3:6]).max(), np.abs(K[:3]).max()
        np.testing.assert_allclose(K[3:6] - N[3:6], munk_M, rtol=1e-9, atol=1e-10 * scale_M)
        np.testing.assert_allclose(K[:3] - N[:3], munk_F, rtol=1e-9, atol=1e-10 * scale_F)
        assert K[4] == pytest.approx(-a_yy * wd[1] - a_yz * (wd[2] - w[0] * w[1]) + a_zz * w[0] * w[2], rel=1e-9)
        assert N[4] == pytest.approx(-a_yy * wd[1] - a_yz * wd[2], rel=1e-9)
        np.testing.assert_allclose(N[3:6], -A @ wd, rtol=1e-9, atol=1e-10 * scale_M)
        assert N[0] == pytest.approx(K[0], rel=1e-12) and N[1] == N[2] == 0.0
        assert N[6] == pytest.approx(K[6], rel=1e-14) == pytest.approx(0.5 * w @ A @ w, rel=1e-9)


def _wing_rates(q, dq, ddq):
    """``(omega [rad/s], omega' [rad/s^2])`` in the wing frame of Euler angles, rates and accelerations
    (the zxy sequence of ``dynamics.frames``)."""
    qs, dqs, ddqs = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("ddq", 3)
    w = frames.euler_axes(qs) @ dqs
    fn = ca.Function("w", [qs, dqs, ddqs], [w, frames.euler_axes(qs) @ ddqs + ca.jtimes(w, qs, dqs)])
    return (np.array(v).ravel() for v in fn(q, dq, ddq))


@pytest.mark.parametrize("term", [FlatPlateAddedMass, NoMunkAddedMass])
def test_the_normal_force_of_a_flapping_plate_is_sane_and_dickinsons(term):
    """A planar stroke (theta = 0) of a plate pitching about mid-chord: both forms' normal force is
    Sane & Dickinson's (2002) ``pi/4 rho (phi'' sin(alpha) + phi' alpha' cos(alpha)) int r c^2 dr``
    with ``alpha = pi/2 - psi`` (the plate faces the stroke at psi = 0), the rate of the normal
    velocity. The normal component of mid-chord's inertial acceleration would instead drop the
    ``phi' alpha' cos(alpha)`` term (its centripetal part cancels it)."""
    morph = Morphology.fruit_fly().with_(x0_hat=0.5)
    q, dq, ddq = np.array([0.4, 0.0, -0.6]), np.array([900.0, 0.0, -1500.0]), np.array([4e5, 0.0, 2e6])
    w, wd = _wing_rates(q, dq, ddq)
    F = np.array(_loads_fn(ON, morph, term)(w, wd)).ravel()[:3]
    m_S12 = math.pi / 4 * morph.rho_air * span_integral(morph, 1, 2)
    phi_d, phi_dd, alpha, alpha_d = dq[0], ddq[0], math.pi / 2 - q[2], -dq[2]
    sane_dickinson = m_S12 * (phi_dd * math.sin(alpha) + phi_d * alpha_d * math.cos(alpha))
    assert F[0] == pytest.approx(sane_dickinson, rel=1e-9)
    # -m (a_mid . e_x) with a_mid = omega' x p + omega x (omega x p), p = (0, r, 0) here: per unit r
    a_normal = (np.cross(wd, [0, 1, 0]) + np.cross(w, np.cross(w, [0, 1, 0])))[0]
    inertial = -m_S12 * a_normal
    assert inertial == pytest.approx(m_S12 * phi_dd * math.sin(alpha), rel=1e-9)
    assert abs(inertial - sane_dickinson) == pytest.approx(m_S12 * abs(phi_d * alpha_d * math.cos(alpha)), rel=1e-9)


def _angular_momentum(model, X):
    """``R(q) (I + A) omega`` [kg m^2/s] of wing and air about the root, in the body frame, per column of X
    (``A = 0`` without added mass)."""
    morph, conv = model.morphology, model.conventions
    I_A = np.array(ca.DM(inertia_tensor(morph, conv)))
    if conv.added_mass != "none":
        I_A = I_A + np.array(ca.DM(added_mass_tensor(morph, conv)))
    omega = np.array(model.outputs.map(X.shape[1])(X, 0.0, [0.0] * 4)[7])
    R = ca.Function("R", [q := ca.SX.sym("q", 3)], [frames.rotation_matrix(q, conv.euler_sequence)])
    return np.column_stack([np.array(R(X[:3, i])) @ I_A @ omega[:, i] for i in range(X.shape[1])])


@pytest.mark.parametrize("form", ["flat_plate", "flat_plate_no_munk"])
def test_without_the_munk_terms_energy_is_conserved_but_it_is_not_an_inertia(form):
    """The wing turning freely about its root (no springs, drive, gravity or circulatory air): the
    energy ``T + T_a`` is conserved with either form (the Munk terms are gyroscopic and do no
    work), but the angular momentum ``R (I + A) omega`` of wing and air only with Kirchhoff's:
    without its Munk terms the air's load is not that of an added inertia."""
    conv = Conventions(added_mass=form, include_aerodynamics=False, include_gravity=False)
    model = build_model(conv)
    x0, p = np.array([0.3, 0.05, -0.4, 1.0, -0.5, 2.0]), [0.0] * 4
    t = np.linspace(0.0, 1.0, 101)  # one wingbeat
    X = _integrate(model, x0, p, t, 1e-12)
    assert np.abs(X[1]).max() < 1.0  # far from the gimbal singularity theta = pi/2
    E = np.array(model.outputs.map(X.shape[1])(X, t, p)[4]).ravel()
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-8
    H = _angular_momentum(model, X)
    drift = np.max(np.linalg.norm(H - H[:, :1], axis=0)) / np.linalg.norm(H[:, 0])
    if form == "flat_plate":
        assert drift < 1e-7
    else:
        assert drift > 0.1  # the air's inertia is comparable to the wing's
    # both forms add the same J^T A J to the mass matrix: only the forcing tells them apart
    np.testing.assert_array_equal(_mass_matrix(conv, Morphology.fruit_fly(), x0),
                                  _mass_matrix(conv.with_(added_mass="flat_plate"), Morphology.fruit_fly(), x0))


def test_the_rigid_wing_alone_conserves_its_angular_momentum():
    """The measure of the test above, on the rigid wing without air (A = 0 then)."""
    conv = Conventions(added_mass="none", include_aerodynamics=False, include_gravity=False)
    model = build_model(conv)
    X = _integrate(model, np.array([0.3, 0.05, -0.4, 1.0, -0.5, 2.0]), [0.0] * 4, np.linspace(0.0, 1.0, 101), 1e-12)
    H = _angular_momentum(model, X)
    assert np.max(np.linalg.norm(H - H[:, :1], axis=0)) / np.linalg.norm(H[:, 0]) < 1e-7


def test_axis_acceleration_form_is_the_no_munk_form_plus_the_axis_points_centripetal_term():
    """Ke et al.'s form: each strip's normal force -m (dv_n/dt + r w_x w_y); closed form and blade
    elements agree, and its pitching moment is Kirchhoff's without a_zz w_x w_z (module docstring)."""
    from dynamics.added_mass import AxisAccelerationAddedMass, added_mass_tensor

    morph = Morphology.fruit_fly()
    conv = Conventions(added_mass="flat_plate_axis_acceleration")
    w_val, wd_val = [300.0, -700.0, 1100.0], [2e5, -4e5, 9e5]
    w = ca.SX.sym("w", 3)
    motion = contributions.WingMotion(w, morph, conv)
    term = AxisAccelerationAddedMass(morph, conv)
    closed = term.integrated(motion)
    f_closed = ca.Function("f", [w, motion.omega_dot], [closed.F, closed.M])
    F, M = (np.array(v).ravel() for v in f_closed(w_val, wd_val))
    fine = Conventions(added_mass="flat_plate_axis_acceleration", span_integration="blade_element",
                       n_blade_elements=2000)
    motion_b = contributions.WingMotion(w, morph, fine)
    elem = contributions.assemble([AxisAccelerationAddedMass(morph, fine)], motion_b)
    Fb, Mb = (np.array(v).ravel() for v in ca.Function("g", [w, motion_b.omega_dot], [elem.F, elem.M])(w_val, wd_val))
    np.testing.assert_allclose(Fb, F, rtol=2e-3, atol=1e-3 * np.abs(F).max())
    np.testing.assert_allclose(Mb, M, rtol=2e-3, atol=1e-3 * np.abs(M).max())
    A = np.array(added_mass_tensor(morph, conv))
    kirchhoff_y = -(A @ wd_val)[1] - np.cross(w_val, A @ w_val)[1]
    assert M[1] == pytest.approx(kirchhoff_y - A[2, 2] * w_val[0] * w_val[2], rel=1e-12)


@pytest.mark.parametrize("form,conserved", [("flat_plate", True), ("flat_plate_no_munk", True),
                                            ("flat_plate_axis_acceleration", False)])
def test_energy_with_springs_is_conserved_by_the_inertial_forms_only(form, conserved):
    """Air's circulatory loads, gravity and drive off, springs on, a 3-D transient from a nonzero state
    (the shipped CVODES simulator, ocp.simulate): the total energy (wing kinetic + springs + the
    air's kinetic energy ``1/2 omega . A omega``, the ``energy`` output) is conserved to the
    integration error with Kirchhoff's load and without its Munk terms, and drifts far above it with
    the load from the pitch-axis point's acceleration (its centripetal part ``r w_x w_y`` does work:
    dynamics/added_mass.py)."""
    from ocp import ShootingOptions, Simulator

    conv = Conventions(added_mass=form, include_aerodynamics=False, include_gravity=False)
    model = build_model(conv)
    x0 = [0.3, 0.05, -0.4, 1.0, -0.5, 2.0]
    drifts = []
    for tol in (1e-10, 1e-13):
        sim = Simulator(model, ShootingOptions(n_wingbeats=10, n_average=1, rtol=tol, atol=tol))
        res = sim.run(*P_R3[:3], 0.0, x0=x0)
        assert res.in_range, res.status  # undriven: the status says only that PL is undefined
        assert np.abs(res.x[1]).max() < 1.0  # far from the gimbal singularity theta = pi/2
        E = sim.dense_outputs(res)["energy"]
        drifts.append(np.max(np.abs(E - E[0])) / abs(E[0]))
    if conserved:
        assert drifts[-1] < 1e-8
        assert drifts[-1] < drifts[0]  # the drift is the integrator's: it falls with the tolerance
    else:
        assert drifts[-1] > 1e-2  # a million times the conservative forms' drift
        assert drifts[-1] == pytest.approx(drifts[0], rel=1e-3)  # the model's, not the integrator's
