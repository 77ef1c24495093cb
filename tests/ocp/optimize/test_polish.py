"""Tests of ocp.optimize.polish (the local search on the transient from rest) against closed-form
optima, and of Checks.polish / the optimizer's polish on the wing (slow)."""
import math

import numpy as np
import pytest

from ocp.optimize.options import StiffnessOptions
from ocp.optimize.polish import Evaluation, local_search

# PL = 1 - |u - (1, 1)|^2 and L = u0 + u1: the unconstrained maximum (1, 1) has L = 2, so with
# L >= 3 the optimum is the projection of (1, 1) on u0 + u1 = 3, (1.5, 1.5) with PL 0.5
LO, HI = [-3.0, -3.0], [3.0, 3.0]


def bowl(u):
    return 1.0 - (u[0] - 1.0) ** 2 - (u[1] - 1.0) ** 2, u[0] + u[1], {"phi": u[0]}


def test_the_lift_bound_active_gives_the_projection():
    out = local_search(bowl, [2.5, 2.5], LO, HI, min_lift=3.0, step=0.2, tol=1e-7)
    assert out.best is not None and out.best.L >= 3.0  # the best evaluated point, feasible exactly
    assert out.best.u == pytest.approx((1.5, 1.5), abs=1e-3)
    assert out.best.PL == pytest.approx(0.5, abs=1e-4)
    assert out.start.u == (2.5, 2.5) and out.n_evaluations > 1


def test_an_amplitude_bound_moves_the_optimum_along_the_lift_bound():
    # phi's "amplitude" u0 <= 1.2: on u0 + u1 = 3 the best is (1.2, 1.8), PL 1 - 0.04 - 0.64
    out = local_search(bowl, [1.0, 2.5], LO, HI, min_lift=3.0, amplitude_bounds={"phi": 1.2}, step=0.2, tol=1e-7)
    assert out.best.u == pytest.approx((1.2, 1.8), abs=1e-3)
    assert out.best.PL == pytest.approx(0.32, abs=1e-3)
    assert out.best.amplitudes["phi"] <= 1.2


def test_the_box_holds_and_the_unconstrained_optimum_is_found_when_lift_is_slack():
    out = local_search(bowl, [0.0, 0.0], [-1.0, -1.0], [0.8, 3.0], min_lift=0.0, step=0.2, tol=1e-7)
    assert out.best.u == pytest.approx((0.8, 1.0), abs=1e-3)  # u0 held by its upper bound


def test_failed_transients_count_as_infeasible_and_are_never_reported():
    # a region where the "transient" fails (CVODES would raise): u0 > 1.3; the optimum (1.5, 1.5)
    # lies in it, so the best point found lies outside, on the lift bound
    def patchy(u):
        if u[0] > 1.3:
            raise RuntimeError("CV_TOO_MUCH_WORK")
        return bowl(u)

    out = local_search(patchy, [1.0, 2.5], LO, HI, min_lift=3.0, step=0.2, tol=1e-7)
    assert out.best is not None and out.best.u[0] <= 1.3 and out.best.L >= 3.0
    assert out.best.PL == pytest.approx(1.0 - 0.3 ** 2 - 0.7 ** 2, abs=2e-3)  # (1.3, 1.7)
    nan = local_search(lambda u: (math.nan, math.nan, {}), [0.0, 0.0], LO, HI, min_lift=0.0)
    assert nan.best is None and not nan.start.ok


def test_no_feasible_point_gives_none():
    out = local_search(bowl, [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0], min_lift=3.0, step=0.2, max_evaluations=50)
    assert out.best is None  # L <= 2 in the whole box


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="must lie in the box"):
        local_search(bowl, [5.0, 0.0], LO, HI, min_lift=0.0)
    with pytest.raises(ValueError, match="step"):
        local_search(bowl, [0.0, 0.0], LO, HI, min_lift=0.0, step=0.0)
    for bad in (dict(polish_starts=-1), dict(polish_max_evaluations=0), dict(polish_rk4_refinement=0),
                dict(polish_step=0.0), dict(polish_step=math.nan)):
        with pytest.raises(ValueError, match="polish_"):
            StiffnessOptions(**bad)


def test_an_evaluation_is_feasible_only_with_every_number():
    e = Evaluation((0.0,), 0.3, 1.0, {"phi": 1.0})
    assert e.feasible(1.0, {"phi": 1.0}) and not e.feasible(1.0 + 1e-12, {"phi": 1.0})
    assert not e.feasible(1.0, {"phi": 0.99})
    assert not Evaluation((0.0,), math.nan, 1.0, {}).feasible(0.0, {})


# --- on the wing ----------------------------------------------------------------------------
# paper-implied category B at C_in = 27: a collocation candidate of the main job (started by
# continuation from C_in = 25) whose orbit is unstable, while the wing started from rest settles on
# a stable orbit of the same stiffnesses with less lift
B27_CANDIDATE = dict(k_s=140.778, k_r=12.2959, k_d=60.1235, C_in=27.0)


@pytest.fixture(scope="module")
def b_optimizer():
    from ocp.optimize.stiffness import StiffnessOptimizer
    from studies import paper
    from studies.category import stiffness_options

    opt = StiffnessOptimizer("B", options=stiffness_options(False, nlp_cache=None), **paper.problem_args("B"))
    yield opt
    opt.close()


@pytest.mark.slow
def test_a_polish_beside_an_unstable_candidate_is_a_verified_wingbeat_on_the_lift_bound(b_optimizer):
    from ocp.periodic.problem import PeriodicResult

    checks = b_optimizer.solvers.checks
    start = checks.run_transient(B27_CANDIDATE)
    assert start.success and start.L < 1.0  # what the wing reaches from rest at the candidate
    r, v, why = checks.polish("max_PL", PeriodicResult(status="ok", params=dict(B27_CANDIDATE)))
    assert r is not None and v.accepted, why
    assert why == ""
    assert v.floquet.max_modulus <= 0.98 and r.periodicity_residual <= 1e-6
    assert 1.0 - 1e-6 <= r.L <= 1.002  # the lift bound is what stops the search
    assert abs(v.transient.L - r.L) <= 0.01 * r.L  # reached from rest
    # more PL at L = 1 than the wing gets at the candidate with L < 1 (PL falls as L rises here)
    assert r.PL > 0.95 * start.PL
    assert "polished from rest" in r.message
    with pytest.raises(ValueError, match="max_PL"):
        checks.polish("max_L", r)


@pytest.mark.slow
def test_the_optimizer_reports_the_polish_when_it_beats_the_accepted_optimum(b_optimizer):
    from dataclasses import replace

    from dynamics import Conventions, build_model
    from ocp.optimize.stiffness import StiffnessOptimizer
    from studies import paper

    # started where CMA-ES ended in the head to head (docs/performance.md): the NLP's candidates there are
    # unstable, with the paper's rotational coefficient (the head to head's)
    model = build_model(Conventions(rotational_coefficient="thin_airfoil"))
    o = replace(b_optimizer.options, first_start={"k_s": 121.616, "k_r": 21.6554, "k_d": 76.4367},
                first_start_name="cma-es B6")
    off = StiffnessOptimizer("B", model, options=replace(o, polish_starts=0), **paper.problem_args("B"))
    on = StiffnessOptimizer("B", model, options=o, **paper.problem_args("B"))
    try:
        without = off.optimize(off.problem(27.0), case="B6")
        with_polish = on.optimize(on.problem(27.0), case="B6")
    finally:
        off.close()
        on.close()
    assert without.success and with_polish.success
    assert with_polish.extra["polished"] and not without.extra.get("polished", False)
    assert with_polish.extra["verification"].accepted and with_polish.max_floquet_modulus <= 0.98
    assert with_polish.L >= 1.0 - 1e-6 and with_polish.extra["periodicity_residual"] <= 1e-6
    assert with_polish.PL > without.PL
    # the message says how the reported orbit was made once ("polished from rest (COBYLA ...")
    assert "; polished from rest (COBYLA over " in with_polish.message
    assert "polished (polished" not in with_polish.message
    # the Table IV column is the polished orbit's: A_phi1 is the first harmonic of its stroke
    orbit = with_polish.extra["refined_periodic"]
    phi = np.asarray(orbit.x[0, :-1])  # a uniform grid over one wingbeat, the end point dropped
    first = 2.0 * abs(np.fft.rfft(phi)[1]) / phi.size
    assert with_polish.extra["fourier"]["A_phi1_deg"] == pytest.approx(math.degrees(first), rel=1e-6)


def test_the_bisection_toward_the_candidate_stops_at_the_last_point_that_counts():
    # on the segment s in [0, 1]: below s = 0.3 the orbit falls short of the lift bound, above
    # s = 0.6 it is unstable; the bisection ends within 1/64 below 0.6 on a point that counts
    from types import SimpleNamespace

    from ocp.optimize.checks import LIFT_SLACK, POLISH_BISECTIONS, Checks
    from ocp.verification import Verification

    checks = Checks.__new__(Checks)  # only the template and the orbit check are used
    checks.template = SimpleNamespace(min_lift=1.0)
    seen = []

    def orbit(params):
        s = params["s"]
        seen.append(s)
        r = SimpleNamespace(success=True, L=1.0 - 10 * LIFT_SLACK if s < 0.3 else 1.0, s=s)
        ok = 0.3 <= s <= 0.6
        kind = "counts" if ok else ("short" if s < 0.3 else "unstable")
        return r, Verification(ok, "accepted" if ok else "rejected: unstable"), "", kind

    checks._polished_orbit = orbit
    r, v = checks._bisected(np.zeros(1), np.ones(1), lambda u: {"s": float(u[0])})
    assert len(seen) == POLISH_BISECTIONS
    assert v.accepted and 0.6 - 1 / 64 <= r.s <= 0.6


def test_a_candidate_polished_once_is_not_polished_again():
    # the optimizer's choice of seeds and its memory of their polishes, on fake records: the
    # backward pass of optimize_category meets the same rejected candidates again
    from dataclasses import replace
    from types import SimpleNamespace

    from ocp.optimize.solvers import Attempt
    from ocp.optimize.stiffness import StiffnessOptimizer
    from ocp.periodic.problem import PeriodicResult
    from ocp.verification import Verification

    calls = []

    class Side:
        def run(self, jobs):
            calls.extend(jobs)
            return [(PeriodicResult(status="ok", success=True, params={}, PL=0.36, L=1.0), Verification(True, "accepted"),
                     "") for _ in jobs]

    opt = StiffnessOptimizer.__new__(StiffnessOptimizer)
    opt.options = StiffnessOptions(polish_starts=2)
    opt.template = SimpleNamespace(free=("k_s", "k_r"), min_lift=1.0)
    opt._side = Side()

    def attempt(name, PL, k_s, ok):
        r = PeriodicResult(status="ok", success=True, params=dict(k_s=k_s, k_r=10.0, k_d=5e4, C_in=21.0), PL=PL, L=1.0)
        return Attempt(name, "max_PL", r, verification=Verification(ok, "accepted" if ok else "rejected: unstable"))

    best = attempt("best", 0.30, 20.0, True)
    attempts = [attempt("a", 0.40, 50.0, False), attempt("b", 0.38, 60.0, False), attempt("twin of a", 0.40, 50.0, False),
                attempt("c", 0.35, 70.0, False), best]
    found, note, after = opt._polish(best, attempts)
    assert len(calls) == 2  # the two best distinct rejected candidates; a's twin and the third not polished
    seed, orbit, v, _ = found
    assert seed.start == "a" and orbit.PL == 0.36 and v.accepted
    assert [a.polish is not None for a in after] == [True, True, False, False, False]
    assert attempts[0].polish is None  # the given records are not changed
    again, _, _ = opt._polish(best, after)  # the same candidates met again: nothing is run
    assert len(calls) == 2 and again[1] is orbit
    assert opt._polish(replace(best, result=replace(best.result, PL=0.5)), after)[0] is None  # none above the best
