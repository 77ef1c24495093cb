"""Locating a test function's zero between two points of a branch (``ocp.continuation.bifurcations.locate``)."""

import math

import numpy as np
import pytest

from ocp.continuation import bifurcations as bif
from ocp.continuation.arclength import Arclength, ArclengthOptions, Evaluation


class Crossing:
    """``F(u, lam) = (u - sin(k lam)) (u + lam)``: the branches ``u = sin(k lam)`` and ``u = -lam``
    cross at (0, 0), a branch point of either (the bordered Jacobian is singular there only)."""

    def __init__(self, k: float):
        self.k = k

    def evaluate(self, u, lam):
        u = float(np.asarray(u, float)[0])
        s, ds = math.sin(self.k * lam), self.k * math.cos(self.k * lam)
        return Evaluation(np.array([(u - s) * (u + lam)]), np.array([[(u + lam) + (u - s)]]),
                          np.array([-ds * (u + lam) + (u - s)]))


@pytest.mark.parametrize("k", [1.5, 3.0])
@pytest.mark.parametrize("step", [0.2, 0.4, 0.6])
def test_a_branch_point_is_located_from_a_long_step(k, step):
    # Newton is slow next to a branch point: trial points re-corrected from the first two points'
    # chord failed here (6 of these 6 cases before the guess followed the bracket's ends)
    arc = Arclength(Crossing(k), ArclengthOptions(step=step, max_step=step, min_step=step / 4, tol=1e-12,
                                                  max_angle=1.5))
    res = arc.run([math.sin(-0.5 * k)], -0.5, 0.5)
    assert res.outcome.ok, res.outcome
    found = []
    for a, b in zip(res.points[:-1], res.points[1:]):
        ta, tb = bif.test_functions(arc, a), bif.test_functions(arc, b)
        if "branch_point" in bif.detected(["branch_point"], ta, tb, [1.0], [1.0]):
            found.append(bif.locate(arc, "branch_point", a, b, tol=1e-10))
    assert len(found) == 1
    loc = found[0]
    assert loc.outcome.ok, loc.outcome
    assert loc.point.lam == pytest.approx(0.0, abs=1e-8)
    assert loc.point.u[0] == pytest.approx(0.0, abs=1e-8)
