"""The periodic-orbit residual on forced linear oscillators with closed-form orbits and monodromy."""
import numpy as np
import pytest

from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp import _oscillator as osc

C = 0.8
K = dict(k_s=30.0, k_r=8.0, k_d=200.0, C_in=5.0)


@pytest.fixture(scope="module")
def model():
    return osc.linear_model(C)


def test_newton_finds_the_closed_form_orbit_and_its_monodromy(model):
    p = [K["k_s"], K["k_r"], K["k_d"], K["C_in"]]
    system = PeriodicOrbitSystem(model.rhs, p, 3, name="C_in")
    u, outcome, it = system.newton(np.zeros(6), K["C_in"])
    assert outcome.ok and it <= 2  # linear: one Newton step
    assert np.max(np.abs(u - osc.periodic_state(*p, C, [0.0])[:, 0])) < 1e-8
    ev = system.evaluate(u, K["C_in"])
    # CVODES at rtol 1e-10 on the 48 variational states: a global error of ~1e-7 on entries up to ~10
    assert np.max(np.abs(system.monodromy_block(ev) - osc.monodromy(K["k_s"], K["k_r"], K["k_d"], C))) < 1e-6
    # F_lam: the orbit is linear in C_in, so dx(T)/dC_in = x_orbit(0) / C_in at the orbit (F = 0)
    assert np.max(np.abs(ev.F_lam - (np.eye(6) - system.monodromy_block(ev)) @ u / K["C_in"])) < 1e-8


def test_states_not_continued_are_held(model):
    # continue only the stroke (phi, dphi): the orbit's other states are held at 0, their own orbit
    p = [K["k_s"], K["k_r"], K["k_d"], K["C_in"]]
    system = PeriodicOrbitSystem(model.rhs, p, 0, states=(0, 3), name="k_s")
    u, outcome, _ = system.newton(np.zeros(2), K["k_s"])
    exact = osc.periodic_state(*p, C, [0.0])[:, 0]
    assert outcome.ok and np.allclose(u, exact[[0, 3]], atol=1e-8)
    assert np.allclose(system.full_state(u)[[1, 2, 4, 5]], 0.0)
    mu = system.multipliers(system.evaluate(u, K["k_s"]))
    lam = np.roots([1, C, K["k_s"]])  # phi'' + c phi' + k_s phi
    assert np.allclose(np.sort_complex(mu), np.sort_complex(np.exp(lam)), atol=1e-8)


def test_log_coordinate_and_flow(model):
    p = [K["k_s"], K["k_r"], K["k_d"], K["C_in"]]
    system = PeriodicOrbitSystem(model.rhs, p, 2, log_parameter=True, name="k_d")
    assert system.value(system.coordinate(200.0)) == pytest.approx(200.0)
    with pytest.raises(ValueError):
        system.coordinate(0.0)
    x0 = osc.periodic_state(*p, C, [0.0])[:, 0]
    xs = system.flow(x0, system.coordinate(200.0), 3)
    assert xs.shape == (4, 6) and np.max(np.abs(xs - x0)) < 1e-7  # on the orbit: periodic


@pytest.mark.parametrize("kwargs", [dict(index=4), dict(p=[1.0, 2.0]), dict(period=0.0), dict(states=(7,))])
def test_bad_arguments(model, kwargs):
    args = dict(p=[30.0, 8.0, 200.0, 5.0], index=0)
    args.update(kwargs)
    with pytest.raises(ValueError):
        PeriodicOrbitSystem(model.rhs, args.pop("p"), args.pop("index"), **args)


def strongly_unstable():
    """``x1' = lam x1 + cos(2 pi t)``, ``x2' = x1 - x2``: the forced orbit is
    ``x = Re(X e^{i 2 pi t})``, ``X1 = 1 / (i 2 pi - lam)``, ``X2 = X1 / (i 2 pi + 1)``, with the
    multipliers ``exp(lam)`` and ``exp(-1)``."""
    import casadi as ca

    x, t, p = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("p", 1)
    f = ca.vertcat(p[0] * x[0] + ca.cos(2 * np.pi * t), x[0] - x[1])
    return ca.Function("strongly_unstable", [x, t, p], [f], ["x", "t", "p"], ["xdot"])


@pytest.mark.parametrize("intervals", [1, 4])
def test_multiple_shooting_certifies_a_strongly_unstable_orbit(intervals):
    """lam = 12: multiplier 1.6e5. Either way Newton finds the exact orbit, but a separate
    re-integration over one period amplifies its 1e-10 error by the multiplier, so single
    shooting's re-integration residual is far above 1e-6; over a quarter period the growth is
    exp(3) = 20, and each interval re-integrates to 1e-6."""
    from scipy.linalg import expm

    lam = 12.0
    X1 = 1 / (2j * np.pi - lam)
    exact = np.array([X1.real, (X1 / (2j * np.pi + 1)).real])
    system = PeriodicOrbitSystem(strongly_unstable(), [lam], 0, rtol=1e-10, atol=1e-10, intervals=intervals)
    u0 = system.unknowns(np.zeros(2), lam)
    assert u0.size == 2 * intervals
    u, outcome, it = system.newton(u0, lam, tol=1e-11)
    assert outcome.ok
    assert np.max(np.abs(system.full_state(u) - exact)) < 1e-8
    ev = system.evaluate(u, lam)
    # the monodromy is the product of the intervals' transition matrices either way
    M = expm(np.array([[lam, 0.0], [1.0, -1.0]]))
    assert np.max(np.abs(system.monodromy_block(ev) - M)) < 1e-6 * np.exp(lam)
    assert np.max(np.abs(np.sort(np.abs(system.multipliers(ev))) - np.exp([-1.0, lam]))) < 1e-6 * np.exp(lam)
    residual = system.node_residual(u, lam)
    if intervals == 1:
        assert residual > 1e-5
    else:
        assert residual < 1e-6
        # every node on the exact orbit
        t = np.arange(intervals) / intervals
        nodes = np.column_stack([(X1 * np.exp(2j * np.pi * t)).real,
                                 (X1 / (2j * np.pi + 1) * np.exp(2j * np.pi * t)).real])
        assert np.max(np.abs(system.nodes(u) - nodes)) < 1e-8


def test_a_branch_by_multiple_shooting_is_the_single_shooting_branch():
    """The forced Duffing oscillator's branch in w through its two folds, by 3 intervals: the same
    folds as single shooting (``test_duffing``) to 1e-7, and Liouville's det M."""
    import math

    from ocp.continuation.arclength import ArclengthOptions
    from ocp.continuation.follow import FollowOptions, follow
    from tests.ocp.continuation._systems import duffing

    c, g, F = 0.2, 1.0, 0.5
    opts = FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.25), confirm=False)
    x0 = np.array([0.95, 0.0])
    folds = []
    for m in (1, 3):
        system = PeriodicOrbitSystem(duffing(), [0.8, c, g, F], 0, name="w", intervals=m)
        br = follow(system, x0, 0.8, 2.4, opts)
        assert br.outcome.ok, br.outcome
        folds.append(sorted(b.parameter for b in br.bifurcations if b.kind == "fold"))
        for p in br.points:
            assert abs(np.linalg.det(p.monodromy) - math.exp(-c * 2 * math.pi / p.parameter)) < 1e-7
    assert len(folds[0]) == len(folds[1]) == 2
    assert np.max(np.abs(np.array(folds[0]) - folds[1])) < 1e-7
