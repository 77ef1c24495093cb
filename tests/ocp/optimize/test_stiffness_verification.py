"""Tests of the stiffness optimizer's verification: only stable orbits reached from rest count.

Fast tests judge synthetic candidates; slow ones run the paper-implied category B problem at
C_in = 21, where the best converged start is an unstable orbit (max |mu| ~ 1.5, its transient
from rest 4 % off in L) and must be rejected, and a refinement by CVODES shooting of category
A optima, checked against the collocation orbit and the periodicity target; and the paper-implied
category B optimum at C_in = 15, on both the lift and the stroke-amplitude bound, which only the
shooting between the stroke reversals (amplitude bound on its nodes) refines. Then when the
refinement reports the exact orbit at the collocation stiffnesses instead of a trust-region
re-solve (faked decisions, and category A at C_in = 21 on the 20 x 4 mesh, where the re-solve
gains 3.9e-6 of PL), and the candidates' RK4 transients against the reported point's CVODES one.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.equations import PARAM_NAMES
from ocp.periodic.collocation import Collocation
from ocp.fourier import fourier_table
from ocp.periodic.problem import PeriodicResult
from ocp.periodic.floquet import FloquetResult, OnePeriod
from ocp.simulate.shooting import ShootingOptions, SimulationResult
from ocp.optimize.checks import LIFT_SLACK, NEWTON_TARGET, refine_gain
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.problem import OptimumResult
from ocp.optimize.solvers import Attempt, StartSolvers
from ocp.optimize.starts import Start
from ocp.optimize.stiffness import StiffnessOptimizer
from ocp.verification import Verification, VerificationOptions
from studies import paper

QUICK = dict(collocation=Collocation(n_intervals=10, degree=3), tol=1e-7,
             scan={"k_s": (30.0, 60.0), "k_r": (6.0,), "k_d": (1000.0,)}, scan_wingbeats=8, scan_average=2,
             verification=VerificationOptions(transient=ShootingOptions(n_wingbeats=10, n_average=3,
                                                                        samples_per_wingbeat=50)))


def test_new_options_validate():
    with pytest.raises(ValueError, match="stability_margin"):
        StiffnessOptions(verification=VerificationOptions(stability_margin=1.0))
    with pytest.raises(ValueError, match="transient_rtol"):
        StiffnessOptions(verification=VerificationOptions(transient_rtol=0.0))
    with pytest.raises(ValueError, match="refine"):
        StiffnessOptions(refine="mesh")
    with pytest.raises(ValueError, match="refine_trust"):
        StiffnessOptions(refine_trust=())
    with pytest.raises(ValueError, match="recovery_starts"):
        StiffnessOptions(recovery_starts=-1)
    with pytest.raises(ValueError, match="refine_gain_rtol"):
        StiffnessOptions(refine_gain_rtol=-1e-5)
    with pytest.raises(ValueError, match="refine_gain_rtol"):
        StiffnessOptions(refine_gain_rtol=math.inf)
    with pytest.raises(ValueError, match="candidate_transient"):
        StiffnessOptions(candidate_transient="euler")
    assert StiffnessOptions(refine_gain_rtol=0.0, candidate_transient="cvodes").refine_gain_rtol == 0.0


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
    best, checked = quick_a._pick("max_PL", ranked)
    assert best.start == "second" and checked == ranked  # already verified: the same records
    assert quick_a._pick("max_PL", ranked[:1]) == (None, ranked[:1])
    # a twin of a verified candidate shares its verdict instead of being re-verified, in a new
    # record: the one given keeps no verdict
    twin = _candidate("twin", 0.42 * (1 + 1e-6), 100.0 * (1 + 1e-6), None)
    best, checked = quick_a._pick("max_PL", [ranked[0], twin, ranked[1]])
    assert best.start == "second" and checked[0] is ranked[0] and checked[2] is ranked[1]
    assert checked[1] is not twin and checked[1].start == "twin" and checked[1].result is twin.result
    assert checked[1].verification is rejected and twin.verification is None


def test_attempts_are_records_that_do_not_change():
    a = _candidate("best", 0.42, 100.0, None)
    with pytest.raises(AttributeError):
        a.verification = Verification(True, "accepted")
    assert a != replace(a) and a == a  # equal only to itself (its result holds arrays), hashable by identity
    assert len({a, replace(a)}) == 2


@pytest.mark.slow
def test_unstable_best_start_is_rejected_and_a_verified_optimum_reported():
    # paper-implied category B at C_in = 21: a max-PL start at these stiffnesses converges to an
    # unstable orbit (PL 0.4186, max |mu| 1.5) that the wing never settles on from rest (its
    # transient reaches L = 0.957); planted as a prior attempt, it ranks first and must lose. The
    # numbers are those of the paper's rotational coefficient: the reading paper-pitch
    opt = StiffnessOptimizer("B", build_model(Conventions.reading("paper-pitch")),
                             paper.r3_start(StiffnessOptions(refine="none")), **paper.problem_args("B"))
    try:
        params = dict(k_s=102.2, k_r=6.891, k_d=62.29, C_in=21.0)
        planted = opt.solvers.attempt(Start("max_PL", params, opt.transient.run(**params).last_cycles(1), "planted"))
        assert planted.success and planted.result.PL > 0.415
        res = opt.optimize(opt.problem(21.0), prior=[planted])
    finally:
        opt.close()
    assert res.status == "ok"
    rejected = res.extra["rejected"]
    assert any(r["start"] == "planted" and "unstable" in r["why"] and "lands elsewhere" in r["why"]
               for r in rejected)
    assert any(r["PL"] > res.PL for r in rejected if r["objective"] == "max_PL")  # a better one was turned down
    assert res.max_floquet_modulus <= 1 - opt.options.verification.stability_margin
    assert res.L_transient == pytest.approx(res.L, rel=0.01) and res.PL_transient == pytest.approx(res.PL, rel=0.01)
    # an NLP optimum on its lift bound, or a polish beside the planted candidate: the best wingbeat
    # reached from rest there, which stops on the bound to the RK4 transient's accuracy
    assert res.L >= 1 - 1e-6 and (res.extra["lift_active"] or (res.extra.get("polished") and res.L <= 1.002))
    assert "rejected by the checks" in res.message
    # verifying the planted candidate and the winner is checking time, not optimizing time
    assert res.extra["check_s"] > 0 and res.extra["optimize_s"] > 0
    assert res.extra["optimize_s"] + res.extra["check_s"] <= res.solve_s * (1 + 1e-12)


@pytest.mark.slow
def test_unstable_max_lift_orbits_do_not_stop_the_search_for_a_stable_optimum():
    # with Ke et al.'s added mass (the load from the pitch axis's acceleration) every max-L orbit of
    # category B at C_in = 21 is unstable (max |mu| 1.9 at the scan's point, its transient from rest
    # lands on L 1.63 instead of 2.12): max L cannot be verified, yet stable wingbeats with L >= 1
    # exist, so phase 2 must still run and report its verified max-PL orbit (all found with the
    # paper's rotational coefficient)
    model = build_model(Conventions(added_mass="flat_plate_axis_acceleration", rotational_coefficient="thin_airfoil"))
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
    assert res.max_floquet_modulus <= 1 - opt.options.verification.stability_margin
    assert res.L_transient == pytest.approx(res.L, rel=0.01) and res.PL_transient == pytest.approx(res.PL, rel=0.01)
    assert res.extra["max_L"] >= res.L


@pytest.fixture(scope="module")
def full_mesh_a():
    """Paper-implied category A at C_in = 21 on the studies' 20 x 4 mesh: the optimizer and its
    unrefined optimum (L >= 1 active)."""
    opt = StiffnessOptimizer("A", build_model(),
                             paper.r3_start(StiffnessOptions(**{**QUICK, "collocation": Collocation(20, 4)})),
                             **paper.problem_args("A"))
    try:
        yield opt, opt.optimize(opt.problem(21.0), refine=False)
    finally:
        opt.close()


@pytest.mark.slow
def test_refinement_by_shooting_reaches_the_residual_target_near_the_collocation_optimum(full_mesh_a):
    opt, found = full_mesh_a
    before = (found.PL, found.k_s, found.message, found.solve_s, found.extra.keys(), found.extra["fourier"])
    (res,) = opt.refine([found])
    assert res.status == "ok" and res.extra["refined"]
    coll = res.extra["collocation"]
    # refine made a new record and left the one it was given as it was (the collocation optimum)
    assert res is not found and res.extra is not found.extra and not found.extra["refined"]
    assert (found.PL, found.k_s, found.message, found.solve_s, found.extra.keys(), found.extra["fourier"]) == before
    assert (coll["PL"], coll["k_s"], coll["result"]) == (found.PL, found.k_s, found.extra["periodic"])
    assert res.message.startswith(found.message + "; refined by shooting")
    # the same orbit two ways: collocation (20 x 4 Radau) against CVODES shooting (rtol 1e-10)
    assert coll["residual"] > 1e-6  # the collocation orbit alone misses the target ...
    assert res.extra["periodicity_residual"] <= 1e-6  # ... the shooting one meets it
    assert res.PL == pytest.approx(coll["PL"], rel=5e-3)
    assert res.k_s == pytest.approx(coll["k_s"], rel=5e-2) and res.k_r == pytest.approx(coll["k_r"], rel=5e-2)
    assert res.L >= 1 - 1e-6
    assert res.max_floquet_modulus <= 1 - opt.options.verification.stability_margin
    assert res.PL_transient == pytest.approx(res.PL, rel=0.01)
    assert res.extra["mesh"].startswith("single_shooting")
    # the Fourier column is that of the refined orbit
    pr = res.extra["refined_periodic"]
    assert res.extra["fourier"] == fourier_table(pr.t[:-1], pr.x[:, :-1], opt.options.analysis.fourier_basis)


def _wingbeat(n=40, stroke=1.2):
    """A synthetic periodic wingbeat: ``(t, x)`` on n + 1 points of [0, 1] wingbeats, angles in rad."""
    t = np.linspace(0.0, 1.0, n + 1)
    x = np.zeros((6, n + 1))
    x[0], x[2] = stroke * np.sin(2 * np.pi * t), 0.5 * np.cos(2 * np.pi * t)
    x[3], x[5] = 2 * np.pi * stroke * np.cos(2 * np.pi * t), -np.pi * np.sin(2 * np.pi * t)
    return t, x


def _orbit(k_s, PL, L, transcription, **kw):
    t, x = _wingbeat()
    return PeriodicResult(status="ok", success=True, params=dict(k_s=k_s, k_r=6.0, k_d=5e4, C_in=21.0), PL=PL, L=L,
                          t=t, x=x, amplitudes={"phi": 1.2, "theta": 0.0, "psi": 0.5}, transcription=transcription, **kw)


def _checks(L, PL, mu, residual):
    t, x = _wingbeat()
    tr = SimulationResult(params={}, status="ok", t=t, x=x, L=L, PL=PL)
    return Verification(True, "accepted", residual, FloquetResult(np.array([mu]), np.eye(1), mu, True), tr)


def _verified_row(k_s=40.0, PL=0.40, L=0.09):
    """A collocation optimum as ``StiffnessOptimizer.optimize(..., refine=False)`` leaves it: verified, unrefined."""
    coll = _orbit(k_s, PL, L, {"method": "collocation", "scheme": "radau", "n_intervals": 10, "degree": 3,
                                "events": "omega_z+omega_z"})
    v = _checks(L, PL, 0.5, 1e-3)
    return OptimumResult(case="A@C_in=21", category="A", C_in=21.0, method="collocation", status="ok", k_s=k_s,
                         k_r=6.0, k_d=5e4, PL=PL, L=L, stroke_amp_deg=68.75, rotation_amp_deg=28.65,
                         deviation_amp_deg=0.0, stable=True, max_floquet_modulus=0.5, PL_transient=PL,
                         L_transient=L, solve_s=2.0, message="max_PL: best from start 'R3'",
                         extra=dict(periodic=coll, objective="max_PL", verification=v, floquet=v.floquet,
                                    transient=v.transient, periodicity_residual=1e-3, check_s=1.0, optimize_s=0.5,
                                    refined=False, mesh="radau 10x3 (omega_z+omega_z)", fourier={"old": 1.0},
                                    lift_active=False))


def test_refine_returns_new_records_and_leaves_its_inputs_untouched(quick_a, monkeypatch):
    """The shooting solves faked (one refined orbit, one refusal): refine builds new records from them."""
    refined = _orbit(41.0, 0.41, 0.0905, {"method": "single_shooting", "n_intervals": 1, "rtol": 1e-10},
                     message="trust region 1", iterations=3)
    planned = [(refined, _checks(0.0905, 0.41, 0.6, 1e-9), ""), (None, None, "no convergence")]
    calls = []

    def run(batch):
        calls.extend(batch)
        return planned[:len(batch)]

    monkeypatch.setattr(quick_a._side, "run", run)
    monkeypatch.setattr(quick_a, "_bound_active", lambda res: False)
    ok, refused, unverified = _verified_row(), _verified_row(k_s=50.0), _verified_row()
    unverified.extra["verification"] = Verification(False, "rejected: unstable")

    def snapshot(r):
        return (r.k_s, r.PL, r.L, r.stable, r.max_floquet_modulus, r.solve_s, r.message, r.status, r.extra.keys(),
                r.extra["refined"], r.extra["check_s"], r.extra["fourier"], r.extra["periodic"], r.extra["mesh"])

    given = [ok, refused, unverified]
    before = [snapshot(r) for r in given]
    extras = [r.extra for r in given]
    out = quick_a.refine(given)
    assert [snapshot(r) for r in given] == before and [r.extra for r in given] == extras
    assert all(r.extra is e for r, e in zip(given, extras))  # not even replaced
    assert [(c[0], c[1][0], c[1][1]) for c in calls] == [(StartSolvers.refine, "max_PL", ok.extra["periodic"]),
                                                         (StartSolvers.refine, "max_PL", refused.extra["periodic"])]
    new, kept, same = out
    assert new is not ok and new.extra is not ok.extra and kept is not refused and same is unverified
    # the refined one carries the shooting orbit's numbers, the collocation ones kept aside
    assert (new.k_s, new.PL, new.L, new.max_floquet_modulus, new.status) == (41.0, 0.41, 0.0905, 0.6, "ok")
    assert new.extra["refined"] and new.extra["refined_periodic"] is refined
    assert new.extra["periodic"] is ok.extra["periodic"]  # continuation warm-starts from the collocation orbit
    assert new.extra["collocation"]["PL"] == 0.40 and new.extra["collocation"]["k_s"] == 40.0
    assert new.extra["periodicity_residual"] == 1e-9 and new.extra["mesh"].startswith("single_shooting")
    assert new.extra["fourier"] != {"old": 1.0}
    assert new.message.startswith(ok.message + "; refined by shooting (trust region 1, 3 iterations)")
    share = new.extra["refine_s"]
    assert share > 0 and new.solve_s == 2.0 + share and new.extra["check_s"] == 1.0 + share
    # the refused one: a new record with the collocation numbers and why
    assert (kept.k_s, kept.PL, kept.extra["refined"]) == (50.0, 0.40, False)
    assert kept.message == refused.message + ("; shooting refinement not used (no convergence): collocation orbit "
                                              "reported, periodicity residual 0.001 > 1e-06")
    # a refined record is not refined again
    calls.clear()
    assert quick_a.refine([new])[0] is new and calls == []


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
    # the stroke's extremes as nodes carries the bound and must meet every check (the benchmark
    # ran with the paper's rotational coefficient: the reading paper-pitch)
    opt = StiffnessOptimizer("B", build_model(Conventions.reading("paper-pitch")), paper.r3_start(StiffnessOptions()),
                             min_lift=1.0, **paper.problem_args("B"))  # the full study's options
    try:
        params = dict(k_s=53.74, k_r=8.774, k_d=55.59, C_in=15.0)
        start = opt.solvers.attempt(Start("max_PL", params, opt.transient.run(**params).last_cycles(1), "planted"))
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
    assert r.periodicity_residual <= opt.options.verification.refine_tol
    assert r.L >= 1 - 1e-6
    assert v.floquet.max_modulus <= 1 - opt.options.verification.stability_margin
    assert r.PL == pytest.approx(start.result.PL, rel=1e-2)
    # the stroke bound holds on the CVODES trajectory (20000 samples) and is still active there
    pv = np.array([r.params[n] for n in PARAM_NAMES])
    fine = OnePeriod(solver.problem.model.ode, 1.0, n_grid=20000).check(solver.start_state(r), pv, r.t0)
    stroke = 0.5 * (fine.x[0].max() - fine.x[0].min())
    assert stroke == pytest.approx(math.pi / 2, abs=1e-6)
    for a, i in (("theta", 1), ("psi", 2)):
        assert 0.5 * (fine.x[i].max() - fine.x[i].min()) <= opt.solvers.amplitude_bounds[a]


# --- the trust-region re-solve only where the optimum moves (StiffnessOptions.refine_gain_rtol) --
def _exact(result, L, PL, mu=0.3, residual=1e-8):
    """An exact orbit at ``result``'s stiffnesses as Checks.exact_orbit makes it (synthetic numbers)."""
    t, x = _wingbeat()
    return PeriodicResult(status="ok", success=True, params=dict(result.params), L=L, PL=PL, t=t, x=x,
                          amplitudes={"phi": 1.2, "theta": 0.0, "psi": 0.5}, periodicity_residual=residual,
                          floquet=FloquetResult(np.array([mu]), np.eye(1), mu, mu < 1), guess="the transient from rest",
                          transcription={"method": "single_shooting", "n_intervals": 1, "rtol": 1e-10,
                                         "solver": "newton"})


@pytest.fixture
def refine_case(quick_a, monkeypatch):
    """quick_a's checks with the exact orbit, the multiplier and the trust-region loop faked:
    returns (checks, collocation optimum on L >= 0.08, its transient, plan, calls)."""
    checks = quick_a.solvers.checks
    coll = _orbit(40.0, 0.39, 0.08, {"method": "collocation"})
    t, x = _wingbeat()
    transient = SimulationResult(params=dict(coll.params), status="ok", t=t, x=x, L=0.08, PL=0.39)
    plan = dict(L=0.08 + 1e-6, mu=0.3)
    calls = []
    monkeypatch.setattr(checks, "lift_multiplier", lambda objective, result: -0.03)

    def exact_orbit(objective, result, transient=None):
        calls.append(("exact", objective))
        return _exact(result, plan["L"], 0.39, plan["mu"]), ""

    def refine_in(objective, result, regions, transient, reversal):
        calls.append(("trust regions", regions, result))
        return None, None, ["+-5 %: planted"]

    def lift_raised(objective, result, exact):
        calls.append(("raised", exact.L))
        return None, math.nan, f"the exact orbit's L = {exact.L:.8g} < 0.08; with the bound raised: planted"

    monkeypatch.setattr(checks, "exact_orbit", exact_orbit)
    monkeypatch.setattr(checks, "_refine_in", refine_in)
    monkeypatch.setattr(checks, "_lift_raised", lift_raised)
    return checks, coll, transient, plan, calls


def test_re_solve_skipped_when_the_exact_orbit_passes_and_would_gain_too_little(refine_case):
    checks, coll, transient, plan, calls = refine_case
    r, v, why = checks.refine("max_PL", coll, None, transient)
    assert calls == [("exact", "max_PL")]  # no trust region was tried
    assert r is not None and r.transcription["solver"] == "newton" and why == ""
    assert r.message.startswith("exact orbit at the collocation stiffnesses, Newton from the transient from rest; "
                                "trust-region re-solve skipped: first-order PL gain 7.7e-08 of PL < 1e-05")
    assert v.accepted and v.transient is transient  # the same stiffnesses: its transient is not run again


@pytest.mark.parametrize("plan, why", [
    (dict(L=0.09, mu=0.3), "first-order PL gain 0.00077 of PL >= refine_gain_rtol 1e-05"),  # the optimum moves
    # infeasible there, and at the collocation optimum with the lift bound raised
    (dict(L=0.08 - 1e-5, mu=0.3), "the exact orbit's L = 0.07999 < 0.08; with the bound raised: planted"),
    (dict(L=0.08 + 1e-6, mu=0.99), "rejected: unstable (max |mu| = 0.99 > 0.98)"),  # the margin binds
])
def test_re_solve_runs_from_the_collocation_orbit_when_the_exact_orbit_does_not_do(refine_case, plan, why):
    checks, coll, transient, planned, calls = refine_case
    planned.update(plan)
    r, v, notes = checks.refine("max_PL", coll, None, transient)
    raised = [c for c in calls if c[0] == "raised"]
    assert raised == ([("raised", plan["L"])] if plan["L"] < 0.08 else [])  # only below the bound
    calls[:] = [c for c in calls if c[0] != "raised"]
    assert [c[0] for c in calls] == ["exact", "trust regions"]
    assert calls[1][1] == checks.options.refine_trust and calls[1][2] is coll  # warm-started as before
    assert r is None and notes == f"exact orbit not reported ({why}); +-5 %: planted"


def test_no_exact_orbit_where_the_decision_cannot_be_a_skip(refine_case, monkeypatch):
    checks, coll, transient, plan, calls = refine_case
    checks.refine("max_PL", coll, (0.0,), transient)  # an amplitude bound active: the optimizer's fixed region
    assert calls == [("trust regions", (0.0,), coll)]
    calls.clear()
    checks.refine("max_L", coll, None, transient)  # an infeasible row's max-L point
    assert [c[0] for c in calls] == ["trust regions"]
    calls.clear()
    checks.refine("max_PL", _orbit(40.0, 0.39, 0.09, {}), None, transient)  # the lift constraint inactive
    assert [c[0] for c in calls] == ["trust regions"]
    calls.clear()
    monkeypatch.setattr(checks, "options", replace(checks.options, refine_gain_rtol=0.0))  # the old behaviour
    checks.refine("max_PL", coll, None, transient)
    assert [c[0] for c in calls] == ["trust regions"]


def test_refined_row_of_an_exact_orbit_keeps_the_collocation_lift_activity(quick_a, monkeypatch):
    # the exact orbit's L lies above min_lift by the discretization error: its row still says that
    # the optimum is on the lift constraint, and it is reported as refined by shooting
    row = _verified_row(L=0.08)
    row.extra["lift_active"] = True
    exact = _exact(row.extra["periodic"], 0.08 + 3e-5, 0.40)
    exact.message = "exact orbit at the collocation stiffnesses"
    monkeypatch.setattr(quick_a._side, "run", lambda batch: [(exact, _checks(0.08 + 3e-5, 0.40, 0.3, 1e-8), "")])
    monkeypatch.setattr(quick_a, "_bound_active", lambda res: False)
    (new,) = quick_a.refine([row])
    assert new.extra["refined"] and new.extra["lift_active"] and new.L == 0.08 + 3e-5
    assert new.extra["mesh"] == "single_shooting 1 interval(s) (CVODES rtol 1e-10)"
    assert new.extra["refine_trust"] == "exact orbit at the collocation stiffnesses"


# --- candidates' transients by RK4, the reported one's by CVODES (candidate_transient) ----------
def _screening_side(plan, calls):
    """A SideBySide.run that answers StartSolvers.screen / confirm from ``plan[name] = (screened verdict,
    CVODES verdict)`` (a candidate is known by its k_s, ``_candidate``'s names are not in the call)."""
    def run(batch):
        out = []
        for fn, args in batch:
            name = {100.0: "best", 80.0: "second", 60.0: "third"}[args[-2 if fn is StartSolvers.confirm else 1]
                                                                     .params["k_s"]]
            calls.append((fn.__name__, name))
            rk4, cvodes = plan[name]
            out.append((Verification(rk4, "accepted" if rk4 else "rejected: rk4"), True)
                       if fn is StartSolvers.screen else Verification(cvodes, "accepted" if cvodes else "rejected: cv"))
        return out
    return run


def test_a_screened_acceptance_is_confirmed_by_cvodes_before_it_counts(quick_a, monkeypatch):
    plan = {"best": (False, True), "second": (True, False), "third": (True, True)}
    calls = []
    monkeypatch.setattr(quick_a._side, "run", _screening_side(plan, calls))
    ranked = [_candidate(n, pl, k, None) for n, pl, k in (("best", 0.42, 100.0), ("second", 0.40, 80.0),
                                                         ("third", 0.30, 60.0))]
    best, checked = quick_a._pick("max_PL", ranked)
    assert best.start == "third" and best is checked[2]
    # rejected on RK4: final; accepted on RK4 but not by CVODES: the next one
    assert calls == [("screen", "best"), ("screen", "second"), ("confirm", "second"), ("screen", "third"),
                     ("confirm", "third")]
    assert [(a.verification.verdict, a.screened) for a in checked] == [
        ("rejected: rk4", True), ("rejected: cv", False), ("accepted", False)]
    assert all(a.verification is None and not a.screened for a in ranked)  # the given records are unchanged


def test_a_screened_acceptance_counts_as_it_is_where_screening_is_asked(quick_a, monkeypatch):
    plan = {"best": (False, True), "second": (True, False), "third": (True, True)}
    calls = []
    monkeypatch.setattr(quick_a._side, "run", _screening_side(plan, calls))
    ranked = [_candidate(n, pl, k, None) for n, pl, k in (("best", 0.42, 100.0), ("second", 0.40, 80.0))]
    best, _ = quick_a._pick("max_L", ranked, screen=True)
    assert best.start == "second" and best.screened and calls == [("screen", "best"), ("screen", "second")]
    # with candidate_transient="cvodes" every candidate is verified by CVODES from the start
    calls.clear()
    seen = []
    monkeypatch.setattr(quick_a, "options", replace(quick_a.options, candidate_transient="cvodes"))
    monkeypatch.setattr(quick_a._side, "run", lambda batch: [seen.append(fn) or Verification(True, "accepted")
                                                              for fn, _ in batch])
    fresh = [_candidate("best", 0.42, 100.0, None)]
    best, checked = quick_a._pick("max_L", fresh, screen=True)
    assert best is checked[0] and best.verification.accepted and seen == [StartSolvers.verify]
    assert not best.screened and fresh[0].verification is None


@pytest.fixture(scope="module")
def quick_a_optimum(quick_a):
    return quick_a.optimize(quick_a.problem(21.0), refine=False)


@pytest.mark.slow
def test_candidates_are_screened_by_rk4_and_the_reported_one_has_the_cvodes_transient(quick_a, quick_a_optimum):
    res = quick_a_optimum
    assert res.status == "ok" and res.extra["objective"] == "max_PL"
    max_l = [a for a in res.extra["attempts"] if a.objective == "max_L" and a.verification is not None]
    # the max-L point of a feasible row is never reported: its transient stayed the RK4 one
    assert max_l and all(a.screened and a.verification.transient.integrator == "rk4" for a in max_l)
    assert res.extra["transient"].integrator == "cvodes"
    winner = next(a for a in res.extra["attempts"] if a.result is res.extra["periodic"])
    assert not winner.screened and winner.verification.accepted
    # the screening transient lands where the CVODES one does (RK4 checked against CVODES to 1e-4)
    rk4 = quick_a.solvers.checks.rk4_transient(res.extra["periodic"].params)
    assert rk4.integrator == "rk4"
    assert rk4.L == pytest.approx(res.L_transient, rel=1e-3) and rk4.PL == pytest.approx(res.PL_transient, rel=1e-3)


@pytest.mark.slow
def test_an_infeasible_row_reports_its_max_lift_point_with_the_cvodes_transient():
    # literal category A at C_in = 21 on the quick mesh: max L = 0.115 < 1, the max-L point is reported
    opt = StiffnessOptimizer("A", build_model(Conventions.reading("literal")), paper.r3_start(StiffnessOptions(**QUICK)),
                             min_lift=1.0, **paper.problem_args("A"))
    try:
        res = opt.optimize(opt.problem(21.0), refine=False)
    finally:
        opt.close()
    assert res.status.startswith("infeasible") and res.extra["objective"] == "max_L"
    winner = next(a for a in res.extra["attempts"] if a.result is res.extra["periodic"])
    assert not winner.screened and winner.verification is res.extra["verification"]
    assert res.extra["transient"].integrator == "cvodes"
    assert res.L_transient == pytest.approx(res.L, rel=0.01)


@pytest.mark.slow
def test_the_exact_orbit_is_the_fixed_stiffness_shooting_orbit(quick_a, quick_a_optimum):
    res = quick_a_optimum
    checks, pr, tr = quick_a.solvers.checks, res.extra["periodic"], res.extra["transient"]
    shot, _, why = checks.refine("max_PL", pr, (0.0,), tr)  # Ipopt on the single-shooting NLP, fixed stiffnesses
    assert why.startswith("fixed stiffnesses: L = ")  # 0.07998: the exact orbit misses L >= 0.08 here
    shot = checks.refiner("feasibility").solve(**pr.params, guess=(pr.t, pr.x), check=True)
    assert shot.success and shot.periodicity_residual <= 1e-7
    for transient in (tr, None):  # from the transient's last state, and from the collocation orbit
        exact, why = checks.exact_orbit("max_PL", pr, transient)
        assert why == "" and exact.success and exact.transcription["solver"] == "newton"
        assert exact.guess == ("the transient from rest" if transient is not None else "the collocation orbit")
        assert exact.periodicity_residual <= NEWTON_TARGET * quick_a.options.verification.refine_tol
        assert exact.L == pytest.approx(shot.L, rel=1e-7) and exact.PL == pytest.approx(shot.PL, rel=1e-7)
        assert exact.floquet.max_modulus == pytest.approx(shot.floquet.max_modulus, rel=1e-5)
        assert exact.params == pr.params and exact.t[0] == 0.0 and exact.t[-1] == 1.0
        np.testing.assert_allclose(exact.x[:, 0], shot.x[:, 0], atol=1e-6)
    # and it is not reported, the exact orbit being below the lift bound: the one reported is at the
    # collocation optimum with the bound raised, and its PL is the trust-region re-solve's
    r, v, why = checks.refine("max_PL", pr, None, tr)
    assert why == "" and v.accepted and r.L >= 0.08 - LIFT_SLACK and r.transcription["solver"] == "newton"
    assert r.message.startswith("exact orbit at the stiffnesses of the collocation optimum with L >= 0.08")
    assert "(at the first one's, L = 0.0799" in r.message
    shot, v, _ = checks._refine_in("max_PL", pr, quick_a.options.refine_trust, tr, reversal=False)
    assert shot is not None and v.accepted and shot.message.startswith("trust region")
    assert abs(r.PL - shot.PL) < quick_a.options.refine_gain_rtol * shot.PL


@pytest.mark.slow
def test_an_optimum_of_the_nlp_with_amplitude_constraints_has_its_lift_multiplier_and_skips_the_re_solve(full_mesh_a):
    opt, found = full_mesh_a
    checks, pr = opt.solvers.checks, found.extra["periodic"]
    assert not checks.bounded(pr)
    # the same KKT point from the NLP with the amplitude constraints (all inactive): its
    # multipliers are that NLP's, read there even with the NLP without them built (and first)
    bounded = opt.solvers.nlp("max_PL", True).solve(**pr.params, guess=pr, check=False)
    assert bounded.success and checks.bounded(bounded) and opt.solvers.nlp("max_PL", False) is not None
    lam, lam_bounded = checks.lift_multiplier("max_PL", pr), checks.lift_multiplier("max_PL", bounded)
    assert lam < 0 and lam_bounded == pytest.approx(lam, rel=1e-3)
    # so the refinement skips the trust-region re-solve there too
    transient = found.extra["verification"].transient
    r, v, why = checks.refine("max_PL", bounded, None, transient)
    assert why == "" and v.accepted and r.message.startswith("exact orbit at the collocation stiffnesses")
    # and a multiplier the caller read is used as given
    r, v, why = checks.refine("max_PL", bounded, None, transient, multiplier=-1e3)
    assert why.startswith("exact orbit not reported (first-order PL gain") and r.message.startswith("trust region")


@pytest.mark.slow
def test_an_exact_orbit_below_the_lift_bound_is_lifted_by_the_collocation_nlp_with_the_bound_raised(full_mesh_a):
    opt, found = full_mesh_a
    checks, pr = opt.solvers.checks, found.extra["periodic"]
    exact, _ = checks.exact_orbit("max_PL", pr, found.extra["verification"].transient)
    error = pr.L - exact.L  # the collocation's error in L at its optimum
    # an exact orbit 1e-4 below where it is: the raise must bring it above the bound all the same
    short = replace(exact, L=exact.L - 1e-4)
    r, lam, where = checks._lift_raised("max_PL", pr, short)
    raised_to = 1.0 + (1.0 - short.L) * 1.1
    assert where.startswith(f"at the stiffnesses of the collocation optimum with L >= {raised_to:.8g}")
    assert r is not None and r.success and r.transcription["solver"] == "newton"
    assert r.params["k_s"] != pr.params["k_s"]  # a new optimum, not the old one's stiffnesses
    # the discretization error of L hardly changed over the move
    assert r.L == pytest.approx(raised_to - error, abs=1e-6) and r.L > 1.0
    assert lam < 0 and lam == pytest.approx(checks.lift_multiplier("max_PL", pr), rel=0.05)
    with pytest.raises(ValueError, match="min_L given for an NLP without the lift bound"):
        checks.refiner("feasibility").solve(**pr.params, guess=(pr.t, pr.x), min_L=1.0)


@pytest.mark.slow
def test_the_exact_orbit_is_reported_where_a_re_solve_would_gain_less_than_refine_gain_rtol(full_mesh_a):
    opt, found = full_mesh_a
    (res,) = opt.refine([found])
    checks, pr = opt.solvers.checks, found.extra["periodic"]
    assert res.extra["refine_trust"].startswith("exact orbit at the collocation stiffnesses")
    assert res.extra["refined_periodic"].transcription["solver"] == "newton"
    assert (res.k_s, res.k_r) == (found.k_s, found.k_r)  # the collocation stiffnesses, not re-solved
    assert res.extra["lift_active"] and res.L >= 1.0
    # the transient from rest of the reported point ran once, for its candidate: the same run
    assert res.extra["transient"] is found.extra["verification"].transient
    assert res.extra["transient"].integrator == "cvodes"
    # the re-solve it skipped (the trust regions, from the collocation orbit): it gains what the
    # first-order estimate says, below the tolerance
    shot, v, _ = checks._refine_in("max_PL", pr, opt.options.refine_trust, found.extra["transient"], reversal=False)
    assert shot is not None and v.accepted
    gain = (shot.PL - res.PL) / res.PL
    estimate = refine_gain(checks.lift_multiplier("max_PL", pr), res.L, 1.0) / res.PL
    assert 0 < gain < opt.options.refine_gain_rtol
    assert estimate == pytest.approx(gain, rel=0.05)
