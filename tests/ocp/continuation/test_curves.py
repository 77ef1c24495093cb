"""Two-parameter curves of bifurcations (``ocp.continuation.curves``) against exact answers.

The forced Hopf normal form ``_systems.stuart_landau`` (R = |z|^2 on the forced cycle,
nu = w - 2 pi): its cycles satisfy ``F^2 = G(R) = R [(R - a)^2 + (b R - nu)^2]``, so

- the fold curve in (F, nu) is the discriminant of that cubic in R: ``G'(R) = 0`` with
  ``F^2 = G(R)``, and it ends at the cusps ``G' = G'' = 0``, i.e. where
  ``(a + b nu)^2 = 3/4 (1 + b^2)(a^2 + nu^2)``, ``R = 2 (a + b nu) / (3 (1 + b^2))``;
- the torus curve is ``R = a / 2`` (the rotating frame's trace ``2a - 4R`` vanishes) where the
  determinant ``(nu - a b)^2 - (1 + b^2) a^2 / 4`` is positive, the pair at the angle
  ``sqrt(det)``: the strong resonance 1:1 where the determinant vanishes (the curve ends there),
  1:4 and 1:3 where the angle is pi/2 and 2 pi/3.

``_systems.stuart_landau_pitchfork`` adds a transverse coordinate with an exact
symmetry-breaking branch point at ``mu = c R``, continued on the half-period map.
"""
import math

import numpy as np
import pytest

from ocp.continuation.arclength import Arclength, ArclengthOptions
from ocp.continuation.curves import CurveOptions, CurveSystem, follow_curve, half_map_pair, pair_cosine, pick_pair
from ocp.continuation.follow import FollowOptions, follow
from ocp.continuation.periodic import PeriodicOrbitSystem
from tests.ocp.continuation._systems import (W, forced_cycle, stuart_landau, stuart_landau_folds,
                                             stuart_landau_pitchfork)

BRANCH = FollowOptions(arclength=ArclengthOptions(step=0.05, max_step=0.2), confirm=False)
CURVE = CurveOptions(arclength=ArclengthOptions(step=0.05, max_step=0.1, max_points=300))


def branch_bifurcations(a, nu, b, F0, F1):
    system = PeriodicOrbitSystem(stuart_landau(), [a, W + nu, b, F0], 3, name="F")
    x0, _ = forced_cycle(a, nu, b, F0)
    br = follow(system, x0, F0, F1, BRANCH)
    assert br.outcome.ok, br.outcome
    return br.bifurcations


def sl_curve(kind, a, nu, b, F0, F1, nu_box, fd="forward"):
    bif = branch_bifurcations(a, nu, b, F0, F1)[0]
    assert bif.kind == kind
    cs = CurveSystem(stuart_landau(), [a, W + nu, b, F0], (3, 1), kind, names=("F", "w"), fd=fd)
    curve = follow_curve(cs, bif.point.x0, (bif.parameter, W + nu), ((0.05, 5.0), (W + nu_box[0], W + nu_box[1])),
                         CURVE, critical=bif.critical)
    return curve, cs


def folds_near_cusp(a, nu, b):
    """``stuart_landau_folds``, with the double root at a cusp kept (rounding gives it an
    imaginary part of the square root of the error)."""
    R = np.roots([3 * (1 + b ** 2), -4 * (a + b * nu), a ** 2 + nu ** 2])
    R = [r.real for r in R if abs(r.imag) < 1e-3 and r.real > 0]
    return [math.sqrt(r * ((r - a) ** 2 + (b * r - nu) ** 2)) for r in R] or stuart_landau_folds(a, nu, b)


def exact_cusps(a, b):
    """(F, nu) of the cusps: (a + b nu)^2 = 3/4 (1 + b^2)(a^2 + nu^2) with R > 0."""
    k = 0.75 * (1 + b * b)
    out = []
    for nu in np.roots([b * b - k, 2 * a * b, a * a - k * a * a]):
        if abs(nu.imag) > 1e-12:
            continue
        nu = nu.real
        R = 2 * (a + b * nu) / (3 * (1 + b * b))
        if R > 0:
            out.append((math.sqrt(R * ((R - a) ** 2 + (b * R - nu) ** 2)), nu))
    return sorted(out, key=lambda c: c[1])


@pytest.fixture(scope="module", params=[(1.0, 0.3, 0.0), (1.0, 1.0, 0.5)], ids=["b=0", "b=0.5"])
def fold_curve(request):
    a, nu, b = request.param
    curve, cs = sl_curve("fold", a, nu, b, 0.1, 1.5, (-1.0, 2.0))
    return curve, cs, (a, b)


def test_the_fold_curve_is_the_discriminant_of_the_frequency_response(fold_curve):
    curve, _, (a, b) = fold_curve
    assert curve.outcome.ok, curve.outcome
    assert len(curve.points) > 20
    for p in curve.points:
        F, nu = p.parameters[0], p.parameters[1] - W
        R = float(p.x0 @ p.x0)
        # on the response curve, at a double root of F^2 = G(R)
        assert abs(math.sqrt(R * ((R - a) ** 2 + (b * R - nu) ** 2)) - F) < 1e-7
        assert abs(3 * (1 + b * b) * R * R - 4 * (a + b * nu) * R + a * a + nu * nu) < 1e-6
        # so F is one of the exact folds at this nu (they merge at the cusps)
        assert min(abs(F - f) for f in folds_near_cusp(a, nu, b)) < 1e-4
        assert abs(p.critical - 1) < 1e-6 and abs(p.test) < 1e-7


def test_the_fold_curve_ends_at_the_exact_cusps(fold_curve):
    curve, _, (a, b) = fold_curve
    # both cusps lie inside nu in [-1, 2] for these coefficients: each run ends at one
    assert [e.kind for e in curve.ends] == ["cusp", "cusp"]
    cusps = [s for s in curve.specials if s.kind == "cusp"]
    assert len(cusps) == 2 and all(s.outcome.ok and s.ends for s in cusps)
    found = sorted(((s.point.parameters[0], s.point.parameters[1] - W) for s in cusps), key=lambda c: c[1])
    for (F, nu), (F_ex, nu_ex) in zip(found, exact_cusps(a, b)):
        assert abs(F - F_ex) < 1e-4 and abs(nu - nu_ex) < 1e-4
    # the curve's first and last points are the cusps, labelled
    assert curve.points[0].label == curve.points[-1].label == "cusp"


def test_the_torus_curve_is_exact_and_ends_at_the_strong_resonance():
    a, nu, b = 1.0, 1.0, 0.0
    curve, _ = sl_curve("torus", a, nu, b, 0.2, 1.5, (0.0, 3.0))
    assert curve.outcome.ok, curve.outcome
    R = a / 2
    for p in curve.points:
        F, n_ = p.parameters[0], p.parameters[1] - W
        assert abs(F - math.sqrt(R * ((R - a) ** 2 + (b * R - n_) ** 2))) < 1e-4
        assert abs(float(p.x0 @ p.x0) - R) < 1e-6
        assert abs(p.test) < 1e-7  # mu_a mu_b = 1
        if p.label != "resonance_1_1":  # there the pair is double: each member only to sqrt(rounding)
            assert abs(abs(p.critical) - 1) < 1e-7
        det = (n_ - a * b) ** 2 - (1 + b * b) * a * a / 4
        if det > 1e-3:  # away from the 1:1 point, where the angle is a square root
            assert abs(np.angle(p.critical) - math.sqrt(det)) < 1e-6
    # towards smaller nu: the 1:1 resonance, det = 0 at nu = a / 2 (F = 1/2); towards larger nu
    # the box's edge nu = 3, before the 1:2 resonance at nu = sqrt(pi^2 + 1/4) = 3.18
    assert [e.kind for e in curve.ends] == ["resonance_1_1", "boundary"]
    first, last = curve.points[0], curve.points[-1]
    assert abs(first.parameters[1] - W - 0.5) < 1e-4 and abs(first.parameters[0] - 0.5) < 1e-4
    assert last.parameters[1] == pytest.approx(W + 3.0, abs=1e-12) and last.label == "boundary"
    passed = {s.kind: s.point.parameters[1] - W for s in curve.specials if not s.ends}
    assert set(passed) == {"resonance_1_4", "resonance_1_3"}
    assert abs(passed["resonance_1_4"] - math.sqrt(math.pi ** 2 / 4 + 0.25)) < 1e-4
    assert abs(passed["resonance_1_3"] - math.sqrt(4 * math.pi ** 2 / 9 + 0.25)) < 1e-4
    # ordered along the curve, the start in between
    s = [p.arclength for p in curve.points]
    assert all(np.diff(s) > 0) and curve.points[curve.start].label == "start"


def test_the_torus_curve_with_a_frequency_pull():
    # b = 0.5: det = (nu - 1/2)^2 - 5/16, the 1:1 point at nu = 1/2 + sqrt(5)/4
    a, nu, b = 1.0, 1.6, 0.5
    curve, _ = sl_curve("torus", a, nu, b, 0.2, 1.5, (0.5, 2.5))
    assert curve.outcome.ok, curve.outcome
    assert curve.ends[0].kind == "resonance_1_1"
    n_11 = curve.points[0].parameters[1] - W
    assert abs(n_11 - (0.5 + math.sqrt(5) / 4)) < 1e-4
    for p in curve.points:
        F, n_ = p.parameters[0], p.parameters[1] - W
        assert abs(F - math.sqrt(0.5 * (0.25 + (0.25 - n_) ** 2))) < 1e-4


@pytest.mark.parametrize("kind, intervals", [("fold", 1), ("torus", 1), ("torus", 3)])
def test_the_test_function_gradient_against_central_differences(kind, intervals):
    """The Jacobian of [F; g] (g's row by forward differences of the monodromy, F's by the
    variational equations) against central differences of the whole residual; with 3 shooting
    intervals the nodes' differences re-integrate their own interval only."""
    a, nu, b = (1.0, 0.3, 0.0) if kind == "fold" else (1.0, 1.0, 0.0)
    bif = branch_bifurcations(a, nu, b, 0.1 if kind == "fold" else 0.2, 1.5)[0]
    cs = CurveSystem(stuart_landau(), [a, W + nu, b, 0.1], (3, 1), kind, names=("F", "w"), log=(True, False),
                     weight=3.0, intervals=intervals)
    y = cs.point(bif.point.x0, (bif.parameter, W + nu))
    y = y + 1e-3 * np.cos(np.arange(y.size))  # off the curve
    ref = cs.reference(cs._integrate(y).critical, (bif.critical, np.conj(bif.critical)) if kind == "torus" else None)
    ev, ref, grad = cs.fresh(y, previous=ref if kind == "torus" else None)
    J = np.column_stack([ev.F_u, ev.F_lam])

    def residual(z):
        parts = cs._integrate(z)
        return np.concatenate([parts.F, [cs.test(parts.critical, ref)]])

    Jc = np.zeros_like(J)
    for j in range(y.size):
        e = np.zeros(y.size)
        e[j] = 1e-5
        Jc[:, j] = (residual(y + e) - residual(y - e)) / 2e-5
    assert np.max(np.abs(J[:-1] - Jc[:-1])) < 1e-6  # the F rows: exact sensitivities
    assert np.max(np.abs(J[-1] - Jc[-1])) < 1e-4 * max(1.0, np.max(np.abs(Jc[-1])))
    # central differences in the system itself agree with forward ones to the same accuracy
    cs_c = CurveSystem(stuart_landau(), [a, W + nu, b, 0.1], (3, 1), kind, names=("F", "w"), log=(True, False),
                       weight=3.0, fd="central", fd_step=1e-5, intervals=intervals)
    assert np.max(np.abs(cs_c.gradient(y, ref) - Jc[-1])) < 1e-6 * max(1.0, np.max(np.abs(Jc[-1])))


def test_a_pitchfork_curve_on_the_half_period_map():
    a, nu, b, F, c = 1.0, 1.0, 0.0, 0.5, 1.0
    p = [a, W + nu, b, F, 0.0, c]
    z0, R = forced_cycle(a, nu, b, F)
    system = PeriodicOrbitSystem(stuart_landau_pitchfork(), p, 4, name="mu")
    br = follow(system, np.r_[z0, 0.0], 0.0, 1.0, BRANCH)
    assert [x.kind for x in br.bifurcations] == ["branch_point"]
    bp = br.bifurcations[0]
    # the branch locates it where the transverse multiplier exp(mu - c R) is 1 (its test
    # function, the bordered determinant, has a simple zero there although that row decouples)
    assert bp.outcome.ok and abs(bp.parameter - c * R) < 1e-6 and abs(bp.critical - 1) < 1e-6
    S = -np.eye(3)
    cs = CurveSystem(stuart_landau_pitchfork(), p, (4, 3), "branch_point", symmetry=S, names=("mu", "F"))
    curve = follow_curve(cs, bp.point.x0, (bp.parameter, F), ((-1.0, 3.0), (0.2, 1.2)), CURVE)
    assert curve.outcome.ok and [e.kind for e in curve.ends] == ["boundary", "boundary"]
    assert curve.points[0].parameters[1] == pytest.approx(0.2) and curve.points[-1].parameters[1] == pytest.approx(1.2)
    for q in curve.points:
        mu, FF = q.parameters
        assert abs(mu - c * forced_cycle(a, nu, b, FF)[1]) < 1e-6  # mu = c R(F), exactly
        assert abs(q.critical - 1) < 1e-6 and abs(q.x0[2]) < 1e-12  # on the symmetric cycle, y = 0
    # the half map's Jacobian squared is the full period's monodromy
    q = curve.points[curve.start]
    full = PeriodicOrbitSystem(stuart_landau_pitchfork(), [a, W + nu, b, q.parameters[1], 0.0, c], 4)
    M = full.monodromy_block(full.evaluate(full.reduced(q.x0), q.parameters[0]))
    assert np.max(np.abs(M - q.monodromy)) < 1e-7
    # why the half map: on the full period map the defining system is singular at the pitchfork
    # (the antisymmetric direction is in the null space of every row), on the half map it is not
    arc = Arclength(cs, CURVE.arclength)
    y = cs.point(q.x0, q.parameters)
    ev_half, _, _ = cs.fresh(y, previous=None)
    full_fold = CurveSystem(stuart_landau_pitchfork(), p, (4, 3), "fold", names=("mu", "F"))
    ev_full, _, _ = full_fold.fresh(y)
    sv_half = np.linalg.svd(arc.jacobian(ev_half), compute_uv=False)[-1]
    sv_full = np.linalg.svd(arc.jacobian(ev_full), compute_uv=False)[-1]
    assert sv_half > 1e-2 and sv_full < 1e-6


def test_multiple_shooting_gives_the_same_curve():
    """The b = 0.5 fold curve by 3 shooting intervals: the same exact cusps, and the symmetric
    pitchfork's curve by 2 intervals of the half-period map."""
    a, nu, b = 1.0, 1.0, 0.5
    bif = branch_bifurcations(a, nu, b, 0.1, 1.5)[0]
    cs = CurveSystem(stuart_landau(), [a, W + nu, b, 0.1], (3, 1), "fold", names=("F", "w"), intervals=3)
    curve = follow_curve(cs, bif.point.x0, (bif.parameter, W + nu), ((0.05, 5.0), (W - 1.0, W + 2.0)), CURVE)
    assert curve.outcome.ok and [e.kind for e in curve.ends] == ["cusp", "cusp"]
    found = sorted(((s.point.parameters[0], s.point.parameters[1] - W) for s in curve.specials), key=lambda c: c[1])
    for (F, n_), (F_ex, nu_ex) in zip(found, exact_cusps(a, b)):
        assert abs(F - F_ex) < 1e-4 and abs(n_ - nu_ex) < 1e-4
    for p in curve.points:
        assert abs(p.critical - 1) < 1e-6 and p.residual < 1e-8
    p_ = [1.0, W + 1.0, 0.0, 0.5, 0.0, 1.0]
    z0, R = forced_cycle(1.0, 1.0, 0.0, 0.5)
    cs2 = CurveSystem(stuart_landau_pitchfork(), p_, (4, 3), "branch_point", symmetry=-np.eye(3), names=("mu", "F"),
                      intervals=2)
    curve2 = follow_curve(cs2, np.r_[z0, 0.0], (R, 0.5), ((-1.0, 3.0), (0.2, 1.2)), CURVE)
    assert curve2.outcome.ok
    for q in curve2.points:
        assert abs(q.parameters[0] - forced_cycle(1.0, 1.0, 0.0, q.parameters[1])[1]) < 1e-6


@pytest.mark.parametrize("kind", ["fold", "torus"])
def test_a_symmetric_orbits_fold_and_torus_on_the_half_period_map(kind):
    """The forced cycle is symmetric (z -> -z with half a period: S = -I): its fold and torus
    curves continued on the half-period map are the same exact curves, ending at the same exact
    cusp and 1:1 resonance (where D's pair meets at +1 or -1, M's at +1)."""
    a, nu, b = (1.0, 0.3, 0.0) if kind == "fold" else (1.0, 1.0, 0.0)
    bif = branch_bifurcations(a, nu, b, 0.1 if kind == "fold" else 0.2, 1.5)[0]
    cs = CurveSystem(stuart_landau(), [a, W + nu, b, 0.1], (3, 1), kind, names=("F", "w"), symmetry=-np.eye(2))
    curve = follow_curve(cs, bif.point.x0, (bif.parameter, W + nu), ((0.05, 5.0), (W, W + 3.0)), CURVE,
                         critical=bif.critical)
    assert curve.outcome.ok, curve.outcome
    if kind == "fold":
        assert [e.kind for e in curve.ends] == ["boundary", "cusp"]
        F, n_ = curve.points[-1].parameters[0], curve.points[-1].parameters[1] - W
        assert abs(F - math.sqrt(8 / 27)) < 1e-4 and abs(n_ - 1 / math.sqrt(3)) < 1e-4
        for p in curve.points:
            n_, R = p.parameters[1] - W, float(p.x0 @ p.x0)
            assert abs(3 * R * R - 4 * R + 1 + n_ * n_) < 1e-6 and abs(p.critical - 1) < 1e-6
    else:
        assert [e.kind for e in curve.ends] == ["resonance_1_1", "boundary"]
        first = curve.points[0]
        assert abs(first.parameters[0] - 0.5) < 1e-4 and abs(first.parameters[1] - W - 0.5) < 1e-4
        for p in curve.points:
            n_ = p.parameters[1] - W
            assert abs(p.parameters[0] - math.sqrt(0.5 * (0.25 + n_ * n_))) < 1e-4
            det = n_ * n_ - 0.25
            if det > 1e-3:  # M's pair, the squares of D's, at the exact angle
                assert abs(np.angle(p.critical) - math.sqrt(det)) < 1e-6
        assert {s.kind for s in curve.specials if not s.ends} == {"resonance_1_4", "resonance_1_3"}


def test_refusals():
    with pytest.raises(ValueError, match="half-period symmetry"):
        CurveSystem(stuart_landau(), [1, W, 0, 0.5], (3, 1), "branch_point")
    with pytest.raises(ValueError, match="kind"):
        CurveSystem(stuart_landau(), [1, W, 0, 0.5], (3, 1), "hopf")
    with pytest.raises(ValueError, match="full period map"):
        CurveSystem(stuart_landau(), [1, W, 0, 0.5], (3, 1), "period_doubling", symmetry=-np.eye(2))
    with pytest.raises(ValueError, match="indices"):
        CurveSystem(stuart_landau(), [1, W, 0, 0.5], (3, 3), "fold")
    cs = CurveSystem(stuart_landau(), [1, W + 0.3, 0, 0.5], (3, 1), "fold")
    x0, _ = forced_cycle(1.0, 0.3, 0.0, 0.5)
    with pytest.raises(ValueError, match="outside the box"):
        follow_curve(cs, x0, (0.5, W + 0.3), ((0.6, 1.0), (W, W + 1)))


def test_pair_helpers():
    mu = np.array([0.5 + 0.8j, 0.5 - 0.8j, 0.1, -0.2])
    assert pick_pair(mu, (0.5 + 0.8j, 0.5 - 0.8j)) == (0.5 + 0.8j, 0.5 - 0.8j)
    assert pick_pair(mu, (0.2, -0.1)) == (0.1, -0.2)  # two real ones, in the reference's order
    assert pair_cosine((np.exp(1j), np.exp(-1j))) == pytest.approx(math.cos(1.0))
    assert pair_cosine((2.0, 0.5)) == pytest.approx(1.25)  # a real pair of product 1: > 1
    assert math.isnan(pair_cosine((2.0, -0.5)))
    # the half-period map's pair of the wing's torus at k_d = 289.68: -sqrt(mu) in the lower half plane
    mu = 0.3426655 + 0.9394575j
    d = np.array([-0.8193490 + 0.5732951j, -0.8193490 - 0.5732951j, -0.036, -0.0047, 4e-9, 3e-11])
    a, b = half_map_pair(d, mu)
    assert abs(a ** 2 - mu) < 1e-6 and b == np.conj(a) and a.imag < 0


def test_a_pitchfork_is_confirmed_by_its_second_branch():
    # the pitchfork's second branch is known exactly: the forced cycle with y = +-sqrt(mu - c R)
    a, nu, b, F, c = 1.0, 1.0, 0.0, 0.5, 1.0
    z0, R = forced_cycle(a, nu, b, F)
    system = PeriodicOrbitSystem(stuart_landau_pitchfork(), [a, W + nu, b, F, 0.0, c], 4, name="mu")
    br = follow(system, np.r_[z0, 0.0], 0.0, 1.0, FollowOptions(arclength=BRANCH.arclength, switch_step=0.05))
    (bp,) = br.bifurcations
    conf = bp.confirmation
    assert bp.kind == "branch_point" and conf.second_branch is True, conf
    assert conf.confirmed is True, conf.note
    assert "a second branch crosses it" in conf.note
    mu2 = conf.second_branch_value
    assert mu2 > c * R  # the second branch is on the side where y = 0 is unstable
    # its orbit differs from the symmetric cycle at mu2 in y only: by sqrt(mu2 - c R)
    assert conf.second_branch_separation * 0.05 == pytest.approx(math.sqrt(mu2 - c * R), rel=1e-5)
    row = bp.row()
    assert row["second_branch"] is True and row["second_branch_value"] == mu2
