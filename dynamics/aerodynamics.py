"""Quasi-steady blade-element aerodynamics of a rigid flapping plate.

A span station at ``r`` moves with ``U(r) = omega x (r e_y)`` (spanwise flow ignored), so
``U_x = -r w_z`` and ``U_z = r w_x``: the direction of U, hence the angle of attack, does not
depend on r. Loads per element:

- translational lift and drag (Dickinson et al. 1999 fits), acting at the centre of pressure
  ``x_cp = c (0.82 alpha/pi + 0.05)`` from the leading edge;
- rotational force ``C_rot rho |U| w_y c^2 dr`` normal to the plate (Sane & Dickinson 2002,
  ``C_rot = pi (3/4 - x0_hat)``), with the sign of the thin-airfoil force, opposing the plate's
  normal velocity at three-quarter chord;
- rotational damping ``-1/2 rho C_rd |w_y| w_y |z| z dz dr`` normal to the plate at
  ``r e_y + z e_z`` (Whitney & Wood 2010).

All functions take the wing angular velocity in the wing frame [rad/s] and return SI loads in
the wing frame. ``loads`` integrates over the span either by closed-form chord moments or by
explicit blade elements (``Conventions.span_integration``); both must agree (tested).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .conventions import Conventions
from .morphology import Morphology

_DEG = math.pi / 180


def lift_coefficient(alpha):
    """Dickinson et al. (1999) lift coefficient, ``alpha`` [rad] (CasADi or float)."""
    return 0.225 + 1.58 * ca.sin((2.13 * alpha / _DEG - 7.2) * _DEG)


def drag_coefficient(alpha):
    """Dickinson et al. (1999) drag coefficient, ``alpha`` [rad]."""
    return 1.92 - 1.55 * ca.cos((2.04 * alpha / _DEG - 9.82) * _DEG)


def centre_of_pressure_fraction(alpha):
    """Centre of pressure as a fraction of the chord from the leading edge, ``0.82 alpha/pi + 0.05``."""
    return 0.82 * alpha / math.pi + 0.05


def rotational_coefficient(morph: Morphology) -> float:
    """``C_rot = pi (0.75 - x0_hat)`` (Sane & Dickinson 2002)."""
    return math.pi * (0.75 - morph.x0_hat)


def _soft_abs(v, eps):
    return ca.sqrt(v ** 2 + eps ** 2) if eps > 0 else ca.fabs(v)


def _soft_sign(v, eps):
    return v / ca.sqrt(v ** 2 + eps ** 2) if eps > 0 else ca.sign(v)


class _Kinematics:
    """Velocity-direction quantities shared by every element (they do not depend on r).

    ``u = (u_x, 0, u_z)`` is the element velocity per unit span radius [m/s per m].
    """

    def __init__(self, u, conv: Conventions, eps):
        sigma = conv.chord_side
        self.u = u
        self.speed = ca.sqrt(ca.sumsqr(u) + eps ** 2) if eps > 0 else ca.norm_2(u)
        ux, uz = u[0], u[2]
        lead = -sigma * uz  # component of u towards the leading edge (along TE->LE)
        abs_ux = _soft_abs(ux, eps)
        sgn_x = _soft_sign(ux, eps)
        if conv.aoa_range == "paper":
            self.alpha = ca.atan2(abs_ux, lead)
            lift_side = sigma * sgn_x
            g = centre_of_pressure_fraction(self.alpha)
            self.cp_fraction = g
        else:
            self.alpha = ca.atan2(abs_ux, _soft_abs(lead, eps))
            w = 0.5 * (1 + _soft_sign(lead, eps))  # 1 when the leading edge leads
            lift_side = sigma * sgn_x * _soft_sign(lead, eps)
            g = centre_of_pressure_fraction(self.alpha)
            self.cp_fraction = w * g + (1 - w) * (1 - g)
        self.C_L = lift_coefficient(self.alpha)
        self.C_D = drag_coefficient(self.alpha)
        e_y = ca.DM([0, 1, 0])
        # lift per unit |U|^2: C_L * side * (e_y x u)/|u|;  drag: -C_D u/|u|, both times |u|^2
        self.trans_coeff = self.C_L * lift_side * self.speed * ca.cross(e_y, u) - self.C_D * self.speed * u


def _chord_fraction(kin: _Kinematics, conv: Conventions, which: str):
    if which == "trans" or conv.rotational_force_point == "centre_of_pressure":
        return kin.cp_fraction
    return 0.5


def _loads_exact(omega, morph: Morphology, conv: Conventions, eps):
    rho, sigma = morph.rho_air, conv.chord_side
    S = morph.chord_moment
    u = ca.vertcat(-omega[2], 0, omega[0])
    kin = _Kinematics(u, conv, eps)
    w_y = omega[1]
    # translational: dF = 1/2 rho c r^2 * trans_coeff dr at (0, r, sigma h c)
    f = 0.5 * rho * kin.trans_coeff
    h = _chord_fraction(kin, conv, "trans")
    F_t = f * S(2, 1)
    M_t = ca.vertcat(f[2] * S(3, 1), sigma * h * f[0] * S(2, 2), -f[0] * S(3, 1))
    # rotational: dF_x = -sigma C_rot rho |u| w_y r c^2 dr
    C_rot = rotational_coefficient(morph)
    k = -sigma * C_rot * rho * kin.speed * w_y
    h_r = _chord_fraction(kin, conv, "rot")
    F_r = ca.vertcat(k * S(1, 2), 0, 0)
    M_r = ca.vertcat(0, sigma * h_r * k * S(1, 3), -k * S(2, 2))
    # rotational damping, integrated over the chord in closed form
    d = 0.5 * rho * morph.C_rd * _soft_abs(w_y, eps) * w_y
    F_d = ca.vertcat(-d * sigma * S(0, 3) / 3, 0, 0)
    M_d = ca.vertcat(0, -d * S(0, 4) / 4, d * sigma * S(1, 3) / 3)
    return F_t + F_r + F_d, M_t + M_r + M_d


def blade_element_nodes(morph: Morphology, n: int):
    """Midpoints [m], widths [m] and chords [m] of ``n`` equal span elements."""
    edges = np.linspace(0.0, 1.0, n + 1)
    mid = 0.5 * (edges[1:] + edges[:-1])
    return mid * morph.R, np.diff(edges) * morph.R, morph.chord(mid)


def _loads_blade_elements(omega, morph: Morphology, conv: Conventions, eps):
    """Explicit sum over span elements (and chord points for the damping), in 3-D vectors."""
    rho, sigma = morph.rho_air, conv.chord_side
    e_y, e_z = ca.DM([0, 1, 0]), ca.DM([0, 0, 1])
    chord_dir = sigma * e_z
    w_y = omega[1]
    C_rot = rotational_coefficient(morph)
    n = conv.n_blade_elements
    zeta = (np.arange(n) + 0.5) / n  # chord points for the damping (fractions of c)
    damping = 0.5 * rho * morph.C_rd * _soft_abs(w_y, eps) * w_y
    F = ca.DM.zeros(3)
    M = ca.DM.zeros(3)
    for r, dr, c in zip(*blade_element_nodes(morph, n)):
        U = ca.cross(omega, r * e_y)
        kin = _Kinematics(U / r, conv, eps)
        speed = r * kin.speed
        dF_t = 0.5 * rho * c * dr * r ** 2 * kin.trans_coeff
        r_cp = r * e_y + kin.cp_fraction * c * chord_dir
        dF_r = ca.vertcat(-sigma * C_rot * rho * speed * w_y * c ** 2 * dr, 0, 0)
        r_rot = r * e_y + _chord_fraction(kin, conv, "rot") * c * chord_dir
        F = F + dF_t + dF_r
        M = M + ca.cross(r_cp, dF_t) + ca.cross(r_rot, dF_r)
        # damping: dF_x(z) = -d |z| z dz dr at (0, r, z); its chord sums are numbers, so the
        # moment (0, z dF_x, -r dF_x) summed over the chord points needs no symbolic loop
        z = sigma * zeta * c
        dz = c / n
        s2, s3 = float(np.sum(np.abs(z) * z) * dz), float(np.sum(np.abs(z) * z ** 2) * dz)
        F = F + ca.vertcat(-damping * s2 * dr, 0, 0)
        M = M + ca.vertcat(0, -damping * s3 * dr, r * damping * s2 * dr)
    return F, M


def loads(omega, morph: Morphology, conv: Conventions | None = None):
    """Aerodynamic force and moment about the wing root, in the wing frame.

    Parameters
    ----------
    omega : casadi SX/MX (3,)
        Wing angular velocity in the wing frame [rad/s].
    morph : Morphology
    conv : Conventions, optional

    Returns
    -------
    F, M : casadi (3,)
        Total force [N] and moment [N m] (translational + rotational + damping), MODEL.md
        "Aerodynamics".
    """
    conv = conv or Conventions()
    eps = conv.smoothing * morph.f  # rad/wingbeat -> rad/s
    if conv.span_integration == "exact":
        return _loads_exact(omega, morph, conv, eps)
    return _loads_blade_elements(omega, morph, conv, eps)


def angle_of_attack(omega, morph: Morphology, conv: Conventions | None = None):
    """Angle of attack [rad] (the same at every span station)."""
    conv = conv or Conventions()
    u = ca.vertcat(-omega[2], 0, omega[0])
    return _Kinematics(u, conv, conv.smoothing * morph.f).alpha
