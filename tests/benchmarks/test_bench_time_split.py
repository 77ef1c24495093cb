"""benchmarks/bench_time_split.py: each attempt counted once, its discarded solves apart."""
import importlib.util
from pathlib import Path
from types import SimpleNamespace

import pytest

from ocp.optimize.solvers import Attempt
from ocp.periodic.problem import PeriodicResult

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_time_split.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_time_split", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _solve(seconds, ok=True, iterations=10):
    return PeriodicResult(status="ok" if ok else "failed: Maximum_Iterations_Exceeded", success=ok,
                          iterations=iterations, solve_s=seconds)


def test_split_counts_each_attempt_once_and_its_discarded_solves_apart():
    relaxed_failed = Attempt("R3", "max_PL", _solve(1.0), discarded=(_solve(3.0, ok=False, iterations=500),))
    inactive = Attempt("scan", "max_PL", _solve(0.5))
    first = SimpleNamespace(case="B1", C_in=17.0, status="ok", PL=0.4, solve_s=6.0,
                            extra={"attempts": [relaxed_failed, inactive], "check_s": 1.0})
    # the backward pass hands the first row's attempts to the second: they are not counted twice
    second = SimpleNamespace(case="B2", C_in=19.0, status="ok", PL=0.3, solve_s=2.0,
                             extra={"attempts": [relaxed_failed, Attempt("R3", "max_L", _solve(0.25))],
                                    "check_s": 0.5})
    df = _bench().split([first, second]).set_index("case")
    assert df.loc["B1", "kept_ipopt_s"] == pytest.approx(1.5) and df.loc["B1", "discarded_ipopt_s"] == 3.0
    assert (df.loc["B1", "relaxed_failed"], df.loc["B1", "relaxed_failed_iterations"]) == (1, 500)
    assert df.loc["B1", "other_s"] == pytest.approx(6.0 - 1.5 - 3.0 - 1.0)
    assert df.loc["B1", "solves"] == 3
    assert df.loc["B2", "kept_ipopt_s"] == 0.25 and df.loc["B2", "discarded_ipopt_s"] == 0.0
    assert df.loc["B2", "solves"] == 1
