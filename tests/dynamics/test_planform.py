"""Planforms and the root offset: tabulated chords, span-varying pitch axes, ``S(a, b, k)``."""
import json
import math

import casadi as ca
import numpy as np
import pytest
import scipy.integrate

from dynamics import Conventions, ModelSpec, Morphology, build_model, contributions, geometry
from dynamics.equations import SymbolicMorphology
from dynamics.morphology import planform_names, planform_table

from . import _tables

MOMENTS = [(0, 1), (1, 1), (2, 1), (3, 1), (0, 2), (1, 2), (2, 2), (0, 3), (1, 3), (2, 3), (0, 4)]
"""Every (a, b) the loads, the added mass and from_planform use."""


@pytest.fixture(scope="module")
def fly():
    return Morphology.fruit_fly()


def _span(morph, g):
    """``int_{r0}^{r0+R} g(r, c(r), x0(r)) dr`` by quadrature on a grid far finer than any table."""
    s = np.linspace(0.0, 1.0, 400001)
    r = morph.r0 + s * morph.R
    return scipy.integrate.trapezoid(g(r, morph.chord(s), morph.pitch_axis(s)), s) * morph.R


def _quad(morph, g):
    """The same by adaptive quadrature (for the beta chord, whose ends have infinite slope)."""
    return scipy.integrate.quad(lambda s: g(morph.r0 + s * morph.R, float(morph.chord(s)),
                                            float(morph.pitch_axis(s))) * morph.R,
                                0.0, 1.0, limit=200, epsabs=0.0, epsrel=1e-12)[0]


# --- the shipped table and the names ------------------------------------------------------------
def test_the_beta_check_table_is_the_fruit_flys_beta_chord(fly):
    table = planform_table("beta_check")
    assert table.le_hat is None and table.r_hat[0] == 0.0 and table.r_hat[-1] == 1.0
    np.testing.assert_allclose(table.chord_hat, fly.chord(table.r_hat) / fly.c_bar, rtol=1e-11, atol=1e-12)
    assert "beta_check" in planform_names() and planform_names()[0] == "beta"
    with pytest.raises(ValueError):  # the samples are read-only: a Morphology is immutable
        table.chord_hat[1] = 0.0


@pytest.mark.parametrize("x0_hat", [0.0, 0.25])
def test_table_moments_match_the_beta_closed_form(fly, x0_hat):
    """The linear interpolant of the sampled beta chord, integrated by Gauss-Legendre, against the
    closed form: 1e-6 relative for every moment, and x0_hat^k for a constant axis."""
    beta, table = fly.with_(x0_hat=x0_hat), fly.with_(x0_hat=x0_hat, planform="beta_check")
    for a, b in MOMENTS:
        assert table.chord_moment(a, b) == pytest.approx(beta.chord_moment(a, b), rel=1e-6), (a, b)
        for k in range(1, b + 1):
            assert table.chord_moment(a, b, k) == pytest.approx(x0_hat ** k * table.chord_moment(a, b), rel=1e-14)
            assert beta.chord_moment(a, b, k) == (x0_hat ** k * beta.chord_moment(a, b))
    np.testing.assert_allclose(table.chord([0.1, 0.45, 0.9]), beta.chord([0.1, 0.45, 0.9]), rtol=1e-6)
    assert not table.axis_varies and table.pitch_axis([0.2, 0.7]).tolist() == [x0_hat, x0_hat]


def test_gauss_legendre_is_exact_on_the_linear_interpolant(monkeypatch, fly):
    """On a coarse table (201 stations) the moments are the exact integrals of the polygon: the same
    by adaptive quadrature of every interval, also with a span-varying axis and k up to b."""
    _tables.install(monkeypatch, "coarse", _tables.axis_text(every=20))
    morph = fly.with_(planform="coarse")
    t = morph.table
    assert len(t.r_hat) == 201 and morph.axis_varies
    for a, b, k in [(2, 1, 0), (3, 1, 0), (0, 4, 0), (2, 2, 1), (1, 3, 2), (0, 3, 3), (0, 4, 4)]:
        def f(s):
            ch, le = np.interp(s, t.r_hat, t.chord_hat), np.interp(s, t.r_hat, t.le_hat)
            return (s * morph.R) ** a * (ch * morph.c_bar) ** b * (le / ch) ** k * morph.R
        exact = sum(scipy.integrate.quad(f, lo, hi, epsabs=0.0, epsrel=1e-13)[0]
                    for lo, hi in zip(t.r_hat[:-1], t.r_hat[1:]))
        assert morph.chord_moment(a, b, k) == pytest.approx(exact, rel=1e-11), (a, b, k)


def test_a_span_varying_axis(monkeypatch, fly):
    """``le_hat`` places the axis at x0 = le_hat / chord_hat: here 0.1 + 0.4 r_hat."""
    _tables.install(monkeypatch, _tables.AXIS, _tables.axis_text())
    morph = fly.with_(planform=_tables.AXIS)
    assert morph.axis_varies
    # le_hat / chord_hat of two linear interpolants: x0 itself only at the stations (to 1e-7 between)
    np.testing.assert_allclose(morph.pitch_axis([0.25, 0.5, 0.75]), [0.2, 0.3, 0.4], rtol=1e-6)
    for a, b, k in [(2, 2, 1), (1, 3, 2), (0, 4, 4), (1, 2, 1)]:
        expected = _span(morph, lambda r, c, x0: r ** a * c ** b * x0 ** k)
        assert morph.chord_moment(a, b, k) == pytest.approx(expected, rel=1e-7), (a, b, k)
    # the element nodes carry it, and a chord's ends follow it
    r, dr, c, x0 = contributions.blade_element_nodes(morph, 4)
    np.testing.assert_allclose(x0, 0.1 + 0.4 * np.array([0.125, 0.375, 0.625, 0.875]), rtol=1e-6)
    z_le, z_te = geometry.chord_ends(morph, Conventions(), 0.5 * morph.R)
    c_mid = float(morph.chord(0.5))
    assert (z_le, z_te) == pytest.approx((0.3 * c_mid, -0.7 * c_mid), rel=1e-6)


def test_a_span_varying_axis_needs_x0_hat_zero_and_no_symbol(monkeypatch, fly):
    _tables.install(monkeypatch, _tables.AXIS, _tables.axis_text())
    with pytest.raises(ValueError, match=r"Morphology\.x0_hat must be 0 with planform 'test_axis'"):
        fly.with_(planform=_tables.AXIS, x0_hat=0.25)
    morph = fly.with_(planform=_tables.AXIS)
    with pytest.raises(ValueError, match="x0_hat cannot be symbolic"):
        build_model(morphology=morph, symbolic=("x0_hat",))
    build_model(morphology=morph, symbolic=("rho_air",))  # other fields may be symbols


@pytest.mark.parametrize("text, words", [
    ("r_hat,chord\n0,1\n1,1\n", "header must be"),
    ("r_hat,chord_hat\n0,1\n", "at least two rows"),
    ("r_hat,chord_hat\n0.1,1\n1,1\n", "from 0"),
    ("r_hat,chord_hat\n0,1\n0.5,1\n0.5,1\n1,1\n", "increase strictly"),
    ("r_hat,chord_hat\n0,1\n0.5,-0.01\n1,1\n", "chord_hat must be >= 0"),
    ("r_hat,chord_hat\n0,1\n0.5,abc\n1,1\n", "must be a number"),
    ("r_hat,chord_hat\n0,1\n0.5,nan\n1,1\n", "finite"),
    ("r_hat,chord_hat,le_hat\n0,1,0\n0.5,1,inf\n1,1,0\n", "finite"),
])
def test_a_bad_table_is_refused_by_name(monkeypatch, text, words):
    _tables.install(monkeypatch, "bad", "# a comment\n" + text)
    with pytest.raises(ValueError, match=words) as err:
        planform_table("bad")
    assert "dynamics/data/planforms/bad.csv" in str(err.value)


def test_a_table_must_match_c_bar_and_the_radii(monkeypatch, fly):
    """A constant chord of mean 1 has r1_hat = 1/2 and r2_hat = 1/sqrt(3); other fields are refused
    with the table's numbers in the message."""
    _tables.install(monkeypatch, "rect", "r_hat,chord_hat\n0,1\n1,1\n")
    rect = fly.with_(planform="rect", r1_hat=0.5, r2_hat=1 / math.sqrt(3))
    np.testing.assert_allclose(rect.chord([0.0, 0.3, 1.0]), fly.c_bar, rtol=1e-15)
    assert rect.chord_moment(2, 1) == pytest.approx(fly.c_bar * fly.R ** 3 / 3, rel=1e-14)
    with pytest.raises(ValueError, match=r"planform 'rect' has mean chord_hat 1, r1_hat 0\.5, r2_hat 0\.57735"):
        fly.with_(planform="rect")  # the fly's r1_hat = 0.45
    _tables.install(monkeypatch, "wide", "r_hat,chord_hat\n0,2\n1,2\n")
    with pytest.raises(ValueError, match="mean of chord_hat must match 1.0"):
        fly.with_(planform="wide", r1_hat=0.5, r2_hat=1 / math.sqrt(3))


@pytest.mark.parametrize("bad", ["no_such_table", "../insects", "", 3])
def test_an_unknown_planform_is_refused_naming_the_known_ones(fly, bad):
    with pytest.raises(ValueError, match=r"Morphology\.planform"):
        fly.with_(planform=bad)
    if bad == "no_such_table":
        with pytest.raises(ValueError, match="beta, beta_check"):
            fly.with_(planform=bad)


# --- the root offset ----------------------------------------------------------------------------
@pytest.mark.parametrize("planform", ["beta", "beta_check"])
def test_root_offset_moments_are_the_shifted_integrals(fly, planform):
    morph = fly.with_(r0=0.7e-3, planform=planform, x0_hat=0.25)
    span, rel = (_quad, 1e-10) if planform == "beta" else (_span, 1e-6)
    for a, b in MOMENTS:
        expected = span(morph, lambda r, c, x0: r ** a * c ** b)
        assert morph.chord_moment(a, b) == pytest.approx(expected, rel=rel), (a, b)
        assert morph.chord_moment(a, b, b) == pytest.approx(0.25 ** b * expected, rel=rel)
    # S(a, b) = sum_j binom(a, j) r0^(a-j) S_0(j, b) (the root on the axis)
    at_root = fly.with_(planform=planform)
    S_0 = at_root.chord_moment
    assert morph.chord_moment(2, 1) == pytest.approx(S_0(2, 1) + 2 * 0.7e-3 * S_0(1, 1) + 0.7e-3 ** 2 * S_0(0, 1),
                                                     rel=1e-13)
    assert morph.tip_radius == 0.7e-3 + fly.R


def test_root_offset_spans_the_elements_and_the_tip(fly):
    morph = fly.with_(r0=0.5e-3)
    r, dr, c, x0 = contributions.blade_element_nodes(morph, 10)
    assert r[0] == pytest.approx(0.5e-3 + 0.05 * fly.R) and r[-1] == pytest.approx(0.5e-3 + 0.95 * fly.R)
    assert dr.sum() == pytest.approx(fly.R) and x0 == [0.0] * 10
    np.testing.assert_allclose(c, fly.chord(np.linspace(0.05, 0.95, 10)), rtol=1e-15)  # the chord of (r - r0)/R
    model = build_model(morphology=morph)
    np.testing.assert_allclose(geometry.tip_path(np.zeros(3), model).ravel(), [0.0, morph.tip_radius, 0.0], atol=1e-18)
    snap = geometry.chord_snapshots(np.zeros(3), model, r_hat=0.5)
    assert snap.r == pytest.approx(0.5e-3 + 0.5 * fly.R) and snap.chord == pytest.approx(float(fly.chord(0.5)))


def test_a_root_offset_moves_the_loads_out(fly):
    """The quasi-steady force grows with the radius: F ~ int r^2 c dr, larger with the root away
    from the stroke axis, by the shifted moment's ratio."""
    conv = Conventions(smoothing=0.0)
    w = ca.SX.sym("w", 3)
    from dynamics import aerodynamics
    f = {m: ca.Function("f", [w], [aerodynamics.loads(w, m, conv)[0]]) for m in (fly, fly.with_(r0=0.6e-3))}
    omega = [0.0, 0.0, 500.0]  # translation only
    F0, F1 = (np.array(fn(omega)).ravel() for fn in f.values())
    ratio = fly.with_(r0=0.6e-3).chord_moment(2, 1) / fly.chord_moment(2, 1)
    np.testing.assert_allclose(F1, ratio * F0, rtol=1e-12)
    assert ratio > 1.3


@pytest.mark.parametrize("r0", [-1e-4, float("nan"), float("inf"), "0", True])
def test_a_bad_root_offset_is_refused(fly, r0):
    with pytest.raises(ValueError, match=r"Morphology\.r0"):
        fly.with_(r0=r0)


def test_non_integer_powers_need_the_root_on_the_axis(fly):
    assert fly.chord_moment(1.5, 2) > 0
    with pytest.raises(ValueError, match=r"root offset r0 = 0\.0005 needs an integer a"):
        fly.with_(r0=5e-4).chord_moment(1.5, 2)
    with pytest.raises(ValueError, match="0 <= k <= b"):
        fly.chord_moment(0, 2, 3)


# --- the plate's mass properties with an offset root and a tabulated planform -----------------------
PLATE = dict(R=3e-3, c_bar=0.97e-3, r1_hat=0.45, r2_hat=0.5178, thickness=0.5e-6, density=1200.0,
             m_body=2e-6, f=240.0)


def _chord_power(x0, k):
    """``int zeta^k dzeta / c^(k+1)`` over the chord, ``zeta / c`` in ``[-x0, 1 - x0]``."""
    return ((1 - x0) ** (k + 1) - (-x0) ** (k + 1)) / (k + 1)


@pytest.mark.parametrize("planform, x0_hat, r0", [("beta", 0.0, 0.6e-3), ("beta", 0.3, 1e-3),
                                                   ("beta_check", 0.25, 0.4e-3), (_tables.AXIS, 0.0, 0.5e-3)])
def test_from_planform_matches_a_quadrature_of_the_plate(monkeypatch, planform, x0_hat, r0):
    """m_w, y_com = r0 + r1_hat R, z_com, and the inertias about the stroke axis (I_zz, I_xx with the
    shifted second moment, I_yz with the shifted first, I_yy unshifted) by quadrature of the plate."""
    _tables.install(monkeypatch, _tables.AXIS, _tables.axis_text())
    w = Morphology.from_planform(**PLATE, x0_hat=x0_hat, r0=r0, planform=planform)
    mu, t = PLATE["density"] * PLATE["thickness"], PLATE["thickness"]
    span = _quad if planform == "beta" else _span
    m = mu * span(w, lambda r, c, x0: c * _chord_power(x0, 0))
    own = m * t ** 2 / 12
    rel = 1e-9 if planform == "beta" else 1e-6
    assert w.m_w == pytest.approx(m, rel=rel)
    assert w.y_com == pytest.approx(mu * span(w, lambda r, c, x0: r * c * _chord_power(x0, 0)) / m, rel=rel)
    if planform == "beta":
        assert w.y_com == pytest.approx(r0 + PLATE["r1_hat"] * PLATE["R"], rel=1e-14)
    assert w.z_com == pytest.approx(mu * span(w, lambda r, c, x0: c ** 2 * _chord_power(x0, 1)) / m, rel=rel)
    I_r2 = mu * span(w, lambda r, c, x0: r * r * c * _chord_power(x0, 0))
    I_zeta2 = mu * span(w, lambda r, c, x0: c ** 3 * _chord_power(x0, 2))
    assert w.I_zz == pytest.approx(I_r2 + own, rel=rel)
    assert w.I_yy == pytest.approx(I_zeta2 + own, rel=rel)
    assert w.I_xx == pytest.approx(I_r2 + I_zeta2, rel=rel)
    assert w.I_yz == pytest.approx(mu * span(w, lambda r, c, x0: r * c ** 2 * _chord_power(x0, 1)), rel=rel)
    assert (w.r0, w.planform) == (r0, planform)
    # the offset adds the parallel-axis terms of the span to I_zz and I_xx only
    at_root = Morphology.from_planform(**PLATE, x0_hat=x0_hat, planform=planform)
    S_0 = at_root.chord_moment
    assert w.I_zz - at_root.I_zz == pytest.approx(mu * (2 * r0 * S_0(1, 1) + r0 ** 2 * S_0(0, 1)), rel=1e-9)
    assert w.I_yy == pytest.approx(at_root.I_yy, rel=1e-13)


# --- hashable, serializable, buildable --------------------------------------------------------------
def test_planform_and_root_offset_are_plain_data(fly):
    morph = fly.with_(r0=2e-4, planform="beta_check")
    assert hash(morph) == hash(fly.with_(r0=2e-4, planform="beta_check")) and morph != fly
    assert morph == fly.with_(r0=2e-4).with_(planform="beta_check")
    spec = ModelSpec(Conventions(rotational_coefficient=0.775, added_mass="flat_plate_no_munk"), morph)
    data = json.loads(json.dumps(spec.to_dict()))
    assert data["morphology"]["planform"] == "beta_check" and data["morphology"]["r0"] == 2e-4
    assert data["conventions"]["rotational_coefficient"] == 0.775
    again = ModelSpec.from_dict(data)
    assert again == spec and again.digest() == spec.digest() and again.morphology.table is not None
    x, p = np.array([0.3, 0.1, -0.4, 2.0, -1.0, 3.0]), np.array([33.92, 8.0, 1410.0, 21.0])
    np.testing.assert_array_equal(np.asarray(again.build().rhs(x, 0.3, p)), np.asarray(spec.build().rhs(x, 0.3, p)))
    assert fly.with_(r0=0) == fly and type(fly.with_(r0=0).r0) is float


def test_symbolic_x0_hat_moments(fly):
    sym = ca.SX.sym("x0")
    m = SymbolicMorphology(fly, {"x0_hat": sym})
    f = ca.Function("f", [sym], [m.chord_moment(1, 3, 2)])
    assert float(f(0.3)) == pytest.approx(0.09 * fly.chord_moment(1, 3), rel=1e-15)
    assert m.chord_moment(1, 3) == fly.chord_moment(1, 3)


def test_damping_about_an_axis_off_the_chord_on_a_table(monkeypatch, fly):
    """A table whose pitch axis lies 1.5 chords ahead of the leading edge at every station (le_hat
    = -1.5 of a constant chord, x0 = -1.5): the chord spans zeta in [1.5, 2.5] behind the axis, so
    the damping's chord integrals are 4 int zeta^3 dzeta = 2.5^4 - 1.5^4 for the moment and
    3 int zeta^2 dzeta = 2.5^3 - 1.5^3 for the force, not the on-chord polynomials."""
    from dynamics.aerodynamics import _damping_chord_moment

    _tables.install(monkeypatch, "ahead", "r_hat,chord_hat,le_hat\n0,1,-1.5\n0.5,1,-1.5\n1,1,-1.5\n")
    rect = fly.with_(planform="ahead", r1_hat=0.5, r2_hat=1 / math.sqrt(3))
    assert _damping_chord_moment(rect, 0, 4) == pytest.approx(fly.c_bar ** 4 * fly.R * (2.5 ** 4 - 1.5 ** 4), rel=1e-12)
    assert _damping_chord_moment(rect, 0, 3) == pytest.approx(fly.c_bar ** 3 * fly.R * (2.5 ** 3 - 1.5 ** 3), rel=1e-12)
