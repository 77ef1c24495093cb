"""Test functions along a branch of periodic orbits, and the bifurcations they locate.

At every point of the branch (an :class:`ocp.continuation.arclength.ArcPoint` of a
:class:`ocp.continuation.periodic.PeriodicOrbitSystem`, whose ``F_u + I`` is the monodromy
block ``M``), with multipliers ``mu_i``:

============== =========================================== ==========================================
test           value                                       changes sign where
============== =========================================== ==========================================
fold           ``d lam / d s``, the tangent's parameter    the branch turns back: a real multiplier
               component                                   through +1 (limit point)
branch_point   ``det [F_u F_lam; tau^T]`` (rows scaled:    a real multiplier through +1 with the
               ``Arclength.bordered_determinant``)         branch going on (two branches crossing)
period_doubling ``det(M + I)``                             a real multiplier through -1 (a complex
                                                           pair contributes ``|mu + 1|^2 > 0``)
torus          ``prod_{i<j} (mu_i mu_j - 1)``, i.e.        a complex pair through the unit circle
               ``det(M (.) M - I)`` of the bialternate      (Neimark-Sacker), or a real pair with
               product ``M (.) M``                         ``mu_i mu_j = 1`` (a neutral saddle: not
                                                           a bifurcation)
============== =========================================== ==========================================

``det(M - I)`` (``plus_one``) is recorded as well: it changes sign at folds and branch points
alike. A torus is only reported where the number of complex multipliers outside the unit
circle changes by 2 between the two points (which also keeps the neutral pairs of a
conservative system, where the torus test is zero to rounding, from being taken for one).

Each detected sign change is located by the Illinois variant of regula falsi on the arclength
``s`` between the two points: at each trial ``s`` the orbit is re-corrected on the hyperplane
``tau_a^T W (y - y_a) = s`` of the earlier point (:meth:`Arclength.correct`), from the chord of
the bracket's current ends, and the test function is evaluated there, until the bracket is below
``tol`` (arclength units). A trial whose corrector fails is retried once at the bracket's
midpoint.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ocp.continuation.arclength import Arclength, ArcPoint, CorrectorFailed
from ocp.continuation.periodic import monodromy_of
from ocp.continuation.records import CIRCLE_TOL, KINDS
from ocp.status import Outcome, Status

TESTS = ("fold", "branch_point", "period_doubling", "torus", "plus_one")
"""Test functions recorded at every point (the first four locate :data:`ocp.continuation.records.KINDS`)."""
COMPLEX_TOL = 1e-7
"""A multiplier is complex when ``|Im mu| > COMPLEX_TOL max(1, |mu|)``."""


def monodromy_block(point: ArcPoint) -> np.ndarray:
    """``M`` of the continued states: ``F_u + I``, or the product of the intervals' transition
    matrices of multiple shooting (``ocp.continuation.periodic.monodromy_of``)."""
    return monodromy_of(point.evaluation)


def sorted_multipliers(M) -> np.ndarray:
    mu = np.linalg.eigvals(np.asarray(M, float))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def torus_test(mu) -> float:
    """``prod_{i<j} (mu_i mu_j - 1)`` (real up to rounding): ``det(M (.) M - I)`` by the eigenvalues."""
    mu = np.asarray(mu, complex)
    i, j = np.triu_indices(mu.size, k=1)
    return float(np.real(np.prod(mu[i] * mu[j] - 1.0))) if i.size else 1.0


def complex_outside(mu, tol: float = CIRCLE_TOL) -> int:
    """How many complex multipliers lie outside the unit circle (by more than ``tol``)."""
    mu = np.asarray(mu, complex)
    cplx = np.abs(mu.imag) > COMPLEX_TOL * np.maximum(1.0, np.abs(mu))
    return int(np.sum(cplx & (np.abs(mu) > 1.0 + tol)))


def test_functions(arc: Arclength, point: ArcPoint) -> dict:
    """The values of :data:`TESTS` at ``point``."""
    M = monodromy_block(point)
    n = M.shape[0]
    mu = sorted_multipliers(M)
    return {"fold": float(point.tangent[-1]),
            "branch_point": arc.bordered_determinant(point.evaluation, point.tangent),
            "period_doubling": float(np.linalg.det(M + np.eye(n))),
            "torus": torus_test(mu),
            "plus_one": float(np.linalg.det(M - np.eye(n)))}


def critical_multiplier(kind: str, mu) -> complex:
    """The multiplier a bifurcation of ``kind`` is about: nearest +1 (fold, branch point), nearest -1
    (period doubling), or the complex one with Im > 0 nearest the unit circle (torus)."""
    mu = np.asarray(mu, complex)
    if kind in ("fold", "branch_point"):
        return complex(mu[np.argmin(np.abs(mu - 1.0))])
    if kind == "period_doubling":
        return complex(mu[np.argmin(np.abs(mu + 1.0))])
    if kind == "torus":
        upper = mu[mu.imag > COMPLEX_TOL * np.maximum(1.0, np.abs(mu))]
        pool = upper if upper.size else mu
        return complex(pool[np.argmin(np.abs(np.abs(pool) - 1.0))])
    raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")


def detected(kinds, tests_a: dict, tests_b: dict, mu_a, mu_b) -> list[str]:
    """The kinds whose test function changes sign between two consecutive points (see the module docstring)."""
    found = []
    for kind in kinds:
        a, b = tests_a[kind], tests_b[kind]
        if not (math.isfinite(a) and math.isfinite(b)) or a * b > 0 or (a == 0 and b == 0):
            continue
        if kind == "torus" and abs(complex_outside(mu_a) - complex_outside(mu_b)) != 2:
            continue
        if kind == "branch_point" and tests_a["fold"] * tests_b["fold"] < 0:
            continue  # the tangent turned: a fold, whose sign change of det(M - I) this is
        found.append(kind)
    return found


@dataclass(frozen=True)
class Located:
    """A test function's zero between two points: the re-corrected point there and how it was found."""

    kind: str
    point: ArcPoint
    outcome: Outcome
    iterations: int


def locate(arc: Arclength, kind: str, a: ArcPoint, b: ArcPoint, tol: float = 1e-10,
           max_iterations: int = 40, test=None) -> Located:
    """The zero of the test function ``kind`` between the points ``a`` and ``b`` (consecutive on the branch).

    Parameters
    ----------
    arc : Arclength
        The continuation that found ``a`` and ``b`` (its corrector re-solves the trial points).
    tol : float
        Bracket width at which to stop [arclength units].
    max_iterations : int
        Trial points at most.
    test : callable, optional
        ``test(point) -> float`` of an ``ArcPoint``, in place of :func:`test_functions`'
        ``kind`` (``ocp.continuation.curves`` locates its own tests along a curve).

    Returns
    -------
    Located
        OK with the point at the zero; FAILED (the best point so far) when a re-correction
        failed or the bracket did not shrink to ``tol``.
    """
    tau_a = a.tangent
    h_b = float(np.sum(arc._weights(a.y.size - 1) * tau_a * (b.y - a.y)))
    if test is None:
        def test(p):
            return test_functions(arc, p)[kind]

    def trial(s, sa, pa, sb, pb):
        # the guess interpolates the bracket's current ends, not the first two points: as the
        # bracket shrinks it nears the branch, where Newton, slow at a branch point, needs it near
        w = (s - sa) / (sb - sa)
        guess = pa.y + w * (pb.y - pa.y)
        # the residual alone decides: at a branch point the bordered Jacobian is singular
        y, ev, _ = arc.correct(guess, a.y, tau_a, s, step_tol=math.inf)
        p = ArcPoint(y, arc.tangent(ev, tau_a), ev, a.arclength + s)
        return test(p), p

    sa, sb, pa, pb = 0.0, h_b, a, b
    fa, fb = test(a), test(b)
    best = (abs(fa), a) if abs(fa) <= abs(fb) else (abs(fb), b)
    it = 0
    while abs(sb - sa) > tol:
        if it == max_iterations:
            return Located(kind, best[1], Outcome(Status.FAILED, f"bracket {abs(sb - sa):.2g} > tol {tol:g} "
                                                                 f"after {max_iterations} trials"), it)
        s = (sa * fb - sb * fa) / (fb - fa) if fb != fa else 0.5 * (sa + sb)
        if not min(sa, sb) < s < max(sa, sb):
            s = 0.5 * (sa + sb)
        it += 1
        try:
            fs, p = trial(s, sa, pa, sb, pb)
        except CorrectorFailed as err:
            # the regula falsi's point may sit next to the zero, where the corrector is slowest:
            # the bracket's midpoint is tried once before giving up
            mid = 0.5 * (sa + sb)
            try:
                if it == max_iterations or abs(mid - s) <= tol:
                    raise err
                it += 1
                s = mid
                fs, p = trial(s, sa, pa, sb, pb)
            except CorrectorFailed as err2:
                return Located(kind, best[1], Outcome(Status.FAILED, f"re-correction failed: {err2}"), it)
        if abs(fs) <= best[0]:
            best = (abs(fs), p)
        if fs == 0:
            return Located(kind, p, Outcome(Status.OK), it)
        # Illinois: the end that stays has its value halved, so that both ends move
        if fs * fb < 0:
            sa, fa, pa = sb, fb, pb
        else:
            fa /= 2
        sb, fb, pb = s, fs, p
    return Located(kind, best[1], Outcome(Status.OK), it)
