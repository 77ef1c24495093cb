"""The shooting transcription: its interval Jacobian by either CVODES derivative mode against
central finite differences, and its options' validation."""
import casadi as ca
import numpy as np
import pytest

from dynamics import Conventions, build_model
from ocp.periodic.multiple_shooting import DERIVATIVES, MultipleShooting
from ocp.simulate.shooting import Simulator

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
    return (ca.Function("g", [inp], [out]), ca.Function("J", [inp], [ca.jacobian(out, inp)]))


def test_adjoint_and_forward_jacobians_match_finite_differences(setup):
    model, X = setup
    z = np.concatenate([X.ravel(order="F"), R3])
    g, J_adj = interval_functions(model, "adjoint")
    _, J_fwd = interval_functions(model, "forward")
    Ja, Jf = np.array(J_adj(z)), np.array(J_fwd(z))
    fd = np.zeros_like(Ja)
    for j in range(z.size):
        h = 1e-5 * max(1.0, abs(z[j]))
        e = np.zeros(z.size)
        e[j] = h
        fd[:, j] = (np.array(g(z + e)).ravel() - np.array(g(z - e)).ravel()) / (2 * h)
    scale = np.abs(fd).max(axis=1, keepdims=True) + 1e-30
    assert np.max(np.abs(Ja - Jf) / scale) < 1e-6
    # central differences of an adaptive CVODES (rtol 1e-10) carry its step-selection noise,
    # ~1e-10 / h: at h = 1e-5 they agree to 1.6e-4 of each row's scale (3e-4 at 1e-4, 1.2e-3 at 1e-6)
    assert np.max(np.abs(Ja - fd) / scale) < 1e-3


def test_derivatives_option_is_checked():
    assert set(DERIVATIVES) == {"adjoint", "forward", "auto"}
    assert MultipleShooting().derivatives == "adjoint"
    with pytest.raises(ValueError, match="derivatives must be one of"):
        MultipleShooting(derivatives="reverse")
    with pytest.raises(ValueError, match="n_intervals"):
        MultipleShooting(n_intervals=0)
