"""A period doubling whose doubled orbit is known exactly (``_systems.mobius``): located, confirmed,
switched to on the map of two periods and followed."""
import math

import numpy as np
import pytest

from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.follow import FollowOptions, follow
from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp.continuation._systems import mobius


@pytest.fixture(scope="module")
def branch():
    system = PeriodicOrbitSystem(mobius(), [-0.5], 0, name="mu")
    return follow(system, np.zeros(2), -0.5, 0.5, FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2)))


def test_the_doubling_is_located_at_mu_0_and_confirmed(branch):
    (pd,) = branch.bifurcations
    assert pd.kind == "period_doubling" and pd.outcome.ok
    assert abs(pd.parameter) < 1e-6 and abs(pd.critical + 1) < 1e-6  # the multiplier -e^mu
    assert pd.confirmation.confirmed is True and pd.confirmation.doubled_period
    assert pd.confirmation.second_branch is True


def test_the_doubled_orbit_is_followed_to_the_end_of_the_range(branch):
    doubled = branch.bifurcations[0].doubled
    assert doubled is not None and doubled.outcome.ok
    mu = doubled.parameters
    assert mu[0] == pytest.approx(0.02 ** 2, rel=1e-3)  # the switch: a step 0.02 along z_1, mu = z_1^2
    assert mu[-1] == pytest.approx(0.5) and np.all(np.diff(mu) > 0)
    for p in doubled.points:
        # z(0) = (+-sqrt(mu), 0): mu = z_1^2 (to the doubling's location, ~1e-8, next to it)
        assert abs(p.x0[0] ** 2 - p.parameter) < 2e-8 and abs(p.x0[1]) < 1e-7
        # multipliers over its two periods: e^(-4 mu) and e^-2, exactly
        assert np.allclose(np.sort(np.abs(p.multipliers)), np.sort([math.exp(-4 * p.parameter), math.exp(-2)]),
                           atol=1e-6)
        assert p.stable


def test_no_doubled_branch_when_not_asked(branch):
    system = PeriodicOrbitSystem(mobius(), [-0.5], 0, name="mu")
    br = follow(system, np.zeros(2), -0.5, 0.5, FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2),
                                                               follow_doubled=False))
    (pd,) = br.bifurcations
    assert pd.doubled is None and pd.confirmation.second_branch is None
    assert abs(pd.parameter - branch.bifurcations[0].parameter) < 1e-12
    with pytest.raises(ValueError, match="doubled_points"):
        FollowOptions(doubled_points=1)
