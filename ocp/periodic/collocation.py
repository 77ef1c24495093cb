"""Direct collocation of one periodic wingbeat (Radau IIA or Gauss-Legendre points).

The wingbeat is cut into ``n_intervals`` intervals; on each the state is the Lagrange
polynomial through its start ``X[:, k]`` and ``degree`` collocation states ``Xc_k``
(6 x degree), where the ODE must hold. Continuity closes each interval on the next start
and the last one on ``X[:, 0]``: that is the periodicity x(t0) = x(t0 + 1). Cycle integrals
use the collocation quadrature weights. Everything is SX (the rhs is small; SX makes the
exact Hessian cheap).

Why the mesh follows events: the quasi-steady lift changes side with the sign of the chord-
normal velocity ``u_x = -omega_z`` (the Dickinson fits do not vanish at alpha = 0), so the
rhs has a (smoothed) jump at each stroke reversal of the wing. A polynomial across it
converges at first order only. With ``events=("omega_z", "omega_z")`` (default) two mesh nodes
sit on reversals, pinned by ``omega_z(X_node) = 0`` with the interval times ``tk``, ``hk`` as
local decision variables, and the intervals between them are equal sub-meshes: each polynomial then sees a smooth rhs. The cycle then
starts at ``tk[0]`` (the ODE is 1-periodic in t, so any start is the same orbit).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.packing import NamedVector
from ocp.periodic.base import Discretized, Transcription

SCHEMES = ("radau", "legendre")
EVENT_COMPONENTS = {"omega_x": 0, "omega_y": 1, "omega_z": 2}
MIN_SEGMENT = 0.05
"""Smallest allowed time between two aligned events [wingbeats]."""


@dataclass(frozen=True)
class Collocation(Transcription):
    """Direct collocation transcription.

    Attributes
    ----------
    n_intervals : int
        Intervals over the wingbeat (split evenly between events when aligned).
    degree : int
        Collocation points per interval (polynomial degree).
    scheme : {"radau", "legendre"}
        Radau IIA (end point collocated) or Gauss-Legendre (order 2d at mesh points).
    events : tuple of {"omega_x", "omega_y", "omega_z"}
        Cyclic sequence of zero crossings of wing-frame angular velocity components that
        carry mesh nodes (default: the two stroke reversals, ``omega_z = 0``, where the rhs
        jumps; add "omega_y" for the C1 kinks of the rotational damping). ``()``: a uniform
        mesh from t = 0.
    """

    n_intervals: int = 40
    degree: int = 4
    scheme: str = "radau"
    events: tuple = ("omega_z", "omega_z")
    n_graded: int = 0
    grading: float = 4.0
    graph: str = "sx"

    @property
    def sym_type(self):
        return ca.SX if self.graph == "sx" else ca.MX

    def __post_init__(self):
        for name in ("n_intervals", "degree"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"Collocation.{name} must be a positive integer, got {v!r}")
        if self.graph not in ("sx", "map"):
            raise ValueError(f"Collocation.graph must be 'sx' or 'map', got {self.graph!r}")
        if self.scheme not in SCHEMES:
            raise ValueError(f"Collocation.scheme must be one of {SCHEMES}, got {self.scheme!r}")
        object.__setattr__(self, "events", tuple(self.events or ()))
        bad = [e for e in self.events if e not in EVENT_COMPONENTS]
        if bad:
            raise ValueError(f"Collocation.events must be names among {tuple(EVENT_COMPONENTS)}, got {bad}")
        if not (isinstance(self.n_graded, (int, np.integer)) and self.n_graded >= 0):
            raise ValueError(f"Collocation.n_graded must be an integer >= 0, got {self.n_graded!r}")
        if not self.grading > 1:
            raise ValueError(f"Collocation.grading must be > 1, got {self.grading!r}")
        if self.n_graded and (not self.events or 2 * self.n_graded >= min(self.segments)):
            raise ValueError("Collocation.n_graded needs events and 2*n_graded < intervals per segment "
                             f"({self.segments}); lower n_graded or raise n_intervals")
        if self.n_intervals < max(1, len(self.events)):
            raise ValueError(f"Collocation.n_intervals ({self.n_intervals}) must be >= the number of events "
                             f"({len(self.events)})")

    @property
    def tau(self) -> np.ndarray:
        """[0, tau_1, ..., tau_d] on the unit interval."""
        return np.array([0.0] + list(ca.collocation_points(self.degree, self.scheme)))

    def coefficients(self):
        """``C`` (d+1, d+1): C[r, j] = L_r'(tau_j); ``D`` (d+1,): L_r(1); ``B`` (d+1,): int_0^1 L_r."""
        tau = self.tau
        d = self.degree
        C, D, B = np.zeros((d + 1, d + 1)), np.zeros(d + 1), np.zeros(d + 1)
        for r in range(d + 1):
            poly = np.poly1d([1.0])
            for s in range(d + 1):
                if s != r:
                    poly *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
            D[r] = poly(1.0)
            C[r, :] = [np.polyder(poly)(tj) for tj in tau]
            B[r] = np.polyint(poly)(1.0)
        return C, D, B

    @property
    def segments(self) -> list[int]:
        """Intervals in each segment between events (one segment when not aligned)."""
        E = max(1, len(self.events))
        base, extra = divmod(self.n_intervals, E)
        return [base + (1 if e < extra else 0) for e in range(E)]

    def profile(self, n: int) -> np.ndarray:
        """Relative widths (sum 1) of the ``n`` intervals of one segment."""
        w = np.ones(n)
        g = self.n_graded
        if g:
            ramp = self.grading ** -np.arange(g, 0, -1.0)
            w[:g], w[n - g:] = ramp, ramp[::-1]
        return w / w.sum()

    def describe(self) -> dict:
        return dict(method="collocation", n_intervals=int(self.n_intervals), degree=int(self.degree),
                    scheme=self.scheme, events="+".join(self.events) or "uniform",
                    n_graded=int(self.n_graded), grading=float(self.grading), graph=self.graph)

    # --- transcription ------------------------------------------------------------------
    def declare(self, w: NamedVector, n_x: int) -> None:
        w.add("X", (n_x, self.n_intervals))
        w.add("Xc", (n_x, self.n_intervals * self.degree))
        if self.events:
            # local interval times keep every collocation equation local (sparse Hessian)
            w.add("tk", self.n_intervals)
            w.add("hk", self.n_intervals)

    def _node_times(self, T):
        """Start time and length of every interval from the event times (numeric or symbolic)."""
        segs = self.segments
        E = len(segs)
        starts, lengths = [], []
        for e in range(E):
            a = T[e]
            b = T[e + 1] if e + 1 < E else T[0] + 1.0
            prof = self.profile(segs[e])
            edges = np.concatenate([[0.0], np.cumsum(prof)])
            for i in range(segs[e]):
                starts.append(a + edges[i] * (b - a))
                lengths.append(prof[i] * (b - a))
        return starts, lengths

    def _seg_index(self):
        """Segment of every interval, and the first interval of every segment."""
        segs = self.segments
        seg = np.repeat(np.arange(len(segs)), segs)
        first = np.cumsum([0] + segs[:-1])
        return seg, first

    def discretize(self, model, blocks: dict, p) -> Discretized:
        N = self.n_intervals
        C, D, B = self.coefficients()
        tau = self.tau
        X, Xc = blocks["X"], blocks["Xc"]
        h_nom = 1.0 / N
        if self.events:
            tk, hk = blocks["tk"], blocks["hk"]
            starts, lengths = [tk[k] for k in range(N)], [hk[k] for k in range(N)]
        else:
            starts, lengths = [k * h_nom for k in range(N)], [h_nom] * N
        if self.graph == "map":
            cons, integral = self._mapped(model, X, Xc, starts, lengths, p, C, D, B, tau, h_nom)
        else:
            cons, integral = self._inlined(model, X, Xc, starts, lengths, p, C, D, B, tau, h_nom)
        lbx, ubx = {}, {}
        if self.events:
            seg, first = self._seg_index()
            rel = np.concatenate([self.profile(n) for n in self.segments])
            for k in range(N):
                nxt = tk[k + 1] if k + 1 < N else tk[0] + 1.0
                cons.append((f"time[{k}]", nxt - tk[k] - hk[k], 0.0, 0.0))
                if k + 1 < N and seg[k + 1] == seg[k]:
                    # fixed width ratios inside a segment
                    cons.append((f"mesh[{k}]", (hk[k + 1] * rel[k] - hk[k] * rel[k + 1]) / rel[k], 0.0, 0.0))
            for e, comp in enumerate(self.events):
                k = int(first[e])
                om = model.outputs(x=X[:, k], t=tk[k], p=p)["omega"]
                cons.append((f"event[{e}]", om[EVENT_COMPONENTS[comp]] / model.morphology.f, 0.0, 0.0))
            lbx["tk"], ubx["tk"] = -1.0, 2.0
            lbx["hk"], ubx["hk"] = MIN_SEGMENT * rel, 1.0  # no segment shorter than MIN_SEGMENT

        coll = self

        def guess(x_of_t, pv):
            vals = {}
            if coll.events:
                st, ln = coll._node_times(coll._guess_events(model, x_of_t, pv))
                vals["tk"], vals["hk"] = np.array(st), np.array(ln)
            else:
                st, ln = coll._node_times([0.0])
            st, ln = np.array(st), np.array(ln)
            vals["X"] = x_of_t(st)
            vals["Xc"] = x_of_t((st[:, None] + tau[None, 1:] * ln[:, None]).ravel())
            return vals

        def start(values):
            return float(np.atleast_1d(values["tk"])[0]) if coll.events else 0.0

        def trajectory(values, t):
            return coll._evaluate(values, t)

        return Discretized(constraints=cons, integrals=integral, x0=X[:, 0],
                           t0=starts[0], points=ca.horzcat(X, Xc), state_blocks=("X", "Xc"),
                           guess=guess, trajectory=trajectory, start=start, lbx=lbx, ubx=ubx)

    def _mapped(self, model, X, Xc, starts, lengths, p, C, D, B, tau, h_nom):
        N, d = self.n_intervals, self.degree
        nx = X.shape[0]
        xk = ca.SX.sym("xk", nx)
        zc = ca.SX.sym("zc", nx * d)
        tk, h = ca.SX.sym("tk"), ca.SX.sym("h")
        ps = ca.SX.sym("p", p.shape[0])
        Z = [xk] + [zc[j * nx:(j + 1) * nx] for j in range(d)]
        defects, q = [], 0
        for j in range(1, d + 1):
            out = model.ode(t=tk + tau[j] * h, x=Z[j], p=ps)
            dZ = sum(C[r, j] * Z[r] for r in range(d + 1))
            defects.append((h * out["ode"] - dZ) / h_nom)
            q = q + h * B[j] * out["quad"]
        x_end = sum(D[r] * Z[r] for r in range(d + 1))
        F = ca.Function("interval", [xk, zc, tk, h, ps], [ca.vertcat(*defects), x_end, q])
        T = ca.horzcat(*starts) if isinstance(starts[0], ca.MX) else ca.DM(starts).T
        H = ca.horzcat(*lengths) if isinstance(lengths[0], ca.MX) else ca.DM(lengths).T
        dfc, ends, qs = F.map(N, "serial")(X, ca.reshape(Xc, nx * d, N), T, H, p)
        cons = [("collocation", dfc, 0.0, 0.0)]
        if N > 1:
            cons.append(("continuity", ends[:, :N - 1] - X[:, 1:], 0.0, 0.0))
        cons.append(("periodicity", ends[:, N - 1] - X[:, 0], 0.0, 0.0))
        return cons, ca.sum2(qs)

    def _inlined(self, model, X, Xc, starts, lengths, p, C, D, B, tau, h_nom):
        N, d = self.n_intervals, self.degree
        cons, integral = [], 0
        for k in range(N):
            t_k, h = starts[k], lengths[k]
            Z = [X[:, k]] + [Xc[:, k * d + j] for j in range(d)]
            for j in range(1, d + 1):
                out = model.ode(t=t_k + tau[j] * h, x=Z[j], p=p)
                # h f - sum C Z = 0, divided by the nominal h to be in rate units
                dZ = sum(C[r, j] * Z[r] for r in range(d + 1))
                cons.append((f"collocation[{k},{j}]", (h * out["ode"] - dZ) / h_nom, 0.0, 0.0))
                integral = integral + h * B[j] * out["quad"]
            x_end = sum(D[r] * Z[r] for r in range(d + 1))
            cons.append((f"continuity[{k}]" if k < N - 1 else "periodicity", x_end - X[:, (k + 1) % N], 0.0, 0.0))
        return cons, integral

    def _guess_events(self, model, x_of_t, pv) -> np.ndarray:
        """Event times of a guessed cycle: its zero crossings matched to ``events`` cyclically.

        Falls back to an even spread from the first crossing when the pattern is not found.
        """
        E = len(self.events)
        tg = np.linspace(0.0, 1.0, 2001)
        om = np.array(model.outputs.map(tg.size)(x_of_t(tg), tg[None, :], np.asarray(pv, float))[7])
        found = []
        for comp in set(self.events):
            v = om[EVENT_COMPONENTS[comp]]
            idx = np.where(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]
            for i in idx:
                found.append((tg[i] - v[i] * (tg[i + 1] - tg[i]) / (v[i + 1] - v[i]), comp))
        found.sort()
        if len(found) == E:
            names = [c for _, c in found]
            for r in range(E):
                if tuple(names[r:] + names[:r]) == self.events:
                    times = [t for t, _ in found]
                    times = times[r:] + [t + 1.0 for t in times[:r]]
                    return np.array(times)
        first = [t for t, c in found if c == self.events[0]]
        return (first[0] if first else 0.0) + np.arange(E) / E

    def _evaluate(self, values, t) -> np.ndarray:
        N, d = self.n_intervals, self.degree
        tau = self.tau
        X = np.asarray(values["X"], dtype=float).reshape(-1, N, order="F")
        Xc = np.asarray(values["Xc"], dtype=float).reshape(X.shape[0], N * d, order="F")
        if self.events:
            st, ln = np.atleast_1d(values["tk"]).astype(float), np.atleast_1d(values["hk"]).astype(float)
        else:
            st, ln = (np.array(v, dtype=float) for v in self._node_times([0.0]))
        t0 = st[0]
        t = t0 + np.mod(np.asarray(t, dtype=float) - t0, 1.0)
        out = np.zeros((X.shape[0], t.size))
        for i, ti in enumerate(t):
            k = int(np.clip(np.searchsorted(st, ti, side="right") - 1, 0, N - 1))
            s = (ti - st[k]) / ln[k]
            Z = np.column_stack([X[:, k]] + [Xc[:, k * d + j] for j in range(d)])
            lag = np.ones(d + 1)
            for r in range(d + 1):
                for q in range(d + 1):
                    if q != r:
                        lag[r] *= (s - tau[q]) / (tau[r] - tau[q])
            out[:, i] = Z @ lag
        return out
