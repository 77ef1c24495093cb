"""CMA-ES on the compiled RK4 transient: the black-box yardstick a user with the map's
simulator would reach for, on the same :class:`~ocp.optimize.problem.StiffnessProblem`.

:func:`optimize_cmaes` maximizes PL over the free stiffnesses with the covariance matrix
adaptation evolution strategy of the ``cma`` package (optional extra ``cmaes``) and returns the
same :class:`~ocp.optimize.problem.OptimumResult` as the collocation optimizer and the GA +
Nelder-Mead baseline, with ``method="cma-es"``.

What is shared with the GA + Nelder-Mead baseline (imported from :mod:`ocp.optimize.baseline`)
    The unit coordinates (:class:`~ocp.optimize.baseline.UnitBox`, by name), the reduction of an
    evaluation to its constraints and total violation ``V``
    (:func:`~ocp.optimize.baseline.evaluate_constraints`), the feasibility rule that picks the
    reported point (:meth:`~ocp.optimize.baseline.Evaluation.better_than`, over *every*
    evaluation), the best-so-far ``history`` and its bookkeeping, the status text and the
    verification of the reported point (:func:`~ocp.optimize.baseline.check_orbit`: periodic
    orbit by CVODES single shooting from the CVODES transient's last wingbeat, Floquet
    multipliers, transient from rest within ``transient_rtol``).

Objective of one evaluation
    The penalized ``J(u) = -PL + penalty * V`` of Nelder-Mead in the baseline (``-PL`` dropped
    for a failed evaluation, whose ``V`` is ``FAILED_VIOLATION``), PL and the constraints measured
    on a transient from rest integrated by :class:`ocp.simulate.rk4.SweepSimulator` (fixed-step
    RK4, compiled C, built once with the coefficients as parameters, measured in batches).
    CMA-ES ranks candidates only, so the penalty's weight
    decides the order of feasible and infeasible points, never the reported point (that is the
    feasibility rule's).

Why 2 RK4 steps per output sample by default (``SweepOptions(steps_per_sample=2)``)
    The studies' category A holds k_d at 5e4, a stiff deviation spring. With one step per sample
    (RK4 step 0.01 wingbeat) the explicit scheme leaves its stability region on part of that
    box, the region of category A's optimum among it; with two steps it fails at few points
    (the counts and the agreement with CVODES: docs/performance.md). A transient RK4 still fails
    is rerun by CVODES (``cvodes_fallback``), as the collocation optimizer's coarse scan does.

Bounds and budget
    cma's ``bounds=[0, 1]`` (its boundary transformation: every candidate lies in the box).
    The run stops at cma's own termination criteria, at ``max_evaluations`` evaluations or
    after ``max_wall_s`` of wall time, whichever comes first. Candidates are measured in batches
    of at most :data:`BATCH` (one compiled call of ``SweepSimulator.run_many`` where the analysis
    allows it), the budgets checked before each: ``max_evaluations`` is never exceeded, the wall
    time by at most one batch's. A generation cut short is not told to cma; its
    evaluations still count for the reported point. ``restarts > 0``
    restarts a terminated run (IPOP: population doubled each time, from a uniform random point
    of the box drawn by the run's generator) while budget is left.

Randomness
    Every normal sample comes from a local ``numpy.random.Generator`` seeded by
    ``CMAESOptions.seed`` (cma's ``randn`` option); numpy's global random state is neither
    seeded nor read, and the same seed repeats a run exactly.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from dynamics.equations import PARAM_NAMES

from ocp.interrupt import interruptible
from ocp.optimize.baseline import (Evaluations, GANelderMeadOptions, Measurement, TransientObjective, UnitBox,
                                   evaluation_dict, reported_result, verify_reported)
from ocp.optimize.options import StiffnessOptions, check_first_start
from ocp.optimize.problem import CMAESDetails, OptimumResult, StiffnessProblem
from ocp.simulate.rk4 import SweepOptions
from ocp.verification import VerificationOptions

METHOD = CMAESDetails.METHOD
BATCH = 16
"""Most candidates measured per call between two budget checks."""


def _require_cma():
    """The ``cma`` module, or an ImportError naming the extra to install."""
    try:
        import cma
    except ImportError as err:
        raise ImportError("the CMA-ES method needs cma: pip install 'wingbeat[cmaes]' (or pip install cma); "
                          f"import failed with: {err}") from err
    return cma


@dataclass(frozen=True)
class CMAESOptions:
    """Start, budget and objective of the CMA-ES method.

    Attributes
    ----------
    first_start : dict, optional
        Stiffness name -> value [-] of the first run's mean (only the free ones are read; each
        must be given; finite numbers >= 0, ``ocp.optimize.options.check_first_start``), clipped
        into the bounds. Default None: the geometric middle of the
        bounds (``StiffnessProblem.middle``). The benchmarks start from the paper's R3 (Table II).
    first_start_name : str
        Its name in the result's ``starts`` (default "middle").
    sigma0 : float
        Initial step size, in unit coordinates (fraction of each stiffness's range) [-].
    seed : int
        Seed of the run's random generator; the same seed repeats a run exactly.
    max_evaluations : int
        Largest number of model evaluations (transients), restarts included.
    max_wall_s : float
        Wall-time budget of the search [s] (``math.inf``: none); the verification of the
        reported point comes after it and is not counted in it.
    popsize : int, optional
        Candidates per generation (default cma's ``4 + floor(3 ln n)``: 6 in category A, 7 in B).
    restarts : int
        IPOP restarts after cma's termination while budget is left (0: one run).
    tolx : float
        cma's termination on the step size, in unit coordinates [-].
    tolfun : float
        cma's termination on the spread of the penalized objective [s/m].
    penalty : float
        Weight ``mu`` of the total violation in ``-PL + mu * V`` [s/m] (default the baseline's
        Nelder-Mead weight, ``GANelderMeadOptions.penalty``).
    sweep : SweepOptions
        The transient of one evaluation (default RK4, 2 steps per output sample, compiled C;
        40 wingbeats, the last 10 averaged; see the module docstring). Its ``shooting`` is
        also the CVODES transient of the fallback and (unless ``verification.transient`` is
        given) of the verification.
    cvodes_fallback : bool
        Rerun a transient the RK4 scheme failed by CVODES (``sweep.shooting``'s tolerances).
    orbit_check : bool
        Verify the reported point (:func:`ocp.optimize.baseline.check_orbit`).
    verification : ocp.verification.VerificationOptions
        How it is judged: max |mu| <= 1 - ``stability_margin``, the CVODES transient's L and PL
        within ``transient_rtol`` of the orbit's; the transient is ``sweep.shooting``'s unless
        ``verification.transient`` is given (then measured by ``sweep.shooting.analysis``).
    amplitude_bound : float
        Bound on the amplitudes [rad] (default pi/2, the collocation optimizer's).
    """

    first_start: dict | None = None
    first_start_name: str = "middle"
    sigma0: float = 0.25
    seed: int = 0
    max_evaluations: int = 3000
    max_wall_s: float = 600.0
    popsize: int | None = None
    restarts: int = 0
    tolx: float = 1e-6
    tolfun: float = 1e-9
    penalty: float = GANelderMeadOptions.penalty
    sweep: SweepOptions = field(default_factory=lambda: SweepOptions(steps_per_sample=2))
    cvodes_fallback: bool = True
    orbit_check: bool = True
    verification: VerificationOptions = field(default_factory=VerificationOptions)
    amplitude_bound: float = StiffnessOptions.amplitude_bound

    def __post_init__(self):
        check_first_start(self.first_start, "CMAESOptions")
        if not isinstance(self.verification, VerificationOptions):
            raise ValueError("CMAESOptions.verification must be an ocp.verification.VerificationOptions")
        if not (math.isfinite(self.sigma0) and 0 < self.sigma0 <= 1):
            raise ValueError(f"CMAESOptions.sigma0 must lie in (0, 1] (unit coordinates), got {self.sigma0!r}")
        if not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"CMAESOptions.seed must be an integer, got {self.seed!r}")
        for name, lo in (("max_evaluations", 1), ("restarts", 0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= lo):
                raise ValueError(f"CMAESOptions.{name} must be an integer >= {lo}, got {v!r}")
        if self.popsize is not None and not (isinstance(self.popsize, (int, np.integer)) and self.popsize >= 2):
            raise ValueError(f"CMAESOptions.popsize must be None or an integer >= 2, got {self.popsize!r}")
        if not (self.max_wall_s > 0):  # inf allowed, nan refused
            raise ValueError(f"CMAESOptions.max_wall_s must be > 0 [s] (math.inf: no limit), got {self.max_wall_s!r}")
        for name in ("tolx", "tolfun", "penalty"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"CMAESOptions.{name} must be a positive finite number, got {v!r}")
        if not isinstance(self.sweep, SweepOptions):
            raise ValueError("CMAESOptions.sweep must be a SweepOptions")
        # a verification transient of its own measures what the evaluations measure
        object.__setattr__(self, "verification", self.verification.measured_by(self.sweep.shooting.analysis))
        if not (0 < self.amplitude_bound <= math.pi):
            raise ValueError(f"CMAESOptions.amplitude_bound must lie in (0, pi] [rad], got {self.amplitude_bound!r}")

    @property
    def shooting(self):
        """The CVODES transient of the fallback and of the verification (``sweep.shooting``)."""
        return self.sweep.shooting

    def as_dict(self) -> dict:
        return asdict(self)


class SweepObjective:
    """One evaluation: the compiled RK4 transient from rest, CVODES where RK4 fails.

    Parameters
    ----------
    options : CMAESOptions
    model : dynamics.Model, optional
        Default ``ModelSpec().build()``; the RK4 and the CVODES transients share it.

    Attributes
    ----------
    simulator : ocp.simulate.rk4.SweepSimulator
        Built once, the coefficients as parameters.
    cvodes : TransientObjective
        The CVODES transient (``options.shooting``): the fallback and the verification's
        (built on first use).
    n_fallback : int
        Transients RK4 failed and CVODES reran.
    """

    def __init__(self, options: CMAESOptions, model=None):
        from dynamics import ModelSpec
        from ocp.simulate.rk4 import SweepSimulator

        model = model if model is not None else ModelSpec().build()
        self.simulator = SweepSimulator(model, options.sweep)
        self.cvodes = TransientObjective(options.shooting, model)
        self.fallback = options.cvodes_fallback and options.sweep.scheme == "rk4"
        self.n_fallback = 0

    def measure_many(self, params: list[dict]) -> list[Measurement]:
        """The transients for ``params`` (dicts k_s, k_r, k_d, C_in), in order.

        All of them by one ``SweepSimulator.run_many`` (where it is batched: the RK4 transients
        in one compiled call, cycle means and amplitudes by :meth:`ocp.Simulator.run`'s formulas,
        no trajectory nor Fourier fits), each failed one rerun by CVODES when ``cvodes_fallback``
        (a case the batch cannot read is then not rerun by RK4 first: it fails either way).
        """
        cases = [tuple(float(p[n]) for n in PARAM_NAMES) for p in params]
        results = self.simulator.run_many(cases, batch=max(len(cases), 1), rerun=not self.fallback)
        out = []
        for p, res in zip(params, results):
            if res.status != "ok" and self.fallback:
                self.n_fallback += 1
                res = self.cvodes(p)
            out.append(res)
        return out

    def __call__(self, params: dict) -> Measurement:
        """The transient for ``params`` = k_s, k_r, k_d, C_in (:meth:`measure_many` of one)."""
        return self.measure_many([params])[0]


def start_point(problem: StiffnessProblem, box: UnitBox, first: dict | None = None) -> np.ndarray:
    """Unit coordinates of the free stiffnesses of ``first`` (default ``problem.middle()``), clipped into the box.

    Raises
    ------
    ValueError
        ``first`` lacks a free stiffness of ``problem``.
    """
    first = problem.middle() if first is None else check_first_start(first, "CMAESOptions", box.names)
    return np.clip(box.unit(first), 0.0, 1.0)


@interruptible  # Ctrl-C stops the run; the caller reads a RuntimeError as a failed C_in
def optimize_cmaes(problem: StiffnessProblem, options: CMAESOptions | None = None, model=None,
                   progress: Callable[[str], None] | None = None, *,
                   objective: Callable[[dict], Measurement] | None = None,
                   amplitude_bound: float | None = None, case: str | None = None) -> OptimumResult:
    """Maximize PL by CMA-ES from ``options.first_start`` on the RK4 transient, then verify the reported point.

    Parameters
    ----------
    problem : StiffnessProblem
    options : CMAESOptions, optional
    model : dynamics.Model, optional
        Model of the transients (default ``ModelSpec().build()``).
    progress : callable, optional
        Called with one line of text after each (re)start's run.
    objective : callable, optional
        Hook replacing the transient: ``objective(params) -> Measurement`` with params the
        dict k_s, k_r, k_d, C_in; one with ``measure_many(list of params)`` is given each batch's
        new points in one call (:class:`~ocp.optimize.baseline.Evaluations`). Its result is not
        verified (no model to find the orbit with).
    amplitude_bound : float, optional
        Amplitude bound [rad]; default ``options.amplitude_bound``.
    case : str, optional
        Row name; default ``problem.default_case``.

    Returns
    -------
    OptimumResult
        ``method="cma-es"``; k_s, k_r, k_d, PL, L and amplitudes of the best evaluation by the
        feasibility rule (PL and L of its RK4 transient); PL_transient/L_transient those of the
        verification's CVODES transient (the RK4 ones when not verified); ``n_evaluations``
        (model evaluations, repeats not counted), ``solve_s`` (wall time [s], the verification
        included), ``history`` (best-so-far ``(wall_s, n_evaluations, PL, L, feasible)``, wall
        from this call's start), ``stable`` and ``max_floquet_modulus`` of the verified orbit
        (None and NaN when not assessed); ``status`` "ok", "infeasible: ..." or "failed: ..."
        (``ocp.status``); in ``extra`` ``best``, ``n_failed``, ``options``, ``amplitude_bound``,
        ``orbit`` (:func:`~ocp.optimize.baseline.check_orbit`'s summary), ``orbit_result`` and the
        split ``optimize_s`` / ``check_s`` [s]; ``message`` says why each run stopped.
    """
    cma = _require_cma()
    tic = time.perf_counter()  # after the import: cma's first import alone can take seconds
    options = options or CMAESOptions()
    if amplitude_bound is None:
        amplitude_bound = options.amplitude_bound
    box = UnitBox(problem)
    say = progress or (lambda line: None)
    case = case or problem.default_case
    sweep = None
    if objective is None:
        objective = sweep = SweepObjective(options, model)
    # history times from this call's start, the simulator's build included
    evals = Evaluations(problem, box, objective, amplitude_bound, progress=progress, tic=tic)
    mu = options.penalty
    rng = np.random.default_rng(int(options.seed))

    def out_of_budget() -> str:
        if evals.n >= options.max_evaluations:
            return f"max_evaluations = {options.max_evaluations}"
        if evals.n and time.perf_counter() - tic >= options.max_wall_s:  # never before the first batch
            return f"max_wall_s = {options.max_wall_s:g} s"
        return ""

    x0, popsize, stops, budget = start_point(problem, box, options.first_start), options.popsize, [], ""
    for run in range(options.restarts + 1):
        opts = {"bounds": [0.0, 1.0], "randn": lambda *shape: rng.standard_normal(shape), "seed": math.nan,
                "verbose": -9, "tolx": options.tolx, "tolfun": options.tolfun, "maxfevals": math.inf}
        if popsize is not None:
            opts["popsize"] = int(popsize)
        es = cma.CMAEvolutionStrategy(list(x0), options.sigma0, opts)
        n0 = evals.n
        while not es.stop() and not budget:
            X = es.ask()
            f = []
            for i in range(0, len(X), BATCH):
                budget = out_of_budget()
                if budget:
                    break
                chunk = X[i:i + BATCH][:options.max_evaluations - evals.n]
                f += [ev.penalized(mu) for ev in evals(np.array(chunk))]
            if len(f) < len(X):
                budget = budget or out_of_budget()
                break  # a generation cut short by the budget is not told: cma needs all of it
            es.tell(X, f)
        why = f"budget ({budget})" if budget else ", ".join(f"{k} {v:g}" if isinstance(v, float) else str(k)
                                                            for k, v in es.stop().items())
        stops.append(f"run {run} (popsize {es.popsize}, {evals.n - n0} evaluations): {why}")
        b = evals.best
        say(f"{case} cma-es run {run}: popsize {es.popsize}, {evals.n - n0} evaluations, stopped on {why}; "
            f"best PL = {b.PL:.5g}, L = {b.L:.4g}, feasible = {b.feasible}")
        budget = budget or out_of_budget()
        if budget:
            break
        # IPOP: a larger population from a fresh point of the box
        popsize, x0 = 2 * es.popsize, rng.uniform(0.0, 1.0, box.n)

    best = evals.best
    res = reported_result(problem, evals, METHOD, case, amplitude_bound, tic,
                          starts=f"{options.first_start_name}, sigma0 {options.sigma0:g} (seed {options.seed})"
                                 + (f", {len(stops) - 1} restart(s)" if len(stops) > 1 else ""))
    fallback = f", {sweep.n_fallback} rerun by CVODES after RK4 failed" if sweep is not None else ""
    res.message = f"{evals.n} evaluations ({evals.n_failed} failed{fallback}); " + "; ".join(stops)
    res.extra = CMAESDetails(best=evaluation_dict(best, problem), n_failed=evals.n_failed, options=options.as_dict(),
                             amplitude_bound=amplitude_bound)
    # verified as the GA's optimum is (the CVODES transient, its orbit by shooting, Floquet); the
    # verification's CVODES transient, not the RK4 one, is reported as the transient
    return verify_reported(res, problem.full_params(best.values), sweep.cvodes if sweep is not None else objective,
                           options, tic)
