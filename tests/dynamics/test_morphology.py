"""Morphology: Ellington's beta chord, its closed-form moments, the resonant stroke spring."""
import math

import numpy as np
import pytest
from scipy import integrate

from dynamics import Morphology


@pytest.fixture(scope="module")
def fly():
    return Morphology.fruit_fly()


def _quad(f):
    # the beta chord has integrable endpoint singularities in its derivatives: give quad room
    val, err = integrate.quad(f, 0.0, 1.0, limit=200, epsabs=0.0, epsrel=1e-12)
    return val


def test_beta_pq_from_r1_r2_formula(fly):
    r1, r2 = fly.r1_hat, fly.r2_hat
    s = r1 * (1 - r1) / (r2 ** 2 - r1 ** 2) - 1
    p, q = fly.beta_pq
    assert p == pytest.approx(r1 * s, rel=1e-14)
    assert q == pytest.approx((1 - r1) * s, rel=1e-14)
    assert p > 0 and q > 0


@pytest.mark.parametrize("r1, r2", [(0.45, 0.5178), (0.5, 0.55), (0.4, 0.47)])
def test_chord_reproduces_mean_chord_and_area_moments(r1, r2):
    morph = Morphology.fruit_fly().with_(r1_hat=r1, r2_hat=r2)
    c = lambda x: float(morph.chord(x))
    area = _quad(c)  # int_0^1 c dr_hat = S / R
    assert area == pytest.approx(morph.c_bar, rel=1e-9)
    r1_num = _quad(lambda x: x * c(x)) / area
    r2_num = math.sqrt(_quad(lambda x: x * x * c(x)) / area)
    assert r1_num == pytest.approx(r1, rel=1e-9)
    assert r2_num == pytest.approx(r2, rel=1e-9)


def test_chord_vanishes_at_root_and_tip(fly):
    # p, q > 1 for the fruit fly: the chord goes to zero at both ends, like r^(p-1), (1-r)^(q-1)
    p, q = fly.beta_pq
    assert p > 1 and q > 1
    np.testing.assert_array_equal(fly.chord(np.array([0.0, 1.0])), [0.0, 0.0])
    ratio = fly.chord(1e-8) / fly.chord(1e-6)
    assert ratio == pytest.approx(1e-2 ** (p - 1), rel=1e-5)


@pytest.mark.parametrize("a, b", [(0, 1), (1, 1), (2, 1), (3, 1), (1, 2), (2, 2), (0, 3), (1, 3), (0, 4)])
def test_chord_moment_closed_form_matches_quadrature(fly, a, b):
    # int_0^R r^a c(r)^b dr = R^(a+1) int_0^1 x^a c(R x)^b dx
    num = fly.R ** (a + 1) * _quad(lambda x: x ** a * float(fly.chord(x)) ** b)
    assert fly.chord_moment(a, b) == pytest.approx(num, rel=1e-9)


def test_chord_moment_of_area_is_area(fly):
    assert fly.chord_moment(0, 1) == pytest.approx(fly.R * fly.c_bar, rel=1e-13)


def test_divergent_chord_moment_raises():
    # p < 1 (root-heavy planform): c^b ~ r^(b(p-1)) is not integrable for large b
    morph = Morphology.fruit_fly().with_(r1_hat=0.3, r2_hat=0.4)
    p, q = morph.beta_pq
    assert p < 1
    b = int(math.ceil(1 / (1 - p))) + 1
    with pytest.raises(ValueError, match="diverges"):
        morph.chord_moment(0, b)


def test_resonant_k_s_is_the_closed_form(fly):
    assert fly.resonant_k_s == pytest.approx((2 * math.pi) ** 2 * fly.I_zz / fly.I_xx, rel=1e-15)


def test_resonant_k_s_matches_paper_within_table_i_rounding(fly):
    """The paper's 33.92 vs (2 pi)^2 I_zz/I_xx with Table I.

    Table I prints the inertias to 3 digits (5.82, 6.77): the closed form is 33.939, 0.019
    above the paper's 33.92, so a 0.01 tolerance fails. The test asks instead that 33.92 lies
    inside the range the rounding of Table I allows (half a unit of the last digit each).
    """
    paper = 33.92
    lo = (2 * math.pi) ** 2 * 5.815 / 6.775
    hi = (2 * math.pi) ** 2 * 5.825 / 6.765
    assert lo < paper < hi
    assert lo < fly.resonant_k_s < hi
    assert abs(fly.resonant_k_s - paper) < 0.05


@pytest.mark.parametrize("changes, match", [
    (dict(R=-1e-3), "R"),
    (dict(c_bar=0.0), "c_bar"),
    (dict(m_w=float("nan")), "m_w"),
    (dict(f=float("inf")), "f"),
    (dict(I_xx=-1.0), "I_xx"),
    (dict(r1_hat=0.6, r2_hat=0.55), "r1_hat"),
    (dict(r1_hat=0.45, r2_hat=1.2), "r2_hat"),
    (dict(r1_hat=0.45, r2_hat=0.7), "r2_hat too large"),
    (dict(I_yz=1e-11), "positive definite"),
])
def test_bad_morphology_raises(changes, match):
    with pytest.raises(ValueError, match=match):
        Morphology.fruit_fly().with_(**changes)
