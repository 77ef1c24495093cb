"""Batched evaluations of the black-box searches: ``Evaluations`` hands an objective with
``measure_many`` the new points of a batch in one call, and CMA-ES's ``SweepObjective`` reruns a
failed RK4 case by CVODES only (kept apart from test_baseline.py and test_cmaes.py, which are
edited elsewhere)."""
from __future__ import annotations

import numpy as np
import pytest

from ocp.optimize.baseline import Evaluations, Measured, UnitBox
from ocp.optimize.cmaes import CMAESOptions, SweepObjective
from ocp.simulate.rk4 import SweepOptions
from ocp.simulate.shooting import ShootingOptions
from studies.paper import stiffness_problem
from tests.ocp.optimize._synthetic import BOUND


class Batched:
    """PL = k_s / 100 of every point; records each ``measure_many`` batch, refuses single calls."""

    def __init__(self):
        self.batches = []

    def measure_many(self, params):
        self.batches.append([p["k_s"] for p in params])
        return [Measured("ok", p["k_s"] / 100, 2.0, 0.5, 0.3, 0.0) for p in params]

    def __call__(self, params):
        raise AssertionError("a batched objective is called one point at a time")


def test_a_batched_objective_measures_only_the_new_points_of_a_batch_in_one_call():
    problem = stiffness_problem("A", 21.0)
    box = UnitBox(problem)
    objective = Batched()
    evals = Evaluations(problem, box, objective, BOUND, tic=0.0)
    first = evals(np.array([[0.5, 0.5], [0.25, 0.5], [0.5, 0.5]]))
    second = evals(np.array([[0.25, 0.5], [1.0, 0.5]]))
    k_s = [box.values(u)["k_s"] for u in ((0.5, 0.5), (0.25, 0.5), (1.0, 0.5))]
    assert objective.batches == [k_s[:2], k_s[2:]]  # duplicates and cached points not measured again
    assert [ev.PL for ev in first] == [k_s[0] / 100, k_s[1] / 100, k_s[0] / 100]
    assert [ev.PL for ev in second] == [k_s[1] / 100, k_s[2] / 100]
    assert evals.n == 3 and evals.best.PL == k_s[2] / 100
    assert evals.history[0][0] > 1.0  # times from tic = 0, not from the construction
    evals(np.array([[0.25, 0.5]]))
    assert len(objective.batches) == 2  # nothing new: no call


def test_a_case_the_rk4_batch_cannot_read_is_rerun_by_cvodes_alone(monkeypatch):
    # one RK4 step per sample is unstable at category A's k_d = 5e4 near R3 at C_in = 21
    sh = ShootingOptions(n_wingbeats=6, n_average=2)
    objective = SweepObjective(CMAESOptions(sweep=SweepOptions(steps_per_sample=1, shooting=sh)))
    blown = dict(k_s=38.87, k_r=7.477, k_d=5e4, C_in=21.0)
    ok = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
    if objective.simulator.run(**blown).success:
        pytest.skip("RK4 at one step per sample did not fail here on this model")

    def no_rk4_rerun(*args, **kwargs):
        raise AssertionError("the failed case was rerun by RK4 before CVODES")

    monkeypatch.setattr(objective.simulator, "run", no_rk4_rerun)
    a, b = objective.measure_many([blown, ok])
    ref = objective.cvodes(blown)
    assert a.status == "ok" and (a.PL, a.L) == (ref.PL, ref.L) and objective.n_fallback == 1
    assert b.status == "ok" and b.integrator == "rk4"
