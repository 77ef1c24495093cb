"""The shooting transcription: its interval Jacobian by either CVODES derivative mode against
central finite differences, and its options' validation; the nodes on the stroke reversals
(``events=("reversal", "reversal")``) against single shooting of the same orbit, their amplitude
constraint against a finely sampled CVODES trajectory, and their Jacobian against finite
differences."""
import math

import casadi as ca
import numpy as np
import pytest

from dynamics import Conventions, build_model
from dynamics.equations import PARAM_NAMES
from ocp.periodic.floquet import OnePeriod
from ocp.periodic.multiple_shooting import DERIVATIVES, MIN_SEGMENT, MultipleShooting
from ocp.periodic.problem import PeriodicProblem, SolverOptions, shooting_solver
from ocp.simulate.shooting import Simulator

REVERSALS = ("reversal", "reversal")

R3 = (33.92, 8.0, 1410.0, 21.0)


@pytest.fixture(scope="module")
def setup():
    model = build_model(Conventions.reading("literal"))
    t, x = Simulator(model).run(*R3).last_cycles(1)
    X = np.array(x[:, [0, len(t) // 2]])  # two nodes: the cycle start and half a wingbeat on
    return model, X


def interval_functions(model, derivatives):
    tr = MultipleShooting(n_intervals=2, derivatives=derivatives)
    X, p = ca.MX.sym("X", 6, 2), ca.MX.sym("p", 4)
    disc = tr.discretize(model, {"X": X}, p)
    (_, g, _, _), = disc.constraints
    out = ca.vertcat(ca.vec(g), disc.integrals)
    inp = ca.vertcat(ca.vec(X), p)
    # disc.keep: a Python callback inside the graph lives as long as the caller holds it
    return (ca.Function("g", [inp], [out]), ca.Function("J", [inp], [ca.jacobian(out, inp)]), disc.keep)


def central_differences(g, z):
    """The Jacobian of ``g`` at ``z`` by central differences (relative step 1e-5), and each row's scale."""
    fd = np.zeros((np.array(g(z)).size, z.size))
    for j in range(z.size):
        h = 1e-5 * max(1.0, abs(z[j]))
        e = np.zeros(z.size)
        e[j] = h
        fd[:, j] = (np.array(g(z + e)).ravel() - np.array(g(z - e)).ravel()) / (2 * h)
    return fd, np.abs(fd).max(axis=1, keepdims=True) + 1e-30


def test_adjoint_and_forward_jacobians_match_finite_differences(setup):
    model, X = setup
    z = np.concatenate([X.ravel(order="F"), R3])
    g, J_adj, _ = interval_functions(model, "adjoint")
    _, J_fwd, _ = interval_functions(model, "forward")
    g_var, J_var, keep = interval_functions(model, "variational")
    Ja, Jf, Jv = np.array(J_adj(z)), np.array(J_fwd(z)), np.array(J_var(z))
    fd, scale = central_differences(g, z)
    assert np.max(np.abs(Ja - Jf) / scale) < 1e-6
    # the variational equations integrate the same derivatives with their own error control
    assert np.max(np.abs(Jv - Ja) / scale) < 1e-6
    assert np.array_equal(np.array(g_var(z)), np.array(g(z)))  # the value is the plain integrator's
    # central differences of an adaptive CVODES (rtol 1e-10) carry its step-selection noise,
    # ~1e-10 / h: at h = 1e-5 they agree to 1.6e-4 of each row's scale (3e-4 at 1e-4, 1.2e-3 at 1e-6)
    assert np.max(np.abs(Ja - fd) / scale) < 1e-3


def test_derivatives_option_is_checked():
    assert set(DERIVATIVES) == {"variational", "adjoint", "forward", "auto"}
    assert MultipleShooting().derivatives == "variational"
    with pytest.raises(ValueError, match="derivatives must be one of"):
        MultipleShooting(derivatives="reverse")
    with pytest.raises(ValueError, match="n_intervals"):
        MultipleShooting(n_intervals=0)


def test_events_option_is_checked():
    with pytest.raises(ValueError, match="events must be names"):
        MultipleShooting(events=("omega_z",))
    with pytest.raises(ValueError, match="must be >= the number of events"):
        MultipleShooting(n_intervals=1, events=REVERSALS)
    # the uniform transcriptions describe themselves as before (the studies' mesh column)
    assert MultipleShooting(n_intervals=1).describe() == dict(method="single_shooting", n_intervals=1, rtol=1e-10)
    assert MultipleShooting(n_intervals=2, events=REVERSALS).describe() == dict(
        method="reversal_shooting", n_intervals=2, rtol=1e-10, events="reversal+reversal")
    assert MultipleShooting(n_intervals=5, events=REVERSALS).segments == [3, 2]
    from ocp.periodic.problem import describe_transcription
    assert describe_transcription(MultipleShooting(n_intervals=2, events=REVERSALS).describe()) == \
        "reversal_shooting 2 interval(s) (CVODES rtol 1e-10, nodes on reversal+reversal)"
    assert describe_transcription(MultipleShooting(n_intervals=1).describe()) == \
        "single_shooting 1 interval(s) (CVODES rtol 1e-10)"


def _tight_stroke(sym):
    # at fixed coefficients the orbit is fixed; this only pushes max_phi and min_phi onto
    # the points' extremes, so that amplitude_phi reads the points' half peak-to-peak
    return sym["max_phi"] - sym["min_phi"]


def _stroke_nlp(model, transcription):
    opts = SolverOptions(hessian="limited-memory", tol=1e-8, max_iter=100)
    return PeriodicProblem(model, objective=_tight_stroke, amplitude_bounds={"phi": math.pi / 2},
                           amplitude_mode="half_peak_to_peak", options=opts).transcribe(transcription)


@pytest.fixture(scope="module")
def reversal_orbit():
    """Literal R3 by single shooting, and by shooting between the stroke reversals from it."""
    model = build_model(Conventions.reading("literal"))
    params = dict(zip(PARAM_NAMES, R3))
    single = shooting_solver(model).solve(**params, guess="harmonic")
    solver = _stroke_nlp(model, MultipleShooting(n_intervals=2, events=REVERSALS))
    res = solver.solve(**params, guess=(single.t, single.x))
    return model, params, single, solver, res


def test_reversal_nodes_give_the_single_shooting_orbit(reversal_orbit):
    _, _, single, _, res = reversal_orbit
    assert single.success and res.success
    assert res.periodicity_residual <= 1e-6
    assert res.L == pytest.approx(single.L, rel=1e-6)
    assert res.PL == pytest.approx(single.PL, rel=1e-6)
    X = np.asarray(res.variables["X"]).reshape(6, 2, order="F")
    t0, t1 = np.asarray(res.variables["tk"], dtype=float)
    assert np.max(np.abs(X[3])) < 1e-8  # dphi = 0 on both nodes [rad/wb]
    assert res.t0 == t0
    assert MIN_SEGMENT <= t1 - t0 <= 1 - MIN_SEGMENT
    # a reversal is a stroke extreme: one node at phi's maximum, the other at its minimum
    assert X[0].max() == pytest.approx(single.extremes["phi"][1], abs=1e-3)
    assert X[0].min() == pytest.approx(single.extremes["phi"][0], abs=1e-3)


def test_reversal_amplitude_constraint_is_the_cvodes_half_peak_to_peak(reversal_orbit):
    model, params, _, solver, res = reversal_orbit
    pv = np.array([params[n] for n in PARAM_NAMES])
    # 20000 samples: a sampled extreme is off by phi'' dt^2 / 8 ~ 2e-8 rad
    fine = OnePeriod(model.ode, 1.0, n_grid=20000).check(solver.start_state(res), pv, res.t0)
    exact = 0.5 * (fine.x[0].max() - fine.x[0].min())
    nodes = float(solver.constraint_values(res, "amplitude_phi")[0])
    assert nodes == pytest.approx(exact, abs=1e-7)
    # uniform nodes (t = 0, 1/2) are not the extremes: their half peak-to-peak falls short
    uniform = _stroke_nlp(model, MultipleShooting(n_intervals=2))
    ures = uniform.solve(**params, guess=(res.t, res.x))
    assert ures.success and ures.L == pytest.approx(res.L, rel=1e-6)
    assert float(uniform.constraint_values(ures, "amplitude_phi")[0]) < exact - 1e-2


def test_reversal_jacobian_matches_finite_differences(reversal_orbit):
    model, params, _, _, res = reversal_orbit
    z = np.concatenate([np.asarray(res.variables["X"], dtype=float).ravel(order="F"),
                        np.asarray(res.variables["tk"], dtype=float), R3])
    jac = {}
    for mode in ("adjoint", "variational"):
        tr = MultipleShooting(n_intervals=2, events=REVERSALS, derivatives=mode)
        X, tk, p = ca.MX.sym("X", 6, 2), ca.MX.sym("tk", 2), ca.MX.sym("p", 4)
        disc = tr.discretize(model, {"X": X, "tk": tk}, p)
        out = ca.vertcat(*[ca.vec(g) for _, g, _, _ in disc.constraints], disc.integrals)
        inp = ca.vertcat(ca.vec(X), tk, p)
        g, J = ca.Function("g", [inp], [out]), ca.Function("J", [inp], [ca.jacobian(out, inp)])
        jac[mode] = np.array(J(z))
    Ja = jac["adjoint"]
    fd, scale = central_differences(g, z)
    # the same CVODES step-selection noise as the uniform intervals' test above
    assert np.max(np.abs(Ja - fd) / scale) < 1e-3
    assert np.max(np.abs(jac["variational"] - Ja) / scale) < 1e-6
    # the event times enter the interval ends (and the segment lengths) with nonzero derivatives
    assert np.all(np.abs(Ja[:12, 12:14]).max(axis=0) > 1e-3)
