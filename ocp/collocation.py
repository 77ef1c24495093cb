"""Direct collocation of one periodic wingbeat (Radau IIA or Gauss-Legendre points).

The wingbeat [0, 1] is cut into ``n_intervals`` equal intervals; on each the state is the
Lagrange polynomial through its start ``X[:, k]`` and ``degree`` collocation states
``Xc_k`` (6 x degree), where the ODE must hold. Continuity closes each interval on the next
start and the last one on ``X[:, 0]``: that is the periodicity x(0) = x(1). Cycle integrals
use the collocation quadrature weights (exact for polynomials of degree 2d-2 (Radau) or
2d-1 (Legendre)). Everything is SX: the rhs is small and SX makes the exact Hessian cheap.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .packing import NamedVector

SCHEMES = ("radau", "legendre")


@dataclass
class Discretized:
    """What a transcription hands the periodic problem (all CasADi expressions of ``w``).

    Attributes
    ----------
    constraints : list of (name, expr, lb, ub)
        Dynamics, continuity and periodicity (equalities).
    integrals : SX/MX (n_quad,)
        Integral over one wingbeat of the model's quad (lift [N], power [W], aero_power [W]).
    x0 : (6,)
        State at t = 0.
    points : (6, M)
        States at every point where the transcription has them (for pointwise bounds).
    point_times : ndarray (M,)
        Their times [wingbeats].
    state_blocks : tuple of str
        Names of ``w`` blocks whose rows are the 6 states (simple bounds go on these).
    """

    constraints: list
    integrals: object
    x0: object
    points: object
    point_times: np.ndarray
    state_blocks: tuple


@dataclass(frozen=True)
class Collocation:
    """Direct collocation transcription.

    Attributes
    ----------
    n_intervals : int
        Equal intervals over the wingbeat.
    degree : int
        Collocation points per interval (polynomial degree).
    scheme : {"radau", "legendre"}
        Radau IIA (stiffly accurate, end point collocated) or Gauss-Legendre
        (superconvergent at mesh points: order 2d).
    """

    n_intervals: int = 20
    degree: int = 4
    scheme: str = "radau"
    sym_type: object = field(default=ca.SX, repr=False, compare=False)

    def __post_init__(self):
        for name in ("n_intervals", "degree"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"Collocation.{name} must be a positive integer, got {v!r}")
        if self.scheme not in SCHEMES:
            raise ValueError(f"Collocation.scheme must be one of {SCHEMES}, got {self.scheme!r}")

    # --- coefficients -------------------------------------------------------------------
    @property
    def tau(self) -> np.ndarray:
        """[0, tau_1, ..., tau_d] on the unit interval."""
        return np.array([0.0] + list(ca.collocation_points(self.degree, self.scheme)))

    def coefficients(self):
        """``C`` (d+1, d+1): C[r, j] = L_r'(tau_j); ``D`` (d+1,): L_r(1); ``B`` (d+1,): int_0^1 L_r."""
        tau = self.tau
        d = self.degree
        C = np.zeros((d + 1, d + 1))
        D = np.zeros(d + 1)
        B = np.zeros(d + 1)
        for r in range(d + 1):
            poly = np.poly1d([1.0])
            for s in range(d + 1):
                if s != r:
                    poly *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            D[r] = poly(1.0)
            dpoly = np.polyder(poly)
            C[r, :] = [dpoly(tj) for tj in tau]
            B[r] = np.polyint(poly)(1.0)
        return C, D, B

    @property
    def h(self) -> float:
        return 1.0 / self.n_intervals

    def describe(self) -> dict:
        return dict(method="collocation", n_intervals=int(self.n_intervals), degree=int(self.degree),
                    scheme=self.scheme)

    # --- transcription ------------------------------------------------------------------
    def declare(self, w: NamedVector, n_x: int) -> None:
        w.add("X", (n_x, self.n_intervals))
        w.add("Xc", (n_x, self.n_intervals * self.degree))

    def discretize(self, model, blocks: dict, p) -> Discretized:
        """Collocation equations, scaled to rate units (divided by h)."""
        N, d, h = self.n_intervals, self.degree, self.h
        C, D, B = self.coefficients()
        tau = self.tau
        X, Xc = blocks["X"], blocks["Xc"]
        cons = []
        integral = 0
        t_pts = []
        for k in range(N):
            Z = [X[:, k]] + [Xc[:, k * d + j] for j in range(d)]
            for j in range(1, d + 1):
                tkj = (k + tau[j]) * h
                out = model.ode(t=tkj, x=Z[j], p=p)
                dZ = sum(C[r, j] * Z[r] for r in range(d + 1)) / h
                cons.append((f"collocation[{k},{j}]", out["ode"] - dZ, 0.0, 0.0))
                integral = integral + h * B[j] * out["quad"]
                t_pts.append(tkj)
            x_end = sum(D[r] * Z[r] for r in range(d + 1))
            nxt = X[:, (k + 1) % N]  # the last interval closes on X[:, 0]: periodicity
            cons.append((f"continuity[{k}]" if k < N - 1 else "periodicity", x_end - nxt, 0.0, 0.0))
        points = ca.horzcat(X, Xc)
        times = np.concatenate([np.arange(N) * h, np.array(t_pts)])
        return Discretized(constraints=cons, integrals=integral, x0=X[:, 0], points=points,
                           point_times=times, state_blocks=("X", "Xc"))

    def guess(self, x_of_t) -> dict:
        """State blocks sampled from ``x_of_t(t) -> (6, len(t))``, t in [0, 1)."""
        N, d, h = self.n_intervals, self.degree, self.h
        tau = self.tau
        tX = np.arange(N) * h
        tc = np.array([(k + tau[j]) * h for k in range(N) for j in range(1, d + 1)])
        return {"X": x_of_t(tX), "Xc": x_of_t(tc)}

    def trajectory(self, values: dict, t) -> np.ndarray:
        """The collocation polynomials evaluated at times ``t`` [wingbeats] (taken mod 1)."""
        N, d, h = self.n_intervals, self.degree, self.h
        tau = self.tau
        X, Xc = np.atleast_2d(values["X"]), np.atleast_2d(values["Xc"])
        t = np.mod(np.asarray(t, dtype=float), 1.0)
        out = np.zeros((X.shape[0], t.size))
        for i, ti in enumerate(t):
            k = min(int(ti / h), N - 1)
            s = ti / h - k
            Z = np.column_stack([X[:, k]] + [Xc[:, k * d + j] for j in range(d)])
            lag = np.ones(d + 1)
            for r in range(d + 1):
                for q in range(d + 1):
                    if q != r:
                        lag[r] *= (s - tau[q]) / (tau[r] - tau[q])
            out[:, i] = Z @ lag
        return out
