"""CMA-ES on the stiffness problem: known optima of analytic objectives, the box, the feasibility
rule, the best-so-far history, seeding and budgets, and a short run on the real RK4 transient."""
from __future__ import annotations

import math
import sys

import numpy as np
import pytest

pytest.importorskip("cma")

from ocp.optimize.baseline import UnitBox  # noqa: E402
from ocp.optimize import cmaes  # noqa: E402
from ocp.optimize.cmaes import CMAESOptions, SweepObjective, optimize_cmaes, start_point  # noqa: E402
from studies import paper  # noqa: E402
from studies.paper import stiffness_problem  # noqa: E402
from ocp.simulate.rk4 import SweepOptions  # noqa: E402
from ocp.simulate.shooting import ShootingOptions  # noqa: E402
from ocp.status import Status  # noqa: E402
from tests.ocp.optimize._synthetic import BOUND, BOUNDS, Quadratic, unit  # noqa: E402


def run(problem, objective, **opts):
    """From R3, the start these known answers were found from (the library's default is the middle)."""
    return optimize_cmaes(problem, paper.r3_start(CMAESOptions(**opts)), objective=objective, amplitude_bound=BOUND)


def in_box(calls, free=("k_s", "k_r", "k_d")):
    return all(BOUNDS[n][0] <= c[n] <= BOUNDS[n][1] for c in calls for n in free)


def test_quadratic_maximum_inside_the_box_is_found():
    peak = {"k_s": 80.0, "k_r": 12.0, "k_d": 2000.0}
    q = Quadratic(peak)
    res = run(stiffness_problem("B", 21.0), q)
    assert res.status == "ok" and res.method == "cma-es"
    for n, v in peak.items():
        assert unit(n, getattr(res, n)) == pytest.approx(unit(n, v), abs=1e-3)
    assert res.PL == pytest.approx(q.PL_max, abs=1e-7)
    assert res.n_evaluations == len(q.calls)
    assert in_box(q.calls) and all(c["C_in"] == 21.0 for c in q.calls)
    # a custom objective has no model: the point is reported unverified, and says so
    assert res.stable is None and res.extra["orbit"]["accepted"] is None
    assert "custom objective" in res.extra["orbit"]["verdict"]


def test_category_a_keeps_k_d_fixed_and_starts_at_r3():
    prob = stiffness_problem("A", 21.0)
    u0 = start_point(prob, UnitBox(prob), paper.r3_stiffness())
    assert u0 == pytest.approx([unit("k_s", 33.92), unit("k_r", 8.0)])
    q = Quadratic({"k_s": 120.0, "k_r": 30.0})
    res = run(prob, q, sigma0=1e-3, max_evaluations=6)
    # the first generation is drawn around R3 with the tiny step
    assert all(abs(unit("k_s", c["k_s"]) - u0[0]) < 0.01 and abs(unit("k_r", c["k_r"]) - u0[1]) < 0.01
               for c in q.calls)
    assert {c["k_d"] for c in q.calls} == {prob.k_d_fixed} and res.k_d == prob.k_d_fixed


def test_the_default_start_is_the_geometric_middle_of_the_box_and_is_named_so():
    prob = stiffness_problem("B", 21.0)
    u0 = start_point(prob, UnitBox(prob))
    assert u0 == pytest.approx([unit("k_s", math.sqrt(20 * 200)), unit("k_r", 10.0), unit("k_d", math.sqrt(30 * 7000))])
    q = Quadratic({"k_s": 120.0, "k_r": 30.0, "k_d": 100.0})
    res = optimize_cmaes(prob, CMAESOptions(sigma0=1e-3, max_evaluations=7), objective=q, amplitude_bound=BOUND)
    assert all(abs(unit("k_s", c["k_s"]) - u0[0]) < 0.01 and abs(unit("k_d", c["k_d"]) - u0[2]) < 0.01
               for c in q.calls)
    assert res.starts.startswith("middle, sigma0 0.001")
    given = CMAESOptions(first_start={"k_s": 50.0, "k_r": 5.0}, first_start_name="mine", max_evaluations=7)
    assert optimize_cmaes(stiffness_problem("A", 21.0), given, objective=q).starts.startswith("mine, sigma0")
    with pytest.raises(ValueError, match="missing k_d"):
        optimize_cmaes(prob, given, objective=q)


def test_a_maximum_in_a_corner_is_reached_without_leaving_the_box():
    q = Quadratic({}, slope={"k_s": 0.3, "k_r": 0.1})  # PL grows toward (200, 50)
    res = run(stiffness_problem("A", 21.0), q, max_evaluations=1500)
    assert res.status == "ok"
    assert in_box(q.calls, ("k_s", "k_r"))
    assert unit("k_s", res.k_s) == pytest.approx(1.0, abs=1e-4)
    assert unit("k_r", res.k_r) == pytest.approx(1.0, abs=1e-4)


def test_feasibility_rule_reports_the_best_feasible_point_even_when_the_penalty_prefers_an_infeasible_one():
    # the peak (k_s = 40) violates L = k_s / 60 >= 1; with a tiny penalty CMA-ES converges to the
    # infeasible side, yet the reported point is the best feasible evaluation
    q = Quadratic({"k_s": 40.0, "k_r": 12.0}, lift=lambda p: p["k_s"] / 60.0)
    res = run(stiffness_problem("A", 21.0), q, penalty=1e-4)
    assert res.status == "ok" and res.L >= 1.0
    feasible = [c for c in q.calls if c["k_s"] / 60.0 >= 1.0]
    infeasible = [c for c in q.calls if c["k_s"] / 60.0 < 1.0]
    assert feasible and infeasible
    best_feasible = max(feasible, key=lambda c: q.PL_max - (unit("k_s", c["k_s"]) - unit("k_s", 40.0)) ** 2
                        - (unit("k_r", c["k_r"]) - unit("k_r", 12.0)) ** 2)
    assert res.k_s == best_feasible["k_s"] and res.k_r == best_feasible["k_r"]
    # the search itself went where the penalty pointed: past the constraint, toward k_s = 40
    assert min(c["k_s"] for c in infeasible) < 50.0


def test_with_an_exact_penalty_the_optimum_is_on_the_active_lift_constraint():
    q = Quadratic({"k_s": 40.0, "k_r": 12.0}, lift=lambda p: p["k_s"] / 60.0)
    res = run(stiffness_problem("A", 21.0), q)
    assert res.status == "ok" and res.L >= 1.0
    assert res.k_s == pytest.approx(60.0, abs=0.05) and res.k_r == pytest.approx(12.0, abs=0.05)


def test_nothing_feasible_is_reported_as_infeasible_with_the_least_violating_point():
    q = Quadratic({"k_s": 80.0, "k_r": 12.0}, lift=lambda p: 0.2 + 0.5 * unit("k_r", p["k_r"]))
    res = run(stiffness_problem("A", 21.0), q)
    assert Status.parse(res.status) is Status.INFEASIBLE and "best L" in res.status
    assert unit("k_r", res.k_r) == pytest.approx(1.0, abs=1e-3)  # highest L = least violation
    assert res.extra["orbit"]["accepted"] is None


def test_history_is_the_monotone_best_so_far_curve():
    q = Quadratic({"k_s": 40.0, "k_r": 12.0}, lift=lambda p: p["k_s"] / 60.0)
    res = run(stiffness_problem("A", 21.0), q, sigma0=0.05)  # from R3 (k_s 33.9): infeasible first
    h = res.history
    assert len(h) >= 3
    walls, ns, pls, _, feas = zip(*h)
    assert all(b >= a for a, b in zip(walls, walls[1:])) and all(b > a for a, b in zip(ns, ns[1:]))
    assert not feas[0] and feas[-1]  # started infeasible, ended feasible, never back
    first = feas.index(True)
    assert all(feas[first:])
    assert all(b > a for a, b in zip(pls[first:], pls[first + 1:]))
    assert (pls[-1], ns[-1] <= res.n_evaluations) == (res.PL, True)
    assert 0 < walls[-1] <= res.solve_s


def test_the_same_seed_repeats_a_run_and_leaves_numpy_global_state_alone():
    prob = stiffness_problem("B", 21.0)
    state = np.random.get_state()[1].copy()
    runs = [Quadratic({"k_s": 80.0, "k_r": 12.0, "k_d": 2000.0}) for _ in range(3)]
    r0 = run(prob, runs[0], seed=3, max_evaluations=80)
    r1 = run(prob, runs[1], seed=3, max_evaluations=80)
    r2 = run(prob, runs[2], seed=4, max_evaluations=80)
    assert runs[0].calls == runs[1].calls and (r0.k_s, r0.k_r, r0.k_d) == (r1.k_s, r1.k_r, r1.k_d)
    assert [x[1:] for x in r0.history] == [x[1:] for x in r1.history]
    assert runs[2].calls != runs[0].calls
    assert np.array_equal(np.random.get_state()[1], state)


class FakeClock:
    """A ``time`` module for ``ocp.optimize.cmaes`` whose ``perf_counter`` [s] advances only when
    the wrapped objective evaluates: ``step`` per evaluation, from the real clock's reading at
    construction (so the wall times the real clock measures elsewhere stay non-negative)."""

    def __init__(self, objective, step: float):
        import time

        self.objective, self.step, self.start, self.n = objective, step, time.perf_counter(), 0

    def perf_counter(self) -> float:
        return self.start + self.n * self.step

    def __call__(self, p):
        self.n += 1
        return self.objective(p)


def test_budgets_stop_the_search(monkeypatch):
    q = Quadratic({"k_s": 80.0, "k_r": 12.0, "k_d": 2000.0})
    res = run(stiffness_problem("B", 21.0), q, max_evaluations=37)
    assert res.n_evaluations == len(q.calls) == 37
    assert "max_evaluations = 37" in res.message
    # 0.01 s per evaluation against 0.295 s: the budget is spent at the 30th evaluation, and the
    # search stops at the next budget check, before the next batch of at most BATCH candidates
    slow = Quadratic({"k_s": 80.0, "k_r": 12.0, "k_d": 2000.0})
    clock = FakeClock(slow, step=0.01)
    monkeypatch.setattr(cmaes, "time", clock)
    res = run(stiffness_problem("B", 21.0), clock, max_wall_s=0.295)
    assert "max_wall_s = 0.295 s" in res.message
    assert res.n_evaluations == len(slow.calls) == clock.n
    assert 30 <= res.n_evaluations < 30 + cmaes.BATCH


def test_restarts_double_the_population_while_budget_is_left():
    q = Quadratic({"k_s": 80.0, "k_r": 12.0})
    res = run(stiffness_problem("A", 21.0), q, restarts=2, tolx=1e-3, tolfun=1e-6)
    assert "run 0 (popsize 6" in res.message and "run 1 (popsize 12" in res.message
    assert "run 2 (popsize 24" in res.message and "restart(s)" in res.starts
    assert unit("k_s", res.k_s) == pytest.approx(unit("k_s", 80.0), abs=1e-2)


def test_options_are_checked_and_a_missing_cma_names_the_extra(monkeypatch):
    for bad in (dict(sigma0=0.0), dict(sigma0=2.0), dict(max_evaluations=0), dict(max_wall_s=math.nan),
                dict(popsize=1), dict(restarts=-1), dict(penalty=0.0), dict(amplitude_bound=4.0)):
        with pytest.raises(ValueError):
            CMAESOptions(**bad)
    assert CMAESOptions(max_wall_s=math.inf).max_wall_s == math.inf
    monkeypatch.setitem(sys.modules, "cma", None)
    with pytest.raises(ImportError, match=r"wingbeat\[cmaes\]"):
        optimize_cmaes(stiffness_problem("A", 21.0), objective=Quadratic({"k_s": 80.0}))


def test_a_short_run_on_the_rk4_transient_reports_what_it_measured():
    # 6-wingbeat transients, 30 evaluations, no orbit check: the wiring, not the optimum
    sweep = SweepOptions(steps_per_sample=2, shooting=ShootingOptions(n_wingbeats=6, n_average=2))
    opts = paper.r3_start(CMAESOptions(max_evaluations=30, sweep=sweep, orbit_check=False))
    prob = stiffness_problem("B", 21.0, min_lift=0.08)
    res = optimize_cmaes(prob, opts)
    assert res.n_evaluations == 30 and Status.parse(res.status) is Status.OK
    assert res.extra["orbit"]["verdict"] == "not assessed: orbit_check=False"
    # the reported numbers are those of the RK4 transient at the reported stiffnesses
    again = SweepObjective(opts)(dict(k_s=res.k_s, k_r=res.k_r, k_d=res.k_d, C_in=21.0))
    assert (again.PL, again.L) == pytest.approx((res.PL, res.L), rel=1e-12)
    assert res.L >= 0.08 and res.PL == max(h[2] for h in res.history if h[4])


def test_sweep_objective_reruns_a_failed_rk4_transient_by_cvodes():
    # one RK4 step per sample is unstable at category A's k_d = 5e4 near R3 at C_in = 21 on the model
    # without added mass (where this point was found)
    from dynamics import Conventions, build_model
    model = build_model(Conventions(added_mass="none"))
    sh = ShootingOptions(n_wingbeats=6, n_average=2)
    params = dict(k_s=38.87, k_r=7.477, k_d=5e4, C_in=21.0)
    coarse = SweepObjective(CMAESOptions(sweep=SweepOptions(steps_per_sample=1, shooting=sh)), model)
    raw = coarse.simulator.run(**params)
    assert not raw.success, "RK4 at one step per sample no longer fails here: the fallback is not exercised"
    res = coarse(params)
    assert res.status == "ok" and coarse.n_fallback == 1
    ref = coarse.cvodes(params)
    assert (res.PL, res.L) == (ref.PL, ref.L)
    no_fallback = SweepObjective(CMAESOptions(sweep=SweepOptions(steps_per_sample=1, shooting=sh),
                                              cvodes_fallback=False), model)
    assert no_fallback(params).status != "ok"


@pytest.mark.slow
def test_the_reported_point_is_verified_as_the_gas_is():
    # 10-wingbeat transients: the orbit check runs (CVODES transient, shooting, Floquet)
    sweep = SweepOptions(steps_per_sample=2, shooting=ShootingOptions(n_wingbeats=10, n_average=3))
    res = optimize_cmaes(stiffness_problem("B", 21.0, min_lift=0.08),
                         paper.r3_start(CMAESOptions(max_evaluations=60, sweep=sweep)))
    orbit = res.extra["orbit"]
    assert orbit["accepted"] in (True, False) and orbit["verdict"]
    assert math.isfinite(orbit["PL"]) and math.isfinite(res.max_floquet_modulus)
    assert res.stable is not None and res.extra["check_s"] > 0
    # PL_transient is the verification's CVODES transient, close to the RK4 one of the search
    assert res.PL_transient == orbit["PL_transient"]
    assert res.PL_transient == pytest.approx(res.PL, rel=1e-3)
    assert (Status.parse(res.status) is Status.OK) == bool(orbit["accepted"])
