"""Equations of motion of the wing/thorax oscillator, in the paper's dimensionless time.

Time is ``t_hat = f t`` (one wingbeat = 1) and every torque is divided by ``I_xx f^2``
(Eq. 35), which leaves four coefficients: ``k_s, k_r, k_d`` (stroke, rotation, deviation
stiffness) and ``C_in`` (input torque amplitude, ``tau_0 = C_in I_xx f omega`` under the
paper-implied reading, ``C_in I_xx f^2`` under the literal one: ``Conventions.drive_reference``). The Newton-Euler equation in the wing
frame, ``I w' + w x (I w) = M_aero + M_g + M_joint``, is projected on the Euler axes ``J``
(``omega = J q'``), which gives the Lagrange form

    (J^T I J) q'' = J^T (M_aero + M_g - w x I w - I J' q') + B tau,

with ``tau = (c C_in sin(2 pi t) - k_s phi, -k_d theta, -k_r psi)``, ``c =
Conventions.drive_factor``, and ``B = 1`` for generalized joint torques or ``B = J^T J`` for the paper's vector sum (Conventions choice 5).

``M_aero`` is the sum of the active aerodynamic terms (:mod:`dynamics.contributions`). A term
that depends on the angular acceleration (added mass) has a load ``M0 + M_ddq q''``; its
``-J^T M_ddq / (I_xx f^2)`` joins the mass matrix and ``M0`` the forcing, and the energy adds
the kinetic energy it stores in the air (docs/model.md, section 6a).
"""
from __future__ import annotations

import math

import casadi as ca

from . import aerodynamics, contributions, frames
from .conventions import Conventions
from .morphology import G_ACCEL, Morphology

STATE_NAMES = ("phi", "theta", "psi", "dphi", "dtheta", "dpsi")
"""State order: stroke, deviation, rotation [rad], then their rates [rad per wingbeat]."""
PARAM_NAMES = ("k_s", "k_r", "k_d", "C_in")
"""Parameter order: stroke, rotation, deviation stiffness, input torque coefficient [-]."""
SYMBOLIC_FIELDS = {"rho_air": "kg/m^3", "C_rd": "-", "x0_hat": "-", "I_yy": "kg m^2"}
"""Morphology fields that :func:`dynamics.build_model` can make symbols (``symbolic=``), with units.

They enter only the aerodynamics (rho_air, C_rd, and x0_hat: the pitch axis from which every
load's chordwise arm is measured, the damping's chord limits, C_rot and the added mass) and the
inertia tensor (I_yy), never a scale of the dimensionless equations, so the model stays the same
function of them whether they are numbers or symbols. A symbolic x0_hat needs a pitch axis that
does not vary along the span (not a planform table with an ``le_hat`` column)."""


class SymbolicMorphology:
    """A :class:`Morphology` whose fields in ``symbols`` read as CasADi symbols.

    Every other attribute (fields, properties, methods) is the wrapped morphology's.

    Parameters
    ----------
    morph : Morphology
        The numbers of every field not made symbolic.
    symbols : dict
        Field name (among :data:`SYMBOLIC_FIELDS`) -> SX scalar.
    """

    def __init__(self, morph: Morphology, symbols: dict):
        bad = [n for n in symbols if n not in SYMBOLIC_FIELDS]
        if bad:
            raise ValueError(f"symbolic morphology fields must be among {tuple(SYMBOLIC_FIELDS)}, got {bad}")
        if "x0_hat" in symbols and morph.axis_varies:
            raise ValueError(f"x0_hat cannot be symbolic with planform {morph.planform!r}: its le_hat column places "
                             "the pitch axis along the span (x0_hat is 0 there)")
        self._morph, self._symbols = morph, dict(symbols)

    def chord_moment(self, a, b, k=0):
        """``Morphology.chord_moment`` with a symbolic ``x0_hat``: ``x0_hat^k S(a, b)`` (a constant axis)."""
        if k == 0 or "x0_hat" not in self._symbols:
            return self._morph.chord_moment(a, b, k)
        self._morph.chord_moment(a, b, k)  # the same checks of a, b, k
        return self._symbols["x0_hat"] ** k * self._morph.chord_moment(a, b)

    def __getattr__(self, name):
        symbols = self.__dict__.get("_symbols", {})
        if name in symbols:
            return symbols[name]
        return getattr(self.__dict__["_morph"], name)


def inertia_tensor(morph: Morphology, conv: Conventions):
    """Wing inertia tensor about the root in the wing frame [kg m^2] (3x3 DM).

    The off-diagonal ``-int y z dm`` is ``-chord_side * I_yz``: positive when the chord lies
    at z < 0 (y > 0 along the span).
    """
    p = -conv.chord_side * morph.I_yz
    rows = [[morph.I_xx, 0, 0], [0, morph.I_yy, p], [0, p, morph.I_zz]]
    if all(isinstance(v, (int, float)) for row in rows for v in row):
        return ca.DM(rows)
    return ca.blockcat([[ca.SX(v) for v in row] for row in rows])  # a symbolic field (SymbolicMorphology)


def centre_of_mass(morph: Morphology, conv: Conventions):
    """Centre of mass in the wing frame [m]."""
    return ca.DM([0, morph.y_com, conv.chord_side * morph.z_com])


def input_torque(t, C_in, drive_factor: float):
    """Dimensionless input torque ``drive_factor C_in sin(2 pi t_hat)`` (MODEL.md, Muscles).

    ``drive_factor`` is ``tau_0 / (C_in I_xx f^2)``: 2 pi under the paper-implied reading
    (``tau_0 = C_in I_xx f omega``), 1 under the literal one (``Conventions.drive_factor``).
    """
    return drive_factor * C_in * ca.sin(2 * math.pi * t)


def joint_torques(q, t, p, drive_factor: float):
    """Dimensionless generalized torques of springs and input, ordered like ``q``."""
    k_s, k_r, k_d, C_in = p[0], p[1], p[2], p[3]
    return ca.vertcat(input_torque(t, C_in, drive_factor) - k_s * q[0], -k_d * q[1], -k_r * q[2])


class Dynamics:
    """Symbolic pieces of the equations of motion for one (morphology, conventions) pair.

    All attributes are CasADi SX expressions of the symbols ``x`` (6), ``t`` (1) and ``p``
    (4, then one per name of ``symbolic``: those morphology fields as symbols, in order),
    except ``contributions``, the list of active aerodynamic terms
    (:func:`dynamics.contributions.active`). When a term depends on ``q''``, ``F_aero``,
    ``M_aero``, ``lift`` and ``aero_power`` are evaluated at :meth:`accelerations`, and
    :meth:`aero_outputs` evaluates them at other accelerations (the DAE's ``z``).
    Built once by :func:`dynamics.build_model`.
    """

    def __init__(self, morph: Morphology, conv: Conventions, symbolic: tuple = ()):
        x = ca.SX.sym("x", 6)
        t = ca.SX.sym("t")
        p = ca.SX.sym("p", 4 + len(symbolic))
        if symbolic:
            morph = SymbolicMorphology(morph, {n: p[4 + i] for i, n in enumerate(symbolic)})
        self.morph, self.conv = morph, conv
        self.x, self.t, self.p = x, t, p
        q, dq = x[:3], x[3:]
        f, scale = morph.f, morph.torque_scale
        J = frames.euler_axes(q, conv.euler_sequence)
        I_hat = inertia_tensor(morph, conv) / morph.I_xx
        w_hat = J @ dq  # rad per wingbeat
        # J' q' = d(J q')/dq . q' at fixed q'
        Jdot_dq = ca.jtimes(w_hat, q, dq)
        self.e_Z = frames.vertical_in_wing(q, conv.euler_sequence)
        omega = f * w_hat
        # every active aerodynamic term (dynamics.contributions), split into the part affine
        # in q'' (mass matrix) and the rest (forcing)
        self.contributions = contributions.active(morph, conv)
        motion = contributions.WingMotion(omega, morph, conv)
        total = contributions.assemble(self.contributions, motion)
        if total is None:
            total = contributions.Load(ca.SX.zeros(3), ca.SX.zeros(3))
        aero = contributions.split_acceleration(total, motion, J, Jdot_dq, f)
        self._aero = aero
        r_com = centre_of_mass(morph, conv)
        g = G_ACCEL if conv.include_gravity else 0.0
        M_g = ca.cross(r_com, -morph.m_w * g * self.e_Z)
        tau = joint_torques(q, t, p, conv.drive_factor)
        B = ca.DM.eye(3) if conv.joint_torques == "generalized" else J.T @ J
        self.mass_matrix = J.T @ I_hat @ J
        if aero.depends_on_acceleration:
            # M_aero = M0 + M_ddq q'': its q''-part moves to the left-hand side
            self.mass_matrix = self.mass_matrix - J.T @ aero.M_ddq / scale
        self.forcing = J.T @ ((aero.M0 + M_g) / scale - ca.cross(w_hat, I_hat @ w_hat) - I_hat @ Jdot_dq) + B @ tau
        self.omega = omega
        self._tau_in = scale * input_torque(t, p[3], conv.drive_factor)  # N m
        self.power = self._tau_in * f * dq[0]  # W, tau_in * dphi/dt
        ddq = self.accelerations() if aero.depends_on_acceleration else None
        self.F_aero, self.M_aero, self.lift, self.aero_power = self.aero_outputs(ddq)
        k_s, k_r, k_d = p[0], p[1], p[2]
        kinetic = 0.5 * ca.dot(w_hat, I_hat @ w_hat)
        springs = 0.5 * (k_s * q[0] ** 2 + k_d * q[1] ** 2 + k_r * q[2] ** 2)
        gravity = morph.m_w * g * ca.dot(self.e_Z, r_com) / scale
        self.energy = kinetic + springs + gravity  # units of I_xx f^2
        if not (isinstance(aero.energy, (int, float)) and aero.energy == 0):
            self.energy = self.energy + aero.energy / scale  # the air's kinetic energy (added mass)
        self.alpha = aerodynamics.angle_of_attack(omega, morph, conv)

    def accelerations(self):
        """``q''`` [rad per wingbeat^2] solved from the 3x3 mass matrix (built once)."""
        if getattr(self, "_ddq", None) is None:
            self._ddq = ca.solve(self.mass_matrix, self.forcing)
        return self._ddq

    @property
    def depends_on_acceleration(self) -> bool:
        """Whether an active aerodynamic term depends on ``q''`` (and so adds to the mass matrix)."""
        return self._aero.depends_on_acceleration

    def aero_outputs(self, ddq=None):
        """Aerodynamic force [N] and moment [N m] (wing frame), lift [N] and aerodynamic power [W].

        Parameters
        ----------
        ddq : casadi SX (3,), optional
            Accelerations ``q''`` [rad per wingbeat^2] at which to evaluate a load that depends
            on them (the DAE passes its algebraic ``z``). Needed only when
            :attr:`depends_on_acceleration`; None uses :meth:`accelerations`.

        Returns
        -------
        F_aero, M_aero, lift, aero_power
            ``lift = e_Z . F_aero`` (the simulated wing), ``aero_power = M_aero . omega``.
        """
        if ddq is None and self._aero.depends_on_acceleration:
            ddq = self.accelerations()
        F_aero, M_aero = self._aero.at(ddq)
        return F_aero, M_aero, ca.dot(self.e_Z, F_aero), ca.dot(M_aero, self.omega)
