"""Tests of the stiffness optimizer's verification: only stable orbits reached from rest count.

Fast tests judge synthetic candidates; slow ones run the paper-implied category B problem at
C_in = 21, where the best converged start is an unstable orbit (max |mu| ~ 1.5, its transient
from rest 4 % off in L) and must be rejected, and a refinement by CVODES shooting of category
A optima, checked against the collocation orbit and the periodicity target.
"""

import pytest

from dynamics import Conventions, build_model
from ocp.periodic.collocation import Collocation
from ocp.fourier import fourier_table
from ocp.periodic.problem import PeriodicResult
from ocp.simulate.shooting import ShootingOptions
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.solvers import Attempt
from ocp.optimize.stiffness import StiffnessOptimizer
from ocp.verification import Verification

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
    opt = StiffnessOptimizer("A", build_model(Conventions.reading("literal")), StiffnessOptions(**QUICK),
                             min_lift=0.08)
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
    opt = StiffnessOptimizer("B", build_model(), StiffnessOptions(refine="none"))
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
def test_refinement_by_shooting_reaches_the_residual_target_near_the_collocation_optimum():
    opt = StiffnessOptimizer("A", build_model(), StiffnessOptions(**{**QUICK, "collocation": Collocation(20, 4)}))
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
