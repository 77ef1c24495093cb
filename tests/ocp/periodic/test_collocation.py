"""Collocation transcription: coefficients, a closed-form periodic orbit, convergence orders."""
import math

import numpy as np
import pytest

from ocp.periodic.collocation import Collocation
from ocp.periodic.problem import PeriodicProblem, SolverOptions

from tests.ocp._oscillator import linear_model, means, periodic_state

P = dict(k_s=30.0, k_r=12.0, k_d=200.0, C_in=20.0)


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_coefficients_exact_on_polynomials(scheme, degree):
    co = Collocation(n_intervals=2, degree=degree, scheme=scheme, events=())
    C, D, B = co.coefficients()
    tau = co.tau
    exact_deg = 2 * degree - (2 if scheme == "radau" else 1)
    for m in range(exact_deg + 1):  # quadrature exact to its order
        assert B[1:] @ tau[1:] ** m + B[0] * 0 ** m == pytest.approx(1 / (m + 1), abs=1e-12)
    for m in range(degree + 1):  # the Lagrange basis differentiates and extrapolates polynomials exactly
        vals = tau ** m
        assert D @ vals == pytest.approx(1.0, abs=1e-11)
        assert vals @ C == pytest.approx(m * tau ** max(m - 1, 0) * (m > 0), abs=1e-9)


@pytest.mark.parametrize("scheme", ["radau", "legendre"])
def test_linear_oscillator_orbit_and_means(scheme):
    model = linear_model()
    solver = PeriodicProblem(model).transcribe(Collocation(n_intervals=16, degree=4, scheme=scheme, events=()))
    res = solver.solve(**P, guess="harmonic")
    assert res.success, res.status
    exact = periodic_state(*P.values(), model.c, res.t)
    assert np.max(np.abs(res.x - exact)) < 1e-5  # between nodes: interpolation, order d+1
    nodes = periodic_state(*P.values(), model.c, np.arange(16) / 16)
    assert np.max(np.abs(res.variables["X"] - nodes)) < 1e-7  # superconvergent mesh points (order 2d-1 or 2d)
    lift, power = means(*P.values(), model.c)
    assert res.mean_lift == pytest.approx(lift, rel=1e-7)
    assert res.mean_power == pytest.approx(power, rel=1e-7)
    assert res.periodicity_residual < 1e-7
    assert res.L == pytest.approx(2 * lift, rel=1e-7) and res.PL == pytest.approx(lift / power, rel=1e-7)


def test_mapped_graph_is_the_same_nlp():
    """graph="map" (MX over a mapped SX interval) solves the same equations as the inlined SX."""
    model = linear_model()
    out = []
    for graph in ("sx", "map"):
        solver = PeriodicProblem(model).transcribe(Collocation(n_intervals=6, degree=3, graph=graph, events=()))
        res = solver.solve(**P, guess="harmonic", check=False)
        assert res.success, (graph, res.status)
        out.append(res)
    np.testing.assert_allclose(out[0].w, out[1].w, atol=1e-10)


def test_linear_oscillator_convergence_order():
    """Mesh-point error of Radau IIA with degree d falls like h^(2d-1) on a smooth problem."""
    model = linear_model()
    lift, _ = means(*P.values(), model.c)
    errs = []
    for n in (4, 8):
        solver = PeriodicProblem(model).transcribe(Collocation(n_intervals=n, degree=2, events=()))
        res = solver.solve(**P, guess="harmonic", check=False)
        errs.append(abs(res.mean_lift - lift))
    order = math.log2(errs[0] / errs[1])
    assert order > 2.5  # 2d-1 = 3 for the quadrature of a superconvergent orbit


def test_bad_options_say_what_to_change():
    with pytest.raises(ValueError, match="scheme"):
        Collocation(scheme="gauss")
    with pytest.raises(ValueError, match="events"):
        Collocation(events=("omega_q",))
    with pytest.raises(ValueError, match="n_graded"):
        Collocation(n_intervals=8, n_graded=3)


def test_jit_compiled_nlp_solves_the_same_orbit(tmp_path, monkeypatch):
    """SolverOptions(jit=True): the NLP's functions compiled to C give the VM's orbit."""
    monkeypatch.chdir(tmp_path)  # CasADi's jit writes its C source and library into the working folder
    model = linear_model()
    out = []
    for jit in (False, True):
        solver = PeriodicProblem(model, options=SolverOptions(jit=jit)).transcribe(
            Collocation(n_intervals=6, degree=3, events=()))
        res = solver.solve(**P, guess="harmonic", check=False)
        assert res.success, (jit, res.status)
        out.append(res)
    assert out[0].iterations == out[1].iterations
    np.testing.assert_allclose(out[0].w, out[1].w, atol=1e-10)
    with pytest.raises(ValueError, match="cache_dir=None"):
        SolverOptions(jit=True, cache_dir="")
