"""The forced Hopf normal form continued in the forcing amplitude: folds, torus and multipliers against
its exact frequency response and linearization (``_systems.stuart_landau``).

The forced cycles ``z = r e^{i(2 pi t + th)}`` satisfy ``F^2 = R [(R - a)^2 + (b R - nu)^2]``
(R = r^2, nu = w - 2 pi); their folds in F are the roots of ``dF^2/dR``, their multipliers the
exponentials of the rotating frame's Jacobian eigenvalues, and where its trace ``2a - 4R``
vanishes with a positive determinant a complex pair crosses the unit circle (a torus).
"""
import math

import numpy as np
import pytest

from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.follow import FollowOptions, follow
from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp.continuation._systems import (W, forced_cycle, stuart_landau, stuart_landau_folds,
                                             stuart_landau_multipliers)

OPTIONS = FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2))


def branch(a, nu, b, F0, F1):
    system = PeriodicOrbitSystem(stuart_landau(), [a, W + nu, b, F0], 3, name="F")
    x0, _ = forced_cycle(a, nu, b, F0)
    return follow(system, x0, F0, F1, OPTIONS), system


@pytest.fixture(scope="module")
def bistable():
    """a = 1, nu = 0.3, b = 0: two folds, at F = 0.29643... and 0.42458..."""
    return branch(1.0, 0.3, 0.0, 0.1, 0.6)


@pytest.fixture(scope="module")
def isochronous():
    """a = 1, nu = 1, b = 0.5 (the cubic's frequency pulls): two folds as well."""
    return branch(1.0, 1.0, 0.5, 0.2, 1.5)


@pytest.mark.parametrize("case, coefficients", [("bistable", (1.0, 0.3, 0.0)), ("isochronous", (1.0, 1.0, 0.5))])
def test_folds_agree_with_the_exact_frequency_response(case, coefficients, request):
    br, _ = request.getfixturevalue(case)
    assert br.outcome.ok, br.outcome
    exact = stuart_landau_folds(*coefficients)
    found = sorted(b.parameter for b in br.bifurcations if b.kind == "fold")
    assert len(found) == 2 == len(exact)
    assert np.max(np.abs(np.array(found) - exact)) < 1e-4
    assert [b.kind for b in br.bifurcations] == ["fold", "fold"]


@pytest.mark.parametrize("case, coefficients", [("bistable", (1.0, 0.3, 0.0)), ("isochronous", (1.0, 1.0, 0.5))])
def test_multipliers_agree_with_the_exact_linearization(case, coefficients, request):
    br, _ = request.getfixturevalue(case)
    a, nu, b = coefficients
    for p in br.points:
        R = float(p.x0 @ p.x0)  # |z| is constant on the forced cycle
        # the orbit is on the exact response curve ...
        assert abs(math.sqrt(R * ((R - a) ** 2 + (b * R - nu) ** 2)) - p.parameter) < 1e-7
        # ... with the exact multipliers
        assert np.max(np.abs(np.sort_complex(p.multipliers) - np.sort_complex(stuart_landau_multipliers(a, nu, b, R)))) < 1e-6


def test_the_lower_fold_is_a_change_of_stability_confirmed_by_transients(bistable):
    br, _ = bistable
    upper, lower = br.bifurcations  # F = 0.4246 first (the branch turns back there), then 0.2964
    assert upper.parameter > lower.parameter
    # the small cycles are unstable (a > 0: the unforced origin is), the fold at 0.4246 adds a
    # second unstable multiplier: no change of stability there, and nothing to confirm
    assert upper.confirmation.confirmed is None and not upper.confirmation.stability_change
    assert upper.confirmation.before.observed == upper.confirmation.after.observed == "grows"
    assert lower.confirmation.confirmed is True
    assert (lower.confirmation.before.observed, lower.confirmation.after.observed) == ("grows", "decays")


def test_a_torus_where_the_trace_vanishes():
    # nu = 1, b = 0: no fold; at R = a/2 the trace is 0 and the determinant nu^2 - a^2/4 > 0
    a, nu, b = 1.0, 1.0, 0.0
    br, _ = branch(a, nu, b, 0.2, 1.5)
    assert br.outcome.ok
    assert [x.kind for x in br.bifurcations] == ["torus"]
    torus = br.bifurcations[0]
    R = a / 2
    assert abs(torus.parameter - math.sqrt(R * ((R - a) ** 2 + (b * R - nu) ** 2))) < 1e-4
    # the pair on the unit circle at the angle sqrt(det) of the rotating frame's eigenvalues
    det = (a - 2 * R) ** 2 + (nu - 2 * b * R) ** 2 - (1 + b ** 2) * R ** 2
    assert abs(torus.critical - np.exp(1j * math.sqrt(det))) < 1e-6
    assert torus.confirmation.confirmed is True
    assert (torus.confirmation.before.observed, torus.confirmation.after.observed) == ("grows", "decays")
