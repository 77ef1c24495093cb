"""One wingbeat by CVODES from a given state: periodicity check, monodromy, Floquet multipliers.

The monodromy matrix ``M = dx(T)/dx(0)`` comes, by default, from the variational equations
``x' = f(x, t), Phi' = (df/dx) Phi, Phi(0) = I`` integrated by CVODES as one ODE of n + n^2
states (``monodromy_method="variational"``), or from CVODES forward sensitivities of a
one-period integrator (``"sensitivity"``, CasADi's ``jacobian(xf, x0)``). Both are exact up
to the integrator's tolerance and agree to ~1e-7 relative on the wing model; the
variational form is ~9x faster there (category A's stiff k_d = 5e4: 0.08 s against 0.73 s;
the sensitivity integrator also carries the quadratures' sensitivities, beyond that it was
not profiled). A central-difference monodromy (:meth:`monodromy_fd`) is
kept for verification only: its error is ~ tol/step times the flow's amplification, 0.07
max-abs (|M| up to 141) on that stiff orbit with tol 1e-10 and step 1e-6.
The eigenvalues of M are the Floquet multipliers of the orbit: it is asymptotically
stable iff every ``|mu| < 1``. By Liouville's formula ``det M = exp(int_0^T tr(df/dx) dt)``,
which the tests use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.interrupt import reraise_interrupt


MONODROMY_METHODS = ("variational", "sensitivity")


@dataclass(frozen=True)
class FloquetResult:
    """Floquet multipliers of a periodic orbit.

    Attributes
    ----------
    multipliers : ndarray (n,) complex
        Eigenvalues of the monodromy matrix, by decreasing modulus.
    monodromy : ndarray (n, n)
        ``dx(T)/dx(0)``.
    max_modulus : float
        Largest ``|mu|``.
    stable : bool
        True iff every multiplier lies strictly inside the unit circle.
    """

    multipliers: np.ndarray
    monodromy: np.ndarray
    max_modulus: float
    stable: bool

    @classmethod
    def from_monodromy(cls, M) -> "FloquetResult":
        M = np.asarray(M, dtype=float)
        mu = np.linalg.eigvals(M)
        mu = mu[np.argsort(-np.abs(mu))]
        mx = float(np.max(np.abs(mu)))
        return cls(multipliers=mu, monodromy=M, max_modulus=mx, stable=bool(mx < 1.0))


@dataclass
class CycleCheck:
    """A periodic state integrated over one period.

    Attributes
    ----------
    t : ndarray (N,)
        Grid [period units, from 0 to T].
    x : ndarray (n, N)
        Integrated states on the grid, ``x[:, 0] = x0``.
    residual : float
        ``max |x(T) - x(0)|`` [state units].
    means : ndarray
        Quadrature integrals over the period divided by T (the cycle means of ``quad``).
    status : str
        "ok" or "failed: <integrator message>".
    """

    t: np.ndarray
    x: np.ndarray
    residual: float
    means: np.ndarray
    status: str = "ok"
    message: str = ""


class OnePeriod:
    """CVODES over one period of a DAE-signature Function (no z), built once, reused.

    Parameters
    ----------
    ode : casadi.Function
        ``(t, x, z, p, u) -> (ode, alg, quad, zero)`` as ``dynamics.Model.ode``, or any
        Function with CasADi's integrator signature and no algebraic states.
    period : float
        T, in the ode's time units (one wingbeat = 1).
    n_grid : int
        Output intervals of the check trajectory.
    monodromy_method : {"variational", "sensitivity"}
        How :meth:`monodromy` differentiates the flow (see the module docstring).
    rtol, atol : float
        CVODES tolerances (also for the sensitivities).
    """

    def __init__(self, ode: ca.Function, period: float = 1.0, n_grid: int = 100,
                 rtol: float = 1e-10, atol: float = 1e-10, max_num_steps: int = 100000,
                 monodromy_method: str = "variational"):
        if not (period > 0 and math.isfinite(period)):
            raise ValueError(f"period must be positive and finite, got {period!r}")
        if monodromy_method not in MONODROMY_METHODS:
            raise ValueError(f"monodromy_method must be one of {MONODROMY_METHODS}, got {monodromy_method!r}")
        self.monodromy_method = monodromy_method
        self.period = float(period)
        self.t = np.linspace(0.0, self.period, int(n_grid) + 1)
        shifted = shift_time(ode)
        opts = dict(abstol=atol, reltol=rtol, max_num_steps=max_num_steps)
        self._grid = ca.integrator("one_period_grid", "cvodes", shifted, 0.0, self.t[1:], opts)
        self._final = ca.integrator("one_period", "cvodes", shifted, 0.0, self.period, opts)
        x0 = ca.MX.sym("x0", self._final.size1_in("x0"))
        p = ca.MX.sym("p", self._final.size1_in("p"))
        xf = self._final(x0=x0, p=p)["xf"]
        self._monodromy = ca.Function("monodromy", [x0, p], [ca.jacobian(xf, x0)], ["x0", "p"], ["M"])
        self._variational = ca.integrator("one_period_variational", "cvodes", variational_ode(shifted),
                                          0.0, self.period, opts)

    @staticmethod
    def _p(p, t0):
        return np.concatenate([np.asarray(p, dtype=float).ravel(), [float(t0)]])

    def check(self, x0, p, t0: float = 0.0) -> CycleCheck:
        """Integrate ``x0`` from ``t0`` over one period; the residual says how periodic it is.

        The returned ``t`` is ``t0 + self.t``.
        """
        x0 = np.asarray(x0, dtype=float).ravel()
        try:
            with reraise_interrupt():  # Ctrl-C in CVODES: not a failed check
                sol = self._grid(x0=x0, p=self._p(p, t0))
        except RuntimeError as err:
            lines = str(err).strip().splitlines()
            return CycleCheck(t0 + self.t, np.zeros((x0.size, 0)), math.nan, np.zeros(0),
                              status=f"failed: {lines[-1] if lines else 'integrator error'}", message=str(err))
        x = np.hstack([x0[:, None], np.array(sol["xf"])])
        qf = np.array(sol["qf"])
        means = qf[:, -1] / self.period if qf.size else np.zeros(0)
        res = float(np.max(np.abs(x[:, -1] - x0)))
        status = "ok" if np.all(np.isfinite(x)) else "failed: non-finite state"
        return CycleCheck(t0 + self.t, x, res, means, status=status)

    def flow(self, x0, p, t0: float = 0.0) -> np.ndarray:
        """State after one period from ``x0`` at ``t0``."""
        return np.array(self._final(x0=np.asarray(x0, float).ravel(), p=self._p(p, t0))["xf"]).ravel()

    def monodromy(self, x0, p, t0: float = 0.0, method: str | None = None) -> np.ndarray:
        """``dx(t0 + T)/dx(t0)`` (n x n) by ``method`` (default ``self.monodromy_method``).

        "variational": CVODES on the variational equations; "sensitivity": CVODES forward
        sensitivities of the one-period integrator.
        """
        method = method or self.monodromy_method
        x0 = np.asarray(x0, float).ravel()
        if method == "sensitivity":
            return np.array(self._monodromy(x0, self._p(p, t0)))
        if method != "variational":
            raise ValueError(f"method must be one of {MONODROMY_METHODS}, got {method!r}")
        n = x0.size
        xf = np.array(self._variational(x0=np.concatenate([x0, np.eye(n).ravel(order="F")]),
                                        p=self._p(p, t0))["xf"]).ravel()
        return xf[n:].reshape(n, n, order="F")

    def floquet(self, x0, p, t0: float = 0.0) -> FloquetResult:
        """Floquet multipliers of the orbit through ``x0`` at ``t0`` (RuntimeError if CVODES fails)."""
        return FloquetResult.from_monodromy(self.monodromy(x0, p, t0))

    def monodromy_fd(self, x0, p, t0: float = 0.0, step: float = 1e-6) -> np.ndarray:
        """Central finite-difference monodromy, for verification."""
        x0 = np.asarray(x0, dtype=float).ravel()
        n = x0.size
        M = np.zeros((n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = step
            M[:, j] = (self.flow(x0 + e, p, t0) - self.flow(x0 - e, p, t0)) / (2 * step)
        return M


def shift_time(ode: ca.Function) -> ca.Function:
    """The same DAE-signature ode with ``t -> t0 + t`` and ``p -> [p; t0]`` (for CVODES from t0)."""
    t = ca.MX.sym("t")
    x = ca.MX.sym("x", ode.size1_in("x"))
    z = ca.MX.sym("z", ode.size1_in("z"))
    p = ca.MX.sym("p", ode.size1_in("p"))
    u = ca.MX.sym("u", ode.size1_in("u"))
    t0 = ca.MX.sym("t0")
    out = ode(t=t0 + t, x=x, z=z, p=p, u=u)
    return ca.Function(f"{ode.name()}_shifted", [t, x, z, ca.vertcat(p, t0), u],
                       [out["ode"], out["alg"], out["quad"], out["zero"]], ca.dyn_in(), ca.dyn_out())


def variational_ode(ode: ca.Function, parameters: bool = False, quadratures: bool = False) -> ca.Function:
    """The DAE-signature ode of ``(x, vec Phi)`` with ``Phi' = (df/dx) Phi``.

    ``Phi(T)`` from ``Phi(0) = I`` is the monodromy matrix. ``parameters``: also ``vec S`` with
    ``S' = f_x S + f_p`` (from ``S(0) = 0``: the flow's derivative with respect to ``p``).
    ``quadratures``: the quadratures ``(q, vec Q_x[, vec Q_p])`` with ``Q_x' = q_x Phi`` and
    ``Q_p' = q_x S + q_p``; else they are dropped. ``ode`` must have no algebraic states; it is
    expanded to SX first when it can be.
    """
    if ode.size1_in("z"):
        raise ValueError("variational_ode needs an ode without algebraic states (use the ODE form, Model.ode)")
    if not ode.is_a("SXFunction"):
        try:
            ode = ode.expand()  # SX: the n^2 Jacobian products evaluate several times faster
        except RuntimeError:
            pass
    sym = ca.SX if ode.is_a("SXFunction") else ca.MX
    n = ode.size1_in("x")
    t = sym.sym("t")
    x = sym.sym("x", n)
    phi = sym.sym("Phi", n, n)
    p = sym.sym("p", ode.size1_in("p"))
    none = sym(0, 1)
    out = ode(t=t, x=x, z=none, p=p, u=sym.sym("u", ode.size1_in("u")))
    f = out["ode"]
    fx = ca.jacobian(f, x)
    states, rhs = [x, ca.vec(phi)], [f, ca.vec(fx @ phi)]
    S = sym.sym("S", n, p.numel())
    if parameters:
        states.append(ca.vec(S))
        rhs.append(ca.vec(fx @ S + ca.jacobian(f, p)))
    quad = none
    if quadratures:
        q = out["quad"]
        qx = ca.jacobian(q, x)
        quad = [q, ca.vec(qx @ phi)] + ([ca.vec(qx @ S + ca.jacobian(q, p))] if parameters else [])
        quad = ca.densify(ca.vertcat(*quad))
    # densify: a prescribed angle (dynamics.prescribed) makes some Jacobian blocks structurally
    # zero, and CVODES wants dense right-hand sides
    return ca.Function("variational_ode", [t, ca.vertcat(*states), none, p, none],
                       [ca.densify(ca.vertcat(*rhs)), none, quad, none], ca.dyn_in(), ca.dyn_out())


def liouville_ode(rhs: ca.Function) -> ca.Function:
    """A DAE-signature ode whose quadrature is ``tr(df/dx)``: its integral is ``log det M``."""
    x = ca.SX.sym("x", rhs.size1_in(0))
    t = ca.SX.sym("t")
    p = ca.SX.sym("p", rhs.size1_in(2))
    f = rhs(x, t, p)
    none = ca.SX(0, 1)
    return ca.Function("liouville_ode", [t, x, none, p, none],
                       [f, none, ca.trace(ca.jacobian(f, x)), none], ca.dyn_in(), ca.dyn_out())
