"""Tip path and chord cross-sections against hand-computed positions."""
import math

import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.geometry import chord_snapshots, tip_path


@pytest.fixture(scope="module")
def model():
    return build_model()


def _angles(*cols):
    """(3, N) array from (phi, theta, psi) tuples [rad]."""
    return np.array(cols, dtype=float).T


def test_tip_at_rest_points_along_body_y(model):
    R = model.morphology.R
    np.testing.assert_allclose(tip_path(np.zeros(6), model)[:, 0], [0.0, R, 0.0], atol=1e-15)


def test_tip_quarter_stroke_points_backwards_along_minus_x(model):
    # Rz(90 deg) e_y = -e_x
    R = model.morphology.R
    tip = tip_path(_angles((math.pi / 2, 0, 0)), model)[:, 0]
    np.testing.assert_allclose(tip, [-R, 0.0, 0.0], atol=1e-15)


def test_tip_closed_form_and_independent_of_rotation(model):
    # zxy: tip = R (-sin phi cos theta, cos phi cos theta, sin theta), whatever psi is
    R = model.morphology.R
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.2, 1.2, size=(3, 7))
    expected = R * np.vstack([-np.sin(q[0]) * np.cos(q[1]), np.cos(q[0]) * np.cos(q[1]), np.sin(q[1])])
    np.testing.assert_allclose(tip_path(q, model), expected, atol=1e-15)
    q_other_psi = q.copy()
    q_other_psi[2] += 0.9
    np.testing.assert_allclose(tip_path(q_other_psi, model), expected, atol=1e-15)


def test_tip_accepts_full_states(model):
    x = np.vstack([np.array([[0.3], [0.1], [0.2]]), np.full((3, 1), 50.0)])
    np.testing.assert_allclose(tip_path(x, model), tip_path(x[:3], model))


def test_chord_vertical_trailing_edge_below_at_rest(model):
    morph = model.morphology
    snap = chord_snapshots(np.zeros(3), model)
    c = float(morph.chord(morph.r2_hat))
    assert snap.r == pytest.approx(morph.r2_hat * morph.R)
    assert snap.chord == pytest.approx(c)
    np.testing.assert_allclose(snap.leading_edge[:, 0], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(snap.trailing_edge[:, 0], [0.0, -c], atol=1e-15)


def test_chord_side_plus_puts_trailing_edge_above():
    m = build_model(conventions=Conventions(chord_side=1))
    snap = chord_snapshots(np.zeros(3), m, r_hat=0.6)
    c = float(m.morphology.chord(0.6))
    np.testing.assert_allclose(snap.trailing_edge[:, 0], [0.0, c], atol=1e-15)


def test_chord_stroke_moves_along_arc_and_rotation_turns_chord(model):
    morph = model.morphology
    r_hat = 0.7
    r, c = r_hat * morph.R, float(morph.chord(r_hat))
    # phi = 30 deg: chord still vertical, shifted by the arc r phi
    # psi = 90 deg at phi = 0: Ry(90) (0, 0, -c) = (-c, 0, 0), along the stroke tangent (-1, 0, 0): +c
    # psi = -45 deg: trailing edge at arc -c/sqrt2, height -c/sqrt2
    snap = chord_snapshots(_angles((math.pi / 6, 0, 0), (0, 0, math.pi / 2), (0, 0, -math.pi / 4)), model, r_hat)
    np.testing.assert_allclose(snap.leading_edge, [[r * math.pi / 6, 0, 0], [0, 0, 0]], atol=1e-15)
    s = c / math.sqrt(2)
    np.testing.assert_allclose(snap.trailing_edge, [[r * math.pi / 6, c, -s], [-c, 0, -s]], atol=1e-15)


def test_chord_keeps_its_length_without_deviation_and_rises_with_it(model):
    rng = np.random.default_rng(1)
    q = rng.uniform(-1.5, 1.5, size=(3, 9))
    q[1] = 0.0
    snap = chord_snapshots(q, model)
    length = np.linalg.norm(snap.trailing_edge - snap.leading_edge, axis=0)
    np.testing.assert_allclose(length, snap.chord, rtol=1e-12)
    # deviation lifts the leading edge (on the span axis) to r sin(theta)
    theta = 0.3
    snap = chord_snapshots(_angles((0.4, theta, 0.2)), model)
    assert snap.leading_edge[1, 0] == pytest.approx(snap.r * math.sin(theta), rel=1e-12)


def test_bad_inputs_name_the_problem(model):
    with pytest.raises(ValueError, match="r_hat"):
        chord_snapshots(np.zeros(3), model, r_hat=1.5)
    with pytest.raises(ValueError, match="rows"):
        tip_path(np.zeros((4, 2)), model)
    with pytest.raises(ValueError, match="finite"):
        tip_path(np.full(3, np.nan), model)
