"""Quasi-steady aerodynamics against closed forms, sign laws and the blade-element sum."""
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pandas as pd
import pytest
import scipy.integrate

from dynamics import Conventions, Morphology, aerodynamics, build_model, frames
from dynamics.conventions import KE2021_ROTATIONAL_COEFFICIENT, THIN_AIRFOIL

from . import _tables

DATA = Path(__file__).resolve().parents[1] / "data"
EXACT = Conventions(smoothing=0.0)
THIN = EXACT.with_(rotational_coefficient=THIN_AIRFOIL)
"""``EXACT`` with the paper's rotational coefficient ``pi (3/4 - x0)``, for the closed forms of
thin-airfoil theory (the default is Ke et al. 2021's constant)."""


def aero(conv=EXACT, morph=None):
    """``omega [rad/s, wing frame] -> (F [N], M [N m], alpha [rad])`` as numpy."""
    morph = morph or Morphology.fruit_fly()
    w = ca.SX.sym("w", 3)
    F, M = aerodynamics.loads(w, morph, conv)
    fn = ca.Function("aero", [w], [F, M, aerodynamics.angle_of_attack(w, morph, conv)])

    def call(omega):
        F, M, a = fn(np.asarray(omega, dtype=float))
        return np.array(F).ravel(), np.array(M).ravel(), float(a)
    return call


def u_of(omega):
    """Element velocity per unit radius, ``U / r = (-w_z, 0, w_x)``."""
    return np.array([-omega[2], 0.0, omega[0]])


def omega_for(alpha, speed, chord_side=-1, ux_sign=1.0):
    """Wing-frame omega (w_y = 0) whose element velocity has angle of attack ``alpha`` (paper range).

    The leading edge is towards ``-chord_side * e_z``; u = speed (ux_sign sin a, 0, -chord_side cos a).
    """
    ux = ux_sign * speed * math.sin(alpha)
    uz = -chord_side * speed * math.cos(alpha)
    return np.array([uz, 0.0, -ux])


def test_dickinson_coefficients_match_hand_values():
    ref = pd.read_csv(DATA / "dickinson_coefficients.csv", comment="#")
    for row in ref.itertuples():
        a = math.radians(row.alpha_deg)
        assert float(aerodynamics.lift_coefficient(a)) == pytest.approx(row.C_L, abs=1e-9)
        assert float(aerodynamics.drag_coefficient(a)) == pytest.approx(row.C_D, abs=1e-9)


def test_centre_of_pressure_and_rotational_coefficient():
    assert aerodynamics.centre_of_pressure_fraction(0.0) == pytest.approx(0.05)
    assert aerodynamics.centre_of_pressure_fraction(math.pi / 2) == pytest.approx(0.46)
    fly = Morphology.fruit_fly()
    # the default is Ke et al. 2021's constant, on every pitch axis
    assert aerodynamics.rotational_coefficient(fly) == KE2021_ROTATIONAL_COEFFICIENT == 0.775
    assert aerodynamics.rotational_coefficient(fly.with_(x0_hat=0.25), EXACT, x0=0.5) == 0.775
    # the paper's thin-airfoil pi (3/4 - x0) follows the axis
    assert aerodynamics.rotational_coefficient(fly, THIN) == pytest.approx(0.75 * math.pi)
    assert aerodynamics.rotational_coefficient(fly.with_(x0_hat=0.25), THIN) == pytest.approx(0.5 * math.pi)
    assert aerodynamics.rotational_coefficient(fly, THIN, x0=0.5) == pytest.approx(0.25 * math.pi)
    fitted = EXACT.with_(rotational_coefficient=1.55)
    assert aerodynamics.rotational_coefficient(fly.with_(x0_hat=0.25), fitted) == 1.55


@pytest.mark.parametrize("chord_side", [-1, 1])
@pytest.mark.parametrize("alpha_deg", [0.0, 30.0, 45.0, 90.0, 120.0, 170.0])
def test_angle_of_attack_of_the_element_velocity(chord_side, alpha_deg):
    a = math.radians(alpha_deg)
    for aoa_range, expected in (("paper", a), ("folded", min(a, math.pi - a))):
        f = aero(EXACT.with_(chord_side=chord_side, aoa_range=aoa_range))
        _, _, alpha = f(omega_for(a, 500.0, chord_side))
        assert alpha == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("model_path", [False, True])
def test_leading_edge_first_at_45_deg_gives_upward_lift_of_closed_form_size(model_path):
    """Stroke phi' > 0 at phi = theta = 0 moves the span along -X; pitch psi = -45 deg puts the
    leading edge ahead and above the trailing edge (nose up): alpha = 45 deg, lift along +Z."""
    # no added mass: through the model, the lift output would carry the air's inertia reaction too
    morph, conv = Morphology.fruit_fly(), EXACT.with_(include_gravity=False, added_mass="none")
    dphi = 2.5  # rad per wingbeat
    q = np.array([0.0, 0.0, -math.pi / 4])
    dq = np.array([dphi, 0.0, 0.0])
    omega = morph.f * np.array(ca.DM(frames.euler_axes(ca.DM(q)))).dot(dq)
    assert omega[1] == pytest.approx(0.0, abs=1e-15)  # w_y = 0: translational loads only
    speed = np.linalg.norm(u_of(omega))
    assert speed == pytest.approx(morph.f * dphi, rel=1e-14)
    scale = 0.5 * morph.rho_air * speed ** 2 * morph.chord_moment(2, 1)
    C_L, C_D = (float(c(math.pi / 4)) for c in (aerodynamics.lift_coefficient, aerodynamics.drag_coefficient))
    if model_path:
        model = build_model(conv, morph)
        out = model.outputs(np.r_[q, dq], 0.0, [0, 0, 0, 0])
        F_body, alpha, lift = np.array(out[5]).ravel(), float(out[2]), float(out[0])
        assert lift == pytest.approx(scale * C_L, rel=1e-12)
    else:
        F, _, alpha = aero(conv, morph)(omega)
        F_body = np.array(ca.DM(frames.rotation_matrix(ca.DM(q)))) @ F
    assert alpha == pytest.approx(math.pi / 4, abs=1e-13)
    # lift up (+Z), drag along the motion's opposite (+X), nothing sideways
    np.testing.assert_allclose(F_body, [scale * C_D, 0.0, scale * C_L], rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("conv", [EXACT, EXACT.with_(aoa_range="folded"), EXACT.with_(chord_side=1),
                                  Conventions()], ids=["paper", "folded", "chord_side+1", "smoothed"])
def test_drag_opposes_the_motion_and_lift_is_perpendicular(conv):
    """For w_y = 0 only translational loads act: F . u = -D |u|, |F x u| = L |u|."""
    morph = Morphology.fruit_fly()
    f = aero(conv, morph)
    rng = np.random.default_rng(4)
    for _ in range(20):
        omega = rng.normal(size=3) * 800.0
        omega[1] = 0.0
        F, M, alpha = f(omega)
        u = u_of(omega)
        speed = math.sqrt(u @ u + (conv.smoothing * morph.f) ** 2)
        size = 0.5 * morph.rho_air * speed * np.linalg.norm(u) * morph.chord_moment(2, 1)
        drag = size * float(aerodynamics.drag_coefficient(alpha))
        eps = conv.smoothing * morph.f
        soft_sign = abs(u[0]) / math.sqrt(u[0] ** 2 + eps ** 2)  # the smoothed sign(u_x) of the lift side
        lift = size * abs(float(aerodynamics.lift_coefficient(alpha))) * soft_sign
        assert F @ u < 0
        assert F @ u == pytest.approx(-drag * np.linalg.norm(u), rel=1e-12)
        assert np.linalg.norm(np.cross(F, u)) == pytest.approx(lift * np.linalg.norm(u), rel=1e-10)
        assert F[1] == 0.0
        assert M @ omega < 0  # the air takes energy out of a translating wing


@pytest.mark.parametrize("conv", [EXACT, Conventions()], ids=["exact", "smoothed"])
@pytest.mark.parametrize("w_y", [-900.0, -3.0, 3.0, 900.0])
def test_rotational_damping_opposes_pitch_rate(conv, w_y):
    morph = Morphology.fruit_fly()
    F, M, _ = aero(conv, morph)([0.0, w_y, 0.0])
    assert M[1] * w_y < 0
    if conv.smoothing == 0:
        # only the damping acts (|U| = 0): M_y = -1/2 rho C_rd |w_y| w_y int c^4/4 dr
        expected = -0.5 * morph.rho_air * morph.C_rd * abs(w_y) * w_y * morph.chord_moment(0, 4) / 4
        assert M[1] == pytest.approx(expected, rel=1e-13)
        # normal force on the trailing side opposes the chord's normal velocity w_y z
        z_mid = conv.chord_side * 0.5 * morph.c_bar
        assert F[0] * w_y * z_mid < 0


@pytest.mark.parametrize("aoa_range", ["paper", "folded"])
@pytest.mark.parametrize("chord_side", [-1, 1])
@pytest.mark.parametrize("alpha_deg", [10.0, 45.0, 80.0, 100.0, 135.0, 160.0, 175.0])
def test_lift_points_to_the_normal_force_side(aoa_range, chord_side, alpha_deg, request):
    """A plate's pressure force is normal to it and opposes its normal velocity: the lift
    component (perpendicular to u) must lie on the side of -sign(u_x) e_x, leading or trailing
    edge first (alpha > 90 deg).

    The literal reading evaluates the Dickinson fit beyond its 0-90 deg range: C_L(alpha) < 0
    (lift flipped to the normal-force side) only for 91.7 < alpha < 168.6 deg; near 180 deg
    (trailing edge first, edgewise) C_L -> 0.67 > 0 puts the lift on the wrong side.
    """
    if aoa_range == "paper" and alpha_deg > 168.6:
        request.applymarker(pytest.mark.xfail(
            strict=True, reason="literal Dickinson fit beyond 168.6 deg: lift opposite the normal force"))
    conv = EXACT.with_(aoa_range=aoa_range, chord_side=chord_side)
    f = aero(conv)
    for ux_sign in (-1.0, 1.0):
        omega = omega_for(math.radians(alpha_deg), 600.0, chord_side, ux_sign)
        F, _, alpha = f(omega)
        u = u_of(omega)
        lift_vec = F - (F @ u) / (u @ u) * u
        normal_side = np.array([-np.sign(u[0]), 0.0, 0.0])
        assert lift_vec @ normal_side > 0
        # the size: the fit at alpha (paper) or at the folded angle min(alpha, pi - alpha)
        a = math.radians(alpha_deg)
        a_fit = a if aoa_range == "paper" else min(a, math.pi - a)
        size = 0.5 * Morphology.fruit_fly().rho_air * (u @ u) * Morphology.fruit_fly().chord_moment(2, 1)
        assert np.linalg.norm(lift_vec) == pytest.approx(size * abs(float(aerodynamics.lift_coefficient(a_fit))),
                                                         rel=1e-12)


@pytest.mark.parametrize("chord_side", [-1, 1])
@pytest.mark.parametrize("leading_first", [True, False])
@pytest.mark.parametrize("w_y", [-400.0, 400.0])
def test_rotational_force_opposes_normal_velocity_at_three_quarter_chord(chord_side, leading_first, w_y):
    """Thin-airfoil sign of the Sane & Dickinson force: it opposes the plate's normal velocity
    w_y z_3/4 (from pitching about the leading edge) at three-quarter chord, of size
    C_rot rho |u| |w_y| int r c^2 dr (damping switched off with C_rd = 0)."""
    morph = Morphology.fruit_fly().with_(C_rd=0.0)
    conv = EXACT.with_(chord_side=chord_side)
    f = aero(conv, morph)
    alpha = math.radians(30.0 if leading_first else 150.0)
    omega = omega_for(alpha, 700.0, chord_side)
    F0, _, _ = f(omega)
    omega[1] = w_y
    F1, _, _ = f(omega)
    F_rot = F1 - F0  # the translational loads do not depend on w_y
    z34 = chord_side * 0.75 * morph.c_bar
    assert F_rot[0] * (w_y * z34) < 0
    np.testing.assert_allclose(F_rot[1:], 0.0, atol=1e-18)
    size = aerodynamics.rotational_coefficient(morph) * morph.rho_air * np.linalg.norm(u_of(omega)) \
        * abs(w_y) * morph.chord_moment(1, 2)
    assert abs(F_rot[0]) == pytest.approx(size, rel=1e-12)


def _blade_element_errors(ns, omega, conv, morph=None):
    exact_F, exact_M, _ = aero(conv, morph)(omega)
    errs = []
    for n in ns:
        F, M, _ = aero(conv.with_(span_integration="blade_element", n_blade_elements=int(n)), morph)(omega)
        errs.append(max(np.linalg.norm(F - exact_F) / np.linalg.norm(exact_F),
                        np.linalg.norm(M - exact_M) / np.linalg.norm(exact_M)))
    return np.array(errs)


MORPHS = {
    "leading_edge": {},
    "x0=0.25": dict(x0_hat=0.25),
    "x0=0.5": dict(x0_hat=0.5),
    "root_offset": dict(r0=0.6e-3, x0_hat=0.25),
    "table": dict(planform="beta_check"),
    "table_x0=0.5": dict(planform="beta_check", x0_hat=0.5),
    "table_axis": dict(planform=_tables.AXIS),
}
"""Morphologies of the agreement tests: changes to the fruit fly (``table_axis``: a span-varying axis)."""


@pytest.fixture
def morph_of(monkeypatch):
    _tables.install(monkeypatch, _tables.AXIS, _tables.axis_text())
    return lambda name: Morphology.fruit_fly().with_(**MORPHS[name])


@pytest.mark.parametrize("morph_name", list(MORPHS))
@pytest.mark.parametrize("conv", [EXACT, Conventions().with_(rotational_force_point="mid_chord", chord_side=1,
                                                             aoa_range="folded"),
                                  THIN],
                         ids=["default", "flipped", "thin_airfoil_C_rot"])
def test_blade_elements_converge_to_the_exact_chord_moments(conv, morph_name, morph_of):
    """Midpoint sums over span (and chord, for the damping) approach the closed form, for every
    pitch axis (each load's arm, the damping's chord limits and C_rot follow it), a root offset
    and a tabulated planform with a constant or a span-varying axis.

    The beta chord behaves like (1 - r)^(q - 1) at the tip (q - 1 = 0.52): the midpoint rule
    then converges like n^-(1 + 0.52) for the moments with c^1, slower than n^-2.
    """
    omega = np.array([350.0, -260.0, 610.0])  # translation and pitch together: every load term
    ns = np.array([8, 16, 32, 64])
    errs = _blade_element_errors(ns, omega, conv, morph_of(morph_name))
    assert np.all(np.diff(errs) < 0)
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert order > 1.3, f"observed order {order:.2f}, errors {errs}"
    assert errs[-1] < 3e-3


def test_the_pitching_moment_about_an_offset_axis_by_hand():
    """A rectangular plate (chord 1 mm, span 3 mm from the root, r0 = 0) pitching about the axis a
    quarter chord behind its leading edge (x0_hat = 0.25), chord side -1 (z < 0 behind the leading
    edge), moving at omega = (0, 200, 500) rad/s, rotational force at mid-chord, no damping (C_rd = 0).

    The flow per unit radius is u = (-w_z, 0, w_x) = (-500, 0, 0): the plate faces it, alpha = 90 deg,
    so the centre of pressure is h = 0.82 / 2 + 0.05 = 0.46 chords behind the leading edge, 0.21 mm
    behind the axis, at z = -0.21e-3 m. Only the normal force F_x has a pitching moment (lift lies
    along z, in the plate): M_y = z F_x, the arm times the force.

    - drag, normal to the plate: F_x = 1/2 rho C_D(90 deg) |u|^2 c int_0^R r^2 dr
      = 0.5 * 1.225 * C_D * 500^2 * 1e-3 * (3e-3)^3 / 3 = 4.7696e-6 N, C_D(90) = 1.92 - 1.55 cos(173.78 deg);
      M_y = -0.21e-3 m * F_x = -1.0016e-9 N m;
    - rotational force, C_rot = pi (3/4 - 1/4) = pi/2, at mid-chord, (1/2 - 1/4) c = 0.25 mm behind
      the axis, z = -0.25e-3 m: F_x = -sigma C_rot rho |u| w_y c^2 int_0^R r dr
      = pi/2 * 1.225 * 500 * 200 * (1e-3)^2 * (3e-3)^2 / 2 = 8.659e-7 N; M_y = -0.25e-3 m * F_x.
    """
    rect = Morphology.fruit_fly().with_(R=3e-3, c_bar=1e-3, r1_hat=0.5, r2_hat=1 / math.sqrt(3), x0_hat=0.25,
                                        C_rd=0.0)
    np.testing.assert_allclose(rect.chord([0.1, 0.5, 0.9]), 1e-3, rtol=1e-13)  # a rectangle
    # the hand values take the paper's rotational coefficient pi (3/4 - x0)
    conv = THIN.with_(rotational_force_point="mid_chord")
    C_D = 1.92 - 1.55 * math.cos(math.radians(2.04 * 90 - 9.82))
    F_drag = 0.5 * 1.225 * C_D * 500.0 ** 2 * 1e-3 * (3e-3) ** 3 / 3
    F_rot = math.pi / 2 * 1.225 * 500.0 * 200.0 * (1e-3) ** 2 * (3e-3) ** 2 / 2
    assert F_drag == pytest.approx(4.7696e-6, rel=1e-4) and F_rot == pytest.approx(8.659e-7, rel=1e-3)
    M_y = -0.21e-3 * F_drag - 0.25e-3 * F_rot
    for span in ("exact", "blade_element"):
        F, M, alpha = aero(conv.with_(span_integration=span), rect)([0.0, 200.0, 500.0])
        assert alpha == pytest.approx(math.pi / 2, abs=1e-15)
        rel = 1e-12 if span == "exact" else 1e-4
        assert F[0] == pytest.approx(F_drag + F_rot, rel=rel)
        assert M[1] == pytest.approx(M_y, rel=rel)
    # about the leading edge (x0_hat = 0) the same forces have the longer arms 0.46 c and 0.5 c, and
    # C_rot = 3 pi / 4
    _, M0, _ = aero(conv, rect.with_(x0_hat=0.0))([0.0, 200.0, 500.0])
    assert M0[1] == pytest.approx(-0.46e-3 * F_drag - 0.5e-3 * 1.5 * F_rot, rel=1e-12)


def _chord_integral(x0, power):
    """``int |zeta| zeta^power dzeta`` over the chord, ``zeta`` in ``[-x0, 1 - x0]`` (by quadrature,
    split where |zeta| has its kink)."""
    cuts = sorted({-x0, 1 - x0, *([0.0] if -x0 < 0 < 1 - x0 else [])})
    return sum(scipy.integrate.quad(lambda z: abs(z) * z ** power, a, b, epsabs=1e-15, epsrel=1e-12)[0]
               for a, b in zip(cuts[:-1], cuts[1:]))


@pytest.mark.parametrize("x0_hat", [0.0, 0.25, 0.5, 0.8, -0.2, 1.3])
@pytest.mark.parametrize("chord_side", [-1, 1])
def test_rotational_damping_integrates_the_chord_from_the_axis(x0_hat, chord_side):
    """Pure pitch (|U| = 0, so only the damping acts): ``F_x = -d sigma int c^3 dr int |zeta| zeta``,
    ``M_y = -d int c^4 dr int |zeta| zeta^2``, ``M_z = -int r dF_x``, the chord from the leading
    edge (zeta = -x0) to the trailing edge (1 - x0), also for an axis off the chord."""
    morph = Morphology.fruit_fly().with_(x0_hat=x0_hat)
    conv = EXACT.with_(chord_side=chord_side)
    w_y = 700.0
    d = 0.5 * morph.rho_air * morph.C_rd * abs(w_y) * w_y
    S = morph.chord_moment
    expected_F = -d * chord_side * S(0, 3) * _chord_integral(x0_hat, 1)
    expected_M = [0.0, -d * S(0, 4) * _chord_integral(x0_hat, 2), d * chord_side * S(1, 3) * _chord_integral(x0_hat, 1)]
    F, M, _ = aero(conv, morph)([0.0, w_y, 0.0])
    assert F[0] == pytest.approx(expected_F, rel=1e-12)
    np.testing.assert_allclose(M, expected_M, rtol=1e-12, atol=1e-12 * abs(expected_M[1]))
    if x0_hat == 0.0:
        assert M[1] == pytest.approx(-d * S(0, 4) / 4, rel=1e-15)  # the leading edge's c^4 / 4
    if chord_side == -1:  # the blade elements sum chord points over the same limits
        Fb, Mb, _ = aero(conv.with_(span_integration="blade_element", n_blade_elements=150), morph)([0.0, w_y, 0.0])
        assert Fb[0] == pytest.approx(expected_F, rel=5e-3) and Mb[1] == pytest.approx(expected_M[1], rel=5e-3)


@pytest.mark.parametrize("x0_hat", [0.0, 0.25])
def test_a_fitted_rotational_coefficient_is_used_as_given(x0_hat):
    """``rotational_coefficient = C``: the rotational force is ``C rho |u| |w_y| int r c^2 dr`` on any
    pitch axis (C_rd = 0 leaves the rotational force alone with the translational one)."""
    morph = Morphology.fruit_fly().with_(C_rd=0.0, x0_hat=x0_hat)
    conv = EXACT.with_(rotational_coefficient=0.775)
    omega = omega_for(math.radians(30.0), 700.0)
    F0, _, _ = aero(conv, morph)(omega)
    omega[1] = 400.0
    F1, _, _ = aero(conv, morph)(omega)
    size = 0.775 * morph.rho_air * np.linalg.norm(u_of(omega)) * 400.0 * morph.chord_moment(1, 2)
    assert abs(F1[0] - F0[0]) == pytest.approx(size, rel=1e-12)


def test_thin_airfoil_coefficient_follows_a_span_varying_axis(monkeypatch):
    """``C_rot = pi (3/4 - x0(r))`` strip by strip: the rotational force is
    ``pi rho |u| |w_y| int (3/4 - x0) r c^2 dr`` (by quadrature of the table's chord and axis)."""
    _tables.install(monkeypatch, _tables.AXIS, _tables.axis_text())
    morph = Morphology.fruit_fly().with_(C_rd=0.0, planform=_tables.AXIS)
    f = aero(THIN, morph)  # the paper's rotational coefficient, the one that follows the axis
    omega = omega_for(math.radians(30.0), 700.0)
    F0, _, _ = f(omega)
    omega[1] = 400.0
    F1, _, _ = f(omega)
    s = np.linspace(0.0, 1.0, 400001)  # the trapezoid rule on a grid far finer than the table's
    integral = scipy.integrate.trapezoid((0.75 - (0.1 + 0.4 * s)) * s * morph.R * morph.chord(s) ** 2, s) * morph.R
    size = math.pi * morph.rho_air * np.linalg.norm(u_of(omega)) * 400.0 * integral
    assert abs(F1[0] - F0[0]) == pytest.approx(size, rel=1e-6)


@pytest.mark.parametrize("x0_hat", [0.0, 0.25])
def test_a_table_sampled_from_the_beta_chord_gives_the_beta_loads(x0_hat):
    """``planform = "beta_check"`` (the fruit fly's beta chord, tabulated) reproduces the closed-form
    beta loads to the table's accuracy, with the default and the flipped choices."""
    beta = Morphology.fruit_fly().with_(x0_hat=x0_hat)
    table = beta.with_(planform="beta_check")
    for conv in (EXACT, EXACT.with_(rotational_force_point="mid_chord", chord_side=1, added_mass="flat_plate")):
        for omega in ([350.0, -260.0, 610.0], [-40.0, 900.0, 80.0]):
            (Fb, Mb, _), (Ft, Mt, _) = aero(conv, beta)(omega), aero(conv, table)(omega)
            np.testing.assert_allclose(Ft, Fb, rtol=1e-6, atol=1e-6 * np.abs(Fb).max())
            np.testing.assert_allclose(Mt, Mb, rtol=1e-6, atol=1e-6 * np.abs(Mb).max())


def test_rotational_force_at_the_translational_resultant():
    """rotational_force_point = "translational_resultant": the whole rotational force acts
    int r^2 c (h - x0) c dr / int r^2 c dr behind the axis (closed form = blade elements)."""
    from dynamics import contributions, insects
    from dynamics.aerodynamics import RotationalForce, TranslationalForce

    morph = insects.get("ke2021")  # a span-varying axis
    conv = Conventions(rotational_force_point="translational_resultant", rotational_coefficient=0.775)
    w = ca.SX.sym("w", 3)
    w_val = [400.0, 900.0, -1500.0]
    motion = contributions.WingMotion(w, morph, conv)
    rot, trans = RotationalForce(morph, conv).integrated(motion), TranslationalForce(morph, conv).integrated(motion)
    F, M, Mt, Ft = (np.array(ca.Function("f", [w], [e])(w_val)).ravel() for e in (rot.F, rot.M, trans.M, trans.F))
    # both forces act at one chordwise point: the same arm M_y / F_x
    assert M[1] / F[0] == pytest.approx(Mt[1] / Ft[0], rel=1e-9)
    fine = conv.with_(span_integration="blade_element", n_blade_elements=1500)
    motion_b = contributions.WingMotion(w, morph, fine)
    elem = contributions.assemble([RotationalForce(morph, fine)], motion_b)
    Mb = np.array(ca.Function("g", [w], [elem.M])(w_val)).ravel()
    np.testing.assert_allclose(Mb, M, rtol=2e-3, atol=1e-3 * np.abs(M).max())
