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
