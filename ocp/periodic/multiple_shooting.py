"""Shooting transcription of the periodic wingbeat: single (1 interval) or multiple shooting.

Each of ``n_intervals`` equal intervals is integrated by CVODES from its node ``X[:, k]``
(6 x n_intervals); the end state must match the next node and the last one ``X[:, 0]``
(periodicity). Cycle integrals are CVODES quadratures. The NLP is MX (an integrator is not
SX-expandable) and its derivatives come from CVODES sensitivities, so the exact Hessian is
expensive: limited-memory is the default here. For comparison with collocation, not speed.

With ``events=("reversal", "reversal")`` the nodes that open each segment sit on the stroke
reversals, pinned by ``dphi(X_node) = 0`` at free event times ``tk``; the segments between them
are cut into equal intervals of free length, each integrated on tau in [0, 1] with time
scaling (``dx/dtau = h f(t_start + h tau, x, p)``). The nodes then carry the stroke's extremes,
so a half peak-to-peak bound on phi over ``Discretized.points`` is exact (a smooth constraint
on two nodes), which uniform nodes cannot give: their extremes fall between them.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.interrupt import note_interrupt
from ocp.periodic.base import Discretized, Transcription
from ocp.periodic.floquet import shift_time, variational_ode
from ocp.packing import NamedVector


EVENTS = ("reversal",)
"""``MultipleShooting.events`` names: "reversal" is a zero of the stroke rate dphi (state row 3)."""
DPHI = 3
MIN_SEGMENT = 0.05
"""Smallest allowed time between two aligned events [wingbeats] (as the collocation's)."""

DERIVATIVES = ("variational", "adjoint", "forward", "auto")
"""``MultipleShooting.derivatives``: :class:`VariationalInterval`, or CasADi's sensitivities of the
interval integrator with the ``AD_WEIGHT`` of the mode."""
AD_WEIGHT = {"adjoint": 1.0, "forward": 0.0, "auto": None}
"""CasADi ``ad_weight`` of the interval integrator per mode (None: CasADi's default)."""


@dataclass(frozen=True)
class MultipleShooting(Transcription):
    """Multiple shooting transcription (``n_intervals=1``: single shooting).

    Attributes
    ----------
    n_intervals : int
        Shooting intervals over the wingbeat.
    rtol, atol : float
        CVODES tolerances of the intervals.
    hessian : {"limited-memory", "exact"}
        Overrides ``SolverOptions.hessian`` for this transcription.
    n_sub : int
        Dense-output samples per interval for :meth:`trajectory` (linear interpolation).
    derivatives : {"variational", "adjoint", "forward", "auto"}
        How an interval is differentiated for Ipopt's constraint Jacobian. "variational"
        (default, :class:`VariationalInterval`): one forward CVODES sweep of the state with its
        variational equations (``Phi' = f_x Phi``, ``S' = f_x S + f_p``, and the quadratures'
        sensitivities), expanded to SX. The others are CasADi's sensitivities of the interval
        integrator (``ad_weight`` 1, 0, or CasADi's own choice): "adjoint" integrates the 9
        outputs (end state, 3 quadratures) in 9 backward sweeps, against 10 forward directions
        of "forward" ("auto" = "forward" here); adjoint took 10.9 s of Jacobian time against
        forward's 33.1 s on the category-B refinement at C_in = 21. Measured on the refinement
        of the C_in = 21 optima (paper-implied, 2 shared cores): A 4.33 s -> 3.03 s, B (3
        trust-region solves) 9.03 s -> 6.31 s, variational against adjoint, the same optima to
        1e-9; ``tests/ocp/periodic/test_multiple_shooting.py`` checks the modes against each other
        and finite differences.
    events : tuple of {"reversal"}
        Cyclic sequence of events that carry the node opening each segment (``()``, the
        default: equal intervals from t = 0). ``("reversal", "reversal")``: nodes on the two
        stroke reversals (dphi = 0), the stroke's extremes, at free times; ``n_intervals`` is
        split evenly between the segments (at least one each).
    """

    n_intervals: int = 4
    rtol: float = 1e-10
    atol: float = 1e-10
    hessian: str = "limited-memory"
    n_sub: int = 200
    derivatives: str = "variational"
    events: tuple = ()

    sym_type = ca.MX

    def __post_init__(self):
        for name in ("n_intervals", "n_sub"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"MultipleShooting.{name} must be a positive integer, got {v!r}")
        if self.hessian not in ("exact", "limited-memory"):
            raise ValueError(f"MultipleShooting.hessian must be 'exact' or 'limited-memory', got {self.hessian!r}")
        if self.derivatives not in DERIVATIVES:
            raise ValueError(f"MultipleShooting.derivatives must be one of {DERIVATIVES}, "
                             f"got {self.derivatives!r}")
        object.__setattr__(self, "events", tuple(self.events or ()))
        bad = [e for e in self.events if e not in EVENTS]
        if bad:
            raise ValueError(f"MultipleShooting.events must be names among {EVENTS}, got {bad}")
        if self.n_intervals < len(self.events):
            raise ValueError(f"MultipleShooting.n_intervals ({self.n_intervals}) must be >= the number of events "
                             f"({len(self.events)})")

    @property
    def segments(self) -> list[int]:
        """Intervals in each segment between events (one segment when not aligned)."""
        base, extra = divmod(self.n_intervals, max(1, len(self.events)))
        return [base + (1 if e < extra else 0) for e in range(max(1, len(self.events)))]

    def _node_times(self, T):
        """Start time and length of every interval [wingbeats] from the event times ``T``."""
        starts, lengths = [], []
        segs = self.segments
        for e, m in enumerate(segs):
            a = T[e]
            b = T[e + 1] if e + 1 < len(segs) else T[0] + 1.0
            for i in range(m):
                starts.append(a + (b - a) * (i / m))
                lengths.append((b - a) / m)
        return starts, lengths

    def describe(self) -> dict:
        d = dict(method="multiple_shooting" if self.n_intervals > 1 else "single_shooting",
                 n_intervals=int(self.n_intervals), rtol=self.rtol)
        if self.events:
            d.update(method="reversal_shooting", events="+".join(self.events))
        return d

    def declare(self, w: NamedVector, n_x: int) -> None:
        w.add("X", (n_x, self.n_intervals))
        if self.events:
            w.add("tk", len(self.events))

    def discretize(self, model, blocks: dict, p) -> Discretized:
        if self.events:
            return self._aligned(model, blocks, p)
        M = self.n_intervals
        h = 1.0 / M
        shifted = shift_time(model.ode)
        opts = self._options()
        F = self._interval("shoot_interval", shifted, h, opts)
        X = blocks["X"]
        starts = np.arange(M) * h
        P = ca.vertcat(ca.repmat(p, 1, M), ca.DM(starts).T)
        sol = F.map(M)(x0=X, p=P)
        xf, qf = sol["xf"], sol["qf"]
        nxt = ca.horzcat(X[:, 1:], X[:, 0]) if M > 1 else X
        cons = [("continuity" if M > 1 else "periodicity", xf - nxt, 0.0, 0.0)]
        integral = ca.sum2(qf)
        grid = np.linspace(0.0, h, self.n_sub + 1)
        dense = ca.integrator("shoot_dense", "cvodes", shifted, 0.0, grid[1:], opts)

        def guess(x_of_t, pv):
            return {"X": x_of_t(starts)}

        def trajectory(values, t):
            Xv = np.asarray(values["X"], dtype=float).reshape(-1, M, order="F")
            pv = np.asarray(values["_p"], dtype=float)
            tt, xx = [], []
            for k in range(M):
                out = dense(x0=Xv[:, k], p=np.concatenate([pv, [starts[k]]]))
                tt.append(starts[k] + grid)
                xx.append(np.hstack([Xv[:, k:k + 1], np.array(out["xf"])]))
            tt, xx = np.concatenate(tt), np.hstack(xx)
            tq = np.mod(np.asarray(t, dtype=float), 1.0)
            return np.vstack([np.interp(tq, tt, xx[i]) for i in range(xx.shape[0])])

        def start(values):
            return 0.0

        return Discretized(constraints=cons, integrals=integral, x0=X[:, 0], t0=0.0, points=X,
                           state_blocks=("X",), guess=guess, trajectory=trajectory, start=start,
                           lbx={}, ubx={}, keep=(F,))

    def _interval(self, name: str, dae: ca.Function, tf: float, opts: dict) -> ca.Function:
        """The integrator of one interval, ``(x0, p) -> (xf, qf)``, differentiated as ``derivatives`` says."""
        if self.derivatives == "variational":
            return VariationalInterval(name, dae, tf, opts)
        weight = AD_WEIGHT[self.derivatives]
        return ca.integrator(name, "cvodes", dae, 0.0, tf, opts if weight is None else dict(opts, ad_weight=weight))

    def _options(self):
        # SUNDIALS' own warnings would print for every wild Ipopt iterate; failures reach Ipopt
        return dict(abstol=self.atol, reltol=self.rtol, max_num_steps=100000, disable_internal_warnings=True)

    def _aligned(self, model, blocks: dict, p) -> Discretized:
        """Nodes on the events at free times: every interval scaled to tau in [0, 1]."""
        N, E = self.n_intervals, len(self.events)
        scaled = scale_time(model.ode)
        opts = self._options()
        F = self._interval("shoot_scaled", scaled, 1.0, opts)
        X, tk = blocks["X"], blocks["tk"]
        T = [tk[e] for e in range(E)]
        starts, lengths = self._node_times(T)
        P = ca.vertcat(ca.repmat(p, 1, N), ca.horzcat(*starts), ca.horzcat(*lengths))
        sol = F.map(N)(x0=X, p=P)
        nxt = ca.horzcat(X[:, 1:], X[:, 0]) if N > 1 else X
        cons = [("continuity", sol["xf"] - nxt, 0.0, 0.0)]
        first = np.cumsum([0] + self.segments[:-1])
        for e in range(E):
            # dphi is in rad per wingbeat, as the continuity rows
            cons.append((f"event[{e}]", X[DPHI, int(first[e])], 0.0, 0.0))
        # every segment at least MIN_SEGMENT long (and so the cycle's times in order)
        seg = [T[e + 1] - T[e] for e in range(E - 1)] + [T[0] + 1.0 - T[E - 1]]
        if E > 1:
            cons.append(("segments", ca.vertcat(*seg), MIN_SEGMENT, 1.0))
        integral = ca.sum2(sol["qf"])
        grid = np.linspace(0.0, 1.0, self.n_sub + 1)
        dense = ca.integrator("shoot_scaled_dense", "cvodes", scaled, 0.0, grid[1:], opts)
        transcription = self

        def guess(x_of_t, pv):
            T0 = transcription._guess_events(x_of_t)
            st, _ = transcription._node_times(list(T0))
            return {"X": x_of_t(np.array(st)), "tk": T0}

        def trajectory(values, t):
            Xv = np.asarray(values["X"], dtype=float).reshape(-1, N, order="F")
            Tv = np.atleast_1d(np.asarray(values["tk"], dtype=float)).ravel()
            pv = np.asarray(values["_p"], dtype=float)
            st, ln = transcription._node_times(list(Tv))
            tt, xx = [], []
            for k in range(N):
                out = dense(x0=Xv[:, k], p=np.concatenate([pv, [st[k], ln[k]]]))
                tt.append(st[k] + ln[k] * grid)
                xx.append(np.hstack([Xv[:, k:k + 1], np.array(out["xf"])]))
            tt, xx = np.concatenate(tt), np.hstack(xx)
            tq = Tv[0] + np.mod(np.asarray(t, dtype=float) - Tv[0], 1.0)
            return np.vstack([np.interp(tq, tt, xx[i]) for i in range(xx.shape[0])])

        def start(values):
            return float(np.atleast_1d(values["tk"])[0])

        return Discretized(constraints=cons, integrals=integral, x0=X[:, 0], t0=T[0], points=X[:, first],
                           state_blocks=("X",), guess=guess, trajectory=trajectory, start=start,
                           lbx={"tk": -1.0}, ubx={"tk": 2.0}, keep=(F,))

    def _guess_events(self, x_of_t) -> np.ndarray:
        """Event times [wingbeats] of a guessed cycle: the zeros of its dphi, one per event.

        Two events take the times of phi's minimum and maximum (robust to a wiggle of dphi
        near a reversal); otherwise the first zeros, or an even spread when too few.
        """
        E = len(self.events)
        tg = np.linspace(0.0, 1.0, 4001)
        xs = x_of_t(tg)
        if E == 2:
            return np.sort(tg[[int(np.argmin(xs[0])), int(np.argmax(xs[0]))]])
        v = xs[DPHI]
        idx = np.where(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]
        zeros = tg[idx] - v[idx] * (tg[idx + 1] - tg[idx]) / (v[idx + 1] - v[idx])
        if zeros.size >= E:
            return zeros[:E]
        return (zeros[0] if zeros.size else 0.0) + np.arange(E) / E


def scale_time(ode: ca.Function) -> ca.Function:
    """The DAE-signature ``ode`` on tau in [0, 1] of an interval [t_s, t_s + h].

    ``p -> [p; t_s; h]``, ``t = t_s + h tau``, and the rates and quadratures times ``h``
    (wingbeats), so one integrator over [0, 1] serves intervals of free start and length.
    """
    tau = ca.MX.sym("tau")
    x = ca.MX.sym("x", ode.size1_in("x"))
    z = ca.MX.sym("z", ode.size1_in("z"))
    p = ca.MX.sym("p", ode.size1_in("p"))
    u = ca.MX.sym("u", ode.size1_in("u"))
    ts, h = ca.MX.sym("t_s"), ca.MX.sym("h")
    out = ode(t=ts + h * tau, x=x, z=z, p=p, u=u)
    return ca.Function(f"{ode.name()}_scaled", [tau, x, z, ca.vertcat(p, ts, h), u],
                       [h * out["ode"], out["alg"], h * out["quad"], out["zero"]], ca.dyn_in(), ca.dyn_out())


class VariationalInterval(ca.Callback):
    """One shooting interval ``(x0, p) -> (xf, qf)`` whose Jacobian is one forward CVODES sweep
    of the variational equations (:func:`ocp.periodic.floquet.variational_ode` with the parameters
    and quadratures), not CasADi's sensitivity machinery.

    The value is the plain CVODES integrator's. A Python callback: the NLP that embeds it must
    keep it alive (``Discretized.keep``). A KeyboardInterrupt raised while it evaluates is
    counted (:func:`ocp.interrupt.note_interrupt`) before CasADi turns it into an error of
    the solve, so the caller's :class:`ocp.interrupt.reraise_interrupt` raises it again.
    """

    def __init__(self, name: str, dae: ca.Function, tf: float, opts: dict):
        ca.Callback.__init__(self)
        self.n, self.n_p, self.n_q = dae.size1_in("x"), dae.size1_in("p"), dae.size1_out("quad")
        self._plain = ca.integrator(f"{name}_value", "cvodes", dae, 0.0, tf, opts)
        self._sens = ca.integrator(f"{name}_sensitivity", "cvodes",
                                   variational_ode(dae, parameters=True, quadratures=True), 0.0, tf, opts)
        self._jac = None
        self.construct(name, {})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 2

    def get_name_in(self, i):
        return ("x0", "p")[i]

    def get_name_out(self, i):
        return ("xf", "qf")[i]

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense((self.n, self.n_p)[i], 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense((self.n, self.n_q)[i], 1)

    def eval(self, arg):
        try:
            return self.evaluate(arg)
        except KeyboardInterrupt:
            note_interrupt()  # CasADi makes it a RuntimeError, or a failed Ipopt evaluation
            raise

    def evaluate(self, arg):
        """``[xf, qf]`` of the interval from ``arg = [x0, p]`` (what :meth:`eval` returns)."""
        out = self._plain(x0=arg[0], p=arg[1])
        return [out["xf"], out["qf"]]

    def has_jacobian(self, *args):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        n, n_p, n_q = self.n, self.n_p, self.n_q
        x0, p = ca.MX.sym("x0", n), ca.MX.sym("p", n_p)
        xf_, qf_ = ca.MX.sym("xf", n), ca.MX.sym("qf", n_q)  # the nominal outputs (unused)
        aug = ca.vertcat(x0, ca.vec(ca.DM.eye(n)), ca.DM.zeros(n * n_p))
        out = self._sens(x0=aug, p=p)
        xf, qf = out["xf"], out["qf"]
        phi = ca.reshape(xf[n:n + n * n], n, n)
        S = ca.reshape(xf[n + n * n:], n, n_p)
        qx = ca.reshape(qf[n_q:n_q + n_q * n], n_q, n)
        qp = ca.reshape(qf[n_q + n_q * n:], n_q, n_p)
        self._jac = ca.Function(name, [x0, p, xf_, qf_], [phi, S, qx, qp], inames, onames, opts)
        return self._jac
