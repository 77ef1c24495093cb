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


@dataclass(frozen=True)
class Switch:
    """Newton from a branch point along the second direction of the Jacobian's null space.

    Attributes
    ----------
    outcome : ocp.status.Outcome
        OK when it converged on an orbit other than the first branch's at the same parameter (a
        second branch crosses there); FAILED with the reason otherwise.
    point : ArcPoint or None
        The point it converged on (None when it failed).
    separation : float
        ``|u_2 - u_1| / |h|``: the distance between that point's unknowns and the first branch's
        at the same parameter, per unit of the step (NaN when either failed).
    singular_ratio : float
        ``sigma_n / sigma_1`` of the (weighted) Jacobian ``[F_u F_lam]`` at the branch point:
        how nearly its rank is ``n - 1``, as at a branch point (1 when ``n = 1``).
    """

    outcome: Outcome
    point: ArcPoint | None
    separation: float
    singular_ratio: float


SWITCH_SEPARATION = 0.25
"""A switch found a second branch when the orbit it converged on is at least this many steps
``|h|`` from the first branch's orbit at the same parameter (on the first branch itself that
distance is Newton's tolerance)."""


def second_direction(arc: Arclength, point: ArcPoint, tangent) -> tuple[np.ndarray, float]:
    """The unit vector (weighted norm) of the Jacobian's two-dimensional null space at a branch
    point that is orthogonal to the first branch's ``tangent``, and ``sigma_n / sigma_1`` of that
    Jacobian.

    The null space is taken as the span of the right singular vectors of the two smallest singular
    values of ``[F_u F_lam] W^{-1/2}`` (exactly rank ``n - 1`` at a branch point). ``tangent`` is
    the branch's tangent at a computed point beside the branch point: the tangent computed at the
    branch point itself is any vector of that null space.
    """
    J = arc.jacobian(point.evaluation)
    w = arc._weights(J.shape[0])
    scale = 1.0 / np.sqrt(w)
    _, sigma, vt = np.linalg.svd(J * scale[None, :])
    null = vt[-2:] * scale[None, :]  # back to the unknowns' coordinates
    tau = np.asarray(tangent, float) / arc.norm(tangent)
    best = None
    for v in null:  # the one least along tau, with tau's part removed (W inner product)
        v = v - float(np.sum(w * v * tau)) * tau
        if best is None or arc.norm(v) > arc.norm(best):
            best = v
    return best / arc.norm(best), float(sigma[-1] / sigma[0])


def switch_branch(arc: Arclength, point: ArcPoint, tangent, h: float) -> Switch:
    """A point of the second branch through the branch point ``point``, a step ``h`` (weighted
    norm, either sign) from it along :func:`second_direction`; ``tangent`` is the first branch's
    (at a computed point beside the branch point).

    Newton solves ``F = 0`` on the hyperplane ``phi^T W (y - y_bp) = h`` from ``y_bp + h phi``,
    as AUTO's branch switching does. Then the first branch's orbit at the parameter it reached
    is solved for (Newton at that fixed parameter from the first branch's tangent predictor):
    two orbits at one parameter, :data:`SWITCH_SEPARATION` steps apart or more, are two branches.
    """
    if not (math.isfinite(h) and h != 0):
        raise ValueError(f"switch_branch: h must be a finite nonzero step, got {h!r}")
    phi, ratio = second_direction(arc, point, tangent)
    try:
        y, ev, _ = arc.correct(point.y + h * phi, point.y, phi, h, step_tol=math.inf)
    except CorrectorFailed as err:
        return Switch(Outcome(Status.FAILED, f"Newton along the second direction failed: {err}"), None, math.nan,
                      ratio)
    try:
        new = ArcPoint(y, arc.tangent(ev, phi), ev, math.nan)
    except np.linalg.LinAlgError:  # on the second branch's own branch point: phi stands for its tangent
        new = ArcPoint(y, phi, ev, math.nan)
    tau = np.asarray(tangent, float)
    lam = float(y[-1])
    guess = point.y + ((lam - point.y[-1]) / tau[-1]) * tau if abs(tau[-1]) > 1e-12 else point.y
    try:
        y1, _, _ = arc.correct_at_parameter(guess, lam)
    except CorrectorFailed as err:
        return Switch(Outcome(Status.FAILED, f"the first branch's orbit at the switch's parameter failed: {err}"),
                      new, math.nan, ratio)
    separation = float(np.linalg.norm(y[:-1] - y1[:-1])) / abs(h)
    if separation < SWITCH_SEPARATION:
        return Switch(Outcome(Status.FAILED, f"Newton along the second direction came back to the first branch "
                                             f"({separation:.2g} steps from its orbit)"), new, separation, ratio)
    return Switch(Outcome(Status.OK), new, separation, ratio)
