"""Periodic wingbeats of the full model: CVODES checks, the transient, warm starts, refinement,
cross-transcription agreement, and the optimizer-facing options (free stiffnesses, constraints)."""
import numpy as np
import pytest

from dynamics import Conventions, build_model
from ocp.periodic.collocation import Collocation
from ocp.periodic.multiple_shooting import MultipleShooting
from ocp.periodic.problem import (PeriodicProblem, PeriodicResult, SolverOptions, describe_transcription,
                          refine_by_shooting, shooting_solver)
from ocp.simulate.shooting import ShootingOptions, Simulator

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
# Where the R3 orbit's accuracy is pinned (meshes, residuals, agreement with CVODES), the numbers
# were measured under the literal drive tau_0 = C_in I_xx f^2 (R3 strokes 25 deg): those tests
# run on the `literal` model. Under the paper-implied drive (the default, 2 pi stronger) R3
# strokes 113 deg and passes alpha = 179 deg just after reversal, where the aerodynamic loads
# kink: collocation then converges at first order (CVODES trajectory error 1.0e-2 on 40 x 4,
# 5.6e-3 on 80 x 4, 2.7e-3 on 160 x 4, against 1.2e-4 on 40 x 4 under the literal drive), and
# the 0.5 rad first-harmonic guess does not reach the orbit. The solver's other properties
# hold for any drive and are tested on the default model from a transient's guess.


@pytest.fixture(scope="module")
def model():
    return build_model()


@pytest.fixture(scope="module")
def literal():
    return build_model(Conventions.reading("literal"))


@pytest.fixture(scope="module")
def r3(literal):
    solver = PeriodicProblem(literal).transcribe(Collocation(n_intervals=40, degree=4))
    return solver, solver.solve(**R3)


@pytest.fixture(scope="module")
def coarse(model):
    return PeriodicProblem(model).transcribe(Collocation(n_intervals=20, degree=4))


def test_r3_result_carries_status_and_checks(r3):
    solver, res = r3
    assert res.success and res.status == "ok" and res.solver_status == "Solve_Succeeded"
    assert res.guess == "shooting" and res.iterations >= 1 and res.solve_s > 0
    assert res.x.shape == (6, res.t.size) and res.t[0] == 0 and res.t[-1] == 1
    # the reported means are the NLP's lifted variables
    assert res.variables["mean_lift"] * solver.problem.lift_scale == pytest.approx(res.mean_lift, rel=1e-8)
    assert res.L == pytest.approx(2 * res.mean_lift / solver.problem.model.morphology.weight, rel=1e-12)
    assert res.PL == pytest.approx(res.mean_lift / res.mean_power, rel=1e-12)
    assert res.amplitudes["phi"] == pytest.approx(0.5 * np.ptp(res.x[0]))
    assert res.floquet is not None and res.stable == (res.max_floquet_modulus < 1)
    # CVODES from the found x(t0) over one wingbeat: back to it, along the same path
    assert res.periodicity_residual < 1e-3 and res.trajectory_error < 1e-3


def test_transient_from_rest_lands_on_the_r3_cycle(literal, r3):
    _, res = r3
    sim = Simulator(literal, ShootingOptions(n_wingbeats=40)).run(**R3)
    assert sim.success
    assert sim.L == pytest.approx(res.L, rel=5e-3)
    assert sim.PL == pytest.approx(res.PL, rel=5e-3)
    t, x = sim.last_cycles(1)
    x_cyc = PeriodicSolverTrajectory(r3)(t)
    assert np.max(np.abs(x - x_cyc)) < 1e-3
    # a transient that settles there means the cycle attracts: Floquet must agree
    assert res.stable


def PeriodicSolverTrajectory(r3):
    solver, res = r3
    return lambda t: solver.disc.trajectory(res.variables, t)


@pytest.mark.slow
def test_periodicity_residual_below_1e6_on_fine_mesh(literal):
    solver = PeriodicProblem(literal).transcribe(Collocation(n_intervals=80, degree=6, scheme="legendre"))
    res = solver.solve(**R3, guess="harmonic")
    assert res.success, res.status
    assert res.periodicity_residual < 1e-6
    assert res.trajectory_error < 1e-5  # states agree along the cycle, between nodes too


def test_warm_start_reuses_the_solver(coarse):
    base = coarse.solve(**R3, guess="shooting")
    moved = dict(R3, k_r=8.2)
    warm = coarse.solve(**moved, guess=base)
    cold = coarse.solve(**moved, guess="shooting")
    assert warm.success and cold.success and warm.guess == "warm"
    assert warm.L == pytest.approx(cold.L, rel=1e-9) and warm.PL == pytest.approx(cold.PL, rel=1e-9)
    assert warm.L != pytest.approx(base.L, rel=1e-6)  # k_r really is a parameter of the built NLP


def test_warm_start_saves_iterations_over_a_harmonic_start(literal):
    # Measured under the literal drive, where the first-harmonic guess converges (7 iterations,
    # the warm start 3). Under the paper-implied drive that guess does not converge, and a
    # transient's last wingbeat is already so close that a warm start is no faster (4 vs 3).
    coarse = PeriodicProblem(literal).transcribe(Collocation(n_intervals=20, degree=4))
    base = coarse.solve(**R3, guess="harmonic")
    warm = coarse.solve(**dict(R3, k_r=8.2), guess=base)
    assert base.success and warm.success and warm.guess == "warm"
    assert warm.iterations <= base.iterations


def test_harmonic_and_shooting_guesses_find_the_same_orbit(literal):
    # the first-harmonic guess's 0.5 rad amplitudes are sized for the literal drive's R3
    coarse = PeriodicProblem(literal).transcribe(Collocation(n_intervals=20, degree=4))
    a = coarse.solve(**R3, guess="harmonic")
    b = coarse.solve(**R3, guess="shooting")
    assert {a.guess, b.guess} == {"harmonic", "shooting"}
    np.testing.assert_allclose(a.x, b.x, atol=1e-8)


@pytest.mark.slow
def test_mesh_refinement_converges(literal):
    """L and PL approach the CVODES (single shooting) values as intervals or degree grow."""
    model = literal
    ref = PeriodicProblem(model).transcribe(MultipleShooting(n_intervals=1)).solve(**R3, guess="harmonic")
    assert ref.success
    err = {}
    for n, d in ((6, 4), (12, 4), (24, 4), (12, 2), (12, 3)):
        res = PeriodicProblem(model).transcribe(Collocation(n_intervals=n, degree=d)).solve(
            **R3, guess="harmonic", check=False)
        assert res.success, (n, d, res.status)
        err[n, d] = max(abs(res.L / ref.L - 1), abs(res.PL / ref.PL - 1))
    assert err[24, 4] < err[12, 4] < err[6, 4]
    assert err[12, 4] < err[12, 3] < err[12, 2]
    assert err[24, 4] < 1e-4


@pytest.mark.slow
def test_collocation_and_multiple_shooting_find_the_same_orbit(literal, r3):
    _, col = r3
    ms = PeriodicProblem(literal).transcribe(MultipleShooting(n_intervals=4)).solve(**R3, guess="harmonic")
    assert ms.success, ms.status
    assert ms.periodicity_residual < 1e-7
    assert ms.L == pytest.approx(col.L, rel=1e-4) and ms.PL == pytest.approx(col.PL, rel=1e-4)
    np.testing.assert_allclose(ms.x, col.x, atol=1e-3)
    np.testing.assert_allclose(np.abs(ms.floquet.multipliers), np.abs(col.floquet.multipliers), atol=1e-3)


def test_failed_solve_is_reported(model):
    solver = PeriodicProblem(model, options=SolverOptions(max_iter=1)).transcribe(
        Collocation(n_intervals=10, degree=3))
    res = solver.solve(**R3, guess="harmonic")
    assert not res.success and res.status == "failed: Maximum_Iterations_Exceeded"
    assert res.solver_status == "Maximum_Iterations_Exceeded"


def test_free_stiffness_and_extra_constraint_match_a_fixed_solve(model, coarse):
    """k_s free but pinned by an extra constraint gives the orbit of the NLP with k_s fixed there."""
    pinned = PeriodicProblem(model, free=("k_s",), bounds={"k_s": (20, 200)}, objective="max_PL",
                             constraints=[lambda s: (s["k_s"], 36.0, 36.0)]).transcribe(
        Collocation(n_intervals=20, degree=4))
    assert "k_s" in pinned.w.names and "k_s" not in pinned.par.names
    res = pinned.solve(**R3, guess="shooting")
    fixed = coarse.solve(**dict(R3, k_s=36.0), guess="shooting")
    assert res.success and fixed.success
    assert res.params["k_s"] == pytest.approx(36.0, abs=1e-8)
    assert res.L == pytest.approx(fixed.L, rel=1e-7) and res.PL == pytest.approx(fixed.PL, rel=1e-7)


def test_max_pl_over_k_r_beats_its_neighbours(model, coarse):
    opt = PeriodicProblem(model, free=("k_r",), bounds={"k_r": (2, 50)}, objective="max_PL").transcribe(
        Collocation(n_intervals=20, degree=4)).solve(**R3, guess="shooting")
    assert opt.success, opt.status
    k = opt.params["k_r"]
    for dk in (-0.3, 0.3):
        other = coarse.solve(**dict(R3, k_r=k + dk), guess="shooting")
        assert other.PL < opt.PL


@pytest.mark.slow
def test_amplitude_bounds_hold_on_every_point(model):
    # below R3's free stroke amplitude (1.97 rad under the paper-implied drive), so it binds
    # when maximizing L over k_s, and above the 0.72 rad stroke at k_s = 200, so it can be met
    # (the literal drive's 0.44 rad stroke once set it at 0.35)
    bound = 1.0
    for mode in ("pointwise", "half_peak_to_peak"):
        solver = PeriodicProblem(model, free=("k_s",), bounds={"k_s": (20, 200)}, objective="max_L",
                                 amplitude_bounds={"phi": bound}, amplitude_mode=mode).transcribe(
            Collocation(n_intervals=20, degree=4))
        # started on the stiff side of resonance: from R3's k_s = 33.92 (1.97 rad, twice the
        # bound) Ipopt walks to k_s = 20 and reports local infeasibility
        res = solver.solve(**dict(R3, k_s=150.0), guess="shooting")
        assert res.success, (mode, res.status)
        pts = res.variables["X"][0]
        if mode == "pointwise":
            assert np.max(np.abs(pts)) <= bound + 1e-8
        else:
            assert 0.5 * (res.variables["max_phi"] - res.variables["min_phi"]) <= bound + 1e-8
            assert np.max(pts) <= res.variables["max_phi"] + 1e-8
        assert res.amplitudes["phi"] == pytest.approx(bound, abs=5e-3)  # active


def test_bad_inputs_say_what_to_change(model, coarse):
    with pytest.raises(ValueError, match="free"):
        PeriodicProblem(model, free=("C_in",))
    with pytest.raises(ValueError, match="objective"):
        PeriodicProblem(model, objective="max_fun")
    with pytest.raises(ValueError, match="guess"):
        coarse.solve(**R3, guess="random")
    with pytest.raises(ValueError, match="another NLP"):
        coarse.solve(**R3, guess=PeriodicResult(status="x", w=np.zeros(3)))
    with pytest.raises(ValueError, match="k_d"):
        coarse.solve(**dict(R3, k_d=-1))


def test_kkt_ordering_changes_speed_not_the_orbit(model, coarse):
    """SolverOptions.mumps_pivot_order (METIS by default) against MUMPS's own choice: same iterates."""
    with pytest.raises(ValueError, match="mumps_pivot_order"):
        SolverOptions(mumps_pivot_order=9)
    assert coarse.problem.options.ipopt_options()["ipopt.mumps_pivot_order"] == 5
    auto = PeriodicProblem(model, options=SolverOptions(mumps_pivot_order=7)).transcribe(
        Collocation(n_intervals=20, degree=4))
    a, b = coarse.solve(**R3, guess="shooting", check=False), auto.solve(**R3, guess="shooting", check=False)
    assert a.success and b.success
    assert a.iterations == b.iterations
    assert a.L == pytest.approx(b.L, rel=1e-9) and a.PL == pytest.approx(b.PL, rel=1e-9)
    np.testing.assert_allclose(a.x, b.x, atol=1e-8)


def test_guess_from_a_result_of_another_nlp_is_matched_by_name(model, coarse):
    """A result of the NLP without amplitude bounds warm-starts the one with them, and back."""
    # inactive bounds: above R3's 1.97 rad stroke under the paper-implied drive
    bound = 2.5
    bounded = PeriodicProblem(model, amplitude_bounds={"phi": bound, "psi": bound, "theta": bound},
                              amplitude_mode="half_peak_to_peak").transcribe(Collocation(n_intervals=20, degree=4))
    assert bounded.n_variables == coarse.n_variables + 6  # a lifted max and min per angle
    a = coarse.solve(**R3, guess="shooting", check=False)
    b = bounded.solve(**R3, guess=a, check=False)
    c = coarse.solve(**R3, guess=b, check=False)
    assert a.success and b.success and c.success and b.guess == "warm"
    assert b.L == pytest.approx(a.L, rel=1e-8) and c.PL == pytest.approx(a.PL, rel=1e-8)
    # the amplitudes the constraints act on: over the collocation points, close to the output grid's
    ext = bounded.point_extremes(b)
    amp = {a: 0.5 * (hi - lo) for a, (lo, hi) in ext.items()}
    for ang in ("phi", "psi", "theta"):
        # the lifted max/min bracket the points (they are free to be loose while the bound is inactive)
        assert amp[ang] <= (b.variables[f"max_{ang}"] - b.variables[f"min_{ang}"]) / 2 + 1e-8 <= bound + 2e-8
        assert amp[ang] == pytest.approx(b.amplitudes[ang], rel=1e-2, abs=1e-4)
    other = PeriodicProblem(model).transcribe(Collocation(n_intervals=10, degree=3))
    with pytest.raises(ValueError, match="another NLP"):
        other.solve(**R3, guess=a, check=False)


@pytest.mark.slow
def test_shooting_refines_the_paper_implied_r3_cycle_to_1e6(model, coarse):
    # under the paper-implied drive collocation converges at first order: the 20 x 4 cycle's
    # CVODES residual is ~2e-2 (measured 1.8e-2); single shooting of the same orbit, warm-started
    # from it at the same coefficients, closes it to ~3e-9 and moves L and PL by 0.06 %
    guess = Simulator(model, ShootingOptions(n_wingbeats=40)).run(**R3).last_cycles(1)
    col = coarse.solve(**R3, guess=guess)
    assert col.success and col.periodicity_residual > 1e-4, col.status
    shot, note = refine_by_shooting(model, col)
    assert shot is not col, note
    assert shot.success and shot.periodicity_residual <= 1e-6, note
    assert describe_transcription(shot.transcription) == "single_shooting 1 interval(s) (CVODES rtol 1e-10)"
    assert shot.params == col.params  # fixed coefficients: the same cycle, resolved exactly
    assert shot.L == pytest.approx(col.L, rel=1e-2) and shot.PL == pytest.approx(col.PL, rel=1e-2)
    # its own Floquet multipliers (the stable R3 orbit), and the note gives both residuals
    assert shot.floquet is not None and shot.stable and shot.max_floquet_modulus < 1
    assert f"{col.periodicity_residual:.2g} -> {shot.periodicity_residual:.2g}" in note
    # a cycle already within the target is returned as is
    same, why = refine_by_shooting(model, shot)
    assert same is shot and why.startswith("not needed")


def test_refine_by_shooting_says_what_it_kept_and_why(model, coarse):
    # no solve here: the paths that never reach CVODES
    good = PeriodicResult(status="ok", success=True, periodicity_residual=5e-7, params=dict(R3))
    res, note = refine_by_shooting(model, good)
    assert res is good and note == "not needed: residual 5e-07 <= 1e-06"
    failed = PeriodicResult(status="failed: CVODES gave up", params=dict(R3))
    res, note = refine_by_shooting(model, failed)
    assert res is failed and note.startswith("not refined: failed: CVODES gave up")
    with pytest.raises(ValueError, match="shooting_solver"):
        refine_by_shooting(model, good, solver=PeriodicProblem(model, free=("k_s",)).transcribe(MultipleShooting(1)))
    with pytest.raises(ValueError, match="tol"):
        refine_by_shooting(model, good, tol=0.0)
    s = shooting_solver(model, rtol=1e-9)
    assert not s.problem.free and s.problem.objective == "feasibility"
    assert s.transcription.rtol == 1e-9 and s.problem.options.check_rtol == 1e-9
    assert describe_transcription(coarse.transcription.describe()) == "radau 20x4 (omega_z+omega_z)"


def test_one_nlp_of_several_objectives_solves_each_like_its_own(literal):
    """objective=("max_L", "max_PL"): each solve chooses one; min_L binds max_PL, not max_L; the
    optima are those of the single-objective NLPs."""
    mesh = Collocation(n_intervals=10, degree=3)
    common = dict(free=("k_s", "k_r"), bounds={"k_s": (20.0, 200.0), "k_r": (2.0, 50.0)})
    both = PeriodicProblem(literal, objective=("max_L", "max_PL"), min_L=0.06, **common).transcribe(mesh)
    alone = {"max_L": PeriodicProblem(literal, objective="max_L", **common).transcribe(mesh),
             "max_PL": PeriodicProblem(literal, objective="max_PL", min_L=0.06, **common).transcribe(mesh)}
    guess = alone["max_L"].solve(**R3, guess="shooting", check=False)
    for objective, solver in alone.items():
        ref = solver.solve(**R3, guess=guess, check=False)
        res = both.view(objective).solve(**R3, guess=guess, check=False)
        assert ref.success and res.success, (ref.status, res.status)
        for k in ("L", "PL"):
            assert getattr(res, k) == pytest.approx(getattr(ref, k), rel=1e-7), (objective, k)
        for n in ("k_s", "k_r"):
            assert res.params[n] == pytest.approx(ref.params[n], rel=1e-6), (objective, n)
    # the max-L optimum is above min_L; max PL is bound by it (PL falls as L rises here)
    assert both.view("max_L").solve(**R3, guess=guess, check=False).L > 0.06 + 1e-3
    assert both.view("max_PL").solve(**R3, guess=guess, check=False).L == pytest.approx(0.06, abs=1e-7)
    with pytest.raises(ValueError, match="pass objective="):
        both.solve(**R3, guess=guess)
    with pytest.raises(ValueError, match="not 'feasibility'"):
        both.view("feasibility")
    with pytest.raises(ValueError, match="distinct objectives"):
        PeriodicProblem(literal, objective=("max_L", "max_L"))


def test_an_undriven_orbit_is_in_range_but_not_ok(coarse):
    """C_in = 0: the orbit is the wing at rest, a motion in range, but with no input power PL is
    undefined; "ok" beside PL = nan would be read as a value."""
    res = coarse.solve(k_s=33.92, k_r=8, k_d=1410, C_in=0.0, guess="harmonic")
    assert res.ipopt_success and res.in_range and not res.success
    assert res.status == "failed: PL is not finite (no input power at C_in = 0)"
    assert np.max(np.abs(res.x - res.x[:, :1])) < 1e-6  # at rest (a static deflection under gravity)


def test_an_orbit_outside_the_models_range_is_not_ok(coarse, monkeypatch):
    from ocp.periodic import problem
    monkeypatch.setattr(problem, "outside_range", lambda t, x: ("stroke 200 deg", "beyond +-180 deg"))
    res = coarse.solve(**{**R3, "k_s": 33.92})
    assert res.ipopt_success and not res.in_range and not res.success
    assert res.status == "failed: left the model's range: stroke 200 deg"
