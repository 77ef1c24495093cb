"""Monodromy and Floquet multipliers: closed form (linear), finite differences and Liouville (full model)."""
import math

import numpy as np
import pytest

from dynamics import build_model
from ocp.periodic.floquet import FloquetResult, OnePeriod, liouville_ode
from ocp.periodic.problem import PeriodicProblem
from ocp.periodic.multiple_shooting import MultipleShooting

from tests.ocp._oscillator import linear_model, monodromy, periodic_state

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)


def test_linear_damped_oscillator_monodromy_is_expm():
    model = linear_model(c=0.8)
    p = [30.0, 12.0, 200.0, 20.0]
    one = OnePeriod(model.ode, 1.0, n_grid=10)
    x0 = periodic_state(*p, model.c, [0.0])[:, 0]
    M = one.monodromy(x0, p)
    np.testing.assert_allclose(M, monodromy(30.0, 12.0, 200.0, model.c), atol=1e-8)
    M_sens = one.monodromy(x0, p, method="sensitivity")
    np.testing.assert_allclose(M_sens, monodromy(30.0, 12.0, 200.0, model.c), atol=1e-8)
    fl = one.floquet(x0, p)
    # every oscillator's multipliers have modulus exp(-c/2 T)
    np.testing.assert_allclose(np.abs(fl.multipliers), math.exp(-model.c / 2), rtol=1e-7)
    assert fl.stable and fl.max_modulus < 1
    assert one.check(x0, p).residual < 1e-6  # states ~10: the integrator's own error


def test_monodromy_method_is_checked():
    model = linear_model(c=0.8)
    with pytest.raises(ValueError, match="monodromy_method"):
        OnePeriod(model.ode, 1.0, monodromy_method="finite-differences")
    one = OnePeriod(model.ode, 1.0, n_grid=1)
    with pytest.raises(ValueError, match="method must be one of"):
        one.monodromy(np.zeros(6), [30.0, 12.0, 200.0, 20.0], method="fd")


def test_verdict_is_strict_unit_circle():
    assert not FloquetResult.from_monodromy(np.diag([1.0, 0.5])).stable
    assert not FloquetResult.from_monodromy(np.diag([-1.2, 0.5])).stable
    assert FloquetResult.from_monodromy(np.array([[0.0, -0.9], [0.9, 0.0]])).stable


@pytest.fixture(scope="module")
def r3_cycle():
    model = build_model()
    # one CVODES shooting interval from a transient's last wingbeat: under the paper-implied
    # drive R3 strokes 113 deg and a 20 x 4 collocation orbit is off by 4.5e-2 rad (its
    # multipliers by 1 %), where under the literal drive's 25 deg it was off by 9e-4; the 0.5 rad
    # first-harmonic guess, sized for the literal stroke, does not converge there at all
    solver = PeriodicProblem(model).transcribe(MultipleShooting(n_intervals=1))
    res = solver.solve(**R3, guess="shooting")
    assert res.success, res.status
    assert res.trajectory_error < 1e-6
    return model, solver, res


def test_full_model_sensitivities_match_finite_differences(r3_cycle):
    model, solver, res = r3_cycle
    p = list(R3.values())
    x0 = res.x[:, 0]
    # tight tolerances: the difference quotient amplifies the integrator's error by 1/step
    one = OnePeriod(model.ode, 1.0, n_grid=1, rtol=1e-12, atol=1e-12)
    M = one.monodromy(x0, p, res.t0)
    M_fd = one.monodromy_fd(x0, p, res.t0, step=1e-5)
    np.testing.assert_allclose(M, M_fd, atol=2e-5 * np.abs(M).max())
    # the two exact forms (variational equations, CVODES sensitivities) agree far closer
    M_sens = one.monodromy(x0, p, res.t0, method="sensitivity")
    np.testing.assert_allclose(M, M_sens, atol=1e-8 * np.abs(M).max())
    # the base point does not change the multipliers (a third of a wingbeat on versus the start)
    k = res.x.shape[1] // 3
    fl_k = solver.checker.floquet(res.x[:, k], p, res.t[k])
    np.testing.assert_allclose(np.sort(np.abs(fl_k.multipliers)), np.sort(np.abs(res.floquet.multipliers)),
                               rtol=1e-3, atol=1e-6)


def test_full_model_liouville(r3_cycle):
    """det M = exp(int tr(df/dx) dt) along the orbit (the trace integrated by CVODES).

    Under the paper-implied drive R3's cycle contracts phase volume by exp(-96.9) = 1e-42:
    two multipliers sit at the 1e-16 rounding floor and det M itself is not computable in
    double precision. The determinant is therefore taken piecewise, det M = prod det Phi_k
    over quarter wingbeats (each ~exp(-24), well resolved), and the chained Phi_k are checked
    to be the solver's monodromy.
    """
    model, solver, res = r3_cycle
    p = list(R3.values())
    x0 = res.x[:, 0]
    one = OnePeriod(liouville_ode(model.rhs), 1.0, n_grid=1)
    trace_int = one.check(x0, p, res.t0).means[0]
    n_sub = 4
    piece = OnePeriod(model.ode, 1.0 / n_sub, n_grid=1, rtol=1e-12, atol=1e-12)
    x, t, log_det, chained = x0, res.t0, 0.0, np.eye(6)
    for _ in range(n_sub):
        Phi = piece.monodromy(x, p, t)
        log_det += np.log(abs(np.linalg.det(Phi)))
        chained = Phi @ chained
        x, t = piece.check(x, p, t).x[:, -1], t + 1.0 / n_sub
    assert log_det == pytest.approx(trace_int, rel=1e-6, abs=1e-8)
    np.testing.assert_allclose(chained, res.floquet.monodromy, rtol=0, atol=1e-6 * np.abs(chained).max())
