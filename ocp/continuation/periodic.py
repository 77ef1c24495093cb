"""The periodic-orbit residual of a forced ODE, by CVODES over one period with its variational equations.

For ``x' = f(x, t, p)`` with ``f`` T-periodic in t (the drive fixes the period, so there is no
phase condition), a periodic orbit is a fixed point of the period map:
``F(u, lam) = x(T; x0, lam) - x0 = 0``, with ``u`` the continued states of ``x0`` and ``lam``
the continuation coordinate of one entry of ``p`` (the parameter itself, or its log). One
CVODES call integrates, over ``[0, T]``, the state with

- ``Phi' = f_x Phi, Phi(0) = I`` (the monodromy ``M = Phi(T)``), and
- ``s' = f_x s + f_{p_i}, s(0) = 0`` (``dx(T)/dp_i``),

so every corrector step has ``F_u = M_uu - I``, ``F_lam = s_u dp_i/dlam``, and the Floquet
multipliers of the orbit are the eigenvalues of ``M_uu`` for free. The integrators are built
once, with the whole parameter vector as their input, and reused for every parameter value.

States that are not continued (``states`` leaves them out: a prescribed angle, whose rows of
the period map are the identity) are held at ``x_fixed``.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ocp.continuation.arclength import Evaluation
from ocp.interrupt import reraise_interrupt
from ocp.status import Outcome, Status


def augmented_ode(rhs: ca.Function, index: int) -> ca.Function:
    """CasADi's DAE-signature ode of ``(x, vec Phi, s)`` (see the module docstring).

    Parameters
    ----------
    rhs : casadi.Function
        ``(x[n], t, p[m]) -> xdot[n]``; expanded to SX first when it can be.
    index : int
        The entry of ``p`` whose sensitivity ``s`` is carried.
    """
    if not rhs.is_a("SXFunction"):
        try:
            rhs = rhs.expand()  # SX: the n^2 Jacobian products evaluate several times faster
        except RuntimeError:
            pass
    sym = ca.SX if rhs.is_a("SXFunction") else ca.MX
    n, m = rhs.size1_in(0), rhs.size1_in(2)
    x, t, p = sym.sym("x", n), sym.sym("t"), sym.sym("p", m)
    phi, s = sym.sym("Phi", n, n), sym.sym("s", n)
    f = rhs(x, t, p)
    fx = ca.jacobian(f, x)
    fp = ca.jacobian(f, p)[:, index]
    none = sym(0, 1)
    states = ca.vertcat(x, ca.vec(phi), s)
    # densify: structurally zero blocks (a prescribed angle) and CVODES wants a dense rhs
    ode = ca.densify(ca.vertcat(f, ca.vec(fx @ phi), fx @ s + fp))
    return ca.Function("augmented_ode", [t, states, none, p, none], [ode, none, none, none],
                       ca.dyn_in(), ca.dyn_out())


def state_ode(rhs: ca.Function) -> ca.Function:
    """The DAE-signature ode of ``x' = f(x, t, p)`` alone (for transients)."""
    sym = ca.SX if rhs.is_a("SXFunction") else ca.MX
    n, m = rhs.size1_in(0), rhs.size1_in(2)
    x, t, p = sym.sym("x", n), sym.sym("t"), sym.sym("p", m)
    none = sym(0, 1)
    return ca.Function("state_ode", [t, x, none, p, none], [rhs(x, t, p), none, none, none],
                       ca.dyn_in(), ca.dyn_out())


class PeriodicOrbitSystem:
    """``F(u, lam) = x(T) - x0`` of a T-periodic forced ODE, for :class:`ocp.continuation.arclength.Arclength`.

    Parameters
    ----------
    rhs : casadi.Function
        ``(x[n], t, p[m]) -> xdot[n]``, T-periodic in t.
    p : array (m,)
        The parameter vector; entry ``index`` is replaced by the continued value.
    index : int
        Which entry of ``p`` is continued.
    period : float
        T, in the rhs's time units.
    states : sequence of int, optional
        The continued states (default all n); the others are held at ``x_fixed``.
    x_fixed : array (n,), optional
        Values of the states not continued (default zeros).
    log_parameter : bool
        Continue in ``lam = log(p_index)`` (for a parameter spanning decades, e.g. a stiffness
        from 30 to 7000; needs ``p_index > 0``), else ``lam = p_index``.
    rtol, atol : float
        CVODES tolerances.
    max_num_steps : int
    name : str
        The parameter's name (for messages and records).
    """

    def __init__(self, rhs: ca.Function, p, index: int, period: float = 1.0, *, states=None, x_fixed=None,
                 log_parameter: bool = False, rtol: float = 1e-10, atol: float = 1e-10,
                 max_num_steps: int = 100000, name: str = "lam"):
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period must be positive and finite, got {period!r}")
        self.n, self.m = rhs.size1_in(0), rhs.size1_in(2)
        self.p = np.asarray(p, dtype=float).ravel().copy()
        if self.p.size != self.m:
            raise ValueError(f"p must have {self.m} entries (the rhs's third input), got {self.p.size}")
        if not 0 <= int(index) < self.m:
            raise ValueError(f"index must be in 0..{self.m - 1}, got {index!r}")
        self.index = int(index)
        self.period = float(period)
        self.states = np.arange(self.n) if states is None else np.asarray(sorted(states), dtype=int)
        if self.states.size == 0 or self.states.min() < 0 or self.states.max() >= self.n:
            raise ValueError(f"states must be distinct indices in 0..{self.n - 1}, got {states!r}")
        self.x_fixed = np.zeros(self.n) if x_fixed is None else np.asarray(x_fixed, float).ravel().copy()
        self.log_parameter = bool(log_parameter)
        self.name = name
        opts = dict(abstol=atol, reltol=rtol, max_num_steps=max_num_steps)
        self.rtol, self.atol = rtol, atol
        self._augmented = ca.integrator("periodic_orbit", "cvodes", augmented_ode(rhs, self.index), 0.0,
                                        self.period, opts)
        self._flow = ca.integrator("period_map", "cvodes", state_ode(rhs), 0.0, self.period, opts)
        self.evaluations = 0

    # --- coordinates --------------------------------------------------------------------
    def value(self, lam: float) -> float:
        """The parameter's value at the continuation coordinate ``lam`` (RuntimeError where the
        exponential overflows: a corrector gone astray)."""
        try:
            return math.exp(lam) if self.log_parameter else float(lam)
        except OverflowError:
            raise RuntimeError(f"{self.name} = exp({lam:g}) overflows") from None

    def coordinate(self, value: float) -> float:
        """The continuation coordinate of a parameter value (ValueError for log of a value <= 0)."""
        if self.log_parameter:
            if not value > 0:
                raise ValueError(f"{self.name} is continued in log and must be > 0, got {value!r}")
            return math.log(value)
        return float(value)

    def params(self, lam: float) -> np.ndarray:
        """The full parameter vector at ``lam``."""
        p = self.p.copy()
        p[self.index] = self.value(lam)
        return p

    def full_state(self, u) -> np.ndarray:
        """``x0`` (n,) from the continued states ``u``."""
        x = self.x_fixed.copy()
        x[self.states] = np.asarray(u, float).ravel()
        return x

    def reduced(self, x0) -> np.ndarray:
        """The continued states of a full state."""
        return np.asarray(x0, float).ravel()[self.states]

    # --- the residual -------------------------------------------------------------------
    def evaluate(self, u, lam: float) -> Evaluation:
        """``F``, ``F_u = M_uu - I``, ``F_lam``; ``extra`` is the full monodromy (n, n).

        Raises RuntimeError when CVODES fails.
        """
        x0 = self.full_state(u)
        n = self.n
        z0 = np.concatenate([x0, np.eye(n).ravel(order="F"), np.zeros(n)])
        self.evaluations += 1
        with reraise_interrupt():
            zf = np.array(self._augmented(x0=z0, p=self.params(lam))["xf"]).ravel()
        xT = zf[:n]
        M = zf[n:n + n * n].reshape(n, n, order="F")
        s = zf[n + n * n:]
        dvalue = self.value(lam) if self.log_parameter else 1.0
        k = self.states
        F = xT[k] - x0[k]
        F_u = M[np.ix_(k, k)] - np.eye(k.size)
        return Evaluation(F, F_u, s[k] * dvalue, M)

    @staticmethod
    def monodromy_block(ev: Evaluation) -> np.ndarray:
        """The continued states' block of the monodromy, ``F_u + I``."""
        return ev.F_u + np.eye(ev.F_u.shape[0])

    @staticmethod
    def multipliers(ev: Evaluation) -> np.ndarray:
        """Floquet multipliers (eigenvalues of the monodromy block), by decreasing modulus."""
        mu = np.linalg.eigvals(PeriodicOrbitSystem.monodromy_block(ev))
        return mu[np.argsort(-np.abs(mu), kind="stable")]

    def flow(self, x0, lam: float, periods: int = 1) -> np.ndarray:
        """States at t = 0, T, ..., periods T from the full state ``x0`` ((periods + 1, n)).

        The rhs is T-periodic in t, so each period is integrated from t = 0. Raises RuntimeError
        when CVODES fails.
        """
        x = np.asarray(x0, float).ravel()
        p = self.params(lam)
        out = [x]
        with reraise_interrupt():
            for _ in range(int(periods)):
                x = np.array(self._flow(x0=x, p=p)["xf"]).ravel()
                out.append(x)
                if not np.all(np.isfinite(x)):
                    raise RuntimeError("the state is not finite")
        return np.array(out)

    def newton(self, u0, lam: float, tol: float = 1e-9, max_iter: int = 30):
        """A periodic orbit at fixed ``lam`` by damped Newton on ``F(u) = 0`` from ``u0``.

        The step is halved (up to 10 times) while ``max |F|`` does not decrease.

        Returns
        -------
        (ndarray, ocp.status.Outcome, int)
            ``u``, OK when ``max |F| <= tol`` (else FAILED with the reason), Newton steps.
        """
        u = np.asarray(u0, float).ravel().copy()
        try:
            ev = self.evaluate(u, lam)
        except RuntimeError as err:
            return u, Outcome(Status.FAILED, f"CVODES failed at the guess: {str(err).strip().splitlines()[-1]}"), 0
        r = float(np.max(np.abs(ev.F)))
        for it in range(1, max_iter + 1):
            if r <= tol:
                return u, Outcome(Status.OK), it - 1
            try:
                du = np.linalg.solve(ev.F_u, -ev.F)
            except np.linalg.LinAlgError:
                return u, Outcome(Status.FAILED, "singular M - I (a multiplier at +1)"), it
            t = 1.0
            for _ in range(10):
                try:
                    ev_new = self.evaluate(u + t * du, lam)
                    r_new = float(np.max(np.abs(ev_new.F)))
                except RuntimeError:
                    r_new = math.inf
                if r_new < r:
                    break
                t /= 2
            else:
                return u, Outcome(Status.FAILED, f"Newton stalled at max |F| = {r:.2g}"), it
            u, ev, r = u + t * du, ev_new, r_new
        if r <= tol:
            return u, Outcome(Status.OK), max_iter
        return u, Outcome(Status.FAILED, f"no convergence in {max_iter} Newton steps (max |F| = {r:.2g})"), max_iter
