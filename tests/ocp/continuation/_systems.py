"""Forced ODEs with answers known from outside the code, as ``casadi.Function (x, t, p) -> xdot`` (test helper).

Each is written with period T = 1 in its time variable (the drive fixes the period).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

W = 2 * math.pi


def stuart_landau():
    """Forced Hopf normal form ``z' = (a + i w) z - (1 + i b)|z|^2 z + F e^{i 2 pi t}``, z = x + i y.

    p = (a, w, b, F).
    """
    x, t, p = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("p", 4)
    a, w, b, F = p[0], p[1], p[2], p[3]
    r2 = x[0] ** 2 + x[1] ** 2
    f = ca.vertcat(a * x[0] - w * x[1] - (x[0] - b * x[1]) * r2 + F * ca.cos(W * t),
                   w * x[0] + a * x[1] - (b * x[0] + x[1]) * r2 + F * ca.sin(W * t))
    return ca.Function("stuart_landau", [x, t, p], [f], ["x", "t", "p"], ["xdot"])


def forced_cycle(a, nu, b, F, which="smallest"):
    """The forced cycle ``z = r e^{i(2 pi t + th)}`` at amplitude F, from the exact frequency response
    ``F^2 = R [(R - a)^2 + (b R - nu)^2]``, R = r^2, nu = w - 2 pi: its state at t = 0 (2,) and R.

    ``which`` picks the smallest or largest positive root R.
    """
    roots = np.roots([1 + b ** 2, -2 * (a + b * nu), a ** 2 + nu ** 2, -F ** 2])
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0)
    R = real[0] if which == "smallest" else real[-1]
    r = math.sqrt(R)
    # substituting z: F e^{-i th} = r [(R - a) + i (b R - nu)]
    th = -np.angle(r * ((R - a) + 1j * (b * R - nu)))
    z0 = r * np.exp(1j * th)
    return np.array([z0.real, z0.imag]), R


def stuart_landau_folds(a, nu, b):
    """Exact folds in F: the roots R of dF^2/dR = 3(1+b^2)R^2 - 4(a + b nu)R + a^2 + nu^2 = 0, as F values."""
    R = np.roots([3 * (1 + b ** 2), -4 * (a + b * nu), a ** 2 + nu ** 2])
    R = [r.real for r in R if abs(r.imag) < 1e-12 and r.real > 0]
    return sorted(math.sqrt(r * ((r - a) ** 2 + (b * r - nu) ** 2)) for r in R)


def stuart_landau_multipliers(a, nu, b, R):
    """Exact Floquet multipliers of the forced cycle of radius^2 R: ``exp`` of the eigenvalues of the
    rotating frame's Jacobian (trace 2a - 4R, determinant (a - 2R)^2 + (nu - 2bR)^2 - (1 + b^2)R^2);
    one period of the rotation is the identity."""
    tr = 2 * a - 4 * R
    det = (a - 2 * R) ** 2 + (nu - 2 * b * R) ** 2 - (1 + b ** 2) * R ** 2
    disc = complex(tr ** 2 - 4 * det)
    lam = np.array([(tr + np.sqrt(disc)) / 2, (tr - np.sqrt(disc)) / 2])
    mu = np.exp(lam)
    return mu[np.argsort(-np.abs(mu))]


def mathieu():
    """Undamped Mathieu ``x'' + (a - 2 q cos 2 s) x = 0`` with s = pi t (period pi in s, 1 in t): p = (a, q)."""
    x, t, p = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("p", 2)
    a, q = p[0], p[1]
    f = ca.vertcat(x[1], -math.pi ** 2 * (a - 2 * q * ca.cos(W * t)) * x[0])
    return ca.Function("mathieu", [x, t, p], [f], ["x", "t", "p"], ["xdot"])


def duffing():
    """Forced Duffing ``x'' + c x' + x + g x^3 = F cos(w t)`` in tau = w t / (2 pi) (period 1): state
    (x, dx/dt), p = (w, c, g, F)."""
    x, t, p = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("p", 4)
    w, c, g, F = p[0], p[1], p[2], p[3]
    s = W / w
    f = s * ca.vertcat(x[1], -c * x[1] - x[0] - g * x[0] ** 3 + F * ca.cos(W * t))
    return ca.Function("duffing", [x, t, p], [f], ["x", "t", "p"], ["xdot"])


def stuart_landau_pitchfork():
    """The forced Hopf normal form with a transverse coordinate y:
    ``y' = (mu - c |z|^2) y - y^3`` beside ``_systems.stuart_landau``'s z; state (x, y_z, y),
    p = (a, w, b, F, mu, c).

    ``f(S x, t + 1/2) = S f(x, t)`` with ``S = -I`` (the forcing changes sign over half a
    period): the forced cycle with y = 0 is symmetric, and its transverse multiplier
    ``exp(mu - c R)`` (R = |z|^2, constant on the cycle) passes +1 with the antisymmetric
    eigenvector (0, 0, 1) where ``mu = c R``: a symmetry-breaking pitchfork, exactly.
    """
    x, t, p = ca.SX.sym("x", 3), ca.SX.sym("t"), ca.SX.sym("p", 6)
    a, w, b, F, mu, c = (p[i] for i in range(6))
    r2 = x[0] ** 2 + x[1] ** 2
    f = ca.vertcat(a * x[0] - w * x[1] - (x[0] - b * x[1]) * r2 + F * ca.cos(W * t),
                   w * x[0] + a * x[1] - (b * x[0] + x[1]) * r2 + F * ca.sin(W * t),
                   (mu - c * r2) * x[2] - x[2] ** 3)
    return ca.Function("stuart_landau_pitchfork", [x, t, p], [f], ["x", "t", "p"], ["xdot"])


def mobius():
    """A period doubling known exactly: ``z' = pi J z + R(pi t) g(R(-pi t) z)``, ``g(w) = ((mu - w_1^2) w_1,
    -w_2)``, R(a) the rotation by a and J = R(pi/2); state z (2), p = (mu,).

    In the frame turning by half a turn per period, ``w = R(-pi t) z`` obeys ``w' = g(w)``. g is
    odd, so the field is 1-periodic. The period map of z = 0 is ``-diag(e^mu, e^-1)``: a
    multiplier -e^mu, through -1 at mu = 0. For mu > 0 the equilibria ``w = (+-sqrt(mu), 0)`` are
    the orbit of period 2 born there: ``z(t) = R(pi t) (sqrt(mu), 0)``, with multipliers
    ``e^(-4 mu)`` and ``e^-2`` over its two periods.
    """
    z, t, p = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("p", 1)
    mu = p[0]
    c, s = ca.cos(ca.pi * t), ca.sin(ca.pi * t)
    w1, w2 = c * z[0] + s * z[1], -s * z[0] + c * z[1]  # R(-pi t) z
    g1, g2 = (mu - w1 ** 2) * w1, -w2
    f = ca.vertcat(-ca.pi * z[1] + c * g1 - s * g2, ca.pi * z[0] + s * g1 + c * g2)
    return ca.Function("mobius", [z, t, p], [f], ["x", "t", "p"], ["xdot"])
