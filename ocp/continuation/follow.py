"""Follow a branch of periodic orbits: continuation, multipliers, bifurcations located and confirmed.

:func:`follow` runs :class:`ocp.continuation.arclength.Arclength` on a
:class:`ocp.continuation.periodic.PeriodicOrbitSystem`, takes the multipliers of every point
from its corrector's monodromy, checks the test functions of
:mod:`ocp.continuation.bifurcations` between consecutive points, locates each sign change,
confirms each by transients (:mod:`ocp.continuation.confirm`) and returns a
:class:`ocp.continuation.records.Branch`. The same code follows the analytic test systems and
the wing (:mod:`ocp.continuation.wing`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ocp.continuation import bifurcations as bif
from ocp.continuation.arclength import Arclength, ArclengthOptions, ArcPoint
from ocp.continuation.confirm import ConfirmOptions, confirm
from ocp.continuation.periodic import PeriodicOrbitSystem
from ocp.continuation.records import KINDS, Bifurcation, Branch, BranchPoint
from ocp.status import Outcome, Status


@dataclass(frozen=True)
class FollowOptions:
    """What :func:`follow` does besides the continuation itself.

    Attributes
    ----------
    arclength : ArclengthOptions
    kinds : tuple of str
        Bifurcations to detect (:data:`ocp.continuation.records.KINDS`).
    locate_tol : float
        Bracket width at which a test function's zero is located [arclength units].
    locate_iterations : int
        Trial points per bifurcation at most.
    confirm : bool
        Run the transients of :func:`ocp.continuation.confirm.confirm` for every bifurcation,
        and look for the second branch of every branch point.
    confirm_options : ConfirmOptions
    switch_step : float
        Step from a branch point along its second direction where its second branch is looked
        for, each way (:func:`ocp.continuation.bifurcations.switch_branch`; the weighted norm of
        the arclength steps); the same from a period doubling on the map of two periods.
    follow_doubled : bool
        At each period doubling, switch to the doubled orbit (period 2T) and follow its branch
        away from the doubling to the end of the range (``Bifurcation.doubled``; its own
        bifurcations are located and confirmed, its own doublings not followed).
    doubled_points : int
        Points of a doubled orbit's branch at most.
    """

    arclength: ArclengthOptions = field(default_factory=ArclengthOptions)
    kinds: tuple = KINDS
    locate_tol: float = 1e-9
    locate_iterations: int = 40
    confirm: bool = True
    confirm_options: ConfirmOptions = field(default_factory=ConfirmOptions)
    switch_step: float = 0.02
    follow_doubled: bool = True
    doubled_points: int = 100

    def __post_init__(self):
        bad = [k for k in self.kinds if k not in KINDS]
        if bad:
            raise ValueError(f"FollowOptions.kinds must be among {KINDS}, got {bad}")
        if not (math.isfinite(self.switch_step) and self.switch_step > 0):
            raise ValueError(f"FollowOptions.switch_step must be a positive finite number, got {self.switch_step!r}")
        if not (isinstance(self.doubled_points, int) and self.doubled_points >= 2):
            raise ValueError(f"FollowOptions.doubled_points must be an integer >= 2, got {self.doubled_points!r}")


def _point(system: PeriodicOrbitSystem, arc: Arclength, p: ArcPoint, label: str = "") -> BranchPoint:
    M = bif.monodromy_block(p)
    return BranchPoint(index=-1, arclength=p.arclength, parameter=system.value(p.lam), coordinate=p.lam,
                       x0=system.full_state(p.u), multipliers=bif.sorted_multipliers(M), monodromy=M,
                       tangent_parameter=float(p.tangent[-1]), tests=bif.test_functions(arc, p),
                       iterations=p.iterations, residual=p.residual, step=p.step, label=label)


def _with(point: BranchPoint, **changes) -> BranchPoint:
    return replace(point, **changes)


def _second_branch(arc: Arclength, point: ArcPoint, tangent, h: float) -> bif.Switch:
    """The second branch of a branch point looked for each way along its second direction: the
    first switch that finds it, else the last one tried."""
    sw = bif.switch_branch(arc, point, tangent, h)
    return sw if sw.outcome.ok else bif.switch_branch(arc, point, tangent, -h)


DOUBLED_GAP = 1e-6
"""An orbit of the doubled system whose ``max |x(T) - x(0)|`` is below this (relative to its size,
at least 1) is of period T, not a doubled one."""


def _doubled_branch(system: PeriodicOrbitSystem, point: ArcPoint, tangent, lam_range: tuple,
                    options: FollowOptions):
    """The doubled orbit's branch from a period doubling at ``point``: the switch on the map of two
    periods (where the doubling is a branch point of the undoubled orbit, seen as of period 2T),
    then that branch followed from the switch's point away from the doubling to the end of the
    range. Returns ``(Switch, Branch or None)``. The doubled orbits get no ``measures``: those of
    the caller's ``measure`` are over one period."""
    double = system.doubled()
    arc2 = Arclength(double, options.arclength)
    try:
        ev = arc2._evaluate(point.y)
    except RuntimeError as err:
        return bif.Switch(Outcome(Status.FAILED, f"the map of two periods failed at the doubling: {err}"), None,
                          math.nan, math.nan), None
    # the doubling is a branch point of this map: the tangent there is any vector of a 2-D null
    # space, so the undoubled branch's own (from the bracket's earlier point) stands for it
    at = ArcPoint(point.y, np.asarray(tangent, float), ev, 0.0)
    sw = _second_branch(arc2, at, tangent, options.switch_step)
    if not sw.outcome.ok:
        return sw, None
    lam = float(sw.point.lam)
    end = lam_range[1] if lam >= float(point.y[-1]) else lam_range[0]
    if not min(lam_range) <= lam <= max(lam_range) or lam == end:
        return sw, None
    sub = replace(options, follow_doubled=False,
                  arclength=replace(options.arclength, max_points=min(options.arclength.max_points,
                                                                      options.doubled_points)))
    branch = follow(double, double.full_state(sw.point.u), double.value(lam), double.value(end), sub)
    return sw, _while_doubled(system, branch)


def _while_doubled(system: PeriodicOrbitSystem, branch: Branch) -> Branch:
    """``branch`` (of the doubled system) up to its first orbit that is of period T: there the
    doubled orbit has shrunk back onto the undoubled one (a doubling's two halves meeting, or the
    degenerate family of a linear system), and what the continuation follows after is the
    undoubled orbit seen over two periods."""
    for i, p in enumerate(branch.points):
        try:
            one = system.flow(p.x0, p.coordinate, 1)[1]
        except RuntimeError:
            continue
        gap = float(np.max(np.abs((one - p.x0)[system.states])))
        if gap <= DOUBLED_GAP * max(1.0, float(np.max(np.abs(p.x0[system.states])))):
            keep = tuple(q for q in branch.points[:i])
            bifs = tuple(b for b in branch.bifurcations if b.point.arclength < p.arclength)
            why = (f"the doubled orbit is of period T from {system.name} = {p.parameter:.8g} on "
                   f"(|x(T) - x(0)| = {gap:.2g}): back on the undoubled orbit")
            return replace(branch, points=keep, bifurcations=bifs, outcome=Outcome(Status.NOT_REACHED, why))
    return branch


def _doubled_line(name: str, doubled, conf) -> str:
    if doubled is None:
        why = "" if conf is None or conf.second_branch is not False else " (no switch found it)"
        return f"  doubled orbit: not followed{why}"
    vals = doubled.parameters
    if not vals.size:
        return f"  doubled orbit: none followed ({doubled.outcome})"
    return (f"  doubled orbit: {len(doubled.points)} orbits of period 2T from {name} = {vals[0]:.6g} to "
            f"{vals[-1]:.6g} ({doubled.outcome}), {sum(p.stable for p in doubled.points)} stable")


def _side(points: list, start: int, stop: int, step: int, options: ConfirmOptions):
    """The first computed point from ``start`` towards ``stop`` (exclusive) whose dominant
    multiplier lets a transient tell (``options.decisive``), else the farthest one; None if none."""
    last = None
    for i in range(start, stop, step):
        p = points[i]
        if p.label:
            break  # another bifurcation: the other side of this one ends here
        if options.decisive(p.max_modulus):
            return p
        last = p
    return last


def _reversed(points: list) -> list:
    """The points of a run towards smaller arclength, in the order of the branch: reversed, with
    negative arclength and their tangents turned round (so that they point along the branch)."""
    return [replace(p, arclength=-p.arclength, tangent=-p.tangent) for p in reversed(points)]


def _joined(back, ahead):
    """One outcome of the two runs of a branch started inside its range."""
    if back.outcome.ok and ahead.outcome.ok:
        return ahead.outcome
    worst = back.outcome if not back.outcome.ok else ahead.outcome
    return Outcome(worst.status, f"towards the start of the range: {back.outcome}; towards its end: {ahead.outcome}")


def follow(system: PeriodicOrbitSystem, x0, value0: float, value_end: float, options: FollowOptions | None = None,
           measure=None, progress=None, value_from: float | None = None) -> Branch:
    """The branch of periodic orbits through ``(x0, value0)`` towards ``value_end`` (and ``value_from``).

    Parameters
    ----------
    system : PeriodicOrbitSystem
    x0 : array (n,)
        Full state at t = 0 of an orbit at ``value0`` (or a guess: it is corrected first).
    value0, value_end : float
        Where the branch starts and where it goes, in the parameter's own units (not the log
        coordinate).
    options : FollowOptions, optional
    measure : callable, optional
        ``measure(x0_full, p_full) -> dict`` of what to record of each orbit (``BranchPoint.measures``).
    progress : callable, optional
        ``progress(line)`` with one line per point and per bifurcation.
    value_from : float, optional
        Also follow the branch from ``value0`` back to ``value_from`` (``value0`` strictly
        between it and ``value_end``): the branch then runs from ``value_from`` to
        ``value_end``, its arclength negative before the start.

    Returns
    -------
    Branch
    """
    options = options or FollowOptions()
    tic = time.perf_counter()
    evaluations = system.evaluations
    arc = Arclength(system, options.arclength)
    name = system.name

    def on_point(p: ArcPoint):
        if progress:
            mu = np.abs(np.linalg.eigvals(bif.monodromy_block(p)))
            progress(f"point: {name} = {system.value(p.lam):.6g}, max |mu| = {mu.max():.4f}, "
                     f"{p.iterations} Newton steps, step {p.step:.3g}")

    lam0, lam_end = system.coordinate(value0), system.coordinate(value_end)
    u0 = system.unknowns(x0, lam0)
    rejected = 0
    if value_from is not None:
        lam_from = system.coordinate(value_from)
        if not (lam_from - lam0) * (lam_end - lam0) < 0:
            raise ValueError(f"value0 = {value0:g} must lie strictly between value_from = {value_from:g} and "
                             f"value_end = {value_end:g}")
        back = arc.run(u0, lam0, lam_from, on_point)
        rejected += back.rejected
        if back.points:  # the start, corrected: where the run ahead starts
            u0 = back.points[0].u
    ahead = arc.run(u0, lam0, lam_end, on_point)
    rejected += ahead.rejected
    if value_from is not None:
        arcs = _reversed(back.points) + ahead.points[1:] if back.points else ahead.points
        outcome = _joined(back, ahead)
    else:
        arcs, outcome = ahead.points, ahead.outcome
    computed = [_point(system, arc, p) for p in arcs]
    located = []
    for k in range(len(arcs) - 1):
        a, b = arcs[k], arcs[k + 1]
        for kind in bif.detected(options.kinds, computed[k].tests, computed[k + 1].tests,
                                 computed[k].multipliers, computed[k + 1].multipliers):
            loc = bif.locate(arc, kind, a, b, options.locate_tol, options.locate_iterations)
            pt = _point(system, arc, loc.point, label=kind)
            if kind == "torus" and abs(abs(bif.critical_multiplier(kind, pt.multipliers)) - 1) > 1e-3:
                continue  # a real pair with mu_i mu_j = 1 (neutral saddle), not a torus
            located.append((k, kind, pt, loc, a))
    points = sorted(computed + [pt for _, _, pt, _, _ in located], key=lambda p: (p.arclength, p.label))
    points = [_with(p, index=i) for i, p in enumerate(points)]
    if measure is not None:
        points = [_with(p, measures=dict(measure(p.x0, system.params(p.coordinate)))) for p in points]
    by_id = {(p.arclength, p.label): p for p in points}
    index_of = [next(q.index for q in points if q.arclength == c.arclength and not q.label) for c in computed]
    records = []
    ends = [lam0, lam_end] + ([system.coordinate(value_from)] if value_from is not None else [])
    lam_lo, lam_hi = min(ends), max(ends)
    for k, kind, pt, loc, a in located:
        pt = by_id[(pt.arclength, pt.label)]
        conf, doubled = None, None
        if options.confirm:
            before = _side(points, index_of[k], -1, -1, options.confirm_options)
            after = _side(points, index_of[k + 1], len(points), 1, options.confirm_options)
            switch = _second_branch(arc, loc.point, a.tangent, options.switch_step) if kind == "branch_point" else None
            if kind == "period_doubling" and options.follow_doubled:
                switch, doubled = _doubled_branch(system, loc.point, a.tangent, (lam_lo, lam_hi), options)
            conf = confirm(system, kind, pt, before, after, options.confirm_options, switch)
        b = Bifurcation(kind, pt, (index_of[k], index_of[k + 1]), bif.critical_multiplier(kind, pt.multipliers),
                        loc.outcome, loc.iterations, conf, doubled)
        records.append(b)
        if progress:
            verdict = ("" if conf is None else f"; confirmed ({conf.note})"
                       if conf.confirmed and conf.second_branch and kind == "branch_point"
                       else "; confirmed by transients" if conf.confirmed else
                       f"; {conf.note}" if conf.confirmed is None else f"; NOT confirmed: {conf.note}")
            progress(f"{kind} at {name} = {pt.parameter:.8g} (critical multiplier {b.critical:.6f}, "
                     f"{loc.outcome}){verdict}")
            if kind == "period_doubling" and options.confirm and options.follow_doubled:
                progress(_doubled_line(name, doubled, conf))
    records.sort(key=lambda r: r.point.arclength)
    return Branch(name, tuple(points), tuple(records), outcome, rejected,
                  system.evaluations - evaluations, time.perf_counter() - tic)
