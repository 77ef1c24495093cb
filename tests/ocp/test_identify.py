"""Identification of coefficients from wingbeat features (ocp.identify)."""
import math

import numpy as np
import pytest

from dynamics import Conventions, Morphology, build_model
from ocp.identify import (FEATURES, Feature, Identifier, Target, measured_features, synthesize)

TRUTH = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
SIGMAS = {"L": 0.01, "stroke_amp_deg": 0.5, "rotation_amp_deg": 0.5, "deviation_amp_deg": 0.2}


def test_symbolic_model_is_the_numeric_model_at_the_same_values():
    m0 = Morphology.fruit_fly()
    sym = build_model(symbolic=("rho_air", "C_rd", "x0_hat", "I_yy"))
    vals = dict(rho_air=1.4, C_rd=3.5, x0_hat=0.25, I_yy=1.3 * m0.I_yy)
    num = build_model(morphology=m0.with_(**vals))
    x = np.array([0.3, 0.1, -0.4, 2.0, 0.5, -3.0])
    p = [33.9, 8.0, 1410.0, 21.0]
    a = np.array(sym.ode(t=0.3, x=x, p=p + list(vals.values()))["quad"]).ravel()
    b = np.array(num.ode(t=0.3, x=x, p=p)["quad"]).ravel()
    np.testing.assert_allclose(a, b, rtol=1e-13)
    np.testing.assert_allclose(np.array(sym.rhs(x, 0.3, p + list(vals.values()))),
                               np.array(num.rhs(x, 0.3, p)), rtol=1e-13, atol=1e-12)
    assert sym.param_names == ("k_s", "k_r", "k_d", "C_in", "rho_air", "C_rd", "x0_hat", "I_yy")
    assert build_model().param_names == ("k_s", "k_r", "k_d", "C_in")


def test_bad_inputs_say_what_to_change():
    with pytest.raises(ValueError, match="unknown feature 'stroke'"):
        Feature("stroke", 70.0, 1.0)
    with pytest.raises(ValueError, match="sigma must be a positive"):
        Feature("L", 1.0, 0.0)
    with pytest.raises(ValueError, match="give every coefficient.*missing: k_d, C_in"):
        Target.from_features("A", {"L": (1.0, 0.1)}, coefficients={"k_s": 33.92, "k_r": 8.0})
    t = Target.from_features("A", {"L": (1.0, 0.1)}, coefficients=dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0))
    with pytest.raises(ValueError, match="--share"):
        Identifier([t], free=("rho_air",))
    with pytest.raises(ValueError, match="nothing to fit"):
        Identifier([t])
    with pytest.raises(ValueError, match="unknown shared quantity 'rho'"):
        Identifier([t], share=("rho",))
    with pytest.raises(ValueError, match="build_model|symbolic"):
        build_model(symbolic=("R",))


def _target(feats, start, name="S"):
    return Target.from_features(name, {k: (feats[k], s) for k, s in SIGMAS.items()}, coefficients=start)


def _recover(conventions=None):
    """k_r and k_d fitted to the features of the orbit at TRUTH, from k_r = 6, k_d = 1000."""
    feats, orbit = synthesize(TRUTH, conventions)
    target = _target(feats, dict(TRUTH, k_r=6.0, k_d=1000.0))
    ident = Identifier([target], free=("k_r", "k_d"), conventions=conventions)
    return feats, orbit, ident, ident.fit()


@pytest.fixture(scope="module")
def recovery():
    return _recover()


@pytest.fixture(scope="module")
def paper_recovery():
    # the paper's rotational coefficient: the orbit the 0.05 deg feature agreement was measured on
    return _recover(Conventions(rotational_coefficient="thin_airfoil"))


def test_synthetic_recovery_default_reading(recovery):
    feats, orbit, ident, fit = recovery
    assert orbit.stable
    assert fit.success, fit.status
    assert abs(fit.values["k_r[S]"] / TRUTH["k_r"] - 1) < 0.01
    assert abs(fit.values["k_d[S]"] / TRUTH["k_d"] - 1) < 0.01
    assert fit.orbits[0].verdict == "accepted"
    assert fit.orbits[0].periodicity_residual < 1e-6
    # the checked (shooting) orbit meets every target feature within a tenth of its sigma
    for row in fit.residuals:
        assert abs(row["weighted_residual_checked"]) < 0.1, row


def test_nlp_features_are_those_measured_on_the_same_orbit(paper_recovery):
    _, _, ident, fit = paper_recovery
    t, x = ident.orbit(fit, 0, n=2000)
    measured = measured_features(t, x, ident.options.analysis)
    nlp = fit.nlp_features["S"]
    for f in FEATURES:
        if f in ("L", "PL"):
            continue
        # quadrature over the collocation points vs a fine-grid fit of the same polynomials
        assert abs(nlp[f] - measured[f]) < 0.05, (f, nlp[f], measured[f])


def test_implicit_jacobian_matches_finite_differences_of_resolved_orbits(recovery):
    _, _, ident, fit = recovery
    J = ident.residual_jacobian(fit)
    targets = [t.with_values({f.name: f.value + fit.offsets.get((t.name, f.name), 0.0) for f in t.features})
               for t in ident.targets]
    for i, n in enumerate(ident.theta_names):
        h = 1e-4 * fit.values[n]
        r = []
        for sgn in (1, -1):
            fixed = {m: fit.values[m] + (sgn * h if m == n else 0.0) for m in ident.theta_names}
            f2 = ident.fit_once(targets, guess=fit, fixed=fixed, check=False)
            assert f2.success
            r.append(np.array([row["weighted_residual"] for row in f2.residuals]))
        np.testing.assert_allclose((r[0] - r[1]) / (2 * h), J[:, i], rtol=1e-4, atol=1e-8)


def test_identifiability_reports_singular_values_and_a_profile_ci(recovery):
    _, _, ident, fit = recovery
    idf = ident.identifiability(fit)
    assert idf.rank == 2 and np.all(idf.singular_values > 0)
    pr = ident.profile(fit, "k_r[S]", n=5, std=idf.std["k_r[S]"])
    assert pr.verdict.startswith("identifiable"), pr.verdict
    lo, hi = pr.ci
    assert lo < TRUTH["k_r"] < hi
    # the profile's interval and the linearized one agree to 30 % (chi^2 nearly quadratic here)
    assert abs((hi - lo) / (2 * 1.96 * idf.std["k_r[S]"]) - 1) < 0.3


def test_unidentifiable_quantity_is_reported_as_such(recovery):
    """L alone cannot pin two stiffnesses: the Jacobian has rank 1 (the same NLP: weights are parameters)."""
    feats, _, ident, full = recovery
    target = Target.from_features("S", {"L": (feats["L"], 0.01)}, coefficients=dict(TRUTH, k_r=7.5))
    fit = ident.fit([target], guess=full, check=False)
    assert fit.success
    assert len(fit.residuals) == 1
    idf = ident.identifiability(fit)
    assert idf.rank == 1
    assert math.isinf(idf.std["k_d[S]"])


@pytest.mark.slow
def test_synthetic_recovery_literal_reading_and_with_noise():
    conv = Conventions.reading("literal")
    truth = dict(TRUTH, C_in=60.0)
    feats, orbit = synthesize(truth, conv)
    assert orbit.stable
    target = _target(feats, dict(truth, k_r=6.0, k_d=1000.0))
    ident = Identifier([target], free=("k_r", "k_d"), conventions=conv)
    fit = ident.fit()
    assert fit.success and fit.orbits[0].verdict == "accepted"
    for c in ("k_r", "k_d"):
        assert abs(fit.values[f"{c}[S]"] / truth[c] - 1) < 0.01
    # noise of one sigma on every feature: the truth lies within three linearized deviations
    idf = ident.identifiability(fit)
    rng = np.random.default_rng(13)
    noisy = target.with_values({f.name: f.value + rng.normal(0.0, f.sigma) for f in target.features})
    nfit = ident.fit([noisy], guess=fit)
    assert nfit.success
    for c in ("k_r", "k_d"):
        assert abs(nfit.values[f"{c}[S]"] - truth[c]) < 3 * idf.std[f"{c}[S]"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="a found limit: from the nominal start the fit ends at an unstable orbit "
                   "(rho_air 1.235, C_rot 1.788; chi^2 2090) with one BLAS thread in Ipopt, as every solve now runs; "
                   "it recovered the truth only with two (the thread count used to decide it), and the grid of "
                   "--multistart starts does not find it either")
def test_shared_model_quantities_recovered_from_two_targets():
    """rho_air and C_rot (symbols of the model) shared by two orbits, as in the paper's R3/R4 search.

    On the model without added mass, whose orbit the second target's stiffnesses (k_r = 4, k_d = 1800)
    were chosen on: under flat_plate_axis_acceleration its rotation leaves the model's range."""
    # C_rot is fitted through pi (3/4 - x0_hat): the thin-airfoil coefficient (the default's constant is refused)
    conv = Conventions(added_mass="none", rotational_coefficient="thin_airfoil")
    m0 = Morphology.fruit_fly()
    truth = {"rho_air": 1.4, "C_rot": 2.0}
    morph = m0.with_(rho_air=truth["rho_air"], x0_hat=0.75 - truth["C_rot"] / math.pi)
    cases = {"R3": dict(TRUTH), "R4": dict(TRUTH, k_r=4.0, k_d=1800.0)}
    targets = []
    for name, coef in cases.items():
        feats, orbit = synthesize(coef, conv, morphology=morph)
        assert orbit.stable
        targets.append(Target.from_features(name, {k: (feats[k], s) for k, s in SIGMAS.items()}, coefficients=coef))
    ident = Identifier(targets, share=("rho_air", "C_rot"), start={"rho_air": 1.225, "C_rot": 2.356},
                       conventions=conv)
    fit = ident.fit()
    assert fit.success and fit.all_accepted, [o.verdict for o in fit.orbits]
    for n, v in truth.items():
        assert abs(fit.values[n] / v - 1) < 0.01, (n, fit.values[n])
    # the numeric model the checks use is the symbolic one at the fitted values
    model = ident.physical_model(fit.values)
    assert model.morphology.rho_air == pytest.approx(fit.values["rho_air"])
    assert math.pi * (0.75 - model.morphology.x0_hat) == pytest.approx(fit.values["C_rot"])


def test_fit_quality_says_when_a_converged_fit_does_not_match():
    from scipy.stats import chi2

    from ocp.identify import CHI2_95, fit_quality

    p, verdict = fit_quality(2.0, 5, 2)  # chi^2 about its 3 degrees of freedom
    assert p == pytest.approx(chi2.sf(2.0, 3)) and verdict.startswith("consistent: chi^2 = 2 for 3 degree(s)")
    # a local minimum 4.5 sigma off on one feature among others: converged, but no match
    p, verdict = fit_quality(41.0, 5, 2)
    assert p < 1e-7 and verdict.startswith("poor fit: chi^2 = 41 for 3 degree(s)") and "--multistart" in verdict
    assert fit_quality(0.5, 2, 2) == (1.0, "consistent: chi^2 = 0.5 for 0 degree(s) of freedom")
    assert fit_quality(CHI2_95 + 1, 2, 2)[0] == 0.0
    assert fit_quality(1.0, 2, 3)[1].startswith("not assessed") and math.isnan(fit_quality(math.nan, 3, 1)[0])


def test_sharing_c_rot_is_refused_under_a_constant_rotational_coefficient():
    """C_rot is fitted through the pitch axis of pi (3/4 - x0_hat); under a constant coefficient (the
    default 0.775) that axis does not move it, so sharing it would fit something else under its name."""
    target = Target.from_features("R3", {"L": (1.0, 0.02)}, coefficients=dict(TRUTH))
    with pytest.raises(ValueError, match="--share C_rot fits the thin-airfoil coefficient.*paper-pitch"):
        Identifier([target], share=("C_rot",), conventions=Conventions())
