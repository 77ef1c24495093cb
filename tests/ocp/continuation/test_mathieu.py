"""Period doubling on the trivial orbit of the undamped Mathieu equation, against scipy's characteristic values.

``x'' + (a - 2 q cos 2 s) x = 0`` (period pi in s; ``_systems.mathieu`` rescales it to 1) has
2 pi-periodic solutions, i.e. a multiplier -1 of the period-pi map, exactly at the characteristic
values ``b_1(q)`` and ``a_1(q)`` (``scipy.special.mathieu_b(1, q)``, ``mathieu_a(1, q)``), the edges
of the first instability tongue. The orbit x = 0 is continued in ``a`` at fixed q.

The undamped equation is used, not a damped variant: it is conservative, so its multipliers lie
on the unit circle in the stable zones (``det M = 1``). The period-doubling test function
``det(M + I) = tr M + 2`` still has simple zeros there; the torus test function is zero to
rounding all along (``mu mu-bar = 1``), which the torus detection must not take for a
bifurcation (it asks for complex multipliers leaving the circle).
"""
import numpy as np
import pytest
from scipy.special import mathieu_a, mathieu_b

from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.follow import FollowOptions, follow
from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp.continuation._systems import mathieu


@pytest.fixture(scope="module", params=[1.0, 2.0])
def tongue(request):
    q = request.param
    system = PeriodicOrbitSystem(mathieu(), [0.0, q], 0, name="a")
    # from the middle of the stable band below the tongue to the middle of the one above it
    lo = 0.5 * (float(mathieu_a(0, q)) + float(mathieu_b(1, q)))
    hi = 0.5 * (float(mathieu_a(1, q)) + float(mathieu_b(2, q)))
    br = follow(system, [0.0, 0.0], lo, hi, FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2)))
    return q, br


def test_period_doublings_at_the_characteristic_values(tongue):
    q, br = tongue
    assert br.outcome.ok, br.outcome
    assert [b.kind for b in br.bifurcations] == ["period_doubling", "period_doubling"]
    found = [b.parameter for b in br.bifurcations]
    assert abs(found[0] - float(mathieu_b(1, q))) < 1e-4
    assert abs(found[1] - float(mathieu_a(1, q))) < 1e-4
    for b in br.bifurcations:
        assert abs(b.critical + 1) < 1e-3  # a double -1 (Jordan block): the pair splits as sqrt of the offset


def test_neutral_outside_the_tongue_unstable_inside(tongue):
    _, br = tongue
    lo, hi = (b.parameter for b in br.bifurcations)
    for p in br.points:
        if p.label:
            continue
        assert abs(np.linalg.det(p.monodromy) - 1) < 1e-7  # conservative
        assert p.stable == (not lo < p.parameter < hi)


def test_confirmed_by_transients_and_the_doubled_period(tongue):
    _, br = tongue
    for b in br.bifurcations:
        c = b.confirmation
        assert c.confirmed is True, c.note
        assert c.doubled_period and c.period_two_ratio < 1e-2
        sides = {c.before.observed, c.after.observed}
        assert sides == {"bounded", "grows"}  # neutral outside the tongue
