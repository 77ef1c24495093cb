"""benchmarks/bench_category.py --strategy-compare: the per-C_in comparison and the Ipopt solve counter."""
from types import SimpleNamespace

import pytest

from ocp.periodic.problem import PeriodicSolver
from tests.benchmarks.test_bench_category import _bench


def _row(case, C_in, PL, k_d, status="ok"):
    return SimpleNamespace(case=case, C_in=C_in, PL=PL, k_s=100.0, k_r=8.0, k_d=k_d, status=status)


def test_rows_compare_pl_and_branch():
    bench = _bench()
    ms = [_row("B3", 21.0, 0.41, 66.0), _row("B4", 23.0, 0.294, 6254.0), _row("B5", 25.0, 0.2938, 6258.0)]
    co = [_row("B3", 21.0, 0.41005, 66.0), _row("B4", 23.0, 0.39, 70.0), _row("B5", 25.0, 0.2938, 6258.0, "failed: x")]
    r = bench.strategy_rows(ms, co, 0.25)
    assert [x["PL_met"] for x in r] == [True, False, False]
    assert [x["same_branch"] for x in r] == [True, False, False]
    assert r[0]["PL_gap"] == pytest.approx(5e-5) and r[0]["PL_rel_gap"] == pytest.approx(5e-5 / 0.41)
    assert r[1]["k_gap"] == pytest.approx((6254.0 - 70.0) / 6254.0)


def test_the_counter_counts_every_solve_and_restores_the_method(monkeypatch):
    calls = []
    monkeypatch.setattr(PeriodicSolver, "solve", lambda self, *a, **k: calls.append(a) or "done")
    stub = PeriodicSolver.solve
    bench = _bench()
    with bench.IpoptCount() as count:
        assert PeriodicSolver.solve(None, 1) == "done" and PeriodicSolver.solve(None, 2) == "done"
    assert count.n == 2 and calls == [(1,), (2,)]
    assert PeriodicSolver.solve is stub
