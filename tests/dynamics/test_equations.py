"""Equations of motion: conservation, linear modes, derivatives, rest, smoothing limit, joint torques."""
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pandas as pd
import pytest
import scipy.integrate
import scipy.linalg

from dynamics import Conventions, Morphology, build_model
from ocp import ShootingOptions, Simulator

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)
P_R3 = [R3["k_s"], R3["k_r"], R3["k_d"], R3["C_in"]]
CONSERVATIVE = Conventions(include_aerodynamics=False, added_mass="none")
"""Without air: no circulatory loads and no added mass (which include_aerodynamics=False leaves on)."""
DATA = Path(__file__).resolve().parents[1] / "data"


def _integrate(model, x0, p, t_grid, tol=1e-12, method="adams"):
    """States (6, N) on ``t_grid`` with a tight CVODES (Adams: the system is not stiff without air)."""
    opts = dict(abstol=tol, reltol=tol, max_num_steps=10 ** 6, linear_multistep_method=method)
    integ = ca.integrator("I", "cvodes", model.ode, float(t_grid[0]), list(t_grid[1:]), opts)
    xf = np.array(integ(x0=x0, p=p)["xf"])
    return np.hstack([np.asarray(x0, dtype=float)[:, None], xf])


def _energy(model, X, t, p):
    return np.array(model.outputs.map(X.shape[1])(X, t, p)[4]).ravel()


@pytest.fixture(scope="module")
def conservative():
    return build_model(CONSERVATIVE)


def test_energy_is_conserved_without_air_and_input(conservative):
    """Kinetic + springs + gravity over 40 wingbeats from a large, fully 3-D initial state."""
    x0 = np.array([0.3, 0.05, -0.4, 1.0, -0.5, 2.0])
    p = P_R3[:3] + [0.0]
    t = np.linspace(0.0, 40.0, 4001)
    drifts = []
    for tol in (1e-11, 1e-12):
        E = _energy(conservative, _integrate(conservative, x0, p, t, tol), t, p)
        drifts.append(np.max(np.abs(E - E[0])) / abs(E[0]))
    assert drifts[-1] < 1e-8
    assert drifts[-1] < drifts[0]  # the drift is the integrator's, it falls with the tolerance


def test_energy_is_conserved_by_the_shipped_bdf_simulator(conservative):
    sim = Simulator(conservative, ShootingOptions(n_wingbeats=40, n_average=1, rtol=1e-14, atol=1e-14))
    res = sim.run(R3["k_s"], R3["k_r"], R3["k_d"], 0.0, x0=[0.3, 0.05, -0.4, 1.0, -0.5, 2.0])
    # undriven: the motion is integrated and in range, but no input power means no PL
    assert res.in_range and res.status == "failed: PL is not finite (no input power at C_in = 0)", res.status
    E = sim.dense_outputs(res)["energy"]
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-8


def test_input_work_equals_energy_gain_without_air(conservative):
    """dE/dt = tau_in dphi/dt: the 'power' output integrates to the energy change."""
    morph = conservative.morphology
    t = np.linspace(0.0, 3.0, 3001)
    X = _integrate(conservative, np.zeros(6), P_R3, t)
    out = conservative.outputs.map(len(t))(X, t, P_R3)
    E, P = np.array(out[4]).ravel(), np.array(out[1]).ravel()
    work = scipy.integrate.simpson(P, x=t) / morph.f  # J (t in wingbeats)
    gain = (E[-1] - E[0]) * morph.torque_scale
    assert work == pytest.approx(gain, rel=1e-6)


def _linear_frequencies(morph, conv, k_s, k_r, k_d):
    """Natural frequencies [per wingbeat] of the linearization at q = 0 (gravity off).

    At q = 0 the Euler axes of (phi, theta, psi) are the wing's (z, x, y) axes, so
    M = J^T I J / I_xx picks I_zz, I_xx, I_yy and couples phi with psi through the product
    of inertia -int y z dm, which is +I_yz when the chord lies at z < 0 (chord_side = -1).
    """
    prod = -conv.chord_side * morph.I_yz
    M = np.array([[morph.I_zz, 0.0, prod], [0.0, morph.I_xx, 0.0], [prod, 0.0, morph.I_yy]]) / morph.I_xx
    K = np.diag([k_s, k_d, k_r])
    w2, V = scipy.linalg.eigh(K, M)
    return np.sqrt(w2) / (2 * math.pi), V


def test_linear_frequencies_match_the_hand_computed_reference():
    ref = pd.read_csv(DATA / "natural_frequencies_r3.csv", comment="#")["frequency_per_wingbeat"].to_numpy()
    freqs, _ = _linear_frequencies(Morphology.fruit_fly(), CONSERVATIVE, R3["k_s"], R3["k_r"], R3["k_d"])
    np.testing.assert_allclose(freqs, ref, rtol=1e-9)


def _zero_crossing_frequency(t, y):
    s = np.sign(y)
    i = np.where(s[:-1] * s[1:] < 0)[0]
    # a sinusoid has no curvature at its zeros: linear interpolation is accurate to O(h^3)
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return (len(tc) - 1) / (2 * (tc[-1] - tc[0]))


@pytest.mark.parametrize("chord_side", [-1, 1])
def test_small_oscillations_at_the_analytic_natural_frequencies(chord_side):
    conv = CONSERVATIVE.with_(include_gravity=False, chord_side=chord_side)
    model = build_model(conv)
    k_s, k_r, k_d = R3["k_s"], R3["k_r"], R3["k_d"]
    freqs, V = _linear_frequencies(model.morphology, conv, k_s, k_r, k_d)
    t = np.linspace(0.0, 20.0, 20 * 400 + 1)
    for k in range(3):
        mode = V[:, k] / np.abs(V[:, k]).max()
        X = _integrate(model, np.r_[1e-4 * mode, 0.0, 0.0, 0.0], [k_s, k_r, k_d, 0.0], t)
        j = int(np.argmax(np.abs(mode)))
        measured = _zero_crossing_frequency(t, X[j])
        assert measured == pytest.approx(freqs[k], rel=1e-6), f"mode {k}"
        # the other coordinates move in the mode's fixed proportion
        for i in range(3):
            np.testing.assert_allclose(X[i], mode[i] / mode[j] * X[j], atol=1e-4 * 1e-4)  # nonlinear coupling is O(amplitude^2)


def test_product_of_inertia_couples_stroke_and_rotation():
    """With I_yz = 0 the modes are the three single-angle oscillators; I_yz shifts two of them."""
    morph, conv = Morphology.fruit_fly(), CONSERVATIVE
    k_s, k_r, k_d = 33.92, 8.0, 1410.0
    single = np.sort([math.sqrt(k_s * morph.I_xx / morph.I_zz), math.sqrt(k_d),
                      math.sqrt(k_r * morph.I_xx / morph.I_yy)]) / (2 * math.pi)
    uncoupled, _ = _linear_frequencies(morph.with_(I_yz=0.0), conv, k_s, k_r, k_d)
    np.testing.assert_allclose(uncoupled, single, rtol=1e-12)
    coupled, _ = _linear_frequencies(morph, conv, k_s, k_r, k_d)
    assert coupled[0] < uncoupled[0] * 0.99 and coupled[1] > uncoupled[1] * 1.01  # modes repel
    # resonant k_s puts the uncoupled stroke at the drive frequency (1 per wingbeat)
    assert math.sqrt(morph.resonant_k_s * morph.I_xx / morph.I_zz) / (2 * math.pi) == pytest.approx(1.0, rel=1e-14)


def _jacobians(model):
    x, t, p = ca.SX.sym("x", 6), ca.SX.sym("t"), ca.SX.sym("p", 4)
    xdot = model.rhs(x, t, p)
    return ca.Function("rhs_jacobians", [x, t, p], [ca.jacobian(xdot, x), ca.jacobian(xdot, p), ca.jacobian(xdot, t)])


def _random_states(rng, n):
    return [np.r_[rng.uniform(-0.8, 0.8, 3), rng.uniform(-8.0, 8.0, 3)] for _ in range(n)]


@pytest.mark.parametrize("conv", [Conventions(), Conventions(smoothing=0.0),
                                  Conventions(joint_torques="vector_sum", euler_sequence="zyx", aoa_range="folded")],
                         ids=["default", "exact", "flipped"])
def test_rhs_jacobian_matches_central_differences(conv):
    model = build_model(conv)
    jac = _jacobians(model)
    rng = np.random.default_rng(5)
    rhs = lambda x, t, p: np.array(model.rhs(x, t, p)).ravel()
    for x in _random_states(rng, 6):
        t = rng.uniform(0, 1)
        p = np.array(P_R3)
        Jx, Jp, Jt = (np.array(a) for a in jac(x, t, p))
        fd_x = np.empty((6, 6))
        for i in range(6):
            h = 1e-6 * max(1.0, abs(x[i]))
            e = np.zeros(6)
            e[i] = h
            fd_x[:, i] = (rhs(x + e, t, p) - rhs(x - e, t, p)) / (2 * h)
        fd_p = np.empty((6, 4))
        for i in range(4):
            h = 1e-6 * max(1.0, abs(p[i]))
            e = np.zeros(4)
            e[i] = h
            fd_p[:, i] = (rhs(x, t, p + e) - rhs(x, t, p - e)) / (2 * h)
        fd_t = (rhs(x, t + 1e-6, p) - rhs(x, t - 1e-6, p)) / 2e-6
        scale = np.abs(Jx).max()
        np.testing.assert_allclose(Jx, fd_x, rtol=1e-5, atol=1e-6 * scale)
        np.testing.assert_allclose(Jp, fd_p, rtol=1e-5, atol=1e-6 * np.abs(Jp).max())
        np.testing.assert_allclose(Jt.ravel(), fd_t, rtol=1e-5, atol=1e-6 * np.abs(Jt).max())


@pytest.mark.parametrize("conv", [Conventions(), Conventions(aoa_range="folded"),
                                  Conventions(span_integration="blade_element", n_blade_elements=8)],
                         ids=["default", "folded", "blade_element"])
def test_rhs_value_and_jacobian_finite_at_rest(conv):
    model = build_model(conv)
    jac = _jacobians(model)
    for t in (0.0, 0.1, 0.25):
        assert np.all(np.isfinite(np.array(model.rhs(np.zeros(6), t, P_R3))))
        for a in jac(np.zeros(6), t, P_R3):
            assert np.all(np.isfinite(np.array(a)))
        assert np.all(np.isfinite(np.array(model.outputs(np.zeros(6), t, P_R3)[0])))


def test_exact_model_jacobian_is_not_finite_at_rest():
    """Why the smoothing exists: without it, |U| and atan2 have no derivative at U = 0."""
    jac = _jacobians(build_model(Conventions(smoothing=0.0)))
    Jx = np.array(jac(np.zeros(6), 0.1, P_R3)[0])
    assert not np.all(np.isfinite(Jx))


def test_smoothing_converges_to_the_exact_rhs_away_from_rest():
    """|v| -> sqrt(v^2 + eps^2) errs by O(eps^2) where v != 0: the rhs converges quadratically."""
    x = np.array([0.2, 0.1, -0.5, 4.0, -1.5, 6.0])  # every velocity component well away from 0
    exact = np.array(build_model(Conventions(smoothing=0.0)).rhs(x, 0.3, P_R3)).ravel()
    eps = np.array([1e-1, 1e-2, 1e-3])
    errs = np.array([np.linalg.norm(np.array(build_model(Conventions(smoothing=e)).rhs(x, 0.3, P_R3)).ravel() - exact)
                     for e in eps])
    assert np.all(errs > 0) and np.all(np.diff(errs) < 0)
    order = np.polyfit(np.log(eps), np.log(errs), 1)[0]
    assert order == pytest.approx(2.0, abs=0.2)


def test_transient_cycle_means_converge_as_smoothing_decreases():
    opts = ShootingOptions(n_wingbeats=20, n_average=5, rtol=1e-10, atol=1e-10)
    # the scenario was built with the paper's rotational coefficient (with 0.775 the exact model,
    # smoothing 0, stops at t = 0.82 wingbeat on CVODES' CV_TOO_MUCH_WORK)
    paper = Conventions(rotational_coefficient="thin_airfoil")
    res = {s: Simulator(build_model(paper.with_(smoothing=s)), opts).run(**R3) for s in (1e-2, 1e-3, 1e-4, 0.0)}
    assert all(r.success for r in res.values())
    for attr in ("L", "PL", "stroke_amp", "rotation_amp"):
        v = {s: getattr(r, attr) for s, r in res.items()}
        d1, d2 = abs(v[1e-2] - v[1e-3]), abs(v[1e-3] - v[1e-4])
        assert d2 < 0.1 * d1 or d2 < 1e-7 * abs(v[0.0]), attr
        assert abs(v[1e-4] - v[0.0]) < 1e-5 * abs(v[0.0]), attr


def test_joint_torque_conventions_coincide_at_zero_deviation_only():
    gen = build_model(Conventions(joint_torques="generalized"))
    vec = build_model(Conventions(joint_torques="vector_sum"))
    rng = np.random.default_rng(6)
    for x in _random_states(rng, 5):
        x0 = x.copy()
        x0[1] = 0.0  # theta = 0: the Euler axes are orthonormal, J^T J = 1
        np.testing.assert_allclose(np.array(gen.rhs(x0, 0.2, P_R3)), np.array(vec.rhs(x0, 0.2, P_R3)),
                                   rtol=1e-12, atol=1e-9)
        x[1] = 0.3
        diff = np.abs(np.array(gen.rhs(x, 0.2, P_R3)) - np.array(vec.rhs(x, 0.2, P_R3))).max()
        assert diff > 1e-2


def test_vector_sum_torques_do_not_conserve_energy():
    """The paper's sum of torque vectors is not a potential force once theta != 0."""
    model = build_model(CONSERVATIVE.with_(joint_torques="vector_sum"))
    x0 = np.array([0.3, 0.05, -0.4, 1.0, -0.5, 2.0])
    p = P_R3[:3] + [0.0]
    t = np.linspace(0.0, 10.0, 1001)
    E = _energy(model, _integrate(model, x0, p, t), t, p)
    assert np.max(np.abs(E - E[0])) / abs(E[0]) > 1e-4
