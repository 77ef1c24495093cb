"""What each process that runs starts holds: the NLPs of one optimizer, how one start is run
(:class:`Attempt`), and the checks of its candidates (:class:`ocp.optimize.checks.Checks`).

The stiffness optimizer (:mod:`ocp.optimize.stiffness`) holds one :class:`StartSolvers` and, with
``StiffnessOptions.workers > 1``, so does each spawned worker (:func:`solvers_from_spec`: the
model travels as its ``dynamics.ModelSpec`` and is rebuilt there).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from dynamics import Model, ModelSpec
from ocp.fourier import ANGLE_ROWS
from ocp.optimize.checks import Checks, amplitude_active
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.problem import StiffnessProblem
from ocp.periodic.problem import ObjectiveView, PeriodicProblem, PeriodicResult, PeriodicSolver, SolverOptions
from ocp.simulate.shooting import Simulator
from ocp.verification import Verification

if TYPE_CHECKING:  # starts.py imports OBJECTIVES from here
    from ocp.optimize.starts import Start

OBJECTIVES = ("max_L", "max_PL")
"""The optimizer's two objectives (phase 1 and phase 2), held by one NLP per amplitude mode."""


# eq=False: the result holds arrays, which have no truthful value equality (an Attempt equals
# only itself, and hashes by identity, as a Start)
@dataclass(frozen=True, eq=False)
class Attempt:
    """One start of one NLP: where it came from and what Ipopt returned.

    A record that does not change once made: a verification makes a new Attempt
    (``dataclasses.replace``), so whoever holds one (a phase, a result's ``extra["attempts"]``,
    the backward pass of ``optimize_category``) keeps the verdict it saw.

    ``amplitude_constraints``: "inactive" (the optimum of the NLP without them satisfies
    them) or "enforced" (solved with them; why, in parentheses, when the other NLP was tried first).
    ``discarded``: the results of the NLP solves of this start that were not kept (the relaxed
    NLP's, and a warm constrained solve that failed), for the record of where the time went.
    ``screened``: ``verification`` judged a transient from rest by the compiled RK4
    (``StiffnessOptions.candidate_transient``): an acceptance that still needs the CVODES
    transient before this orbit is reported (:meth:`StartSolvers.confirm`).
    ``polish``: what :meth:`StartSolvers.polish` gave beside this rejected candidate,
    ``(orbit or None, verification or None, why)`` (None: not polished), kept so that a pass that
    meets the candidate again (the backward pass of ``optimize_category``) does not polish it again.
    """

    start: str
    objective: str
    result: PeriodicResult
    amplitude_constraints: str = "enforced"
    verification: "Verification | None" = None
    discarded: tuple = ()
    screened: bool = False
    polish: tuple | None = None

    @property
    def success(self) -> bool:
        return self.result.success

    @property
    def verdict(self) -> str:
        """"accepted", "rejected: why", or "" when it was not verified."""
        return "" if self.verification is None else self.verification.verdict


class StartSolvers:
    """The NLPs and the check transient of an optimizer: what this process and each worker hold.

    One NLP without the amplitude constraints (angles boxed) and one with them, each holding
    both objectives ("max_L", "max_PL") and built on first use (see
    ``StiffnessOptions.amplitude_constraints``).

    Parameters
    ----------
    model : dynamics.Model
    options : StiffnessOptions
    template : StiffnessProblem
        Category, bounds and min_lift (fixed when the NLPs are built).
    """

    def __init__(self, model: Model, options: StiffnessOptions, template: StiffnessProblem):
        o = options
        if o.analysis.amplitude_definition != "half_peak_to_peak":
            raise ValueError("the collocation optimizer bounds half peak-to-peak amplitudes only; use "
                             "Analysis(amplitude_definition='half_peak_to_peak') or the ga-nm method")
        self.model, self.options, self.template = model, options, template
        self.amplitude_bounds = {a: o.amplitude_bound for a in ANGLE_ROWS}
        self.box = {a: 2.0 * b for a, b in self.amplitude_bounds.items()}
        free = template.free
        sopt = SolverOptions(tol=o.tol, max_iter=o.max_iter, guess_wingbeats=o.scan_wingbeats,
                             ipopt={"mu_init": o.mu_init, **o.ipopt}, cache_dir=o.nlp_cache, jit=o.jit)
        self.common = dict(free=free, bounds={n: template.bounds[n] for n in free}, options=sopt,
                            analysis=o.analysis)
        self._nlps: dict = {}
        self.nlp("max_L", o.amplitude_constraints == "always")
        self.transient = Simulator(model, o.verification.transient)
        self.checks = Checks(self)

    def nlp(self, objective: str, amplitude_bounds: bool) -> ObjectiveView:
        """The ``objective`` NLP with or without the amplitude constraints.

        Both objectives share one NLP per amplitude mode (``PeriodicProblem(objective=("max_L",
        "max_PL"))``, min_L binding max_PL only), built on first use: one build and one cached
        solver instead of two.
        """
        if objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        key = bool(amplitude_bounds)
        if key not in self._nlps:
            if amplitude_bounds:
                amp = dict(amplitude_bounds=self.amplitude_bounds, amplitude_mode="half_peak_to_peak")
            else:  # only a box |angle| <= 2 x bound on the states (simple bounds: cheap for Ipopt)
                amp = dict(amplitude_bounds=self.box, amplitude_mode="pointwise")
            common = dict(self.common)
            if not amplitude_bounds:  # a shortcut: when it does not converge soon the constrained NLP is solved
                common["options"] = replace(common["options"],
                                            max_iter=min(self.options.relaxed_max_iter, self.options.max_iter))
            self._nlps[key] = PeriodicProblem(self.model, objective=OBJECTIVES, min_L=float(self.template.min_lift),
                                              **amp, **common).transcribe(self.options.collocation)
        return self._nlps[key].view(objective)

    def solver(self, objective: str) -> ObjectiveView:
        """An NLP of ``objective`` that is already built (for the checks: both share one transcription)."""
        return self.nlp(objective, False not in self._nlps)

    def within_bounds(self, solver: ObjectiveView | PeriodicSolver, res: PeriodicResult) -> bool:
        """Whether every angle's half peak-to-peak over the collocation points is within its bound,
        and the box of the NLP without them is inactive (so its optimum is one of the constrained NLP)."""
        ext = solver.point_extremes(res)
        return all(0.5 * (ext[a][1] - ext[a][0]) <= b for a, b in self.amplitude_bounds.items()) and \
            all(max(-ext[a][0], ext[a][1]) < (1.0 - 1e-6) * b for a, b in self.box.items())

    def active_amplitudes(self, objective: str, result: PeriodicResult) -> frozenset:
        """The angles whose amplitude bound is active on ``result``'s orbit (:func:`amplitude_active`),
        over the collocation points of the NLP that produced it: the one with the amplitude
        constraints when their variables are in its decision vector, else the relaxed one."""
        nlp = self.nlp(objective, self.checks.bounded(result))
        return frozenset(amplitude_active(nlp.point_extremes(result), self.amplitude_bounds))

    def attempt(self, start: "Start") -> Attempt:
        """One Ipopt start: the ``start.objective`` NLP from ``start.params`` and ``start.guess``
        (:class:`ocp.optimize.starts.Start`), recorded as ``start.name``; a failure is an
        Attempt, never raised.

        With ``amplitude_constraints="when_active"`` the NLP without the amplitude constraints
        (angles boxed by 2 x bound) is solved first; its optimum is kept when it satisfies them at
        every collocation point with the box inactive (it is then a KKT point of the constrained
        NLP too, the constraints inactive with zero multipliers); otherwise, or if it failed,
        the constrained NLP is solved from the same guess.
        """
        objective, params, guess, name = start.objective, start.params, start.guess, start.name
        tried, discarded = "", []
        if self.options.amplitude_constraints == "when_active":
            relaxed = self.nlp(objective, False)
            res = self._solve(relaxed, params, guess)
            if res.success and self.within_bounds(relaxed, res):
                return Attempt(name, objective, res, "inactive")
            discarded.append(res)
            if res.success:
                # the relaxed optimum is a periodic orbit beyond the bound: a consistent start
                # for the constrained NLP (the bound then active), tried before the raw guess,
                # whose amplitudes may break the bound badly (paper-implied R3: 113 deg stroke)
                warm = self._solve(self.nlp(objective, True), res.params, res)
                if warm.success:
                    return Attempt(name, objective, warm, "enforced (violated; from the relaxed optimum)",
                                   discarded=tuple(discarded))
                discarded.append(warm)
            tried = "violated" if res.success else f"relaxed NLP {res.status}"
        res = self._solve(self.nlp(objective, True), params, guess)
        return Attempt(name, objective, res, "enforced" + (f" ({tried})" if tried else ""),
                       discarded=tuple(discarded))

    @staticmethod
    def _solve(solver: ObjectiveView | PeriodicSolver, params: dict, guess) -> PeriodicResult:
        try:
            return solver.solve(**params, guess=guess, check=False)
        except (RuntimeError, ValueError) as err:
            return PeriodicResult(status=f"failed: {err}", params=params)

    # attempt, verify and refine are what the optimizer's SideBySide calls run, in a worker or
    # here: (StartSolvers.verify, args) calls, the unbound method pickled by its qualified name
    def verify(self, objective: str, result: PeriodicResult) -> Verification:
        """:meth:`ocp.optimize.checks.Checks.verify`."""
        return self.checks.verify(objective, result)

    def screen(self, objective: str, result: PeriodicResult) -> tuple[Verification, bool]:
        """:meth:`ocp.optimize.checks.Checks.screen`."""
        return self.checks.screen(objective, result)

    def confirm(self, result: PeriodicResult, screened: Verification) -> Verification:
        """:meth:`ocp.optimize.checks.Checks.confirm`."""
        return self.checks.confirm(result, screened)

    def refine(self, objective: str, result: PeriodicResult, trust=None, transient=None, multiplier=None):
        """:meth:`ocp.optimize.checks.Checks.refine`."""
        return self.checks.refine(objective, result, trust, transient, multiplier)

    def polish(self, objective: str, result: PeriodicResult):
        """:meth:`ocp.optimize.checks.Checks.polish`."""
        return self.checks.polish(objective, result)

    def run_transient(self, params: dict):
        """:meth:`ocp.optimize.checks.Checks.run_transient`."""
        return self.checks.run_transient(params)


def solvers_from_spec(spec: ModelSpec, options: StiffnessOptions, template: StiffnessProblem) -> StartSolvers:
    """A worker's :class:`StartSolvers`, its model rebuilt from ``spec`` (deterministic: the caller's model)."""
    return StartSolvers(spec.build(), options, template)
