"""A detected change of stability confirmed by CVODES transients from the orbits on both sides.

On each side of a bifurcation, an orbit of the branch is perturbed by ``eps`` along the
eigenvector of its dominant multiplier ``mu`` (for a complex ``mu`` two transients, from its
real and its imaginary part, whose distances combine as ``sqrt(d_re^2 + d_im^2)``: that is
``|mu|^k`` times the start for the linearized flow, with no beat of the rotation), and
integrated for ``K`` periods by the period map (:meth:`PeriodicOrbitSystem.flow`, CVODES on
the nonlinear ODE). ``K`` is what ``|mu|^K`` needs to reach ``target`` (or its inverse),
within ``[min_periods, max_periods]``. The multipliers predict the factor ``|mu|^K``, the
transient gives the largest distance to the orbit over its last fifth of periods divided by
the start; each is classed "grows" (above ``sqrt(target)``), "decays" (below its inverse) or
"bounded" (between; a neutral ``|mu| = 1`` is "bounded"). A side agrees when the classes
match.

For a period doubling, the located orbit is perturbed along the eigenvector of its multiplier
-1 and integrated for two periods: the doubled period appears when ``|x(2T) - x(0)|`` is below
``doubled_ratio |x(T) - x(0)|``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ocp.continuation.periodic import PeriodicOrbitSystem
from ocp.continuation.records import CIRCLE_TOL, BranchPoint, Confirmation, SideCheck


@dataclass(frozen=True)
class ConfirmOptions:
    """How the transients of :func:`confirm` are run and judged.

    Attributes
    ----------
    eps : float
        Size of the perturbation (Euclidean, continued states' units).
    target : float
        Growth (or decay) factor the transient is made long enough to show (> 1).
    min_periods, max_periods : int
    neutral_periods : int
        Periods for a neutral dominant multiplier (``| |mu| - 1 | <= CIRCLE_TOL``).
    doubled_ratio : float
        The doubled period appears when ``|x(2T) - x(0)| < doubled_ratio |x(T) - x(0)|``.
    """

    eps: float = 1e-5
    target: float = 100.0
    min_periods: int = 5
    max_periods: int = 200
    neutral_periods: int = 50
    doubled_ratio: float = 0.1

    def __post_init__(self):
        if not (math.isfinite(self.eps) and self.eps > 0):
            raise ValueError(f"ConfirmOptions.eps must be positive, got {self.eps!r}")
        if not self.target > 1:
            raise ValueError(f"ConfirmOptions.target must be > 1, got {self.target!r}")
        if not 1 <= self.min_periods <= self.max_periods:
            raise ValueError("ConfirmOptions: need 1 <= min_periods <= max_periods")

    def periods(self, modulus: float) -> int:
        """``K`` for a dominant multiplier of this modulus."""
        if abs(modulus - 1.0) <= CIRCLE_TOL:
            return int(self.neutral_periods)
        k = math.ceil(math.log(self.target) / abs(math.log(modulus))) if modulus > 0 else self.min_periods
        return int(min(max(k, self.min_periods), self.max_periods))

    def classify(self, ratio: float) -> str:
        edge = math.sqrt(self.target)
        if not math.isfinite(ratio):
            return "grows" if ratio == math.inf else "failed"
        return "grows" if ratio > edge else "decays" if ratio < 1 / edge else "bounded"

    def predict(self, modulus: float, periods: int) -> str:
        if abs(modulus - 1.0) <= CIRCLE_TOL:
            return "bounded"
        return self.classify(modulus ** periods)

    def decisive(self, modulus: float) -> bool:
        """Whether ``max_periods`` are enough for the prediction at this modulus to be "grows" or
        "decays" (or the modulus is neutral)."""
        return abs(modulus - 1.0) <= CIRCLE_TOL or self.predict(modulus, self.periods(modulus)) != "bounded"


def _directions(M, which: complex | None = None):
    """Unit perturbation directions along the eigenvector of the dominant multiplier (or of the
    eigenvalue nearest ``which``): one real vector, or Re and Im of a complex one (jointly unit)."""
    mu, V = np.linalg.eig(np.asarray(M, float))
    j = int(np.argmax(np.abs(mu))) if which is None else int(np.argmin(np.abs(mu - which)))
    v = V[:, j]
    if abs(mu[j].imag) > 1e-12 * max(1.0, abs(mu[j])):
        v = v / np.linalg.norm(v)
        return complex(mu[j]), [v.real, v.imag]
    r = v.real
    return complex(mu[j]), [r / np.linalg.norm(r)]


def side_check(system: PeriodicOrbitSystem, point: BranchPoint, options: ConfirmOptions) -> SideCheck:
    """The transient of one side orbit (see the module docstring)."""
    mu, dirs = _directions(point.monodromy)
    modulus = abs(mu)
    K = options.periods(modulus)
    predicted = options.predict(modulus, K)
    u0 = system.reduced(point.x0)
    d = np.zeros(K + 1)
    try:
        for v in dirs:
            start = system.full_state(u0 + options.eps * v)
            xs = system.flow(start, point.coordinate, K)
            d += np.sum((xs[:, system.states] - u0) ** 2, axis=1)
    except RuntimeError:
        return SideCheck(point.parameter, point.index, modulus, predicted, "failed", K, math.nan)
    d = np.sqrt(d) / (options.eps * math.sqrt(sum(float(v @ v) for v in dirs)))
    window = max(1, K // 5)
    ratio = float(np.max(d[-window:]))
    return SideCheck(point.parameter, point.index, modulus, predicted, options.classify(ratio), K, ratio)


def doubled_period(system: PeriodicOrbitSystem, point: BranchPoint, options: ConfirmOptions) -> float:
    """``|x(2T) - x(0)| / |x(T) - x(0)|`` from the orbit perturbed along the eigenvector of the
    multiplier nearest -1 (NaN when CVODES fails)."""
    _, dirs = _directions(point.monodromy, which=-1.0)
    u0 = system.reduced(point.x0)
    start = u0 + options.eps * dirs[0]
    try:
        xs = system.flow(system.full_state(start), point.coordinate, 2)[:, system.states]
    except RuntimeError:
        return math.nan
    one = np.linalg.norm(xs[1] - start)
    return float(np.linalg.norm(xs[2] - start) / one) if one > 0 else math.nan


def confirm(system: PeriodicOrbitSystem, kind: str, located: BranchPoint, before: BranchPoint | None,
            after: BranchPoint | None, options: ConfirmOptions | None = None, switch=None) -> Confirmation:
    """Transients on both sides of a bifurcation of ``kind`` located at ``located``.

    Parameters
    ----------
    before, after : BranchPoint or None
        Orbits of the branch on either side (the caller picks them: near the point, but with a
        dominant multiplier far enough from 1 for the transient to tell, ``ConfirmOptions.decisive``).
    switch : ocp.continuation.bifurcations.Switch, optional
        The search for the second branch: of a branch point, where one found confirms it
        whatever the stability does across it (a pitchfork between two unstable orbits changes
        no stability) and none found leaves it unconfirmed; of a period doubling, the doubled
        orbit's branch, recorded beside the transients' verdict.

    Returns
    -------
    Confirmation
        ``confirmed`` True when both sides agree with their multipliers, the sides' stability
        differs, the transients differ accordingly, and, for a period doubling, the doubled
        period appears; None when the stability does not change and the transients agree with
        the multipliers; False otherwise (``note`` says why).
    """
    options = options or ConfirmOptions()
    checks = [None if p is None else side_check(system, p, options) for p in (before, after)]
    change = (before is not None and after is not None and before.stable != after.stable)
    ratio = doubled_period(system, located, options) if kind == "period_doubling" else math.nan
    doubled = None if kind != "period_doubling" else bool(ratio < options.doubled_ratio)
    notes = []
    if None in checks:
        notes.append("no branch point on the " + ("earlier" if checks[0] is None else "later") + " side")
    for name, c in zip(("before", "after"), checks):
        if c is not None and not c.agrees:
            notes.append(f"{name}: the transient {c.observed} ({c.ratio:.3g} over {c.periods} periods) where the "
                         f"multipliers predict it {c.predicted} (|mu| = {c.max_modulus:.6g})")
    if not change and None not in checks:
        notes.append("no change of stability across it (both sides "
                     + ("stable" if before.stable else "unstable") + ")")
    if None not in checks and change and checks[0].observed == checks[1].observed:
        notes.append(f"both transients {checks[0].observed}")
    if doubled is False:
        notes.append(f"the doubled period does not appear (|x(2T) - x(0)| / |x(T) - x(0)| = {ratio:.3g})")
    second = dict(second_branch=None)
    if switch is not None and kind in ("branch_point", "period_doubling"):
        value = math.nan if switch.point is None else system.value(float(switch.point.lam))
        second = dict(second_branch=bool(switch.outcome.ok), second_branch_value=value,
                      second_branch_separation=switch.separation)
    if kind == "branch_point" and switch is not None:
        if switch.outcome.ok:
            # a second branch is what a branch point is: no change of stability is needed
            notes = [n for n in notes if not n.startswith("no change of stability")]
            notes_ok = not notes
            notes.append(f"a second branch crosses it: an orbit {switch.separation:.3g} steps from this "
                         f"branch's at {value:.8g}")
            return Confirmation(checks[0], checks[1], bool(change), doubled, ratio, notes_ok, "; ".join(notes),
                                **second)
        notes.append(f"no second branch found ({switch.outcome.reason})")
        return Confirmation(checks[0], checks[1], bool(change), doubled, ratio, False, "; ".join(notes), **second)
    confirmed = not notes
    if not change and None not in checks and all(c.agrees for c in checks) and doubled is not False:
        confirmed = None  # nothing to confirm: the stability does not change there (the transients agree)
    return Confirmation(checks[0], checks[1], bool(change), doubled, ratio, confirmed, "; ".join(notes), **second)
