"""The pseudo-arclength corrector: its Jacobian against finite differences, folds passed, step control."""

import numpy as np
import pytest

from ocp.continuation import bifurcations as bif
from ocp.continuation.arclength import Arclength, ArclengthOptions, CorrectorFailed, Evaluation
from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp.continuation._systems import duffing


class SCurve:
    """``F(u, lam) = u^3 - 3 u - lam``: folds at (u, lam) = (-1, 2) and (1, -2)."""

    calls = 0

    def evaluate(self, u, lam):
        self.calls += 1
        u = np.asarray(u, float)
        return Evaluation(u ** 3 - 3 * u - lam, np.diag(3 * u ** 2 - 3), -np.ones(1))


def test_a_fold_passed_twice_and_located():
    arc = Arclength(SCurve(), ArclengthOptions(step=0.1, max_step=0.3, tol=1e-12))
    res = arc.run([-2.2], -3.0, 3.0)
    assert res.outcome.ok, res.outcome
    lam = np.array([p.lam for p in res.points])
    u = np.array([p.u[0] for p in res.points])
    assert np.max(np.abs(u ** 3 - 3 * u - lam)) < 1e-11
    # the parameter goes up to the fold at 2, back down to -2, then up to the end of the range
    turns = np.flatnonzero(np.diff(np.sign(np.diff(lam))))
    assert len(turns) == 2
    assert lam[-1] == pytest.approx(3.0, abs=1e-12) and u[-1] > 2
    folds = []
    for a, b in zip(res.points[:-1], res.points[1:]):
        if a.tangent[-1] * b.tangent[-1] < 0:
            loc = bif.locate(arc, "fold", a, b, tol=1e-12)
            assert loc.outcome.ok
            folds.append((loc.point.u[0], loc.point.lam))
    assert np.allclose(folds, [(-1.0, 2.0), (1.0, -2.0)], atol=1e-6)


def test_the_branch_that_turns_back_out_of_the_range_is_not_reached():
    # from lam = 1.5 towards 3 on the lower piece: the fold at 2 sends it back below 1.5
    arc = Arclength(SCurve(), ArclengthOptions(step=0.1, max_step=0.3, tol=1e-12))
    res = arc.run([-1.53], 1.5, 3.0)
    assert res.outcome.status.value == "not reached"
    assert "turned back" in res.outcome.reason
    assert max(p.lam for p in res.points) == pytest.approx(2.0, abs=0.05)


def test_max_points_and_the_smallest_step():
    arc = Arclength(SCurve(), ArclengthOptions(step=0.01, max_step=0.01, min_step=1e-3, max_points=5))
    res = arc.run([-2.2], -3.0, 3.0)
    assert res.outcome.status.value == "not reached" and len(res.points) == 5

    class Failing(SCurve):
        def evaluate(self, u, lam):
            if lam > -2.9:
                raise RuntimeError("integrator failed")
            return super().evaluate(u, lam)

    res = Arclength(Failing(), ArclengthOptions(step=0.1, min_step=1e-3)).run([-2.2], -3.0, 3.0)
    assert res.outcome.status.value == "failed" and "smallest step" in res.outcome.reason
    assert all(p.lam <= -2.9 for p in res.points)


def test_a_start_that_does_not_converge_fails():
    class NoRoot(SCurve):
        def evaluate(self, u, lam):
            u = np.asarray(u, float)
            return Evaluation(u ** 2 + 1.0 + 0 * lam, np.diag(2 * u), np.zeros(1))

    res = Arclength(NoRoot()).run([0.3], 0.0, 1.0)
    assert res.outcome.status.value == "failed" and not res.points


@pytest.mark.parametrize("kwargs", [dict(step=0), dict(min_step=1.0, step=0.5), dict(grow=1.0),
                                    dict(max_iterations=0), dict(predictor="quadratic"),
                                    dict(parameter_weight=-1)])
def test_options_are_checked(kwargs):
    with pytest.raises(ValueError):
        ArclengthOptions(**kwargs)


@pytest.mark.parametrize("log_parameter", [False, True])
def test_the_corrector_jacobian_against_finite_differences(log_parameter):
    """[F_u F_lam; tau^T W] from the variational equations (state and parameter sensitivities)
    against central differences of the residual, through the period map integrated by CVODES."""
    system = PeriodicOrbitSystem(duffing(), [1.5, 0.2, 1.0, 0.5], 0, log_parameter=log_parameter, name="w")
    arc = Arclength(system, ArclengthOptions(parameter_weight=3.0))
    y = np.array([0.4, -0.7, system.coordinate(1.5)])  # not a solution: the Jacobian holds anywhere
    y_k = y + np.array([0.01, 0.02, -0.01])
    tau = np.array([0.3, -0.5, 0.2])
    h = 0.05
    G, J = arc.augmented(system.evaluate(y[:-1], y[-1]), y, y_k, tau, h)
    J_fd = np.zeros_like(J)
    step = 1e-5
    for j in range(y.size):
        e = np.zeros(y.size)
        e[j] = step
        Gp = arc.augmented(system.evaluate((y + e)[:-1], (y + e)[-1]), y + e, y_k, tau, h)[0]
        Gm = arc.augmented(system.evaluate((y - e)[:-1], (y - e)[-1]), y - e, y_k, tau, h)[0]
        J_fd[:, j] = (Gp - Gm) / (2 * step)
    assert np.max(np.abs(J - J_fd)) < 1e-6 * max(1.0, np.max(np.abs(J)))
    # the arclength row is exact: tau^T W with W = diag(1, 1, w^2)
    assert np.allclose(J[-1], tau * [1, 1, 9.0])


def test_the_corrector_lands_on_the_hyperplane():
    arc = Arclength(SCurve(), ArclengthOptions(tol=1e-12))
    start = arc.start([-2.2], -3.0, 1.0)
    y, ev, it = arc.correct(start.y + 0.2 * start.tangent, start.y, start.tangent, 0.2)
    assert abs(arc.norm(start.tangent) - 1) < 1e-12
    assert float(np.sum(arc._weights(1) * start.tangent * (y - start.y))) == pytest.approx(0.2, abs=1e-12)
    assert abs(ev.F[0]) < 1e-12 and 1 <= it <= 5
    with pytest.raises(CorrectorFailed):
        arc.correct(start.y + 5 * start.tangent, start.y, start.tangent, 5.0, limit=0.1)
