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


def test_an_entry_that_is_not_its_keys_is_rebuilt_and_replaced_never_used(tmp_path):
    """A valid solver stored under another entry's name used to be loaded and used."""
    opts = {"print_time": False, "ipopt.print_level": 0}
    cache = NLPCache(tmp_path)
    cache.nlpsol("toy", _nlp(1.0), opts)
    cache.nlpsol("toy", _nlp(2.0), opts)
    one = cache.path("toy", solver_key("toy", _nlp(1.0), opts))
    two = cache.path("toy", solver_key("toy", _nlp(2.0), opts))
    one.write_bytes(two.read_bytes())  # the other NLP's solver under this name
    solver = cache.nlpsol("toy", _nlp(1.0), opts)
    assert cache.misses == 3  # rebuilt, not loaded
    fresh = NLPCache(tmp_path / "fresh").nlpsol("toy", _nlp(1.0), opts)
    np.testing.assert_allclose(np.array(solver(x0=[0, 0], p=0.5)["x"]), np.array(fresh(x0=[0, 0], p=0.5)["x"]))
    again = NLPCache(tmp_path)
    again.nlpsol("toy", _nlp(1.0), opts)
    assert again.hits == 1  # the entry was replaced by the right one


def test_a_damaged_entry_in_a_read_only_folder_is_rebuilt_without_a_traceback(tmp_path, monkeypatch):
    """The damaged entry used to be deleted, a PermissionError traceback in a read-only
    folder. The folder is made read-only by refusing every write and delete in it (the tests may
    run as root, whom file modes do not stop)."""
    from pathlib import Path

    opts = {"print_time": False, "ipopt.print_level": 0}
    cache = NLPCache(tmp_path)
    cache.nlpsol("toy", _nlp(1.0), opts)
    path = cache.path("toy", solver_key("toy", _nlp(1.0), opts))
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # truncated

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    for method in ("unlink", "write_text", "write_bytes", "touch"):
        monkeypatch.setattr(Path, method, refuse)
    ro = NLPCache(tmp_path)
    solver = ro.nlpsol("toy", _nlp(1.0), opts)
    assert (ro.hits, ro.misses) == (0, 1) and solver.name() == "toy"
    monkeypatch.undo()
    assert path.read_text() == text[: len(text) // 2]  # nothing was written, no temporary left
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, path.name + ".json"])
