"""A short branch of the wing model in k_d from R3 (k_s = 33.92, k_r = 8, C_in = 21; ``studies.paper``):
every orbit re-integrated by a separate CVODES (``OnePeriod``) is periodic to 1e-6, with the same
multipliers, and at R3 the orbit is where the 40-wingbeat transient from rest lands."""
import numpy as np
import pytest

from dynamics import build_model
from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.follow import FollowOptions
from ocp.continuation.wing import WingContinuation
from ocp.periodic.floquet import OnePeriod
from ocp.simulate.shooting import ShootingOptions, Simulator
from studies import paper

R3 = dict(paper.r3_stiffness(), C_in=21.0)


@pytest.fixture(scope="module")
def wing():
    model = build_model()
    wc = WingContinuation(model, "k_d", R3, log_parameter=True)
    start = wc.start_from_rest(R3["k_d"])
    assert start.outcome.ok, start.outcome
    opts = FollowOptions(arclength=ArclengthOptions(step=0.25, max_step=1.0, tol=1e-8, parameter_weight=10.0))
    branch = wc.follow(start, R3["k_d"], 1600.0, opts, value_from=1300.0)
    return model, branch


def test_every_orbit_is_periodic_under_a_separate_integration(wing):
    model, branch = wing
    assert branch.outcome.ok, branch.outcome
    values = branch.parameters
    assert values[0] == pytest.approx(1300.0) and values[-1] == pytest.approx(1600.0) and len(values) >= 5
    check = OnePeriod(model.ode, 1.0, rtol=1e-10, atol=1e-10)
    for p in branch.points:
        pv = [R3["k_s"], R3["k_r"], p.parameter, R3["C_in"]]
        assert check.check(p.x0, pv).residual <= 1e-6
        mu = check.floquet(p.x0, pv).multipliers
        assert np.max(np.abs(np.abs(mu[:2]) - np.abs(p.multipliers[:2]))) < 1e-6
        assert p.measures["status"] == "ok" and p.measures["check_residual"] <= 1e-6


def test_r3_is_where_the_transient_from_rest_lands(wing):
    model, branch = wing
    at_r3 = min(branch.points, key=lambda p: abs(p.parameter - R3["k_d"]))
    assert at_r3.parameter == pytest.approx(R3["k_d"], rel=1e-12)
    assert at_r3.stable  # max |mu| ~ 0.37: the transient converges onto it
    tr = Simulator(model, ShootingOptions(n_wingbeats=40, n_average=1, rtol=1e-10, atol=1e-10)).run(**R3)
    assert abs(tr.L - at_r3.measures["L"]) < 1e-6 and abs(tr.PL - at_r3.measures["PL"]) < 1e-6
    assert np.max(np.abs(tr.x[:, -1] - at_r3.x0)) < 1e-6
    # no bifurcation between k_d = 1300 and 1600: every orbit stable
    assert not branch.bifurcations and all(p.stable for p in branch.points)
