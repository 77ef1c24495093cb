"""The tests a candidate optimum must pass, and its re-solve by shooting (accuracy).

A collocation optimum counts only when its CVODES orbit is periodic, its Floquet multipliers are
within the stability margin and the transient from rest reaches it (:func:`ocp.verification.judge`),
and it is reported after a CVODES shooting re-solve in trust regions around it
(:meth:`Checks.refine`). Every process that runs starts holds one (``StartSolvers.checks``).
"""
from __future__ import annotations

import math

import numpy as np

from dynamics.equations import PARAM_NAMES
from ocp.interrupt import reraise_interrupt
from ocp.periodic.multiple_shooting import MultipleShooting
from ocp.periodic.problem import PeriodicProblem, PeriodicResult, PeriodicSolver, SolverOptions
from ocp.verification import Verification, judge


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
        """:func:`judge` with this optimizer's ``stability_margin`` and ``transient_rtol``."""
        return judge(L, PL, residual, floquet, transient, self.options.stability_margin, self.options.transient_rtol)

    def verify(self, objective: str, result: PeriodicResult) -> Verification:
        """CVODES periodicity check, Floquet multipliers and the transient from rest of a collocation orbit."""
        solver = self.solvers.solver(objective)
        pv = np.array([result.params[n] for n in PARAM_NAMES])
        x_start = solver.start_state(result)
        chk = solver.checker.check(x_start, pv, result.t0)
        if chk.status != "ok":
            return Verification(False, f"rejected: CVODES check {chk.status}", chk.residual)
        fl, why = self.floquet(objective, x_start, pv, result.t0)
        if fl is None:
            return Verification(False, f"rejected: Floquet failed: {why}", chk.residual)
        return self.judge(result.L, result.PL, chk.residual, fl, self.run_transient(result.params))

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

    def refine(self, objective: str, result: PeriodicResult, trust=None, transient=None):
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

        Returns ``(PeriodicResult or None, Verification or None, why)``, ``why`` listing every
        trust region's outcome.
        """
        o = self.options
        regions = o.refine_trust if trust is None else trust
        r, v, notes = self._refine_in(objective, result, regions, transient, reversal=False)
        if r is None and self.bounded(result):
            # the plain shooting NLP has no amplitude bound: its optimum breaks an active one and
            # its exact orbit at fixed stiffnesses misses a bound by the discretization error
            r, v, more = self._refine_in(objective, result, tuple(d for d in o.refine_trust if d > 0), None,
                                         reversal=True)
            notes += more
        return r, v, "; ".join(notes)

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
        o = self.options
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
            if objective == "max_PL" and r.L < self.template.min_lift - 1e-6:
                notes.append(f"{tag}: L = {r.L:.6g} < {self.template.min_lift:g}")
                continue
            # at fixed stiffnesses the bound held at the collocation points; the exact orbit may
            # pass it by the discretization error, which is not a change of the optimum
            slack = 1e-3 if delta == 0 else 0.0
            over = [a for a, b in self.solvers.amplitude_bounds.items() if r.amplitudes.get(a, 0.0) > b * (1 + slack)]
            if over:
                notes.append(f"{tag}: breaks the amplitude bound of {', '.join(over)}")
                continue
            if not r.periodicity_residual <= o.refine_tol:
                notes.append(f"{tag}: residual {r.periodicity_residual:.2g} > {o.refine_tol:g}")
                continue
            same = delta == 0 and transient is not None  # the same coefficients: the same transient
            v = self.judge(r.L, r.PL, r.periodicity_residual, r.floquet,
                           transient if same else self.run_transient(r.params))
            if v.accepted:
                edge = [n for n in self.template.free if bounds and 0 < delta
                        and min(abs(r.params[n] - b) for b in bounds[n]) <= 1e-6 * abs(r.params[n])
                        and min(abs(r.params[n] - b) for b in self.template.bounds[n]) > 1e-6 * abs(r.params[n])]
                r.message = f"trust region {tag}" + (f", {', '.join(edge)} on its edge" if edge else "")
                return r, v, notes
            notes.append(f"{tag}: {v.verdict}")
        return None, None, notes
