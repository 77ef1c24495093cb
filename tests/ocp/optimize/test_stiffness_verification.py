"""Tests of the stiffness optimizer's verification: only stable orbits reached from rest count.

Fast tests judge synthetic candidates; slow ones run the paper-implied category B problem at
C_in = 21, where the best converged start is an unstable orbit (max |mu| ~ 1.5, its transient
from rest 4 % off in L) and must be rejected, and a refinement by CVODES shooting of category
A optima, checked against the collocation orbit and the periodicity target; and the paper-implied
category B optimum at C_in = 15, on both the lift and the stroke-amplitude bound, which only the
shooting between the stroke reversals (amplitude bound on its nodes) refines.
"""
import math

import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.equations import PARAM_NAMES
from ocp.periodic.collocation import Collocation
from ocp.fourier import fourier_table
from ocp.periodic.problem import PeriodicResult
from ocp.periodic.floquet import OnePeriod
from ocp.simulate.shooting import ShootingOptions
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.solvers import Attempt
from ocp.optimize.stiffness import StiffnessOptimizer
from ocp.verification import Verification
from studies import paper

QUICK = dict(collocation=Collocation(n_intervals=10, degree=3), tol=1e-7,
             scan={"k_s": (30.0, 60.0), "k_r": (6.0,), "k_d": (1000.0,)}, scan_wingbeats=8, scan_average=2,
             transient=ShootingOptions(n_wingbeats=10, n_average=3, samples_per_wingbeat=50))


def test_new_options_validate():
    with pytest.raises(ValueError, match="stability_margin"):
        StiffnessOptions(stability_margin=1.0)
    with pytest.raises(ValueError, match="transient_rtol"):
        StiffnessOptions(transient_rtol=0.0)
    with pytest.raises(ValueError, match="refine"):
        StiffnessOptions(refine="mesh")
    with pytest.raises(ValueError, match="refine_trust"):
        StiffnessOptions(refine_trust=())
    with pytest.raises(ValueError, match="recovery_starts"):
        StiffnessOptions(recovery_starts=-1)


@pytest.fixture(scope="module")
def quick_a():
    opt = StiffnessOptimizer("A", build_model(Conventions.reading("literal")),
                             paper.r3_start(StiffnessOptions(**QUICK)), min_lift=0.08, **paper.problem_args("A"))
    yield opt
    opt.close()


def _candidate(name, PL, k_s, verification):
    r = PeriodicResult(status="ok", success=True, L=0.08, PL=PL,
                       params=dict(k_s=k_s, k_r=6.0, k_d=5e4, C_in=21.0))
    return Attempt(name, "max_PL", r, verification=verification)


def test_pick_skips_rejected_candidates_best_first(quick_a):
    rejected = Verification(False, "rejected: unstable (max |mu| = 1.5 > 0.98)")
    accepted = Verification(True, "accepted")
    ranked = [_candidate("best", 0.42, 100.0, rejected), _candidate("second", 0.40, 80.0, accepted),
              _candidate("third", 0.30, 60.0, accepted)]
    assert quick_a._pick("max_PL", ranked).start == "second"
    assert quick_a._pick("max_PL", ranked[:1]) is None
    # a twin of a verified candidate shares its verdict instead of being re-verified
    twin = _candidate("twin", 0.42 * (1 + 1e-6), 100.0 * (1 + 1e-6), None)
    assert quick_a._pick("max_PL", [ranked[0], twin, ranked[1]]).start == "second"
    assert twin.verification is rejected


@pytest.mark.slow
def test_unstable_best_start_is_rejected_and_a_verified_optimum_reported():
    # paper-implied category B at C_in = 21: a max-PL start at these stiffnesses converges to an
    # unstable orbit (PL 0.4186, max |mu| 1.5) that the wing never settles on from rest (its
    # transient reaches L = 0.957); planted as a prior attempt, it ranks first and must lose
    opt = StiffnessOptimizer("B", build_model(), paper.r3_start(StiffnessOptions(refine="none")),
                             **paper.problem_args("B"))
    try:
        params = dict(k_s=102.2, k_r=6.891, k_d=62.29, C_in=21.0)
        planted = opt.solvers.attempt("max_PL", params, opt.transient.run(**params).last_cycles(1), "planted")
        assert planted.success and planted.result.PL > 0.415
        res = opt.optimize(opt.problem(21.0), prior=[planted])
    finally:
        opt.close()
    assert res.status == "ok"
    rejected = res.extra["rejected"]
    assert any(r["start"] == "planted" and "unstable" in r["why"] and "lands elsewhere" in r["why"]
               for r in rejected)
    assert any(r["PL"] > res.PL for r in rejected if r["objective"] == "max_PL")  # a better one was turned down
    assert res.max_floquet_modulus <= 1 - opt.options.stability_margin
    assert res.L_transient == pytest.approx(res.L, rel=0.01) and res.PL_transient == pytest.approx(res.PL, rel=0.01)
    assert res.L >= 1 - 1e-6 and res.extra["lift_active"]
    assert "rejected by the checks" in res.message
    # verifying the planted candidate and the winner is checking time, not optimizing time
    assert res.extra["check_s"] > 0 and res.extra["optimize_s"] > 0
    assert res.extra["optimize_s"] + res.extra["check_s"] <= res.solve_s * (1 + 1e-12)


@pytest.mark.slow
def test_unstable_max_lift_orbits_do_not_stop_the_search_for_a_stable_optimum():
    # with Ke et al.'s added mass (the load from the pitch axis's acceleration) every max-L orbit of
    # category B at C_in = 21 is unstable (max |mu| 1.9 at the scan's point, its transient from rest
    # lands on L 1.63 instead of 2.12): max L cannot be verified, yet stable wingbeats with L >= 1
    # exist, so phase 2 must still run and report its verified max-PL orbit
    model = build_model(Conventions(added_mass="flat_plate_axis_acceleration"))
    opt = StiffnessOptimizer("B", model, paper.r3_start(StiffnessOptions()), **paper.problem_args("B"))
    try:
        res = opt.optimize(opt.problem(21.0))
    finally:
        opt.close()
    max_l = [r for r in res.extra["rejected"] if r["objective"] == "max_L"]
    assert max_l and all("unstable" in r["why"] or "lands elsewhere" in r["why"] for r in max_l)
    assert not any(a.verification is not None and a.verification.accepted
                   for a in res.extra["attempts"] if a.objective == "max_L")
    assert res.status == "ok", res.message
    assert "max L = " in res.message and "is unverified" in res.message
    assert res.extra["objective"] == "max_PL" and res.L >= 1 - 1e-6
    assert res.max_floquet_modulus <= 1 - opt.options.stability_margin
    assert res.L_transient == pytest.approx(res.L, rel=0.01) and res.PL_transient == pytest.approx(res.PL, rel=0.01)
    assert res.extra["max_L"] >= res.L


@pytest.mark.slow
def test_refinement_by_shooting_reaches_the_residual_target_near_the_collocation_optimum():
    opt = StiffnessOptimizer("A", build_model(),
                             paper.r3_start(StiffnessOptions(**{**QUICK, "collocation": Collocation(20, 4)})),
                             **paper.problem_args("A"))
    try:
        res = opt.optimize(opt.problem(21.0))
    finally:
        opt.close()
    assert res.status == "ok" and res.extra["refined"]
    coll = res.extra["collocation"]
    # the same orbit two ways: collocation (20 x 4 Radau) against CVODES shooting (rtol 1e-10)
    assert coll["residual"] > 1e-6  # the collocation orbit alone misses the target ...
    assert res.extra["periodicity_residual"] <= 1e-6  # ... the shooting one meets it
    assert res.PL == pytest.approx(coll["PL"], rel=5e-3)
    assert res.k_s == pytest.approx(coll["k_s"], rel=5e-2) and res.k_r == pytest.approx(coll["k_r"], rel=5e-2)
    assert res.L >= 1 - 1e-6
    assert res.max_floquet_modulus <= 1 - opt.options.stability_margin
    assert res.PL_transient == pytest.approx(res.PL, rel=0.01)
    assert res.extra["mesh"].startswith("single_shooting")
    # the Fourier column is that of the refined orbit
    pr = res.extra["refined_periodic"]
    assert res.extra["fourier"] == fourier_table(pr.t[:-1], pr.x[:, :-1], opt.options.analysis.fourier_basis)


def test_only_results_solved_with_the_amplitude_constraints_count_as_bounded(quick_a):
    # the half peak-to-peak NLP carries max_/min_ variables; the boxed one (bounds inactive) has none
    checks = quick_a.solvers.checks
    assert checks.bounded(PeriodicResult(status="ok", variables={"X": 0.0, "max_phi": 1.0, "min_phi": -1.0}))
    assert not checks.bounded(PeriodicResult(status="ok", variables={"X": 0.0, "mean_lift": 0.1}))


@pytest.mark.slow
def test_optimum_on_the_stroke_bound_is_refined_by_shooting_between_reversals():
    # paper-implied category B at C_in = 15 (the benchmark's optimum after backward continuation:
    # k_s 53.74, k_r 8.774, k_d 55.59) lies on L >= 1 and on (max phi - min phi) / 2 <= pi/2. The
    # exact orbit at these stiffnesses misses L >= 1 by the discretization error; shooting with
    # the stroke's extremes as nodes carries the bound and must meet every check
    opt = StiffnessOptimizer("B", build_model(Conventions.reading("paper-implied")), paper.r3_start(StiffnessOptions()),
                             min_lift=1.0, **paper.problem_args("B"))  # the full study's options
    try:
        params = dict(k_s=53.74, k_r=8.774, k_d=55.59, C_in=15.0)
        start = opt.solvers.attempt("max_PL", params, opt.transient.run(**params).last_cycles(1), "planted")
        assert start.success and start.amplitude_constraints.startswith("enforced")
        v0 = opt.solvers.verify("max_PL", start.result)
        assert v0.accepted and v0.residual > 1e-3  # collocation alone: first order
        r, v, why = opt.solvers.refine("max_PL", start.result, (0.0,), v0.transient)
        solver = opt.solvers.checks.reversal_refiner("max_PL")
    finally:
        opt.close()
    assert why.startswith("fixed stiffnesses: L = ")  # what the plain shooting gives
    assert r is not None and v.accepted, why
    assert r.transcription["method"] == "reversal_shooting"
    assert r.message.startswith("trust region reversal-node shooting")
    assert r.periodicity_residual <= opt.options.refine_tol
    assert r.L >= 1 - 1e-6
    assert v.floquet.max_modulus <= 1 - opt.options.stability_margin
    assert r.PL == pytest.approx(start.result.PL, rel=1e-2)
    # the stroke bound holds on the CVODES trajectory (20000 samples) and is still active there
    pv = np.array([r.params[n] for n in PARAM_NAMES])
    fine = OnePeriod(solver.problem.model.ode, 1.0, n_grid=20000).check(solver.start_state(r), pv, r.t0)
    stroke = 0.5 * (fine.x[0].max() - fine.x[0].min())
    assert stroke == pytest.approx(math.pi / 2, abs=1e-6)
    for a, i in (("theta", 1), ("psi", 2)):
        assert 0.5 * (fine.x[i].max() - fine.x[i].min()) <= opt.solvers.amplitude_bounds[a]
