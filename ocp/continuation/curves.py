"""Two-parameter continuation of a bifurcation of periodic orbits: its curve in a second parameter.

A bifurcation located on a branch in ``p1`` (:mod:`ocp.continuation.follow`) is followed in
``(p1, p2)`` by the pseudo-arclength code of :mod:`ocp.continuation.arclength` on the
augmented system

    F(x0, p1, p2) = x(T; x0, p1, p2) - x0 = 0,    g(x0, p1, p2) = 0,

in ``y = (u, q1, lam)``: ``u`` the continued states of ``x0``, ``q1 = w1 c1`` and ``lam = c2``
with ``c_i`` the parameters' continuation coordinates (the value or its log) and ``w1`` the
first one's weight (the second's is ``ArclengthOptions.parameter_weight``), so that the
weighted norm is ``|du|^2 + (w1 dc1)^2 + (w2 dc2)^2``. One CVODES call gives ``x(T)``, the
monodromy ``M`` and both parameter sensitivities (:func:`ocp.continuation.periodic.augmented_ode`
with two indices): the rows of ``F`` are exact. ``g`` is a function of ``M`` alone:

============== ============================================================================
kind           ``g``
============== ============================================================================
fold           ``s`` of the bordered system ``[M - I, b; c^T, 0] [v; s] = [0; 1]``
period_doubling the same with ``M + I``
branch_point   the same with ``D + I``, ``D`` the half-period map's Jacobian (below)
torus          ``mu_a mu_b - 1``: the product of the critical pair minus one
============== ============================================================================

Why these are regular (a simple zero with a nonzero gradient where the bifurcation is
nondegenerate): with ``b``, ``c`` the left and right singular vectors of ``A = M -+ I`` for its
smallest singular value (refreshed at every accepted point), the bordered matrix is
nonsingular near a simple eigenvalue +-1 and ``s = -det(A) / det[A, b; c^T, 0]``, whose
derivative ``ds = -w^T dA v`` (``v``, ``w`` the bordered null vectors) is the derivative of the
critical multiplier up to a nonzero factor: nonzero where it crosses transversally. It is
better scaled than ``det(M - I)``, which carries the product of every other ``mu - 1``. For the
torus, ``mu_a mu_b`` is the determinant of ``M`` restricted to the pair's invariant subspace: a
symmetric function of the pair, so smooth wherever the pair is separated from the other
multipliers, even where it collides on the real axis (a strong resonance 1:1 or 1:2, where the
individual eigenvalues are not differentiable); on the circle its derivative is
``2 d|mu| / ds``, nonzero at a transversal crossing. Unlike the bialternate product
``det(M (.) M - I)`` it carries no factors of the other pairs (which vanish at neutral saddles
elsewhere in the spectrum). The pair is followed by continuity (the pair nearest the last
accepted point's).

The gradient of ``g`` is by finite differences of the monodromy (forward by default, central on
request, step ``fd_step max(1, |y_j|)``): ``n + 2`` extra period integrations (central: twice
that) at every accepted point. The corrector's Newton uses that gradient frozen at the step's
start point and corrected between iterates by Broyden's rank-one secant update (the rows of
``F`` are exact at every iterate), so a step costs one integration per Newton iteration plus one
gradient; the residual, ``g`` included, is exact, hence so is the point found. Where the
gradient is refreshed ``g`` is divided by its norm (:class:`Reference`), so that the corrector's
tolerance on ``g`` is a distance to the curve whatever the critical multiplier's sensitivity.

A branch point is a bifurcation of codimension one only for an orbit with a symmetry (for a
generic one a real multiplier through +1 is a fold): a half-period symmetry
``f(S x, t + T/2) = S f(x, t)`` (the wing's, ``S = diag(-1, 1, -1, -1, 1, -1)``), whose
symmetric orbits ``x(T/2) = S x(0)`` are fixed points of the half-period map
``H(x0) = S x(T/2; x0)`` with ``M = D^2``, ``D = S Phi(T/2)``. A symmetry-breaking branch point
(pitchfork) is an eigenvalue -1 of ``D`` (the eigenvalue +1 of ``M`` with an antisymmetric
eigenvector): a regular flip of ``H``, while on the full period map the system ``F = 0, g = 0``
is singular there (``F_p`` is orthogonal to the antisymmetric left null vector for every
parameter). So a branch-point curve is continued on ``H`` (``symmetry=S``), and so may a fold
(``D - I``) or a torus (a pair of ``D`` of product 1, its squares ``M``'s pair) of a symmetric
orbit: on ``H`` they stay regular where their curve crosses a pitchfork's, where on the full map
``M - I`` turns singular with the antisymmetric null vector (the wing's first torus curve from
k_d = 109.5 stalled so, its steps shrinking to 5e-5, at (k_d, k_r) = (124.44, 8.318)). A
symmetric orbit's period doubling (``D``'s pair through +-i) is not generic: it stays on the full
map. On ``H`` the 1:2 resonance of ``M`` (``D``'s pair at +-i, ``M`` semisimple at -1) does not
end a curve: the pair's cosine touches -1 without crossing it.

Each run (both ways from the start) stops where the curve leaves the parameter box (the last
point corrected onto the edge), comes back to its start (a closed curve), reaches a degenerate
point (:data:`ocp.continuation.records.ENDING_SPECIALS`), exhausts ``max_points`` or the
corrector fails at the smallest step. Special points are detected between consecutive points
and located by the regula falsi of :func:`ocp.continuation.bifurcations.locate`:

- a fold curve's cusp: the parameter-plane tangent ``p' = (w1 c1', w2 c2')`` is
  ``sigma n`` with ``n`` normal to ``w^T F_p`` (differentiate ``F = 0`` along the curve and
  project on the left null vector ``w``); ``sigma`` changes sign at a cusp, where the curve in
  ``(x, p)`` is smooth but its projection turns back: detected as ``p'_a . p'_b < 0``, located
  as the zero of ``p'_a . p'(s)``;
- a torus curve's strong resonances: the pair's cosine ``(mu_a + mu_b) / (2 sqrt(mu_a mu_b))``
  (``cos`` of its angle, continued by ``> 1`` or ``< -1`` to a real pair) through 1 (1:1, the
  curve ends: a Bogdanov-Takens-like point where it meets a fold curve), -1 (1:2, ends), -1/2
  (1:3) and 0 (1:4), the last two recorded and passed.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ocp.continuation import bifurcations as bif
from ocp.continuation.arclength import (CORRECTOR_LIMIT, Arclength, ArclengthOptions, ArcPoint, CorrectorFailed,
                                        Evaluation)
from ocp.continuation.periodic import augmented_ode, state_ode
from ocp.continuation.records import (CIRCLE_TOL, CURVE_KINDS, ENDING_SPECIALS, Curve, CurveEnd, CurvePoint,
                                      CurveSpecial)
from ocp.interrupt import reraise_interrupt
from ocp.status import Outcome, Status

FD_MODES = ("forward", "central")
RESONANCES = {"resonance_1_1": 1.0, "resonance_1_2": -1.0, "resonance_1_3": -0.5, "resonance_1_4": 0.0}
"""Strong resonance -> the pair's cosine there."""
BROYDEN_MIN_STEP = 1e-5
"""Corrector steps shorter than this (Euclidean, in y) leave the test function's row as it is:
its secant would be the integrator's noise."""
SYMMETRY_TOL = 1e-3
"""A start orbit is taken for symmetric when ``max |S x(T/2) - x0|`` is below this (continued
states' units); the start's corrector, on the half-period map, then makes it symmetric to its
tolerance. (A branch point located on the full period map is accurate only to about the square
root of the corrector's tolerance along the antisymmetric null vector: ~3e-5 on the wing.)"""


@dataclass(frozen=True)
class CurveData:
    """What :meth:`CurveSystem.evaluate` computed besides the residual (``Evaluation.extra``).

    Attributes
    ----------
    monodromy : ndarray (k, k)
        The continued states' block of the monodromy over one period (``D @ D`` on the half map).
    critical_matrix : ndarray (k, k)
        The matrix ``g`` is a function of: ``M``, or ``D`` on the half-period map.
    test : float
        ``g`` there, unscaled (``Reference.scale`` aside).
    reference : Reference
        The reference ``g`` was computed with (bordered vectors, or the torus pair).
    parts : _Parts or None
        The integration itself (its intervals' transition matrices), reused by :meth:`CurveSystem.fresh`.
    """

    monodromy: np.ndarray
    critical_matrix: np.ndarray
    test: float
    reference: Reference
    parts: _Parts | None = None


def _bordered(A, b, c):
    """``(v, s)`` of ``[A, b; c^T, 0] [v; s] = [0; 1]`` and ``(w, s)`` of its transpose."""
    k = A.shape[0]
    B = np.zeros((k + 1, k + 1))
    B[:k, :k], B[:k, k], B[k, :k] = A, b, c
    rhs = np.zeros(k + 1)
    rhs[-1] = 1.0
    vs = np.linalg.solve(B, rhs)
    ws = np.linalg.solve(B.T, rhs)
    return vs[:k], float(vs[k]), ws[:k]


def pick_pair(mu, reference) -> tuple:
    """The pair of multipliers nearest ``reference`` (two complex numbers): a complex-conjugate
    pair or two real ones, ordered as the reference (Im >= 0 first for a conjugate pair)."""
    mu = np.asarray(mu, complex)
    ra, rb = (complex(r) for r in reference)
    best, pair = math.inf, None
    real = np.abs(mu.imag) <= bif.COMPLEX_TOL * np.maximum(1.0, np.abs(mu))
    for i in range(mu.size):
        for j in range(i + 1, mu.size):
            a, b = mu[i], mu[j]
            conjugate = abs(a - np.conj(b)) <= 1e-6 * max(1.0, abs(a)) and not (real[i] and real[j])
            if not (conjugate or (real[i] and real[j])):
                continue
            for x, y in ((a, b), (b, a)):
                d = abs(x - ra) + abs(y - rb)
                if d < best:
                    best, pair = d, (complex(x), complex(y))
    if pair is None:
        raise RuntimeError("no pair of multipliers (complex conjugate or real) to follow")
    return pair


def half_map_pair(d, mu) -> tuple:
    """The pair of the half-period map's eigenvalues ``d`` whose squares are the monodromy's pair
    ``(mu, conj mu)``: the eigenvalue whose square is nearest ``mu`` (either sign of the square
    root, above or below the real axis) and its conjugate."""
    d = np.asarray(d, complex)
    root = complex(d[np.argmin(np.abs(d ** 2 - complex(mu)))])
    return root, complex(np.conj(root))


def pair_cosine(pair) -> float:
    """``(mu_a + mu_b) / (2 sqrt(mu_a mu_b))``: cos of the pair's angle on the circle; > 1 or
    < -1 for a real pair of product > 0; NaN for a product <= 0."""
    a, b = pair
    det = float(np.real(a * b))
    return float(np.real(a + b)) / (2 * math.sqrt(det)) if det > 0 else math.nan


class CurveSystem:
    """``[x(T) - x0; g]`` of a T-periodic forced ODE in two parameters, for :class:`Arclength`.

    Parameters
    ----------
    rhs : casadi.Function
        ``(x[n], t, p[m]) -> xdot[n]``, T-periodic in t.
    p : array (m,)
        The parameter vector (entries ``indices`` replaced by the continued values).
    indices : (int, int)
        The entries of ``p`` continued: the first (where the bifurcation was located) and the second.
    kind : str
        One of :data:`ocp.continuation.records.CURVE_KINDS`.
    period : float
    states, x_fixed
        As :class:`ocp.continuation.periodic.PeriodicOrbitSystem`.
    log : (bool, bool)
        Continue each parameter in its log (needs it > 0).
    weight : float
        ``w1``: ``q1 = w1 c1`` (see the module docstring).
    symmetry : ndarray (n, n), optional
        ``S`` of a half-period symmetry ``f(S x, t + T/2) = S f(x, t)``: the residual is then the
        half-period map's ``S x(T/2) - x0`` and the critical matrix its Jacobian ``D`` (required
        for a branch point; for a fold or torus of a symmetric orbit it keeps the system regular
        where the curve crosses a pitchfork's; refused for a period doubling).
    rtol, atol, max_num_steps
        CVODES.
    names : (str, str)
    fd : {"forward", "central"}
        Finite differences of the monodromy for the gradient of ``g``.
    fd_step : float
        Relative step of those differences.
    intervals : int
        Shooting intervals (as :class:`ocp.continuation.periodic.PeriodicOrbitSystem`'s): the
        unknowns ``u`` are then the continued states of every node, the critical matrix the
        product of the intervals' transition matrices.
    """

    def __init__(self, rhs: ca.Function, p, indices, kind: str, period: float = 1.0, *, states=None, x_fixed=None,
                 log=(False, False), weight: float = 1.0, symmetry=None, rtol: float = 1e-10, atol: float = 1e-10,
                 max_num_steps: int = 100000, names=("p1", "p2"), fd: str = "forward", fd_step: float = 1e-6,
                 intervals: int = 1, broyden: bool = True):
        if not (isinstance(intervals, (int, np.integer)) and intervals >= 1):
            raise ValueError(f"intervals must be a positive integer, got {intervals!r}")
        self.intervals = int(intervals)
        if kind not in CURVE_KINDS:
            raise ValueError(f"kind must be one of {CURVE_KINDS}, got {kind!r}")
        if kind == "branch_point" and symmetry is None:
            raise ValueError("a branch-point curve needs the half-period symmetry S (symmetry=): without one a real "
                             "multiplier through +1 is a fold")
        if kind == "period_doubling" and symmetry is not None:
            raise ValueError("a period doubling is continued on the full period map: a symmetric orbit's multiplier "
                             "-1 is a pair +-i of the half-period map's, not a generic crossing")
        if fd not in FD_MODES:
            raise ValueError(f"fd must be one of {FD_MODES}, got {fd!r}")
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period must be positive and finite, got {period!r}")
        if not (math.isfinite(weight) and weight > 0) or not (math.isfinite(fd_step) and fd_step > 0):
            raise ValueError(f"weight and fd_step must be positive, got {weight!r}, {fd_step!r}")
        self.n, self.m = rhs.size1_in(0), rhs.size1_in(2)
        self.p = np.asarray(p, dtype=float).ravel().copy()
        if self.p.size != self.m:
            raise ValueError(f"p must have {self.m} entries (the rhs's third input), got {self.p.size}")
        self.indices = tuple(int(i) for i in indices)
        if len(self.indices) != 2 or self.indices[0] == self.indices[1] or not all(
                0 <= i < self.m for i in self.indices):
            raise ValueError(f"indices must be two distinct entries of p (0..{self.m - 1}), got {indices!r}")
        self.kind, self.period = kind, float(period)
        self.states = np.arange(self.n) if states is None else np.asarray(sorted(states), dtype=int)
        if self.states.size == 0 or self.states.min() < 0 or self.states.max() >= self.n:
            raise ValueError(f"states must be distinct indices in 0..{self.n - 1}, got {states!r}")
        self.x_fixed = np.zeros(self.n) if x_fixed is None else np.asarray(x_fixed, float).ravel().copy()
        self.log = tuple(bool(v) for v in log)
        self.weight = float(weight)
        self.names = tuple(names)
        self.fd, self.fd_step = fd, float(fd_step)
        self.symmetry = None if symmetry is None else np.asarray(symmetry, float)
        if self.symmetry is not None:
            S, k = self.symmetry, self.states
            fixed = np.setdiff1d(np.arange(self.n), k)
            if S.shape != (self.n, self.n) or (fixed.size and np.any(S[np.ix_(k, fixed)] != 0)) or (
                    fixed.size and np.any(S[np.ix_(fixed, k)] != 0)):
                raise ValueError("symmetry must be (n, n) and map the continued states onto themselves")
        span = self.period / 2 if self.symmetry is not None else self.period
        opts = dict(abstol=atol, reltol=rtol, max_num_steps=max_num_steps)
        t = np.linspace(0.0, span, self.intervals + 1)
        aug = augmented_ode(rhs, self.indices)
        self._segments = [ca.integrator(f"curve_orbit_{j}", "cvodes", aug, t[j], t[j + 1], opts)
                          for j in range(self.intervals)]
        self._flow = ca.integrator("curve_flow", "cvodes", state_ode(rhs), 0.0, span, opts)
        self._node_flows = [ca.integrator(f"curve_node_{j}", "cvodes", state_ode(rhs), t[j], t[j + 1], opts)
                            for j in range(self.intervals - 1)]
        self.evaluations = 0
        self.broyden = bool(broyden)
        self._frozen = None  # (reference, gradient) of the step's start point: see evaluate
        self._last = None    # (y, g) of the corrector's last iterate: see evaluate

    # --- coordinates ------------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Size of ``y = (u, q1, lam)``."""
        return self.intervals * self.states.size + 2

    def value(self, i: int, c: float) -> float:
        """Parameter ``i``'s value at its coordinate ``c`` (RuntimeError where exp overflows)."""
        try:
            return math.exp(c) if self.log[i] else float(c)
        except OverflowError:
            raise RuntimeError(f"{self.names[i]} = exp({c:g}) overflows") from None

    def coordinate(self, i: int, value: float) -> float:
        if self.log[i]:
            if not value > 0:
                raise ValueError(f"{self.names[i]} is continued in log and must be > 0, got {value!r}")
            return math.log(value)
        return float(value)

    def split(self, y):
        """``(u, c1, c2)`` of ``y``."""
        y = np.asarray(y, float)
        return y[:-2], float(y[-2]) / self.weight, float(y[-1])

    def point(self, x0, values) -> np.ndarray:
        """``y`` of a full state and the two parameters' values (with multiple shooting the other
        nodes integrated from ``x0``; RuntimeError when CVODES fails)."""
        x = np.asarray(x0, float).ravel()
        tail = [self.weight * self.coordinate(0, values[0]), self.coordinate(1, values[1])]
        nodes = [x[self.states]]
        if self.intervals > 1:
            p = self.params(np.concatenate([np.zeros(self.intervals * self.states.size), tail]))
            with reraise_interrupt():
                for flow in self._node_flows:
                    x = self.full_state(np.array(flow(x0=x, p=p)["xf"]).ravel()[self.states])
                    nodes.append(x[self.states])
        return np.concatenate(nodes + [tail])

    def values(self, y) -> tuple:
        _, c1, c2 = self.split(y)
        return self.value(0, c1), self.value(1, c2)

    def params(self, y) -> np.ndarray:
        """The full parameter vector at ``y``."""
        p = self.p.copy()
        p[list(self.indices)] = self.values(y)
        return p

    def full_state(self, u) -> np.ndarray:
        """The full state of the first node of ``u`` (or of a single node's continued states)."""
        x = self.x_fixed.copy()
        x[self.states] = np.asarray(u, float).ravel()[:self.states.size]
        return x

    # --- integration ------------------------------------------------------------------------
    def _segment(self, j: int, xj, p):
        """``(x_end, Phi, s)`` of interval ``j`` from the full state ``xj`` (one CVODES call; the last
        interval of the half-period map mapped by ``S``)."""
        n = self.n
        z0 = np.concatenate([xj, np.eye(n).ravel(order="F"), np.zeros(2 * n)])
        self.evaluations += 1.0 / self.intervals
        with reraise_interrupt():
            zf = np.array(self._segments[j](x0=z0, p=p)["xf"]).ravel()
        if not np.all(np.isfinite(zf)):
            raise RuntimeError("the period integration is not finite")
        xe, Phi, s = zf[:n], zf[n:n + n * n].reshape(n, n, order="F"), zf[n + n * n:].reshape(n, 2, order="F")
        if self.symmetry is not None and j == self.intervals - 1:
            xe, Phi, s = self.symmetry @ xe, self.symmetry @ Phi, self.symmetry @ s
        return xe, Phi, s

    def _critical(self, phis) -> tuple:
        """``(C, M)`` of the intervals' transition matrices: the product's continued block, and the
        monodromy (``C @ C`` on the half-period map)."""
        P = np.eye(self.n)
        for Phi in phis:
            P = Phi @ P
        k = self.states
        C = P[np.ix_(k, k)]
        return C, (C @ C if self.symmetry is not None else C)

    def _integrate(self, y) -> "_Parts":
        """Every interval at ``y`` (one CVODES call each; RuntimeError when one fails)."""
        u, c1, c2 = self.split(y)
        X = u.reshape(self.intervals, self.states.size)
        p = self.params(y)
        k, K, m = self.states, self.states.size, self.intervals
        dv = [self.value(i, c) if self.log[i] else 1.0 for i, c in ((0, c1), (1, c2))]
        F, JF, dF1, dF2, phis = np.zeros(m * K), np.zeros((m * K, m * K)), np.zeros(m * K), np.zeros(m * K), []
        for j in range(m):
            xe, Phi, sj = self._segment(j, self.full_state(X[j]), p)
            nxt = (j + 1) % m
            rows = slice(j * K, (j + 1) * K)
            F[rows] = xe[k] - X[nxt]
            JF[rows, rows] = Phi[np.ix_(k, k)]
            JF[rows, nxt * K:(nxt + 1) * K] -= np.eye(K)
            dF1[rows], dF2[rows] = sj[k, 0] * dv[0], sj[k, 1] * dv[1]
            phis.append(Phi)
        C, M = self._critical(phis)
        return _Parts(F, JF, dF1, dF2, C, M, tuple(phis))

    def residual_of_map(self, x0, values) -> float:
        """``max |x(T) - x0|`` (or ``|S x(T/2) - x0|``) of the continued states, by the state flow alone."""
        y = self.point(x0, values)
        x = np.asarray(x0, float).ravel()
        with reraise_interrupt():
            xT = np.array(self._flow(x0=x, p=self.params(y))["xf"]).ravel()
        if self.symmetry is not None:
            xT = self.symmetry @ xT
        return float(np.max(np.abs(xT[self.states] - x[self.states])))

    def monodromy_pair(self, pair) -> tuple:
        """The torus pair of the monodromy of a pair of the critical matrix: itself, or its
        squares on the half-period map (``M = D^2``)."""
        a, b = (complex(v) for v in pair)
        return (a * a, b * b) if self.symmetry is not None else (a, b)

    # --- the test function ----------------------------------------------------------------
    def _shift(self) -> float:
        return 1.0 if self.kind == "fold" else -1.0  # A = C - shift I: fold +1; PD, branch point (of D) -1

    def reference(self, C, previous=None) -> "Reference":
        """The reference ``g`` is computed with at a point whose critical matrix is ``C``: the
        bordered vectors ``(b, c)`` (oriented like ``previous``'s), or the torus pair nearest
        ``previous``'s (``previous`` is then required: a :class:`Reference` or, at the start, the
        pair itself), with ``previous``'s scale (1 without one)."""
        scale = previous.scale if isinstance(previous, Reference) else 1.0
        prev = previous.data if isinstance(previous, Reference) else previous
        if self.kind == "torus":
            if prev is None:
                raise ValueError("the torus test needs the critical pair to start from")
            return Reference(pick_pair(np.linalg.eigvals(C), prev), scale)
        A = C - self._shift() * np.eye(C.shape[0])
        U, _, Vt = np.linalg.svd(A)
        b, c = U[:, -1], Vt[-1]
        if prev is not None:
            b = b if b @ prev[0] >= 0 else -b
            c = c if c @ prev[1] >= 0 else -c
        return Reference((b, c), scale)

    def raw_test(self, C, reference) -> float:
        """``g`` unscaled (see the module docstring)."""
        data = reference.data if isinstance(reference, Reference) else reference
        if self.kind == "torus":
            a, b = pick_pair(np.linalg.eigvals(C), data)
            return float(np.real(a * b)) - 1.0
        A = C - self._shift() * np.eye(C.shape[0])
        return _bordered(A, *data)[1]

    def test(self, C, reference) -> float:
        """``g`` times the reference's scale (the continuation's row: see :meth:`fresh`)."""
        return self.raw_test(C, reference) * (reference.scale if isinstance(reference, Reference) else 1.0)

    def gradient(self, y, reference, g0: float | None = None, parts: "_Parts | None" = None) -> np.ndarray:
        """``dg/dy`` (size :attr:`size`) by finite differences of the monodromy (:attr:`fd`).

        ``g0`` is ``g`` at ``y`` (forward differences; computed when not given). A node's state
        changes only its own interval's transition matrix: with multiple shooting its differences
        re-integrate that interval alone (``parts``, the integration at ``y``, supplies the
        others), so a gradient costs about ``k + 2`` period integrations whatever the intervals."""
        y = np.asarray(y, float)
        grad = np.zeros(y.size)
        if parts is None and self.intervals > 1:
            parts = self._integrate(y)
        if self.fd == "forward" and g0 is None:
            g0 = self.test(parts.critical if parts is not None else self._integrate(y).critical, reference)
        K, m = self.states.size, self.intervals
        p = self.params(y)

        def g_at(z, j):
            if j < m * K and m > 1:  # a node's state: only its interval changes
                node = j // K
                X = z[:m * K].reshape(m, K)
                phis = list(parts.phis)
                phis[node] = self._segment(node, self.full_state(X[node]), p)[1]
                return self.test(self._critical(phis)[0], reference)
            return self.test(self._integrate(z).critical, reference)

        for j in range(y.size):
            eps = self.fd_step * max(1.0, abs(y[j]))
            e = np.zeros(y.size)
            e[j] = eps
            gp = g_at(y + e, j)
            if self.fd == "forward":
                grad[j] = (gp - g0) / eps
            else:
                grad[j] = (gp - g_at(y - e, j)) / (2 * eps)
        return grad

    # --- the system for Arclength -----------------------------------------------------------
    def anchor(self, reference, gradient) -> None:
        """Freeze the reference and the gradient of ``g`` that :meth:`evaluate` uses (a step's start point's)."""
        self._frozen = (reference, np.asarray(gradient, float).copy())
        self._last = None

    def _evaluation(self, parts: "_Parts", reference, gradient) -> Evaluation:
        N = parts.F.size
        g = self.test(parts.critical, reference)
        J = np.zeros((N + 1, N + 1))
        J[:N, :N] = parts.JF
        J[:N, N] = parts.dF1 / self.weight
        J[N, :] = gradient[:N + 1]
        F_lam = np.concatenate([parts.dF2, [gradient[N + 1]]])
        raw = self.raw_test(parts.critical, reference)
        return Evaluation(np.concatenate([parts.F, [g]]), J, F_lam,
                          CurveData(parts.monodromy, parts.critical, raw, reference, parts))

    def evaluate(self, u, lam: float) -> Evaluation:
        """``[F; g]``, its Jacobian in ``(u, q1)`` and in ``lam`` (``g``'s row frozen by :meth:`anchor`).

        Raises RuntimeError when CVODES fails (or nothing is anchored)."""
        if self._frozen is None:
            raise RuntimeError("CurveSystem.evaluate before anchor(): no reference for the test function")
        y = np.concatenate([np.asarray(u, float).ravel(), [float(lam)]])
        reference, gradient = self._frozen
        parts = self._integrate(y)
        g = self.test(parts.critical, reference)
        if self.broyden and self._last is not None:
            # the secant of g between the corrector's iterates corrects the frozen row (Broyden's
            # rank-one update), skipped for a step too short to rise above the integrator's noise
            dy = y - self._last[0]
            dd = float(dy @ dy)
            if dd > BROYDEN_MIN_STEP ** 2:
                gradient = gradient + ((g - self._last[1]) - gradient @ dy) * dy / dd
                self._frozen = (reference, gradient)
        self._last = (y, g)
        return self._evaluation(parts, reference, gradient)

    def fresh(self, y, ev: Evaluation | None = None, previous=None):
        """The evaluation at ``y`` with a new reference (from ``previous``'s) and the gradient of
        ``g`` computed there: ``(Evaluation, reference, gradient)``. ``ev`` is an evaluation at
        ``y`` already made (its integration is reused)."""
        y = np.asarray(y, float)
        parts = self._integrate(y) if ev is None else ev.extra.parts
        if previous is None and ev is not None:
            previous = ev.extra.reference
        reference = replace(self.reference(parts.critical, previous), scale=1.0)
        raw = self.gradient(y, reference, self.test(parts.critical, reference), parts)
        # g divided by its gradient's norm: its tolerance is then a distance to the curve,
        # whether the critical multiplier moves by 1 or by 1000 per unit of y (near the wing's
        # stable window at k_d ~ 121 it moves by ~2000 per unit of the weighted k_d)
        norm = float(np.linalg.norm(raw))
        scale = 1.0 / norm if norm > 0 and math.isfinite(norm) else 1.0
        reference = replace(reference, scale=scale)
        gradient = raw * scale
        return self._evaluation(parts, reference, gradient), reference, gradient


@dataclass(frozen=True)
class Reference:
    """What the test function ``g`` is computed with between two refreshes: ``data`` (the
    bordered vectors ``(b, c)``, or the torus pair) and ``scale`` (``g`` is the raw test times
    it: one over the raw gradient's norm where it was refreshed)."""

    data: tuple
    scale: float = 1.0


@dataclass(frozen=True)
class _Parts:
    """One integration of every interval at a point of :class:`CurveSystem`."""

    F: np.ndarray          # (m k,) the shooting residual
    JF: np.ndarray         # (m k, m k) its Jacobian in the nodes
    dF1: np.ndarray        # (m k,) in the first parameter's coordinate
    dF2: np.ndarray        # (m k,) in the second's
    critical: np.ndarray   # (k, k) M, or D of the half-period map
    monodromy: np.ndarray  # (k, k)
    phis: tuple            # the intervals' full transition matrices (n, n)


@dataclass(frozen=True)
class CurveOptions:
    """What :func:`follow_curve` does besides the continuation.

    Attributes
    ----------
    arclength : ArclengthOptions
        Step control and corrector (``max_points`` per run, each way from the start).
    locate_tol : float
        Bracket width at which a special point is located [arclength units].
    locate_iterations : int
    closed_fraction : float
        A run that comes within this fraction of its step of the start, its tangent along the
        start's, has closed the curve.
    """

    arclength: ArclengthOptions = field(default_factory=ArclengthOptions)
    locate_tol: float = 1e-9
    locate_iterations: int = 40
    closed_fraction: float = 1.0


@dataclass(frozen=True)
class _Node:
    """An accepted point of a run, with the reference and gradient of ``g`` computed there."""

    point: ArcPoint
    reference: Reference
    gradient: np.ndarray
    label: str = ""
    uid: int = -1


def _parameter_tangent(system: CurveSystem, arc: Arclength, tau) -> np.ndarray:
    """``p' = (w1 c1', w2 c2')`` of a tangent."""
    return np.array([tau[-2], arc.options.parameter_weight * tau[-1]])


def special_tests(system: CurveSystem, arc: Arclength, node: _Node) -> dict:
    """The special points' test functions at a node: the torus pair's cosine and angle, or a fold's cusp value
    (the parameter tangent's squared norm: the sign change is checked between nodes)."""
    if system.kind == "torus":
        pair = system.monodromy_pair(node.reference.data)
        return {"pair_cosine": pair_cosine(pair), "angle": float(abs(np.angle(pair[0])))}
    if system.kind == "fold":
        pt = _parameter_tangent(system, arc, node.point.tangent)
        return {"cusp": float(pt @ pt)}
    return {}


def _crossings(system: CurveSystem, arc: Arclength, a: _Node, b: _Node) -> list[str]:
    """The special kinds whose test changes sign between consecutive nodes."""
    found = []
    if system.kind == "torus":
        ca_, cb = (pair_cosine(system.monodromy_pair(n.reference.data)) for n in (a, b))
        if math.isfinite(ca_) and math.isfinite(cb):
            for kind, target in RESONANCES.items():
                if (ca_ - target) * (cb - target) < 0:
                    found.append(kind)
    elif system.kind == "fold":
        if _parameter_tangent(system, arc, a.point.tangent) @ _parameter_tangent(system, arc, b.point.tangent) < 0:
            found.append("cusp")
    return found


def _critical(system: CurveSystem, node: _Node, mu) -> complex:
    """The critical multiplier at a node (see ``CurvePoint.critical``)."""
    if system.kind == "torus":
        a, b = system.monodromy_pair(node.reference.data)
        return a if a.imag >= b.imag else b
    target = -1.0 if system.kind == "period_doubling" else 1.0
    return complex(mu[np.argmin(np.abs(mu - target))])


class _Run:
    """One run of a curve from its start, one way (see :func:`follow_curve`)."""

    def __init__(self, system: CurveSystem, arc: Arclength, options: CurveOptions, box, progress):
        self.system, self.arc, self.options, self.progress = system, arc, options, progress
        self.box = box  # ((q1_lo, q1_hi), (lam_lo, lam_hi))
        self.rejected = 0
        self.specials: list = []  # (uid of the node, kind, Located)
        self._uids = 0

    def uid(self) -> int:
        self._uids += 1
        return self._uids

    def _node(self, p: ArcPoint, label: str = "", previous=None) -> _Node:
        """The node of a corrected point: its fresh gradient, its tangent oriented like ``previous``'s."""
        ev, ref, grad = self.system.fresh(p.y, p.evaluation)
        orient = p.tangent if previous is None else previous
        tau = self.arc.tangent(ev, orient)
        return _Node(ArcPoint(p.y, tau, ev, p.arclength, p.iterations, p.step, p.angle), ref, grad, label,
                     self.uid())

    def step(self, node: _Node, h: float) -> _Node:
        """One predictor-corrector step (the corrector's ``g`` row frozen at ``node``); raises CorrectorFailed."""
        sys_, arc = self.system, self.arc
        tau = node.point.tangent
        sys_.anchor(node.reference, node.gradient)
        y, ev, it = arc.correct(node.point.y + h * tau, node.point.y, tau, h, limit=CORRECTOR_LIMIT * h)
        try:
            fresh, ref, grad = sys_.fresh(y, ev)
            new_tau = arc.tangent(fresh, tau)
        except (RuntimeError, np.linalg.LinAlgError) as err:
            raise CorrectorFailed(f"the gradient of the test function: {_last_line(err)}") from None
        angle = arc._angle(tau, new_tau)
        if angle > arc.options.max_angle:
            raise CorrectorFailed(f"the tangent turned by {angle:.2f} rad > max_angle {arc.options.max_angle:g}")
        return _Node(ArcPoint(y, new_tau, fresh, node.point.arclength + h, it, h, angle), ref, grad, "", self.uid())

    def inside(self, y) -> bool:
        (a, b), (c, d) = self.box
        q, lam = y[-2], y[-1]
        tol = 1e-12
        return a - tol * max(1, abs(a)) <= q <= b + tol * max(1, abs(b)) and \
            c - tol * max(1, abs(c)) <= lam <= d + tol * max(1, abs(d))

    def land(self, inside: _Node, outside: _Node) -> _Node | None:
        """The point on the box's edge between a node inside and one outside (None if its corrector fails)."""
        arc = self.arc
        ya, yb = inside.point.y, outside.point.y
        best = None
        for j, (lo, hi) in ((ya.size - 2, self.box[0]), (ya.size - 1, self.box[1])):
            for bound in (lo, hi):
                if (ya[j] - bound) * (yb[j] - bound) < 0 or (yb[j] - bound) == 0:
                    w = (bound - ya[j]) / (yb[j] - ya[j])
                    if best is None or w < best[0]:
                        best = (w, j, bound)
        if best is None:
            return None
        w, j, bound = best
        e = np.zeros(ya.size)
        e[j] = 1.0 if j < ya.size - 1 else 1.0 / arc.options.parameter_weight ** 2  # so that tau^T W y = y_j
        self.system.anchor(inside.reference, inside.gradient)
        try:
            y, ev, it = arc.correct(ya + w * (yb - ya), np.zeros(ya.size), e, bound)
            p = ArcPoint(y, inside.point.tangent, ev, inside.point.arclength + arc.norm(y - ya), it,
                         arc.norm(y - ya))
            return self._node(p, "boundary", previous=inside.point.tangent)
        except (CorrectorFailed, RuntimeError, np.linalg.LinAlgError):
            return None

    def locate(self, a: _Node, b: _Node, kind: str):
        """The special point ``kind`` between two nodes: ``(node, Located)``."""
        sys_, arc = self.system, self.arc
        sys_.anchor(a.reference, a.gradient)
        if kind == "cusp":
            pa = _parameter_tangent(sys_, arc, a.point.tangent)

            def test(p):
                ev, _, _ = sys_.fresh(p.y, p.evaluation, previous=a.reference)
                return float(pa @ _parameter_tangent(sys_, arc, arc.tangent(ev, a.point.tangent)))
        else:
            target = RESONANCES[kind]

            def test(p):
                C = p.evaluation.extra.critical_matrix
                pair = pick_pair(np.linalg.eigvals(C), a.reference.data)
                return pair_cosine(sys_.monodromy_pair(pair)) - target
        loc = bif.locate(arc, kind, a.point, b.point, self.options.locate_tol, self.options.locate_iterations, test)
        p = loc.point
        if p is a.point or p is b.point:
            return (a if p is a.point else b), loc
        node = self._node(p, kind, previous=a.point.tangent)
        return node, loc

    def run(self, first: _Node, start_y, closed_check: bool) -> tuple[list, CurveEnd]:
        """Nodes from ``first`` (included) to the run's end, and how it ended (``CurveEnd.point`` is
        the position in the returned list)."""
        o = self.arc.options
        nodes = [first]
        h = o.step
        while True:
            if len(nodes) >= o.max_points:
                return nodes, CurveEnd("max_points", Outcome(Status.NOT_REACHED, f"{o.max_points} points "
                                                                                 "(max_points) before an end"),
                                       len(nodes) - 1)
            last = nodes[-1]
            try:
                new = self.step(last, h)
            except CorrectorFailed as err:
                self.rejected += 1
                if h <= o.min_step:
                    v = self.system.values(last.point.y)
                    return nodes, CurveEnd("failed", Outcome(Status.FAILED, (
                        f"the corrector fails at the smallest step {o.min_step:g} from "
                        f"({v[0]:.6g}, {v[1]:.6g}): {err}")), len(nodes) - 1)
                h = max(h / 2, o.min_step)
                continue
            end = None
            if not self.inside(new.point.y):
                landed = self.land(last, new)
                if landed is None:
                    return nodes, CurveEnd("boundary", Outcome(Status.OK, "left the box (landing on its edge "
                                                                          "failed: the last point inside)"),
                                           len(nodes) - 1)
                new, end = landed, "boundary"
            located = []
            for kind in _crossings(self.system, self.arc, last, new):
                node, loc = self.locate(last, new, kind)
                self.specials.append((node.uid, kind, loc))
                located.append((node, kind))
                if self.progress:
                    v = self.system.values(node.point.y)
                    self.progress(f"{kind} at ({self.system.names[0]}, {self.system.names[1]}) = "
                                  f"({v[0]:.8g}, {v[1]:.8g}) ({loc.outcome})")
            located.sort(key=lambda nk: nk[0].point.arclength)
            for node, kind in located:
                if node.uid in (last.uid, new.uid):
                    continue  # located on a computed point (its bracket's end): labelled by follow_curve
                if kind in ENDING_SPECIALS:
                    nodes.append(node)
                    return nodes, CurveEnd(kind, Outcome(Status.OK), len(nodes) - 1)
                nodes.append(node)
            ending = [(node, kind) for node, kind in located if kind in ENDING_SPECIALS]
            if ending:  # located at the bracket's end point itself
                node, kind = ending[0]
                if node.uid == new.uid:
                    nodes.append(new)
                return nodes, CurveEnd(kind, Outcome(Status.OK), len(nodes) - 1)
            nodes.append(new)
            if self.progress:
                v = self.system.values(new.point.y)
                self.progress(f"curve point: ({self.system.names[0]}, {self.system.names[1]}) = ({v[0]:.6g}, "
                              f"{v[1]:.6g}), g = {new.point.evaluation.extra.test:.2g}, {new.point.iterations} "
                              f"Newton steps, step {h:.3g}")
            if end == "boundary":
                return nodes, CurveEnd("boundary", Outcome(Status.OK), len(nodes) - 1)
            if closed_check and len(nodes) > 4:
                d = self.arc.norm(new.point.y - start_y)
                along = float(np.sum(self.arc._weights(new.point.y.size - 1) * new.point.tangent * first.point.tangent))
                if d < self.options.closed_fraction * h and along > 0.5:
                    return nodes, CurveEnd("closed", Outcome(Status.OK, f"back at the start after arclength "
                                                                        f"{new.point.arclength:.4g}"), len(nodes) - 1)
            h = min(self.arc._next_step(h, new.point), o.max_step)


def _last_line(err) -> str:
    lines = str(err).strip().splitlines()
    return lines[-1] if lines else type(err).__name__


def start_tangent(system: CurveSystem, arc: Arclength, ev: Evaluation) -> np.ndarray:
    """The unit null vector of ``[F_u F_lam]`` at the start, oriented along increasing ``p2`` (or
    ``p1`` where the curve is tangent to constant ``p2``)."""
    J = arc.jacobian(ev)
    W = np.sqrt(arc._weights(J.shape[1] - 1))
    # the null vector in the weighted coordinates z = W y, mapped back
    _, _, Vt = np.linalg.svd(J / W)
    tau = Vt[-1] / W
    tau = tau / arc.norm(tau)
    key = tau[-1] if abs(arc.options.parameter_weight * tau[-1]) > 1e-6 else tau[-2]
    return tau if key >= 0 else -tau


def follow_curve(system: CurveSystem, x0, values, box, options: CurveOptions | None = None, measure=None,
                 progress=None, critical: complex | None = None) -> Curve:
    """The curve of ``system.kind`` bifurcations through the orbit ``x0`` at ``values``, over ``box``.

    Parameters
    ----------
    system : CurveSystem
    x0 : array (n,)
        Full state at t = 0 of the bifurcating orbit (e.g. ``Bifurcation.point.x0``).
    values : (float, float)
        The two parameters' values there (the first as located on the branch).
    box : ((float, float), (float, float))
        The range of each parameter (model units); the start must lie inside.
    options : CurveOptions, optional
    measure : callable, optional
        ``measure(x0_full, p_full) -> dict`` recorded with every point.
    progress : callable, optional
        ``progress(line)``: one line per point and per special point.
    critical : complex, optional
        The critical multiplier at the start (``Bifurcation.critical``); needed for a torus (the
        pair to follow).

    Returns
    -------
    Curve
        FAILED with no points (but the start) when the start does not converge.
    """
    options = options or CurveOptions()
    tic = time.perf_counter()
    evaluations = system.evaluations
    arc = Arclength(system, options.arclength)
    names = system.names
    box_y = []
    for i, (lo, hi) in enumerate(box):
        c = sorted((system.coordinate(i, lo), system.coordinate(i, hi)))
        box_y.append(tuple(system.weight * v for v in c) if i == 0 else tuple(c))
    y0 = system.point(x0, values)
    if not (box_y[0][0] <= y0[-2] <= box_y[0][1] and box_y[1][0] <= y0[-1] <= box_y[1][1]):
        raise ValueError(f"the start ({values[0]:g}, {values[1]:g}) lies outside the box {box}")

    def failed(reason):
        return Curve(system.kind, names, (), (), (CurveEnd("failed", Outcome(Status.FAILED, reason), -1),) * 2, -1,
                     Outcome(Status.FAILED, reason), 0, round(system.evaluations - evaluations),
                     time.perf_counter() - tic)

    if system.symmetry is not None:
        r = system.residual_of_map(x0, values)
        if not r <= SYMMETRY_TOL:
            return failed(f"the start orbit is not symmetric: max |S x(T/2) - x0| = {r:.2g} > {SYMMETRY_TOL:g}")
    if system.kind == "torus":
        if critical is None:
            raise ValueError("follow_curve of a torus needs the critical multiplier at the start (critical=)")
        previous = (complex(critical), complex(np.conj(critical)))
        if system.symmetry is not None:  # the half-period map's pair: the one whose squares these are
            try:
                d = np.linalg.eigvals(system._integrate(y0).critical)
            except RuntimeError as err:
                return failed(f"the start does not integrate: {_last_line(err)}")
            previous = half_map_pair(d, previous[0])
    else:
        previous = None
    try:
        _, ref0, grad0 = system.fresh(y0, previous=previous)
        system.anchor(ref0, grad0)
        y, ev, it = arc.correct_at_parameter(y0, float(y0[-1]))
        fresh, ref, grad = system.fresh(y, ev, previous=ref0)
        tau = start_tangent(system, arc, fresh)
    except (CorrectorFailed, RuntimeError, np.linalg.LinAlgError) as err:
        return failed(f"the start does not converge: {_last_line(err)}")
    if not (box_y[0][0] <= y[-2] <= box_y[0][1] and box_y[1][0] <= y[-1] <= box_y[1][1]):
        return failed("the corrected start lies outside the box")
    start = _Node(ArcPoint(y, tau, fresh, 0.0, it), ref, grad, "start", 0)
    if progress:
        v = system.values(y)
        progress(f"curve of {system.kind} from ({names[0]}, {names[1]}) = ({v[0]:.8g}, {v[1]:.8g}), g = "
                 f"{fresh.extra.test:.2g}")
    runner = _Run(system, arc, options, tuple(box_y), progress)
    ahead, end_ahead = runner.run(start, y, closed_check=True)
    if end_ahead.kind == "closed":
        back, end_back = [start], end_ahead
    else:
        flipped = replace(start, point=replace(start.point, tangent=-start.point.tangent))
        back, end_back = runner.run(flipped, y, closed_check=False)
    # back reversed (arclength negative, tangents along the curve), then ahead
    back_nodes = [replace(nd, point=replace(nd.point, arclength=-nd.point.arclength, tangent=-nd.point.tangent))
                  for nd in reversed(back[1:])]
    nodes = back_nodes + ahead
    start_index = len(back_nodes)
    points = []
    for i, nd in enumerate(nodes):
        points.append(_curve_point(system, arc, nd, i, measure))
    ends = (CurveEnd(end_back.kind, end_back.outcome, 0 if end_back.kind != "closed" else len(points) - 1),
            CurveEnd(end_ahead.kind, end_ahead.outcome, len(points) - 1))
    position = {nd.uid: i for i, nd in enumerate(nodes)}
    specials = []
    for uid, kind, loc in runner.specials:
        if uid not in position:
            continue  # past the end of its run (a special after an ending one in the same step)
        i = position[uid]
        if not points[i].label or points[i].label == "":
            points[i] = replace(points[i], label=kind)
        specials.append(CurveSpecial(kind, points[i], loc.outcome, loc.iterations, kind in ENDING_SPECIALS))
    specials.sort(key=lambda s: s.point.arclength)
    worst = [e.outcome for e in (end_back, end_ahead) if not e.outcome.ok]
    if worst:
        outcome = Outcome(worst[0].status, "; ".join(f"{side}: {e.outcome}" for side, e in
                                                     (("back", end_back), ("ahead", end_ahead)) if not e.outcome.ok))
    else:
        outcome = Outcome(Status.OK)
    return Curve(system.kind, names, tuple(points), tuple(specials), ends, start_index, outcome, runner.rejected,
                 round(system.evaluations - evaluations), time.perf_counter() - tic)


def _curve_point(system: CurveSystem, arc: Arclength, nd: _Node, index: int, measure) -> CurvePoint:
    p = nd.point
    M = p.evaluation.extra.monodromy
    mu = bif.sorted_multipliers(M)
    crit = _critical(system, nd, mu)
    # the other multipliers: all but the critical one(s)
    others = list(mu)
    for c in ([crit, np.conj(crit)] if system.kind == "torus" else [crit]):
        j = int(np.argmin(np.abs(np.array(others) - c)))
        others.pop(j)
    _, c1, c2 = system.split(p.y)
    y_full = system.full_state(p.y[:-2])
    res = float(np.max(np.abs(p.evaluation.F[:-1])))
    pt = CurvePoint(index=index, arclength=p.arclength, parameters=system.values(p.y), coordinates=(c1, c2),
                    x0=y_full, multipliers=mu, monodromy=M, critical=complex(crit),
                    test=float(p.evaluation.extra.test), tests=special_tests(system, arc, nd),
                    tangent=(float(p.tangent[-2]) / system.weight, float(p.tangent[-1])),
                    n_unstable_other=int(np.sum(np.abs(np.array(others)) > 1.0 + CIRCLE_TOL)),
                    iterations=p.iterations, residual=res, step=p.step, label=nd.label)
    if measure is not None:
        pt = replace(pt, measures=dict(measure(y_full, system.params(p.y))))
    return pt
