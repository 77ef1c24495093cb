"""The one builder: freezes the symbolic model into named CasADi Functions."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import frames
from .conventions import Conventions
from .equations import PARAM_NAMES, STATE_NAMES, SYMBOLIC_FIELDS, Dynamics, joint_torques
from .morphology import Morphology
from .prescribed import Prescription, apply

OUTPUT_NAMES = ("lift", "power", "alpha", "aero_power", "energy", "F_body", "M_aero", "omega")


@dataclass(frozen=True)
class Model:
    """The frozen model.

    Attributes
    ----------
    rhs : casadi.Function
        ``(x[6], t, p[4]) -> xdot[6]``; x = (phi, theta, psi, dphi, dtheta, dpsi) [rad, rad per
        wingbeat], t [wingbeats], p = (k_s, k_r, k_d, C_in) [-], then the morphology fields
        of ``symbolic`` in their units (``param_names`` says which).
    outputs : casadi.Function
        ``(x, t, p) ->`` lift [N, simulated wing, along body Z], power [W, input tau_in dphi/dt],
        alpha [rad], aero_power [W, M_aero . omega, negative when dissipating], energy
        [I_xx f^2: kinetic + springs + gravity, + the air's kinetic energy with added mass],
        F_body (3) [N], M_aero (3, wing frame) [N m], omega (3, wing frame) [rad/s]. With an
        acceleration-dependent term (``Conventions.added_mass``) the loads are those at the
        solved accelerations.
    ode : casadi.Function
        CasADi's DAE signature ``(t, x, z, p, u) -> (ode, alg, quad, zero)`` with no z, u,
        alg or zero, for CVODES; quad = (lift, power, aero_power), whose
        integrals over one wingbeat are cycle means [N, W, W].
    dae : casadi.Function
        The same signature with z (3) for IDAS: the accelerations z = q'' are algebraic
        unknowns of ``M(q) z = forcing`` (index 1), so no mass matrix is inverted symbolically.
    morphology : Morphology
        The numbers of every field (those of ``symbolic`` are only nominal values).
    symbolic : tuple of str
        Morphology fields that are inputs (``p[4:]``) instead of numbers; () by default.
    inverse : casadi.Function
        ``(x, t, p) ->`` joint_torque (3) [N m], joint_power (3) [W]: the generalized torque
        each joint (spring and muscle together) applies for the model's accelerations at
        ``(x, t)``, ``B^-1 (M q'' - forcing without joint torques) I_xx f^2``, and its power
        ``joint_torque_i dq_i/dt``. On a free motion it is the springs' and the input's torque;
        on a prescribed angle it is what the joint must apply to move it so (inverse dynamics).
    prescription : dynamics.prescribed.Prescription or None
        The prescribed angles (:mod:`dynamics.prescribed`), or None (every angle passive).
    """

    rhs: ca.Function
    outputs: ca.Function
    ode: ca.Function
    dae: ca.Function
    morphology: Morphology
    conventions: Conventions

    symbolic: tuple = ()
    inverse: ca.Function | None = None
    prescription: Prescription | None = None

    state_names = STATE_NAMES

    @property
    def param_names(self) -> tuple:
        """Names of the entries of ``p``: PARAM_NAMES, then ``symbolic``."""
        return PARAM_NAMES + tuple(self.symbolic)

    @property
    def passive_states(self) -> tuple:
        """State indices (0..5) of the passive angles and their rates (all six without a prescription)."""
        return tuple(range(6)) if self.prescription is None else self.prescription.passive_states()

    def rest_state(self):
        """The start 'from rest': passive angles at rest, prescribed ones on their series at t = 0 (6,)."""
        return np.zeros(6) if self.prescription is None else self.prescription.state(0.0)


def build_model(conventions: Conventions | None = None, morphology: Morphology | None = None,
                symbolic=(), prescribed: Prescription | None = None) -> Model:
    """Build the wing model (MODEL.md; the paper's Eqs. 33-35) as CasADi Functions.

    Parameters
    ----------
    conventions : Conventions, optional
        Open modelling choices; defaults to ``Conventions()``.
    morphology : Morphology, optional
        Defaults to ``Morphology.fruit_fly()`` (Table I).
    symbolic : sequence of str
        Morphology fields among ``dynamics.equations.SYMBOLIC_FIELDS`` (rho_air, C_rd, x0_hat,
        I_yy) to make inputs of every Function, appended to ``p`` in this order (e.g. for
        identifying them, ``ocp.identify``). Default (): ``p`` is the four coefficients and the
        model is the one built without this option, bit for bit.
    prescribed : dynamics.prescribed.Prescription, optional
        Angles given as functions of time (:mod:`dynamics.prescribed`); the others stay
        passive. Default None: the model of the paper, bit for bit.
    """
    conv = conventions or Conventions()
    morph = morphology or Morphology.fruit_fly()
    if not isinstance(conv, Conventions):
        raise TypeError(f"conventions must be a dynamics.Conventions, got {type(conv).__name__}")
    if not isinstance(morph, Morphology):
        raise TypeError(f"morphology must be a dynamics.Morphology, got {type(morph).__name__}")
    if prescribed is not None and not isinstance(prescribed, Prescription):
        raise TypeError(f"prescribed must be a dynamics.prescribed.Prescription, got {type(prescribed).__name__}")
    symbolic = tuple(symbolic)
    bad = [n for n in symbolic if n not in SYMBOLIC_FIELDS]
    if bad or len(set(symbolic)) != len(symbolic):
        raise ValueError(f"symbolic must name distinct morphology fields among {tuple(SYMBOLIC_FIELDS)}, "
                         f"got {list(symbolic)}")
    d = Dynamics(morph, conv, symbolic)
    x, t, p = d.x, d.t, d.p
    J = frames.euler_axes(x[:3], conv.euler_sequence)
    B = ca.DM.eye(3) if conv.joint_torques == "generalized" else J.T @ J
    free_forcing = d.forcing - B @ joint_torques(x[:3], t, p, conv.drive_factor)
    if prescribed is None:
        ddq = d.accelerations()
        xdot = ca.vertcat(x[3:], ddq)
        A, b = d.mass_matrix, d.forcing
        lift, power, alpha, aero_power, energy = d.lift, d.power, d.alpha, d.aero_power, d.energy
        F_aero, M_aero, omega, x_used = d.F_aero, d.M_aero, d.omega, x
        M_full = d.mass_matrix
    else:
        # the physics reads the prescribed angles from their series; the passive rows of
        # M q'' = forcing are kept, the prescribed rows become q_i'' = q_p''(t)
        x_used, ddq_p, xdot_p = apply(prescribed, x, t)

        def sub(e):
            return ca.substitute(e, x, x_used)

        M, f = sub(d.mass_matrix), sub(d.forcing)
        rows_A, rows_b = [], []
        for i in range(3):
            if i in ddq_p:
                rows_A.append(ca.DM.eye(3)[i, :])
                rows_b.append(ddq_p[i])
            else:
                rows_A.append(M[i, :])
                rows_b.append(f[i])
        A, b = ca.vertcat(*rows_A), ca.vertcat(*rows_b)
        ddq = ca.solve(A, b)
        xdot = ca.vertcat(*[xdot_p[k] if k in xdot_p else (x_used[k + 3] if k < 3 else ddq[k - 3])
                            for k in range(6)])
        F_aero, M_aero, lift, aero_power = (sub(e) for e in d.aero_outputs(ddq if d.depends_on_acceleration else None))
        power, alpha, energy, omega = sub(d.power), sub(d.alpha), sub(d.energy), sub(d.omega)
        B, free_forcing = sub(B), sub(free_forcing)
        M_full = M
    quad = ca.vertcat(lift, power, aero_power)
    rhs = ca.Function("rhs", [x, t, p], [xdot], ["x", "t", "p"], ["xdot"])
    F_body = frames.rotation_matrix(x_used[:3], conv.euler_sequence) @ F_aero
    outs = [lift, power, alpha, aero_power, energy, F_body, M_aero, omega]
    outputs = ca.Function("outputs", [x, t, p], outs, ["x", "t", "p"], list(OUTPUT_NAMES))
    tau_joint = ca.solve(B, M_full @ ddq - free_forcing) * morph.torque_scale
    joint_power = tau_joint * x_used[3:] * morph.f
    inverse = ca.Function("inverse", [x, t, p], [tau_joint, joint_power], ["x", "t", "p"],
                          ["joint_torque", "joint_power"])
    none = ca.SX(0, 1)
    ode = ca.Function("ode", [t, x, none, p, none], [xdot, none, quad, none], ca.dyn_in(), ca.dyn_out())
    z = ca.SX.sym("z", 3)
    alg = A @ z - b
    if d.depends_on_acceleration:  # an added-mass load, evaluated at the algebraic accelerations
        _, _, lift_z, aero_power_z = d.aero_outputs(z)
        if prescribed is not None:
            lift_z, aero_power_z = ca.substitute(lift_z, x, x_used), ca.substitute(aero_power_z, x, x_used)
        quad_dae = ca.vertcat(lift_z, power, aero_power_z)
    else:
        quad_dae = quad
    xdot_dae = ca.vertcat(x[3:], z) if prescribed is None else ca.vertcat(xdot[:3], ca.vertcat(
        *[xdot[k] if (k - 3) in prescribed.indices else z[k - 3] for k in range(3, 6)]))
    dae = ca.Function("dae", [t, x, z, p, none], [xdot_dae, alg, quad_dae, none],
                      ca.dyn_in(), ca.dyn_out())
    return Model(rhs=rhs, outputs=outputs, ode=ode, dae=dae, morphology=morph, conventions=conv,
                 symbolic=symbolic, inverse=inverse, prescription=prescribed)
