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

Multiple shooting (``intervals = m > 1``): the period is cut at ``t_j = j T / m`` and the
unknowns are the continued states of the m nodes ``x_j = x(t_j)``, ``u = (x_0, ..., x_{m-1})``;
the residual is ``F_j = x(t_{j+1}; x_j) - x_{j+1}`` (``x_m = x_0``), one CVODES call with
variational equations per interval, its Jacobian block-cyclic (``Phi_j`` on the diagonal,
``-I`` beside it), and the monodromy the product ``M = Phi_{m-1} ... Phi_0`` of the intervals'
transition matrices (``Evaluation.extra`` is then a :class:`Shooting`). An unstable orbit's
single-shooting residual cannot go below about the integrator's error times its largest
multiplier (the error committed early in the period grows with the orbit's instability);
over an interval of ``T / m`` that growth is about its m-th root, so a strongly unstable orbit
(multipliers of 5 to 265 for the wing below k_d ~ 115 at R3) converges, and re-integrates
interval by interval (:meth:`PeriodicOrbitSystem.node_residual`), to the tolerance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.continuation.arclength import Evaluation
from ocp.interrupt import reraise_interrupt
from ocp.status import Outcome, Status


def augmented_ode(rhs: ca.Function, index) -> ca.Function:
    """CasADi's DAE-signature ode of ``(x, vec Phi, vec s)`` (see the module docstring).

    Parameters
    ----------
    rhs : casadi.Function
        ``(x[n], t, p[m]) -> xdot[n]``; expanded to SX first when it can be.
    index : int or sequence of int
        The entry (entries) of ``p`` whose sensitivity is carried: ``s`` is (n,) for an int,
        (n, k) column-major for k indices (``ocp.continuation.curves`` carries two).
    """
    indices = [int(index)] if np.ndim(index) == 0 else [int(i) for i in index]
    if not rhs.is_a("SXFunction"):
        try:
            rhs = rhs.expand()  # SX: the n^2 Jacobian products evaluate several times faster
        except RuntimeError:
            pass
    sym = ca.SX if rhs.is_a("SXFunction") else ca.MX
    n, m = rhs.size1_in(0), rhs.size1_in(2)
    x, t, p = sym.sym("x", n), sym.sym("t"), sym.sym("p", m)
    phi = sym.sym("Phi", n, n)
    f = rhs(x, t, p)
    fx = ca.jacobian(f, x)
    fp = ca.jacobian(f, p)[:, indices]
    s = sym.sym("s", n, len(indices))
    none = sym(0, 1)
    states = ca.vertcat(x, ca.vec(phi), ca.vec(s))
    # densify: structurally zero blocks (a prescribed angle) and CVODES wants a dense rhs
    ode = ca.densify(ca.vertcat(f, ca.vec(fx @ phi), ca.vec(fx @ s + fp)))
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


@dataclass(frozen=True)
class Shooting:
    """``Evaluation.extra`` of a multiple-shooting evaluation.

    Attributes
    ----------
    monodromy : ndarray (n, n)
        The full monodromy, the product of the intervals' transition matrices.
    block : ndarray (k, k)
        Its continued states' block (whose eigenvalues are the multipliers).
    """

    monodromy: np.ndarray
    block: np.ndarray


def monodromy_of(ev: Evaluation) -> np.ndarray:
    """The continued states' block of the monodromy of an evaluation: ``extra.block`` of a
    multiple-shooting one, else ``F_u + I``."""
    block = getattr(ev.extra, "block", None)
    return block if block is not None else ev.F_u + np.eye(ev.F_u.shape[0])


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
    intervals : int
        Shooting intervals (1: single shooting; see the module docstring).
    """

    def __init__(self, rhs: ca.Function, p, index: int, period: float = 1.0, *, states=None, x_fixed=None,
                 log_parameter: bool = False, rtol: float = 1e-10, atol: float = 1e-10,
                 max_num_steps: int = 100000, name: str = "lam", intervals: int = 1):
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period must be positive and finite, got {period!r}")
        if not (isinstance(intervals, (int, np.integer)) and intervals >= 1):
            raise ValueError(f"intervals must be a positive integer, got {intervals!r}")
        self.intervals = int(intervals)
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
        self._rhs, self.max_num_steps = rhs, int(max_num_steps)
        opts = dict(abstol=atol, reltol=rtol, max_num_steps=max_num_steps)
        self.rtol, self.atol = rtol, atol
        t = np.linspace(0.0, self.period, self.intervals + 1)
        aug = augmented_ode(rhs, self.index)
        self._segments = [ca.integrator(f"periodic_orbit_{j}", "cvodes", aug, t[j], t[j + 1], opts)
                          for j in range(self.intervals)]
        self._augmented = self._segments[0] if self.intervals == 1 else None
        self._flow = ca.integrator("period_map", "cvodes", state_ode(rhs), 0.0, self.period, opts)
        self._node_flows = [ca.integrator(f"node_map_{j}", "cvodes", state_ode(rhs), t[j], t[j + 1], opts)
                            for j in range(self.intervals)] if self.intervals > 1 else [self._flow]
        self.evaluations = 0

    def doubled(self) -> "PeriodicOrbitSystem":
        """The same system over two periods (``period`` x 2, every other setting the same): its
        fixed points are the orbits of period 2T, among them those born at a period doubling of
        this system (where this system's multiplier -1 is the doubled one's +1, a branch point)."""
        return PeriodicOrbitSystem(self._rhs, self.p, self.index, 2.0 * self.period, states=self.states,
                                   x_fixed=self.x_fixed, log_parameter=self.log_parameter, rtol=self.rtol,
                                   atol=self.atol, max_num_steps=self.max_num_steps, name=self.name,
                                   intervals=self.intervals)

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
        """``x0`` (n,) from the continued states ``u`` of the first node (``u`` may hold all the
        nodes of multiple shooting: the first is taken)."""
        x = self.x_fixed.copy()
        x[self.states] = np.asarray(u, float).ravel()[:self.states.size]
        return x

    def reduced(self, x0) -> np.ndarray:
        """The continued states of a full state."""
        return np.asarray(x0, float).ravel()[self.states]

    def nodes(self, u) -> np.ndarray:
        """The nodes' continued states (intervals, k) of the unknowns ``u``."""
        return np.asarray(u, float).ravel().reshape(self.intervals, self.states.size)

    def unknowns(self, x0, lam: float) -> np.ndarray:
        """The continuation's unknowns of the orbit through the full state ``x0`` at ``lam``: its
        continued states, and with multiple shooting those of the other nodes, by integrating
        from ``x0`` (RuntimeError when CVODES fails)."""
        x = np.asarray(x0, float).ravel()
        out = [x[self.states]]
        p = self.params(lam)
        with reraise_interrupt():
            for flow in self._node_flows[:-1] if self.intervals > 1 else ():
                x = self.full_state(np.array(flow(x0=x, p=p)["xf"]).ravel()[self.states])
                out.append(x[self.states])
        return np.concatenate(out)

    def node_residual(self, u, lam: float) -> float:
        """``max_j |x(t_{j+1}; x_j) - x_{j+1}|`` by the state flow alone (a re-integration of every
        interval apart from the variational one; for single shooting ``|x(T; x0) - x0|``)."""
        X = self.nodes(u)
        p = self.params(lam)
        worst = 0.0
        with reraise_interrupt():
            for j, flow in enumerate(self._node_flows):
                xe = np.array(flow(x0=self.full_state(X[j]), p=p)["xf"]).ravel()[self.states]
                worst = max(worst, float(np.max(np.abs(xe - X[(j + 1) % self.intervals]))))
        return worst

    # --- the residual -------------------------------------------------------------------
    def evaluate(self, u, lam: float) -> Evaluation:
        """``F``, ``F_u``, ``F_lam``; single shooting: ``F_u = M_uu - I`` and ``extra`` the full
        monodromy (n, n); multiple shooting: the block-cyclic Jacobian and ``extra`` a
        :class:`Shooting` (see the module docstring).

        Raises RuntimeError when CVODES fails.
        """
        n, k, m = self.n, self.states, self.intervals
        K = k.size
        X = self.nodes(u)
        p = self.params(lam)
        dvalue = self.value(lam) if self.log_parameter else 1.0
        F, F_u, F_lam = np.zeros(m * K), np.zeros((m * K, m * K)), np.zeros(m * K)
        M = np.eye(n)
        self.evaluations += 1
        for j in range(m):
            x0 = self.full_state(X[j])
            z0 = np.concatenate([x0, np.eye(n).ravel(order="F"), np.zeros(n)])
            with reraise_interrupt():
                zf = np.array(self._segments[j](x0=z0, p=p)["xf"]).ravel()
            xe = zf[:n]
            Phi = zf[n:n + n * n].reshape(n, n, order="F")
            s = zf[n + n * n:]
            nxt = (j + 1) % m
            rows = slice(j * K, (j + 1) * K)
            F[rows] = xe[k] - X[nxt]
            F_u[rows, rows] = Phi[np.ix_(k, k)]
            F_u[rows, nxt * K:(nxt + 1) * K] -= np.eye(K)
            F_lam[rows] = s[k] * dvalue
            M = Phi @ M
        if m == 1:
            return Evaluation(F, F_u, F_lam, M)
        return Evaluation(F, F_u, F_lam, Shooting(M, M[np.ix_(k, k)]))

    @staticmethod
    def monodromy_block(ev: Evaluation) -> np.ndarray:
        """The continued states' block of the monodromy (:func:`monodromy_of`)."""
        return monodromy_of(ev)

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
