"""The analytic objective of the baseline's and CMA-ES's tests (:class:`Quadratic`) and what it
stands on: Table III's box and the unit coordinate of a stiffness in it."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ocp.optimize.baseline import Measured
from studies import paper

BOUND = math.pi / 2
"""The amplitude bound of the synthetic problems [rad]."""
BOUNDS = paper.table_iii_bounds()


def unit(name, v):
    """``v`` as a fraction of stiffness ``name``'s Table III range [-]."""
    lo, hi = BOUNDS[name]
    return (v - lo) / (hi - lo)


@dataclass
class Quadratic:
    """An analytic objective on Table III's box: PL = PL_max - sum of squared unit offsets from
    ``peak`` (``slope``: the linear PL sum of slope * unit coordinate instead); L and the
    amplitudes set by hand.

    Attributes
    ----------
    peak : dict
        Stiffness name -> value [-] of the maximum.
    PL_max : float
        PL at the peak [s/m].
    lift : float or callable
        L [-], or a callable of the params giving it.
    slope : dict, optional
        Stiffness name -> d PL / d unit coordinate [s/m]; replaces the quadratic.
    stroke_amp : float
        Stroke amplitude reported [rad].
    fail_above_k_s : float
        An evaluation with k_s above this is reported "failed: synthetic".
    calls : list
        The params of every evaluation, in order.
    """

    peak: dict
    PL_max: float = 0.4
    lift: object = 2.0
    slope: dict | None = None
    stroke_amp: float = 0.5
    fail_above_k_s: float = math.inf
    calls: list = field(default_factory=list)

    def __call__(self, p):
        self.calls.append(dict(p))
        status = "failed: synthetic" if p["k_s"] > self.fail_above_k_s else "ok"
        if self.slope is not None:
            PL = sum(s * unit(n, p[n]) for n, s in self.slope.items())
        else:
            PL = self.PL_max - sum((unit(n, p[n]) - unit(n, v)) ** 2 for n, v in self.peak.items())
        L = self.lift(p) if callable(self.lift) else self.lift
        return Measured(status, PL, L, self.stroke_amp, 0.3, 0.0)
