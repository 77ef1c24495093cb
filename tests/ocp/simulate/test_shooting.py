"""Shooting: energy balance over a periodic cycle, CVODES vs IDAS, symmetry, bad input, failures."""
import math

import numpy as np
import pytest
from scipy import integrate

from dynamics import build_model
from dynamics.morphology import G_ACCEL
from ocp import ShootingOptions, SimulationResult, Simulator, check_params, fit_fourier, simulate

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
TIGHT = ShootingOptions(n_wingbeats=40, n_average=1, rtol=1e-10, atol=1e-10)
# The paper-implied drive (2 pi times the literal one) gives R3 a 113 deg stroke instead of
# 25 deg, and the lift and deviation sharpen with it: sample checks need a denser grid there.
DENSE = ShootingOptions(**{**TIGHT.as_dict(), "samples_per_wingbeat": 400})
# ... and at k_r = 3 the transient from rest dies ~10x per 40 wingbeats instead of within 40
SYMMETRY = ShootingOptions(**{**TIGHT.as_dict(), "n_wingbeats": 240})


@pytest.fixture(scope="module")
def model():
    return build_model()


def _r3(model, options):
    sim = Simulator(model, options)
    res = sim.run(**R3)
    assert res.success, res.status
    return sim, res


@pytest.fixture(scope="module")
def r3_tight(model):
    return _r3(model, TIGHT)


@pytest.fixture(scope="module")
def r3_dense(model):
    return _r3(model, DENSE)


def _periodicity_residual(res):
    """max_i |x_i(end) - x_i(end - 1)| / max |x_i| over the last wingbeat."""
    spw = round(1 / (res.t[1] - res.t[0]))
    last = res.x[:, -spw - 1:]
    return float(np.max(np.abs(last[:, -1] - last[:, 0]) / np.abs(last).max(axis=1)))


def test_r3_last_wingbeat_is_periodic(r3_tight):
    _, res = r3_tight
    assert _periodicity_residual(res) < 1e-6


def test_input_power_balances_aerodynamic_power_over_a_periodic_cycle(r3_tight):
    """Springs and gravity are conservative and the kinetic energy returns: over one cycle
    mean input power = - mean aerodynamic power (both from the integrator's quadratures)."""
    sim, res = r3_tight
    assert res.mean_power > 0 and res.mean_aero_power < 0
    balance = (res.mean_power + res.mean_aero_power) / res.mean_power
    assert abs(balance) < 1e-7, balance
    # the exact identity behind it: the imbalance is the energy change over that wingbeat
    morph = sim.model.morphology
    E = sim.dense_outputs(res)["energy"]
    spw = TIGHT.samples_per_wingbeat
    dE = (E[-1] - E[-spw - 1]) * morph.torque_scale * morph.f  # J per wingbeat -> W
    assert res.mean_power + res.mean_aero_power == pytest.approx(dE, abs=1e-8 * res.mean_power)


def test_quadrature_means_agree_with_dense_output_quadrature(r3_dense):
    sim, res = r3_dense
    out = sim.dense_outputs(res)
    spw = DENSE.samples_per_wingbeat
    t = res.t[-spw - 1:]
    for name, mean in (("lift", res.mean_lift), ("power", res.mean_power), ("aero_power", res.mean_aero_power)):
        simpson = integrate.simpson(out[name][-spw - 1:], x=t)
        # the sharp lift peaks at reversal converge erratically under Simpson's rule (measured
        # for R3, paper-implied drive: 2e-3 at 100 samples per wingbeat, 3e-4 at 400, 4e-6 at
        # 3200; literal drive: 7e-5 at 100), while the integrator's quadrature holds to 1e-9
        assert simpson == pytest.approx(mean, rel=1e-3), name
    weight = sim.model.morphology.m_body * G_ACCEL
    assert res.L == pytest.approx(2 * res.mean_lift / weight, rel=1e-15)
    assert res.PL == pytest.approx(res.mean_lift / res.mean_power, rel=1e-15)


def test_cvodes_and_idas_agree_on_r3(model):
    cv = Simulator(model, ShootingOptions(integrator="cvodes")).run(**R3)
    ida = Simulator(model, ShootingOptions(integrator="idas")).run(**R3)
    assert cv.success and ida.success, (cv.status, ida.status)
    for attr in ("L", "PL", "stroke_amp", "rotation_amp", "deviation_amp", "deviation_min", "deviation_max"):
        a, b = getattr(cv, attr), getattr(ida, attr)
        assert a == pytest.approx(b, rel=1e-5), attr
    np.testing.assert_allclose(cv.x, ida.x, rtol=0, atol=1e-5 * np.abs(cv.x).max())


@pytest.mark.parametrize("k_r", [3.0, 8.0])
def test_mirror_symmetric_drive_gives_half_period_antisymmetric_stroke(model, k_r):
    """The drive C_in sin(2 pi t) changes sign over half a wingbeat and the system is symmetric
    under the mirror X -> -X (phi, psi -> -phi, -psi; theta kept). Once the transient has died,
    phi(t + 1/2) = -phi(t), psi(t + 1/2) = -psi(t), theta(t + 1/2) = theta(t)."""
    sim = Simulator(model, SYMMETRY)
    res = sim.run(R3["k_s"], k_r, 50000.0, R3["C_in"])  # category A: deviation locked
    assert res.success, res.status
    half = SYMMETRY.samples_per_wingbeat // 2

    def asym(x):
        a, b = x[:, :half + 1], x[:, half:2 * half + 1]
        amp = np.abs(x).max(axis=1)
        return (np.abs(a[0] + b[0]).max() / amp[0], np.abs(a[2] + b[2]).max() / amp[2],
                np.abs(a[1] - b[1]).max() / amp[1])

    phi_err, psi_err, theta_err = asym(res.last_cycles(1)[1])
    assert phi_err < 1e-6 and psi_err < 1e-6 and theta_err < 1e-3, (phi_err, psi_err, theta_err)
    # ... and it really is the transient that had to die: the first wingbeat is not symmetric
    first_phi_err, _, _ = asym(res.x[:, :2 * half + 1])
    assert first_phi_err > 1e-2


@pytest.mark.parametrize("args, name", [
    (dict(k_s=-1.0), "k_s"),
    (dict(k_r=float("nan")), "k_r"),
    (dict(k_d=float("inf")), "k_d"),
    (dict(C_in=-21.0), "C_in"),
    (dict(C_in=float("-inf")), "C_in"),
    (dict(k_s="stiff"), "k_s"),
])
def test_bad_coefficients_raise_naming_the_argument(model, args, name):
    p = {**R3, **args}
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        check_params(**p)
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        simulate(**p, model=model, n_wingbeats=1, n_average=1)
    with pytest.raises(ValueError, match=rf"^{name}\b"):
        Simulator(model, ShootingOptions(n_wingbeats=1, n_average=1)).run(**p)


@pytest.mark.parametrize("options, name", [
    (dict(integrator="rk4"), "integrator"),
    (dict(n_wingbeats=0), "n_wingbeats"),
    (dict(n_wingbeats=-3), "n_wingbeats"),
    (dict(n_wingbeats=2.5), "n_wingbeats"),
    (dict(n_wingbeats=5, n_average=6), "n_average"),
    (dict(n_average=0), "n_average"),
    (dict(samples_per_wingbeat=0), "samples_per_wingbeat"),
    (dict(rtol=-1e-8), "rtol"),
    (dict(atol=float("nan")), "atol"),
    (dict(max_num_steps=0), "max_num_steps"),
])
def test_bad_options_raise_naming_the_argument(model, options, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        ShootingOptions(**options)
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        simulate(**R3, model=model, **options)


def test_bad_initial_state_and_unknown_option_raise(model):
    sim = Simulator(model, ShootingOptions(n_wingbeats=1, n_average=1))
    with pytest.raises(ValueError, match="x0"):
        sim.run(**R3, x0=[0, 0, 0, float("nan"), 0, 0])
    with pytest.raises(ValueError, match="x0"):
        sim.run(**R3, x0=[0, 0, 0])
    with pytest.raises(TypeError, match="n_beats"):
        simulate(**R3, model=model, n_beats=3)


@pytest.mark.parametrize("integrator", ["cvodes", "idas"])
def test_integration_failure_is_reported_not_raised(model, integrator):
    res = simulate(**R3, model=model, integrator=integrator, n_wingbeats=2, n_average=1, max_num_steps=1)
    assert isinstance(res, SimulationResult)
    assert res.status.startswith("failed: ") and not res.success
    assert "TOO_MUCH_WORK" in res.status
    assert math.isnan(res.L) and math.isnan(res.PL)
    assert res.params == R3


def test_simulator_is_reusable_across_coefficients(model):
    opts = ShootingOptions(n_wingbeats=4, n_average=2)
    sim = Simulator(model, opts)
    a1 = sim.run(**R3)
    b = sim.run(**{**R3, "k_r": 3.0})
    a2 = sim.run(**R3)
    fresh = simulate(**R3, model=model, options=opts)
    assert a1.L == a2.L == fresh.L
    assert b.L != a1.L


def test_grid_initial_state_and_amplitudes(model):
    opts = ShootingOptions(n_wingbeats=6, n_average=2, samples_per_wingbeat=40)
    x0 = np.array([0.1, 0.0, -0.2, 0.0, 0.0, 0.0])
    res = Simulator(model, opts).run(**R3, x0=x0)
    assert res.success
    np.testing.assert_allclose(res.t, np.linspace(0, 6, 241), atol=1e-15)
    np.testing.assert_array_equal(res.x[:, 0], x0)
    _, x = res.last_cycles(2)
    assert x.shape[1] == 81
    assert res.stroke_amp == pytest.approx(0.5 * (x[0].max() - x[0].min()), rel=1e-12)
    assert res.deviation_min == pytest.approx(x[1].min()) and res.deviation_max == pytest.approx(x[1].max())
    s = res.summary()
    assert s["stroke_amp_deg"] == pytest.approx(math.degrees(res.stroke_amp)) and s["status"] == "ok"


def test_fourier_fits_describe_the_periodic_motion(r3_dense):
    """The result's fits are least-squares fits of the last wingbeat (ShootingOptions.n_harmonics),
    and more harmonics converge to the motion. The deviation needs more than the default 5: its
    natural frequency, sqrt(k_d)/(2 pi) = 5.98 per wingbeat for R3, rings at the 6th harmonic.
    Under the paper-implied drive its 4.2 deg deviation (0.4 deg under the literal one) keeps
    7.5e-4 of its peak beyond 20 harmonics, so the fits go to 40 on 400 samples a wingbeat."""
    _, res = r3_dense
    t, x = res.last_cycles(1)
    t, x = t[:-1], x[:, :-1]  # whole wingbeat, end point excluded (as the result's fits)
    for name, i in (("phi", 0), ("psi", 2), ("theta", 1)):
        fit = res.fourier[name]
        ref = fit_fourier(t, x[i], DENSE.n_harmonics, "sin")
        np.testing.assert_allclose(fit.amplitudes, ref.amplitudes, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(fit(t), x[i], atol=4 * fit.residual_rms + 1e-15)
        rms = [fit_fourier(t, x[i], n).residual_rms for n in (1, 5, 10, 20, 40)]
        assert np.all(np.diff(rms) < 0), (name, rms)
        assert rms[-1] < 1e-4 * np.abs(x[i]).max(), (name, rms)
    assert res.fourier["phi"].residual_rms < 0.01 * res.stroke_amp


# --- the model's range --------------------------------------------------------------------
QUICK = dict(n_wingbeats=6, n_average=2, samples_per_wingbeat=50)


@pytest.mark.parametrize("reading", ["paper-implied", "literal"])
def test_a_spinning_wing_is_a_failed_case_never_ok(reading):
    from dynamics import Conventions
    res = simulate(33.92, 8.0, 1410.0, 1e6, model=build_model(Conventions.reading(reading)), **QUICK)
    assert not res.success
    assert res.status.startswith("failed: left the model's range: stroke ") and res.status.endswith(" deg")
    assert abs(float(res.status.split()[-2])) > 180
    assert "MOTION_RANGE" in res.message
    assert math.isnan(res.L) and math.isnan(res.PL)  # no means of a motion the model does not describe


@pytest.mark.parametrize("reading", ["paper-implied", "literal"])
def test_r3_stays_inside_the_range_under_both_readings(reading):
    from dynamics import Conventions
    res = Simulator(build_model(Conventions.reading(reading))).run(33.92, 8.0, 1410.0, 21.0)
    assert res.status == "ok", res.message
    assert math.isfinite(res.L) and math.degrees(res.stroke_amp) < 180


def test_outside_range_names_the_angle_and_its_extreme():
    from ocp.simulate.shooting import MOTION_RANGE, outside_range
    assert set(MOTION_RANGE) == {"stroke", "deviation", "rotation"}
    t = np.linspace(0, 2, 5)
    x = np.zeros((6, 5))
    assert outside_range(t, x) is None
    x[1, 3] = -math.radians(95)
    assert outside_range(t, x)[0] == "deviation -95 deg"
    assert outside_range(t, x, start=4) is None  # only the samples from ``start`` are held to the range
    x[0, 0] = math.radians(462)
    assert outside_range(t, x)[0] == "stroke 462 deg"
    x[4, 2] = math.inf
    assert outside_range(t, x, start=4)[0] == "non-finite state"  # every sample must be finite


def test_motion_outcome_fails_a_motion_outside_the_range_before_reading_its_numbers():
    from ocp.simulate.shooting import motion_outcome, range_reason
    from ocp.status import Outcome, Status
    left = range_reason("stroke", math.radians(200.4), "at wingbeat 3.5")
    assert left == ("stroke 200 deg", "stroke reaches 200.4 deg at wingbeat 3.5, beyond +-180 deg "
                    "(ocp.simulate.shooting.MOTION_RANGE): the Euler angles no longer describe a flapping wing")
    nan = {"L": math.nan}
    assert str(motion_outcome(left, nan, "no input power")) == "failed: left the model's range: stroke 200 deg"
    assert str(motion_outcome(left, nan, what="the orbit left the model's range")) == \
        "failed: the orbit left the model's range: stroke 200 deg"
    assert motion_outcome(None, {"L": 1.0, "x": np.ones(3)}) == Outcome(Status.OK)
    assert str(motion_outcome(None, {"L": 1.0, "PL": math.nan}, "no input power")) == \
        "failed: PL is not finite (no input power)"


def test_a_case_outside_the_range_is_a_failed_sweep_row():
    from ocp.parallel.sweep import case_row
    from ocp.simulate.rk4 import SweepOptions, SweepSimulator
    from studies.regions import classify_regions
    sim = SweepSimulator(options=SweepOptions(scheme="cvodes", shooting=ShootingOptions(**QUICK)))
    row = case_row(sim, (8.0, 1410.0, 33.92, 1e6))
    assert row["status"].startswith("failed: left the model's range") and math.isnan(row["L"])
    assert classify_regions([row]) == [""]


# --- "ok" means every reported number is finite ------------------------------------------
def test_an_undriven_wing_is_not_ok_its_power_loading_is_undefined(model):
    """C_in = 0 is a valid wing (undriven): its transient is returned, but PL = lift / 0 is no
    number, so the result is not "ok" (it was, with PL = nan)."""
    res = Simulator(model, ShootingOptions(**QUICK)).run(**{**R3, "C_in": 0.0})
    assert res.status == "failed: PL is not finite (no input power at C_in = 0)"
    assert not res.success and res.in_range  # the motion itself is fine: at rest
    assert res.mean_power == 0.0 and math.isnan(res.PL)
    assert abs(math.degrees(res.stroke_amp)) < 1e-6


def test_ok_needs_every_reported_number_finite(model, monkeypatch):
    sim = Simulator(model, ShootingOptions(**QUICK))
    good = sim.run(**R3)
    assert good.status == "ok" and good.in_range
    analyse = Simulator._analyse

    def nan_rotation(self, res, p, quad):
        analyse(self, res, p, quad)
        res.rotation_amp = math.nan

    monkeypatch.setattr(Simulator, "_analyse", nan_rotation)
    res = sim.run(**R3)
    assert res.status == "failed: rotation_amp is not finite" and res.in_range
    assert res.L == good.L  # the other numbers are there, but not to be used


def test_a_motion_outside_the_range_is_not_in_range():
    res = simulate(33.92, 8.0, 1410.0, 1e6, **QUICK)
    assert not res.in_range and not res.success
