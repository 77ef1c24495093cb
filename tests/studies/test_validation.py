"""studies.validation: our model configured like Ke et al. 2021 is their pitch equation, term by term,
and reproduces their peak pitch; the study's quick run writes what it documents."""
import math

import numpy as np
import pytest
from tests.studies import _ke2021_reference as ref
from tests.studies._columns import check_folder

from dynamics import Conventions, build_model
from dynamics.aerodynamics import _damping_chord_moment
from studies import validate
from studies import validation as v
from studies import validation_data as vd

STATES = [(0.1, 0.5, 3.0), (0.3, -0.9, -5.0), (0.55, 0.2, 10.0), (0.8, 1.0, 0.0), (0.95, -0.3, 7.0)]
"""(t [wingbeats], psi [rad], dpsi [rad per wingbeat]) at which the pitch equations are compared."""


def _ours(model, k_h, t_hat, psi, dpsi_hat):
    x = model.prescription.state(t_hat)
    x[2], x[5] = psi, dpsi_hat
    k_r = k_h / model.morphology.torque_scale
    return float(np.array(model.rhs(x, t_hat, [0, k_r, 0, 0])).ravel()[5]) * model.morphology.f ** 2  # rad/s^2


def test_peer_configuration_is_their_pitch_equation_term_by_term():
    """Same psi'' as their ODE as written (tests/studies/_ke2021_reference.py) at any state, once their
    damping coefficient is the exact chord integral of their off-chord axis instead of (y1^4 + y0^4)/4:
    every other term (translational moment with their centre of pressure, rotational moment at their
    Y_cp, added mass, inertia, hinge) is theirs. The time scale differs by their rounded omega (3e-5)."""
    model = v.measured_pitch_model(v.peer_conventions(), v.PEER_INSECT)
    morph = model.morphology
    p = ref.parameters()
    exact = 0.5 * morph.rho_air * _damping_chord_moment(morph, 0, 4) / 4  # N m s^2, our C_rd-free damping
    p_exact = dict(p, M_xrdcoeff=exact * 1e12)  # mg mm^2
    k_h = vd.hinge_stiffness()
    w = p["omega"]
    for t_hat, psi, dpsi in STATES:
        t = 2 * math.pi * t_hat / w
        theirs = ref.pitch_moments(t, psi, dpsi * morph.f, p_exact)["ddpsi"]
        assert _ours(model, k_h, t_hat, psi, dpsi) == pytest.approx(theirs, rel=2e-4, abs=1e-4 * 3e7)
    # and their own damping coefficient is 6 % above the exact one (their axis is off the chord)
    assert p["M_xrdcoeff"] * 1e-12 / exact == pytest.approx(0.14016 / 0.1322, rel=2e-2)


def test_peer_peak_pitch_is_reproduced_within_two_degrees():
    rows = v.peer_reproduction(quick=True)
    assert rows[0]["reference"] == pytest.approx(70.67, abs=0.01)
    for r in rows:
        assert str(r["outcome"]) == "ok" and r["within_tolerance"], r
    assert len([r for r in rows if r["quantity"].startswith("Fig. 6a")]) >= 3


def test_measured_timing_matches_the_series():
    m = v.measured_timing()
    assert m["A_psi1_deg"] == pytest.approx(math.hypot(1.8536, 59.6529), rel=1e-9)
    assert abs(m["mean_lead_deg"]) < 5


@pytest.mark.slow
def test_quick_study_writes_what_it_documents(tmp_path):
    out = tmp_path / "validate"
    assert validate.main(["--quick", "--out", str(out)]) == 0
    check_folder(tmp_path, "validate")
    text = (out / "validation.md").read_text()
    assert "## 1. The peer reproduced" in text and "## 4. R3" in text
    assert "## 2b. Against the measured fruit fly, measured deviation prescribed" in text
    assert text.count("Ranked by it (leading-edge axis, smallest first)") == 2
    # the quick run compares the default's form too, so the report says how it does
    assert "The current default" in text and "not among the forms compared" not in text
    import pandas as pd

    df = pd.read_csv(out / "validation.csv")
    for table in ("measurement", "measurement_deviation"):
        ok = df[(df.table == table) & (df.status == "ok")]
        assert len(ok) >= 1, table
        assert ok[["timing_rms_error_deg", "added_mass_lift_fraction", "added_mass_power_W"]].notna().all().all()
        assert (ok[ok.added_mass == "none"].added_mass_lift_fraction == 0).all()
    for name in ("fig_peer.png", "fig_scan.png", "fig_measured.png", "run.json"):
        assert (out / name).is_file()


def test_timing_rms_error_is_the_rms_of_the_three_errors():
    meas = {"dorsal_lead_deg": 1.0, "ventral_lead_deg": -3.0, "delta_psi_deg": -84.0}
    pred = {"dorsal_lead_deg": 4.0, "ventral_lead_deg": 1.0, "delta_psi_deg": -96.0}  # errors 3, 4, -12
    assert v.timing_rms_error(pred, meas) == pytest.approx(math.sqrt((9 + 16 + 144) / 3), rel=1e-15)
    # the phase error is wrapped: -84 - 266 = -350 is 10 deg
    wrapped = dict(pred, delta_psi_deg=-84.0 + 350.0)
    assert v.timing_rms_error(wrapped, meas) == pytest.approx(math.sqrt((9 + 16 + 100) / 3), rel=1e-12)
    assert v.timing_rms_error(meas, meas) == 0.0


def _prescribed_wingbeat(added_mass, n=400):
    """Every angle of the measured wingbeat prescribed (stroke, pitch, deviation) on the leading-edge
    wing: the model and a periodic 'orbit' (its states on a uniform grid of one wingbeat)."""
    from types import SimpleNamespace

    pres = vd.measured_prescription(deviation=True)
    model = build_model(Conventions(added_mass=added_mass), v.leading_edge_wing(), prescribed=pres)
    t = np.linspace(0.0, 1.0, n + 1)
    x = np.column_stack([pres.state(float(tk)) for tk in t])
    return model, SimpleNamespace(t=t, x=x, params=dict(k_s=0.0, k_r=0.0, k_d=0.0, C_in=0.0))


def test_added_mass_share_vanishes_for_kirchhoff_and_not_for_the_strip_forms():
    """Over a periodic wingbeat Kirchhoff's load (the rate of the air's impulse; its power minus the rate of
    the air's kinetic energy) has zero mean lift and power; without the Munk terms the power still
    has zero mean (they are gyroscopic) but the lift does not; Ke et al.'s form has a mean power too."""
    shares = {am: v.added_mass_share(*_prescribed_wingbeat(am)) for am in
              ("none", "flat_plate", "flat_plate_no_munk", "flat_plate_axis_acceleration")}
    model, orbit = _prescribed_wingbeat("none")
    i_power = model.outputs.name_out().index("aero_power")
    aero = np.array(model.outputs.map(orbit.t.size - 1)(orbit.x[:, :-1], orbit.t[:-1], [0] * 4)[i_power]).ravel()
    scale = np.abs(aero).mean()  # W, the circulatory air's power
    assert shares["none"] == {"added_mass_lift_fraction": 0.0, "added_mass_power_W": 0.0}
    assert abs(shares["flat_plate"]["added_mass_lift_fraction"]) < 1e-9
    assert abs(shares["flat_plate"]["added_mass_power_W"]) < 1e-9 * scale
    assert abs(shares["flat_plate_no_munk"]["added_mass_power_W"]) < 1e-9 * scale
    assert abs(shares["flat_plate_no_munk"]["added_mass_lift_fraction"]) > 0.01
    assert abs(shares["flat_plate_axis_acceleration"]["added_mass_lift_fraction"]) > 0.01
    assert abs(shares["flat_plate_axis_acceleration"]["added_mass_power_W"]) > 1e-3 * scale


def test_study_refuses_model_options(tmp_path):
    with pytest.raises(SystemExit) as err:
        validate.main(["--quick", "--out", str(tmp_path / "x"), "--set", "added_mass=flat_plate"])
    assert err.value.code == 2
    assert not (tmp_path / "x").exists()


def test_the_default_rotational_coefficient_is_the_peers_shipped_constant():
    """dynamics' default (a literal, dynamics reads no studies data) is Ke et al.'s C_R / 2 as shipped."""
    from dynamics import Conventions
    from dynamics.conventions import KE2021_ROTATIONAL_COEFFICIENT

    assert Conventions().rotational_coefficient == KE2021_ROTATIONAL_COEFFICIENT == v.peer_rotational_coefficient()
