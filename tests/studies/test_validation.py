"""studies.validation: our model configured like Ke et al. 2021 is their pitch equation, term by term,
and reproduces their peak pitch; the study's quick run writes what it documents."""
import math

import numpy as np
import pytest
from tests.studies import _ke2021_reference as ref
from tests.studies._columns import check_folder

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
    for name in ("fig_peer.png", "fig_scan.png", "fig_measured.png", "run.json"):
        assert (out / name).is_file()


def test_study_refuses_model_options(tmp_path):
    with pytest.raises(SystemExit) as err:
        validate.main(["--quick", "--out", str(tmp_path / "x"), "--set", "added_mass=flat_plate"])
    assert err.value.code == 2
    assert not (tmp_path / "x").exists()
