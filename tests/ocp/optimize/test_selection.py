"""Which attempts count, their order and their agreement (``ocp.optimize.selection``)."""
from types import SimpleNamespace

from ocp.optimize import selection
from ocp.optimize.checks import LIFT_SLACK


def attempt(start, objective, L, PL, k_s=100.0, success=True, verdict=""):
    result = SimpleNamespace(L=L, PL=PL, params={"k_s": k_s, "k_r": 17.0, "k_d": 7000.0}, status="ok")
    return SimpleNamespace(start=start, objective=objective, result=result, success=success, verdict=verdict)


def test_ranked_keeps_the_feasible_converged_attempts_of_the_objective_best_first():
    a = [attempt("R3", "max_PL", 1.0, 0.30), attempt("scan", "max_PL", 1.0, 0.35),
         attempt("low", "max_PL", 1.0 - 2 * LIFT_SLACK, 0.50), attempt("edge", "max_PL", 1.0 - LIFT_SLACK / 2, 0.31),
         attempt("bad", "max_PL", 1.0, 0.60, success=False), attempt("lift", "max_L", 1.8, 0.20)]
    assert [x.start for x in selection.ranked("max_PL", a, 1.0)] == ["scan", "edge", "R3"]
    assert [x.start for x in selection.ranked("max_L", a, 1.0)] == ["lift"]  # max-L attempts: no lift bound


def test_twins_and_agreement():
    free = ("k_s", "k_r")
    a, b = attempt("R3", "max_PL", 1.0, 0.35), attempt("scan", "max_PL", 1.0, 0.35 * (1 + 5e-4), k_s=100.05)
    c = attempt("far", "max_PL", 1.0, 0.35, k_s=120.0)
    assert selection.same(a, b, "PL", free, 1e-3) and not selection.same(a, b, "PL", free, 1e-4)
    assert not selection.same(a, c, "PL", free, 1e-3)
    failed = attempt("cold", "max_PL", 1.0, 0.35, success=False)
    text = selection.agreement(a.result, [a, b, c, failed, attempt("lift", "max_L", 2.0, 0.2)], "max_PL", free, 1e-3)
    assert text == "2/4 agree to 0.001 (max_PL: R3,scan,far,cold(failed))"
    assert selection.verdicts([attempt("R3", "max_PL", 1, 0.3, verdict="unstable"), failed], "max_PL") == \
        "R3: unstable; cold: ok"
    assert selection.objective_key("max_PL") == "PL" and selection.objective_key("max_L") == "L"
