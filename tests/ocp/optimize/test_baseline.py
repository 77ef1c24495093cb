"""GA + Nelder-Mead baseline: known maxima of analytic objectives, the constraint rule, seeding,
parallel = serial, and a tiny run on the real model."""
from __future__ import annotations

import math
import sys

import pytest

pytest.importorskip("pymoo")

from dynamics import Conventions, build_model  # noqa: E402
from ocp.optimize.baseline import (FAILED_VIOLATION, GANelderMeadOptions, Measured, evaluate_constraints,  # noqa: E402
                          optimize_ga_nm)
from studies.paper import stiffness_problem  # noqa: E402
from ocp.simulate.shooting import ShootingOptions, Simulator  # noqa: E402
from ocp.optimize.options import StiffnessOptions  # noqa: E402
from ocp.verification import VerificationOptions  # noqa: E402
from tests.ocp.optimize._synthetic import BOUND, BOUNDS, Quadratic, unit  # noqa: E402

TINY = ShootingOptions(n_wingbeats=6, n_average=2)


def run(problem, objective, **opts):
    return optimize_ga_nm(problem, GANelderMeadOptions(**opts), objective=objective, amplitude_bound=BOUND)


def test_quadratic_maximum_inside_bounds_is_found():
    peak = {"k_s": 80.0, "k_r": 12.0, "k_d": 2000.0}
    q = Quadratic(peak)
    res = run(stiffness_problem("B", 21.0), q, population=12, generations=5, nm_max_evaluations=300,
              nm_xatol=1e-5, nm_fatol=1e-10)
    assert res.status == "ok" and res.method == "ga-nm"
    for n, v in peak.items():
        assert unit(n, getattr(res, n)) == pytest.approx(unit(n, v), abs=1e-3)
    assert res.PL == pytest.approx(q.PL_max, abs=1e-6)
    assert res.n_evaluations == len({tuple(c.values()) for c in q.calls}) == len(q.calls)
    # every evaluation lies in the Table III box
    for c in q.calls:
        for n in ("k_s", "k_r", "k_d"):
            lo, hi = BOUNDS[n]
            assert lo <= c[n] <= hi
        assert c["C_in"] == 21.0


def test_active_lift_constraint_puts_the_optimum_on_L_equal_min_lift():
    # unconstrained peak at k_s = 40, but L = k_s / 60 >= 1 needs k_s >= 60: the optimum is k_s = 60
    q = Quadratic({"k_s": 40.0, "k_r": 12.0}, lift=lambda p: p["k_s"] / 60.0)
    res = run(stiffness_problem("A", 21.0), q, population=12, generations=5, nm_max_evaluations=200,
              nm_xatol=1e-6, nm_fatol=1e-10)
    assert res.status == "ok"
    assert res.L >= 1.0
    assert res.k_s == pytest.approx(60.0, abs=0.2)
    assert res.k_r == pytest.approx(12.0, abs=0.2)
    assert res.k_d == stiffness_problem("A", 21.0).k_d_fixed


def test_infeasible_lift_is_reported_not_returned_as_an_optimum():
    res = run(stiffness_problem("A", 21.0), Quadratic({"k_s": 40.0}, lift=0.12), population=6, generations=2,
              nm_max_evaluations=5)
    assert not res.success
    assert res.status == "infeasible: best L = 0.12 < 1"
    assert res.L == pytest.approx(0.12)


def test_amplitude_bound_violation_is_infeasible():
    res = run(stiffness_problem("A", 21.0), Quadratic({"k_s": 40.0}, stroke_amp=2.0), population=6, generations=2,
              nm_max_evaluations=5)
    assert not res.success and "stroke_amp" in res.status and "90.0 deg" in res.status


def test_failed_integrations_count_as_infeasible():
    # the peak sits where every integration fails: the answer is the best point that did not fail
    q = Quadratic({"k_s": 150.0, "k_r": 12.0}, fail_above_k_s=100.0)
    res = run(stiffness_problem("A", 21.0), q, population=12, generations=4, nm_max_evaluations=100,
              nm_xatol=1e-6, nm_fatol=1e-10)
    assert res.success and res.k_s <= 100.0
    assert res.k_s == pytest.approx(100.0, abs=1.0)
    assert res.extra["n_failed"] == sum(c["k_s"] > 100.0 for c in q.calls) > 0


def test_evaluate_constraints_and_feasibility_rule():
    prob = stiffness_problem("B", 21.0, min_lift=0.5)
    vals = {"k_s": 30.0, "k_r": 8.0, "k_d": 100.0}
    ev = evaluate_constraints(Measured("ok", 0.3, 0.25, 1.2 * BOUND, 0.5, 0.1), prob, BOUND, vals)
    assert ev.constraints["lift"] == pytest.approx(0.5)
    assert ev.constraints["stroke_amp"] == pytest.approx(0.2)
    assert ev.violation == pytest.approx(0.7) and not ev.feasible
    good = evaluate_constraints(Measured("ok", 0.1, 0.6, 0.5, 0.5, 0.1), prob, BOUND, vals)
    better = evaluate_constraints(Measured("ok", 0.2, 0.6, 0.5, 0.5, 0.1), prob, BOUND, vals)
    failed = evaluate_constraints(Measured("failed: x", math.nan, math.nan, math.nan, math.nan, math.nan),
                                  prob, BOUND, vals)
    nan_pl = evaluate_constraints(Measured("ok", math.nan, 0.6, 0.5, 0.5, 0.1), prob, BOUND, vals)
    assert good.feasible and good.better_than(ev) and not ev.better_than(good)
    assert better.better_than(good) and not good.better_than(better)
    assert ev.better_than(failed) and failed.violation == FAILED_VIOLATION
    assert not nan_pl.feasible and nan_pl.status.startswith("failed")


def test_options_are_validated():
    with pytest.raises(ValueError, match="population"):
        GANelderMeadOptions(population=1)
    with pytest.raises(ValueError, match="nm_initial_step"):
        GANelderMeadOptions(nm_initial_step=0.0)
    with pytest.raises(ValueError, match="amplitude_bound"):
        GANelderMeadOptions(amplitude_bound=0.0)


def test_missing_pymoo_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pymoo.algorithms.soo.nonconvex.ga", None)
    with pytest.raises(ImportError, match=r"wingbeat\[baseline\]"):
        run(stiffness_problem("A", 21.0), Quadratic({"k_s": 40.0}))


# --- the real model, tiny budget (6 wingbeats, 2 averaged) ---------------------------------------

FEASIBLE_A = stiffness_problem("A", 21.0, min_lift=0.05)   # L ~ 0.09 at R3 in our model: 0.05 is reachable
SMALL = dict(population=6, generations=2, nm_max_evaluations=10, shooting=TINY)


def strip_wall(history):
    return [h[1:] for h in history]


@pytest.fixture(scope="module")
def tiny_real():
    return optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=3, **SMALL))


@pytest.fixture(scope="module")
def paper_pitch_model():
    # the paper's rotational coefficient: the model the optimum's Floquet numbers below were measured on
    return build_model(Conventions(rotational_coefficient="thin_airfoil"))


@pytest.fixture(scope="module")
def tiny_paper_pitch(paper_pitch_model):
    return optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=3, **SMALL), model=paper_pitch_model)


def test_real_model_tiny_budget_is_feasible_and_improves_on_the_ga(tiny_real):
    res = tiny_real
    assert res.status == "ok", res.status
    assert res.L >= FEASIBLE_A.min_lift
    assert max(res.stroke_amp_deg, res.rotation_amp_deg, res.deviation_amp_deg) <= 90.0
    assert res.PL >= res.extra["ga_best"]["PL"]
    for n in ("k_s", "k_r"):
        lo, hi = BOUNDS[n]
        assert lo <= getattr(res, n) <= hi
    assert res.n_evaluations == res.extra["n_ga_evaluations"] + res.extra["n_nm_evaluations"]
    assert 0 < res.extra["n_nm_evaluations"] <= SMALL["nm_max_evaluations"]
    # the reported numbers are those of a fresh transient at the reported point
    sim = Simulator(options=TINY).run(res.k_s, res.k_r, res.k_d, res.C_in)
    assert (sim.PL, sim.L) == (res.PL, res.L) == (res.PL_transient, res.L_transient)
    row = res.row()
    assert row["method"] == "ga-nm" and row["case"] == "A@C_in=21" and row["n_evaluations"] == res.n_evaluations


def test_history_is_best_so_far(tiny_real):
    h = tiny_real.history
    assert h and h[-1][2:] == (tiny_real.PL, tiny_real.L, True)
    walls, counts = [e[0] for e in h], [e[1] for e in h]
    assert walls == sorted(walls) and counts == sorted(set(counts))
    assert counts[-1] <= tiny_real.n_evaluations
    feasible = [e for e in h if e[4]]
    assert [e[2] for e in feasible] == sorted(e[2] for e in feasible)
    # once feasible, never infeasible again
    first = next(i for i, e in enumerate(h) if e[4])
    assert all(e[4] for e in h[first:])


def test_same_seed_repeats_exactly_and_another_seed_differs(tiny_real):
    # the search alone repeats (the orbit check of the reported optimum, ~4 s, is tested below)
    again = optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=3, orbit_check=False, **SMALL))
    assert (again.k_s, again.k_r, again.PL, again.n_evaluations) == \
        (tiny_real.k_s, tiny_real.k_r, tiny_real.PL, tiny_real.n_evaluations)
    assert strip_wall(again.history) == strip_wall(tiny_real.history)
    other = optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=4, population=6, generations=2,
                                                            nm_max_evaluations=0, shooting=TINY, orbit_check=False))
    assert other.extra["ga_best"]["k_s"] != tiny_real.extra["ga_best"]["k_s"]


def test_parallel_workers_give_the_serial_result(tiny_real):
    par = optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=3, workers=2, orbit_check=False, **SMALL))
    assert (par.k_s, par.k_r, par.PL, par.L, par.n_evaluations) == \
        (tiny_real.k_s, tiny_real.k_r, tiny_real.PL, tiny_real.L, tiny_real.n_evaluations)
    assert strip_wall(par.history) == strip_wall(tiny_real.history)


@pytest.mark.slow
def test_reported_optimum_carries_the_floquet_verdict_of_its_periodic_orbit(tiny_paper_pitch, paper_pitch_model):
    # the optimum's orbit, by single shooting from the final transient's last wingbeat: measured
    # max |mu| = 0.394 (k_s = 200, k_r = 9.86), periodic to 1e-8, and the 6-wingbeat transient
    # already on it (L, PL within 1e-6), with the paper's rotational coefficient
    res, orbit = tiny_paper_pitch, tiny_paper_pitch.extra["orbit"]
    assert res.status == "ok" and orbit["accepted"] and orbit["verdict"] == "accepted"
    assert res.stable is True and 0 < res.max_floquet_modulus <= 1 - StiffnessOptions().verification.stability_margin
    assert res.max_floquet_modulus == pytest.approx(0.394, abs=5e-3)
    assert orbit["periodicity_residual"] <= 1e-6 and orbit["mesh"].startswith("single_shooting")
    assert orbit["L"] == pytest.approx(res.L_transient, rel=1e-2) and orbit["PL"] == pytest.approx(res.PL, rel=1e-2)
    assert res.row()["max_floquet_modulus"] == res.max_floquet_modulus and res.row()["stable"] is True
    # the same search with a margin the orbit misses: the point is no longer reported as "ok"
    strict = optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=3, verification=VerificationOptions(stability_margin=0.7),
                                                            **SMALL), model=paper_pitch_model)
    assert (strict.k_s, strict.k_r, strict.PL) == (res.k_s, res.k_r, res.PL)
    assert not strict.success
    assert strict.status == "failed: optimum's orbit rejected: unstable (max |mu| = 0.394 > 0.3)"
    # nothing to judge: a custom objective has no model, an infeasible optimum is not reported
    quad = run(stiffness_problem("A", 21.0), Quadratic({"k_s": 40.0}), population=6, generations=2,
               nm_max_evaluations=5)
    assert quad.status == "ok" and quad.stable is None and math.isnan(quad.max_floquet_modulus)
    assert quad.extra["orbit"]["verdict"].startswith("not assessed: a custom objective")
    with pytest.raises(ValueError, match="stability_margin"):
        GANelderMeadOptions(verification=VerificationOptions(stability_margin=1.0))


@pytest.mark.slow
def test_a_verification_transient_of_its_own_checks_the_reported_point(tiny_real):
    # by default the reported point's check reruns the evaluations' transient: PL_transient is its PL
    assert (tiny_real.PL_transient, tiny_real.L_transient) == (tiny_real.PL, tiny_real.L)
    longer = ShootingOptions(n_wingbeats=12, n_average=4)
    res = optimize_ga_nm(FEASIBLE_A, GANelderMeadOptions(seed=3, verification=VerificationOptions(transient=longer),
                                                         **SMALL))
    assert (res.k_s, res.k_r, res.PL, res.n_evaluations) == (tiny_real.k_s, tiny_real.k_r, tiny_real.PL,
                                                             tiny_real.n_evaluations)  # the same search
    expected = Simulator(options=longer).run(res.k_s, res.k_r, res.k_d, res.C_in)
    assert (res.PL_transient, res.L_transient) == (expected.PL, expected.L) and res.PL_transient != res.PL
    assert res.extra["orbit"]["PL_transient"] == expected.PL


def test_real_model_infeasible_lift_is_honest():
    # L >= 1 at C_in = 21 is out of reach of the literal reading (tau_0 = C_in I_xx f^2, L ~ 0.1):
    # say so, with the best L
    model = build_model(Conventions.reading("literal"))
    res = optimize_ga_nm(stiffness_problem("A", 21.0), GANelderMeadOptions(seed=1, population=6, generations=2,
                                                                           nm_max_evaluations=5, shooting=TINY),
                         model=model)
    assert res.status.startswith("infeasible: best L = ") and res.status.endswith(" < 1")
    assert not res.success and res.L < 1.0
    assert f"{res.L:.3g}" in res.status
