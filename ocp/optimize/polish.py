"""The best wingbeat reached from rest near a candidate the checks rejected: a local search on the
transient from rest (the "polish" of :class:`ocp.optimize.stiffness.StiffnessOptimizer`).

The collocation NLP has no stability constraint. Where several orbits coexist at the same
stiffnesses, its best candidates can be unstable orbits, and the wing started from rest settles on another, stable orbit of the same
stiffnesses with less lift. The best wingbeat the paper's measure (a transient from rest) can
reach then lies beside the candidate, on the stable orbit the wing does reach, where no KKT
condition of the NLP holds. :func:`local_search` finds it: max PL s.t. L >= min_lift and the
amplitude bounds, over the logarithms of the free stiffnesses, PL and L those of the transient
from rest, by COBYLA (``scipy.optimize.minimize``; derivative free, so the kinks of a transient
that switches orbit are no obstacle). The caller (:meth:`ocp.optimize.checks.Checks.polish`) runs it
on the compiled RK4 transient and verifies the point it returns like every reported orbit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize


@dataclass(frozen=True)
class Evaluation:
    """One transient from rest of the search.

    Attributes
    ----------
    u : tuple of float
        The logarithms of the free stiffnesses.
    PL : float
        Power loading [s/m]; nan when the transient failed.
    L : float
        Lift-to-weight ratio [-]; nan when the transient failed.
    amplitudes : dict
        Angle name -> half peak-to-peak amplitude [rad] (only the bounded angles).
    """

    u: tuple
    PL: float
    L: float
    amplitudes: dict

    @property
    def ok(self) -> bool:
        return all(map(math.isfinite, (self.PL, self.L, *self.amplitudes.values())))

    def feasible(self, min_lift: float, bounds: dict) -> bool:
        """L >= min_lift and every amplitude within its bound [rad]."""
        return self.ok and self.L >= min_lift and all(self.amplitudes[a] <= b for a, b in bounds.items())


@dataclass(frozen=True)
class SearchOutcome:
    """What :func:`local_search` found.

    Attributes
    ----------
    feasible : tuple of Evaluation
        Every feasible evaluation, by decreasing PL.
    start : Evaluation
        The evaluation at ``u0``.
    n_evaluations : int
        Transients run (repeated points counted once).
    message : str
        COBYLA's message.
    """

    feasible: tuple
    start: Evaluation
    n_evaluations: int
    message: str

    @property
    def best(self) -> Evaluation | None:
        """The feasible evaluation of largest PL (None: no evaluated point was feasible)."""
        return self.feasible[0] if self.feasible else None


def local_search(evaluate, u0, lower, upper, min_lift: float, amplitude_bounds: dict | None = None, *,
                 step: float = 0.05, max_evaluations: int = 300, tol: float = 1e-6) -> SearchOutcome:
    """Max PL s.t. L >= ``min_lift`` and amplitudes within bounds, locally from ``u0``, by COBYLA.

    Parameters
    ----------
    evaluate : callable ``u -> (PL, L, amplitudes)``
        The transient from rest at the stiffnesses ``exp(u)``; nan (or an exception of type
        ArithmeticError, RuntimeError or ValueError) where it failed: such a point counts as
        infeasible with PL 0.
    u0, lower, upper : (n,) array_like
        Start and box of ``u`` (the logarithms of the free stiffnesses).
    min_lift : float
    amplitude_bounds : dict, optional
        Angle name -> bound on its half peak-to-peak amplitude [rad].
    step : float
        COBYLA's initial trust radius ``rhobeg`` in ``u`` (0.05: 5 % in the stiffnesses).
    max_evaluations : int
        COBYLA's ``maxiter`` (its count of evaluations).
    tol : float
        COBYLA's final trust radius.

    Returns
    -------
    SearchOutcome
        The best *evaluated* feasible point (COBYLA's last iterate may break a constraint by
        its tolerance; no point is reported that was not evaluated).
    """
    bounds = dict(amplitude_bounds or {})
    u0, lo, hi = (np.asarray(v, dtype=float).ravel() for v in (u0, lower, upper))
    if not (u0.shape == lo.shape == hi.shape and np.all(lo <= u0) and np.all(u0 <= hi)):
        raise ValueError(f"local_search: u0 {u0} must lie in the box [{lo}, {hi}] of the same shape")
    if not (step > 0 and max_evaluations >= 1):
        raise ValueError(f"local_search: step ({step!r}) must be > 0 and max_evaluations ({max_evaluations!r}) >= 1")
    seen: dict = {}
    names = sorted(bounds)

    def at(u) -> Evaluation:
        u = np.clip(np.asarray(u, dtype=float), lo, hi)  # COBYLA may step past a bound by its tolerance
        key = tuple(float(v) for v in u)
        if key not in seen:
            try:
                PL, L, amps = evaluate(u)
                amps = {a: float(amps[a]) for a in names}
            except (ArithmeticError, RuntimeError, ValueError, KeyError):  # KeyError: no amplitudes
                PL, L, amps = math.nan, math.nan, {a: math.nan for a in names}
            seen[key] = Evaluation(key, float(PL), float(L), amps)
        return seen[key]

    def objective(u):
        e = at(u)
        return -e.PL if e.ok else 0.0

    def constraints(u):
        e = at(u)
        if not e.ok:
            return -np.ones(1 + len(names))
        return np.array([e.L - min_lift] + [bounds[a] - e.amplitudes[a] for a in names])

    box = [{"type": "ineq", "fun": lambda u, i=i: u[i] - lo[i]} for i in range(u0.size)]
    box += [{"type": "ineq", "fun": lambda u, i=i: hi[i] - u[i]} for i in range(u0.size)]
    start = at(u0)
    out = minimize(objective, u0, method="COBYLA", constraints=[{"type": "ineq", "fun": constraints}] + box,
                   options=dict(rhobeg=step, maxiter=int(max_evaluations), tol=tol))
    feasible = sorted((e for e in seen.values() if e.feasible(min_lift, bounds)), key=lambda e: -e.PL)
    return SearchOutcome(feasible=tuple(feasible), start=start, n_evaluations=len(seen), message=str(out.message))
