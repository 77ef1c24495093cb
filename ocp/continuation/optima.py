"""Continuation of stiffness optima over C_in: the KKT point of max PL s.t. L >= min_lift followed.

A branch starts from an optimum (a *seed*, found by the multi-start of
:meth:`ocp.optimize.stiffness.StiffnessOptimizer.optimize`) and is followed in C_in by warm-started
NLP solves, one per step, each verified by the optimizer's own checks:

- :func:`follow` walks from the seed through the C_in asked for (``targets``, landed on exactly),
  below and above it, with step control: a step is *accepted* when its warm start converged to a
  feasible point (``Status.OK``), the checks passed (stable, reached from rest) and no free
  stiffness moved by more than ``OptimaOptions.jump_rtol`` (relative) from the last point; then
  the step grows by ``growth`` (to at most ``max_step``). A step that *failed* (no convergence,
  L < min_lift), was *rejected* by the checks or *jumped* (another basin) is halved and retried
  from the same point; below ``min_step`` that side of the branch ends, the last trial saying why
  (:class:`BranchEnd`). With ``OptimaOptions.follow_rejected`` a KKT point the checks turn down is
  kept as an unverified point (after the halving has located where the checks stop passing), so
  a branch is followed past its loss of stability.
- A *polished* point (the multi-start's polish, ``StiffnessOptions.polish_starts``: the best
  wingbeat reached from rest beside a KKT point the checks turned down, itself no KKT point) is
  followed by polishing, with the same step control: at the new C_in the stepper polishes from
  the point's stiffnesses (``stepper.polish``), also tries the NLP step from the point's
  collocation orbit (the rejected KKT point beside it) and, when the checks turn that step's
  candidate down, polishes beside it too; the accepted one of highest PL is kept (a polished
  branch is not followed past the checks). Each point records how it was found (:class:`Found`).
  A stepper without ``polish`` does not follow a polished seed (nor any seed that is no KKT point).
- Each point records C_in, the stiffnesses, PL, L, its active set (:class:`Constraint`: the lift
  bound, the amplitude bounds ``ocp.optimize.checks.amplitude_active`` reports, stiffness bounds),
  max |mu|, whether it was verified and the Ipopt solves spent reaching it; where the active set
  differs from the previous point's, the point carries the :class:`ActiveSetChange` records
  (bracketed by the two C_in, to the step's resolution: not located further).
- :func:`crossings` gives where two branches' PL cross, by linear interpolation of each branch
  between its points (exact for branches linear in C_in).
- :func:`follow_category` is ``--strategy continuation`` of ``studies.category_a/b``: the first
  C_in by the multi-start, the rest followed; where a branch ends before the last C_in, the
  multi-start seeds a new branch at the first C_in not reached, and a seed in another basin
  (or one below which a C_in has no optimum) is followed back down too, past the range of the
  branches before it: at each C_in the best point of any branch is the row, and the crossings
  of every pair of branches are reported.

The optimizer is reached through a *stepper* (:class:`CollocationStepper` for the real model;
the tests use closed-form fakes): ``seed(C_in, case, previous) -> Candidate`` (the multi-start,
with the nearest verified points of the branches so far as continuation starts),
``step(C_in, start: OptimumPoint) -> Candidate`` (one warm-started solve, verified),
optionally ``polish(C_in, origin, near) -> Candidate`` (the best wingbeat reached from rest at
C_in beside ``origin``'s stiffnesses, verified; ``near``: the NLP step at C_in whose collocation
orbit the record keeps, or None) and ``finish(rows) -> rows`` (the shooting refinement of the
reported rows).

Units: C_in, the stiffnesses, L are dimensionless; PL in s/m.
"""
from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ocp.status import Outcome, Status
from ocp.verification import relative_gap

STIFFNESSES = ("k_s", "k_r", "k_d")


# --- options and records -----------------------------------------------------------------
@dataclass(frozen=True)
class OptimaOptions:
    """Step control of :func:`follow`.

    Attributes
    ----------
    initial_step : float or None
        First C_in step tried from the seed on each side [-]; None: the distance to the first
        target on that side (capped by ``max_step``).
    max_step : float
        Largest C_in step [-] (steps are also cut to land on every target).
    min_step : float
        A step halved below this ends that side of the branch [-].
    growth, shrink : float
        Factor of the step after an accepted (> 1) and after a refused (< 1) step.
    jump_rtol : float
        A verified point whose free stiffnesses differ from the last point's by more than this
        (relative, the largest over k_s, k_r, k_d) is another basin, not the branch: the step is
        refused as *jumped*. Category B's two basins differ 100-fold in k_d; along one basin the
        optima move by at most ~20 % per unit C_in (Table IV's C_in spacing is 2).
    max_trials : int
        Steps tried per branch side at most.
    bound_rtol : float
        A stiffness within this relative distance of a bound counts as at it (active) [-].
    follow_rejected : bool
        Keep following a KKT point the checks turn down (converged, feasible, but unstable or
        not reached from rest) as an *unverified* point instead of refusing the step: so a
        branch is followed past where it loses stability, e.g. past a rival's range. Such
        points are never a study's row, and do not count as covering their C_in. Where a
        verified branch first meets a rejection, the step is still halved down to
        ``min_step`` (so that place is located as closely as an end), then the rejected point
        is taken.
    """

    initial_step: float | None = None
    max_step: float = math.inf
    min_step: float = 0.1
    growth: float = 1.5
    shrink: float = 0.5
    jump_rtol: float = 0.25
    max_trials: int = 60
    bound_rtol: float = 1e-6
    follow_rejected: bool = False

    def __post_init__(self):
        if not (self.min_step > 0 and self.max_step >= self.min_step):
            raise ValueError(f"OptimaOptions: need 0 < min_step <= max_step, got {self.min_step}, {self.max_step}")
        if self.initial_step is not None and not self.initial_step > 0:
            raise ValueError(f"OptimaOptions.initial_step must be > 0 or None, got {self.initial_step}")
        if not (self.growth >= 1 and 0 < self.shrink < 1):
            raise ValueError(f"OptimaOptions: need growth >= 1 and 0 < shrink < 1, got {self.growth}, {self.shrink}")
        if not (self.jump_rtol > 0 and self.max_trials >= 1):
            raise ValueError("OptimaOptions: jump_rtol must be > 0 and max_trials >= 1")


class ConstraintKind(enum.Enum):
    """What kind of inequality of the optimization problem is active."""

    LIFT = "lift"                # L >= min_lift binds
    AMPLITUDE = "amplitude"      # an angle's half peak-to-peak amplitude at its bound
    LOWER = "lower bound"        # a stiffness at its lower bound
    UPPER = "upper bound"        # a stiffness at its upper bound


@dataclass(frozen=True)
class Constraint:
    """One active inequality: its kind and what it acts on ("L", an angle "phi", a stiffness "k_d")."""

    kind: ConstraintKind
    name: str

    def __str__(self) -> str:
        if self.kind is ConstraintKind.LIFT:
            return "L >= min_lift"
        if self.kind is ConstraintKind.AMPLITUDE:
            return f"{self.name} amplitude bound"
        return f"{self.name} {self.kind.value}"


def lift_constraint() -> Constraint:
    return Constraint(ConstraintKind.LIFT, "L")


def _sorted(constraints) -> tuple:
    order = list(ConstraintKind)
    return tuple(sorted(constraints, key=lambda c: (order.index(c.kind), c.name)))


@dataclass(frozen=True)
class ActiveSetChange:
    """A constraint that became active (``active``) or inactive between two points of a branch.

    ``bracket``: (C_in of the point before, C_in of the point where it is first seen), in the
    order the branch was walked; the change lies between them (to the step's resolution).
    """

    constraint: Constraint
    active: bool
    bracket: tuple

    def __str__(self) -> str:
        what = "becomes active" if self.active else "stops binding"
        return f"{self.constraint} {what} between C_in = {self.bracket[0]:.6g} and {self.bracket[1]:.6g}"


@dataclass(frozen=True)
class Candidate:
    """What a stepper returns for one C_in: a verified optimum, or why not.

    Attributes
    ----------
    C_in : float
    outcome : ocp.status.Outcome
        ``OK``: converged to a feasible point that passed the checks; ``FAILED``: no
        convergence or L < min_lift (the reason says which); ``REJECTED``: converged and feasible
        but turned down by the checks (unstable, not reached from rest; the reason says why);
        ``INFEASIBLE``: a seed whose best attainable L is below min_lift.
    stiffness : dict
        k_s, k_r, k_d [-] (nan when none was found).
    PL, L : float
        [s/m], [-].
    active : frozenset of Constraint
    max_floquet_modulus : float
    verified : bool
        The checks ran and accepted it.
    ipopt_solves : int
        Ipopt solves it took (kept and discarded).
    followable : bool
        It is a KKT point of the NLP, which a warm start can follow (False: e.g. the multi-start's
        polish, a wingbeat beside a rejected KKT point, ``StiffnessOptions.polish_starts``).
    polished : bool
        It is such a polish: :func:`follow` follows it by polish steps (``stepper.polish``).
    payload : Any
        The stepper's own record (an ``OptimumResult`` for :class:`CollocationStepper`): the
        warm start of the next step, the row of a study. Not compared.
    """

    C_in: float
    outcome: Outcome
    stiffness: dict
    PL: float = math.nan
    L: float = math.nan
    active: frozenset = frozenset()
    max_floquet_modulus: float = math.nan
    verified: bool = False
    ipopt_solves: int = 0
    followable: bool = True
    polished: bool = False
    # Any: the stepper's own record, passed through untouched (None: it has none)
    payload: Any = field(default=None, compare=False, repr=False)


class Found(enum.Enum):
    """How a point of a branch was found: the optimum of an NLP solve (the seed's multi-start, a
    warm-started step) or a polish (the multi-start's, or a polish step from a polished point)."""

    NLP = "NLP step"
    POLISH = "polish"


class StepVerdict(enum.Enum):
    """What became of one step of :func:`follow`."""

    ACCEPTED = "accepted"
    UNVERIFIED = "followed unverified"  # rejected by the checks, kept (OptimaOptions.follow_rejected)
    FAILED = "failed"        # the warm start did not converge to a feasible point
    REJECTED = "rejected"    # converged, turned down by the checks
    JUMPED = "jumped"        # verified, but in another basin (stiffnesses moved > jump_rtol)


@dataclass(frozen=True)
class StepTrial:
    """One step tried: from ``C_from`` (the last accepted point) to ``C_in``, its verdict and why.

    ``found``: how the point it gave was found (None when refused). From a polished point ``why``
    says what each try gave (the NLP step, the polishes), also when accepted.
    """

    C_from: float
    C_in: float
    verdict: StepVerdict
    why: str
    ipopt_solves: int
    found: Found | None = None

    @property
    def step(self) -> float:
        return self.C_in - self.C_from


@dataclass(frozen=True)
class OptimumPoint:
    """One verified optimum on a branch.

    Attributes
    ----------
    C_in, k_s, k_r, k_d, PL, L, max_floquet_modulus : float
    active : tuple of Constraint
        Its active set, in a fixed order.
    verified : bool
        The checks accepted it (False: followed past them, ``OptimaOptions.follow_rejected``).
    verdict : str
        "accepted", or the checks' "rejected: <why>".
    ipopt_solves : int
        Ipopt solves spent reaching it: its own and those of the refused trials since the point
        before it (the seed's: its multi-start's).
    step : float
        The C_in step that reached it (signed; 0 for the seed).
    seed : bool
    target : bool
        A C_in the caller asked for (a row of the study).
    changes : tuple of ActiveSetChange
        How its active set differs from the point before it on its side of the seed.
    found : Found
        An NLP optimum or a polish (the seed: what its multi-start reported). A polish's active
        set is that of its CVODES orbit: the search's constraints hold on the RK4 transient, so
        a binding one may read as inactive there.
    payload : Any
        The stepper's record, its candidate's ``payload`` (not compared).
    """

    C_in: float
    k_s: float
    k_r: float
    k_d: float
    PL: float
    L: float
    active: tuple
    max_floquet_modulus: float
    verified: bool
    ipopt_solves: int
    verdict: str = "accepted"
    step: float = 0.0
    seed: bool = False
    target: bool = False
    changes: tuple = ()
    found: Found = Found.NLP
    # Any: the stepper's own record, passed through untouched (None: it has none)
    payload: Any = field(default=None, compare=False, repr=False)

    @property
    def polished(self) -> bool:
        return self.found is Found.POLISH

    @property
    def lift_active(self) -> bool:
        return any(c.kind is ConstraintKind.LIFT for c in self.active)

    @property
    def active_bounds(self) -> tuple:
        """The angles whose amplitude bound is active."""
        return tuple(c.name for c in self.active if c.kind is ConstraintKind.AMPLITUDE)

    @property
    def stiffness(self) -> dict:
        return dict(k_s=self.k_s, k_r=self.k_r, k_d=self.k_d)


class EndReason(enum.Enum):
    """Why one side of a branch stopped."""

    COVERED = "covered"            # every target on that side reached
    MIN_STEP = "minimum step"      # the step was halved below min_step; the last trial says why
    MAX_TRIALS = "too many trials"
    NOT_FOLLOWABLE = "not a KKT point"  # no KKT point of the NLP, and no polish step to follow it by


@dataclass(frozen=True)
class BranchEnd:
    """One side of a branch (``direction`` -1: towards smaller C_in, +1: larger).

    ``C_in``: the last point reached on that side; ``outcome``: OK when covered, else the last
    refused trial's kind (FAILED or REJECTED; a jump is FAILED) with its reason; ``tried``: that
    trial's C_in (nan when covered).
    """

    direction: int
    reason: EndReason
    C_in: float
    outcome: Outcome
    tried: float = math.nan

    def __str__(self) -> str:
        if self.reason is EndReason.COVERED:
            return f"covered to C_in = {self.C_in:.6g}"
        if self.reason is EndReason.NOT_FOLLOWABLE:
            return f"not followed from C_in = {self.C_in:.6g} ({self.outcome.reason})"
        return (f"ends at C_in = {self.C_in:.6g} ({self.reason.value}; next tried C_in = {self.tried:.6g}: "
                f"{self.outcome})")


@dataclass(frozen=True)
class OptimumBranch:
    """A followed optimum: its points by increasing C_in, the trials, and how each side ended.

    ``ends``: one :class:`BranchEnd` per side that had targets (direction -1 first).
    """

    name: str
    seed_C_in: float
    points: tuple
    trials: tuple
    ends: tuple
    seed_solves: int = 0

    @property
    def c_ins(self) -> np.ndarray:
        return np.array([p.C_in for p in self.points], float)

    @property
    def pls(self) -> np.ndarray:
        return np.array([p.PL for p in self.points], float)

    @property
    def c_range(self) -> tuple:
        c = self.c_ins
        return (float(c.min()), float(c.max())) if c.size else (math.nan, math.nan)

    @property
    def ipopt_solves(self) -> int:
        """Every Ipopt solve of the branch: its seed's multi-start and every trial."""
        return self.seed_solves + sum(t.ipopt_solves for t in self.trials)

    @property
    def seed(self) -> OptimumPoint | None:
        return next((p for p in self.points if p.seed), None)

    @property
    def changes(self) -> tuple:
        return tuple(c for p in self.points for c in p.changes)

    def at(self, C_in: float, rtol: float = 1e-12, verified: bool = False) -> OptimumPoint | None:
        """The branch's point at ``C_in`` (to ``rtol``; with ``verified``, only a verified one), or None."""
        return next((p for p in self.points if abs(p.C_in - C_in) <= rtol * max(1.0, abs(C_in))
                     and (p.verified or not verified)), None)

    @property
    def verification_changes(self) -> tuple:
        """``(C_in before, C_in after, verified after)`` wherever consecutive points (by C_in)
        differ in ``verified``: where the followed KKT point loses (or regains) stability or
        reachability from rest."""
        return tuple((a.C_in, b.C_in, b.verified) for a, b in zip(self.points, self.points[1:])
                     if a.verified != b.verified)

    def pl(self, C_in) -> np.ndarray:
        """PL linearly interpolated between the points [s/m]; nan outside the branch's range."""
        c, v = self.c_ins, self.pls
        x = np.asarray(C_in, float)
        if not c.size:
            return np.full(x.shape, math.nan)
        y = np.interp(x, c, v)
        return np.where((x < c[0]) | (x > c[-1]), math.nan, y)

    def end(self, direction: int) -> BranchEnd | None:
        return next((e for e in self.ends if e.direction == direction), None)

    def rows(self) -> list[dict]:
        """One dict per point (``branches.csv``): branch, point, C_in, stiffnesses, PL, L,
        lift_active, active_bounds and active_set (";"-joined), changes, max_floquet_modulus,
        verified, verdict, found (:class:`Found`'s value), ipopt_solves, step, seed, target, end (the end of the side this point closes)."""
        rows = []
        first, last = 0, len(self.points) - 1
        for i, p in enumerate(self.points):
            ends = [e for e in self.ends if (e.direction < 0 and i == first) or (e.direction > 0 and i == last)]
            rows.append(dict(branch=self.name, point=i, C_in=p.C_in, k_s=p.k_s, k_r=p.k_r, k_d=p.k_d, PL=p.PL,
                             L=p.L, lift_active=p.lift_active, active_bounds=";".join(p.active_bounds),
                             active_set="; ".join(str(c) for c in p.active),
                             changes="; ".join(str(c) for c in p.changes),
                             max_floquet_modulus=p.max_floquet_modulus, verified=p.verified, verdict=p.verdict,
                             found=p.found.value, ipopt_solves=p.ipopt_solves, step=p.step, seed=p.seed, target=p.target,
                             end="; ".join(str(e) for e in ends)))
        return rows


@dataclass(frozen=True)
class Crossing:
    """Where the PL of two branches cross: ``C_in`` (interpolated) and PL there; ``bracket`` the
    C_in on either side between which the difference changes sign; ``above`` the branch with the
    higher PL above the crossing; ``verified``: every point of both branches from the last one at
    or below the bracket to the first one at or above it is verified (else the crossing involves
    an orbit the checks turned down)."""

    C_in: float
    PL: float
    first: str
    second: str
    bracket: tuple
    above: str
    verified: bool = True

    def __str__(self) -> str:
        below = self.second if self.above == self.first else self.first
        return (f"{self.first} and {self.second} cross at C_in = {self.C_in:.6g} (PL = {self.PL:.6g}): "
                f"{below} higher below, {self.above} above" + ("" if self.verified else " (unverified points)"))


# --- following ---------------------------------------------------------------------------
def point_of(c: Candidate, *, step: float = 0.0, seed: bool = False, target: bool = False, solves: int | None = None,
             changes: tuple = ()) -> OptimumPoint:
    """An :class:`OptimumPoint` from an accepted (or, unverified, a rejected) candidate (a polish
    when ``c.polished``)."""
    k = {n: float(c.stiffness.get(n, math.nan)) for n in STIFFNESSES}
    verified = bool(c.verified) and c.outcome.ok
    return OptimumPoint(C_in=float(c.C_in), **k, PL=float(c.PL), L=float(c.L), active=_sorted(c.active),
                        max_floquet_modulus=float(c.max_floquet_modulus), verified=verified,
                        verdict="accepted" if verified else str(c.outcome),
                        ipopt_solves=int(c.ipopt_solves if solves is None else solves), step=float(step), seed=seed,
                        target=target, changes=tuple(changes), found=Found.POLISH if c.polished else Found.NLP,
                        payload=c.payload)


def stiffness_gap(new: dict, ref: dict) -> float:
    """Largest change of k_s, k_r, k_d from ``ref`` to ``new``, relative to ``ref``'s [-] (names
    absent or not finite in either are skipped; 0 when none is left)."""
    pairs = ((new.get(n, math.nan), ref.get(n, math.nan)) for n in STIFFNESSES)
    return max((relative_gap(x, y) for x, y in pairs if math.isfinite(x) and math.isfinite(y)), default=0.0)


def _judge(c: Candidate, last: OptimumPoint, options: OptimaOptions) -> tuple[StepVerdict, str]:
    rejected = c.outcome.status is Status.REJECTED
    if rejected and (not options.follow_rejected or c.payload is None):
        return StepVerdict.REJECTED, c.outcome.reason
    if not c.outcome.ok and not rejected:
        return StepVerdict.FAILED, c.outcome.reason or str(c.outcome)
    gap = stiffness_gap(c.stiffness, last.stiffness)
    if gap > options.jump_rtol:
        moved = ", ".join(f"{n} {last.stiffness[n]:.4g} -> {c.stiffness[n]:.4g}" for n in STIFFNESSES
                          if stiffness_gap({n: c.stiffness[n]}, {n: last.stiffness[n]}) > options.jump_rtol)
        return StepVerdict.JUMPED, f"stiffnesses moved by {gap:.3g} > jump_rtol {options.jump_rtol:g} ({moved})"
    if rejected:
        return StepVerdict.UNVERIFIED, c.outcome.reason
    return StepVerdict.ACCEPTED, ""


def _changes(before: OptimumPoint, after_active, c_from: float, c_to: float) -> tuple:
    old, new = set(before.active), set(after_active)
    return tuple([ActiveSetChange(c, True, (c_from, c_to)) for c in _sorted(new - old)]
                 + [ActiveSetChange(c, False, (c_from, c_to)) for c in _sorted(old - new)])


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-12 * max(1.0, abs(a), abs(b))


def _followed_by_polish(stepper, point) -> bool:
    return point.polished and callable(getattr(stepper, "polish", None))


def _trial(stepper, C: float, last: OptimumPoint, options: OptimaOptions):
    """One step from ``last`` to ``C``: ``(candidate, verdict, why, found, ipopt_solves)``, the
    candidate the one kept (or, refused, the last one tried).

    From a KKT point: the NLP step, judged by :func:`_judge`. From a polished point (and a
    stepper that polishes): the NLP step from its collocation orbit, a polish beside that step's
    candidate when the checks turn it down, and a polish from ``last``'s stiffnesses; each is
    judged (as without ``follow_rejected``: a polish is no KKT point to follow past the checks),
    and the accepted one of highest PL is kept. Refused, the verdict is *jumped* when one of
    them was verified in another basin, else the polish from ``last``'s (the branch's own step).
    """
    c = stepper.step(C, last)
    if not _followed_by_polish(stepper, last):
        verdict, why = _judge(c, last, options)
        return c, verdict, why, Found.NLP, int(c.ipopt_solves)
    strict = replace(options, follow_rejected=False)
    tries = [("NLP step", c)]
    # the collocation orbit a polish record keeps (the next NLP step's warm start): this step's,
    # unless it converged in another basin
    near = c if c.payload is not None and stiffness_gap(c.stiffness, last.stiffness) <= options.jump_rtol else None
    if c.outcome.status is Status.REJECTED and c.payload is not None:
        tries.append(("polish beside its candidate", stepper.polish(C, c, c)))
    tries.append((f"polish from C_in = {last.C_in:.6g}", stepper.polish(C, last, near)))
    judged = [(name, t, *_judge(t, last, strict)) for name, t in tries]
    solves = sum(int(t.ipopt_solves) for _, t in tries)
    said = "; ".join(f"{name}: " + (f"PL {t.PL:.6g}" if v is StepVerdict.ACCEPTED
                                     else v.value + (f" ({w})" if w else "")) for name, t, v, w in judged)
    ok = [j for j in judged if j[2] is StepVerdict.ACCEPTED]
    if ok:
        name, t, v, _ = max(ok, key=lambda j: j[1].PL)
        return t, v, f"{name} kept ({said})", Found.POLISH if t.polished else Found.NLP, solves
    verdict = StepVerdict.JUMPED if any(j[2] is StepVerdict.JUMPED for j in judged) else judged[-1][2]
    return judged[-1][1], verdict, said, None, solves


def _walk(stepper, seed_point: OptimumPoint, targets: list, direction: int, options: OptimaOptions, say):
    """Follow one side: returns (points in walking order without the seed, trials, BranchEnd)."""
    points, trials = [], []
    last = seed_point
    remaining = list(targets)
    first = abs(remaining[0] - last.C_in)
    h = min(options.initial_step if options.initial_step is not None else first, options.max_step)
    spent = 0
    while remaining:
        if len(trials) >= options.max_trials:
            return points, trials, BranchEnd(direction, EndReason.MAX_TRIALS, last.C_in,
                                             Outcome(Status.FAILED, f"{options.max_trials} trials"), math.nan)
        nxt = remaining[0]
        dist = abs(nxt - last.C_in)
        lands = h >= dist
        C = nxt if lands else last.C_in + direction * h
        c, verdict, why, found, solves = _trial(stepper, C, last, options)
        locate = abs(C - last.C_in) * options.shrink >= options.min_step
        if verdict is StepVerdict.UNVERIFIED and last.verified and locate:
            # where the KKT point stops passing the checks is located as a branch end would be:
            # the step is halved until the next halving would fall below min_step
            verdict, why = StepVerdict.REJECTED, why + " (locating where the checks stop passing)"
        kept = verdict in (StepVerdict.ACCEPTED, StepVerdict.UNVERIFIED)
        trials.append(StepTrial(last.C_in, C, verdict, why, solves, found if kept else None))
        spent += solves
        say(f"  C_in {last.C_in:.6g} -> {C:.6g}: {verdict.value}" + (f" by {found.value}" if kept else "")
            + (f" ({why})" if why else "")
            + (f"; PL = {c.PL:.6g}, L = {c.L:.6g}, k = {c.stiffness.get('k_s', math.nan):.5g}, "
               f"{c.stiffness.get('k_r', math.nan):.5g}, {c.stiffness.get('k_d', math.nan):.5g}"
               if verdict in (StepVerdict.ACCEPTED, StepVerdict.UNVERIFIED) else ""))
        if kept:
            p = point_of(c, step=C - last.C_in, target=lands, solves=spent,
                         changes=_changes(last, c.active, last.C_in, C))
            for ch in p.changes:
                say(f"  active set: {ch}")
            points.append(p)
            last, spent = p, 0
            if lands:
                remaining.pop(0)
            h = min(h * options.growth, options.max_step)
            continue
        h = abs(C - last.C_in) * options.shrink  # half the step refused (it may have been cut to a target)
        if h < options.min_step:
            kind = Status.REJECTED if verdict is StepVerdict.REJECTED else Status.FAILED
            reason = f"{verdict.value}: {why}" if verdict is StepVerdict.JUMPED else why
            return points, trials, BranchEnd(direction, EndReason.MIN_STEP, last.C_in, Outcome(kind, reason), C)
    return points, trials, BranchEnd(direction, EndReason.COVERED, last.C_in, Outcome(Status.OK), math.nan)


def follow(stepper, seed: Candidate, targets, options: OptimaOptions | None = None, name: str = "branch",
           progress=None) -> OptimumBranch:
    """Follow the optimum ``seed`` through ``targets`` (C_in below and above the seed's).

    Parameters
    ----------
    stepper : CollocationStepper, or any object with the methods it uses
        ``step(C_in, start: OptimumPoint) -> Candidate``: one warm-started solve from ``start``,
        verified; optionally ``polish(C_in, origin, near) -> Candidate``, which follows a
        polished seed (see the module docstring).
    seed : Candidate
        An accepted optimum (``seed.outcome.ok``), e.g. of the multi-start (a polish when
        ``seed.polished``: followed by polish steps).
    targets : iterable of float
        C_in to land on; those below the seed's are walked down to, those above up to (a target
        equal to the seed's is the seed).
    options : OptimaOptions, optional
    name : str
        The branch's name in its records.
    progress : callable, optional
        ``progress(line)`` after every trial.

    Returns
    -------
    OptimumBranch
        Points by increasing C_in (the seed among them, ``seed=True``), every trial in the order
        tried (the lower side first), one end per side that had targets.

    Raises
    ------
    ValueError
        The seed is not an accepted optimum.
    """
    options = options or OptimaOptions()
    say = progress or (lambda line: None)
    if not seed.outcome.ok:
        raise ValueError(f"follow needs an optimum to start from; the seed at C_in = {seed.C_in:g} is {seed.outcome}")
    targets = sorted({float(t) for t in targets})
    s = point_of(seed, seed=True, target=any(_close(t, seed.C_in) for t in targets))
    below = [t for t in reversed(targets) if t < seed.C_in and not _close(t, seed.C_in)]
    above = [t for t in targets if t > seed.C_in and not _close(t, seed.C_in)]
    points, trials, ends = [s], [], []
    for direction, side in ((-1, below), (+1, above)):
        if not side:
            continue
        if not seed.followable and not _followed_by_polish(stepper, s):
            ends.append(BranchEnd(direction, EndReason.NOT_FOLLOWABLE, s.C_in,
                                  Outcome(Status.FAILED, "the seed is no KKT point of the NLP (a polish)")))
            continue
        say(f"{name}: following from C_in = {seed.C_in:g} {'down' if direction < 0 else 'up'} to {side[-1]:g}")
        pts, tr, end = _walk(stepper, s, side, direction, options, say)
        say(f"{name}: {end}")
        points = (pts[::-1] + points) if direction < 0 else (points + pts)
        trials += tr
        ends.append(end)
    return OptimumBranch(name=name, seed_C_in=float(seed.C_in), points=tuple(points), trials=tuple(trials),
                         ends=tuple(ends), seed_solves=int(seed.ipopt_solves))


# --- rival branches ------------------------------------------------------------------------
def crossings(a: OptimumBranch, b: OptimumBranch) -> tuple:
    """Where the PL of branches ``a`` and ``b`` cross over the C_in range both cover.

    Each branch's PL is interpolated linearly between its points; the difference is evaluated
    at every point of either branch in the common range, and each sign change located by
    linear interpolation (a zero at a point is that point). Exact when both are linear
    between their points.

    Returns
    -------
    tuple of Crossing
        By increasing C_in (empty when the ranges do not overlap or the PL do not cross).
    """
    lo, hi = max(a.c_range[0], b.c_range[0]), min(a.c_range[1], b.c_range[1])
    if not (lo <= hi):
        return ()
    c = np.unique(np.concatenate([a.c_ins, b.c_ins, [lo, hi]]))
    c = c[(c >= lo) & (c <= hi)]
    d = a.pl(c) - b.pl(c)
    out = []
    prev = None  # (index, sign) of the last point with a nonzero difference
    for i in range(len(c)):
        if not np.isfinite(d[i]) or d[i] == 0:
            continue
        sgn = np.sign(d[i])
        if prev is not None and sgn != prev[1]:
            j = prev[0]
            zeros = [k for k in range(j + 1, i) if d[k] == 0]
            if zeros:
                x = float(c[zeros[0]])
            else:
                x = float(c[j] + (c[i] - c[j]) * d[j] / (d[j] - d[i]))
            pl = float(a.pl(x))
            lo_b, hi_b = float(c[j]), float(c[i])
            out.append(Crossing(C_in=x, PL=pl, first=a.name, second=b.name, bracket=(lo_b, hi_b),
                                above=a.name if sgn > 0 else b.name,
                                verified=_verified_over(a, lo_b, hi_b) and _verified_over(b, lo_b, hi_b)))
        prev = (i, sgn)
    return tuple(out)


def _verified_over(branch: OptimumBranch, lo: float, hi: float) -> bool:
    """Whether the points of ``branch`` from the last at or below ``lo`` to the first at or above
    ``hi`` (those its PL is interpolated from over [lo, hi]) are all verified."""
    c = branch.c_ins
    i0 = int(np.searchsorted(c, lo, side="right")) - 1
    i1 = int(np.searchsorted(c, hi, side="left"))
    return all(p.verified for p in branch.points[max(i0, 0):min(i1, len(c) - 1) + 1])


# --- the study's strategy ------------------------------------------------------------------
@dataclass(frozen=True)
class CategoryContinuation:
    """``--strategy continuation`` of a category study (:func:`follow_category`).

    Attributes
    ----------
    c_ins : tuple of float
        The rows' C_in, in the order given.
    results : tuple
        One row per C_in (the stepper's records, refined by ``stepper.finish``): the best point
        of any branch at that C_in, or the failed seed there.
    chosen : tuple of str
        Which branch gave each row ("" for a failed seed's row).
    branches : tuple of OptimumBranch
    crossings : tuple of Crossing
        Of every pair of branches.
    failed_seeds : tuple of Candidate
        Multi-starts that gave no optimum to follow.
    wall_s : float
        Wall time of the whole strategy, refinement included [s].
    """

    c_ins: tuple
    results: tuple
    chosen: tuple
    branches: tuple
    crossings: tuple
    failed_seeds: tuple = ()
    wall_s: float = math.nan

    @property
    def ipopt_solves(self) -> int:
        """Ipopt solves of the seeds and the steps (not of the refinement)."""
        return sum(b.ipopt_solves for b in self.branches) + sum(c.ipopt_solves for c in self.failed_seeds)

    def rows(self) -> list[dict]:
        """``branches.csv``: every branch's :meth:`OptimumBranch.rows`, each with ``selected``
        (this point is the study's row at its C_in)."""
        # a branch has one point at a row's C_in at most (steps between targets stop short of them)
        return [{**r, "selected": any(_close(c, r["C_in"]) and n == b.name for c, n in zip(self.c_ins, self.chosen))}
                for b in self.branches for r in b.rows()]


def _check_c_ins(c_ins) -> list[float]:
    out = []
    for c in c_ins:
        try:
            v = float(c)
        except (TypeError, ValueError):
            raise ValueError(f"c_ins: C_in must be a number > 0, got {c!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"c_ins: C_in must be a finite number > 0, got {c!r}")
        out.append(v)
    if len(set(out)) != len(out):
        raise ValueError(f"c_ins: each C_in once, got {out}")
    return out


def follow_category(stepper, c_ins, cases=None, options: OptimaOptions | None = None,
                    progress=None) -> CategoryContinuation:
    """Optima at every C_in by continuation: the multi-start at the first C_in, the rest followed.

    In increasing C_in: the multi-start (``stepper.seed``; as ``optimize_category``'s forward pass
    it also starts from what is known, here the verified point nearest to its C_in of each branch
    so far) at the smallest C_in without a verified point is followed up through the larger ones;
    where its branch ends, the next multi-start is at the first C_in it did not reach. A seed
    after the first is also followed down through every smaller C_in when it lies in another
    basin than the branch that ended before it (stiffness gap above ``jump_rtol`` from that
    branch's last point) or when a smaller C_in has no point (a failed seed): so rival branches
    are each followed past the other's range. At each C_in the row is the verified point of
    highest PL among the branches there; the rows go through ``stepper.finish`` (the
    refinement) at the end.

    Parameters
    ----------
    stepper : CollocationStepper, or any object with the methods it uses
        ``seed(C_in, case, previous) -> Candidate`` (``previous``: payloads of verified points at other
        C_in, continuation starts of the multi-start), ``step(C_in, start) -> Candidate``,
        optionally ``polish(C_in, origin, near) -> Candidate`` (:func:`follow`), ``finish(rows) -> rows``.
    c_ins : sequence of float
        Finite, > 0, each once (any order: rows come back in this order).
    cases : sequence of str, optional
        Row names, one per C_in (passed to ``stepper.seed`` and ``stepper.case_of``).
    options : OptimaOptions, optional
    progress : callable, optional

    Raises
    ------
    ValueError
        Before any solve, for a bad ``c_ins`` or ``cases``.
    """
    tic = time.perf_counter()
    c_ins = _check_c_ins(c_ins)
    names = [None] * len(c_ins) if cases is None else [str(c) for c in cases]
    if len(names) != len(c_ins):
        raise ValueError(f"cases: {len(names)} name(s) for {len(c_ins)} C_in; give one per C_in")
    options = options or OptimaOptions()
    say = progress or (lambda line: None)
    case_of = dict(zip(c_ins, names))
    if hasattr(stepper, "cases"):
        stepper.cases = dict(case_of)
    grid = sorted(c_ins)
    branches, failed = [], []
    failed_at = {}

    def covered(C):  # by a verified point: an unverified one is no row
        return any(b.at(C, verified=True) is not None for b in branches)

    while True:
        todo = [C for C in grid if not covered(C) and C not in failed_at]
        if not todo:
            break
        C0 = todo[0]
        say(f"multi-start at C_in = {C0:g} ...")
        near = [min((p for p in b.points if p.verified), key=lambda p: abs(p.C_in - C0)) for b in branches
                 if any(p.verified for p in b.points)]
        seed = stepper.seed(C0, case_of[C0], tuple(p.payload for p in near))
        if not seed.outcome.ok:
            say(f"multi-start at C_in = {C0:g}: {seed.outcome}; the next C_in gets its own")
            failed.append(seed)
            failed_at[C0] = seed
            continue
        above = [C for C in grid if C > C0]
        below = []
        lower = [C for C in grid if C < C0]
        if lower:
            prev = branches[-1] if branches else None
            other_basin = prev is not None and stiffness_gap(point_of(seed).stiffness,
                                                             prev.points[-1].stiffness) > options.jump_rtol
            holes = any(not covered(C) for C in lower)
            if other_basin or holes:
                below = lower
        name = f"from C_in = {C0:g}" + (f" ({case_of[C0]})" if case_of[C0] else "")
        branches.append(follow(stepper, seed, below + [C0] + above, options, name, say))

    cross = tuple(x for i in range(len(branches)) for j in range(i + 1, len(branches))
                  for x in crossings(branches[i], branches[j]))
    for x in cross:
        say(f"crossing: {x}")
    rows, chosen = [], []
    for C in c_ins:
        pts = [(b, b.at(C, verified=True)) for b in branches if b.at(C, verified=True) is not None]
        if pts:
            b, p = max(pts, key=lambda bp: bp[1].PL)
            rows.append(p.payload)
            chosen.append(b.name)
        else:
            rows.append(failed_at[C].payload)
            chosen.append("")
    rows = list(stepper.finish(rows))
    return CategoryContinuation(c_ins=tuple(c_ins), results=tuple(rows), chosen=tuple(chosen),
                                branches=tuple(branches), crossings=cross, failed_seeds=tuple(failed),
                                wall_s=time.perf_counter() - tic)


# --- the real optimizer ----------------------------------------------------------------------
def attempt_solves(attempts) -> int:
    """Ipopt solves behind a list of ``ocp.optimize.solvers.Attempt``: each distinct kept and
    discarded ``PeriodicResult`` once (a verified attempt is a new record of the same solve)."""
    seen = set()
    for a in attempts:
        seen.add(id(a.result))
        seen.update(id(d) for d in a.discarded)
    return len(seen)


class CollocationStepper:
    """The stepper of :func:`follow` / :func:`follow_category` on a
    :class:`ocp.optimize.stiffness.StiffnessOptimizer`.

    - ``seed``: ``optimizer.optimize(problem, previous=..., case=case, refine=False)``, the multi-start;
    - ``step``: ONE max-PL Ipopt start at the new C_in warm-started from the last point's
      collocation orbit (``Start("max_PL", ..., "continuation(C)")`` through
      ``optimizer.solvers.attempt``; the max-L phase and the other starts of ``optimize`` are not
      run: the warm start is what follows the KKT point, where ``optimize`` would keep the best of
      several basins), then the optimizer's checks: the screening transient first where
      ``candidate_transient="rk4"`` (as the multi-start's candidates), then the checks of
      ``optimizer.record`` (Floquet, the CVODES transient from rest, the Fourier column), which
      makes the record as ``optimize`` makes its winner's;
    - ``polish``: ``optimizer.solvers.polish`` (``Checks.polish``: COBYLA on the RK4 transient
      from rest, then the exact CVODES orbit, verified) from a point's stiffnesses at the new
      C_in, recorded by ``optimizer.polished_record`` as ``optimize`` records its polish, beside
      the NLP step's collocation orbit;
    - ``finish``: ``optimizer.refine`` of the rows (``StiffnessOptions.refine``), as
      ``optimize_category`` does (a polish is refined already: left as it is).

    A followed row's ``extra`` has no ``max_L`` (no max-L solve is run); its ``starts`` names the
    warm start or the polish.

    Parameters
    ----------
    optimizer : StiffnessOptimizer
    cases : dict, optional
        C_in -> row name (default the problem's ``default_case``); :func:`follow_category` sets it.
    bound_rtol : float
        A stiffness within this relative distance of a bound is at it.
    """

    def __init__(self, optimizer, cases: dict | None = None, bound_rtol: float = OptimaOptions.bound_rtol):
        self.optimizer = optimizer
        self.cases = dict(cases or {})
        self.bound_rtol = float(bound_rtol)

    def case_of(self, C_in: float) -> str:
        for c, name in self.cases.items():
            if name and _close(c, C_in):
                return name
        return self.optimizer.problem(C_in).default_case

    # the active set of a result of this optimizer
    def active(self, res) -> frozenset:
        from ocp.optimize.checks import amplitude_active

        opt = self.optimizer
        out = set()
        if res.extra.get("lift_active"):
            out.add(lift_constraint())
        pr = res.extra.get("periodic")
        if res.extra.get("polished") is True:
            # a polish is no point of the NLP: its amplitudes are those of its CVODES orbit
            orbit = res.extra.get("refined_periodic")
            ext = dict(getattr(orbit, "extremes", None) or {})
            out.update(Constraint(ConstraintKind.AMPLITUDE, a)
                       for a in amplitude_active(ext, opt.solvers.amplitude_bounds))
        elif pr is not None and getattr(pr, "w", None) is not None and np.size(pr.w):
            try:
                angles = opt.solvers.active_amplitudes(res.extra.get("objective", "max_PL"), pr)
            except (RuntimeError, ValueError, KeyError, IndexError):
                angles = ()
            out.update(Constraint(ConstraintKind.AMPLITUDE, a) for a in angles)
        t = opt.template
        for n in t.free:
            v = getattr(res, n)
            lo, hi = t.bounds[n]
            if math.isfinite(v) and abs(v - lo) <= self.bound_rtol * max(abs(lo), 1e-300):
                out.add(Constraint(ConstraintKind.LOWER, n))
            if math.isfinite(v) and abs(v - hi) <= self.bound_rtol * abs(hi):
                out.add(Constraint(ConstraintKind.UPPER, n))
        return frozenset(out)

    def candidate(self, res, solves: int, outcome: Outcome | None = None) -> Candidate:
        """A :class:`Candidate` of an ``OptimumResult`` of this optimizer."""
        v = res.extra.get("verification")
        verified = v is not None and bool(v.accepted)
        if outcome is None:
            kind = Status.parse(res.status)
            if res.success and verified:
                outcome = Outcome(Status.OK)
            elif v is not None and not v.accepted:
                said = Outcome.parse(v.verdict)  # "rejected: <why>"
                outcome = Outcome(Status.REJECTED, said.reason if said is not None else v.verdict)
            else:
                outcome = Outcome.parse(res.status) or Outcome(kind or Status.FAILED, res.status)
                if outcome.ok:  # ok but never verified: not a point to follow
                    outcome = Outcome(Status.FAILED, "not verified")
        # a rejected one is a KKT point too: its active set is known (OptimaOptions.follow_rejected)
        known = outcome.ok or outcome.status is Status.REJECTED
        # a polish (StiffnessOptions.polish_starts) is reported beside the NLP's rejected KKT point:
        # a warm start from the result's collocation orbit follows that rejected point, not the
        # polish (follow polishes from it too)
        polished = res.extra.get("polished") is True
        return Candidate(C_in=float(res.C_in), outcome=outcome, followable=not polished, polished=polished,
                         stiffness=dict(k_s=res.k_s, k_r=res.k_r, k_d=res.k_d), PL=res.PL, L=res.L,
                         active=self.active(res) if known else frozenset(),
                         max_floquet_modulus=res.max_floquet_modulus, verified=verified, ipopt_solves=int(solves),
                         payload=res)

    def seed(self, C_in: float, case: str | None = None, previous=()) -> Candidate:
        """The multi-start at ``C_in`` (unrefined), ``previous`` (results of this optimizer at other
        C_in) its continuation starts."""
        opt = self.optimizer
        try:
            res = opt.optimize(opt.problem(C_in), previous=list(previous), case=case or self.case_of(C_in),
                               refine=False)
        except (RuntimeError, ValueError) as err:
            from ocp.optimize.problem import OptimumResult
            from ocp.optimize.stiffness import METHOD
            p = opt.problem(C_in)
            res = OptimumResult(case=case or p.default_case, category=p.category, C_in=float(C_in), method=METHOD,
                                status=f"failed: {err}", message=str(err))
        solves = attempt_solves(res.extra.get("attempts", ()))
        c = self.candidate(res, solves)
        if c.outcome.ok and res.extra.get("objective") != "max_PL":
            c = replace(c, outcome=Outcome(Status.FAILED, "the multi-start's point is not a max-PL optimum"))
        return c

    def step(self, C_in: float, start: OptimumPoint) -> Candidate:
        """One warm-started max-PL solve at ``C_in`` from ``start``'s collocation orbit (a polish's:
        the KKT point beside it), verified; recorded by ``optimizer.record`` as ``optimize``
        records its winner."""
        from ocp.optimize.checks import LIFT_SLACK
        from ocp.optimize.starts import Start

        opt = self.optimizer
        prev = start.payload
        pr = prev.extra.get("periodic")
        tic = time.perf_counter()
        name = f"continuation({prev.C_in:g})"
        a = opt.solvers.attempt(Start("max_PL", {**pr.params, "C_in": float(C_in)}, pr, name))
        solves = 1 + len(a.discarded)
        r = a.result
        if not a.success:
            return Candidate(float(C_in), Outcome(Status.FAILED, f"warm start {r.status}"), {}, ipopt_solves=solves)
        if not r.L >= opt.min_lift - LIFT_SLACK:
            return Candidate(float(C_in), Outcome(Status.FAILED, f"warm start converged below the lift bound "
                                                                 f"(L = {r.L:.6g} < {opt.min_lift:g})"),
                             dict(k_s=r.params["k_s"], k_r=r.params["k_r"], k_d=r.params["k_d"]), PL=r.PL, L=r.L,
                             ipopt_solves=solves)
        t_check = time.perf_counter()
        if opt.options.candidate_transient == "rk4":
            # the multi-start's candidates are screened so too: a rejection there is final (the
            # record keeps it, its orbit the warm start of an unverified next step)
            v, screened = opt.solvers.screen("max_PL", r)
            a = replace(a, verification=v, screened=screened)
        res = opt.record(opt.problem(C_in), self.case_of(C_in), a, [a], "max_PL", tic=tic,
                         verify_s=time.perf_counter() - t_check)
        v = res.extra["verification"]
        if not v.accepted and res.status == "ok":
            res.status = f"failed: the optimum did not pass the checks ({v.verdict})"
        res.starts, res.n_evaluations = f"followed (max_PL: {name})", 1
        res.message = (f"max_PL: followed from C_in = {prev.C_in:g} by one warm start (ocp.continuation.optima), "
                       f"Ipopt {r.solver_status} in {r.iterations} iterations; amplitude constraints "
                       f"{a.amplitude_constraints}")
        return self.candidate(res, solves)

    def polish(self, C_in: float, origin, near: Candidate | None = None) -> Candidate:
        """The best wingbeat reached from rest at ``C_in`` beside ``origin``'s stiffnesses, verified.

        ``optimizer.solvers.polish("max_PL", ...)`` (``ocp.optimize.checks.Checks.polish``) from the
        stiffnesses ``origin`` reports (an :class:`OptimumPoint` or :class:`Candidate` of this
        stepper: a polish's polished ones, an NLP candidate's own) at ``C_in``, recorded by
        ``optimizer.polished_record`` as ``optimize`` records its polish. ``near``: the NLP step at
        ``C_in`` whose collocation orbit (and its verdict) the record keeps as ``extra["periodic"]``,
        the KKT point beside the polish and the warm start of the next NLP step; None (or no
        record): ``origin``'s. No Ipopt solve (``ipopt_solves`` 0); FAILED with the polish's
        reason when no point counted.
        """
        from ocp.periodic.problem import PeriodicResult

        opt = self.optimizer
        C = float(C_in)
        src = origin.payload
        base = src.extra.get("refined_periodic") if src.extra.get("polished") else src.extra.get("periodic")
        tic = time.perf_counter()
        pr, v, why = opt.solvers.polish("max_PL", PeriodicResult(status="ok", params={**base.params, "C_in": C}))
        polish_s = time.perf_counter() - tic
        if pr is None or v is None or not v.accepted:
            return Candidate(C, Outcome(Status.FAILED, why or "polish: no point counted"), {})
        beside = (near if near is not None and near.payload is not None else origin).payload
        seed = self._beside(beside)
        # polish_s is added to the record's check_s and solve_s by polished_record
        res = opt.polished_record(opt.problem(C), self.case_of(C), seed, [seed], pr, v, polish_s)
        # from a candidate at this C_in (the NLP step's), or from a point of the branch
        what = f"beside {seed.start}" if _close(origin.C_in, C) else f"from C_in = {origin.C_in:g}"
        res.starts, res.n_evaluations = f"followed (polish {what})", 1
        res.message = (f"max_PL: polished {what} (ocp.continuation.optima), beside the collocation orbit of "
                       f"'{seed.start}' at C_in = {seed.result.params['C_in']:g}: {pr.message}")
        return self.candidate(res, 0)

    @staticmethod
    def _beside(res):
        """The Attempt of ``res``'s collocation orbit (``extra["periodic"]``), with the verdict it had."""
        pr = res.extra.get("periodic")
        a = next((a for a in res.extra.get("attempts", ()) if a.result is pr), None)
        if a is None:
            raise ValueError(f"the record at C_in = {res.C_in:g} holds no attempt of its collocation orbit")
        return a

    def finish(self, rows) -> list:
        """The rows refined by shooting (``StiffnessOptions.refine``; none: as they are)."""
        rows = list(rows)
        if self.optimizer.options.refine == "none":
            return rows
        return self.optimizer.refine(rows)
