"""Quasi-steady aerodynamics against closed forms, sign laws and the blade-element sum."""
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pandas as pd
import pytest

from dynamics import Conventions, Morphology, aerodynamics, build_model, frames

DATA = Path(__file__).resolve().parents[1] / "data"
EXACT = Conventions(smoothing=0.0)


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
    assert aerodynamics.rotational_coefficient(Morphology.fruit_fly()) == pytest.approx(0.75 * math.pi)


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
    morph, conv = Morphology.fruit_fly(), EXACT.with_(include_gravity=False)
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


def _blade_element_errors(ns, omega, conv):
    exact_F, exact_M, _ = aero(conv)(omega)
    errs = []
    for n in ns:
        F, M, _ = aero(conv.with_(span_integration="blade_element", n_blade_elements=int(n)))(omega)
        errs.append(max(np.linalg.norm(F - exact_F) / np.linalg.norm(exact_F),
                        np.linalg.norm(M - exact_M) / np.linalg.norm(exact_M)))
    return np.array(errs)


@pytest.mark.parametrize("conv", [EXACT, Conventions().with_(rotational_force_point="mid_chord", chord_side=1,
                                                             aoa_range="folded")],
                         ids=["default", "flipped"])
def test_blade_elements_converge_to_the_exact_chord_moments(conv):
    """Midpoint sums over span (and chord, for the damping) approach the closed form.

    The beta chord behaves like (1 - r)^(q - 1) at the tip (q - 1 = 0.52): the midpoint rule
    then converges like n^-(1 + 0.52) for the moments with c^1, slower than n^-2.
    """
    omega = np.array([350.0, -260.0, 610.0])  # translation and pitch together: every load term
    ns = np.array([8, 16, 32, 64])
    errs = _blade_element_errors(ns, omega, conv)
    assert np.all(np.diff(errs) < 0)
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert order > 1.3, f"observed order {order:.2f}, errors {errs}"
    assert errs[-1] < 3e-3
