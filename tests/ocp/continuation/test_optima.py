"""Continuation of optima over C_in (ocp.continuation.optima): step control, branch ends, active-set
changes and crossings on closed-form fakes of the optimizer; one short branch of the real model."""
import math
from dataclasses import replace

import pytest

from ocp.continuation.optima import (
    ActiveSetChange, Candidate, Constraint, ConstraintKind, EndReason, Found, OptimaOptions, StepVerdict, crossings,
    follow, follow_category, lift_constraint)
from ocp.status import Outcome, Status

PHI = Constraint(ConstraintKind.AMPLITUDE, "phi")


class LineStepper:
    """A fake optimizer whose optimum is known in closed form along C_in.

    Stiffnesses and PL are lines in C_in (``k_s = 10 + 2 C``, ``k_r = 5 + 0.1 C``, ``k_d = kd``,
    ``PL = pl0 + pl1 C``), L = 1. Injected trouble: a warm start converges only within ``reach`` of
    its start (else FAILED), the checks reject every point above ``unstable_above`` (REJECTED),
    above ``jump_above`` the solve lands in another basin (k_d x 100). Active set: the lift bound
    below ``lift_below``, phi's amplitude bound from ``phi_from`` on. Each solve costs ``solves``.
    """

    def __init__(self, *, pl0=1.0, pl1=-0.02, kd=60.0, reach=math.inf, unstable_above=math.inf,
                 jump_above=math.inf, fail_at=(), lift_below=-math.inf, phi_from=math.inf, solves=2, lo=-math.inf,
                 name="line"):
        self.__dict__.update(pl0=pl0, pl1=pl1, kd=kd, reach=reach, unstable_above=unstable_above,
                             jump_above=jump_above, fail_at=tuple(fail_at), lift_below=lift_below,
                             phi_from=phi_from, solves=solves, lo=lo, name=name)
        self.calls = []

    def exists(self, C):
        return self.lo <= C <= self.unstable_above

    def optimum(self, C, kd_factor=1.0) -> Candidate:
        active = set()
        if C < self.lift_below:
            active.add(lift_constraint())
        if C >= self.phi_from:
            active.add(PHI)
        return Candidate(C, Outcome(Status.OK), dict(k_s=10 + 2 * C, k_r=5 + 0.1 * C, k_d=self.kd * kd_factor),
                         PL=self.pl0 + self.pl1 * C, L=1.0, active=frozenset(active), max_floquet_modulus=0.5,
                         verified=True, ipopt_solves=self.solves, payload=(self.name, C))

    def step(self, C, start):
        self.calls.append((start.C_in, C))
        if abs(C - start.C_in) > self.reach or any(abs(C - f) < 1e-12 for f in self.fail_at):
            return Candidate(C, Outcome(Status.FAILED, "warm start failed: Maximum_Iterations_Exceeded"), {},
                             ipopt_solves=self.solves)
        if C > self.unstable_above or C < self.lo:
            c = self.optimum(C)
            return replace(c, outcome=Outcome(Status.REJECTED, "unstable (max |mu| = 1.2 > 0.98)"), verified=False,
                           max_floquet_modulus=1.2)
        if C > self.jump_above:
            return self.optimum(C, kd_factor=100.0)
        return self.optimum(C)


def steps(branch):
    return [(t.step, t.verdict) for t in branch.trials]


def test_the_step_halves_after_a_failure_and_grows_after_a_success():
    s = LineStepper(reach=0.6)
    b = follow(s, s.optimum(17.0), [19.0], OptimaOptions(min_step=0.1))
    A, F = StepVerdict.ACCEPTED, StepVerdict.FAILED
    # 2 and 1 fail (beyond the reach 0.6), 0.5 passes; then 0.75 fails, 0.375, 0.5625 pass, and the
    # next (0.84375) is cut to the 0.5625 left to the target
    assert steps(b) == [(2.0, F), (1.0, F), (0.5, A), (0.75, F), (0.375, A), (0.5625, A), (0.5625, A)]
    assert [p.C_in for p in b.points] == [17.0, 17.5, 17.875, 18.4375, 19.0]
    assert [p.target for p in b.points] == [False, False, False, False, True]
    assert b.points[0].seed and not any(p.seed for p in b.points[1:])
    (end,) = b.ends
    assert end.reason is EndReason.COVERED and end.outcome.ok and end.C_in == 19.0
    # every point on the closed-form optimum
    for p in b.points:
        assert p.k_s == pytest.approx(10 + 2 * p.C_in) and p.PL == pytest.approx(1 - 0.02 * p.C_in)
    # solves: the seed's 2 and 2 per trial; each point counts its own and the refused trials before it
    assert b.ipopt_solves == 2 + 2 * 7
    assert [p.ipopt_solves for p in b.points] == [2, 6, 4, 2, 2]


def test_a_rejected_point_ends_the_branch_at_the_minimum_step_with_its_reason():
    s = LineStepper(unstable_above=20.3)
    b = follow(s, s.optimum(17.0), [19.0, 21.0], OptimaOptions(min_step=0.1))
    (end,) = b.ends
    assert end.reason is EndReason.MIN_STEP and end.direction == 1
    assert end.outcome.status is Status.REJECTED and "unstable" in end.outcome.reason
    # the last point is within the last refused step (< 2 min_step) of where the optimum stops being stable
    assert 20.3 - 0.2 < end.C_in <= 20.3 < end.tried
    assert end.tried - end.C_in < 0.2
    assert b.at(19.0).target and b.at(21.0) is None
    assert str(end.outcome) == "rejected: unstable (max |mu| = 1.2 > 0.98)"
    # each refusal halves the step: the refused steps after the last point
    refused = [t for t in b.trials if t.C_from == end.C_in]
    assert len(refused) >= 2 and all(t.verdict is StepVerdict.REJECTED for t in refused)
    assert all(n.step == pytest.approx(m.step / 2) for m, n in zip(refused, refused[1:]))
    assert refused[-1].step * 0.5 < 0.1 <= refused[-1].step
    # before them every refusal was followed by a step half the refused one from the same point
    for m, n in zip(b.trials, b.trials[1:]):
        if m.verdict is not StepVerdict.ACCEPTED:
            assert n.C_from == m.C_from and n.step == pytest.approx(m.step / 2)


def test_a_failed_solve_ends_the_branch_as_failed_and_a_jump_is_refused():
    s = LineStepper(fail_at=[21.0, 20.0, 19.5, 19.25, 19.125])
    b = follow(s, s.optimum(19.0), [21.0], OptimaOptions(min_step=0.1))
    (end,) = b.ends
    assert end.reason is EndReason.MIN_STEP and end.outcome.status is Status.FAILED
    assert "Maximum_Iterations_Exceeded" in end.outcome.reason and end.C_in == 19.0
    assert [t.C_in for t in b.trials] == [21.0, 20.0, 19.5, 19.25, 19.125]
    # another basin above 22 (k_d x 100): refused as jumped, never a point
    s = LineStepper(jump_above=22.0)
    b = follow(s, s.optimum(21.0), [23.0, 25.0], OptimaOptions(min_step=0.1))
    (end,) = b.ends
    assert end.outcome.status is Status.FAILED and end.outcome.reason.startswith("jumped: stiffnesses moved")
    assert "k_d 60 -> 6000" in end.outcome.reason
    assert all(p.k_d == 60.0 for p in b.points) and 21.8 < end.C_in <= 22.0
    assert {t.verdict for t in b.trials} == {StepVerdict.ACCEPTED, StepVerdict.JUMPED}


def test_the_branch_is_followed_down_and_up_from_its_seed():
    s = LineStepper()
    b = follow(s, s.optimum(21.0), [17.0, 19.0, 21.0, 23.0], OptimaOptions())
    assert [p.C_in for p in b.points] == [17.0, 19.0, 21.0, 23.0]
    assert [e.direction for e in b.ends] == [-1, 1] and all(e.reason is EndReason.COVERED for e in b.ends)
    assert [p.step for p in b.points] == [-2.0, -2.0, 0.0, 2.0]
    # the down side is walked first, from the seed
    assert s.calls == [(21.0, 19.0), (19.0, 17.0), (21.0, 23.0)]


def test_active_set_changes_are_labelled_where_they_happen():
    s = LineStepper(lift_below=20.0, phi_from=21.5)
    b = follow(s, s.optimum(17.0), [19.0, 21.0, 23.0], OptimaOptions(max_step=1.0))
    assert [p.C_in for p in b.points] == [17.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0]
    labelled = {p.C_in: p.changes for p in b.points if p.changes}
    assert labelled == {20.0: (ActiveSetChange(lift_constraint(), False, (19.0, 20.0)),),
                        22.0: (ActiveSetChange(PHI, True, (21.0, 22.0)),)}
    assert [p.lift_active for p in b.points] == [True] * 3 + [False] * 4
    assert [p.active_bounds for p in b.points] == [()] * 5 + [("phi",)] * 2
    assert [c for c in b.changes] == [labelled[20.0][0], labelled[22.0][0]]
    rows = {r["C_in"]: r for r in b.rows()}
    assert rows[20.0]["changes"] == "L >= min_lift stops binding between C_in = 19 and 20"
    assert rows[22.0]["changes"] == "phi amplitude bound becomes active between C_in = 21 and 22"
    assert rows[22.0]["active_bounds"] == "phi" and rows[19.0]["active_set"] == "L >= min_lift"
    assert rows[23.0]["end"] == "covered to C_in = 23" and rows[17.0]["end"] == ""


def test_crossing_of_two_branches_on_known_lines():
    # PL_a = 1 - 0.03 C and PL_b = 0.25 + 0.01 C cross at C = 18.75 (PL = 0.4375), between points
    a_s, b_s = LineStepper(pl0=1.0, pl1=-0.03, name="a", reach=0.9), LineStepper(pl0=0.25, pl1=0.01, name="b")
    a = follow(a_s, a_s.optimum(17.0), [19.0, 21.0], OptimaOptions(), name="a")
    b = follow(b_s, b_s.optimum(23.0), [17.0, 19.0, 21.0, 25.0], OptimaOptions(), name="b")
    assert len(a.points) > 3  # a's steps are halved (reach 0.9): its points are not b's
    (x,) = crossings(a, b)
    assert x.C_in == pytest.approx(18.75, abs=1e-12) and x.PL == pytest.approx(0.4375, abs=1e-12)
    assert x.above == "b" and x.bracket[0] < 18.75 < x.bracket[1]
    assert str(x) == "a and b cross at C_in = 18.75 (PL = 0.4375): a higher below, b above"
    assert crossings(b, a)[0].C_in == pytest.approx(18.75, abs=1e-12) and crossings(b, a)[0].above == "b"
    # PL_c = 0.2 + 0.02 C meets a at a point of both, C = 16 ... outside; PL_d = -0.6 + 0.05 C at C = 20 exactly
    d_s = LineStepper(pl0=-0.6, pl1=0.05, name="d")
    d = follow(d_s, d_s.optimum(17.0), [19.0, 20.0, 21.0], OptimaOptions(), name="d")
    (x,) = crossings(a, d)
    assert x.C_in == 20.0 and x.above == "d"
    # ranges that do not overlap, and lines that do not cross over the common range
    e_s = LineStepper(name="e")
    e = follow(e_s, e_s.optimum(25.0), [27.0], OptimaOptions(), name="e")
    assert crossings(a, e) == ()
    f_s = LineStepper(pl0=0.1, pl1=0.0, name="f")
    assert crossings(a, follow(f_s, f_s.optimum(17.0), [21.0], OptimaOptions(), name="f")) == ()


class TwoBasins:
    """Two rival optima: W (weak deviation, k_d 60) exists up to C_in = 22 and its PL falls,
    PL_W = 0.5 - 0.02 (C - 17); S (stiff deviation, k_d 6000) everywhere, PL_S = 0.45. The
    multi-start finds the better verified one where both exist (W below 19.5, S above) or the
    only one."""

    def __init__(self, w_end=22.0):
        self.w = LineStepper(pl0=0.5 + 0.02 * 17, pl1=-0.02, kd=60.0, unstable_above=w_end, name="W", solves=1)
        self.s = LineStepper(pl0=0.45, pl1=0.0, kd=6000.0, name="S", solves=1)
        self.seeds, self.previous = [], []
        self.finished = None

    def seed(self, C, case, previous=()):
        self.seeds.append((C, case))
        self.previous.append(tuple(previous))
        best = [self.s.optimum(C)] + ([self.w.optimum(C)] if self.w.exists(C) else [])
        c = max(best, key=lambda c: c.PL)
        return Candidate(C, c.outcome, c.stiffness, PL=c.PL, L=c.L, active=c.active, verified=True,
                         ipopt_solves=10, payload=c.payload)

    def step(self, C, start):
        return (self.w if start.k_d < 1000 else self.s).step(C, start)

    def finish(self, rows):
        self.finished = list(rows)
        return [("refined",) + tuple(r) for r in rows]


def test_category_rival_branches_each_followed_past_the_other_and_the_crossing():
    c_ins = [17.0, 19.0, 21.0, 23.0, 25.0, 27.0]
    t = TwoBasins()
    out = follow_category(t, c_ins, cases=[f"B{i}" for i in range(1, 7)], options=OptimaOptions(min_step=0.1))
    # the multi-start at the first C_in and where W ends (the first C_in it did not reach), no more
    assert t.seeds == [(17.0, "B1"), (23.0, "B4")]
    w, s = out.branches
    assert w.points[0].k_d == 60.0 and s.points[0].k_d == 6000.0
    assert w.end(+1).reason is EndReason.MIN_STEP and w.end(+1).outcome.status is Status.REJECTED
    assert 21.8 < w.c_range[1] <= 22.0
    # the second multi-start also starts from the verified point of W nearest to it (its last)
    assert t.previous == [(), (("W", w.c_range[1]),)]
    # S, another basin, is followed down through every C_in below its seed: past W's range
    assert s.c_range == (17.0, 27.0) and [e.reason for e in s.ends] == [EndReason.COVERED] * 2
    (x,) = out.crossings
    assert x.C_in == pytest.approx(19.5, abs=1e-12) and x.PL == pytest.approx(0.45) and x.above == s.name
    # rows: the best branch at each C_in, refined by finish
    # (PL_W = 0.46 > 0.45 at 19, 0.42 < 0.45 at 21)
    assert out.chosen == (w.name, w.name, s.name, s.name, s.name, s.name)
    assert t.finished == [("W", 17.0), ("W", 19.0), ("S", 21.0), ("S", 23.0), ("S", 25.0), ("S", 27.0)]
    assert out.results[0] == ("refined", "W", 17.0)
    # solves: 2 multi-starts of 10 and one per trial
    assert out.ipopt_solves == 20 + len(w.trials) + len(s.trials)
    assert all(p.target for b in out.branches for p in b.points if p.C_in in c_ins)
    sel = [(r["branch"], r["C_in"]) for r in out.rows() if r["selected"]]
    assert sorted(sel, key=lambda v: v[1]) == list(zip(out.chosen, c_ins))


def test_category_a_single_branch_needs_one_multi_start():
    t = TwoBasins(w_end=30.0)
    out = follow_category(t, [21.0, 17.0, 19.0], options=OptimaOptions())
    assert t.seeds == [(17.0, None)]
    (w,) = out.branches
    assert [p.C_in for p in w.points] == [17.0, 19.0, 21.0]
    assert [r[1:] for r in out.results] == [("W", 21.0), ("W", 17.0), ("W", 19.0)]  # the order given
    assert out.crossings == ()


def test_a_failed_multi_start_is_its_row_and_the_next_seed_is_followed_back_over_it():
    class Infeasible17(TwoBasins):
        def seed(self, C, case, previous=()):
            if C == 17.0:
                self.seeds.append((C, case))
                return Candidate(C, Outcome(Status.INFEASIBLE, "max L = 0.9 < 1"), {}, ipopt_solves=4,
                                 payload=("infeasible", 17.0))
            return super().seed(C, case, previous)

    t = Infeasible17(w_end=30.0)
    out = follow_category(t, [17.0, 19.0, 21.0], options=OptimaOptions())
    assert t.seeds == [(17.0, None), (19.0, None)]
    (w,) = out.branches
    # the seed at 19 is followed down over 17, where the warm start finds the optimum
    assert w.c_range == (17.0, 21.0) and out.chosen[0] == w.name
    assert out.ipopt_solves == 4 + w.ipopt_solves


def test_bad_inputs_are_refused_before_any_solve():
    t = TwoBasins()
    with pytest.raises(ValueError, match="each C_in once"):
        follow_category(t, [17.0, 17.0])
    with pytest.raises(ValueError, match="finite number > 0"):
        follow_category(t, [17.0, 0.0])
    with pytest.raises(ValueError, match="one per C_in"):
        follow_category(t, [17.0, 19.0], cases=["B1"])
    assert t.seeds == []
    with pytest.raises(ValueError, match="optimum to start from"):
        follow(t, Candidate(17.0, Outcome(Status.FAILED, "x"), {}), [19.0])
    with pytest.raises(ValueError, match="min_step"):
        OptimaOptions(min_step=0.0)


def test_followed_past_the_checks_the_kkt_point_goes_on_unverified():
    s = LineStepper(unstable_above=20.3)
    b = follow(s, s.optimum(17.0), [19.0, 21.0, 23.0], OptimaOptions(follow_rejected=True, min_step=0.1))
    assert b.end(+1).reason is EndReason.COVERED and [p.C_in for p in b.points if p.target] == [19.0, 21.0, 23.0]
    # verified up to 20.3, unverified past it; the change located as an end would be (< 2 min_step)
    ((c0, c1, after),) = b.verification_changes
    assert c0 <= 20.3 < c1 and c1 - c0 < 0.2 and after is False
    assert all(p.verified == (p.C_in <= 20.3) for p in b.points)
    past = [p for p in b.points if not p.verified]
    assert past[0].verdict == "rejected: unstable (max |mu| = 1.2 > 0.98)" and b.points[1].verdict == "accepted"
    assert {t.verdict for t in b.trials if t.C_from > 20.3} == {StepVerdict.UNVERIFIED}
    # the halving that located it: refused steps whose reason says so, each half the one before from the same point
    locating = [t for t in b.trials if t.why.endswith("(locating where the checks stop passing)")]
    assert locating and all(t.verdict is StepVerdict.REJECTED for t in locating)
    assert b.at(21.0) is not None and b.at(21.0, verified=True) is None
    # still on the closed-form optimum past the checks
    assert b.at(23.0).k_s == pytest.approx(56.0) and b.at(23.0).PL == pytest.approx(1 - 0.02 * 23)


def test_category_rows_come_only_from_verified_points():
    t = TwoBasins(w_end=22.0)
    out = follow_category(t, [17.0, 19.0, 21.0, 23.0, 25.0, 27.0], options=OptimaOptions(follow_rejected=True))
    w, s = out.branches
    # W followed to 27 unverified, yet 23 gets its multi-start: no verified point there
    assert w.c_range == (17.0, 27.0) and not w.at(23.0).verified and w.at(21.0).verified
    assert [c for c, _ in t.seeds] == [17.0, 23.0]
    (x,) = out.crossings
    assert x.C_in == pytest.approx(19.5, abs=1e-12) and x.verified
    # PL_W at 25 (0.34) is below S's anyway; at no C_in is an unverified point a row
    assert all(r[0] == "refined" for r in out.results)
    assert [r[1] for r in out.results] == ["W", "W", "S", "S", "S", "S"]
    sel = [r for r in out.rows() if r["selected"]]
    assert all(r["verified"] for r in sel) and len(sel) == 6


def test_a_seed_that_is_no_kkt_point_is_not_followed_and_every_c_in_gets_its_multi_start():
    class Polished(TwoBasins):
        def seed(self, C, case, previous=()):
            return replace(super().seed(C, case, previous), followable=False)

        def step(self, C, start):
            raise AssertionError("no step from a polish")

    t = Polished(w_end=30.0)
    out = follow_category(t, [17.0, 19.0, 21.0], options=OptimaOptions())
    assert [c for c, _ in t.seeds] == [17.0, 19.0, 21.0]
    assert all(len(b.points) == 1 and b.trials == () for b in out.branches)
    assert {e.reason for b in out.branches for e in b.ends} == {EndReason.NOT_FOLLOWABLE}
    assert str(out.branches[0].ends[0]) == ("not followed from C_in = 17 (the seed is no KKT point of the NLP "
                                            "(a polish))")
    assert [r[1:] for r in out.results] == [("W", 17.0), ("W", 19.0), ("S", 21.0)]  # PL_W(21) = 0.42 < 0.45
    # each multi-start starts from the points before it
    assert [tuple(p[1] for p in prev) for prev in t.previous] == [(), (17.0,), (17.0, 19.0)]  # one per branch


class PolishLine(LineStepper):
    """A LineStepper whose KKT point the checks turn down over ``unstable`` (lo, hi) (REJECTED), with a
    polish step in closed form: from ``origin``'s stiffnesses at C, it converges within ``reach`` of
    origin's C_in (else FAILED) to k_s - 1 and PL of the KKT point less ``beside_gap`` (polished
    beside an NLP candidate, ``origin`` a Candidate) or ``last_gap`` (from a point of the branch).
    ``seed`` is the polish at C beside the KKT point; ``polishes`` records (origin C_in, C, near C_in)."""

    def __init__(self, *, unstable=(-math.inf, math.inf), beside_gap=0.004, last_gap=0.01, **kw):
        super().__init__(**kw)
        self.unstable, self.beside_gap, self.last_gap = unstable, beside_gap, last_gap
        self.polishes, self.seeds = [], []

    def polished(self, C, gap) -> Candidate:
        c = self.optimum(C)
        return replace(c, stiffness={**c.stiffness, "k_s": c.stiffness["k_s"] - 1.0}, PL=c.PL - gap, followable=False,
                       polished=True, ipopt_solves=0, payload=("polish", C, gap))

    def step(self, C, start):
        c = super().step(C, start)
        if c.outcome.ok and self.unstable[0] < C < self.unstable[1]:
            return replace(c, outcome=Outcome(Status.REJECTED, "unstable (max |mu| = 1.1 > 0.98)"), verified=False)
        return c

    def polish(self, C, origin, near=None):
        self.polishes.append((origin.C_in, C, None if near is None else near.C_in))
        if abs(C - origin.C_in) > self.reach:
            return Candidate(C, Outcome(Status.FAILED, "polish: no transient from rest with L >= 1"), {})
        return self.polished(C, self.beside_gap if isinstance(origin, Candidate) else self.last_gap)

    def seed(self, C, case, previous=()):
        self.seeds.append(C)
        return replace(self.polished(C, self.beside_gap), ipopt_solves=10)

    def finish(self, rows):
        return list(rows)


def test_a_polished_seed_is_followed_by_polish_steps_with_the_same_step_control():
    s = PolishLine(reach=0.6)  # the KKT point unstable everywhere
    b = follow(s, s.polished(17.0, 0.004), [19.0], OptimaOptions(min_step=0.1))
    A, F = StepVerdict.ACCEPTED, StepVerdict.FAILED
    # the same halved and grown steps as NLP steps of the same reach
    assert steps(b) == [(2.0, F), (1.0, F), (0.5, A), (0.75, F), (0.375, A), (0.5625, A), (0.5625, A)]
    assert [p.C_in for p in b.points] == [17.0, 17.5, 17.875, 18.4375, 19.0]
    assert all(p.polished and p.verified for p in b.points) and b.end(+1).reason is EndReason.COVERED
    # each point the better polish: beside the NLP step's rejected candidate (PL 0.004 below the KKT
    # point's), not from the last point's stiffnesses (0.01 below)
    for p in b.points:
        assert p.PL == pytest.approx(1 - 0.02 * p.C_in - 0.004) and p.k_s == pytest.approx(9 + 2 * p.C_in)
    kept = [t for t in b.trials if t.verdict is A]
    assert all(t.found is Found.POLISH and t.why.startswith("polish beside its candidate kept") for t in kept)
    assert all("NLP step: rejected (unstable" in t.why for t in kept)
    # a refused step: the warm start and the polish from the last point failed, both said
    refused = b.trials[0]
    assert refused.found is None and "NLP step: failed" in refused.why
    assert "polish from C_in = 17: failed (polish: no transient from rest" in refused.why
    # every trial: one NLP step (2 solves, the polishes and this seed none); two polishes where it
    # converged (beside its candidate, from the last point with the candidate as the orbit beside), else one
    assert b.ipopt_solves == 2 * 7 and len(s.calls) == 7
    assert s.polishes[:3] == [(17.0, 19.0, None), (17.0, 18.0, None), (17.5, 17.5, 17.5)]
    assert s.polishes[3] == (17.0, 17.5, 17.5) and len(s.polishes) == 3 * 1 + 4 * 2


def test_the_better_verified_of_nlp_step_and_polish_is_kept():
    # the KKT point is turned down only over (18.5, 20.5): there a polish, elsewhere the NLP step
    # (of higher PL than the polish from the last point) is kept; from a KKT point no polish runs
    s = PolishLine(unstable=(18.5, 20.5))
    b = follow(s, s.polished(19.0, 0.004), [17.0, 23.0], OptimaOptions(max_step=1.0))
    assert [p.C_in for p in b.points] == [17.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0]
    P, N = Found.POLISH, Found.NLP
    assert [p.found for p in b.points] == [N, N, P, P, N, N, N] and all(p.verified for p in b.points)
    gap = {N: 0.0, P: 0.004}
    assert all(p.PL == pytest.approx(1 - 0.02 * p.C_in - gap[p.found]) for p in b.points)
    assert b.at(18.0).payload == ("line", 18.0) and b.at(20.0).payload == ("polish", 20.0, 0.004)
    t21 = next(t for t in b.trials if t.C_in == 21.0)
    assert t21.found is N and t21.why == "NLP step kept (NLP step: PL 0.58; polish from C_in = 20: PL 0.57)"
    # polishes only from the polished points (19 down and up, 20 up): beside the rejected candidate at 20
    assert sorted(s.polishes) == [(19.0, 18.0, 18.0), (19.0, 20.0, 20.0), (20.0, 20.0, 20.0), (20.0, 21.0, 21.0)]
    # a verified NLP step in another basin (k_d x 100, PL higher) is refused as a jump: the polish
    # from the last point is kept, and it keeps no orbit of the other basin beside it
    s = PolishLine(unstable=(0.0, 0.0), jump_above=20.5)
    b = follow(s, s.polished(20.0, 0.004), [21.0, 22.0], OptimaOptions())
    assert [p.found for p in b.points] == [P, P, P] and all(p.k_d == 60.0 for p in b.points)
    assert b.at(21.0).PL == pytest.approx(1 - 0.02 * 21 - 0.01)
    assert s.polishes == [(20.0, 21.0, None), (21.0, 22.0, None)]
    assert all(t.why.startswith("polish from C_in") and "NLP step: jumped (stiffnesses moved" in t.why
               for t in b.trials)


def test_category_polished_seeds_are_followed_and_need_one_multi_start():
    s = PolishLine(reach=3.0)
    out = follow_category(s, [17.0, 19.0, 21.0, 23.0], options=OptimaOptions())
    assert s.seeds == [17.0]
    (b,) = out.branches
    assert [p.C_in for p in b.points] == [17.0, 19.0, 21.0, 23.0] and all(p.polished for p in b.points)
    assert out.results == tuple(("polish", C, 0.004) for C in (17.0, 19.0, 21.0, 23.0))
    assert out.ipopt_solves == 10 + 2 * 3


@pytest.mark.slow
def test_a_short_category_a_branch_is_the_multi_starts_optima():
    from dynamics import build_model
    from ocp.continuation.optima import CollocationStepper
    from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
    from studies import paper
    from studies.category import stiffness_options

    c_ins = [19.0, 20.0, 21.0]
    optimizer = StiffnessOptimizer("A", build_model(), stiffness_options(True), **paper.problem_args("A"))
    try:
        out = follow_category(CollocationStepper(optimizer), c_ins, cases=["A2", "A@C_in=20", "A3"])
        ms = optimize_category(optimizer, c_ins, cases=["A2", "A@C_in=20", "A3"])
    finally:
        optimizer.close()
    (b,) = out.branches
    assert [p.C_in for p in b.points] == c_ins and all(p.verified for p in b.points)
    assert b.ends[0].reason is EndReason.COVERED and b.seed.C_in == 19.0
    for c, m in zip(out.results, ms):
        assert c.status == m.status == "ok" and c.case == m.case
        assert abs(c.PL - m.PL) <= 1e-4 * m.PL
        assert max(abs(getattr(c, k) - getattr(m, k)) / getattr(m, k) for k in ("k_s", "k_r", "k_d")) < 1e-3
        assert c.extra["refined"] == m.extra["refined"]
    # each followed point: one warm start (with the NLP without amplitude constraints first: 1-3 solves)
    assert all(1 <= p.ipopt_solves <= 3 for p in b.points[1:])
    assert out.ipopt_solves == b.ipopt_solves < sum(len(r.extra["attempts"]) for r in ms)
    # the lift bound is active along category A's optima (as the multi-start finds)
    assert all(p.lift_active for p in b.points) and all(m.extra["lift_active"] for m in ms)


@pytest.mark.slow
def test_category_b_is_followed_from_b5s_polished_optimum_with_verified_points():
    from dynamics import build_model
    from ocp.continuation.optima import CollocationStepper
    from ocp.optimize.stiffness import StiffnessOptimizer
    from studies import paper
    from studies.category import stiffness_options

    from dataclasses import replace

    from dynamics import Conventions

    # the weak-deviation basin of the paper's rotational coefficient (the scenario was found there),
    # entered from the main job's B5 (docs/performance.md): solved alone from R3, B5's starts all
    # lie in the stiff-deviation basin
    options = replace(stiffness_options(False), first_start={"k_s": 124.03, "k_r": 12.82, "k_d": 60.38},
                      first_start_name="B5 of the main job")
    model = build_model(Conventions(rotational_coefficient="thin_airfoil"))
    optimizer = StiffnessOptimizer("B", model, options, **paper.problem_args("B"))
    try:
        stepper = CollocationStepper(optimizer, cases={25.0: "B5", 27.0: "B6"})
        seed = stepper.seed(25.0, "B5")
        # B5's multi-start optimum is a polish (its NLP's best candidates are unstable orbits)
        assert seed.outcome.ok and seed.polished and not seed.followable
        b = follow(stepper, seed, [25.0, 27.0], OptimaOptions(), "B5")
        rows = stepper.finish([p.payload for p in b.points])
    finally:
        optimizer.close()
    assert [p.C_in for p in b.points] == [25.0, 27.0] and b.end(+1).reason is EndReason.COVERED
    assert all(p.verified for p in b.points) and b.points[0].polished
    (kept,) = [t for t in b.trials if t.verdict is StepVerdict.ACCEPTED]
    p = b.at(27.0)
    assert kept.found is p.found and p.found in (Found.NLP, Found.POLISH)
    r = p.payload
    v = r.extra["verification"]
    # verified as every reported orbit: periodic on CVODES, stable with the margin, on the lift
    # bound's side, reached from rest (the CVODES transient's L and PL within 1 %)
    assert r.success and r.case == "B6" and v.accepted and r.max_floquet_modulus <= 0.98
    assert r.L >= 1.0 - 1e-6 and abs(v.transient.L - r.L) <= 0.01 * r.L and abs(v.transient.PL - r.PL) <= 0.01 * r.PL
    assert r.starts.startswith("followed (")
    if p.polished:
        orbit = r.extra["refined_periodic"]
        assert r.extra["polished"] and r.extra["periodicity_residual"] <= 1e-6
        assert (r.PL, r.L, r.k_s) == (orbit.PL, orbit.L, orbit.params["k_s"])
        # the collocation orbit beside it: the NLP step's at 27, or, where that step gave no orbit
        # and the polish started from the branch's point, that point's (CollocationStepper.polish)
        beside = 25.0 if "polish from C_in = 25" in r.starts else 27.0
        assert r.extra["periodic"].params["C_in"] == beside
    # the same basin as B5's (weak deviation), PL falling with C_in as along Table IV's B column
    assert 40.0 < p.k_d < 100.0 and p.PL < b.at(25.0).PL
    # finish (the refinement) leaves a polish as it is
    assert all(a is c for a, c in zip(rows, [q.payload for q in b.points]) if c.extra.get("polished"))
