"""Quasi-steady blade-element aerodynamics of a rigid flapping plate.

A span station at ``r`` (from the stroke axis, over ``[r0, r0 + R]``) moves with
``U(r) = omega x (r e_y)`` (spanwise flow ignored), so ``U_x = -r w_z`` and ``U_z = r w_x``:
the direction of U, hence the angle of attack, does not depend on r. Every load takes its
chordwise arm from the pitch axis (the span axis y), which lies ``x0`` chords behind the
leading edge (``Morphology.x0_hat``, or a planform table's span-varying axis); a point
``g`` chords behind the leading edge sits at ``z = sigma (g - x0) c``. Loads per element:

- translational lift and drag (Dickinson et al. 1999 fits), acting at the centre of pressure
  ``h = 0.82 alpha/pi + 0.05`` chords behind the leading edge, ``z = sigma (h - x0) c``;
- rotational force ``C_rot rho |U| w_y c^2 dr`` normal to the plate (Sane & Dickinson 2002,
  ``C_rot = pi (3/4 - x0)`` or a fitted constant, ``Conventions.rotational_coefficient``), with
  the sign of the thin-airfoil force, opposing the plate's normal velocity at three-quarter
  chord, at the centre of pressure or at mid-chord, ``z = sigma (1/2 - x0) c``;
- rotational damping ``-1/2 rho C_rd |w_y| w_y |z| z dz dr`` normal to the plate at
  ``r e_y + z e_z`` for ``z = sigma zeta c``, ``zeta`` in ``[-x0, 1 - x0]`` (Whitney & Wood 2010).

Each of the three is a :class:`dynamics.contributions.Contribution` (listed in
:data:`CONTRIBUTIONS`, switched on by ``Conventions.include_aerodynamics``) and depends on the
wing angular velocity in the wing frame [rad/s] only; each gives SI loads in the wing frame,
integrated over the span either by closed-form chord moments or by explicit blade elements
(``Conventions.span_integration``); both must agree (tested). The closed forms are polynomials
in ``x0`` inside the moments ``S(a, b, k) = int r^a c^b x0^k dr`` (``Morphology.chord_moment``);
for ``x0 = 0`` every term with ``k > 0`` vanishes and is left out of the expression, so the
model of a wing pitching about its leading edge is the same expression as before the axis
entered the arms. ``loads`` is their sum.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .contributions import Contribution, Load, SpanElement, WingMotion, assemble
from .conventions import THIN_AIRFOIL, Conventions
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


def rotational_coefficient(morph: Morphology, conv: Conventions | None = None, x0=None):
    """``C_rot`` [-] of a strip whose pitch axis is ``x0`` chords behind the leading edge.

    ``pi (3/4 - x0)`` (Sane & Dickinson 2002) for ``Conventions.rotational_coefficient =
    "thin_airfoil"`` (the paper's), else that field's constant (default 0.775). ``x0`` defaults
    to ``morph.x0_hat`` (a number or a CasADi symbol).
    """
    value = (conv or Conventions()).rotational_coefficient
    if value != THIN_AIRFOIL:
        return value
    return math.pi * (0.75 - (morph.x0_hat if x0 is None else x0))


def _rotational_polynomial(conv: Conventions) -> tuple[float, float]:
    """``(c0, c1)`` with ``C_rot = c0 + c1 x0`` on every strip."""
    if conv.rotational_coefficient == THIN_AIRFOIL:
        return math.pi * 0.75, -math.pi
    return conv.rotational_coefficient, 0.0


def _is_zero(v) -> bool:
    return isinstance(v, (int, float)) and v == 0


def _plus(total, coef, moment):
    """``total + coef * moment``, or ``total`` itself when ``moment`` is a numeric 0.

    The moments with ``k > 0`` are exactly 0 for a wing pitching about its leading edge: leaving
    them out keeps that model's expression graph node for node what it was before the axis entered.
    """
    return total if _is_zero(moment) else total + coef * moment


def _behind_axis(fraction, x0):
    """Chords behind the pitch axis of a point ``fraction`` chords behind the leading edge."""
    return fraction if _is_zero(x0) else fraction - x0


def _damping_chord_moment(morph, a: int, b: int):
    """``int r^a c^b G_b(x0) dr`` with ``G_3 = 3 int |zeta| zeta dzeta`` and ``G_4 = 4 int |zeta|
    zeta^2 dzeta`` over the chord, ``zeta`` in ``[-x0, 1 - x0]`` [m^(a+b+1)].

    ``G_b = |1 - x0| (1 - x0)^(b-1) + (-1)^b |x0| x0^(b-1)``, exact wherever the axis lies, on the
    chord or off it (1 for ``x0 = 0``). A constant axis: ``G_b S(a, b)``. A span-varying axis (a
    planform table's ``le_hat``): ``c^b G_b(x0)`` is written with the edges' distances from the
    axis, ``c - l`` and ``l`` (no division by a vanishing chord), and integrated over the table
    (:meth:`dynamics.morphology.PlanformTable.integral`); where the axis crosses an edge inside
    an interval its kink makes that quadrature approximate, to the table's resolution.
    """
    if morph.axis_varies:
        R, c_bar, r0 = morph.R, morph.c_bar, morph.r0

        def integrand(s, ch, le):
            te = ch - le  # the trailing edge's distance behind the axis, over c_bar
            return (r0 + R * s) ** a * (np.abs(te) * te ** (b - 1) + (-1) ** b * np.abs(le) * le ** (b - 1))

        return R * c_bar ** b * morph.table.integral(integrand)
    x0 = morph.x0_hat
    if _is_zero(x0):
        return morph.chord_moment(a, b)
    g = abs(1 - x0) * (1 - x0) ** (b - 1) + (-1) ** b * abs(x0) * x0 ** (b - 1)
    return g * morph.chord_moment(a, b)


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


def _resultant_arm(morph, kin) -> object:
    """How far behind the pitch axis the translational force's resultant acts [m]:
    ``int r^2 c (h - x0) c dr / int r^2 c dr`` (the force per strip goes as ``r^2 c``)."""
    return _plus(kin.cp_fraction * morph.chord_moment(2, 2), -1.0, morph.chord_moment(2, 2, 1)) / morph.chord_moment(2, 1)


def _chord_fraction(kin: _Kinematics, conv: Conventions, which: str):
    if which == "trans" or conv.rotational_force_point == "centre_of_pressure":
        return kin.cp_fraction
    return 0.5


def _flow(motion: WingMotion) -> _Kinematics:
    """The flow direction of the whole wing, ``u = (-w_z, 0, w_x)`` (built once per motion)."""
    omega = motion.omega
    return motion.shared("quasi_steady_flow",
                         lambda: _Kinematics(ca.vertcat(-omega[2], 0, omega[0]), motion.conv, motion.eps))


def _element_flow(motion: WingMotion, element: SpanElement) -> _Kinematics:
    """The flow direction on one element, ``U(r) / r`` (built once per element)."""
    def make():
        U = ca.cross(motion.omega, element.r * ca.DM([0, 1, 0]))
        return _Kinematics(U / element.r, motion.conv, motion.eps)
    return element.shared("quasi_steady_flow", make)


def _damping_factor(motion: WingMotion, morph):
    """``1/2 rho C_rd |w_y| w_y`` [kg/m^3 rad^2/s^2] (built once per motion)."""
    w_y = motion.omega[1]
    return motion.shared("rotational_damping",
                         lambda: 0.5 * morph.rho_air * morph.C_rd * _soft_abs(w_y, motion.eps) * w_y)


class _QuasiSteadyTerm(Contribution):
    """The paper's quasi-steady terms: all three on or off together (``Conventions.include_aerodynamics``)."""

    @classmethod
    def selected(cls, conv) -> bool:
        return bool(conv.include_aerodynamics)


class TranslationalForce(_QuasiSteadyTerm):
    """Translational lift and drag (Dickinson et al. 1999) at the centre of pressure.

    ``dF = 1/2 rho c r^2 [C_L s |u| (e_y x u) - C_D |u| u] dr`` at ``(0, r, sigma (h - x0) c)``,
    ``h = 0.82 alpha / pi + 0.05`` chords behind the leading edge, ``x0`` the pitch axis's
    (docs/model.md, section 6); its pitching moment is ``sigma f_x (h S(2, 2) - S(2, 2, 1))``.
    On when ``Conventions.include_aerodynamics``.
    """

    name = "translational"

    def integrated(self, motion):
        morph, conv = self.morph, self.conv
        rho, sigma, S = morph.rho_air, conv.chord_side, morph.chord_moment
        kin = _flow(motion)
        f = 0.5 * rho * kin.trans_coeff
        h = _chord_fraction(kin, conv, "trans")
        F = f * S(2, 1)
        M_y = _plus(sigma * h * f[0] * S(2, 2), -sigma * f[0], S(2, 2, 1))  # arm (h - x0) c
        M = ca.vertcat(f[2] * S(3, 1), M_y, -f[0] * S(3, 1))
        return Load(F, M)

    def element(self, motion, element):
        rho, chord_dir = self.morph.rho_air, self.conv.chord_side * ca.DM([0, 0, 1])
        r, dr, c = element.r, element.dr, element.c
        kin = _element_flow(motion, element)
        dF = 0.5 * rho * c * dr * r ** 2 * kin.trans_coeff
        r_cp = r * ca.DM([0, 1, 0]) + _behind_axis(kin.cp_fraction, element.x0) * c * chord_dir
        return Load(dF, ca.cross(r_cp, dF))


class RotationalForce(_QuasiSteadyTerm):
    """The rotational force of Sane & Dickinson (2002), normal to the plate.

    ``dF_x = -sigma C_rot rho |U| w_y c^2 dr`` with ``C_rot = c0 + c1 x0`` on each strip
    (``pi (3/4 - x0)``, or a constant: ``Conventions.rotational_coefficient``), at the centre of
    pressure or at mid-chord (``Conventions.rotational_force_point``), ``g = h`` or ``1/2`` chords
    behind the leading edge, ``z = sigma (g - x0) c``. With ``k_i = -sigma c_i rho |u| w_y``:
    ``F_x = k0 S(1, 2) + k1 S(1, 2, 1)``, ``M_y = sigma [g k0 S(1, 3) + (g k1 - k0) S(1, 3, 1) -
    k1 S(1, 3, 2)]``, ``M_z = -k0 S(2, 2) - k1 S(2, 2, 1)``. On when
    ``Conventions.include_aerodynamics``.
    """

    name = "rotational"

    def integrated(self, motion):
        morph, conv = self.morph, self.conv
        rho, sigma, S = morph.rho_air, conv.chord_side, morph.chord_moment
        kin = _flow(motion)
        c0, c1 = _rotational_polynomial(conv)
        k = -sigma * c0 * rho * kin.speed * motion.omega[1]
        h_r = _chord_fraction(kin, conv, "rot")
        if conv.rotational_force_point == "translational_resultant":
            F_x, M_z = k * S(1, 2), -k * S(2, 2)
            if c1:
                k1 = -sigma * c1 * rho * kin.speed * motion.omega[1]
                F_x, M_z = _plus(F_x, k1, S(1, 2, 1)), _plus(M_z, -k1, S(2, 2, 1))
            return Load(ca.vertcat(F_x, 0, 0), ca.vertcat(0, sigma * _resultant_arm(morph, kin) * F_x, M_z))
        F_x, M_y, M_z = k * S(1, 2), sigma * h_r * k * S(1, 3), -k * S(2, 2)
        if c1:
            k1 = -sigma * c1 * rho * kin.speed * motion.omega[1]
            F_x = _plus(F_x, k1, S(1, 2, 1))
            M_z = _plus(M_z, -k1, S(2, 2, 1))
            M_y = _plus(M_y, sigma * (h_r * k1 - k), S(1, 3, 1))
            M_y = _plus(M_y, -sigma * k1, S(1, 3, 2))
        else:
            M_y = _plus(M_y, -sigma * k, S(1, 3, 1))  # the arm (g - x0) c alone
        return Load(ca.vertcat(F_x, 0, 0), ca.vertcat(0, M_y, M_z))

    def element(self, motion, element):
        morph, conv = self.morph, self.conv
        rho, sigma = morph.rho_air, conv.chord_side
        r, dr, c = element.r, element.dr, element.c
        kin = _element_flow(motion, element)
        speed = r * kin.speed
        C_rot = rotational_coefficient(morph, conv, element.x0)
        dF = ca.vertcat(-sigma * C_rot * rho * speed * motion.omega[1] * c ** 2 * dr, 0, 0)
        if conv.rotational_force_point == "translational_resultant":
            behind = _resultant_arm(morph, _flow(motion))  # one point for the whole wing [m]
        else:
            behind = _behind_axis(_chord_fraction(kin, conv, "rot"), element.x0) * c
        r_rot = r * ca.DM([0, 1, 0]) + behind * (sigma * ca.DM([0, 0, 1]))
        return Load(dF, ca.cross(r_rot, dF))


class RotationalDamping(_QuasiSteadyTerm):
    """Rotational damping (Whitney & Wood 2010) on each chord element at ``(0, r, z)``.

    ``dF_x = -1/2 rho C_rd |w_y| w_y |z| z dz dr`` over the chord, ``z = sigma zeta c`` with
    ``zeta`` in ``[-x0, 1 - x0]`` (from the leading edge to the trailing edge, measured from the
    pitch axis): the chord integrals are closed-form, ``sigma c^3 ((1 - x0)^3 - x0^3) / 3`` for
    the force and ``c^4 ((1 - x0)^4 + x0^4) / 4`` for the pitching moment (for an axis on the
    chord; ``sigma c^3 / 3`` and ``c^4 / 4`` about the leading edge), as polynomials in ``x0``
    inside the chord moments (``k`` up to 4; :func:`_damping_chord_moment`). With blade
    elements the chord is summed at ``n_blade_elements`` midpoints too. On when
    ``Conventions.include_aerodynamics``.
    """

    name = "rotational_damping"

    def integrated(self, motion):
        morph, sigma = self.morph, self.conv.chord_side
        d = _damping_factor(motion, morph)
        F = ca.vertcat(-d * sigma * _damping_chord_moment(morph, 0, 3) / 3, 0, 0)
        M = ca.vertcat(0, -d * _damping_chord_moment(morph, 0, 4) / 4,
                       d * sigma * _damping_chord_moment(morph, 1, 3) / 3)
        return Load(F, M)

    def element(self, motion, element):
        # dF_x(z) = -d |z| z dz dr at (0, r, z); for a numeric axis its chord sums are numbers, so
        # the moment (0, z dF_x, -r dF_x) summed over the chord points needs no symbolic loop
        n = self.conv.n_blade_elements
        r, dr, c, x0 = element.r, element.dr, element.c, element.x0
        damping = _damping_factor(motion, self.morph)
        zeta = (np.arange(n) + 0.5) / n  # chord points (fractions of c behind the leading edge)
        if isinstance(x0, (int, float)):
            z = self.conv.chord_side * (zeta - x0) * c
            dz = c / n
            s2, s3 = float(np.sum(np.abs(z) * z) * dz), float(np.sum(np.abs(z) * z ** 2) * dz)
        else:  # a symbolic axis (build_model(symbolic=("x0_hat",))): the same sums as expressions
            z = self.conv.chord_side * (ca.DM(zeta) - x0) * c
            s2, s3 = ca.sum1(ca.fabs(z) * z) * (c / n), ca.sum1(ca.fabs(z) * z ** 2) * (c / n)
        F = ca.vertcat(-damping * s2 * dr, 0, 0)
        M = ca.vertcat(0, -damping * s3 * dr, r * damping * s2 * dr)
        return Load(F, M)


CONTRIBUTIONS = (TranslationalForce, RotationalForce, RotationalDamping)
"""The quasi-steady terms of this module, in the order the loads are summed."""


def loads(omega, morph: Morphology, conv: Conventions | None = None):
    """Quasi-steady aerodynamic force and moment about the wing root, in the wing frame.

    The sum of :data:`CONTRIBUTIONS` (whatever ``include_aerodynamics`` says), the
    acceleration-independent terms. Acceleration-dependent terms such as
    :mod:`dynamics.added_mass` are not included; :class:`dynamics.equations.Dynamics` sums
    every active term.

    Parameters
    ----------
    omega : casadi SX/MX (3,)
        Wing angular velocity in the wing frame [rad/s].
    morph : Morphology
    conv : Conventions, optional

    Returns
    -------
    F, M : casadi (3,)
        Total force [N] and moment [N m] (translational + rotational + damping), docs/model.md
        section 6.
    """
    conv = conv or Conventions()
    motion = WingMotion(omega, morph, conv)
    total = assemble([cls(morph, conv) for cls in CONTRIBUTIONS], motion)
    return total.F, total.M


def angle_of_attack(omega, morph: Morphology, conv: Conventions | None = None):
    """Angle of attack [rad] (the same at every span station)."""
    conv = conv or Conventions()
    u = ca.vertcat(-omega[2], 0, omega[0])
    return _Kinematics(u, conv, conv.smoothing * morph.f).alpha
