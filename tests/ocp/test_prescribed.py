"""Orbits and inverse dynamics with prescribed angles (ocp.prescribed)."""
import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.prescribed import TRACKING_RATE, AngleSeries, Prescription
from ocp.fourier import fourier_table
from ocp.periodic.floquet import OnePeriod
from ocp.prescribed import drive_power, inverse_dynamics, passive_floquet, solve_periodic
from ocp.simulate.shooting import ShootingOptions, Simulator

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)


@pytest.fixture(scope="module")
def free_r3_cycle():
    """The free R3 wingbeat, periodic to the shooting's tolerance (from the 40-wingbeat transient)."""
    from ocp.periodic.problem import shooting_solver

    model = build_model()
    sim = Simulator(model, ShootingOptions(n_wingbeats=40, n_average=1))
    tr = sim.run(**R3)
    solver = shooting_solver(model)
    res = solver.solve(**R3, guess=tr.last_cycles(1))
    assert res.success
    chk = OnePeriod(model.ode, 1.0, n_grid=400).check(solver.start_state(res), list(R3.values()))
    return model, chk


def _fitted(chk, names, n_harmonics=40):
    t, x = chk.t[:-1], chk.x[:, :-1]
    rows = {"phi": 0, "theta": 1, "psi": 2}
    return Prescription.from_samples(t, {a: x[rows[a]] for a in names}, n_harmonics)


@pytest.mark.slow
def test_prescribing_the_free_stroke_gives_back_the_free_orbit(free_r3_cycle):
    model, chk = free_r3_cycle
    pres = _fitted(chk, ("phi",))
    orbit = solve_periodic(build_model(prescribed=pres), **R3)
    assert orbit.success, orbit.status
    free_L = 2 * chk.means[0] / model.morphology.weight
    assert orbit.L == pytest.approx(free_L, rel=2e-3)
    # the passive pitch and deviation land on the free orbit's (the same phase: t is the drive's)
    for i in (1, 2):
        assert np.max(np.abs(np.interp(orbit.t, chk.t, chk.x[i]) - orbit.x[i])) < 2e-3
    # power in = power dissipated
    assert orbit.mean_input_power == pytest.approx(-orbit.mean_aero_power, rel=1e-5)
    assert orbit.floquet.multipliers.size == 4


@pytest.mark.slow
def test_inverse_dynamics_of_the_free_orbit_gives_back_its_springs_and_drive(free_r3_cycle):
    model, chk = free_r3_cycle
    pres = _fitted(chk, ("phi", "theta", "psi"), n_harmonics=60)
    pm = build_model(prescribed=pres)
    inv = inverse_dynamics(pm, **R3, n_samples=400)
    # the joints of the free orbit apply springs and drive; their power is the drive's
    free_power = chk.means[1]
    assert inv.mean_input_power == pytest.approx(free_power, rel=5e-3)
    assert inv.L == pytest.approx(2 * chk.means[0] / model.morphology.weight, rel=5e-3)
    phi = pres.get("phi")(inv.t)
    scale = model.morphology.torque_scale
    tau_phi = (2 * np.pi * R3["C_in"] * np.sin(2 * np.pi * inv.t) - R3["k_s"] * phi) * scale
    assert np.max(np.abs(inv.joint_torque[0] - tau_phi)) < 2e-2 * np.max(np.abs(tau_phi))
    assert drive_power(pm, R3["C_in"]) == pytest.approx(free_power, rel=5e-3)


def test_inverse_dynamics_energy_balance_and_refusals():
    pres = Prescription.fourier(phi=AngleSeries.harmonic(0, 1.0, -2.5), theta=AngleSeries.harmonic(0.05, 0.06, 0.3, 2),
                                psi=AngleSeries.harmonic(0, 0.9, -4.3))
    inv = inverse_dynamics(build_model(prescribed=pres), n_samples=256)
    assert abs(inv.energy_balance) < 1e-9
    assert inv.mean_aero_power < 0 < inv.mean_input_power
    with pytest.raises(ValueError, match="all three"):
        inverse_dynamics(build_model(prescribed=pres.freeing("psi")))
    with pytest.raises(ValueError, match="no prescribed"):
        inverse_dynamics(build_model())


def test_drive_power_closed_form():
    # P = tau_0 omega A sin(gamma) / 2 for phi = A cos(2 pi t + gamma)... in wingbeat time:
    # mean(tau_0 sin(2 pi t) * d/dt[A cos(2 pi t + g)]) = -tau_0 A omega cos(g) / 2 with omega = 2 pi f
    A, g = 1.1, -2.4
    model = build_model(prescribed=Prescription.fourier(phi=AngleSeries.harmonic(0, A, g)))
    m, c = model.morphology, model.conventions
    tau0 = c.drive_factor * 21.0 * m.torque_scale
    assert drive_power(model, 21.0) == pytest.approx(-tau0 * A * 2 * np.pi * m.f * np.cos(g) / 2, rel=1e-9)


def test_passive_block_of_the_monodromy():
    pres = Prescription.fourier(phi=AngleSeries.harmonic(0, 1.2, 0.0))
    model = build_model(prescribed=pres)
    x0 = pres.state(0.0)
    M = OnePeriod(model.ode, 1.0, n_grid=20).monodromy(x0, list(R3.values()))
    assert np.allclose(M[0, :], [np.exp(-TRACKING_RATE), 0, 0, 0, 0, 0], atol=1e-7)
    assert np.allclose(M[[1, 2, 4, 5]][:, [0, 3]], 0, atol=1e-8)  # the passive part ignores the prescribed states
    fl = passive_floquet(model, M)
    assert fl.multipliers.size == 4


def test_table_iv_column_reads_back_as_the_table():
    from studies import kinematics, paper

    iv = paper.table("table_iv_fourier").set_index("row")
    for case in ("A3", "B5"):
        pres = kinematics.table_iv(case)
        t = np.arange(200) / 200
        x = np.vstack([pres.get(a)(t) for a in ("phi", "theta", "psi")])
        ft = fourier_table(t, x, basis="cos")
        for row in ("A_phi1_deg", "gamma_phi_deg", "A_psi1_deg", "delta_psi_deg"):
            assert ft[row] == pytest.approx(iv.loc[row, case], abs=1e-6)
        if case == "B5":
            assert ft["A_theta_deg"] == pytest.approx(iv.loc["A_theta_deg", case], abs=1e-6)
            assert ft["delta_theta_deg"] == pytest.approx(iv.loc["delta_theta_deg", case], abs=1e-6)
            assert ft["theta_0_deg"] == pytest.approx(iv.loc["theta_0_deg", case], abs=1e-6)
    assert kinematics.table_iv_c_in("A3") == 21.0


def test_collocation_and_shooting_find_the_same_prescribed_orbit():
    from ocp.periodic.collocation import Collocation

    # the agreement to the 40x4 mesh error was measured with the paper's rotational coefficient
    model = build_model(Conventions(rotational_coefficient="thin_airfoil"),
                        prescribed=Prescription.fourier(phi=AngleSeries.harmonic(0, np.radians(72.2), 0.0)))
    shot = solve_periodic(model, **R3, n_wingbeats=20)
    coll = solve_periodic(model, **R3, n_wingbeats=20, transcription=Collocation(n_intervals=40, degree=4))
    assert shot.success and coll.success, (shot.status, coll.status)
    # collocation converges at first order on these strokes (kinks in omega): agreement to its mesh error
    assert coll.L == pytest.approx(shot.L, rel=5e-3)
    assert shot.periodicity_residual < 1e-6 < coll.periodicity_residual < 0.5
    assert np.max(np.abs(coll.x[2] - shot.x[2])) < 0.03  # about 1 deg: the 40x4 mesh error
    assert coll.max_floquet_modulus == pytest.approx(shot.max_floquet_modulus, abs=0.03)


@pytest.mark.slow
def test_calibration_finds_the_stiffness_that_made_the_amplitude():
    from dynamics import Conventions
    from ocp.prescribed import calibrate_stiffness

    # without added mass: the rotation amplitude falls monotonically in k_r over the brackets below
    # (under flat_plate_axis_acceleration it is 62.3 deg at k_r = 6 against 63.8 deg at k_r = 8)
    model = build_model(Conventions(added_mass="none"),
                        prescribed=Prescription.fourier(phi=AngleSeries.harmonic(0, np.radians(72.2), 0.0)))

    def amplitude(orbit):
        return float(np.degrees(0.5 * (orbit.x[2].max() - orbit.x[2].min())))

    target = amplitude(solve_periodic(model, **R3, n_wingbeats=20))
    k, orbit = calibrate_stiffness(model, R3, "k_r", amplitude, target, (6.0, 40.0), n_wingbeats=20)
    assert k == pytest.approx(R3["k_r"], rel=1e-3)
    assert amplitude(orbit) == pytest.approx(target, abs=1e-3)
    with pytest.raises(ValueError, match="widen the bracket"):
        calibrate_stiffness(model, R3, "k_r", amplitude, target, (20.0, 40.0), n_wingbeats=20)


def test_kirchhoff_added_mass_adds_no_mean_force_or_power_to_a_periodic_motion():
    """The air's impulse returns each wingbeat, so Kirchhoff's load (F = -d(R P)/dt in the body frame)
    has zero cycle mean, and so does its power (an inertia): on the same prescribed wingbeat, L and the
    input power are those without added mass. The strip forms that are not an inertia do add mean lift."""
    from dynamics import Conventions

    pres = Prescription.fourier(phi=AngleSeries.harmonic(0, 1.0, -2.5), theta=AngleSeries.harmonic(0.05, 0.06, 0.3, 2),
                                psi=AngleSeries.harmonic(0, 0.9, -4.3))
    none = inverse_dynamics(build_model(Conventions(added_mass="none"), prescribed=pres), n_samples=512)
    kirchhoff = inverse_dynamics(build_model(Conventions(added_mass="flat_plate"), prescribed=pres), n_samples=512)
    no_munk = inverse_dynamics(build_model(Conventions(added_mass="flat_plate_no_munk"), prescribed=pres), n_samples=512)
    assert kirchhoff.L == pytest.approx(none.L, rel=1e-9)
    assert kirchhoff.mean_input_power == pytest.approx(none.mean_input_power, rel=1e-9)
    assert abs(no_munk.L / none.L - 1) > 1e-3


def test_idas_and_cvodes_agree_on_a_prescribed_transient():
    """The DAE form (accelerations as algebraic states, prescribed rows z_i = q_p''(t)) gives the ODE's
    transient, with and without an acceleration-dependent term."""
    from dynamics import Conventions

    pres = Prescription.fourier(phi=AngleSeries.harmonic(0, np.radians(72.2), 0.0))
    for conv in (Conventions(), Conventions(added_mass="flat_plate")):
        model = build_model(conv, prescribed=pres)
        runs = [Simulator(model, ShootingOptions(integrator=i, n_wingbeats=6, n_average=2)).run(**R3)
                for i in ("cvodes", "idas")]
        assert all(r.success for r in runs)
        assert runs[1].L == pytest.approx(runs[0].L, rel=1e-5)
        # rtol 1e-8 integrators over 6 wingbeats of a ringing deviation: agreement to 1e-4 of the state
        assert np.max(np.abs(runs[1].x - runs[0].x)) < 1e-4 * np.max(np.abs(runs[0].x))


# --- "ok" means every reported number is finite and the orbit inside the model's range ----
def test_an_undriven_prescribed_stroke_is_ok_its_joints_supply_the_power():
    """C_in = 0 is valid here (studies.validation runs it): the prescribed stroke's joint delivers
    the input power, so PL is defined, and the drive does not act on a prescribed stroke. Only the
    transient, whose PL divides by the drive's power, is not "ok"; its motion is the guess."""
    from ocp.prescribed import PrescribedPeriodic

    model = build_model(prescribed=Prescription.fourier(phi=AngleSeries.harmonic(0, np.radians(72.2), 0.0)))
    orbits = PrescribedPeriodic(model, n_wingbeats=6)
    driven, undriven = orbits.solve(**R3), orbits.solve(**{**R3, "C_in": 0.0})
    assert driven.status == undriven.status == "ok"
    assert undriven.transient.status == "failed: PL is not finite (no input power at C_in = 0)"
    assert undriven.transient.in_range
    assert undriven.mean_power == 0.0 and undriven.mean_input_power > 0
    assert undriven.PL == pytest.approx(driven.PL, rel=1e-9) and undriven.L == pytest.approx(driven.L, rel=1e-9)


def test_a_prescribed_orbit_is_ok_only_inside_the_range_with_finite_numbers():
    from ocp.prescribed import PrescribedOrbit, PrescribedPeriodic
    from ocp.status import Outcome, Status

    t = np.linspace(0.0, 1.0, 5)
    x = np.zeros((6, 5))
    x[0] = np.radians(60) * np.sin(2 * np.pi * t)

    def orbit(**numbers):
        values = dict(L=1.0, PL=0.2, mean_lift=1e-5, mean_power=1e-5, mean_aero_power=-5e-5, mean_input_power=5e-5,
                      periodicity_residual=1e-9, joint_torque=np.zeros((3, 5)), lift=np.zeros(5))
        return PrescribedOrbit(Outcome(Status.OK), dict(R3), t=t, x=x.copy(), **{**values, **numbers})

    assert PrescribedPeriodic._outcome(orbit()).ok
    assert str(PrescribedPeriodic._outcome(orbit(PL=np.nan, mean_input_power=0.0))) == \
        "failed: PL is not finite (no input power)"
    assert str(PrescribedPeriodic._outcome(orbit(lift=np.r_[0.0, np.nan, 0, 0, 0]))) == "failed: lift is not finite"
    wild = orbit()
    wild.x[0, 2] = np.radians(200)
    assert str(PrescribedPeriodic._outcome(wild)) == "failed: left the model's range: stroke 200 deg"


def test_held_deviation_is_the_stiff_deviation_springs_limit():
    # theta held at 0 by a prescription is the k_d -> infinity limit of the free wing: the cycle
    # means of the spring's wingbeat approach the held one's as 1/k_d (category A's stiff point)
    # the decades of k_d were chosen with the paper's rotational coefficient (with 0.775 the PL gap
    # does not shrink from 1e4 to 1e5, then shrinks 9x to 1e6)
    paper = Conventions(rotational_coefficient="thin_airfoil")
    opts = ShootingOptions(n_wingbeats=20, n_average=5)
    held = Simulator(build_model(paper, prescribed=Prescription.held("theta")), opts).run(86.36, 21.03, 5e4, 21.0)
    free = Simulator(build_model(paper), opts)
    assert held.status == "ok"
    gaps = []
    for k_d in (1e4, 1e5, 1e6):
        r = free.run(86.36, 21.03, k_d, 21.0)
        assert r.status == "ok"
        gaps.append((abs(r.L - held.L), abs(r.PL - held.PL)))
    for (l1, p1), (l2, p2) in zip(gaps, gaps[1:]):
        # one decade stiffer, at least ~5x closer (1/k_d would be 10x)
        assert l2 < l1 / 5 and p2 < p1 / 4
    assert gaps[-1][0] < 2e-5 * held.L and gaps[-1][1] < 2e-5 * held.PL
    # k_d acts on nothing once theta is held
    assert Simulator(build_model(paper, prescribed=Prescription.held("theta")), opts).run(86.36, 21.03, 30.0, 21.0).L \
        == pytest.approx(held.L, rel=1e-9)
