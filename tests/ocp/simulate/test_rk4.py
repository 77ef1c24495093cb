"""ocp.simulate.rk4: the fixed-step RK4 scheme against CVODES, compiled and in the VM."""
import numpy as np
import pytest

from dynamics import Conventions, build_model
from ocp import ShootingOptions, Simulator
from ocp.simulate.rk4 import SweepOptions, SweepSimulator

SHORT = ShootingOptions(n_wingbeats=4, n_average=2, samples_per_wingbeat=100)
FAST = SweepOptions(shooting=SHORT)


@pytest.fixture(scope="module")
def literal_model():
    return build_model(Conventions.reading("literal"))


def _rk4_against_cvodes(model, k_r, k_d, steps_per_sample=1):
    ref = Simulator(model, ShootingOptions(**{**SHORT.as_dict(), "rtol": 1e-10, "atol": 1e-10}))
    rk4 = SweepSimulator(model, SweepOptions(shooting=SHORT, steps_per_sample=steps_per_sample))
    return rk4.run(33.92, k_r, k_d, 21), ref.run(33.92, k_r, k_d, 21)


def test_rk4_matches_cvodes_at_tight_tolerance(literal_model):
    """Fixed-step RK4 (1 step per sample) against CVODES at rtol = atol = 1e-10.

    The 1e-3 tolerances were set under the literal drive (tau_0 = C_in I_xx f^2), where these
    cases stroke 20-30 deg; the paper-implied drive is the next test.
    """
    for k_r, k_d in ((2, 70), (8, 1410), (20, 2010)):
        a, b = _rk4_against_cvodes(literal_model, k_r, k_d)
        assert a.success and b.success
        assert a.L == pytest.approx(b.L, rel=1e-3)
        assert a.PL == pytest.approx(b.PL, rel=1e-3)
        assert np.max(np.abs(a.x[:3] - b.x[:3])) < 1e-3  # rad
        # and it converges: halving the step cuts the error (measured ~4x, not RK4's 16x:
        # the smoothed |.| and sign of the aerodynamics are kinks on the step's scale)
        fine, _ = _rk4_against_cvodes(literal_model, k_r, k_d, steps_per_sample=2)
        e1, e2 = np.max(np.abs(a.x[:3] - b.x[:3])), np.max(np.abs(fine.x[:3] - b.x[:3]))
        assert e2 < e1 / 2


def test_rk4_converges_to_cvodes_under_the_paper_implied_drive():
    """The default drive, 2 pi stronger, strokes the same cases 109-247 deg (over the top at
    k_r = 2, k_d = 70, where L is near 0): there RK4 at 1 step per sample is off CVODES by up to
    5e-2 rad, so only what holds for any drive is asserted: halving the step cuts the error."""
    # the cases were chosen with the paper's rotational coefficient (the paper-implied drive with it)
    model = build_model(Conventions.reading("paper-pitch"))
    # (2, 70) spins over the top: both schemes must call it a motion out of the model's range
    for r in _rk4_against_cvodes(model, 2, 70):
        assert r.status.startswith("failed: left the model's range"), r.status
    for k_r, k_d in ((8, 1410), (20, 2010)):
        a, b = _rk4_against_cvodes(model, k_r, k_d)
        fine, _ = _rk4_against_cvodes(model, k_r, k_d, steps_per_sample=2)
        assert a.success and b.success and fine.success
        e1, e2 = np.max(np.abs(a.x[:3] - b.x[:3])), np.max(np.abs(fine.x[:3] - b.x[:3]))
        assert e2 < e1 / 2, (k_r, k_d, e1, e2)


def test_compiled_and_virtual_machine_agree():
    vm = SweepSimulator(options=SweepOptions(shooting=SHORT, compile="never"))
    cc = SweepSimulator(options=FAST)
    assert not vm.compiled
    a, b = vm.run(33.92, 8, 1410, 21), cc.run(33.92, 8, 1410, 21)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-12)
    assert a.L == pytest.approx(b.L, rel=1e-9)


def test_cvodes_adams_matches_bdf():
    base = ShootingOptions(**{**SHORT.as_dict(), "rtol": 1e-8, "atol": 1e-8})
    bdf = SweepSimulator(options=SweepOptions(scheme="cvodes", shooting=base)).run(33.92, 8, 1410, 21)
    adams = SweepSimulator(options=SweepOptions(scheme="cvodes", linear_multistep_method="adams",
                                                nonlinear_solver_iteration="functional",
                                                shooting=base)).run(33.92, 8, 1410, 21)
    assert bdf.success and adams.success
    assert adams.L == pytest.approx(bdf.L, rel=1e-5)
    assert adams.PL == pytest.approx(bdf.PL, rel=1e-5)


BATCH_CASES = [(33.92, 8, 1410, 21), (33.92, 2, 70, 21), (33.92, 20, 2010, 21), (33.92, 8, 1410, 0),
               (50.0, 14, 210, 17), (33.92, 8, 1410, 1e6), (33.92, 4, 1800, 27)]
"""An ok case, one over the top (out of range), an undriven one, one driven to non-finite
numbers, and others: 7 cases, so batches of 3 end padded."""
NUMBERS = ("L", "PL", "mean_lift", "mean_power", "mean_aero_power", "stroke_amp", "rotation_amp",
           "deviation_amp", "deviation_min", "deviation_max")


def test_run_many_equals_run_case_by_case_to_the_bit():
    sim = SweepSimulator(options=FAST)
    assert sim.batched
    many = sim.run_many(BATCH_CASES, batch=3)
    assert len(many) == len(BATCH_CASES)
    statuses = set()
    for case, a in zip(BATCH_CASES, many):
        b = sim.run(*case)
        assert a.params == b.params
        assert a.status == b.status, case
        assert a.in_range == b.in_range, case
        statuses.add(a.status.split(":")[0] + (":range" if "range" in a.status else ""))
        for name in NUMBERS:
            x, y = getattr(a, name), getattr(b, name)
            assert x == y or (np.isnan(x) and np.isnan(y)), (case, name, x, y)
    # the list covers what it claims: ok, out of range and other failures
    assert {"ok", "failed:range", "failed"} <= statuses, statuses


def test_run_many_without_batching_is_run():
    from dataclasses import replace
    from ocp.analysis import Analysis
    sim = SweepSimulator(options=replace(FAST, shooting=replace(SHORT, analysis=Analysis(
        amplitude_definition="first_harmonic"))))
    assert not sim.batched  # a Fourier amplitude needs the trajectory: case by case
    a, = sim.run_many(BATCH_CASES[:1])
    b = sim.run(*BATCH_CASES[0])
    assert a.stroke_amp == b.stroke_amp and a.x.shape == b.x.shape


def test_run_many_leaves_a_case_it_cannot_read_to_its_caller_when_told(monkeypatch):
    """rerun=False: a transient that blows up comes back failed with UNREAD, not rerun case by
    case (its caller reruns every failed case by CVODES); by default run's status is the answer."""
    from ocp.simulate.rk4 import UNREAD
    sim = SweepSimulator(options=FAST)
    blown, ok = (33.92, 8, 1410, 1e6), BATCH_CASES[0]
    reference = sim.run(*blown)
    assert reference.status == "failed: left the model's range: non-finite state"
    runs = []
    real_run = sim.run
    monkeypatch.setattr(sim, "run", lambda *p: runs.append(p) or real_run(*p))
    a, b = sim.run_many([blown, ok], rerun=False)
    assert runs == [] and a.status == UNREAD and not a.success and not a.in_range
    assert b.status == "ok" and b.L == real_run(*ok).L
    runs.clear()
    c, = sim.run_many([blown])
    assert len(runs) == 1 and c.status == reference.status


def test_run_many_refuses_bad_input_before_integrating():
    sim = SweepSimulator(options=FAST)
    with pytest.raises(ValueError, match="k_r"):
        sim.run_many([(33.92, -1, 1410, 21)])
    with pytest.raises(ValueError, match="batch"):
        sim.run_many(BATCH_CASES[:1], batch=0)


def test_a_transient_records_the_scheme_that_integrated_it():
    from dynamics import build_model
    from ocp.simulate.rk4 import SweepOptions, SweepSimulator
    from ocp.simulate.shooting import ShootingOptions
    sh = ShootingOptions(n_wingbeats=2, n_average=1, samples_per_wingbeat=20)
    model = build_model()
    p = dict(k_s=33.92, k_r=6.0, k_d=1000.0, C_in=21.0)
    assert SweepSimulator(model, SweepOptions(scheme="rk4", shooting=sh)).run(**p).integrator == "rk4"
    assert SweepSimulator(model, SweepOptions(scheme="cvodes", shooting=sh)).run(**p).integrator == "cvodes"
