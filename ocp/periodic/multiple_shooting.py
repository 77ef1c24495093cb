"""Shooting transcription of the periodic wingbeat: single (1 interval) or multiple shooting.

Each of ``n_intervals`` equal intervals is integrated by CVODES from its node ``X[:, k]``
(6 x n_intervals); the end state must match the next node and the last one ``X[:, 0]``
(periodicity). Cycle integrals are CVODES quadratures. The NLP is MX (an integrator is not
SX-expandable) and its derivatives come from CVODES sensitivities, so the exact Hessian is
expensive: limited-memory is the default here. For comparison with collocation, not speed.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.periodic.base import Discretized, Transcription
from ocp.periodic.floquet import shift_time
from ocp.packing import NamedVector


DERIVATIVES = {"adjoint": 1.0, "forward": 0.0, "auto": None}
"""``MultipleShooting.derivatives`` -> CasADi ``ad_weight`` of the interval integrator (None: CasADi's default)."""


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
    derivatives : {"adjoint", "forward", "auto"}
        How CVODES differentiates an interval for Ipopt's constraint Jacobian (CasADi's
        ``ad_weight`` of the interval integrator: 1, 0, or CasADi's own choice). Default
        "adjoint": the Jacobian of the 9 outputs (end state, 3 quadratures) is 9 backward
        sweeps, against 10 forward sensitivity directions (6 states, free stiffnesses and
        the other parameters) that CasADi's choice ("auto" = "forward" here) integrates.
        Measured on the refinement of the category-B optimum at C_in = 21 (3 trust-region
        shooting solves, 2 shared cores): Jacobian time 33.1 s -> 10.9 s, the solves 35.7 s
        -> 13.5 s, the same optimum to 1e-10; ``tests/ocp/test_multiple_shooting.py`` checks
        both modes against finite differences.
    """

    n_intervals: int = 4
    rtol: float = 1e-10
    atol: float = 1e-10
    hessian: str = "limited-memory"
    n_sub: int = 200
    derivatives: str = "adjoint"

    sym_type = ca.MX

    def __post_init__(self):
        for name in ("n_intervals", "n_sub"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"MultipleShooting.{name} must be a positive integer, got {v!r}")
        if self.hessian not in ("exact", "limited-memory"):
            raise ValueError(f"MultipleShooting.hessian must be 'exact' or 'limited-memory', got {self.hessian!r}")
        if self.derivatives not in DERIVATIVES:
            raise ValueError(f"MultipleShooting.derivatives must be one of {tuple(DERIVATIVES)}, "
                             f"got {self.derivatives!r}")

    def describe(self) -> dict:
        return dict(method="multiple_shooting" if self.n_intervals > 1 else "single_shooting",
                    n_intervals=int(self.n_intervals), rtol=self.rtol)

    def declare(self, w: NamedVector, n_x: int) -> None:
        w.add("X", (n_x, self.n_intervals))

    def discretize(self, model, blocks: dict, p) -> Discretized:
        M = self.n_intervals
        h = 1.0 / M
        shifted = shift_time(model.ode)
        # SUNDIALS' own warnings would print for every wild Ipopt iterate; failures reach Ipopt
        opts = dict(abstol=self.atol, reltol=self.rtol, max_num_steps=100000, disable_internal_warnings=True)
        weight = DERIVATIVES[self.derivatives]
        F = ca.integrator("shoot_interval", "cvodes", shifted, 0.0, h,
                          opts if weight is None else dict(opts, ad_weight=weight))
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
                           lbx={}, ubx={})
