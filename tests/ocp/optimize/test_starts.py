"""ocp.optimize.starts: the start strategies of the stiffness optimizer, without any NLP."""
import dataclasses
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from dynamics import Conventions, build_model
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.problem import StiffnessProblem
from ocp.optimize.starts import FreshStarts, Start, Starts
from ocp.periodic.problem import PeriodicResult
from ocp.simulate.shooting import SimulationResult
from studies import paper
from studies.paper import stiffness_problem

SCAN = {"k_s": (30.0, 60.0), "k_r": (6.0,), "k_d": (300.0, 1000.0)}
R3 = paper.r3_stiffness()


@pytest.fixture(scope="module")
def starts():
    opts = paper.r3_start(StiffnessOptions(scan=SCAN, scan_scheme="cvodes", scan_wingbeats=6, scan_average=2))
    return Starts(build_model(Conventions.reading("literal")), opts, stiffness_problem("B", 21.0, min_lift=0.08))


def test_params_fill_the_fixed_coefficients():
    opts = StiffnessOptions(scan=SCAN, scan_scheme="cvodes")
    a = Starts(build_model(), opts, stiffness_problem("A", 21.0))
    assert a.params(R3, 23.0) == {"k_s": 33.92, "k_r": 8.0, "k_d": 50000.0, "C_in": 23.0}
    assert a.scheme == "cvodes"


def test_one_check_of_a_first_start_serves_both_options_and_both_optimizers():
    from ocp.optimize.cmaes import CMAESOptions
    from ocp.optimize.options import check_first_start

    assert check_first_start(None, "X", ("k_s",)) is None  # the method's default start
    given = {"k_s": 50, "k_r": 5}
    assert check_first_start(given, "X", ("k_s", "k_r")) == {"k_s": 50.0, "k_r": 5.0} and given == {"k_s": 50, "k_r": 5}
    with pytest.raises(ValueError, match=r"X.first_start must give every free stiffness \(k_s, k_r, k_d\), "
                                         r"missing k_d"):
        check_first_start(given, "X", ("k_s", "k_r", "k_d"))
    for bad in ({"k_s": -1.0}, {"k_s": float("inf")}, {"k_s": "stiff"}, ["k_s"]):
        with pytest.raises(ValueError, match="CMAESOptions.first_start must map stiffness names"):
            CMAESOptions(first_start=bad)


def test_the_first_start_is_the_middle_of_the_bounds_unless_given():
    bounds = {"k_s": (10.0, 1000.0), "k_r": (1.0, 100.0), "k_d": (0.0, 8.0)}
    st = Starts(build_model(), StiffnessOptions(scan_scheme="cvodes"), StiffnessProblem("B", 21.0, bounds))
    assert st.first_name == "middle"
    assert st.first_params(23.0) == pytest.approx({"k_s": 100.0, "k_r": 10.0, "k_d": 4.0, "C_in": 23.0}, rel=1e-15)
    assert st.first_params(23.0, k_d=8.0)["k_d"] == 8.0
    given = StiffnessOptions(scan_scheme="cvodes", first_start={"k_s": 50.0, "k_r": 5.0}, first_start_name="mine")
    a = Starts(build_model(), given, StiffnessProblem("A", 21.0, bounds, k_d_fixed=3.0))
    assert (a.first_name, a.first_params(21.0)) == ("mine", {"k_s": 50.0, "k_r": 5.0, "k_d": 3.0, "C_in": 21.0})
    with pytest.raises(ValueError, match="first_start must give every free stiffness"):
        Starts(build_model(), given, StiffnessProblem("B", 21.0, bounds))  # k_d is free in B
    for bad in ({"k_s": -1.0}, {"k_s": float("nan")}, {"k_s": "stiff"}, ["k_s"]):
        with pytest.raises(ValueError, match="first_start must map stiffness names"):
            StiffnessOptions(first_start=bad)


def test_scan_is_the_full_factorial_of_the_free_stiffnesses(starts):
    rows = starts.scan(21.0)
    assert [(r["params"]["k_s"], r["params"]["k_d"]) for r in rows] == [(30.0, 300.0), (30.0, 1000.0),
                                                                        (60.0, 300.0), (60.0, 1000.0)]
    for r in rows:
        assert r["result"].success and r["L"] == r["result"].L and r["PL"] == r["result"].PL
        amp = max(r["result"].stroke_amp, r["result"].rotation_amp, r["result"].deviation_amp)
        assert r["amp_ok"] == (amp <= starts.options.amplitude_bound)


def test_fresh_starts_pick_the_scans_best_lift_and_best_feasible_power_loading(starts):
    new = starts.fresh(21.0)
    rows = starts.scan(21.0)
    assert new.best_L["L"] == max(r["L"] for r in rows if r["amp_ok"])
    feasible = [r for r in rows if r["amp_ok"] and r["L"] >= 0.08]
    assert new.best_PL["PL"] == max(r["PL"] for r in feasible)
    assert new.first == {**R3, "C_in": 21.0} and new.first_run.success


def test_a_scan_with_no_point_within_the_amplitude_bound_still_ranks_by_lift(starts):
    tight = dataclasses.replace(starts.options, amplitude_bound=1e-3)  # every scan point breaks it
    s = Starts(starts.model, tight, starts.template)
    rows, new = s.scan(21.0), s.fresh(21.0)
    assert not any(r["amp_ok"] for r in rows)
    assert max(r["L"] for r in rows) > rows[0]["L"]  # the grid's first point is not the answer
    assert new.best_L["L"] == max(r["L"] for r in rows)
    assert new.best_PL is new.best_L  # no point with L >= min_lift within the bound
    assert [st.name for st in s.max_L(new, [], 21.0)] == [s.first_name, "scan"]
    assert s.max_L(new, [], 21.0)[1].params == new.best_L["params"]


def _orbit(params):
    t = np.linspace(0, 1, 5)
    return PeriodicResult(status="ok", success=True, params=params, t=t, x=np.zeros((6, 5)))


def test_phase_starts_in_their_order_with_continuation(starts):
    ok = SimulationResult(params={}, status="ok", t=np.linspace(0, 3, 31), x=np.zeros((6, 31)))
    fresh = FreshStarts({**R3, "C_in": 21.0}, ok, dict(params={"k_s": 30.0}, result=ok),
                        dict(params={"k_s": 60.0}, result=ok))
    prev = SimpleNamespace(C_in=19.0, status="ok", extra={"max_L_result": _orbit({"k_s": 40.0, "C_in": 19.0}),
                                                           "periodic": _orbit({"k_s": 41.0, "C_in": 19.0})})
    phase1 = starts.max_L(fresh, [prev], 21.0)
    assert all(isinstance(s, Start) for s in phase1)
    assert [s.name for s in phase1] == ["R3", "scan", "continuation(19)"]
    assert all(s.objective == "max_L" for s in phase1)
    assert phase1[2].guess is prev.extra["max_L_result"]  # continuation warm-starts from the orbit itself
    phase2 = starts.max_PL(fresh, _orbit({"k_s": 50.0, "C_in": 21.0}), [prev], 21.0)
    assert [s.name for s in phase2] == ["R3", "scan", "max-L point", "continuation(19)"]
    assert phase2[1].params == {"k_s": 60.0}  # the scan's best PL, not its best L
    assert phase2[3].params["C_in"] == 21.0 and phase2[3].params["k_s"] == 41.0  # continued to this C_in
    assert all(s.objective == "max_PL" for s in phase2)
    t, x = phase2[2].guess  # the max-L orbit without its repeated end point
    assert t.shape == (4,) and x.shape == (6, 4)
    # no fresh starts and the max-L point already tried: continuation only
    assert [s.name for s in starts.max_PL(None, None, [prev], 21.0)] == ["continuation(19)"]
    # a previous row that is not a verified optimum does not continue phase 2
    prev.status = "failed: x"
    assert starts.max_PL(None, None, [prev], 21.0) == []


def test_a_start_refuses_an_objective_the_optimizer_has_not():
    for bad in ("feasibility", "max_pl", "", None):
        with pytest.raises(ValueError, match="Start.objective must be one of"):
            Start(bad, {"k_s": 30.0}, "shooting", "x")
    assert Start("max_L", {"k_s": 30.0}, "shooting", "x").objective == "max_L"


def test_a_start_is_frozen_and_holds_its_own_params():
    params = {"k_s": 30.0, "k_r": 6.0, "k_d": 300.0, "C_in": 21.0}
    s = Start("max_PL", params, "shooting", "scan")
    for name, value in (("objective", "max_L"), ("params", {}), ("guess", None), ("name", "other")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(s, name, value)
    params["k_s"] = 99.0  # the producer's dict changes later: the start does not
    assert s.params == {"k_s": 30.0, "k_r": 6.0, "k_d": 300.0, "C_in": 21.0}


def test_a_start_pickles_with_each_kind_of_guess():
    # starts travel to the optimizer's spawned workers, pickled with their call
    t = np.linspace(0.0, 1.0, 5)
    x = np.arange(30.0).reshape(6, 5)
    params = {"k_s": 30.0, "k_r": 6.0, "k_d": 300.0, "C_in": 21.0}
    for guess in ((t[:-1], x[:, :-1]), _orbit(params), "shooting"):
        s = pickle.loads(pickle.dumps(Start("max_L", params, guess, "R3"), protocol=pickle.HIGHEST_PROTOCOL))
        assert isinstance(s, Start) and (s.objective, s.params, s.name) == ("max_L", params, "R3")
        if isinstance(guess, tuple):
            assert np.array_equal(s.guess[0], t[:-1]) and np.array_equal(s.guess[1], x[:, :-1])
        elif isinstance(guess, PeriodicResult):
            assert s.guess.params == params and np.array_equal(s.guess.x, guess.x)
        else:
            assert s.guess == "shooting"
        with pytest.raises(dataclasses.FrozenInstanceError):
            s.name = "other"  # still frozen after the trip


def test_recovery_starts_from_the_transients_of_distinct_rejected_candidates(starts):
    def rejected(name, L):
        tr = SimulationResult(params={}, status="ok", t=np.linspace(0, 3, 31), x=np.zeros((6, 31)))
        return SimpleNamespace(start=name, result=SimpleNamespace(params={**R3, "C_in": 21.0}, L=L),
                               verification=SimpleNamespace(transient=tr))

    cands = [rejected("a", 1.0), rejected("b", 1.0), rejected("c", 2.0)]
    same = lambda a, b, key: a.result.L == b.result.L  # noqa: E731
    out = starts.recovery("max_PL", cands, 21.0, same)
    names = [s.name for s in out]
    assert names[:2] == ["stable-branch(a)", "stable-branch(c)"]  # b is a's orbit
    assert names[-1] == "stiff-deviation" and out[-1].params["k_d"] == 7000.0  # k_d at its Table III bound
    assert all(s.objective == "max_PL" for s in out)


def test_a_scan_transient_rk4_loses_is_rerun_by_finer_rk4_and_agrees_with_cvodes():
    """Category A's k_d = 5e4 is beyond the scan step's stability limit: the RK4 transient blows
    up, the finer RK4 does not and lands on CVODES's cycle means; CVODES is not needed."""
    from dynamics import build_model
    from ocp.simulate.shooting import Simulator
    model = build_model(Conventions(added_mass="none"))  # where the point was found to blow up
    opts = StiffnessOptions(scan_scheme="rk4", scan_wingbeats=6, scan_average=2)
    st = Starts(model, opts, stiffness_problem("A", 21.0))
    params = st.params({"k_s": 25.0, "k_r": 4.0}, 21.0)
    assert not st.scanner.run(**params).success  # the scan's step loses it
    res = st.run(params)
    ref = Simulator(model, st._shooting()).run(**params)
    assert res.success and ref.success
    assert st._fallback is None  # CVODES was not needed
    assert res.L == pytest.approx(ref.L, rel=1e-3)
    assert res.PL == pytest.approx(ref.PL, rel=1e-3)


def test_a_motion_that_leaves_the_range_at_the_finer_step_is_not_rerun_by_cvodes():
    """k_s = 25, k_r = 4, k_d = 50 strokes over the top (category B, C_in = 21): RK4, the finer
    RK4 and CVODES all say so; the scan takes the finer RK4's word for it."""
    from dynamics import build_model
    from ocp.simulate.shooting import Simulator
    # the point was found to stroke over the top with the paper's rotational coefficient
    model = build_model(Conventions(rotational_coefficient="thin_airfoil"))
    opts = StiffnessOptions(scan_scheme="rk4", scan_wingbeats=6, scan_average=2)
    st = Starts(model, opts, stiffness_problem("B", 21.0))
    params = st.params({"k_s": 25.0, "k_r": 4.0, "k_d": 50.0}, 21.0)
    res = st.run(params)
    assert "left the model's range: stroke" in res.status
    assert st._fallback is None
    assert "left the model's range: stroke" in Simulator(model, st._shooting()).run(**params).status
