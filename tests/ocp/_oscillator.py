"""Three decoupled, forced, damped linear oscillators in the model's interface (test helper).

phi'' + c phi' + k_s phi = C_in sin(2 pi t), theta'' + c theta' + k_d theta = 0,
psi'' + c psi' + k_r psi = C_in cos(2 pi t) / 2; quad = (phi^2, C_in sin(2 pi t) phi', 0).
Its periodic solution, cycle means and monodromy matrix are known in closed form.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy.linalg import expm

W = 2 * math.pi


def linear_model(c: float = 0.8):
    x = ca.SX.sym("x", 6)
    t = ca.SX.sym("t")
    p = ca.SX.sym("p", 4)
    k_s, k_r, k_d, C_in = p[0], p[1], p[2], p[3]
    acc = ca.vertcat(C_in * ca.sin(W * t) - c * x[3] - k_s * x[0],
                     -c * x[4] - k_d * x[1],
                     0.5 * C_in * ca.cos(W * t) - c * x[5] - k_r * x[2])
    xdot = ca.vertcat(x[3:], acc)
    quad = ca.vertcat(x[0] ** 2, C_in * ca.sin(W * t) * x[3], 0)
    none = ca.SX(0, 1)
    ode = ca.Function("ode", [t, x, none, p, none], [xdot, none, quad, none], ca.dyn_in(), ca.dyn_out())
    rhs = ca.Function("rhs", [x, t, p], [xdot], ["x", "t", "p"], ["xdot"])
    omega = ca.vertcat(x[5], x[4], x[3])
    outputs = ca.Function("outputs", [x, t, p], [quad[0], quad[1], 0 * t, 0 * t, 0 * t, ca.SX.zeros(3),
                                                 ca.SX.zeros(3), omega],
                          ["x", "t", "p"], ["lift", "power", "alpha", "aero_power", "energy", "F_body",
                                            "M_aero", "omega"])
    return SimpleNamespace(rhs=rhs, ode=ode, outputs=outputs, c=c,
                           morphology=SimpleNamespace(weight=1.0, f=1.0))


def response(k, c, force, phase_cos=False):
    """Complex amplitude A of x = Re(A e^{i w t}) for x'' + c x' + k x = force sin(w t) (or cos)."""
    F = force if phase_cos else -1j * force  # sin(wt) = Re(-i e^{iwt})
    return F / (k - W ** 2 + 1j * c * W)


def periodic_state(k_s, k_r, k_d, C_in, c, t):
    t = np.asarray(t, dtype=float)
    e = np.exp(1j * W * t)
    A = response(k_s, c, C_in)
    B = response(k_r, c, 0.5 * C_in, phase_cos=True)
    phi, psi = np.real(A * e), np.real(B * e)
    dphi, dpsi = np.real(1j * W * A * e), np.real(1j * W * B * e)
    z = np.zeros_like(t)
    return np.vstack([phi, z, psi, dphi, z, dpsi])


def means(k_s, k_r, k_d, C_in, c):
    """Cycle means of phi^2 and of the input power (= c <phi'^2> by the energy balance)."""
    A = abs(response(k_s, c, C_in))
    return 0.5 * A ** 2, c * 0.5 * (W * A) ** 2


def monodromy(k_s, k_r, k_d, c):
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = -np.diag([k_s, k_d, k_r])
    A[3:, 3:] = -c * np.eye(3)
    return expm(A)
