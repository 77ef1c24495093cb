"""The tests a candidate optimum must pass, and its re-solve by shooting (accuracy).

A collocation optimum counts only when its CVODES orbit is periodic, its Floquet multipliers are
within the stability margin and the transient from rest reaches it (:func:`ocp.verification.judge`),
and it is reported after a CVODES shooting re-solve in trust regions around it, or as the exact
orbit at its stiffnesses where that re-solve would not move it (:meth:`Checks.refine`,
:func:`resolve_needed`). While candidates are sorted out their transient from rest may be the
compiled RK4 one (:meth:`Checks.screen`); a reported one always has the CVODES transient
(:meth:`Checks.confirm`). Every process that runs starts holds one (``StartSolvers.checks``).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from dynamics.equations import PARAM_NAMES
from ocp.interrupt import reraise_interrupt
from ocp.periodic.floquet import FloquetResult
from ocp.periodic.multiple_shooting import MultipleShooting
from ocp.periodic.problem import PeriodicProblem, PeriodicResult, PeriodicSolver, SolverOptions
from ocp.simulate.shooting import motion_outcome, outside_range, undefined_pl_reason
from ocp.verification import Verification

LIFT_SLACK = 1e-6
"""How far below min_lift a shooting orbit's L may lie and still meet L >= min_lift [-] (the
refinement's discretization-free orbits against the collocation NLP's constraint)."""
NEWTON = "newton"
"""``PeriodicResult.solver_status`` and ``transcription["solver"]`` of an exact orbit by
:meth:`Checks.exact_orbit` (no Ipopt run)."""
NEWTON_MAX_STEPS = 4
"""Newton steps of :meth:`Checks.exact_orbit` at most (the orbit is then left to the trust regions)."""
AMPLITUDE_SLACK = 1e-3
"""How far an exact orbit at the collocation optimum's own stiffnesses may pass an amplitude bound
[relative]: the bound held at the collocation points, and the discretization error is not a change
of the optimum."""
NEWTON_TARGET = 0.1
""":meth:`Checks.exact_orbit` stops once the residual is below this fraction of ``VerificationOptions.refine_tol``."""
RK4_NOTE = " (transient from rest by the compiled RK4)"
"""Appended to the verdict of a candidate rejected on a screening transient (:meth:`Checks.screen`)."""
POLISH_BISECTIONS = 6
"""Bisections of :meth:`Checks._bisected` (the segment known to 1/64 of its length)."""
POLISH_TRIES = 3
"""Points of a polish's search verified at most, best first (:meth:`Checks.polish`)."""
POLISH_SPACING = 0.1
"""A polish's next point verified is at least this fraction of ``polish_step`` away (in the
logarithms of the stiffnesses) from those tried: COBYLA's last iterates differ by its tolerance and
would fail alike."""


def refine_gain(multiplier: float, L: float, min_lift: float) -> float:
    """First-order estimate of the PL a shooting re-solve would gain over the exact orbit at the
    collocation stiffnesses [s/m].

    Parameters
    ----------
    multiplier : float
        The collocation NLP's multiplier of L >= min_lift at its optimum, in PL per unit of L
        (CasADi's sign: <= 0 when the bound binds a maximization of PL). ``|multiplier|`` is
        -dPL*/d min_lift, the sensitivity of the optimal PL to the bound.
    L : float
        L of the exact orbit at the collocation stiffnesses [-].
    min_lift : float

    Returns
    -------
    float
        ``|multiplier| x max(L - min_lift, 0)``: the lift the discretization left above the
        bound, priced at the multiplier; nan when the multiplier is not finite. The rest of the
        gain is second order in the shift of the stiffnesses.
    """
    if not math.isfinite(multiplier):
        return math.nan
    return abs(multiplier) * max(L - min_lift, 0.0)


def resolve_needed(*, objective: str, lift_active: bool, L: float, PL: float, min_lift: float,
                   multiplier: float, rtol: float) -> str:
    """Why a trust-region re-solve must run after the exact orbit at the collocation stiffnesses,
    or "" when it need not (the decision of ``StiffnessOptions.refine_gain_rtol``).

    Parameters
    ----------
    objective : str
        The optimum's objective ("max_PL" or "max_L").
    lift_active : bool
        Whether the collocation optimum is on its lift constraint.
    L, PL : float
        The exact orbit's L [-] and PL [s/m].
    min_lift : float
    multiplier : float
        The collocation NLP's multiplier of L >= min_lift (:func:`refine_gain`).
    rtol : float
        ``refine_gain_rtol``; 0 always asks for the re-solve.

    Returns
    -------
    str
        "" (skip the re-solve: the estimate says it would gain less than ``rtol`` x PL), else
        the reason it runs, stated with the numbers that decided it.
    """
    if not rtol > 0:
        return "refine_gain_rtol = 0"
    if objective != "max_PL":
        return f"a {objective} optimum (no lift bound to price the change by)"
    if not lift_active:
        return "the lift constraint is not active (the change would be second order, not estimated)"
    if not L >= min_lift - LIFT_SLACK:
        return f"the exact orbit's L = {L:.8g} < {min_lift:g}"
    gain = refine_gain(multiplier, L, min_lift)
    if not (math.isfinite(gain) and math.isfinite(PL) and PL > 0):
        return "no estimate of the PL gain (no multiplier of the lift constraint)"
    if not gain < rtol * PL:
        return f"first-order PL gain {gain / PL:.2g} of PL >= refine_gain_rtol {rtol:g}"
    return ""


LIFT_RAISE_MARGIN = 0.1
"""Fraction by which :meth:`Checks._lift_raised` raises the collocation's lift bound beyond the
exact orbit's deficit, so that the new exact orbit lands above min_lift rather than on it."""


ACTIVE_RTOL = 1e-5
"""Relative distance of a half peak-to-peak amplitude from its bound under which the bound counts as active."""


def amplitude_active(extremes: dict, bounds: dict, rtol: float = ACTIVE_RTOL) -> list[str]:
    """The angles whose half peak-to-peak amplitude bound is active.

    Parameters
    ----------
    extremes : dict
        ``angle -> (min, max)`` over the points the bound acts on [rad]
        (``PeriodicSolver.point_extremes``).
    bounds : dict
        ``angle -> bound`` on the half peak-to-peak amplitude [rad].
    rtol : float
        An angle counts when ``(max - min) / 2 >= bound * (1 - rtol)``.

    Returns
    -------
    list of str
        The angles at their bound, in the order of ``bounds`` (empty: every bound is
        inactive, and an optimum of the constrained NLP is one of the NLP without them).
    """
    return [a for a, b in bounds.items()
            if a in extremes and 0.5 * (extremes[a][1] - extremes[a][0]) >= float(b) * (1.0 - rtol)]


def _ran_at(transient, params: dict) -> bool:
    """Whether ``transient`` (a SimulationResult or None) was run at these coefficients."""
    ran = getattr(transient, "params", None) or {}
    return transient is not None and all(ran.get(n) == params.get(n) for n in PARAM_NAMES)


class Checks:
    """Verification and shooting refinement of the candidates of one optimizer's NLPs.

    Parameters
    ----------
    solvers : ocp.optimize.solvers.StartSolvers
        Whose collocation NLPs made the candidates (their orbit's start state and CVODES
        checker), options, template and check transient are used.
    """

    def __init__(self, solvers):
        self.solvers = solvers
        self.model, self.options, self.template = solvers.model, solvers.options, solvers.template
        self.transient = solvers.transient
        self._refiners: dict = {}
        self._rk4: dict = {}  # the screening transients by RK4 steps per sample (rk4_transient)

    def run_transient(self, params: dict):
        """The check transient from rest (a SimulationResult; failures in its status)."""
        return self.transient.run(**{n: params[n] for n in PARAM_NAMES})

    def floquet(self, objective: str, x_start, pv, t0):
        """(FloquetResult, "") of the CVODES orbit through ``x_start``, or (None, why) if CVODES failed."""
        try:
            with reraise_interrupt():  # Ctrl-C in CVODES: not a failed Floquet analysis
                return self.solvers.solver(objective).checker.floquet(x_start, pv, t0), ""
        except RuntimeError as err:
            return None, str(err).strip().splitlines()[-1] if str(err).strip() else "error"

    def judge(self, L: float, PL: float, residual: float, floquet, transient) -> Verification:
        """:func:`ocp.verification.judge` with this optimizer's ``StiffnessOptions.verification``."""
        return self.options.verification.judge(L, PL, residual, floquet, transient)

    def verify(self, objective: str, result: PeriodicResult) -> Verification:
        """CVODES periodicity check, Floquet multipliers and the transient from rest of a collocation orbit."""
        orbit = self._orbit_checks(objective, result)
        if isinstance(orbit, Verification):
            return orbit
        residual, fl = orbit
        return self.judge(result.L, result.PL, residual, fl, self.run_transient(result.params))

    def screen(self, objective: str, result: PeriodicResult) -> tuple[Verification, bool]:
        """:meth:`verify` with the transient from rest by the compiled RK4 (:meth:`rk4_transient`).

        Returns ``(verification, screened)``: ``screened`` is True when the transient is the
        RK4 one (an acceptance then still needs :meth:`confirm` before it is reported), False
        when it is the CVODES check transient (RK4 did not succeed, or the orbit failed before
        a transient was needed). A rejection on an RK4 transient says so in its verdict.
        """
        orbit = self._orbit_checks(objective, result)
        if isinstance(orbit, Verification):
            return orbit, False
        residual, fl = orbit
        tr = self.rk4_transient(result.params)
        if tr is None:
            return self.judge(result.L, result.PL, residual, fl, self.run_transient(result.params)), False
        v = self.judge(result.L, result.PL, residual, fl, tr)
        if not v.accepted:
            v = replace(v, verdict=v.verdict + RK4_NOTE)
        return v, True

    def confirm(self, result: PeriodicResult, screened: Verification) -> Verification:
        """The verdict on ``result`` with the CVODES check transient in place of the screening one
        (the periodicity residual and Floquet multipliers of ``screened`` are kept)."""
        return self.judge(result.L, result.PL, screened.residual, screened.floquet, self.run_transient(result.params))

    def _orbit_checks(self, objective: str, result: PeriodicResult):
        """(residual, FloquetResult) of the CVODES orbit through the collocation orbit's start,
        or the rejecting Verification when CVODES failed there."""
        solver = self.solvers.solver(objective)
        pv = np.array([result.params[n] for n in PARAM_NAMES])
        x_start = solver.start_state(result)
        chk = solver.checker.check(x_start, pv, result.t0)
        if chk.status != "ok":
            return Verification(False, f"rejected: CVODES check {chk.status}", chk.residual)
        fl, why = self.floquet(objective, x_start, pv, result.t0)
        if fl is None:
            return Verification(False, f"rejected: Floquet failed: {why}", chk.residual)
        return chk.residual, fl

    def rk4_transient(self, params: dict):
        """The check transient from rest by the compiled fixed-step RK4, or None where it did not succeed.

        Same wingbeats, averaging and samples as the CVODES check transient
        (``StiffnessOptions.verification.transient``), at
        ``scan_rk4_steps_per_wingbeat`` steps per wingbeat (at least one per sample) and, where
        that one does not succeed (category A's stiff k_d = 5e4 is beyond its stability limit),
        at :data:`ocp.optimize.starts.FINER_RK4` times the steps. None when neither succeeds
        or RK4 cannot be built: the caller runs CVODES.
        """
        from ocp.optimize.starts import FINER_RK4  # starts imports this module's users

        steps = self._rk4_steps()
        for k in (steps, FINER_RK4 * steps):
            sim = self._rk4_simulator(k)
            if sim is None:
                return None
            res = sim.run(**{n: params[n] for n in PARAM_NAMES})
            if res.success:
                return res
        return None

    def _rk4_steps(self) -> int:
        """RK4 steps per output sample of the screening transient (``scan_rk4_steps_per_wingbeat``, at least one)."""
        o = self.options
        return max(1, math.ceil(o.scan_rk4_steps_per_wingbeat / o.verification.transient.samples_per_wingbeat))

    def _rk4_simulator(self, steps_per_sample: int):
        """The RK4 check transient at ``steps_per_sample``, built on first use (None: RK4 cannot be built)."""
        from ocp.simulate.rk4 import SweepOptions, SweepSimulator

        if steps_per_sample not in self._rk4:
            try:
                self._rk4[steps_per_sample] = SweepSimulator(self.model, SweepOptions(
                    scheme="rk4", steps_per_sample=steps_per_sample, shooting=self.options.verification.transient))
            except RuntimeError:  # no RK4 here: CVODES for every candidate
                self._rk4[steps_per_sample] = None
        return self._rk4[steps_per_sample]

    def refiner(self, objective: str) -> PeriodicSolver:
        """The shooting NLP of ``objective`` (same free stiffnesses, bounds and lift bound), built on first use.

        Its build is instantaneous (the CVODES integrator is built lazily by CasADi), so every
        process makes its own.
        """
        key = objective
        if key not in self._refiners:
            common = self._refiner_common(objective)
            if objective == "feasibility":  # the exact orbit at fixed coefficients: nothing free
                common = dict(options=common["options"], analysis=self.options.analysis)
            self._refiners[key] = PeriodicProblem(self.model, objective=objective, **common).transcribe(
                MultipleShooting(n_intervals=self.options.refine_intervals))
        return self._refiners[key]

    def _refiner_common(self, objective: str) -> dict:
        """PeriodicProblem arguments of a refinement NLP: the optimizer's free stiffnesses, bounds and
        analysis, the lift bound of max_PL, and the refinement's Ipopt settings (limited memory)."""
        o = self.options
        sopt = SolverOptions(tol=o.tol, max_iter=o.refine_max_iter, hessian="limited-memory",
                             ipopt={"mu_init": o.mu_init, **o.ipopt})
        min_L = dict(min_L=float(self.template.min_lift)) if objective == "max_PL" else {}
        return dict(self.solvers.common, options=sopt, **min_L)

    def refine(self, objective: str, result: PeriodicResult, trust=None, transient=None, multiplier=None):
        """Re-solve an accepted collocation optimum by CVODES shooting, warm-started from it.

        Trust regions ``StiffnessOptions.refine_trust`` are tried in turn: the free stiffnesses
        within that relative distance of the collocation optimum (``inf``: the full bounds,
        0: fixed, the exact orbit at the collocation stiffnesses). The first shooting optimum
        that passes the checks (stable with the margin, reached from rest, residual <=
        ``refine_tol``, L >= min_lift, amplitudes within bounds on the CVODES trajectory) is
        returned. Why a sequence: near a fold of the orbit family the best stable point lies
        on the stability margin; an unrestricted re-solve can cross it onto the unstable
        branch, a smaller trust region stays on the stable side.

        ``transient``: the check transient already run at ``result.params`` (the candidate's
        verification), reused for the fixed-stiffness region instead of running it again.

        When none is accepted and ``result`` had its amplitude constraints enforced
        (:meth:`bounded`), the same loop runs with :meth:`reversal_refiner` (nodes on the stroke
        reversals, phi's amplitude bound on them) over the nonzero ``StiffnessOptions.refine_trust``
        regions (the given ``trust`` may hold only 0: the optimizer asks for the exact orbit
        alone where a bound is active, :func:`amplitude_active`).

        Before the trust regions, where the default ones would be tried (``trust`` None) and
        ``StiffnessOptions.refine_gain_rtol`` > 0: the exact orbit at the collocation
        stiffnesses (:meth:`exact_orbit`) is returned when it passes the same checks and
        :func:`resolve_needed` finds that the re-solve would not move the optimum (its
        first-order PL gain below ``refine_gain_rtol`` x PL); otherwise the trust regions
        follow, from the collocation orbit as before. Where that exact orbit's L lies below
        min_lift (the discretization error), the exact orbit tried instead is the one at the
        optimum of the collocation NLP with the lift bound raised by the deficit
        (:meth:`_lift_raised`), under the same checks.

        ``multiplier``: the collocation NLP's multiplier of the lift bound at ``result``
        (:meth:`lift_multiplier`, read by the caller that holds that NLP); None reads it here.

        Returns ``(PeriodicResult or None, Verification or None, why)``, ``why`` listing every
        trust region's outcome.
        """
        o = self.options
        notes = []
        if trust is None and o.refine_gain_rtol > 0:
            r, v, why = self._exact_unless_moved(objective, result, transient, multiplier)
            if r is not None:
                return r, v, why
            notes.append(f"exact orbit not reported ({why})")
        regions = o.refine_trust if trust is None else trust
        r, v, more = self._refine_in(objective, result, regions, transient, reversal=False)
        notes += more
        if r is None and self.bounded(result):
            # the plain shooting NLP has no amplitude bound: its optimum breaks an active one and
            # its exact orbit at fixed stiffnesses misses a bound by the discretization error
            r, v, more = self._refine_in(objective, result, tuple(d for d in o.refine_trust if d > 0), None,
                                         reversal=True)
            notes += more
        return r, v, "; ".join(notes)

    def _exact_unless_moved(self, objective: str, result: PeriodicResult, transient, multiplier=None):
        """The exact orbit at the collocation stiffnesses with its Verification, when it passes the
        checks of a reported orbit and the re-solve is not needed (:func:`resolve_needed`); else
        ``(None, None, why)``. Nothing is integrated when the decision cannot be a skip."""
        o, t = self.options, self.template
        lift_active = objective == "max_PL" and result.L - t.min_lift <= o.lift_active_tol
        if not lift_active:
            multiplier = math.nan
        elif multiplier is None:
            multiplier = self.lift_multiplier(objective, result)
        # first on the collocation optimum's own numbers (L on its bound): nothing is integrated
        # where the objective, the lift constraint or the multiplier already rule a skip out
        why = resolve_needed(objective=objective, lift_active=lift_active, L=result.L, PL=result.PL,
                             min_lift=t.min_lift, multiplier=multiplier, rtol=o.refine_gain_rtol)
        if why:
            return None, None, why
        r, why = self.exact_orbit(objective, result, transient)
        if r is None:
            return None, None, why
        if not r.success:
            return None, None, f"exact orbit {r.status}"
        where = "at the collocation stiffnesses"
        if lift_active and r.L < t.min_lift - LIFT_SLACK:
            # the discretization left the exact orbit's L just below the bound: the collocation
            # NLP once more with the bound raised by that deficit puts it above
            r, multiplier, where = self._lift_raised(objective, result, r)
            if r is None:
                return None, None, where
            transient = None
        fault, _ = self.orbit_fault(r, lift=False, amplitude_slack=AMPLITUDE_SLACK)  # L: checked above
        if fault:
            return None, None, fault
        why = resolve_needed(objective=objective, lift_active=lift_active, L=r.L, PL=r.PL, min_lift=t.min_lift,
                             multiplier=multiplier, rtol=o.refine_gain_rtol)
        if why:
            return None, None, why
        v = self.judge(r.L, r.PL, r.periodicity_residual, r.floquet,
                       transient if _ran_at(transient, r.params) else self.run_transient(r.params))
        if not v.accepted:
            return None, None, v.verdict
        gain = refine_gain(multiplier, r.L, t.min_lift)
        r.message = (f"exact orbit {where}, Newton from {r.guess}; trust-region "
                     f"re-solve skipped: first-order PL gain {gain / r.PL:.2g} of PL < {o.refine_gain_rtol:g}")
        return r, v, ""

    def _lift_raised(self, objective: str, result: PeriodicResult, exact: PeriodicResult):
        """The exact orbit at the stiffnesses of the collocation NLP re-solved from ``result`` with its
        lift bound raised by ``exact``'s deficit (x (1 + :data:`LIFT_RAISE_MARGIN`)).

        The discretization error of L changes little over so small a move of the stiffnesses, so
        the new exact orbit's L lands just above min_lift, and its PL within the first-order
        estimate of the optimum's (:func:`refine_gain`, checked by the caller as for any exact orbit).

        Returns ``(orbit or None, multiplier, where)``: the exact orbit, the re-solve's multiplier
        of the lift bound, and where it is, for the reported orbit's message (or why not, with None).
        """
        t = self.template
        deficit = t.min_lift - exact.L
        raised_to = t.min_lift + deficit * (1.0 + LIFT_RAISE_MARGIN)
        nlp = self.solvers.nlp(objective, self.bounded(result))
        short = f"the exact orbit's L = {exact.L:.8g} < {t.min_lift:g}"
        try:
            c = nlp.solve(**result.params, guess=result, check=False, min_L=raised_to)
        except (RuntimeError, ValueError) as err:
            return None, math.nan, f"{short}; collocation with the bound raised failed: {err}"
        if not c.success:
            return None, math.nan, f"{short}; collocation with the bound raised to {raised_to:.8g}: {c.status}"
        r, why = self.exact_orbit(objective, c)
        if r is None or not r.success:
            why = why if r is None else f"exact orbit {r.status}"
            return None, math.nan, f"{short}; with the bound raised: {why}"
        if r.L < t.min_lift - LIFT_SLACK:
            return None, math.nan, f"{short}, and {r.L:.8g} with the collocation bound raised to {raised_to:.8g}"
        return r, self.lift_multiplier(objective, c), (f"at the stiffnesses of the collocation optimum with L >= "
                                                       f"{raised_to:.8g} (at the first one's, L = {exact.L:.8g})")

    def lift_multiplier(self, objective: str, result: PeriodicResult) -> float:
        """The multiplier of L >= min_lift at a collocation optimum of this optimizer's NLP (CasADi's
        sign, PL per unit of L: <= 0 where the bound binds max PL); nan when ``result`` holds none.

        Read on the NLP that produced ``result`` (:meth:`bounded` says which), built on first use."""
        # the NLP that produced it (with or without the amplitude constraints): the other one's
        # multipliers do not fit the result, which then read as no estimate (the re-solve ran)
        solver = self.solvers.nlp(objective, self.bounded(result))
        try:
            lam = solver.constraint_multipliers(result, "min_L")
        except KeyError:  # an NLP without the lift bound
            return math.nan
        return float(lam[0]) if lam.size else math.nan

    def exact_orbit(self, objective: str, result: PeriodicResult, transient=None):
        """The periodic orbit at ``result``'s coefficients by Newton's method on the CVODES wingbeat map.

        Starts from the last state of ``transient`` (a transient from rest at the same
        coefficients that ends on a whole wingbeat: on a stable orbit its last state is the
        orbit's x(0) to the transient's accuracy) or else from ``result.x[:, 0]``, and steps
        ``x <- x - (M - I)^-1 (x(1) - x)`` with the monodromy ``M`` until the residual is
        below :data:`NEWTON_TARGET` x ``refine_tol`` (at most :data:`NEWTON_MAX_STEPS`). The
        collocation NLP's CVODES checker (``check_rtol``) integrates; the orbit's numbers
        are those of :class:`ocp.periodic.problem.PeriodicSolver` (L, PL from the cycle means
        of the quadratures), its trajectory the CVODES one on the NLP's uniform grid from
        t = 0, its Floquet multipliers those of the final state.

        Returns ``(PeriodicResult or None, why)``: None when CVODES failed or ``M - I`` is
        singular; a result whose motion left the model's range or has a number that is not
        finite has ``success`` False and says so in its status.
        """
        solver = self.solvers.solver(objective)
        one = solver.checker
        pv = np.array([result.params[n] for n in PARAM_NAMES])
        x, origin = np.asarray(result.x[:, 0], float), "the collocation orbit"
        if _ran_at(transient, result.params) and transient.success and transient.x.shape[1] \
                and abs(transient.t[-1] - round(transient.t[-1])) < 1e-9 and np.all(np.isfinite(transient.x[:, -1])):
            x, origin = np.asarray(transient.x[:, -1], float), "the transient from rest"
        target = NEWTON_TARGET * self.options.verification.refine_tol
        try:
            with reraise_interrupt():  # Ctrl-C in CVODES: not a failed orbit
                steps = 0
                while True:
                    chk = one.check(x, pv, 0.0)
                    if chk.status != "ok":
                        return None, f"exact orbit: CVODES {chk.status}"
                    if chk.residual <= target or steps == NEWTON_MAX_STEPS:
                        break
                    M = one.monodromy(x, pv, 0.0)
                    x = x - np.linalg.solve(M - np.eye(x.size), chk.x[:, -1] - x)
                    steps += 1
                fl = FloquetResult.from_monodromy(one.monodromy(x, pv, 0.0))
        except RuntimeError as err:
            last = str(err).strip().splitlines()
            return None, f"exact orbit: CVODES failed: {last[-1] if last else 'error'}"
        except np.linalg.LinAlgError:
            return None, "exact orbit: M - I is singular (a Floquet multiplier at 1)"
        problem = solver.problem
        q = np.asarray(chk.means, float)
        res = PeriodicResult(status="ok", iterations=steps, params=dict(result.params), guess=origin,
                             mean_lift=float(q[0]), mean_power=float(q[1]), mean_aero_power=float(q[2]),
                             t=chk.t - chk.t[0], x=chk.x, periodicity_residual=chk.residual, trajectory_error=0.0,
                             t0=0.0, x_check=chk.x, floquet=fl, solver_status=NEWTON,
                             transcription=dict(method="single_shooting", n_intervals=1,
                                                rtol=problem.options.check_rtol, solver=NEWTON))
        res.L = problem.lift_wings * res.mean_lift / problem.lift_scale
        res.PL = res.mean_lift / res.mean_power if res.mean_power != 0 else math.nan
        for a, i in (("phi", 0), ("theta", 1), ("psi", 2)):
            lo, hi = float(res.x[i].min()), float(res.x[i].max())
            res.extremes[a], res.amplitudes[a] = (lo, hi), 0.5 * (hi - lo)
        left = outside_range(res.t, res.x)
        res.in_range = not left
        numbers = {n: getattr(res, n) for n in ("L", "PL", "mean_lift", "mean_power", "mean_aero_power",
                                                "periodicity_residual")}
        outcome = motion_outcome(left, numbers, undefined_pl_reason(res.PL, res.mean_power, res.params.get("C_in")))
        res.status, res.success = str(outcome), outcome.ok
        return res, ""

    def polish(self, objective: str, result: PeriodicResult):
        """The best wingbeat reached from rest near a rejected candidate (:mod:`ocp.optimize.polish`).

        :func:`ocp.optimize.polish.local_search` from ``result.params`` over the free stiffnesses
        (their Table III box), PL, L and the half peak-to-peak amplitudes those of the check
        transient from rest by the compiled RK4 at ``StiffnessOptions.polish_rk4_refinement`` x the
        screening steps; then, at the best point, the CVODES transient from rest and the exact
        orbit from its last state (:meth:`exact_orbit`). Where that orbit does not count, the next
        best feasible point of the search at least :data:`POLISH_SPACING` x ``polish_step`` away
        from those tried is, up to :data:`POLISH_TRIES` points; where one fell below min_lift on the
        CVODES orbit (RK4's lift error), the search runs once more from it with the bound raised by
        that shortfall; where one was unstable on the CVODES orbit and none counts, the segment from
        the candidate's stiffnesses to it is bisected (:meth:`_bisected`). The point counts as every
        reported orbit does: residual <= ``refine_tol``, L >= min_lift, amplitudes within bound
        on the CVODES orbit, stable with the margin, the CVODES transient from rest on it.

        Returns ``(PeriodicResult or None, Verification or None, why)`` as :meth:`refine`: an orbit
        only when it counts (its ``message`` says how it was found), else ``why``. A max-PL search
        only.
        """
        from ocp.optimize.polish import local_search  # scipy's optimizer: loaded when a polish runs

        o, t = self.options, self.template
        if objective != "max_PL":
            raise ValueError(f"Checks.polish: a max_PL search only, got {objective!r}")
        sim = self._rk4_simulator(self._rk4_steps() * o.polish_rk4_refinement)
        if sim is None:
            return None, None, "polish: no compiled RK4 transient here"
        free = list(t.free)
        base = {n: float(result.params[n]) for n in PARAM_NAMES}
        lo, hi = np.log([t.bounds[n][0] for n in free]), np.log([t.bounds[n][1] for n in free])
        amplitude = {"phi": "stroke_amp", "theta": "deviation_amp", "psi": "rotation_amp"}
        bounds = self.solvers.amplitude_bounds

        def params_at(u) -> dict:
            return {**base, **{n: float(math.exp(v)) for n, v in zip(free, u)}}

        def evaluate(u):
            r = sim.run(**params_at(u))
            if not r.success:
                return math.nan, math.nan, {}
            return r.PL, r.L, {a: getattr(r, amplitude[a]) for a in bounds}

        u_seed = np.clip(np.log([base[n] for n in free]), lo, hi)
        u0, bound, notes, n_runs, unstable = u_seed, t.min_lift, [], 0, None
        found_at = None
        for round_ in range(2):
            found = local_search(evaluate, u0, lo, hi, bound, bounds, step=o.polish_step,
                                 max_evaluations=o.polish_max_evaluations)
            n_runs += found.n_evaluations
            if not found.feasible:
                notes.append(f"no transient from rest with L >= {bound:.8g} within the amplitude bounds among "
                             f"{found.n_evaluations} ({found.message})")
                break
            # the best point may fail on the exact orbit (a multiplier past the margin, Newton
            # stalled near a kink of the wingbeat map): the next best, set apart, is tried
            tried, short = [], None
            for e in found.feasible:
                if len(tried) == POLISH_TRIES:
                    break
                if any(np.max(np.abs(np.subtract(e.u, f.u))) < POLISH_SPACING * o.polish_step for f in tried):
                    continue
                tried.append(e)
                r, v, why, kind = self._polished_orbit(params_at(e.u))
                if v is not None and v.accepted:
                    found_at = (r, v, "")
                    break
                notes.append(why)
                if kind == "short" and short is None:
                    short = (t.min_lift - r.L, e)
                if kind == "unstable" and unstable is None:
                    unstable = e
            if found_at is not None or short is None or round_:
                break
            # RK4's lift error put the best point below the bound on the CVODES orbit: once more
            # from there with the bound raised by that shortfall
            bound += short[0] + LIFT_SLACK
            u0 = np.asarray(short[1].u)
            notes.append(f"searched again with the bound raised to {bound:.8g}")
        if found_at is None and unstable is not None:
            # RK4's wingbeat map can be more stable than CVODES's near a kink of the loads: between
            # the candidate's stiffnesses (the wing settles there, below the lift bound) and the
            # point CVODES finds unstable, bisect for the last point that counts
            r, v = self._bisected(u_seed, np.asarray(unstable.u), params_at)
            if v is not None:
                found_at = (r, v, f"bisected {POLISH_BISECTIONS} times toward the candidate")
            else:
                notes.append(f"no point that counts in {POLISH_BISECTIONS} bisections toward the candidate")
        if found_at is None:
            return None, None, "polish: " + "; ".join(notes)
        r, v, how = found_at
        where = ", ".join(f"{n} {base[n]:.6g}" for n in free)
        r.message = (f"polished from rest: COBYLA over {', '.join(free)} from the candidate's {where} on the RK4 "
                     f"transient from rest ({n_runs} transients), then the exact orbit"
                     + (f", {how}" if how else "") + (f" (before: {'; '.join(notes)})" if notes else ""))
        return r, v, ""

    def _bisected(self, u_in, u_out, params_at):
        """The point that counts nearest ``u_out`` on the segment to it from ``u_in``, by
        :data:`POLISH_BISECTIONS` bisections: a point that counts, or whose CVODES orbit falls
        short of min_lift, moves the inner end outward; any other outcome the outer end inward.
        Returns ``(PeriodicResult, Verification)``, or ``(None, None)`` when no point counted."""
        lo, hi, found = 0.0, 1.0, (None, None)
        for _ in range(POLISH_BISECTIONS):
            s = 0.5 * (lo + hi)
            r, v, _, kind = self._polished_orbit(params_at((1.0 - s) * u_in + s * u_out))
            if v is not None and v.accepted:
                found, lo = (r, v), s
            elif kind == "short":
                lo = s
            else:
                hi = s
        return found

    def _polished_orbit(self, params: dict):
        """The exact orbit at a polish's point from its CVODES transient from rest, and its verdict.

        Returns ``(PeriodicResult or None, Verification or None, why, kind)``: ``why`` "" and
        ``kind`` "counts" when the orbit counts; else ``kind`` "short" (its L below min_lift),
        "unstable" (a multiplier past the margin) or "failed" (anything else), ``why`` saying it.
        """
        o = self.options.verification
        tr = self.run_transient(params)
        if not tr.success:
            return None, None, f"CVODES transient from rest {tr.status}", "failed"
        seed = PeriodicResult(status="ok", params=params, t=tr.t[-1:], x=tr.x[:, -1:])
        r, why = self.exact_orbit("max_PL", seed, tr)
        if r is None:
            return None, None, why, "failed"
        if not r.success:
            return r, None, f"exact orbit {r.status}", "failed"
        fault, kind = self.orbit_fault(r, lift=True)
        if fault:
            return r, None, fault, "short" if kind == "short" else "failed"
        v = self.judge(r.L, r.PL, r.periodicity_residual, r.floquet, tr)
        if v.accepted:
            return r, v, "", "counts"
        unstable = r.floquet is not None and r.floquet.max_modulus > 1.0 - o.stability_margin
        return r, v, v.verdict, "unstable" if unstable else "failed"

    def orbit_fault(self, r: PeriodicResult, lift: bool, amplitude_slack: float = 0.0) -> tuple[str, str]:
        """Why the exact orbit ``r`` (shooting or CVODES Newton, ``r.success``) cannot be reported, by the
        checks every reported orbit must pass besides :meth:`judge`'s: ``("", "")`` when it passes;
        else ``(why, kind)``, kind "residual" (periodicity residual above ``refine_tol``), "short"
        (L below min_lift, when ``lift``) or "amplitude" (an amplitude above its bound x
        (1 + ``amplitude_slack``)), checked in that order."""
        tol = self.options.verification.refine_tol
        if not r.periodicity_residual <= tol:
            return f"residual {r.periodicity_residual:.2g} > {tol:g}", "residual"
        if lift and r.L < self.template.min_lift - LIFT_SLACK:
            return f"L = {r.L:.8g} < {self.template.min_lift:g} on the exact orbit", "short"
        over = [a for a, b in self.solvers.amplitude_bounds.items()
                if r.amplitudes.get(a, 0.0) > b * (1 + amplitude_slack)]
        if over:
            return f"breaks the amplitude bound of {', '.join(over)}", "amplitude"
        return "", ""

    def bounded(self, result: PeriodicResult) -> bool:
        """Whether ``result`` came from a collocation NLP with the amplitude constraints enforced
        (its half peak-to-peak max/min variables are in its decision vector)."""
        return any(f"max_{a}" in result.variables for a in self.solvers.amplitude_bounds)

    def reversal_refiner(self, objective: str) -> PeriodicSolver:
        """The shooting NLP of ``objective`` with nodes on the two stroke reversals and the stroke's
        amplitude bound on them, built on first use.

        ``MultipleShooting(events=("reversal", "reversal"))``: the nodes are where dphi = 0, so
        phi's half peak-to-peak is exactly ``|phi(X1) - phi(X0)| / 2`` and its bound a smooth
        constraint. Only phi is bounded in the NLP (the nodes are not the extremes of theta and
        psi); every angle's bound is checked on the trajectory afterwards, as in :meth:`refine`.
        """
        key = ("reversal", objective)
        if key not in self._refiners:
            amp = dict(amplitude_bounds={"phi": self.solvers.amplitude_bounds["phi"]},
                       amplitude_mode="half_peak_to_peak")
            self._refiners[key] = PeriodicProblem(
                self.model, objective=objective, **amp, **self._refiner_common(objective)
            ).transcribe(MultipleShooting(n_intervals=2, events=("reversal", "reversal")))
        return self._refiners[key]

    def _refine_in(self, objective: str, result: PeriodicResult, regions, transient, reversal: bool):
        """The trust-region loop of :meth:`refine` with the plain or the reversal-node shooting NLP.

        Returns ``(PeriodicResult or None, Verification or None, notes)``.
        """
        notes = []
        prefix = "reversal-node shooting, " if reversal else ""
        for delta in regions:
            tag = "fixed stiffnesses" if delta == 0 else ("full bounds" if math.isinf(delta) else f"+-{100 * delta:g} %")
            tag = prefix + tag
            bounds = None
            if math.isfinite(delta):
                bounds = {n: (result.params[n] * (1 - delta), result.params[n] * (1 + delta)) for n in self.template.free}
            try:
                # fixed stiffnesses: the orbit alone (a lift bound the exact orbit misses by the
                # discretization error would make that NLP infeasible; L is checked below)
                if reversal:
                    nlp = self.reversal_refiner(objective)
                else:
                    nlp = self.refiner("feasibility") if delta == 0 else self.refiner(objective)
                r = nlp.solve(**result.params, guess=(result.t, result.x), check=True,
                              bounds=None if delta == 0 else bounds)
            except (RuntimeError, ValueError) as err:
                notes.append(f"{tag}: shooting failed: {err}")
                continue
            if not r.success:
                notes.append(f"{tag}: shooting {r.status}")
                continue
            fault, _ = self.orbit_fault(r, lift=objective == "max_PL",
                                        amplitude_slack=AMPLITUDE_SLACK if delta == 0 else 0.0)
            if fault:
                notes.append(f"{tag}: {fault}")
                continue
            v = self.judge(r.L, r.PL, r.periodicity_residual, r.floquet,
                           transient if _ran_at(transient, r.params) else self.run_transient(r.params))
            if v.accepted:
                edge = [n for n in self.template.free if bounds and 0 < delta
                        and min(abs(r.params[n] - b) for b in bounds[n]) <= 1e-6 * abs(r.params[n])
                        and min(abs(r.params[n] - b) for b in self.template.bounds[n]) > 1e-6 * abs(r.params[n])]
                r.message = f"trust region {tag}" + (f", {', '.join(edge)} on its edge" if edge else "")
                return r, v, notes
            notes.append(f"{tag}: {v.verdict}")
        return None, None, notes
