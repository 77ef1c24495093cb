"""The forced Duffing oscillator continued in the forcing frequency: its two folds against harmonic balance.

``x'' + c x' + x + g x^3 = F cos(w t)`` (hardening, c = 0.2, g = 1, F = 0.5) in tau = w t / (2 pi),
so that the period is 1 whatever w (``_systems.duffing``). The reference is written here,
independently of the code under test: harmonic balance on 25 harmonics (the cubic by
alternating frequency-time on 128 samples, numpy), whose folds are solved as the extended system
``R(c, w) = 0, R_c phi = 0, phi . phi0 = 1`` by scipy from the first-harmonic folds.
"""
import math

import numpy as np
import pytest
from scipy.optimize import root

from ocp.continuation.arclength import ArclengthOptions
from ocp.continuation.follow import FollowOptions, follow
from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp.continuation._systems import duffing

C, G, F = 0.2, 1.0, 0.5
N_HARMONICS, N_SAMPLES = 25, 128


class HarmonicBalance:
    """x(t) = a0 + sum_k a_k cos(k w t) + b_k sin(k w t), k = 1..N: coefficients (a0, a_1..a_N, b_1..b_N)."""

    def __init__(self, n=N_HARMONICS, m=N_SAMPLES, forcing=F):
        self.n, self.F = n, forcing
        th = 2 * np.pi * np.arange(m) / m
        k = np.arange(1, n + 1)
        self.T = np.hstack([np.ones((m, 1)), np.cos(np.outer(th, k)), np.sin(np.outer(th, k))])
        self.P = np.linalg.pinv(self.T)
        self.k = k

    def linear(self, w):
        n, k = self.n, self.k
        L = np.zeros((2 * n + 1, 2 * n + 1))
        L[0, 0] = 1.0
        d = 1 - (k * w) ** 2
        L[1:n + 1, 1:n + 1] = np.diag(d)
        L[n + 1:, n + 1:] = np.diag(d)
        L[1:n + 1, n + 1:] = np.diag(C * k * w)
        L[n + 1:, 1:n + 1] = np.diag(-C * k * w)
        return L

    def residual(self, c, w):
        f = np.zeros(2 * self.n + 1)
        f[1] = self.F
        return self.linear(w) @ c + self.P @ (G * (self.T @ c) ** 3) - f

    def jacobian(self, c, w):
        return self.linear(w) + self.P @ (3 * G * (self.T @ c)[:, None] ** 2 * self.T)

    def state(self, c, w):
        """(x(0), x'(0)) of the harmonic series."""
        n = self.n
        return np.array([c[0] + c[1:n + 1].sum(), (self.k * w * c[n + 1:]).sum()])

    def first_harmonic(self, A, w):
        """Coefficients of the first-harmonic solution of amplitude A at w (x^3 -> 3/4 A^2 x)."""
        kappa = 1 + 0.75 * G * A ** 2
        den = (kappa - w ** 2) ** 2 + (C * w) ** 2
        c = np.zeros(2 * self.n + 1)
        c[1], c[self.n + 1] = self.F * (kappa - w ** 2) / den, self.F * C * w / den
        return c

    def folds(self):
        """The two folds in w: [(w, coefficients)] by increasing w."""
        A = np.linspace(0.05, 3.0, 20001)
        kappa = 1 + 0.75 * G * A ** 2
        disc = (2 * kappa - C ** 2) ** 2 - 4 * (kappa ** 2 - (self.F / A) ** 2)
        ok = disc >= 0
        w = np.sqrt(((2 * kappa - C ** 2) + np.sqrt(np.where(ok, disc, 0))) / 2)
        w[~ok] = np.nan
        interior = [i for i in range(1, A.size - 1) if ok[i - 1] and ok[i + 1]
                    and (w[i] - w[i - 1]) * (w[i + 1] - w[i]) < 0]
        out = []
        size = 2 * self.n + 1
        for i in interior:
            c0 = self.first_harmonic(A[i], w[i])
            phi0 = np.linalg.svd(self.jacobian(c0, w[i]))[2][-1]

            def ext(z):
                c, ww, phi = z[:size], z[size], z[size + 1:]
                return np.concatenate([self.residual(c, ww), self.jacobian(c, ww) @ phi, [phi @ phi0 - 1]])

            sol = root(ext, np.concatenate([c0, [w[i]], phi0]), method="hybr", tol=1e-13)
            # judged by the residual: hybr may report that it cannot improve a solution at rounding
            assert np.max(np.abs(ext(sol.x))) < 1e-11, sol.message
            out.append((float(sol.x[size]), sol.x[:size]))
        assert len(out) == 2, "the first-harmonic curve should have two folds at these coefficients"
        return sorted(out, key=lambda f: f[0])


@pytest.fixture(scope="module")
def reference():
    return HarmonicBalance().folds()


@pytest.fixture(scope="module")
def branch():
    system = PeriodicOrbitSystem(duffing(), [0.8, C, G, F], 0, name="w")
    hb = HarmonicBalance()
    x0 = hb.state(hb.first_harmonic(0.6, 0.8), 0.8)  # a rough guess: the corrector's Newton finishes it
    opts = FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.25))
    return follow(system, x0, 0.8, 2.4, opts), system


def test_harmonic_balance_has_converged_in_the_harmonics(reference):
    coarse = HarmonicBalance(n=15, m=64).folds()
    assert max(abs(a[0] - b[0]) for a, b in zip(coarse, reference)) < 1e-10


def test_two_folds_agree_with_harmonic_balance(branch, reference):
    br, system = branch
    assert br.outcome.ok, br.outcome
    folds = [b for b in br.bifurcations if b.kind == "fold"]
    assert len(folds) == 2
    # the branch meets the upper fold first (jump down), then the lower (jump up)
    assert folds[0].parameter > folds[1].parameter
    for fold, (w_ref, c_ref) in zip(sorted(folds, key=lambda b: b.parameter), reference):
        assert fold.outcome.ok
        assert abs(fold.parameter - w_ref) < 1e-4
        assert abs(fold.critical - 1) < 1e-4
        hb = HarmonicBalance()
        assert np.max(np.abs(fold.point.x0 - hb.state(c_ref, w_ref))) < 1e-4


def test_the_parameter_turns_back_twice(branch):
    br, _ = branch
    signs = np.sign([p.tangent_parameter for p in br.points if not p.label])
    assert np.count_nonzero(np.diff(signs)) == 2


def test_liouville_determinant_along_the_branch(branch):
    # det M = exp(int tr f_x) = exp(-c 2 pi / w): the damping over one period of the drive
    br, _ = branch
    for p in br.points:
        assert abs(np.linalg.det(p.monodromy) - math.exp(-C * 2 * math.pi / p.parameter)) < 1e-7


def test_the_folds_change_stability_and_transients_confirm_it(branch):
    br, _ = branch
    for fold in br.bifurcations:
        c = fold.confirmation
        assert c is not None and c.confirmed, c
        assert {c.before.observed, c.after.observed} == {"decays", "grows"}
    # stable, unstable between the folds, stable again
    stable = [p.stable for p in br.points if not p.label]
    runs = [s for i, s in enumerate(stable) if i == 0 or s != stable[i - 1]]
    assert runs == [True, False, True]


@pytest.fixture(scope="module")
def fold_curves(branch):
    """Both folds of the branch continued in (w, F), F from 0.05 to 1.2."""
    from ocp.continuation.curves import CurveOptions, CurveSystem, follow_curve

    br, _ = branch
    out = []
    for fold in br.bifurcations:
        cs = CurveSystem(duffing(), [0.8, C, G, F], (0, 3), "fold", names=("w", "F"))
        out.append(follow_curve(cs, fold.point.x0, (fold.parameter, F), ((0.5, 4.0), (0.05, 1.2)),
                                CurveOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2, max_points=300))))
    return out


def test_the_fold_curves_agree_with_harmonic_balance(fold_curves):
    for curve in fold_curves:
        assert curve.outcome.ok, curve.outcome
        # from F = 0.5 up to the box's edge F = 1.2, and down to the cusp where the two folds meet
        assert [e.kind for e in curve.ends] == ["cusp", "boundary"]
        assert curve.points[-1].parameters[1] == pytest.approx(1.2, abs=1e-12)
        # near the cusp too (3 % above its forcing: the first-harmonic seeds of the reference
        # have folds there)
        pts = [p for p in curve.points if p.parameters[1] >= 1.03 * curve.points[0].parameters[1]]
        for p in [pts[0], pts[len(pts) // 3], pts[2 * len(pts) // 3], pts[-1]]:
            w, forcing = p.parameters
            hb = HarmonicBalance(forcing=forcing)
            w_ref, c_ref = min(hb.folds(), key=lambda f: abs(f[0] - w))
            assert abs(w - w_ref) < 1e-4
            assert np.max(np.abs(p.x0 - hb.state(c_ref, w_ref))) < 1e-4
            assert abs(p.critical - 1) < 1e-6


def test_the_two_fold_curves_end_at_the_same_cusp(fold_curves):
    cusps = [c.specials[0] for c in fold_curves]
    assert all(s.kind == "cusp" and s.outcome.ok for s in cusps)
    (w1, F1), (w2, F2) = (s.point.parameters for s in cusps)
    assert abs(w1 - w2) < 1e-6 and abs(F1 - F2) < 1e-6
    assert 0.05 < F1 < 0.5  # the hysteresis closes at a small forcing
