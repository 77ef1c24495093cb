"""Every open choice of MODEL.md changes something, and bad values are refused by name."""
import math

import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.conventions import KE2021_ROTATIONAL_COEFFICIENT, THIN_AIRFOIL

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
P_R3 = list(R3.values())

# states where every term is active: translation and pitch, leading and trailing edge first,
# theta != 0 (non-orthogonal Euler axes), plus one near rest (where the smoothing acts)
_rng = np.random.default_rng(7)
STATES = [np.r_[_rng.uniform(-0.8, 0.8, 3), _rng.uniform(-8, 8, 3)] for _ in range(6)] + [np.full(6, 1e-3)]

# base -> flipped conventions (the base is the default unless the choice needs another to act)
BLADE = Conventions(span_integration="blade_element", n_blade_elements=6)
RHS_FLIPS = {
    "drive_reference": (Conventions(), dict(drive_reference="f_squared")),
    "euler_sequence": (Conventions(), dict(euler_sequence="zyx")),
    "chord_side": (Conventions(), dict(chord_side=1)),
    "aoa_range": (Conventions(), dict(aoa_range="folded")),
    "rotational_force_point": (Conventions(), dict(rotational_force_point="mid_chord")),
    "joint_torques": (Conventions(), dict(joint_torques="vector_sum")),
    "span_integration": (Conventions(), dict(span_integration="blade_element", n_blade_elements=6)),
    "n_blade_elements": (BLADE, dict(n_blade_elements=12)),
    # without added mass: the smoothing shows in the aerodynamic moment near rest (0.18 of it here; the
    # rhs itself changes ~5e-8 on any base), where added mass's reaction to the springs' acceleration swamps it
    "smoothing": (Conventions(added_mass="none"), dict(smoothing=0.0)),
    "include_aerodynamics": (Conventions(), dict(include_aerodynamics=False)),
    "include_gravity": (Conventions(), dict(include_gravity=False)),
    "added_mass": (Conventions(), dict(added_mass="flat_plate")),
    "rotational_coefficient": (Conventions(), dict(rotational_coefficient=THIN_AIRFOIL)),  # 0.775 -> the paper's
}
EXTRA_FLIPS = {"added_mass": (Conventions(added_mass="flat_plate"), dict(added_mass="flat_plate_no_munk"))}
"""Further values of a choice that change the rhs from another base (Kirchhoff's added mass -> no Munk)."""
def test_every_field_is_covered():
    # every field is physics: it changes the rhs (how the numbers are read off is ocp.analysis.Analysis,
    # tested in tests/ocp/test_analysis.py)
    assert set(RHS_FLIPS) == set(Conventions.field_names())


def _rhs_table(conv):
    """rhs and the aerodynamic moment at every state, each row scaled by its own size."""
    model = build_model(conv)
    rows = []
    for x in STATES:
        xdot = np.array(model.rhs(x, 0.3, P_R3)).ravel()
        M = np.array(model.outputs(x, 0.3, P_R3)[6]).ravel()
        rows.append(np.r_[xdot / np.linalg.norm(xdot), M / max(np.linalg.norm(M), 1e-300)])
    return np.array(rows)


@pytest.mark.parametrize("name, flips", [(n, RHS_FLIPS) for n in sorted(RHS_FLIPS)]
                         + [(n, EXTRA_FLIPS) for n in sorted(EXTRA_FLIPS)])
def test_choice_changes_the_rhs(name, flips):
    base, change = flips[name]
    a, b = _rhs_table(base), _rhs_table(base.with_(**change))
    rel = np.abs(a - b).max()
    assert rel > 1e-5, f"{name}: rhs unchanged (max relative difference {rel:.1e})"


@pytest.mark.parametrize("name", sorted(Conventions.choices()))
def test_unknown_choice_value_raises_naming_the_field(name):
    with pytest.raises(ValueError, match=rf"Conventions\.{name}\b"):
        Conventions(**{name: "no-such-choice"})


@pytest.mark.parametrize("changes, name", [
    (dict(n_blade_elements=0), "n_blade_elements"),
    (dict(n_blade_elements=2.5), "n_blade_elements"),
    (dict(smoothing=-1e-3), "smoothing"),
    (dict(smoothing=float("nan")), "smoothing"),
    (dict(smoothing=1e6), "smoothing"),  # far beyond its meaning: accepted before, rows of L = 0.001
    (dict(n_blade_elements=1_000_000_000), "n_blade_elements"),  # a MemoryError before
    (dict(rotational_coefficient="fitted"), "rotational_coefficient"),
    (dict(rotational_coefficient=0.0), "rotational_coefficient"),
    (dict(rotational_coefficient=float("inf")), "rotational_coefficient"),
    (dict(rotational_coefficient=float("nan")), "rotational_coefficient"),
    (dict(rotational_coefficient=True), "rotational_coefficient"),
    (dict(rotational_coefficient=None), "rotational_coefficient"),
])
def test_bad_numeric_option_raises_naming_the_field(changes, name):
    with pytest.raises(ValueError, match=rf"Conventions\.{name}\b"):
        Conventions(**changes)


def test_the_bounds_themselves_are_accepted():
    from dynamics.conventions import MAX_BLADE_ELEMENTS, MAX_SMOOTHING
    conv = Conventions(smoothing=MAX_SMOOTHING, n_blade_elements=MAX_BLADE_ELEMENTS)
    assert (conv.smoothing, conv.n_blade_elements) == (MAX_SMOOTHING, MAX_BLADE_ELEMENTS)


def test_unknown_field_name_is_refused():
    with pytest.raises(TypeError):
        Conventions().with_(no_such_choice=1)


def test_defaults_are_allowed_choices_and_recorded():
    conv = Conventions()
    d = conv.as_dict()
    for name, allowed in Conventions.choices().items():
        assert d[name] == getattr(conv, name) and d[name] in allowed


# --- drive_reference and the named readings ------------------------------------------------
def test_drive_reference_is_validated():
    for value in ("f_omega", "f_squared"):
        assert Conventions(drive_reference=value).drive_reference == value
    for bad in ("f_cubed", "omega", "F_OMEGA", None):
        with pytest.raises(ValueError, match=r"Conventions\.drive_reference\b.*f_omega.*f_squared"):
            Conventions(drive_reference=bad)
    with pytest.raises(ValueError, match=r"Conventions\.drive_reference\b"):
        Conventions().with_(drive_reference="f^2")


def test_drive_factor_is_2pi_or_1():
    assert Conventions().drive_factor == 2 * math.pi
    assert Conventions(drive_reference="f_squared").drive_factor == 1.0


def test_unknown_reading_raises_naming_the_choices():
    with pytest.raises(ValueError, match=r"'no-such-reading'.*paper-implied.*paper-pitch.*literal"):
        Conventions.reading("no-such-reading")


def test_the_readings_differ_in_drive_reference_and_rotational_coefficient():
    # (the literal analysis half differs in the Fourier basis: tests/ocp/test_analysis.py)
    implied, pitch, literal = (Conventions.reading(n) for n in ("paper-implied", "paper-pitch", "literal"))
    assert implied == Conventions()
    a, p, b = implied.as_dict(), pitch.as_dict(), literal.as_dict()
    # paper-pitch: only the paper's rotational coefficient; literal: that and the paper's drive
    assert {k for k in a if a[k] != p[k]} == {"rotational_coefficient"}
    assert {k for k in p if p[k] != b[k]} == {"drive_reference"}
    assert {k for k in a if a[k] != b[k]} == {"drive_reference", "rotational_coefficient"}
    assert (a["rotational_coefficient"], p["rotational_coefficient"]) == (KE2021_ROTATIONAL_COEFFICIENT, THIN_AIRFOIL)
    assert (p["drive_reference"], b["drive_reference"]) == ("f_omega", "f_squared")
    assert pitch == implied.with_(rotational_coefficient=THIN_AIRFOIL)
    assert literal == pitch.with_(drive_reference="f_squared")


def test_reading_name_round_trips():
    for name in ("paper-implied", "paper-pitch", "literal"):
        assert Conventions.reading(name).reading_name() == name
    assert Conventions().reading_name() == "paper-implied"
    assert Conventions(chord_side=1).reading_name() == "custom"
    assert Conventions.reading("literal").with_(smoothing=0.0).reading_name() == "custom"


@pytest.fixture(scope="module")
def reading_models():
    # the two readings that differ in the drive alone (paper-implied differs from literal in the
    # rotational coefficient too)
    return build_model(Conventions.reading("paper-pitch")), build_model(Conventions.reading("literal"))


def test_input_power_is_2pi_times_under_f_omega(reading_models):
    implied, literal = reading_models
    for i, x in enumerate(STATES):
        t = 0.05 + 0.13 * i  # sin(2 pi t) of both signs, never 0
        p_omega = float(implied.outputs(x, t, P_R3)[1])
        p_sq = float(literal.outputs(x, t, P_R3)[1])
        assert p_sq != 0.0
        assert p_omega == pytest.approx(2 * math.pi * p_sq, rel=1e-14)


def test_rhs_differs_only_through_the_drive(reading_models):
    implied, literal = reading_models
    undriven = P_R3[:3] + [0.0]
    for i, x in enumerate(STATES):
        t = 0.05 + 0.13 * i
        # with C_in = 0 the two models are the same equations
        np.testing.assert_array_equal(np.array(implied.rhs(x, t, undriven)), np.array(literal.rhs(x, t, undriven)))
        # the rhs is affine in the drive: M q'' = forcing(x) + (c C_in sin, 0, 0), so the
        # driven part of q'' is 2 pi times larger under f_omega and nothing else moves
        d_omega = np.array(implied.rhs(x, t, P_R3) - implied.rhs(x, t, undriven)).ravel()
        d_sq = np.array(literal.rhs(x, t, P_R3) - literal.rhs(x, t, undriven)).ravel()
        np.testing.assert_array_equal(d_omega[:3], 0.0)
        np.testing.assert_allclose(d_omega, 2 * math.pi * d_sq, rtol=1e-9, atol=1e-12 * np.abs(d_omega).max())


def test_rotational_coefficient_is_a_name_or_a_nonzero_number():
    assert Conventions().rotational_coefficient == KE2021_ROTATIONAL_COEFFICIENT == 0.775
    assert Conventions(rotational_coefficient="thin_airfoil").reading_name() == "paper-pitch"
    fitted = Conventions(rotational_coefficient=1.55)
    assert fitted.rotational_coefficient == 1.55 and fitted.reading_name() == "custom"
    two = Conventions(rotational_coefficient=2)
    assert type(two.rotational_coefficient) is float and two == Conventions(rotational_coefficient=2.0)
    assert hash(two) == hash(Conventions(rotational_coefficient=2.0))
    assert fitted.as_dict()["rotational_coefficient"] == 1.55
    assert Conventions().as_dict()["rotational_coefficient"] == 0.775
    assert Conventions(rotational_coefficient=-0.775).rotational_coefficient == -0.775  # a peer's sign
    with pytest.raises(ValueError, match=r"Conventions\.rotational_coefficient must be 'thin_airfoil' or a nonzero"):
        Conventions(rotational_coefficient="thin-airfoil")
