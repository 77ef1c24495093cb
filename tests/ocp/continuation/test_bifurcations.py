"""Locating a test function's zero between two points of a branch (``ocp.continuation.bifurcations.locate``)."""

import math

import numpy as np
import pytest

from ocp.continuation import bifurcations as bif
from ocp.continuation.arclength import Arclength, ArclengthOptions, Evaluation


class Crossing:
    """``F(u, lam) = [(u_1 - sin(k lam)) (u_1 + lam), u_2 - u_1 / 2]``: the branches ``u_1 = sin(k lam)``
    and ``u_1 = -lam`` cross at (0, 0, 0), a branch point of either (``[F_u F_lam]`` is of rank 1
    there only)."""

    def __init__(self, k: float):
        self.k = k

    def evaluate(self, u, lam):
        u1, u2 = np.asarray(u, float)
        s, ds = math.sin(self.k * lam), self.k * math.cos(self.k * lam)
        return Evaluation(np.array([(u1 - s) * (u1 + lam), u2 - 0.5 * u1]),
                          np.array([[(u1 + lam) + (u1 - s), 0.0], [-0.5, 1.0]]),
                          np.array([-ds * (u1 + lam) + (u1 - s), 0.0]))


def start(k):
    u1 = math.sin(-0.5 * k)
    return [u1, 0.5 * u1]


@pytest.mark.parametrize("k", [1.5, 3.0])
@pytest.mark.parametrize("step", [0.2, 0.4, 0.6])
def test_a_branch_point_is_located_from_a_long_step(k, step):
    # Newton is slow next to a branch point: trial points re-corrected from the first two points'
    # chord failed here (6 of these 6 cases before the guess followed the bracket's ends)
    arc = Arclength(Crossing(k), ArclengthOptions(step=step, max_step=step, min_step=step / 4, tol=1e-12,
                                                  max_angle=1.5))
    res = arc.run(start(k), -0.5, 0.3)
    assert res.outcome.ok, res.outcome
    found = []
    for a, b in zip(res.points[:-1], res.points[1:]):
        ta, tb = bif.test_functions(arc, a), bif.test_functions(arc, b)
        if "branch_point" in bif.detected(["branch_point"], ta, tb, [1.0], [1.0]):
            found.append(bif.locate(arc, "branch_point", a, b, tol=1e-10))
    assert len(found) == 1
    loc = found[0]
    assert loc.outcome.ok, loc.outcome
    assert loc.point.lam == pytest.approx(0.0, abs=1e-7)
    assert loc.point.u[0] == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_switch_at_a_branch_point_lands_on_the_other_branch(sign):
    # followed along u = sin(3 lam), the branch point (0, 0) leads to the other branch, u = -lam
    arc = Arclength(Crossing(3.0), ArclengthOptions(step=0.2, max_step=0.2, min_step=0.05, tol=1e-12, max_angle=1.5))
    res = arc.run(start(3.0), -0.5, 0.5)
    (a, b), = [(a, b) for a, b in zip(res.points[:-1], res.points[1:])
               if bif.test_functions(arc, a)["branch_point"] * bif.test_functions(arc, b)["branch_point"] < 0]
    loc = bif.locate(arc, "branch_point", a, b, tol=1e-10)
    sw = bif.switch_branch(arc, loc.point, a.tangent, sign * 0.05)
    assert sw.outcome.ok, sw.outcome
    (u1, u2), lam = sw.point.u, sw.point.lam
    assert u1 == pytest.approx(-lam, abs=1e-10) and u2 == pytest.approx(0.5 * u1, abs=1e-12)  # on u_1 = -lam
    # the first branch's orbit at that lam: u_1 = sin(3 lam), u_2 = u_1 / 2
    assert sw.separation * 0.05 == pytest.approx(abs(math.sin(3 * lam) + lam) * math.sqrt(1.25), rel=1e-6)
    assert sw.separation > bif.SWITCH_SEPARATION
    assert sw.singular_ratio < 1e-8  # the Jacobian is rank-deficient at the located branch point


def test_no_switch_from_a_regular_point():
    # away from a branch point the null space is one-dimensional: along the second direction Newton
    # finds nothing, or comes back to the same branch; never a second branch
    arc = Arclength(Crossing(3.0), ArclengthOptions(step=0.2, max_step=0.2, min_step=0.05, tol=1e-12, max_angle=1.5))
    points = arc.run(start(3.0), -0.5, 0.3).points[:3]
    for p in points:
        for h in (0.01, 0.002, -0.002, -0.01):
            sw = bif.switch_branch(arc, p, p.tangent, h)
            assert not sw.outcome.ok, (p.lam, h)
            assert sw.singular_ratio > 0.1
    back = bif.switch_branch(arc, points[1], points[1].tangent, 0.01)
    assert "came back" in back.outcome.reason
    assert back.separation < 1e-3
    with pytest.raises(ValueError, match="nonzero"):
        bif.switch_branch(arc, points[0], points[0].tangent, 0.0)
