"""Periodic wingbeats of the full model: CVODES checks, the transient, warm starts, refinement,
cross-transcription agreement, and the optimizer-facing options (free stiffnesses, constraints)."""
import numpy as np
import pytest

from dynamics import build_model
from ocp.collocation import Collocation
from ocp.multiple_shooting import MultipleShooting
from ocp.periodic import PeriodicProblem, PeriodicResult, SolverOptions
from ocp.shooting import ShootingOptions, Simulator

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)


@pytest.fixture(scope="module")
def model():
    return build_model()


@pytest.fixture(scope="module")
def r3(model):
    solver = PeriodicProblem(model).transcribe(Collocation(n_intervals=40, degree=4))
    return solver, solver.solve(**R3)


@pytest.fixture(scope="module")
def coarse(model):
    return PeriodicProblem(model).transcribe(Collocation(n_intervals=20, degree=4))


def test_r3_result_carries_status_and_checks(r3):
    solver, res = r3
    assert res.success and res.status == "Solve_Succeeded"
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


def test_transient_from_rest_lands_on_the_r3_cycle(model, r3):
    _, res = r3
    sim = Simulator(model, ShootingOptions(n_wingbeats=40)).run(**R3)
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
def test_periodicity_residual_below_1e6_on_fine_mesh(model):
    solver = PeriodicProblem(model).transcribe(Collocation(n_intervals=80, degree=6, scheme="legendre"))
    res = solver.solve(**R3, guess="harmonic")
    assert res.success, res.status
    assert res.periodicity_residual < 1e-6
    assert res.trajectory_error < 1e-5  # states agree along the cycle, between nodes too


def test_warm_start_reuses_the_solver(coarse):
    base = coarse.solve(**R3, guess="harmonic")
    moved = dict(R3, k_r=8.2)
    warm = coarse.solve(**moved, guess=base)
    cold = coarse.solve(**moved, guess="shooting")
    assert warm.success and cold.success and warm.guess == "warm"
    assert warm.iterations <= base.iterations
    assert warm.L == pytest.approx(cold.L, rel=1e-9) and warm.PL == pytest.approx(cold.PL, rel=1e-9)
    assert warm.L != pytest.approx(base.L, rel=1e-6)  # k_r really is a parameter of the built NLP


def test_harmonic_and_shooting_guesses_find_the_same_orbit(coarse):
    a = coarse.solve(**R3, guess="harmonic")
    b = coarse.solve(**R3, guess="shooting")
    assert {a.guess, b.guess} == {"harmonic", "shooting"}
    np.testing.assert_allclose(a.x, b.x, atol=1e-8)


@pytest.mark.slow
def test_mesh_refinement_converges(model):
    """L and PL approach the CVODES (single shooting) values as intervals or degree grow."""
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
def test_collocation_and_multiple_shooting_find_the_same_orbit(model, r3):
    _, col = r3
    ms = PeriodicProblem(model).transcribe(MultipleShooting(n_intervals=4)).solve(**R3, guess="harmonic")
    assert ms.success, ms.status
    assert ms.periodicity_residual < 1e-7
    assert ms.L == pytest.approx(col.L, rel=1e-4) and ms.PL == pytest.approx(col.PL, rel=1e-4)
    np.testing.assert_allclose(ms.x, col.x, atol=1e-3)
    np.testing.assert_allclose(np.abs(ms.floquet.multipliers), np.abs(col.floquet.multipliers), atol=1e-3)


def test_failed_solve_is_reported(model):
    solver = PeriodicProblem(model, options=SolverOptions(max_iter=1)).transcribe(
        Collocation(n_intervals=10, degree=3))
    res = solver.solve(**R3, guess="harmonic")
    assert not res.success and res.status == "Maximum_Iterations_Exceeded"


def test_free_stiffness_and_extra_constraint_match_a_fixed_solve(model, coarse):
    """k_s free but pinned by an extra constraint gives the orbit of the NLP with k_s fixed there."""
    pinned = PeriodicProblem(model, free=("k_s",), bounds={"k_s": (20, 200)}, objective="max_PL",
                             constraints=[lambda s: (s["k_s"], 36.0, 36.0)]).transcribe(
        Collocation(n_intervals=20, degree=4))
    assert "k_s" in pinned.w.names and "k_s" not in pinned.par.names
    res = pinned.solve(**R3, guess="harmonic")
    fixed = coarse.solve(**dict(R3, k_s=36.0), guess="harmonic")
    assert res.success and fixed.success
    assert res.params["k_s"] == pytest.approx(36.0, abs=1e-8)
    assert res.L == pytest.approx(fixed.L, rel=1e-7) and res.PL == pytest.approx(fixed.PL, rel=1e-7)


def test_max_pl_over_k_r_beats_its_neighbours(model, coarse):
    opt = PeriodicProblem(model, free=("k_r",), bounds={"k_r": (2, 50)}, objective="max_PL").transcribe(
        Collocation(n_intervals=20, degree=4)).solve(**R3, guess="harmonic")
    assert opt.success, opt.status
    k = opt.params["k_r"]
    for dk in (-0.3, 0.3):
        other = coarse.solve(**dict(R3, k_r=k + dk), guess="harmonic")
        assert other.PL < opt.PL


@pytest.mark.slow
def test_amplitude_bounds_hold_on_every_point(model):
    bound = 0.35  # below R3's free stroke amplitude, so it binds when maximizing L over k_s
    for mode in ("pointwise", "half_peak_to_peak"):
        solver = PeriodicProblem(model, free=("k_s",), bounds={"k_s": (20, 200)}, objective="max_L",
                                 amplitude_bounds={"phi": bound}, amplitude_mode=mode).transcribe(
            Collocation(n_intervals=20, degree=4))
        res = solver.solve(**R3, guess="harmonic")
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
    a, b = coarse.solve(**R3, guess="harmonic", check=False), auto.solve(**R3, guess="harmonic", check=False)
    assert a.success and b.success
    assert a.iterations == b.iterations
    assert a.L == pytest.approx(b.L, rel=1e-9) and a.PL == pytest.approx(b.PL, rel=1e-9)
    np.testing.assert_allclose(a.x, b.x, atol=1e-8)


def test_guess_from_a_result_of_another_nlp_is_matched_by_name(model, coarse):
    """A result of the NLP without amplitude bounds warm-starts the one with them, and back."""
    bounded = PeriodicProblem(model, amplitude_bounds={"phi": 1.0, "psi": 1.0, "theta": 1.0},
                              amplitude_mode="half_peak_to_peak").transcribe(Collocation(n_intervals=20, degree=4))
    assert bounded.n_variables == coarse.n_variables + 6  # a lifted max and min per angle
    a = coarse.solve(**R3, guess="harmonic", check=False)
    b = bounded.solve(**R3, guess=a, check=False)
    c = coarse.solve(**R3, guess=b, check=False)
    assert a.success and b.success and c.success and b.guess == "warm"
    assert b.L == pytest.approx(a.L, rel=1e-8) and c.PL == pytest.approx(a.PL, rel=1e-8)
    # the amplitudes the constraints act on: over the collocation points, close to the output grid's
    ext = bounded.point_extremes(b)
    amp = {a: 0.5 * (hi - lo) for a, (lo, hi) in ext.items()}
    for ang in ("phi", "psi", "theta"):
        # the lifted max/min bracket the points (they are free to be loose while the bound is inactive)
        assert amp[ang] <= (b.variables[f"max_{ang}"] - b.variables[f"min_{ang}"]) / 2 + 1e-8 <= 1.0 + 2e-8
        assert amp[ang] == pytest.approx(b.amplitudes[ang], rel=1e-2, abs=1e-4)
    other = PeriodicProblem(model).transcribe(Collocation(n_intervals=10, degree=3))
    with pytest.raises(ValueError, match="another NLP"):
        other.solve(**R3, guess=a, check=False)
