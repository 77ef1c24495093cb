"""Optimal spring stiffnesses over periodic wingbeats by direct collocation (Section IV).

API in a few lines::

    from ocp.optimize.stiffness import StiffnessOptimizer
    bounds = {"k_s": (20.0, 200.0), "k_r": (2.0, 50.0), "k_d": (30.0, 7000.0)}   # e.g. the paper's Table III
    opt = StiffnessOptimizer("B", min_lift=1.0, bounds=bounds)   # the NLP built ONCE (C_in a parameter)
    res = opt.optimize(opt.problem(21.0))                   # OptimumResult, method "collocation"
    res2 = opt.optimize(opt.problem(23.0), previous=res)    # continuation start
    res.status            # "ok", "infeasible: max L = 0.115 < 1", or "failed: ..."
    res.extra["fourier"]  # Table IV column of the optimal kinematics
    thr = opt.lift_threshold(21.0)                          # smallest C_in with max L >= min_lift

The NLP (:class:`ocp.periodic.problem.PeriodicProblem`) has the collocation states of one periodic
wingbeat and the free stiffnesses as decision variables, the cycle means of lift and power as
lifted variables tied to their quadratures (so ``PL = mean_lift / mean_power`` stays sparse),
L >= min_lift, the stiffness bounds, and ``(max - min)/2 <= StiffnessOptions.amplitude_bound`` of
every angle over every collocation point. One solver holds both objectives, chosen per solve
by an NLP parameter: ``max_PL`` (with the lift constraint) and ``max_L`` (without it; the
constraint's row is freed). ``max_L`` runs first: if the best attainable L
over the starts is below ``min_lift`` the problem is reported infeasible with the max-L point's
numbers, instead of trusting an Ipopt run to prove infeasibility of a nonconvex problem.
Infeasible is reported only from a verified max-L orbit: when every max-L orbit fails the checks
(the best attainable L can sit on an unstable orbit while stable wingbeats with L >= min_lift
exist) and the best converged one has L >= min_lift, phase 2 runs all the same, its verified
max-PL orbit is the result, and the message says that max L is unverified.

Starts: ``StiffnessOptions.first_start`` (default the geometric middle of the bounds; the studies
give the paper's R3), the best point of a coarse shooting scan over the free
stiffnesses (by default by the compiled fixed-step RK4 of ``ocp.simulate.rk4``: it only ranks starts,
see ``StiffnessOptions.scan_scheme``), the previous C_in's optimum (continuation), and for ``max_PL`` the max-L point.
The best converged start is kept and ``starts`` says how many agree with it. With
``StiffnessOptions.workers > 1`` the starts of each phase run side by side in spawned worker
processes that hold their own copy of the NLPs (``ocp.parallel.workers.SideBySide``; the model reaches
them as its ``dynamics.ModelSpec`` and is rebuilt there), and so do the Floquet and transient
checks; the result is the same, bit for bit.

Only verified candidates count (``check=True``, the default): the converged starts of a
phase are verified best first, by the Floquet multipliers of the CVODES orbit through the
NLP's x(0) (every ``|mu| <= 1 - stability_margin``) and by a transient from rest with the same
stiffnesses (L and PL within ``transient_rtol``; both of ``StiffnessOptions.verification``, an
``ocp.verification.VerificationOptions``); the first that passes is
kept, every rejected one is recorded in ``extra["rejected"]`` with why, and when none passes
new starts are made from the stable orbits the transients reached. While candidates are sorted
out their transient from rest is first the compiled RK4 one (``StiffnessOptions.candidate_transient``);
the reported point always has the CVODES transient, run once on it. The accepted optimum is
then re-solved by CVODES shooting in shrinking trust regions (``StiffnessOptions.refine``),
so its periodicity residual meets ``refine_tol``, unless the exact orbit at its stiffnesses
passes every check and the re-solve would gain less than ``refine_gain_rtol`` of PL
(``ocp.optimize.checks.resolve_needed``): that orbit is then reported. ``extra["mesh"]`` and
``extra["refine_trust"]`` say which orbit is reported. The max-L solves of
:meth:`StiffnessOptimizer.lift_threshold` are not verified.

Timing: ``solve_s`` is the whole wall time of a result (finding it and checking it, plus the
backward-continuation passes of :func:`optimize_category` and the refinement);
``extra["optimize_s"]`` is the part spent finding the optimum (scan, start guesses, every
Ipopt start) and ``extra["check_s"]`` the part spent verifying candidates (Floquet,
transient), analysing the winner (Fourier) and refining it by shooting (``refine_s``);
``optimize_s + check_s <= solve_s`` (the rest is bookkeeping).
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from dynamics import Model, ModelSpec, build_model
from dynamics.equations import PARAM_NAMES
from ocp.fourier import fourier_table
from ocp.interrupt import interruptible
from ocp.optimize import selection
from ocp.optimize.checks import LIFT_SLACK
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.problem import CollocationDetails, OptimumResult, StiffnessProblem, driven_c_in
from ocp.optimize.solvers import Attempt, StartSolvers, solvers_from_spec
from ocp.optimize.starts import Start, Starts
from ocp.optimize.threshold import ThresholdResult, lift_threshold
from ocp.parallel.workers import SideBySide, resolve_workers
from ocp.periodic.problem import PeriodicResult, describe_transcription
from ocp.verification import relative_gap
from ocp.status import Status

METHOD = CollocationDetails.METHOD


@dataclass
class CheckClock:
    """Seconds one :meth:`StiffnessOptimizer.optimize` call (or record) spent verifying candidates:
    checking work done while selecting, counted as ``check_s``, not ``optimize_s``. One per call,
    passed down the selection, so that the optimizer holds no state of a call."""

    seconds: float = 0.0

    @contextlib.contextmanager
    def timing(self):
        tic = time.perf_counter()
        try:
            yield
        finally:
            self.seconds += time.perf_counter() - tic


class StiffnessOptimizer:
    """Collocation optimizer of one category: NLPs built once, reused for every C_in.

    Parameters
    ----------
    category : {"A", "B"}
    model : dynamics.Model, optional
        Default ``build_model()``.
    options : StiffnessOptions, optional
    min_lift : float
        Lower bound on L of the ``max_PL`` NLP [-] (paper: 1). Fixed at build time.
    bounds : dict
        (min, max) of k_s, k_r, k_d [-] (typically the paper's Table III, ``studies.paper``). Required.
    k_d_fixed : float, optional
        k_d of category A [-]; required there (``StiffnessProblem``).
    """

    def __init__(self, category: str, model: Model | None = None, options: StiffnessOptions | None = None,
                 min_lift: float = 1.0, *, bounds: dict, k_d_fixed: float | None = None):
        tic = time.perf_counter()
        # C_in is an NLP parameter, set per solve: the template's is a placeholder no solve reads
        self.template = StiffnessProblem(category, 1.0, bounds=dict(bounds), min_lift=float(min_lift),
                                         k_d_fixed=None if k_d_fixed is None else float(k_d_fixed))
        self.category = category
        self.model = model or build_model()
        self.options = options or StiffnessOptions()
        n = resolve_workers(int(self.options.workers))
        # a model travels to workers as its ModelSpec, as to the sweep's and the GA's workers
        spec = ModelSpec.of(self.model) if n > 1 else None
        # workers start building their NLPs first, side by side with this process's own
        self._side = SideBySide(None, solvers_from_spec, (spec, self.options, self.template), n)
        try:
            self.solvers = StartSolvers(self.model, self.options, self.template)
            self.transient = self.solvers.transient
            self.starts = Starts(self.model, self.options, self.template)
        except BaseException:
            self._side.close()
            raise
        self._side.local = self.solvers
        self._side.wait_ready()
        self.build_s = time.perf_counter() - tic

    @property
    def n_workers(self) -> int:
        """Worker processes running starts beside this one (0: none, or their pool broke)."""
        return self._side.n_workers

    def close(self):
        """Stop the worker processes (later calls run in this process)."""
        self._side.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def min_lift(self) -> float:
        return self.template.min_lift

    def problem(self, C_in: float) -> StiffnessProblem:
        """The StiffnessProblem of this optimizer at ``C_in``."""
        t = self.template
        return StiffnessProblem(t.category, float(C_in), bounds=dict(t.bounds), min_lift=t.min_lift,
                                k_d_fixed=t.k_d_fixed)

    def _check_problem(self, problem: StiffnessProblem):
        t = self.template
        if (problem.category, problem.min_lift, problem.k_d_fixed) != (t.category, t.min_lift, t.k_d_fixed) \
                or problem.bounds != t.bounds:
            raise ValueError("the problem's category, min_lift, bounds or k_d_fixed differ from the optimizer's; "
                             "build a StiffnessOptimizer for it (they are fixed when the NLP is built)")

    def run_starts(self, starts: list[Start]) -> list[Attempt]:
        """Run :class:`ocp.optimize.starts.Start` records side by side (``options.workers``), one
        Attempt each, in order."""
        return self._side.run([(StartSolvers.attempt, (s,)) for s in starts])

    # --- the optimization ---------------------------------------------------------------
    @interruptible  # Ctrl-C anywhere in it stops the run: callers read a RuntimeError as a failed C_in
    def optimize(self, problem: StiffnessProblem, previous=None, case: str | None = None, check: bool = True,
                 *, fresh: bool = True, prior=(), refine: bool | None = None) -> OptimumResult:
        """Maximize PL at ``problem.C_in``; see the module docstring for the phases.

        Parameters
        ----------
        problem : StiffnessProblem
            Must match the optimizer's category, min_lift and bounds.
        previous : OptimumResult or sequence of them, optional
            Results of this optimizer at other C_in: their NLP solutions are continuation starts.
        case : str, optional
            Row name (default ``problem.default_case``, e.g. ``B@C_in=21``; the studies give the paper's A1..B6).
        check : bool
            Verify candidates (stable with ``stability_margin``, reached from rest within
            ``transient_rtol``) and keep the best that passes, with recovery starts when none
            does; then the Fourier analysis. False: the best converged start, unverified
            (its message says so).
        fresh : bool
            Run the first (``StiffnessOptions.first_start``) and coarse-scan starts (False: only
            continuation and ``prior``).
        prior : sequence of Attempt
            Attempts already made at this C_in (``res.extra["attempts"]``), counted again
            instead of re-run (with their verdicts).
        refine : bool, optional
            Re-solve the accepted optimum by shooting (``StiffnessOptions.refine``); default:
            when ``check`` and ``refine != "none"``.
        """
        self._check_problem(problem)
        if previous is None:
            previous = []
        elif isinstance(previous, OptimumResult):
            previous = [previous]
        if refine is None:
            refine = check and self.options.refine != "none"
        tic = time.perf_counter()
        C = float(problem.C_in)
        case = case or problem.default_case
        prior = list(prior)
        clock = CheckClock()  # this call's verification time, counted as checking, not optimizing
        new = self.starts.fresh(C) if fresh else None

        # phase 1: the best attainable L under the same bounds
        attempts = [a for a in prior if a.objective == "max_L"]
        attempts += self.run_starts(self.starts.max_L(new, previous, C))
        if not any(a.success for a in attempts):
            return self._failed(problem, case, "failed: no max-L start converged: "
                                + "; ".join(f"{a.start}: {a.result.status}" for a in attempts), attempts, tic)
        # a max-L point is reported only where the row is infeasible: until then a screening
        # transient from rest decides (StiffnessOptions.candidate_transient)
        best_lift, attempts = self._best("max_L", attempts, C, check, clock, screen=True)
        if best_lift is not None and best_lift.screened and best_lift.result.L < self.min_lift:
            # infeasible: the max-L point is the reported one, so it needs the CVODES transient
            # (candidates are confirmed best first; one it rejects gives way to the next)
            best_lift, attempts = self._best("max_L", attempts, C, check, clock)
        lift_note = ""
        if best_lift is None:
            # the best attainable L may sit on an unstable orbit (with added mass it does) while
            # stable wingbeats with L >= min_lift exist: phase 2 still runs, and only a verified
            # max-PL orbit counts; max L is then the unverified NLP's
            ranked = self._ranked("max_L", attempts)
            if not ranked or ranked[0].result.L < self.min_lift:
                return self._failed(problem, case, "failed: no max-L orbit passed the checks: "
                                    + selection.verdicts(attempts, "max_L"), attempts, tic)
            best_lift = ranked[0]
            lift_note = (f"; no max-L orbit passed the checks ({selection.verdicts(attempts, 'max_L')}), so max L "
                         f"= {best_lift.result.L:.4g} is unverified")
        max_L = best_lift.result.L

        if max_L < self.min_lift:
            res = self._result(problem, case, best_lift, attempts, "max_L", tic, check, clock)
            verified = " verified" if check else ""
            if res.success:  # a failure confirm_ok found in its numbers stands
                res.status = f"infeasible: max L = {max_L:.4g} < {self.min_lift:g}"
            res.message = (f"best attainable L over the{verified} max-L orbits is {max_L:.6g} (stiffnesses and "
                           f"kinematics of that point reported); L >= {self.min_lift:g} needs a larger C_in; "
                           + res.message)
            res.extra["max_L_result"] = best_lift.result
            res.extra["max_L"] = max_L
            if refine:
                res = self.refine([res])[0]
            return res

        # phase 2: max PL subject to L >= min_lift, from every start and from the max-L point
        pl_attempts = [a for a in prior if a.objective == "max_PL"]
        lr = best_lift.result
        tried = any(a.result is best_lift.result for a in prior)  # its verified record may be a new Attempt
        attempts += pl_attempts + self.run_starts(self.starts.max_PL(new, None if tried else lr, previous, C))
        best, attempts = self._best("max_PL", attempts, C, check, clock)
        polished, polish_note, attempts = self._polish(best, attempts) if check else (None, "", attempts)
        if polished is not None:
            seed, pr, v, polish_s = polished
            res = self._polished(problem, case, seed, attempts, pr, v, polish_s, tic, clock)
            res.extra.update(max_L_result=lr, max_L=max_L)
            res.message += lift_note + (f"; other polishes: {polish_note}" if polish_note else "")
            return res
        if best is None:
            res = self._result(problem, case, best_lift, attempts, "max_L", tic, check, clock)
            pl = [a for a in attempts if a.objective == "max_PL"]
            if not any(a.success and a.result.L >= self.min_lift - LIFT_SLACK for a in pl):
                why = "no max-PL start converged"
            else:
                why = "no max-PL orbit passed the checks"
            res.status = f"failed: {why} although max L = {max_L:.4g} >= {self.min_lift:g}: " + \
                selection.verdicts(attempts, "max_PL")
            res.message += lift_note + (f"; polish: {polish_note}" if polish_note else "")
            res.extra["max_L_result"], res.extra["max_L"] = lr, max_L
            return res
        res = self._result(problem, case, best, attempts, "max_PL", tic, check, clock)
        res.message += lift_note + (f"; polish not reported: {polish_note}" if polish_note else "")
        res.extra["max_L_result"], res.extra["max_L"] = lr, max_L
        if refine:
            res = self.refine([res])[0]
        return res

    def _polish(self, best: Attempt | None, attempts: list[Attempt]):
        """Polish the rejected max-PL candidates of higher PL than ``best`` (``StiffnessOptions.polish_starts``).

        A candidate polished before (its ``Attempt.polish``) is not polished again.

        Returns ``((seed, orbit, verification, seconds) or None, note, attempts)``: the polish of
        largest PL that beats ``best``, with the candidate it started from and the wall time of
        the polishes run; ``note`` says what each polish gave; ``attempts`` a new list with each
        seed replaced by its record holding the polish.
        """
        n = self.options.polish_starts
        limit = best.result.PL if best is not None else -math.inf
        seeds = []
        for a in self._ranked("max_PL", attempts):
            if len(seeds) >= n or not a.result.PL > limit:
                break
            # every candidate ranked above the accepted one was verified (and rejected) by _pick
            if not a.verification.accepted and not any(self._same(a, b, "PL") for b in seeds):
                seeds.append(a)
        if not seeds:
            return None, "", attempts
        tic = time.perf_counter()
        todo = [a for a in seeds if a.polish is None]
        outs = iter(self._side.run([(StartSolvers.polish, ("max_PL", a.result)) for a in todo]))
        polished = {id(a): (a if a.polish is not None else replace(a, polish=tuple(next(outs)))) for a in seeds}
        wall = time.perf_counter() - tic
        attempts = [polished.get(id(a), a) for a in attempts]
        seeds = [polished[id(a)] for a in seeds]
        good, notes = [], []
        for a in seeds:
            pr, v, why = a.polish  # an orbit comes back only when it counts
            if pr is not None and pr.PL > limit:
                good.append((a, pr, v))
                notes.append(f"from '{a.start}': PL {pr.PL:.6g}, L {pr.L:.6g}")
            elif pr is not None:
                notes.append(f"from '{a.start}': PL {pr.PL:.6g} <= the accepted {limit:.6g}")
            else:
                notes.append(f"from '{a.start}': {why}")
        if not good:
            return None, "; ".join(notes), attempts
        seed, pr, v = max(good, key=lambda g: g[1].PL)
        return (seed, pr, v, wall), "; ".join(note for a, note in zip(seeds, notes) if a is not seed), attempts

    def _best(self, objective: str, attempts: list[Attempt], C: float, check: bool, clock: CheckClock,
              screen: bool = False):
        """The best converged ``objective`` attempt that passes the checks, and the attempts.

        Candidates are verified best first (``_pick``, ``screen`` as there); when none passes, up to
        ``recovery_starts`` new starts are run (``Starts.recovery``) and verified in turn. Without
        ``check`` the best converged one, unverified.

        Returns ``(best or None, attempts)``: a new list, each attempt verified here replaced by
        its verified record (``attempts`` and its Attempts are left as they were), the recovery
        starts' appended; ``best`` is one of its elements.
        """
        if not check:
            r = self._ranked(objective, attempts)
            return (r[0] if r else None), attempts
        best, attempts = self._pick_among(objective, attempts, screen, clock)
        if best is None and self.options.recovery_starts:
            starts = self.starts.recovery(objective, self._ranked(objective, attempts), C, self._same)
            if starts:
                best, attempts = self._pick_among(objective, attempts + self.run_starts(starts), screen, clock)
        return best, attempts

    def _pick_among(self, objective: str, attempts: list[Attempt], screen: bool, clock: CheckClock):
        """:meth:`_pick` over the ranked ``objective`` attempts of ``attempts``; returns ``(best or None,
        attempts)``, the latter a new list with each attempt :meth:`_pick` verified in its place."""
        ranked = self._ranked(objective, attempts)
        best, checked = self._pick(objective, ranked, screen, clock)
        new = {id(a): b for a, b in zip(ranked, checked) if b is not a}
        return best, [new.get(id(a), a) for a in attempts]

    def _ranked(self, objective: str, attempts: list[Attempt]) -> list[Attempt]:
        return selection.ranked(objective, attempts, self.min_lift)

    def _same(self, a: Attempt, b: Attempt, key: str) -> bool:
        return selection.same(a, b, key, self.template.free, self.options.agree_tol)

    def _pick(self, objective: str, ranked: list[Attempt], screen: bool = False, clock: CheckClock | None = None):
        """The first of ``ranked`` that passes the checks; each is verified once (twins share a
        verdict), up to one per process side by side.

        With ``StiffnessOptions.candidate_transient="rk4"`` the transient from rest of a
        candidate is first the compiled RK4 one (``Checks.screen``): a rejection there is final,
        an acceptance counts as it is with ``screen`` and is otherwise confirmed by the CVODES
        transient first (``Checks.confirm``; rejected there, the next candidate is tried).

        Returns ``(best or None, checked)``: ``checked`` is ``ranked`` in order, each attempt this
        call verified (or confirmed, or gave its twin's verdict) replaced by a new record with
        its ``verification`` and ``screened``; ``ranked`` and its Attempts are not changed.
        """
        clock = clock if clock is not None else CheckClock()
        key = selection.objective_key(objective)
        batch_size = max(1, self.n_workers + 1)
        rk4 = self.options.candidate_transient == "rk4"
        checked = list(ranked)
        for i in range(len(checked)):
            if checked[i].verification is None:
                a = checked[i]
                twin = next((b for b in checked[:i] if b.verification is not None and self._same(a, b, key)), None)
                if twin is not None:
                    checked[i] = replace(a, verification=twin.verification, screened=twin.screened)
                else:
                    batch = [j for j in range(i, len(checked)) if checked[j].verification is None][:batch_size]
                    with clock.timing():
                        if rk4:
                            outs = self._side.run([(StartSolvers.screen, (objective, checked[j].result))
                                                   for j in batch])
                        else:
                            verdicts = self._side.run([(StartSolvers.verify, (objective, checked[j].result))
                                                       for j in batch])
                            outs = [(v, False) for v in verdicts]
                    for j, (v, screened) in zip(batch, outs):
                        checked[j] = replace(checked[j], verification=v, screened=screened)
            a = checked[i]
            if a.verification.accepted and a.screened and not screen:
                checked[i] = a = self._confirm(a, clock)
            if a.verification.accepted:
                return a, checked
        return None, checked

    def _confirm(self, a: Attempt, clock: CheckClock) -> Attempt:
        """``a`` with its screened acceptance replaced by the verdict with the CVODES transient (a
        new record, timed as checking)."""
        with clock.timing():
            (v,) = self._side.run([(StartSolvers.confirm, (a.result, a.verification))])
        return replace(a, verification=v, screened=False)

    def _failed(self, problem, case, status, attempts, tic) -> OptimumResult:
        wall = time.perf_counter() - tic
        return OptimumResult(case=case, category=problem.category, C_in=float(problem.C_in), method=METHOD,
                             status=status, starts=f"0/{len(attempts)}", solve_s=wall,
                             n_evaluations=len(attempts), message=status,
                             extra=CollocationDetails(attempts=attempts, optimize_s=wall, check_s=0.0,
                                                      scan_scheme=self.starts.scheme, rejected=_rejected(attempts)))

    def record(self, problem: StiffnessProblem, case: str, attempt: Attempt, attempts, objective: str,
               check: bool = True, *, tic: float | None = None, verify_s: float = 0.0) -> OptimumResult:
        """The record ``optimize`` makes of its winner, for an ``attempt`` run elsewhere (e.g. a
        warm start of ``ocp.continuation.optima``).

        With ``check``, ``attempt`` is verified as ``optimize``'s winner is (its verdict kept when
        it has one; a screened acceptance confirmed by the CVODES transient) and analysed (Fourier);
        the record's status stays "ok" whatever the verdict (``extra["verification"]`` holds it).
        ``attempts``: every attempt behind it (``attempt`` among them); ``tic``: when the work
        began (``time.perf_counter()``; default now), ``verify_s`` [s] of it already spent on
        checks (counted as ``check_s``, not ``optimize_s``).
        """
        self._check_problem(problem)
        return self._result(problem, case, attempt, list(attempts), objective,
                            time.perf_counter() if tic is None else tic, check, CheckClock(float(verify_s)))

    def polished_record(self, problem: StiffnessProblem, case: str, seed: Attempt, attempts, orbit: PeriodicResult,
                        verification, polish_s: float, *, tic: float | None = None,
                        verify_s: float = 0.0) -> OptimumResult:
        """The record ``optimize`` makes of a polish (``ocp.optimize.checks.Checks.polish``): the
        verified ``orbit`` (``verification`` accepted), found in ``polish_s`` [s] (added to the
        record's ``solve_s`` and ``check_s``) beside the candidate ``seed`` (an Attempt of
        ``attempts``, verified already, else verified here: its collocation orbit stays
        ``extra["periodic"]``); ``extra["polished"]`` True. ``tic``, ``verify_s`` as :meth:`record`."""
        self._check_problem(problem)
        return self._polished(problem, case, seed, list(attempts), orbit, verification, polish_s,
                              time.perf_counter() if tic is None else tic, CheckClock(float(verify_s)))

    def _polished(self, problem, case, seed: Attempt, attempts, orbit, verification, polish_s, tic,
                  clock: CheckClock) -> OptimumResult:
        res = self._result(problem, case, seed, attempts, "max_PL", tic, True, clock)
        res = self._refined(res, orbit, verification, "", polish_s, how="polished")
        res.extra.update(polished=True, polish_s=polish_s, refine_s=0.0)
        return res

    def _result(self, problem, case, winner: Attempt, attempts, objective, tic, check,
                clock: CheckClock) -> OptimumResult:
        best = winner.result
        p = best.params
        res = OptimumResult(case=case, category=problem.category, C_in=float(problem.C_in), method=METHOD,
                            status="ok", k_s=p["k_s"], k_r=p["k_r"], k_d=p["k_d"], PL=best.PL, L=best.L,
                            stroke_amp_deg=math.degrees(best.amplitudes["phi"]),
                            rotation_amp_deg=math.degrees(best.amplitudes["psi"]),
                            deviation_amp_deg=math.degrees(best.amplitudes["theta"]),
                            starts=selection.agreement(best, attempts, objective, self.template.free,
                                                       self.options.agree_tol), n_evaluations=len(attempts),
                            history=[(a.start, a.objective, a.result.status, a.result.L, a.result.PL, a.verdict)
                                     for a in attempts])
        lift_active = objective == "max_PL" and best.L - self.min_lift <= self.options.lift_active_tol
        res.extra = CollocationDetails(periodic=best, attempts=attempts, objective=objective,
                                       lift_active=lift_active, ipopt_status=best.solver_status,
                                       iterations=best.iterations, best_start=winner.start,
                                       amplitude_constraints=winner.amplitude_constraints,
                                       rejected=_rejected(attempts), mesh=describe_transcription(best.transcription),
                                       refined=False)
        res.message = (f"{objective}: best from start '{winner.start}', Ipopt {best.solver_status} in {best.iterations} "
                       f"iterations; amplitude constraints {winner.amplitude_constraints}")
        n_rej = len(res.extra["rejected"])
        if n_rej:
            res.message += f"; {n_rej} better candidate(s) rejected by the checks"
        res.extra["scan_scheme"] = self.starts.scheme
        t_check = time.perf_counter()
        verify_s = clock.seconds if check else 0.0
        # verifying candidates happens while selecting, but it is checking work, not optimizing
        res.extra["optimize_s"] = t_check - tic - verify_s
        res.extra["check_s"] = verify_s
        if check:
            checked = self._fill_checks(res, winner, objective)
            if checked is not winner:
                res.extra["attempts"] = [checked if a is winner else a for a in attempts]
            res.extra["check_s"] = verify_s + time.perf_counter() - t_check
        else:
            res.message += "; NOT verified (check=False)"
        res.solve_s = time.perf_counter() - tic
        return res.confirm_ok()

    def check_result(self, res: OptimumResult) -> OptimumResult:
        """Verify (stability, transient) and analyse a result made with ``check=False``.

        Returns a new record (its own ``extra``; ``extra["attempts"]`` holds the winning attempt
        with its verification) and leaves ``res`` and its attempts untouched; ``res`` itself
        when it has no orbit to check. A result that fails the checks gets status "failed: ..."
        with the verdict.
        """
        best = res.extra.get("periodic")
        if best is None:
            return res
        tic = time.perf_counter()
        objective = res.extra.get("objective")
        attempts = res.extra.get("attempts")
        given = next((a for a in attempts or () if a.result is best), None)
        new = replace(res, extra=replace(res.extra))
        winner = self._fill_checks(new, given or Attempt("given", objective, best), objective)
        if given is not None and winner is not given:
            new.extra["attempts"] = [winner if a is given else a for a in attempts]
        if not winner.verification.accepted and new.status == "ok":
            new.status = f"failed: the optimum did not pass the checks ({winner.verdict})"
        new.confirm_ok()  # the checks' numbers (transient, multipliers) are reported now
        dt = time.perf_counter() - tic
        new.solve_s += dt
        new.extra["check_s"] = new.extra.get("check_s", 0.0) + dt
        return new

    def _fill_checks(self, res: OptimumResult, winner: Attempt, objective: str) -> Attempt:
        """The winner's verification (Floquet, transient, residual) and its Fourier analysis, into
        ``res`` (the record being built). Returns the winner as verified: ``winner`` itself when it
        held its CVODES verdict already, else a new Attempt with it (``winner`` is not changed)."""
        best = winner.result
        if winner.verification is None:
            winner = replace(winner, verification=self.solvers.verify(objective, best))
        elif winner.screened and winner.verification.accepted:
            # a reported orbit has the CVODES transient from rest (a max-L point reported by a
            # row whose max-PL phase failed)
            winner = replace(winner, verification=self.solvers.confirm(best, winner.verification), screened=False)
        v = winner.verification
        res.extra["verification"] = v
        res.extra["periodicity_residual"] = v.residual
        if v.floquet is not None:
            res.stable, res.max_floquet_modulus = bool(v.floquet.stable), float(v.floquet.max_modulus)
            res.extra["floquet"] = v.floquet
        res.extra["transient"] = v.transient
        tr = v.transient
        if tr is not None and tr.success:
            res.PL_transient, res.L_transient = tr.PL, tr.L
        elif tr is not None:
            res.message += f"; transient {tr.status}"
        o = self.options
        t = np.arange(o.n_fourier_samples) / o.n_fourier_samples
        solver = self.solvers.solver(objective)
        res.extra["fourier"] = fourier_table(t, solver.disc.trajectory(best.variables, t), o.analysis.fourier_basis,
                                             o.analysis.deviation_phase, o.n_harmonics)
        return winner

    # --- accuracy: the reported orbit re-solved by shooting ---------------------------
    def _bound_active(self, res: OptimumResult) -> bool:
        """Whether the accepted optimum of ``res`` came from the NLP with the amplitude
        constraints and has one at its bound (over the collocation points)."""
        pr = res.extra["periodic"]
        return self.solvers.checks.bounded(pr) and bool(self.solvers.active_amplitudes(res.extra["objective"], pr))

    def refine(self, results) -> list[OptimumResult]:
        """Re-solve verified optima (and max-L points of infeasible rows) by CVODES shooting.

        Each result whose shooting optimum passes the same checks (stable, reached from rest,
        periodicity residual <= ``refine_tol``) takes its numbers, orbit and Fourier column;
        otherwise it keeps the collocation numbers and its message says why. Side by side
        over ``workers``. ``extra["refined"]``, ``extra["mesh"]`` and
        ``extra["periodicity_residual"]`` say which orbit is reported.

        Parameters
        ----------
        results : iterable of OptimumResult
            Left untouched.

        Returns
        -------
        list of OptimumResult
            One per result, in order: a new record (its own ``extra``) for each that was
            refined or tried, the given one itself for each that needs no refinement (not
            verified, or already refined).
        """
        results = list(results)
        todo = [i for i, r in enumerate(results) if isinstance(r.extra.get("periodic"), PeriodicResult)
                and r.extra.get("verification") is not None and r.extra["verification"].accepted
                and not r.extra.get("refined")]
        if not todo:
            return results
        tic = time.perf_counter()
        # the plain shooting NLP cannot carry the amplitude bounds: where the accepted optimum
        # has one active, its exact orbit at fixed stiffnesses is tried first, then shooting
        # between the stroke reversals, which carries the stroke's bound (Checks.refine). An
        # optimum of the constrained NLP with every bound inactive is one of the NLP without them.
        # The lift bound's multiplier of a max-PL optimum is read here, on the NLP that produced it
        # (a worker may not hold that NLP): it decides whether the trust-region re-solve runs at all.
        calls = []
        for r in (results[i] for i in todo):
            active = self._bound_active(r)
            lam = (self.solvers.checks.lift_multiplier("max_PL", r.extra["periodic"])
                   if not active and r.extra["objective"] == "max_PL" else None)
            calls.append((StartSolvers.refine, (r.extra["objective"], r.extra["periodic"], (0.0,) if active else None,
                                                r.extra["verification"].transient, lam)))
        outs = self._side.run(calls)
        share = (time.perf_counter() - tic) / len(todo)
        out = list(results)
        for i, out_i in zip(todo, outs):
            out[i] = self._refined(results[i], *out_i, share)
        return out

    def _refined(self, res: OptimumResult, pr: PeriodicResult | None, v, why: str, share: float,
                 how: str = "refined by shooting") -> OptimumResult:
        """A new record of ``res`` after its shooting refinement (``pr``, its checks ``v``, or
        ``why`` not), ``share`` [s] of the refinement's wall time added; ``res`` is not changed.
        ``how`` names what made ``pr`` in the message (a polish: "polished")."""
        o = self.options
        extra = replace(res.extra)  # shallow: the orbits, attempts and checks it holds are shared, not changed
        extra["refine_s"] = share
        extra["check_s"] = res.extra.get("check_s", 0.0) + share  # accuracy work, not optimizing
        solve_s = res.solve_s + share
        if pr is None or v is None or not v.accepted:
            residual = res.extra.get("periodicity_residual", math.nan)
            tol = o.verification.refine_tol
            over = "" if res.extra.get("periodicity_residual", math.inf) <= tol else f" > {tol:g}"
            return replace(res, solve_s=solve_s, extra=extra,
                           message=res.message + f"; shooting refinement not used ({why}): collocation orbit "
                           f"reported, periodicity residual {residual:.2g}{over}")
        extra["collocation"] = dict(PL=res.PL, L=res.L, k_s=res.k_s, k_r=res.k_r, k_d=res.k_d,
                                    residual=res.extra.get("periodicity_residual"), result=res.extra["periodic"])
        # an orbit at the collocation optimum's own stiffnesses (no re-solve moved them): its L lies
        # above min_lift by the discretization error, and the optimum it reports is on the constraint
        unmoved = all(pr.params.get(n) == res.extra["periodic"].params.get(n) for n in PARAM_NAMES)
        lift_active = (bool(res.extra.get("lift_active")) if unmoved else
                       res.extra.get("objective") == "max_PL" and pr.L - self.min_lift <= o.lift_active_tol)
        # "periodic" stays the collocation orbit: continuation starts warm-start from it
        extra.update(refined_periodic=pr, verification=v, floquet=v.floquet, transient=v.transient,
                     periodicity_residual=v.residual, refined=True, mesh=describe_transcription(pr.transcription),
                     lift_active=lift_active)
        if res.extra.get("objective") == "max_L" and "max_L" in res.extra:
            extra["max_L"] = pr.L
        extra["fourier"] = fourier_table(pr.t[:-1], pr.x[:, :-1], o.analysis.fourier_basis,
                                         o.analysis.deviation_phase, o.n_harmonics)
        extra["refine_trust"] = pr.message
        gap = relative_gap(pr.PL, res.PL)
        # an orbit whose own message starts with how it was made (a polish's) is not said twice
        said, detail = how, pr.message
        if detail.startswith(how + " ") and ":" in detail:
            said, detail = (part.strip() for part in detail.split(":", 1))
        p = pr.params
        new = replace(res, k_s=p["k_s"], k_r=p["k_r"], k_d=p["k_d"], PL=pr.PL, L=pr.L,
                      stroke_amp_deg=math.degrees(pr.amplitudes["phi"]),
                      rotation_amp_deg=math.degrees(pr.amplitudes["psi"]),
                      deviation_amp_deg=math.degrees(pr.amplitudes["theta"]),
                      stable=bool(v.floquet.stable), max_floquet_modulus=float(v.floquet.max_modulus),
                      L_transient=v.transient.L, PL_transient=v.transient.PL, solve_s=solve_s, extra=extra,
                      message=res.message + f"; {said} ({detail}, {pr.iterations} iterations): "
                      f"PL changed by {100 * gap:.2g} %, periodicity residual {v.residual:.2g}")
        return new.confirm_ok()  # the refined orbit's numbers replaced the collocation ones

    # --- where L = min_lift becomes attainable ------------------------------------------
    def lift_threshold(self, C_start: float, target: float | None = None, start: OptimumResult | None = None,
                       progress=None) -> ThresholdResult:
        """:func:`ocp.optimize.threshold.lift_threshold` of this optimizer."""
        return lift_threshold(self, C_start, target, start, progress)

def optimize_category(optimizer: StiffnessOptimizer, c_ins, progress=None, check: bool = True,
                      cases=None) -> list[OptimumResult]:
    """Optimize every C_in in order, each continued from the previous one; failures are kept.

    Then a backward pass (a basin found at a larger C_in may be better at a smaller one), and
    finally the shooting refinement of every verified row (``StiffnessOptions.refine``),
    side by side. ``progress(line)`` is called after each C_in and each improvement.
    ``cases``: the row names, one per C_in (default each problem's ``default_case``).

    Raises
    ------
    ValueError
        Before any solve, when a value of ``c_ins`` is not a finite number > 0, or ``cases``
        does not name each C_in once.
    """
    # all checked before the first solve: a bad value late in the list would stop the run hours in
    c_ins = [driven_c_in(c, "c_ins") for c in c_ins]
    names = [None] * len(c_ins) if cases is None else [str(c) for c in cases]
    if len(names) != len(c_ins):
        raise ValueError(f"cases: {len(names)} name(s) for {len(c_ins)} C_in; give one per C_in")
    say = progress or (lambda line: None)
    out, prev = [], None

    def line(res):
        n_rej = len(res.extra.get("rejected", ()))
        return (f"{res.case} C_in = {res.C_in:g}: {res.status}; k_s = {res.k_s:.4g}, k_r = {res.k_r:.4g}, "
                f"k_d = {res.k_d:.4g}, PL = {res.PL:.4g}, L = {res.L:.4g} (transient L = {res.L_transient:.4g}, "
                f"PL = {res.PL_transient:.4g}), max |mu| = {res.max_floquet_modulus:.3g}, "
                f"{n_rej} candidate(s) rejected, starts {res.starts}, {res.solve_s:.1f} s")

    for C, case in zip(c_ins, names):
        try:
            res = optimizer.optimize(optimizer.problem(C), previous=prev, case=case, check=check, refine=False)
        except (RuntimeError, ValueError) as err:
            p = optimizer.problem(C)
            res = OptimumResult(case=case or p.default_case, category=p.category, C_in=float(C), method=METHOD,
                                status=f"failed: {err}", message=str(err))
        out.append(res)
        say(line(res))
        if res.extra.get("periodic") is not None:
            prev = res
    # backward continuation: a basin found at a larger C_in may be better at a smaller one
    for i in range(len(out) - 2, -1, -1):
        nxt, cur = out[i + 1], out[i]
        if nxt.extra.get("periodic") is None or cur.extra.get("attempts") is None:
            continue
        try:
            cand = optimizer.optimize(optimizer.problem(cur.C_in), previous=nxt, case=cur.case, check=check,
                                      fresh=False, prior=cur.extra["attempts"], refine=False)
        except (RuntimeError, ValueError):
            continue
        # new records: the forward pass's results (and the attempts they hold) stay as they were
        if better(cand, cur):
            out[i] = _with_time_of(cand, cur)
            say("improved by backward continuation: " + line(out[i]))
        else:
            # by result: a prior attempt this pass verified again is a new record of the same solve
            kept = {id(a.result) for a in cur.extra["attempts"]}
            # the rejected pass's Ipopt work, so the iteration count matches the wall time
            iterations = sum(a.result.iterations for a in cand.extra.get("attempts", ()) if id(a.result) not in kept)
            # the same best: its starts count the backward start too
            starts = cand.starts if cand.status == cur.status else cur.starts
            out[i] = _with_time_of(cur, cand, starts=starts, backward_iterations=iterations)
    if check and optimizer.options.refine != "none":
        say(f"refining {sum(r.extra.get('periodic') is not None for r in out)} orbit(s) by CVODES shooting ...")
        out = optimizer.refine(out)
        for r in out:
            if r.extra.get("refined"):
                say(f"{r.case}: refined: PL = {r.PL:.6g}, L = {r.L:.6g}, periodicity residual "
                    f"{r.extra['periodicity_residual']:.2g}, max |mu| = {r.max_floquet_modulus:.3g}")
            elif r.extra.get("periodic") is not None:
                v = r.extra.get("verification")
                why = r.message.rsplit('; ', 1)[-1] if v is not None and v.accepted else "its orbit is not verified"
                say(f"{r.case}: not refined ({why})")
    return out


def _rejected(attempts) -> list[dict]:
    """Every candidate that was verified and rejected: start, objective, L, PL and why."""
    return [dict(start=a.start, objective=a.objective, L=a.result.L, PL=a.result.PL,
                 params={n: a.result.params.get(n) for n in PARAM_NAMES[:3]}, why=a.verdict)
            for a in attempts if a.verification is not None and not a.verification.accepted]


def _with_time_of(res: OptimumResult, other: OptimumResult, starts: str | None = None,
                  **extra) -> OptimumResult:
    """A new record of ``res`` that also counts ``other``'s time: its ``solve_s`` and its
    ``extra["optimize_s"]`` and ``extra["check_s"]`` added [s]; ``starts`` replaced when given and
    ``extra`` set in the new record's own ``extra`` (a shallow copy). ``res`` is not changed."""
    details = replace(res.extra)
    for k in ("optimize_s", "check_s"):
        details[k] = res.extra.get(k, 0.0) + other.extra.get(k, 0.0)
    details.update(extra)
    return replace(res, solve_s=res.solve_s + other.solve_s, starts=res.starts if starts is None else starts,
                   extra=details)


def better(new: OptimumResult, old: OptimumResult, rtol: float = 1e-9) -> bool:
    """Whether ``new`` beats ``old``: feasible over not, then higher PL; both infeasible: higher max L."""
    if new.status == "ok":
        return old.status != "ok" or new.PL > old.PL * (1 + rtol)
    if Status.parse(new.status) is Status.INFEASIBLE and Status.parse(old.status) is Status.INFEASIBLE:
        return new.extra.get("max_L", -math.inf) > old.extra.get("max_L", -math.inf) * (1 + rtol)
    return False
