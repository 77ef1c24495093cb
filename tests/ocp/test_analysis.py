"""ocp.analysis: every way of measuring changes what it should and nothing else; bad values are refused."""
import math
from dataclasses import replace

import numpy as np
import pytest

from dynamics import Conventions, ModelSpec, build_model
from dynamics.conventions import READINGS as PHYSICS_READINGS
from ocp import ShootingOptions, Simulator
from ocp.analysis import READINGS, Analysis, reading, reading_name, with_analysis
from ocp.optimize.options import StiffnessOptions
from ocp.simulate.rk4 import SweepOptions
from ocp.verification import VerificationOptions

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
SHORT = ShootingOptions(n_wingbeats=6, n_average=2, rtol=1e-9, atol=1e-9)
FLIPS = {
    "lift_wings": dict(lift_wings=1),
    "power_loading": dict(power_loading="mean_of_ratios"),
    "amplitude_definition": dict(amplitude_definition="first_harmonic"),
    "fourier_basis": dict(fourier_basis="sin"),
    # read by the Fourier tables of the optimizer and the identification (tests/ocp/test_stiffness.py,
    # test_analysis_deviation_phase_reaches_table_iv); a transient reports no delta_theta
    "deviation_phase": dict(deviation_phase="per_harmonic"),
}


@pytest.fixture(scope="module")
def model():
    return build_model()


def _result(model, analysis):
    res = Simulator(model, replace(SHORT, analysis=analysis)).run(**R3)
    assert res.success, res.status
    return res


@pytest.fixture(scope="module")
def base_result(model):
    return _result(model, Analysis())


def test_every_field_is_covered():
    assert set(FLIPS) == set(Analysis.field_names())


@pytest.mark.parametrize("name", sorted(FLIPS))
def test_no_choice_changes_the_trajectory(name, model, base_result):
    res = _result(model, Analysis(**FLIPS[name]))
    assert np.array_equal(res.x, base_result.x)
    assert (res.mean_lift, res.mean_power) == (base_result.mean_lift, base_result.mean_power)


def test_lift_wings_scales_L(model, base_result):
    one = _result(model, Analysis(**FLIPS["lift_wings"]))
    assert base_result.L == pytest.approx(2 * one.L, rel=1e-15)


def test_power_loading_definition_changes_PL(model, base_result):
    res = _result(model, Analysis(**FLIPS["power_loading"]))
    assert base_result.PL == pytest.approx(base_result.mean_lift / base_result.mean_power, rel=1e-15)
    assert abs(res.PL - base_result.PL) > 1e-3 * abs(base_result.PL)


def test_amplitude_definition_changes_amplitudes(model, base_result):
    res = _result(model, Analysis(**FLIPS["amplitude_definition"]))
    for attr, name, i in (("stroke_amp", "phi", 0), ("rotation_amp", "psi", 2), ("deviation_amp", "theta", 1)):
        _, x = base_result.last_cycles(SHORT.n_average)
        assert getattr(base_result, attr) == pytest.approx(0.5 * (x[i].max() - x[i].min()), rel=1e-12)
        assert getattr(res, attr) == pytest.approx(res.fourier[name].amplitudes[0], rel=1e-15)
    assert abs(res.rotation_amp - base_result.rotation_amp) > 1e-4 * base_result.rotation_amp


def test_fourier_basis_shifts_phases_by_a_quarter_turn(model, base_result):
    res = _result(model, Analysis(**FLIPS["fourier_basis"]))
    for name in ("phi", "psi", "theta"):
        s, c = res.fourier[name], base_result.fourier[name]  # the default basis is cos
        np.testing.assert_allclose(c.amplitudes, s.amplitudes, rtol=1e-12)
        # A sin(x + g) = A cos(x + g - pi/2)
        np.testing.assert_allclose(np.cos(c.phases - (s.phases - math.pi / 2)), 1.0, atol=1e-12)
        assert np.abs(c.phases - s.phases).max() > 1.0


@pytest.mark.parametrize("name", sorted(Analysis.choices()))
def test_unknown_choice_value_raises_naming_the_field(name):
    with pytest.raises(ValueError, match=rf"Analysis\.{name}\b"):
        Analysis(**{name: "no-such-choice"})


def test_options_refuse_what_is_not_an_analysis():
    with pytest.raises(TypeError, match="ShootingOptions.analysis"):
        ShootingOptions(analysis="cos")
    # an as_dict round trip (run records) gives the same options
    o = ShootingOptions(n_wingbeats=17, analysis=Analysis(lift_wings=1))
    assert ShootingOptions(**o.as_dict()) == o
    o = StiffnessOptions(analysis=Analysis(fourier_basis="sin"))
    assert StiffnessOptions(analysis=o.as_dict()["analysis"]).analysis == o.analysis
    with pytest.raises(TypeError, match="StiffnessOptions.analysis"):
        StiffnessOptions(analysis="cos")


def test_readings_pair_the_physics_and_the_analysis():
    assert set(READINGS) == set(PHYSICS_READINGS)  # the two tables name the same readings
    assert reading("paper-implied") == (Conventions(), Analysis())
    # paper-pitch: the paper's rotational coefficient, the default analysis
    assert reading("paper-pitch") == (Conventions(rotational_coefficient="thin_airfoil"), Analysis())
    conv, an = reading("literal")
    assert conv == Conventions(drive_reference="f_squared", rotational_coefficient="thin_airfoil")
    assert an == Analysis(fourier_basis="sin")  # Table IV's basis as printed
    for name in READINGS:
        assert reading_name(*reading(name)) == name
    assert reading_name(Conventions(), Analysis(fourier_basis="sin")) == "custom"
    assert reading_name(Conventions(drive_reference="f_squared"), Analysis()) == "custom"
    assert reading_name(conv, Analysis()) == "custom"  # the literal physics with the cosine basis
    with pytest.raises(ValueError, match=r"'nope'.*paper-implied.*paper-pitch.*literal"):
        Analysis.reading("nope")


def test_the_analysis_is_no_part_of_the_model_spec():
    # what is measured does not change the model: its digest (the NLP and compile caches' key) stays
    assert "fourier_basis" not in ModelSpec().to_dict()["conventions"]
    assert ModelSpec(Conventions.reading("literal")).digest() != ModelSpec().digest()


def test_with_analysis_reaches_nested_options():
    an = Analysis(fourier_basis="sin", lift_wings=1)
    sweep = with_analysis(SweepOptions(), an)
    assert sweep.shooting.analysis == an
    stiff = with_analysis(StiffnessOptions(), an)
    assert stiff.analysis == an and stiff.verification.transient.analysis == an
    same = SweepOptions()
    assert with_analysis(same, Analysis()) is same  # nothing to change: the same object
    assert with_analysis(3.0, an) == 3.0
    with pytest.raises(TypeError):
        with_analysis(SweepOptions(), "cos")


def test_the_optimizer_transient_measures_what_the_optimizer_measures():
    an = Analysis(lift_wings=1)
    o = StiffnessOptions(analysis=an, verification=VerificationOptions(transient=ShootingOptions(n_wingbeats=10,
                                                                                               n_average=3)))
    assert o.verification.transient.analysis == an and o.verification.transient.n_wingbeats == 10
    with pytest.raises(ValueError, match="amplitude_bound"):
        StiffnessOptions(amplitude_bound=4.0)
