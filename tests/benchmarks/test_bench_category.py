"""benchmarks/bench_category.py --before-after: the two settings and the phase split of one run."""
import importlib.util
import os
from pathlib import Path
from types import SimpleNamespace

import pytest

from ocp.optimize.options import StiffnessOptions
from ocp.optimize.solvers import Attempt
from ocp.periodic.problem import PeriodicResult
from ocp.threads import BLAS_THREAD_VARIABLES

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_category.py"


def _bench():
    # the module sets the BLAS thread variables for its own process: not for this test session's children
    # only those variables are put back: clearing and refilling the whole environment
    # (mock.patch.dict) would unset every variable under the libraries this process has loaded
    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARIABLES}
    try:
        spec = importlib.util.spec_from_file_location("bench_category", BENCH)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        for v, value in saved.items():
            if value is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = value
    return module


def _solve(seconds):
    return PeriodicResult(status="ok", success=True, solve_s=seconds)


def test_before_is_the_old_behaviour_one_flag_away_and_after_the_given_options():
    given = StiffnessOptions(tol=1e-7)
    m = _bench().modes(given)
    assert m["after"] is given
    assert (m["before"].refine_gain_rtol, m["before"].candidate_transient) == (0.0, "cvodes")
    assert m["before"].tol == 1e-7  # nothing else changed
    assert (given.refine_gain_rtol, given.candidate_transient) == (1e-5, "rk4")


def test_phase_split_counts_every_ipopt_solve_once_and_the_checks_without_the_refinement():
    attempts = [Attempt("R3", "max_L", _solve(0.5), discarded=(_solve(0.25),)), Attempt("scan", "max_PL", _solve(1.0))]
    res = SimpleNamespace(case="A3", C_in=21.0, PL=0.29, L=1.0, max_floquet_modulus=0.1, status="ok",
                          extra=dict(attempts=attempts, optimize_s=3.0, check_s=2.5, refine_s=0.5,
                                     periodicity_residual=1e-8,
                                     refine_trust="exact orbit at the collocation stiffnesses, ..."))
    row = _bench().phase_split(res, wall=5.75, nlp_load=1.0)
    assert row["ipopt_s"] == 1.75 and row["nlp_load_s"] == 1.0
    assert row["other_optimize_s"] == pytest.approx(3.0 - 1.75 - 1.0)
    assert row["candidate_checks_s"] == 2.0 and row["refine_s"] == 0.5 and row["wall_s"] == 5.75
    assert row["reported"] == "exact orbit"
    res.extra["refine_trust"] = "trust region +-5 %"
    assert _bench().phase_split(res, 5.75, 1.0)["reported"] == "trust region +-5 %"
