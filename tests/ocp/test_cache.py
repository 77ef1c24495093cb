"""Tests of ocp.cache: a cached solver is the built one, keyed so it is never stale."""
import casadi as ca
import numpy as np
import pytest

from dynamics import Conventions, build_model
from ocp.cache import NLPCache, solver_key
from ocp.periodic.collocation import Collocation
from ocp.periodic.problem import PeriodicProblem, SolverOptions

R3 = dict(k_s=33.92, k_r=8.0, k_d=1410.0, C_in=21.0)


def _nlp(a):
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    return {"x": x, "p": p, "f": (x[0] - a) ** 2 + (x[1] - p) ** 2, "g": x[0] + x[1]}


def test_key_follows_the_graph_and_the_options():
    opts = {"ipopt.print_level": 0, "print_time": False}
    assert solver_key("s", _nlp(1.0), opts) == solver_key("s", _nlp(1.0), opts)
    assert solver_key("s", _nlp(1.0), opts) != solver_key("s", _nlp(2.0), opts)  # another NLP
    assert solver_key("s", _nlp(1.0), opts) != solver_key("s", _nlp(1.0), {**opts, "ipopt.tol": 1e-3})


def test_second_build_loads_the_same_solver_and_a_broken_file_is_rebuilt(tmp_path):
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    cache = NLPCache(tmp_path)
    built = cache.nlpsol("toy", _nlp(1.0), opts)
    loaded = cache.nlpsol("toy", _nlp(1.0), opts)
    assert (cache.misses, cache.hits) == (1, 1)
    args = dict(x0=[0, 0], p=3.0, lbg=-np.inf, ubg=2.0)
    np.testing.assert_array_equal(np.array(built(**args)["x"]), np.array(loaded(**args)["x"]))
    path = next(tmp_path.glob("toy-*.casadi"))
    path.write_text("not a casadi file")
    fresh = NLPCache(tmp_path)
    fresh.nlpsol("toy", _nlp(1.0), opts)
    assert (fresh.misses, fresh.hits) == (1, 0) and path.stat().st_size > 100
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.slow
def test_cached_collocation_nlp_gives_the_same_orbit_and_another_model_is_not_reused(tmp_path):
    def solver(conv):
        options = SolverOptions(cache_dir=str(tmp_path), tol=1e-8)
        return PeriodicProblem(build_model(conv), options=options).transcribe(Collocation(10, 3))

    first, second = solver(Conventions()), solver(Conventions())
    assert (first.cache_hit, second.cache_hit) == (False, True)
    a, b = first.solve(**R3, check=False), second.solve(**R3, check=False)
    assert a.success and np.array_equal(a.w, b.w) and a.iterations == b.iterations
    literal = solver(Conventions.reading("literal"))
    assert literal.cache_hit is False  # another drive: another graph, another key
    assert len(list(tmp_path.glob("periodic-*.casadi"))) == 2
