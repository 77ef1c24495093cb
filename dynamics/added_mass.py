"""Added mass: the inertia of the air that a flat-plate wing carries along (``Conventions.added_mass``).

The model is the quasi-steady strip model of Sane & Dickinson (2002, J. Exp. Biol. 205,
1087-1096) and Whitney & Wood (2010, J. Fluid Mech. 660, 197-220). Each span element ``dr``
of chord ``c`` is a 2-D flat plate in potential flow. Its added mass is ``m = pi/4 rho c^2 dr``
for motion normal to the plate, with the impulse at mid-chord, and ``j = pi/128 rho c^4 dr``
for pitch about mid-chord (the 2-D plate's coefficients, e.g. Newman 1977, *Marine
Hydrodynamics*, section 4.13). It has none along the plate. Mid-chord lies at
``p = (0, r, z_m)``, ``z_m = sigma k c`` with ``k = 1/2 - x0`` (the pitch axis is ``x0`` chords
behind the leading edge: ``Morphology.x0_hat``, or a planform table's span-varying axis), where
its normal velocity is ``v_n = w_y z_m - w_z r``. The air's kinetic energy is

    T_a = sum 1/2 (m v_n^2 + j w_y^2) = 1/2 omega . A omega,

    A = pi/4 rho [[0, 0, 0], [0, a_yy', a_yz'], [0, a_yz', S(2,2)]],
    a_yy' = int ((1/2 - x0)^2 + 1/32) c^4 dr = 9/32 S(0,4) - S(0,4,1) + S(0,4,2),
    a_yz' = -sigma int (1/2 - x0) r c^3 dr = -sigma (S(1,3)/2 - S(1,3,1))

in the wing frame [kg m^2] (``S(a, b, k) = int r^a c^b x0^k dr`` is ``Morphology.chord_moment``;
for a constant axis ``a_yy' = (k^2 + 1/32) S(0,4)``, ``a_yz' = -sigma k S(1,3)``). For
``x0 = 0``, ``A_yy = 9 pi rho / 128 S(0,4)``, the plate pitching about its leading edge. The
impulse is ``P = pi/4 rho (sigma (S(0,3)/2 - S(0,3,1)) w_y - S(1,2) w_z) e_x``.

Two loads of these strips (``Conventions.added_mass``):

``"flat_plate"`` (:class:`FlatPlateAddedMass`). The wing turns about a fixed root, so
Kirchhoff's equations (Lamb, *Hydrodynamics*, ch. VI) give the air's load on it as

    M = -(A omega' + omega x A omega),     F = -(P' + omega x P).

The normal component of ``F`` is Sane & Dickinson's and Whitney & Wood's added-mass force,
``-pi/4 rho c^2 dv_n/dt dr`` summed over the span (``dv_n/dt = w_y' z_m - w_z' r``, the rate
of the normal velocity in the wing frame). The ``omega x`` terms are the in-plane reaction
and the strips' Munk moments. They make the term an inertia: ``A`` simply adds to the inertia
tensor, the wing in an ideal fluid conserves ``T + T_a`` and, turning freely about its root,
the angular momentum ``R (I + A) omega`` of wing and air.

``"flat_plate_no_munk"`` (:class:`NoMunkAddedMass`). Each strip's force is normal to the
plate, ``-m (dv_n/dt) e_x`` at mid-chord, plus the pitch added inertia ``-j w_y' e_y``: no
in-plane force and no Munk moment, the added mass as peer blade-element models write it. Then

    M = -A omega',     F = -P'      (P' at fixed P-coefficients: the wing-frame rate).

It is Kirchhoff's load without ``-omega x A omega`` and ``-omega x P``. Those are gyroscopic
(``omega . (omega x A omega) = 0``), so the power is the same, ``M . omega = -dT_a/dt``, and
``T + T_a`` is still conserved in an ideal fluid; but the equations are no longer a rigid body's
with ``I + A`` (``(I + A) omega' + omega x I omega`` instead of ``omega x (I + A) omega``), so
the angular momentum of wing and air is not conserved: it is not an inertia.

The pitching moments side by side (``a_yy = pi/4 rho a_yy'``, ``a_yz = pi/4 rho a_yz'``,
``a_zz = pi/4 rho S(2,2)``, the entries of ``A``):

    Kirchhoff:  M_y = -a_yy w_y' - a_yz (w_z' - w_x w_y) + a_zz w_x w_z
    no Munk:    M_y = -a_yy w_y' - a_yz w_z'

and they differ by the pitch component of the Munk term, ``-(omega x A omega)_y =
w_x (a_yz w_y + a_zz w_z)``. A normal force from the inertial acceleration of mid-chord,
``-m (a_mid . e_x)`` with ``a_mid = omega' x p + omega x (omega x p)``, is neither of these: its
``a_mid . e_x = dv_n/dt + w_x (w_y r + w_z z_m)`` adds a centripetal term, which cancels Sane &
Dickinson's ``phi' alpha' cos(alpha)`` term of a flapping plate and is not conservative.

``"flat_plate_axis_acceleration"`` (:class:`AxisAccelerationAddedMass`). The strip's normal
force from the inertial acceleration of the strip's point on the pitch axis, ``(0, r, 0)``, plus
the pitch term: ``-m (dv_n/dt + r w_x w_y) e_x`` at mid-chord and ``-j w_y' e_y``, the form of Ke
et al. 2021 (their ``M_xam = -I_xzam (domega_z + omega_x omega_y)``, which in our frame is
``-a_yz (w_z' - w_x w_y)``, and ``-I_xxam psi''``). Then

    M_y = -a_yy w_y' - a_yz (w_z' - w_x w_y),   F = -P' + p_z w_x w_y e_x,   M_z = -H_z' + a_zz w_x w_y

(``P = (p_y w_y + p_z w_z) e_x``): Kirchhoff's pitching moment without the strips' Munk moment
``a_zz w_x w_z`` but with ``a_yz w_x w_y``. The centripetal part ``r w_x w_y`` does work, so
this form conserves neither energy nor angular momentum. With the stroke prescribed and no
deviation (``w_z = phi' cos psi``, ``w_x w_y = -phi' psi' sin psi`` up to the frame's signs) its
pitching moment is ``-a_yy psi'' - a_yz phi'' cos psi``: it has no ``phi' psi'`` term, unlike Sane
& Dickinson's ``dv_n/dt``. It is there to express the peer's model (``studies.validate``).

The loads are affine in ``omega'``, so :func:`dynamics.contributions.split_acceleration`
moves ``J^T A J`` into the mass matrix.
"""
from __future__ import annotations

import math

import casadi as ca

from .contributions import Contribution, Load


def _is_zero(v) -> bool:
    return isinstance(v, (int, float)) and v == 0


def _plus(total, coef, moment):
    """``total + coef * moment``; ``total`` itself for a numeric 0 moment (an axis on the leading edge)."""
    return total if _is_zero(moment) else total + coef * moment


def _coefficients(morph, conv):
    """``(a_yy, a_yz, a_zz, p_y, p_z)``: the entries of ``A`` [kg m^2] and of ``P = (p_y w_y + p_z w_z) e_x`` [kg m]."""
    S, sigma = morph.chord_moment, conv.chord_side
    m = math.pi / 4 * morph.rho_air
    # (1/2 - x0)^2 + 1/32 = 9/32 - x0 + x0^2 and 1/2 - x0 inside the moments (exact: 9/32 and 1/2
    # are binary fractions, so x0 = 0 gives the numbers of (k^2 + 1/32) S and k S bit for bit)
    a_yy = _plus(_plus(m * (9 / 32) * S(0, 4), -m, S(0, 4, 1)), m, S(0, 4, 2))
    a_yz = -m * sigma * _plus(0.5 * S(1, 3), -1.0, S(1, 3, 1))
    p_y = m * sigma * _plus(0.5 * S(0, 3), -1.0, S(0, 3, 1))
    return a_yy, a_yz, m * S(2, 2), p_y, -m * S(1, 2)


def added_mass_tensor(morph, conv):
    """The added-mass tensor ``A`` about the root in the wing frame [kg m^2] (3x3 CasADi).

    Symbolic when ``rho_air`` or ``x0_hat`` are (``build_model(symbolic=...)``).
    """
    a_yy, a_yz, a_zz, _, _ = _coefficients(morph, conv)
    return ca.vertcat(ca.horzcat(0, 0, 0), ca.horzcat(0, a_yy, a_yz), ca.horzcat(0, a_yz, a_zz))


def _strip(morph, conv, motion, element):
    """One strip's ``(m, j, mid-chord point, v_n, dv_n/dt)`` [kg, kg m^2, m, m/s, m/s^2]."""
    w, wd = motion.omega, motion.omega_dot
    r, dr, c = element.r, element.dr, element.c
    m = math.pi / 4 * morph.rho_air * c ** 2 * dr        # normal added mass [kg]
    j = math.pi / 128 * morph.rho_air * c ** 4 * dr      # pitch added inertia about mid-chord [kg m^2]
    z_m = conv.chord_side * (0.5 - element.x0) * c
    return m, j, ca.vertcat(0, r, z_m), w[1] * z_m - w[2] * r, wd[1] * z_m - wd[2] * r


class FlatPlateAddedMass(Contribution):
    """The flat plate's added mass as Kirchhoff's load, strip by strip (module docstring). On for
    ``Conventions.added_mass = "flat_plate"``."""

    name = "added_mass"

    @classmethod
    def selected(cls, conv) -> bool:
        return conv.added_mass == "flat_plate"

    def _rates(self, motion):
        """``(H, H', P, P')``: ``A omega``, ``A omega'`` [kg m^2/s, /s^2] and the impulse and its rate."""
        w, wd = motion.omega, motion.omega_dot
        a_yy, a_yz, a_zz, p_y, p_z = _coefficients(self.morph, self.conv)
        H = ca.vertcat(0, a_yy * w[1] + a_yz * w[2], a_yz * w[1] + a_zz * w[2])      # A omega [kg m^2/s]
        H_dot = ca.vertcat(0, a_yy * wd[1] + a_yz * wd[2], a_yz * wd[1] + a_zz * wd[2])
        e_x = ca.DM([1, 0, 0])
        P = (p_y * w[1] + p_z * w[2]) * e_x                                             # impulse [kg m/s]
        P_dot = (p_y * wd[1] + p_z * wd[2]) * e_x
        return H, H_dot, P, P_dot

    def integrated(self, motion):
        w = motion.omega
        H, H_dot, P, P_dot = self._rates(motion)
        return Load(-(P_dot + ca.cross(w, P)), -(H_dot + ca.cross(w, H)), 0.5 * ca.dot(w, H))

    def element(self, motion, element):
        w, wd = motion.omega, motion.omega_dot
        e_x, e_y = ca.DM([1, 0, 0]), ca.DM([0, 1, 0])
        m, j, mid, v_n, dv_n = _strip(self.morph, self.conv, motion, element)
        p = m * v_n * e_x                                     # the strip's impulse
        F = -(m * dv_n * e_x + ca.cross(w, p))
        h = j * w[1] * e_y                                    # its angular impulse about mid-chord
        M = ca.cross(mid, F) - ca.cross(ca.cross(w, mid), p) - (j * wd[1] * e_y + ca.cross(w, h))
        return Load(F, M, 0.5 * m * v_n ** 2 + 0.5 * j * w[1] ** 2)


class NoMunkAddedMass(FlatPlateAddedMass):
    """The flat plate's added mass without its Munk moment and in-plane force: each strip's
    ``-pi/4 rho c^2 (dv_n/dt) e_x`` at mid-chord and ``-pi/128 rho c^4 w_y' e_y`` (module
    docstring). On for ``Conventions.added_mass = "flat_plate_no_munk"``."""

    name = "added_mass_no_munk"

    @classmethod
    def selected(cls, conv) -> bool:
        return conv.added_mass == "flat_plate_no_munk"

    def integrated(self, motion):
        H, H_dot, _, P_dot = self._rates(motion)
        return Load(-P_dot, -H_dot, 0.5 * ca.dot(motion.omega, H))

    def element(self, motion, element):
        w, wd = motion.omega, motion.omega_dot
        m, j, mid, v_n, dv_n = _strip(self.morph, self.conv, motion, element)
        F = -m * dv_n * ca.DM([1, 0, 0])
        M = ca.cross(mid, F) - j * wd[1] * ca.DM([0, 1, 0])
        return Load(F, M, 0.5 * m * v_n ** 2 + 0.5 * j * w[1] ** 2)


class AxisAccelerationAddedMass(FlatPlateAddedMass):
    """Each strip's normal force from the inertial acceleration of its pitch-axis point, at mid-chord,
    and the pitch added inertia (module docstring: Ke et al. 2021's form). On for
    ``Conventions.added_mass = "flat_plate_axis_acceleration"``."""

    name = "added_mass_axis_acceleration"

    @classmethod
    def selected(cls, conv) -> bool:
        return conv.added_mass == "flat_plate_axis_acceleration"

    def integrated(self, motion):
        w = motion.omega
        H, H_dot, _, P_dot = self._rates(motion)
        _, a_yz, a_zz, _, p_z = _coefficients(self.morph, self.conv)
        ww = w[0] * w[1]
        return Load(-P_dot + p_z * ww * ca.DM([1, 0, 0]), -H_dot + ca.vertcat(0, a_yz * ww, a_zz * ww),
                    0.5 * ca.dot(w, H))

    def element(self, motion, element):
        w, wd = motion.omega, motion.omega_dot
        m, j, mid, v_n, dv_n = _strip(self.morph, self.conv, motion, element)
        F = -m * (dv_n + element.r * w[0] * w[1]) * ca.DM([1, 0, 0])
        M = ca.cross(mid, F) - j * wd[1] * ca.DM([0, 1, 0])
        return Load(F, M, 0.5 * m * v_n ** 2 + 0.5 * j * w[1] ** 2)


CONTRIBUTIONS = (FlatPlateAddedMass, NoMunkAddedMass, AxisAccelerationAddedMass)
"""The terms of this module (found by :func:`dynamics.contributions.registered`)."""
