"""Tests of ocp.optimize.stiffness: Fourier rows in closed form, and optima checked by shooting.

Under the literal reading of the drive (tau_0 = C_in I_xx f^2, ``Conventions.reading("literal")``)
the model's lift is ~0.1 of the weight at the paper's C_in, so the feasible problems here use a
low ``min_lift`` and the infeasible one the paper's L >= 1. Those numbers were measured under
that reading, so every optimizer here runs on the literal model (``LITERAL``).
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dynamics import Conventions, build_model
from ocp.fourier import wrap_deg
from ocp.optimize.problem import OPTIMA_COLUMNS
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.analysis import Analysis
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.stiffness import StiffnessOptimizer
from ocp.verification import relative_gap
from studies import paper

LITERAL = build_model(Conventions.reading("literal"))
MIN_LIFT = 0.08
"""Feasible at C_in = 21 in category A under the literal reading (max L there is ~0.115)."""
SCAN = {"k_s": (30.0, 60.0), "k_r": (6.0,), "k_d": (1000.0,)}


def test_options_validate():
    with pytest.raises(ValueError, match="tol"):
        StiffnessOptions(tol=0.0)
    with pytest.raises(ValueError, match="scan_average"):
        StiffnessOptions(scan_wingbeats=3, scan_average=5)
    with pytest.raises(ValueError, match="scan_scheme"):
        StiffnessOptions(scan_scheme="euler")
    with pytest.raises(ValueError, match="scan_rk4_steps_per_wingbeat"):
        StiffnessOptions(scan_rk4_steps_per_wingbeat=75)
    with pytest.raises(ValueError, match="relaxed_max_iter"):
        StiffnessOptions(relaxed_max_iter=0)


@pytest.mark.parametrize("c_in", [0.0, -1.0, float("nan")])
def test_an_undriven_or_bad_c_in_is_refused_before_any_solve(c_in):
    # lift_threshold(0) grew C_in = 0 by a factor forever; optimize_category reached the optimizer
    # first. Both checks come before the optimizer is used, so none is built here
    from ocp.optimize.stiffness import optimize_category
    with pytest.raises(ValueError, match="c_ins: C_in must be"):
        optimize_category(None, [21.0, c_in])
    with pytest.raises(ValueError, match="C_start: C_in must be"):
        StiffnessOptimizer.__new__(StiffnessOptimizer).lift_threshold(c_in)


def test_the_problem_set_up_is_the_callers_and_cases_name_each_c_in():
    # no paper bounds, k_d or names inside ocp: each is refused when missing, before anything is built
    from ocp.optimize.stiffness import optimize_category
    with pytest.raises(TypeError, match="bounds"):
        StiffnessOptimizer("B")
    with pytest.raises(ValueError, match="category A holds k_d fixed"):
        StiffnessOptimizer("A", bounds=paper.table_iii_bounds())
    with pytest.raises(ValueError, match="cases: 1 name"):
        optimize_category(None, [21.0, 23.0], cases=["B3"])


class _FakeOptimizer:
    """What optimize_category uses of a StiffnessOptimizer, its optimize answered from ``plan``:
    C_in -> (forward PL, backward PL); every result an "ok" row with one attempt of its own."""

    options = StiffnessOptions(refine="none")

    def __init__(self, plan):
        self.plan, self.calls = plan, []

    def problem(self, C):
        return paper.stiffness_problem("B", C)

    def optimize(self, problem, previous=None, case=None, check=True, *, fresh=True, prior=(), refine=None):
        from ocp.optimize.problem import OptimumResult
        from ocp.optimize.solvers import Attempt
        from ocp.periodic.problem import PeriodicResult

        C = problem.C_in
        self.calls.append((C, fresh))
        PL = self.plan[C][0 if fresh else 1]
        mine = Attempt("backward" if not fresh else "fresh", "max_PL",
                       PeriodicResult(status="ok", success=True, iterations=7 if not fresh else 30, PL=PL))
        return OptimumResult(case=case or problem.default_case, category="B", C_in=C, method="collocation",
                             status="ok", PL=PL, starts="1/1" if fresh else "2/2", solve_s=2.0 if fresh else 0.5,
                             extra=dict(periodic=mine.result, attempts=[*prior, mine],
                                        optimize_s=1.5 if fresh else 0.25, check_s=0.5 if fresh else 0.25))


def test_the_backward_pass_leaves_the_forward_results_as_they_were():
    from ocp.optimize.stiffness import optimize_category

    # the backward start improves C_in = 21 (PL 0.5 -> 0.6), not C_in = 23
    fake = _FakeOptimizer({21.0: (0.5, 0.6), 23.0: (0.7, 0.65), 25.0: (0.8, None)})
    forward = []
    optimize = fake.optimize

    def recording(problem, *args, **kwargs):
        res = optimize(problem, *args, **kwargs)
        if kwargs.get("fresh", True):
            forward.append((res, res.solve_s, res.starts, dict((k, res.extra[k]) for k in res.extra.keys()),
                            list(res.extra["attempts"])))
        return res

    fake.optimize = recording
    out = optimize_category(fake, [21.0, 23.0, 25.0], check=False)
    assert fake.calls == [(21.0, True), (23.0, True), (25.0, True), (23.0, False), (21.0, False)]
    for res, solve_s, starts, extra, attempts in forward:  # every forward record, field by field
        assert (res.solve_s, res.starts) == (solve_s, starts)
        assert res.extra.keys() == list(extra) and all(res.extra[k] is v for k, v in extra.items())
        assert res.extra["attempts"] == attempts and "backward_iterations" not in res.extra
    f21, f23, f25 = (f[0] for f in forward)
    # 21: the backward result, with the forward pass's time counted in it
    assert out[0].PL == 0.6 and out[0].starts == "2/2" and out[0] is not f21
    assert (out[0].solve_s, out[0].extra["optimize_s"], out[0].extra["check_s"]) == (2.5, 1.75, 0.75)
    # 23: the forward result's numbers, in a new record with the backward pass's time and iterations
    assert out[1] is not f23 and (out[1].PL, out[1].starts) == (0.7, "2/2")
    assert (out[1].solve_s, out[1].extra["optimize_s"], out[1].extra["check_s"]) == (2.5, 1.75, 0.75)
    assert out[1].extra["backward_iterations"] == 7 and out[1].extra["attempts"] is f23.extra["attempts"]
    assert out[2] is f25  # nothing after it to continue from


@pytest.fixture(scope="module")
def feasible():
    opt = StiffnessOptimizer("A", model=LITERAL, options=paper.r3_start(StiffnessOptions(scan=SCAN)), min_lift=MIN_LIFT,
                             **paper.problem_args("A"))
    res21 = opt.optimize(opt.problem(21.0))
    return opt, res21


@pytest.mark.slow
def test_problem_mismatch_is_refused(feasible):
    opt, _ = feasible
    with pytest.raises(ValueError, match="build a StiffnessOptimizer"):
        opt.optimize(paper.stiffness_problem("A", 21.0, min_lift=1.0))


@pytest.mark.slow
def test_feasible_optimum_lift_active_checked_and_stable(feasible):
    opt, res = feasible
    assert res.status == "ok", res.message
    assert list(res.row())[:len(OPTIMA_COLUMNS)] == list(OPTIMA_COLUMNS)
    # PL falls as L rises in this model, so the optimum sits on L = min_lift
    assert res.L == pytest.approx(MIN_LIFT, abs=1e-6)
    assert res.extra["lift_active"] is True
    assert res.extra["max_L"] > MIN_LIFT
    lo, hi = opt.template.bounds["k_s"]
    assert lo < res.k_s < hi
    assert res.k_d == opt.template.k_d_fixed
    # a transient from rest lands on the same orbit: its L and PL agree with the NLP's
    assert res.L_transient == pytest.approx(res.L, rel=1e-3)
    assert res.PL_transient == pytest.approx(res.PL, rel=1e-3)
    assert res.stable is True and res.max_floquet_modulus < 1
    assert res.extra["periodicity_residual"] < 1e-2
    assert res.starts.startswith(tuple(f"{k}/" for k in range(1, 10)))


@pytest.mark.slow
def test_optimum_matches_a_shooting_scan_along_the_lift_constraint(feasible):
    # first-order check by an independent method: on L(k_s, k_r) = min_lift (k_s solved for
    # by shooting at each k_r) the shooting PL must peak at the NLP's k_r
    opt, res = feasible
    per = res.extra["periodic"]
    sim = Simulator(opt.model, ShootingOptions(n_wingbeats=8, n_average=2, samples_per_wingbeat=100))
    x0 = per.x[:, 0]  # start on the optimal orbit (t = 0) so short transients suffice

    def run(k_s, k_r):
        r = sim.run(k_s, k_r, res.k_d, res.C_in, x0=x0)
        assert r.success
        return r

    k_rs = res.k_r * np.array([0.8, 0.9, 1.0, 1.1, 1.2])
    pls = []
    for k_r in k_rs:
        k_s = brentq(lambda ks: run(ks, k_r).L - MIN_LIFT, 0.7 * res.k_s, 1.4 * res.k_s, xtol=1e-6)
        pls.append(run(k_s, k_r).PL)
    c = np.polyfit(k_rs - res.k_r, pls, 2)
    assert c[0] < 0
    vertex = res.k_r - c[1] / (2 * c[0])
    assert vertex == pytest.approx(res.k_r, rel=0.02)
    assert max(pls) == pytest.approx(res.PL, rel=2e-3)


@pytest.mark.slow
def test_continuation_start_gives_the_cold_start_optimum(feasible):
    opt, res21 = feasible
    warm = opt.optimize(opt.problem(23.0), previous=res21, check=False)
    cold = opt.optimize(opt.problem(23.0), check=False)
    assert warm.status == cold.status == "ok"
    assert "continuation" in warm.starts and "continuation" not in cold.starts
    for k in ("k_s", "k_r", "PL", "L"):
        assert relative_gap(getattr(warm, k), getattr(cold, k)) < 1e-4, k


@pytest.mark.slow
def test_paper_lift_is_reported_infeasible_with_the_max_lift_point():
    opt = StiffnessOptimizer("A", model=LITERAL, options=paper.r3_start(StiffnessOptions(scan=SCAN)), min_lift=1.0,
                             **paper.problem_args("A"))
    res = opt.optimize(opt.problem(21.0))
    assert res.status.startswith("infeasible: max L = ")
    assert not res.success
    max_L = res.extra["max_L"]
    assert max_L < 1.0 and res.L == max_L
    assert f"{max_L:.4g}" in res.status
    # no shooting scan point beats the NLP's best attainable lift (within the mesh error)
    scan = opt.starts.scan(21.0)
    assert max(r["L"] for r in scan if r["amp_ok"]) <= max_L * (1 + 1e-3)
    # and along k_r at the NLP's k_s, shooting L peaks at the NLP's k_r
    sim = Simulator(opt.model, ShootingOptions(n_wingbeats=8, n_average=2))
    x0 = res.extra["periodic"].x[:, 0]
    k_rs = res.k_r * np.array([0.9, 1.0, 1.1])
    Ls = [sim.run(res.k_s, k, res.k_d, 21.0, x0=x0).L for k in k_rs]
    assert Ls[1] >= max(Ls[0], Ls[2])
    assert Ls[1] == pytest.approx(max_L, rel=1e-3)
    # the threshold: max L reaches 1 between the bracket ends, checked by the max-L NLP itself
    thr = opt.lift_threshold(21.0, start=res)
    assert thr.status == "ok"
    lo, hi = thr.bracket
    assert lo < hi == thr.C_in and (hi - lo) <= opt.options.threshold_rtol * hi
    assert any(math.isclose(c, hi) and L >= 1.0 for c, L, _ in thr.path)
    assert any(math.isclose(c, lo) and L < 1.0 for c, L, _ in thr.path)


@pytest.mark.slow
def test_threshold_walks_down_when_the_start_is_feasible(feasible):
    opt, res21 = feasible  # max L(21) ~ 0.115 > MIN_LIFT
    thr = opt.lift_threshold(21.0, start=res21)
    assert thr.status == "ok"
    lo, hi = thr.bracket
    assert lo < hi < 21.0 and (hi - lo) <= opt.options.threshold_rtol * hi
    # the optimizer at both ends of the bracket: infeasible just below, feasible just above
    assert opt.optimize(opt.problem(lo), check=False).status.startswith("infeasible")
    assert opt.optimize(opt.problem(hi), check=False).status == "ok"


@pytest.mark.slow
def test_scan_schemes_rank_alike_and_give_the_same_optimum(feasible):
    # the scan only ranks starts: RK4 and CVODES scans must pick the same starts and so the
    # same optimum (cross-method agreement; the checks of the optimum use CVODES either way)
    opt, res = feasible
    other = "cvodes" if opt.starts.scheme.startswith("rk4") else "rk4"
    alt = StiffnessOptimizer("A", model=LITERAL, options=paper.r3_start(StiffnessOptions(scan=SCAN, scan_scheme=other)),
                             min_lift=MIN_LIFT, **paper.problem_args("A"))
    assert {opt.starts.scheme.split()[0], alt.starts.scheme.split()[0]} == {"rk4", "cvodes"}
    for a, b in zip(opt.starts.scan(21.0), alt.starts.scan(21.0)):
        assert a["params"] == b["params"] and a["amp_ok"] == b["amp_ok"]
        assert a["L"] == pytest.approx(b["L"], rel=1e-3) and a["PL"] == pytest.approx(b["PL"], rel=1e-3)
    res_alt = alt.optimize(alt.problem(21.0), check=False)
    assert res_alt.status == res.status == "ok"
    # the same starts, agreeing alike (which of the agreeing starts ranks first is a 1e-9 tie)
    assert res_alt.starts == res.starts
    # res is refined by shooting: compare the collocation optimum it was refined from
    coll = res.extra.get("collocation") or {k: getattr(res, k) for k in ("k_s", "k_r", "PL", "L")}
    for k in ("k_s", "k_r", "PL", "L"):
        assert relative_gap(getattr(res_alt, k), coll[k]) < 1e-5, k


@pytest.mark.slow
def test_time_split_into_optimizing_and_checking(feasible):
    opt, res = feasible
    assert res.extra["optimize_s"] > 0 and res.extra["check_s"] > 0
    assert res.extra["optimize_s"] + res.extra["check_s"] <= res.solve_s
    # an unchecked result has spent nothing on checks; checking it later adds to both totals
    r = opt.optimize(opt.problem(21.0), check=False)
    assert r.extra["check_s"] == 0 and 0 < r.extra["optimize_s"] <= r.solve_s
    before = r.solve_s
    checked = opt.check_result(r)
    assert checked.extra["check_s"] > 0 and checked.solve_s == pytest.approx(before + checked.extra["check_s"])
    assert checked.extra["optimize_s"] + checked.extra["check_s"] <= checked.solve_s * (1 + 1e-12)
    # a new record: the unchecked one is as it was
    assert (r.solve_s, r.extra["check_s"]) == (before, 0) and "verification" not in r.extra
    assert checked.extra["verification"] is not None and checked.stable is not None


@pytest.mark.slow
def test_amplitude_bound_is_the_optimizers_bound():
    # StiffnessOptions.amplitude_bound (Table III, MODEL.md choice 7) reaches the NLP. Maximizing L
    # pushes the stroke amplitude up, so a bound below the max-L point's amplitude is active
    # there and lowers the attainable L (min_lift = 1 is infeasible: the rows report max-L points)
    model = build_model(Conventions.reading("literal"))

    def max_l_point(bound=StiffnessOptions.amplitude_bound):
        # refine="none": the NLP's bound is under test, not the shooting refinement
        opt = StiffnessOptimizer("A", model=model, min_lift=1.0,
                                 options=paper.r3_start(StiffnessOptions(scan=SCAN, refine="none", amplitude_bound=bound)),
                                 **paper.problem_args("A"))
        res = opt.optimize(opt.problem(21.0))
        assert res.status.startswith("infeasible"), res.status
        return res

    def amplitudes(res):
        return np.radians([res.stroke_amp_deg, res.rotation_amp_deg, res.deviation_amp_deg])

    free = max_l_point()
    bound = 0.8 * amplitudes(free)[:2].min()  # below both the stroke and rotation amplitudes
    tight = max_l_point(bound)
    # the NLP without the amplitude constraints answered the free case; the tight one needed them
    assert free.extra["amplitude_constraints"] == "inactive"
    assert tight.extra["amplitude_constraints"].startswith("enforced")
    amps = amplitudes(tight)
    assert np.all(amps <= bound * (1 + 1e-3))
    assert amps.max() == pytest.approx(bound, rel=1e-3)  # the bound is active (on every angle alike)
    assert tight.extra["max_L"] < 0.95 * free.extra["max_L"]


@pytest.mark.slow
def test_analysis_deviation_phase_reaches_table_iv():
    # Analysis.deviation_phase (choice 8): delta_theta = gamma_theta_n - gamma_phi ("raw")
    # or gamma_theta_n - n gamma_phi ("per_harmonic"); the two differ by (n - 1) gamma_phi
    from ocp.periodic.collocation import Collocation

    rows = {}
    for mode in ("raw", "per_harmonic"):
        opts = paper.r3_start(StiffnessOptions(collocation=Collocation(n_intervals=10, degree=3), scan=SCAN,
                                               analysis=Analysis.reading("literal").with_(deviation_phase=mode)))
        opt = StiffnessOptimizer("B", model=build_model(Conventions.reading("literal")), options=opts,
                                 min_lift=MIN_LIFT, **paper.problem_args("B"))
        res = opt.optimize(opt.problem(21.0))
        assert res.status == "ok", res.message
        rows[mode] = res.extra["fourier"]
    raw, per = rows["raw"], rows["per_harmonic"]
    n = raw["theta_base_harmonic"]
    assert n == 2  # deviation at twice the driving frequency in category B
    assert raw["gamma_phi_deg"] == pytest.approx(per["gamma_phi_deg"], abs=1e-6)
    expected = wrap_deg(raw["delta_theta_deg"] - (n - 1) * raw["gamma_phi_deg"])
    assert per["delta_theta_deg"] == pytest.approx(expected, abs=1e-6)
    assert abs(wrap_deg(per["delta_theta_deg"] - raw["delta_theta_deg"])) > 1.0


def test_workers_option_validates():
    with pytest.raises(ValueError, match="workers"):
        StiffnessOptions(workers=-1)
    with pytest.raises(ValueError, match="amplitude_constraints"):
        StiffnessOptions(amplitude_constraints="never")


@pytest.mark.slow
def test_amplitude_constraints_when_active_finds_the_always_optimum():
    """Solving without the (inactive) amplitude constraints first gives the constrained NLP's optimum."""
    from dataclasses import replace
    from studies.category import stiffness_options
    out = {}
    for mode in ("when_active", "always"):
        opt = StiffnessOptimizer("B", model=LITERAL, options=replace(stiffness_options(True),
                                                                     amplitude_constraints=mode),
                                 min_lift=MIN_LIFT, **paper.problem_args("B"))
        out[mode] = opt.optimize(opt.problem(21.0), check=False)
    lazy, always = out["when_active"], out["always"]
    assert lazy.status == always.status == "ok"
    assert {a.amplitude_constraints for a in lazy.extra["attempts"]} == {"inactive"}
    assert {a.amplitude_constraints for a in always.extra["attempts"]} == {"enforced"}
    for k in ("PL", "L", "k_s", "k_r", "k_d"):
        assert relative_gap(getattr(lazy, k), getattr(always, k)) < 1e-6, k


@pytest.mark.slow
def test_starts_side_by_side_give_the_serial_result():
    """workers=2 runs the starts in a spawned worker too: the same attempts and optimum, bit for bit."""
    from studies.category import stiffness_options
    results = {}
    for workers in (1, 2):
        with StiffnessOptimizer("B", model=LITERAL, options=stiffness_options(True, workers),
                                min_lift=MIN_LIFT, **paper.problem_args("B")) as opt:
            assert opt.n_workers == workers - 1
            results[workers] = opt.optimize(opt.problem(21.0))
    serial, side = results[1], results[2]
    assert serial.status == side.status == "ok"
    assert [(a.start, a.objective, a.result.status, a.result.iterations) for a in side.extra["attempts"]] == \
        [(a.start, a.objective, a.result.status, a.result.iterations) for a in serial.extra["attempts"]]
    for name in ("PL", "L", "k_s", "k_r", "k_d", "PL_transient", "L_transient", "max_floquet_modulus"):
        assert getattr(side, name) == pytest.approx(getattr(serial, name), rel=1e-12), name
    assert side.starts == serial.starts


@pytest.mark.slow
def test_relaxed_nlp_stopped_by_its_cap_still_reaches_the_constrained_optimum():
    """relaxed_max_iter caps the NLP without the amplitude constraints only; when the cap stops
    it, the constrained NLP is solved from the same start and gives the same optimum."""
    from dataclasses import replace
    from studies.category import stiffness_options
    base = replace(stiffness_options(True), max_iter=250)
    out = {}
    for cap in (400, 2):  # 400: max_iter (250) is the smaller
        opt = StiffnessOptimizer("B", model=LITERAL, options=replace(base, relaxed_max_iter=cap), min_lift=MIN_LIFT,
                                 **paper.problem_args("B"))
        assert opt.solvers.nlp("max_PL", False).problem.options.max_iter == min(cap, 250)
        assert opt.solvers.nlp("max_PL", True).problem.options.max_iter == 250
        out[cap] = opt.optimize(opt.problem(21.0), check=False)
    free, capped = out[400], out[2]
    assert free.status == capped.status == "ok"
    assert {a.amplitude_constraints for a in free.extra["attempts"]} == {"inactive"}
    for a in capped.extra["attempts"]:
        assert a.amplitude_constraints.startswith("enforced (relaxed NLP failed: Maximum_Iterations_Exceeded")
        assert [d.iterations for d in a.discarded] == [2]
    for k in ("PL", "L", "k_s", "k_r", "k_d"):
        assert relative_gap(getattr(free, k), getattr(capped, k)) < 1e-6, k


@pytest.mark.slow
def test_an_optimum_of_the_constrained_nlp_with_inactive_bounds_is_refined_like_a_free_one():
    """Where the relaxed NLP stopped at its cap the constrained NLP answers; its bounds inactive,
    the shooting refinement re-optimizes in the trust regions as for the relaxed optimum
    (not only the orbit at fixed stiffnesses), so the reported optimum is the same."""
    from dataclasses import replace
    from studies.category import stiffness_options
    out = {}
    for cap in (300, 2):
        opt = StiffnessOptimizer("B", model=LITERAL, options=replace(stiffness_options(True), relaxed_max_iter=cap),
                                 min_lift=MIN_LIFT, **paper.problem_args("B"))
        out[cap] = opt.optimize(opt.problem(21.0))
    free, capped = out[300], out[2]
    assert free.status == capped.status == "ok"
    assert free.extra["refined"] and capped.extra["refined"]
    assert capped.extra["amplitude_constraints"].startswith("enforced")
    assert "fixed stiffnesses" not in capped.message
    for k in ("PL", "L", "k_s", "k_r", "k_d"):
        assert relative_gap(getattr(free, k), getattr(capped, k)) < 1e-6, k


def test_check_clock_adds_each_timed_block_even_one_that_raises():
    import time

    from ocp.optimize.stiffness import CheckClock

    clock = CheckClock(0.5)
    with clock.timing():
        time.sleep(0.01)
    with pytest.raises(RuntimeError):
        with clock.timing():
            time.sleep(0.01)
            raise RuntimeError
    assert 0.52 <= clock.seconds < 0.5 + 1.0
    assert CheckClock().seconds == 0.0
