"""Which of an optimizer's attempts count, in which order, and how far they agree: pure functions.

:class:`ocp.optimize.stiffness.StiffnessOptimizer` verifies candidates in the order
:func:`ranked` gives; twins (:func:`same`) share one verdict; the row's ``starts`` column is
:func:`agreement`'s text.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ocp.optimize.checks import LIFT_SLACK
from ocp.verification import relative_gap

if TYPE_CHECKING:
    from ocp.optimize.solvers import Attempt
    from ocp.periodic.problem import PeriodicResult


def objective_key(objective: str) -> str:
    """The number an ``objective`` ranks by: "PL" for max_PL, "L" for max_L."""
    return "PL" if objective == "max_PL" else "L"


def feasible(objective: str, a: Attempt, min_lift: float) -> bool:
    """``a`` converged and, for max_PL, its L is at least ``min_lift`` (within ``LIFT_SLACK``)."""
    return a.success and (objective == "max_L" or a.result.L >= min_lift - LIFT_SLACK)


def ranked(objective: str, attempts, min_lift: float) -> list[Attempt]:
    """The converged, feasible ``objective`` attempts, best first (by PL for max_PL, by L for max_L)."""
    key = objective_key(objective)
    c = [a for a in attempts if a.objective == objective and feasible(objective, a, min_lift)]
    return sorted(c, key=lambda a: -getattr(a.result, key))


def close(r: PeriodicResult, s: PeriodicResult, key: str, free, tol: float) -> bool:
    """Whether two orbits' ``key`` (PL or L) and free stiffnesses agree within ``tol``, relative."""
    gaps = [relative_gap(getattr(r, key), getattr(s, key))]
    gaps += [relative_gap(r.params[n], s.params[n]) for n in free]
    return max(gaps) <= tol


def same(a: Attempt, b: Attempt, key: str, free, tol: float) -> bool:
    """Twins: two attempts whose results are :func:`close`."""
    return close(a.result, b.result, key, free, tol)


def agreement(best: PeriodicResult, attempts, objective: str, free, tol: float) -> str:
    """``"k/n agree to tol (objective: start names)"``: how many converged ``objective`` attempts
    are :func:`close` to ``best``, of all of them (a failed one named with "(failed)")."""
    key = objective_key(objective)
    mine = [a for a in attempts if a.objective == objective]
    agree = sum(close(a.result, best, key, free, tol) for a in mine if a.success)
    names = ",".join(a.start + ("" if a.success else "(failed)") for a in mine)
    return f"{agree}/{len(mine)} agree to {tol:g} ({objective}: {names})"


def verdicts(attempts, objective: str) -> str:
    """Each ``objective`` attempt's start and verdict (or its status), ``"; "``-joined."""
    return "; ".join(f"{a.start}: {a.verdict or a.result.status}" for a in attempts if a.objective == objective)
