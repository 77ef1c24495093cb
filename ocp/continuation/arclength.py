"""Pseudo-arclength continuation of the solutions of ``F(u, lam) = 0``, generic over the residual.

A *system* is any object with ``evaluate(u, lam) -> Evaluation`` (the residual ``F`` (n,) and
its Jacobians ``F_u`` (n, n) and ``F_lam`` (n,)), raising RuntimeError where it cannot be
evaluated (e.g. an integrator failure). The branch is followed in ``y = (u, lam)`` with the
weighted norm ``|y|^2 = |u|^2 + (w lam)^2`` (``w`` = :attr:`ArclengthOptions.parameter_weight`):

- tangent ``tau`` at a solution: the unit null vector of ``[F_u F_lam]``, solved from the
  bordered system ``[F_u F_lam; tau_prev^T W] tau = [0; 1]``, so that it keeps its
  orientation through a fold (where ``F_u`` is singular but the bordered matrix is not);
- predictor: ``y_k + h tau_k`` ("tangent") or along the secant of the last two points;
- corrector: Newton on ``[F(y); tau_k^T W (y - y_k) - h] = 0`` (the pseudo-arclength
  equation: the new point lies on the hyperplane at distance ``h`` along the tangent), whose
  Jacobian is the bordered matrix ``[F_u F_lam; tau_k^T W]`` (:meth:`Arclength.augmented`);
- step control: a step that converges in at most ``fast_iterations`` Newton steps lets the
  next one grow by ``grow`` (up to ``max_step``), a step over which the tangent turned by
  ``alpha`` scales the next one by at most ``ANGLE_TARGET max_angle / alpha`` (halving at
  most); a corrector that fails (no convergence in
  ``max_iterations``, a failed evaluation, or a tangent that turned by more than
  ``max_angle``) is retried at half the step, down to ``min_step``; there the branch ends
  with a FAILED outcome.
- end: the branch stops when it passes ``lam_end`` (the last point is then corrected at
  ``lam = lam_end`` exactly), when it leaves the range back past ``lam0`` (a branch that turned
  back), or after ``max_points`` points (NOT_REACHED). The parameter may turn back inside the
  range any number of times (folds).

No casadi here: :mod:`ocp.continuation.periodic` supplies the periodic-orbit residual.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ocp.interrupt import reraise_interrupt
from ocp.status import Outcome, Status

if TYPE_CHECKING:  # the systems' evaluation records only: those modules import this one
    from ocp.continuation.curves import CurveData
    from ocp.continuation.periodic import Shooting

PREDICTORS = ("tangent", "secant")
CORRECTOR_LIMIT = 2.0
"""A step's corrector may move at most this many step lengths from its predictor."""
ANGLE_TARGET = 0.7
"""The step control aims at a turn of the tangent of this fraction of ``max_angle`` per step
(a sharper turn is rejected): fewer rejected steps where the branch curves."""


@dataclass(frozen=True)
class Evaluation:
    """A system's residual and Jacobians at ``(u, lam)``.

    Attributes
    ----------
    F : ndarray (n,)
    F_u : ndarray (n, n)
    F_lam : ndarray (n,)
    extra : ndarray, Shooting, CurveData or None
        Whatever else the system computed there: the periodic system's full monodromy (an
        ndarray (n, n), or a :class:`ocp.continuation.periodic.Shooting` with multiple shooting),
        a curve system's :class:`ocp.continuation.curves.CurveData`.
    """

    F: np.ndarray
    F_u: np.ndarray
    F_lam: np.ndarray
    extra: np.ndarray | Shooting | CurveData | None = None


class System(Protocol):
    """What :class:`Arclength` continues: a residual and its Jacobians at ``(u, lam)``
    (:class:`ocp.continuation.periodic.PeriodicOrbitSystem`, :class:`ocp.continuation.curves.CurveSystem`)."""

    def evaluate(self, u: np.ndarray, lam: float) -> Evaluation:
        """The :class:`Evaluation` at ``(u, lam)``; raises RuntimeError where it cannot be evaluated."""


@dataclass(frozen=True)
class ArclengthOptions:
    """Step control and corrector of :class:`Arclength`.

    Attributes
    ----------
    step, min_step, max_step : float
        First, smallest and largest arclength step (weighted norm).
    grow : float
        Factor of the next step after a fast corrector (> 1).
    fast_iterations : int
        A corrector converging in at most this many Newton steps lets the step grow.
    max_iterations : int
        Newton steps before the corrector is taken as failed.
    tol : float
        Corrector tolerance on ``max |F|`` (the residual's units).
    floor_tol : float
        A corrector whose residual stagnates (decreased by less than half over its last Newton
        step, that step below ``step_tol``) is accepted once ``max |F|`` is below this: the
        residual of a strongly unstable orbit has a floor of about the integrator's error times
        its largest multiplier, which ``tol`` may be under.
    step_tol : float
        The last Newton step must also be below this (weighted norm).
    max_angle : float
        Largest angle between consecutive tangents [rad]; a sharper turn is rejected and retried
        shorter (against jumping onto another branch).
    max_points : int
        Points of the branch, the start included.
    parameter_weight : float
        ``w`` of the norm: the scale of ``lam`` against ``u`` (1/typical lam change).
    predictor : {"tangent", "secant"}
    """

    step: float = 0.05
    min_step: float = 1e-6
    max_step: float = 0.5
    grow: float = 1.5
    fast_iterations: int = 3
    max_iterations: int = 8
    tol: float = 1e-9
    floor_tol: float = 1e-6
    step_tol: float = 1e-6
    max_angle: float = 0.35
    max_points: int = 200
    parameter_weight: float = 1.0
    predictor: str = "tangent"

    def __post_init__(self):
        for name in ("step", "min_step", "max_step", "tol", "floor_tol", "step_tol", "max_angle", "parameter_weight"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ArclengthOptions.{name} must be a positive finite number, got {v!r}")
        if not self.min_step <= self.step <= self.max_step:
            raise ValueError(f"ArclengthOptions: need min_step <= step <= max_step, got {self.min_step}, "
                             f"{self.step}, {self.max_step}")
        if not self.grow > 1:
            raise ValueError(f"ArclengthOptions.grow must be > 1, got {self.grow!r}")
        for name in ("fast_iterations", "max_iterations", "max_points"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"ArclengthOptions.{name} must be a positive integer, got {v!r}")
        if self.predictor not in PREDICTORS:
            raise ValueError(f"ArclengthOptions.predictor must be one of {PREDICTORS}, got {self.predictor!r}")


@dataclass(frozen=True)
class ArcPoint:
    """A converged point of the branch.

    Attributes
    ----------
    y : ndarray (n + 1,)
        ``(u, lam)``.
    tangent : ndarray (n + 1,)
        Unit tangent (weighted norm), oriented along the direction of travel.
    evaluation : Evaluation
        The system at ``y`` (the Jacobians the tangent came from).
    arclength : float
        Sum of the steps from the start.
    iterations : int
        Newton steps of the corrector that found it (0 for the start).
    step : float
        The step ``h`` that reached it.
    angle : float
        Angle between the tangent there and the previous point's [rad] (0 for the start).
    """

    y: np.ndarray
    tangent: np.ndarray
    evaluation: Evaluation
    arclength: float
    iterations: int = 0
    step: float = 0.0
    angle: float = 0.0

    @property
    def u(self) -> np.ndarray:
        return self.y[:-1]

    @property
    def lam(self) -> float:
        return float(self.y[-1])

    @property
    def residual(self) -> float:
        return float(np.max(np.abs(self.evaluation.F))) if self.evaluation.F.size else 0.0


@dataclass
class ArcResult:
    """What :meth:`Arclength.run` found: the points in order, the outcome, the bookkeeping."""

    points: list
    outcome: Outcome
    rejected: int = 0
    evaluations: int = 0
    messages: list = field(default_factory=list)


class CorrectorFailed(RuntimeError):
    """The corrector did not converge (or the system could not be evaluated)."""


class Arclength:
    """Pseudo-arclength continuation of one system (see the module docstring).

    Parameters
    ----------
    system : System
        ``evaluate(u, lam) -> Evaluation``.
    options : ArclengthOptions, optional
    """

    def __init__(self, system: System, options: ArclengthOptions | None = None):
        self.system = system
        self.options = options or ArclengthOptions()
        self.evaluations = 0

    # --- linear algebra -------------------------------------------------------------------
    def _weights(self, n: int) -> np.ndarray:
        w = np.ones(n + 1)
        w[-1] = self.options.parameter_weight ** 2
        return w

    def norm(self, dy) -> float:
        """The weighted norm ``sqrt(|du|^2 + (w dlam)^2)``."""
        dy = np.asarray(dy, float)
        return float(np.sqrt(np.sum(self._weights(dy.size - 1) * dy * dy)))

    def _evaluate(self, y) -> Evaluation:
        self.evaluations += 1
        with reraise_interrupt():  # Ctrl-C inside the integrator: not a failed evaluation
            ev = self.system.evaluate(y[:-1], float(y[-1]))
        if not (np.all(np.isfinite(ev.F)) and np.all(np.isfinite(ev.F_u)) and np.all(np.isfinite(ev.F_lam))):
            raise RuntimeError("the residual or its Jacobian is not finite")
        return ev

    @staticmethod
    def jacobian(ev: Evaluation) -> np.ndarray:
        """``[F_u F_lam]`` (n, n + 1)."""
        return np.column_stack([ev.F_u, ev.F_lam])

    def augmented(self, ev: Evaluation, y, y_k, tangent, h: float):
        """The corrector's residual ``[F; tau^T W (y - y_k) - h]`` and its Jacobian ``[F_u F_lam; tau^T W]``."""
        wt = self._weights(y.size - 1) * tangent
        G = np.concatenate([ev.F, [wt @ (y - y_k) - h]])
        J = np.vstack([self.jacobian(ev), wt])
        return G, J

    def tangent(self, ev: Evaluation, previous) -> np.ndarray:
        """Unit tangent at a solution, oriented like ``previous`` (a vector of size n + 1)."""
        n = ev.F.size
        prev = np.asarray(previous, float)
        A = np.vstack([self.jacobian(ev), self._weights(n) * prev])
        rhs = np.zeros(n + 1)
        rhs[-1] = 1.0
        tau = np.linalg.solve(A, rhs)
        return tau / self.norm(tau)

    def bordered_determinant(self, ev: Evaluation, tangent) -> float:
        """``det [F_u F_lam; tau^T]``, each row divided by ``sqrt(1 + |row|^2)``: it changes sign at a
        branch point (two branches crossing) but not at a fold (the tangent turns with it).

        The scale is smooth and never zero, so the test keeps a simple zero where one row alone
        vanishes: dividing by the row's own norm would make a row decoupled from the others
        (a transverse direction, ``[0 .. (mu - 1) .. 0]``) a sign of ``mu - 1``, a step the
        regula falsi cannot locate."""
        n = ev.F.size
        A = np.vstack([self.jacobian(ev), self._weights(n) * np.asarray(tangent, float)])
        A = A / np.sqrt(1.0 + np.sum(A * A, axis=1, keepdims=True))
        return float(np.linalg.det(A))

    # --- corrector ------------------------------------------------------------------------
    def correct(self, y_guess, y_k, tangent, h: float, limit: float = math.inf, step_tol: float | None = None):
        """Newton on the pseudo-arclength system from ``y_guess``: the point on the hyperplane
        ``tau^T W (y - y_k) = h``. Returns ``(y, evaluation, iterations)``; raises
        :class:`CorrectorFailed`, also when the iterate moves farther than ``limit`` (weighted
        norm) from ``y_guess`` (a corrector running off, which a shorter step would avoid).
        ``step_tol`` replaces the options' (``math.inf``: the residual alone decides, for a
        point at a branch point, where the bordered Jacobian is singular and Newton slow)."""
        o = self.options
        step_tol = o.step_tol if step_tol is None else step_tol
        y = np.array(y_guess, dtype=float)
        y0 = y.copy()
        last, r_prev = math.inf, math.inf
        for it in range(o.max_iterations + 1):
            try:
                ev = self._evaluate(y)
            except RuntimeError as err:
                raise CorrectorFailed(f"evaluation failed: {_last_line(err)}") from None
            G, J = self.augmented(ev, y, y_k, tangent, h)
            r = float(np.max(np.abs(G)))
            if it > 0 and last <= step_tol and (r <= o.tol or (r <= o.floor_tol and r > 0.5 * r_prev)):
                return y, ev, it
            r_prev = r
            if it == o.max_iterations:
                if step_tol == math.inf and r <= o.floor_tol:
                    return y, ev, it  # at a branch point Newton converges only linearly: the residual decides
                break
            try:
                dy = np.linalg.solve(J, -G)
            except np.linalg.LinAlgError:
                raise CorrectorFailed("singular bordered Jacobian") from None
            last = self.norm(dy)
            if not math.isfinite(last):
                raise CorrectorFailed("non-finite Newton step")
            y = y + dy
            if self.norm(y - y0) > limit:
                raise CorrectorFailed(f"the corrector moved {self.norm(y - y0):.3g} from the predictor, more than "
                                      f"{limit:.3g}")
        raise CorrectorFailed(f"no convergence in {o.max_iterations} Newton steps (|F| = {np.max(np.abs(G)):.2g})")

    def correct_at_parameter(self, y_guess, lam: float):
        """Newton on ``F(u, lam) = 0`` at fixed ``lam`` from ``y_guess`` (natural parameter).

        Returns ``(y, evaluation, iterations)``; raises :class:`CorrectorFailed`.
        """
        n = np.asarray(y_guess).size - 1
        e = np.zeros(n + 1)
        e[-1] = 1.0 / self.options.parameter_weight ** 2  # so that tau^T W y = lam
        y0 = np.array(y_guess, dtype=float)
        y0[-1] = lam
        ref = np.zeros(n + 1)
        return self.correct(y0, ref, e, lam)

    def start(self, u0, lam0: float, direction: float) -> ArcPoint:
        """The start: ``(u0, lam0)`` corrected at fixed ``lam0``, its tangent along ``sign(direction)`` in lam."""
        y0 = np.concatenate([np.asarray(u0, float).ravel(), [float(lam0)]])
        y, ev, _ = self.correct_at_parameter(y0, float(lam0))
        n = y.size - 1
        prev = np.zeros(n + 1)
        prev[-1] = math.copysign(1.0, direction) / self.options.parameter_weight ** 2
        return ArcPoint(y, self.tangent(ev, prev), ev, 0.0)

    def _angle(self, a, b) -> float:
        c = float(np.sum(self._weights(a.size - 1) * a * b)) / (self.norm(a) * self.norm(b))
        return math.acos(max(-1.0, min(1.0, c)))

    def step_from(self, point: ArcPoint, h: float, previous: ArcPoint | None = None) -> ArcPoint:
        """One predictor-corrector step of length ``h`` from ``point``; raises :class:`CorrectorFailed`."""
        tau = point.tangent
        if self.options.predictor == "secant" and previous is not None:
            sec = point.y - previous.y
            direction = sec / self.norm(sec)
        else:
            direction = tau
        y_pred = point.y + h * direction
        y, ev, it = self.correct(y_pred, point.y, tau, h, limit=CORRECTOR_LIMIT * h)
        new_tau = self.tangent(ev, tau)
        angle = self._angle(tau, new_tau)
        if angle > self.options.max_angle:
            raise CorrectorFailed(f"the tangent turned by {angle:.2f} rad > max_angle {self.options.max_angle:g}")
        return ArcPoint(y, new_tau, ev, point.arclength + h, it, h, angle)

    # --- the branch -----------------------------------------------------------------------
    def run(self, u0, lam0: float, lam_end: float, on_point=None) -> ArcResult:
        """Follow the branch from ``(u0, lam0)`` towards ``lam_end``.

        Parameters
        ----------
        u0 : array (n,)
            A guess of the solution at ``lam0`` (corrected first).
        lam0, lam_end : float
            The range; ``lam0 != lam_end``.
        on_point : callable, optional
            ``on_point(point)`` for every accepted point, in order (progress lines).

        Returns
        -------
        ArcResult
            Its outcome is FAILED when the start does not converge.
        """
        if not (math.isfinite(lam0) and math.isfinite(lam_end)) or lam0 == lam_end:
            raise ValueError(f"Arclength.run needs finite lam0 != lam_end, got {lam0!r}, {lam_end!r}")
        o = self.options
        self.evaluations = 0
        direction = math.copysign(1.0, lam_end - lam0)
        lo, hi = min(lam0, lam_end), max(lam0, lam_end)
        try:
            first = self.start(u0, lam0, direction)
        except CorrectorFailed as err:
            return ArcResult([], Outcome(Status.FAILED, f"the start does not converge: {err}"),
                             evaluations=self.evaluations)
        points = [first]
        if on_point:
            on_point(first)
        h, rejected, messages = o.step, 0, []
        outcome = None
        while outcome is None:
            if len(points) >= o.max_points:
                outcome = Outcome(Status.NOT_REACHED, f"{o.max_points} points (max_points) before the end of the range")
                break
            prev = points[-2] if len(points) > 1 else None
            try:
                new = self.step_from(points[-1], h, prev)
            except CorrectorFailed as err:
                rejected += 1
                messages.append(f"step {h:.3g} from point {len(points) - 1} rejected: {err}")
                if h <= o.min_step:
                    outcome = Outcome(Status.FAILED, f"the corrector fails at the smallest step {o.min_step:g} "
                                                     f"from lam = {points[-1].lam:.6g}: {err}")
                    break
                h = max(h / 2, o.min_step)
                continue
            lam = new.lam
            if (lam - lam_end) * direction > 0:  # passed the end: land on it
                end = self._land(points[-1], new, lam_end)
                if end is not None:
                    points.append(end)
                    if on_point:
                        on_point(end)
                outcome = Outcome(Status.OK) if end is not None else Outcome(
                    Status.OK, f"ended at lam = {points[-1].lam:.6g}, the last point inside (landing on "
                               f"lam_end = {lam_end:g} failed)")
                break
            if not lo - 1e-12 * max(1.0, abs(lo)) <= lam <= hi + 1e-12 * max(1.0, abs(hi)):
                points.append(new)
                if on_point:
                    on_point(new)
                outcome = Outcome(Status.NOT_REACHED, f"the branch turned back and left the range at lam = {lam:.6g}")
                break
            points.append(new)
            if on_point:
                on_point(new)
            h = min(self._next_step(h, new), o.max_step)
        return ArcResult(points, outcome, rejected, self.evaluations, messages)

    def _next_step(self, h: float, new: ArcPoint) -> float:
        """The step after ``new``: grown after a fast corrector, and scaled so that the tangent
        would turn by about ``ANGLE_TARGET max_angle`` (the curvature seen over the last step)."""
        o = self.options
        factor = o.grow if new.iterations <= o.fast_iterations else 1.0
        if new.angle > 0:
            factor = min(factor, max(0.5, ANGLE_TARGET * o.max_angle / new.angle))
        return max(h * factor, o.min_step)

    def _land(self, inside: ArcPoint, outside: ArcPoint, lam_end: float) -> ArcPoint | None:
        """The point at ``lam = lam_end`` between a point inside the range and one past it."""
        a, b = inside.lam, outside.lam
        w = (lam_end - a) / (b - a)
        guess = inside.y + w * (outside.y - inside.y)
        try:
            y, ev, it = self.correct_at_parameter(guess, lam_end)
            tau = self.tangent(ev, inside.tangent)
        except (CorrectorFailed, np.linalg.LinAlgError):
            return None
        h = self.norm(y - inside.y)
        return ArcPoint(y, tau, ev, inside.arclength + h, it, h)


def _last_line(err) -> str:
    lines = str(err).strip().splitlines()
    return lines[-1] if lines else type(err).__name__
