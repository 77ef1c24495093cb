"""The paper's optimizer as a baseline: a genetic algorithm, then bounded Nelder-Mead.

Section IV optimizes the stiffnesses with a genetic algorithm run for a few generations and
then Nelder-Mead from its best individual; every evaluation is a 40-wingbeat transient from
rest whose last 10 wingbeats are averaged. :func:`optimize_ga_nm` keeps that method, on the
same :class:`~ocp.optimize.problem.StiffnessProblem` as the collocation optimizer, and returns the same
:class:`~ocp.optimize.problem.OptimumResult` with ``method="ga-nm"``.

Why pymoo
    pymoo (optional extra ``baseline``) is a maintained, documented optimization library with
    a real-coded genetic algorithm (:class:`pymoo.algorithms.soo.nonconvex.ga.GA`: SBX
    crossover, polynomial mutation, binary tournament selection, elitist survival), Deb's
    feasibility-first constraint handling built in (a feasible individual beats an infeasible
    one, two infeasible ones compare by total violation, two feasible ones by the objective),
    a local seeded ``numpy.random.Generator`` (no global seeding) and an ask/tell interface,
    so the population is evaluated by our own workers (``ocp.parallel.workers.SideBySide``,
    the optimizer's). scipy's
    ``differential_evolution`` is a cousin, not a GA (mutation by scaled difference vectors,
    no crossover of parents chosen by selection), so it is not offered as "the paper's GA".

Search space
    Both stages work in unit coordinates ``u`` in [0, 1]^n, one per free stiffness, mapped
    linearly onto its bounds by :class:`UnitBox` (by name, never by position). SBX and
    polynomial mutation are invariant to that affine map; for Nelder-Mead it makes the initial
    simplex and ``nm_xatol`` mean the same fraction of every range.

Constraints (each evaluation is reduced to a total violation ``V >= 0``)
    ``V = max(0, (min_lift - L) / min_lift) + sum_a max(0, (amp_a - bound) / bound)`` over the
    stroke, rotation and deviation amplitudes of the averaged wingbeats
    (``shooting.analysis.amplitude_definition``, bound = ``GANelderMeadOptions.amplitude_bound``).
    A failed integration, or a non-finite PL or L, is infeasible with ``V = FAILED_VIOLATION``.

    * GA: the four normalized violations are pymoo's inequality constraints (feasibility rule
      above).
    * Nelder-Mead has no constraints: it minimizes the exact penalty
      ``J(u) = -PL + penalty * V``; the bounds are scipy's (points are clipped into the box).
    * The reported point is the best of *every* evaluation (GA and NM) by the feasibility
      rule, so the penalty's weight never lets an infeasible point through. ``status`` is
      "ok" only when that point is feasible; otherwise it names the violated constraint
      (e.g. ``"infeasible: best L = 0.12 < 1"``) and the numbers are the least-violating point.

The reported optimum's periodic orbit (one solve per optimum, not per evaluation)
    The evaluations only see transients from rest, which cannot tell a stable wingbeat from one
    the transient has not yet left. :func:`check_orbit` therefore takes the final transient's
    last wingbeat as the guess, finds the periodic orbit at the optimum's coefficients by CVODES
    single shooting (:func:`ocp.periodic.problem.shooting_solver`, fixed coefficients, exact to ~1e-8),
    computes its Floquet multipliers and judges it as the collocation optimizer does
    (:func:`ocp.verification.judge`, ``GANelderMeadOptions.verification``): max |mu| <= 1 -
    ``stability_margin`` and the transient's L and PL within ``transient_rtol`` of the orbit's.
    A feasible optimum that fails is reported
    with status ``"failed: optimum's orbit ..."`` and why. A custom ``objective`` hook has no
    model to find the orbit with: its result stays unassessed (``stable`` None).

The objective is PL of the transient (``shooting.analysis.power_loading``). ``history`` is the
best-so-far curve: one ``(wall_s, n_evaluations, PL, L, feasible)`` tuple each time the
incumbent (by the feasibility rule) changes.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Protocol

import numpy as np

from dynamics.equations import PARAM_NAMES

from ocp.interrupt import interruptible
from ocp.optimize.problem import GANelderMeadDetails, OptimumResult, StiffnessProblem
from ocp.parallel.workers import SideBySide
from ocp.periodic.problem import describe_transcription, shooting_solver
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.optimize.options import StiffnessOptions
from ocp.verification import VerificationOptions

METHOD = GANelderMeadDetails.METHOD
FAILED_VIOLATION = 1.0e6
"""Total violation of a failed evaluation: worse than any measured violation."""
AMPLITUDES = ("stroke_amp", "rotation_amp", "deviation_amp")


def _require_pymoo():
    """The pymoo pieces used here, or an ImportError naming the extra to install."""
    try:
        from pymoo.algorithms.soo.nonconvex.ga import GA
        from pymoo.core.evaluator import Evaluator
        from pymoo.core.problem import Problem
        from pymoo.operators.crossover.sbx import SBX
        from pymoo.operators.mutation.pm import PM
        from pymoo.problems.static import StaticProblem
    except ImportError as err:
        raise ImportError("the GA + Nelder-Mead baseline needs pymoo: pip install 'wingbeat[baseline]' "
                          f"(or pip install pymoo); import failed with: {err}") from err
    return dict(GA=GA, Evaluator=Evaluator, Problem=Problem, SBX=SBX, PM=PM, StaticProblem=StaticProblem)


@dataclass(frozen=True)
class GANelderMeadOptions:
    """Budget, operators and constraint rule of the GA + Nelder-Mead baseline.

    Attributes
    ----------
    population : int
        GA population size (also offspring per generation).
    generations : int
        GA generations, the random initial population counting as the first.
    seed : int
        Seed of the GA's random generator; the same seed repeats a run exactly.
    crossover_prob, crossover_eta : float
        SBX crossover probability and distribution index [-].
    mutation_eta : float
        Polynomial-mutation distribution index [-] (pymoo's default per-variable rate 1/n).
    nm_max_evaluations : int
        Nelder-Mead evaluation budget (0 skips Nelder-Mead).
    nm_xatol : float
        Nelder-Mead simplex-size tolerance, in unit coordinates (fraction of each range).
    nm_fatol : float
        Nelder-Mead tolerance on the penalized objective [s/m].
    nm_initial_step : float
        Edge of the initial simplex around the GA's best, in unit coordinates.
    penalty : float
        Weight ``mu`` of the total violation in Nelder-Mead's ``-PL + mu * V`` [s/m].
    workers : int
        Processes evaluating the GA population, this one included; 1 evaluates in-process, 0
        uses every core.
    shooting : ShootingOptions
        The transient of one evaluation (paper: 40 wingbeats, the last 10 averaged).
    orbit_check : bool
        Find the reported optimum's periodic orbit and judge it (:func:`check_orbit`); one
        single-shooting solve and one monodromy matrix, ~2-10 s.
    verification : ocp.verification.VerificationOptions
        How it is judged (default the collocation optimizer's margin and tolerance): max |mu| <=
        1 - ``stability_margin``, the transient's L and PL within ``transient_rtol`` of the
        orbit's; the transient is ``shooting``'s run unless ``verification.transient`` is given
        (then measured by ``shooting.analysis``).
    amplitude_bound : float
        Table III bound on the amplitudes [rad] (default ``StiffnessOptions.amplitude_bound``,
        pi/2, the collocation optimizer's).
    """

    population: int = 20
    generations: int = 5
    seed: int = 0
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    mutation_eta: float = 20.0
    nm_max_evaluations: int = 100
    nm_xatol: float = 1e-3
    nm_fatol: float = 1e-6
    nm_initial_step: float = 0.05
    penalty: float = 10.0
    workers: int = 1
    shooting: ShootingOptions = field(default_factory=ShootingOptions)
    orbit_check: bool = True
    verification: VerificationOptions = field(default_factory=VerificationOptions)
    amplitude_bound: float = StiffnessOptions.amplitude_bound

    def __post_init__(self):
        if not isinstance(self.verification, VerificationOptions):
            raise ValueError("GANelderMeadOptions.verification must be an ocp.verification.VerificationOptions")
        if not (0 < self.amplitude_bound <= math.pi):
            raise ValueError(f"GANelderMeadOptions.amplitude_bound must lie in (0, pi] [rad], "
                             f"got {self.amplitude_bound!r}")
        for name, lo in (("population", 2), ("generations", 1), ("nm_max_evaluations", 0), ("workers", 0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= lo):
                raise ValueError(f"GANelderMeadOptions.{name} must be an integer >= {lo}, got {v!r}")
        if not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"GANelderMeadOptions.seed must be an integer, got {self.seed!r}")
        if not 0 <= self.crossover_prob <= 1:
            raise ValueError(f"GANelderMeadOptions.crossover_prob must lie in [0, 1], got {self.crossover_prob!r}")
        for name in ("crossover_eta", "mutation_eta", "nm_xatol", "nm_fatol", "penalty"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"GANelderMeadOptions.{name} must be a positive finite number, got {v!r}")
        if not 0 < self.nm_initial_step <= 0.5:
            raise ValueError(f"GANelderMeadOptions.nm_initial_step must lie in (0, 0.5], got {self.nm_initial_step!r}")
        if not isinstance(self.shooting, ShootingOptions):
            raise ValueError("GANelderMeadOptions.shooting must be a ShootingOptions")
        # a verification transient of its own measures what the evaluations measure
        object.__setattr__(self, "verification", self.verification.measured_by(self.shooting.analysis))

    @property
    def n_workers(self) -> int:
        """Worker processes actually used (``workers=0``: every core)."""
        return self.workers or (os.cpu_count() or 1)

    def as_dict(self) -> dict:
        return asdict(self)


class Measurement(Protocol):
    """What an evaluator returns (a SimulationResult qualifies)."""

    status: str
    PL: float
    L: float
    stroke_amp: float
    rotation_amp: float
    deviation_amp: float


@dataclass(frozen=True)
class Measured:
    """The scalars of a measurement, cheap to send back from a worker process."""

    status: str
    PL: float
    L: float
    stroke_amp: float
    rotation_amp: float
    deviation_amp: float

    @classmethod
    def of(cls, m: Measurement) -> "Measured":
        return cls(str(m.status), *(float(getattr(m, a)) for a in ("PL", "L", *AMPLITUDES)))


@dataclass(frozen=True)
class Evaluation:
    """One evaluated point: the objective, the constraint values and the total violation.

    Attributes
    ----------
    values : dict
        Free stiffnesses by name.
    status : str
        "ok" or the evaluator's failure.
    PL : float
        Power loading [s/m].
    L : float
        Lift-to-weight ratio [-].
    amplitudes : dict
        stroke_amp, rotation_amp, deviation_amp [rad].
    constraints : dict
        Normalized constraint values ``g <= 0`` (lift, and one per amplitude) [-].
    violation : float
        Total violation V [-] (0 when feasible).
    """

    values: dict
    status: str
    PL: float
    L: float
    amplitudes: dict
    constraints: dict
    violation: float

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0

    def penalized(self, penalty: float) -> float:
        """The search's objective ``-PL + penalty * V`` [s/m] (``-PL`` dropped for a failed evaluation)."""
        return (0.0 if self.status != "ok" else -self.PL) + penalty * self.violation

    def better_than(self, other: "Evaluation | None") -> bool:
        """Deb's feasibility rule: feasible first, then lower violation, then higher PL."""
        if other is None:
            return True
        if self.feasible and other.feasible:
            return self.PL > other.PL
        return self.violation < other.violation


def evaluate_constraints(measurement: Measurement, problem: StiffnessProblem, amplitude_bound: float,
                         values: dict) -> Evaluation:
    """Reduce an evaluator's measurement to an :class:`Evaluation` (see the module docstring)."""
    amps = {a: float(getattr(measurement, a)) for a in AMPLITUDES}
    PL, L = float(measurement.PL), float(measurement.L)
    ok = measurement.status == "ok" and all(math.isfinite(v) for v in (PL, L, *amps.values()))
    if not ok:
        status = measurement.status if measurement.status != "ok" else "failed: non-finite PL, L or amplitude"
        cons = {"lift": FAILED_VIOLATION, **{a: FAILED_VIOLATION for a in AMPLITUDES}}
        return Evaluation(dict(values), status, PL, L, amps, cons, FAILED_VIOLATION)
    scale = problem.min_lift if problem.min_lift > 0 else 1.0
    cons = {"lift": (problem.min_lift - L) / scale,
            **{a: (amps[a] - amplitude_bound) / amplitude_bound for a in AMPLITUDES}}
    violation = float(sum(max(0.0, g) for g in cons.values()))
    return Evaluation(dict(values), "ok", PL, L, amps, cons, violation)


class TransientObjective:
    """The paper's evaluation: a transient from rest, PL and L of the averaged wingbeats.

    The :class:`~ocp.simulate.shooting.Simulator` is built on first use, once per process, and reused.
    Pickling sends only the model's ``dynamics.ModelSpec`` and the options, so each worker
    process builds its own model and integrator.

    Parameters
    ----------
    shooting : ShootingOptions
    model : dynamics.Model, optional
        Used as is in this process; worker processes rebuild it from its spec
        (``ModelSpec.build`` is deterministic, so the numbers are identical).
    """

    def __init__(self, shooting: ShootingOptions, model=None):
        from dynamics import ModelSpec

        self.shooting = shooting
        self._model = model
        self.spec = ModelSpec.of(model) if model is not None else ModelSpec()
        self._simulator = None

    def __getstate__(self):
        return dict(shooting=self.shooting, spec=self.spec)

    def __setstate__(self, state):
        self.shooting, self.spec = state["shooting"], state["spec"]
        self._model, self._simulator = None, None

    @property
    def simulator(self):
        if self._simulator is None:
            from ocp.simulate.shooting import Simulator
            model = self._model or self.spec.build()
            self._simulator = Simulator(model, self.shooting)
        return self._simulator

    def __call__(self, params: dict) -> Measurement:
        """Run the transient for ``params`` = k_s, k_r, k_d, C_in."""
        return self.simulator.run(params["k_s"], params["k_r"], params["k_d"], params["C_in"])


class UnitBox:
    """Named map between the free stiffnesses and unit coordinates ``u`` in [0, 1]^n."""

    def __init__(self, problem: StiffnessProblem):
        self.names = problem.free
        self.lo = {n: float(problem.bounds[n][0]) for n in self.names}
        self.hi = {n: float(problem.bounds[n][1]) for n in self.names}

    @property
    def n(self) -> int:
        return len(self.names)

    def values(self, u) -> dict:
        """Stiffnesses by name from unit coordinates (clipped into the box)."""
        u = np.clip(np.asarray(u, dtype=float).reshape(self.n), 0.0, 1.0)
        return {n: self.lo[n] + float(ui) * (self.hi[n] - self.lo[n]) for n, ui in zip(self.names, u)}

    def unit(self, values: dict) -> np.ndarray:
        """Unit coordinates of stiffnesses given by name."""
        return np.array([(values[n] - self.lo[n]) / (self.hi[n] - self.lo[n]) for n in self.names])


class _Measuring:
    """What this process and each population worker hold (``ocp.parallel.workers.SideBySide``,
    the optimizer's mechanism): the objective, its Simulator built at once."""

    def __init__(self, objective):
        self.objective = objective
        getattr(objective, "simulator", None)

    def measure(self, params: dict) -> "Measured":
        return Measured.of(self.objective(params))


class Evaluations:
    """Evaluates batches of unit points, keeps count and the incumbent.

    A point evaluated before is not measured again. The new points of a batch are measured by
    ``pool`` (an ``ocp.parallel.workers.SideBySide`` of :class:`_Measuring`) when there are
    several, else by ``objective.measure_many(list of params) -> list of Measurement`` where the
    objective has it (all of them in one call, e.g. CMA-ES's batched RK4), else one by one by
    ``objective(params)``.

    Parameters
    ----------
    tic : float, optional
        ``time.perf_counter()`` value the ``history`` times count from (default: now).
    """

    def __init__(self, problem, box, objective, amplitude_bound, pool=None, progress=None, tic: float | None = None):
        self.problem, self.box, self.objective = problem, box, objective
        self.amplitude_bound, self.pool, self.progress = amplitude_bound, pool, progress
        self.cache: dict[tuple, Evaluation] = {}
        self.n = 0
        self.n_failed = 0
        self.best: Evaluation | None = None
        self.history: list[tuple] = []
        self.tic = time.perf_counter() if tic is None else tic

    def __call__(self, U) -> list[Evaluation]:
        values = [self.box.values(u) for u in np.atleast_2d(U)]
        keys = [tuple(v[n] for n in self.box.names) for v in values]
        todo = list(dict.fromkeys(k for k in keys if k not in self.cache))
        todo_values = [dict(zip(self.box.names, k)) for k in todo]
        params = [self.problem.full_params(v) for v in todo_values]
        if self.pool is not None and len(params) > 1:
            measured = self.pool.run([(_Measuring.measure, (p,)) for p in params])
        elif params and hasattr(self.objective, "measure_many"):
            measured = [Measured.of(m) for m in self.objective.measure_many(params)]
        else:
            measured = [Measured.of(self.objective(p)) for p in params]
        wall = time.perf_counter() - self.tic
        for k, v, m in zip(todo, todo_values, measured):
            ev = evaluate_constraints(m, self.problem, self.amplitude_bound, v)
            self.cache[k] = ev
            self.n += 1
            self.n_failed += ev.status != "ok"
            if ev.better_than(self.best):
                self.best = ev
                self.history.append((wall, self.n, ev.PL, ev.L, ev.feasible))
        return [self.cache[k] for k in keys]


def _status(best: Evaluation | None, problem: StiffnessProblem, amplitude_bound: float) -> str:
    if best is None or best.status != "ok":
        return "failed: every evaluation failed" + (f" ({best.status})" if best is not None else "")
    if best.feasible:
        return "ok"
    if best.constraints["lift"] > 0:
        return f"infeasible: best L = {best.L:.3g} < {problem.min_lift:g}"
    worst = max(AMPLITUDES, key=lambda a: best.constraints[a])
    return (f"infeasible: best point has {worst} = {math.degrees(best.amplitudes[worst]):.1f} deg "
            f"> {math.degrees(amplitude_bound):.1f} deg")


@interruptible  # Ctrl-C stops the run; the caller reads a RuntimeError as a failed C_in
def optimize_ga_nm(problem: StiffnessProblem, options: GANelderMeadOptions | None = None, model=None,
                   progress: Callable[[str], None] | None = None, *,
                   objective: Callable[[dict], Measurement] | None = None,
                   amplitude_bound: float | None = None, case: str | None = None) -> OptimumResult:
    """Maximize PL by a GA, then bounded Nelder-Mead from its best individual.

    Parameters
    ----------
    problem : StiffnessProblem
    options : GANelderMeadOptions, optional
    model : dynamics.Model, optional
        Model of the transients (default ``build_model()``).
    progress : callable, optional
        Called with one line of text after each GA generation and after Nelder-Mead.
    objective : callable, optional
        Hook replacing the transient: ``objective(params) -> Measurement`` with params the
        dict k_s, k_r, k_d, C_in. It must be picklable for ``workers > 1``.
    amplitude_bound : float, optional
        Amplitude bound [rad]; default ``options.amplitude_bound``.
    case : str, optional
        Row name; default ``problem.default_case``.

    Returns
    -------
    OptimumResult
        ``method="ga-nm"``, ``n_evaluations`` (model evaluations, repeats not counted),
        ``solve_s`` (wall time [s], the orbit check included), ``history`` (best-so-far
        tuples), PL_transient/L_transient equal to PL/L (the objective is the transient),
        ``stable`` and ``max_floquet_modulus`` of the optimum's periodic orbit (None and NaN
        when not assessed: infeasible optimum, custom objective or ``orbit_check=False``), and
        in ``extra`` the GA's best, Nelder-Mead's message, the evaluation split and
        ``orbit`` (:func:`check_orbit`'s summary; ``orbit_result`` the PeriodicResult).
    """
    from scipy.optimize import minimize

    pm = _require_pymoo()
    options = options or GANelderMeadOptions()
    tic = time.perf_counter()
    objective = objective or TransientObjective(options.shooting, model)
    if amplitude_bound is None:
        amplitude_bound = options.amplitude_bound
    box = UnitBox(problem)
    say = progress or (lambda line: None)
    case = case or problem.default_case

    pool = None
    if options.n_workers > 1:
        # the objective travels as it pickles (a TransientObjective as its ModelSpec); this
        # process evaluates its share beside the n_workers - 1 spawned workers
        pool = SideBySide(_Measuring(objective), _Measuring, (objective,), options.n_workers)
    try:
        evals = Evaluations(problem, box, objective, amplitude_bound, pool, progress)
        ga_best = _run_ga(pm, options, box, evals, say)
        n_ga = evals.n
    finally:
        if pool is not None:
            pool.close()

    nm_message, nm_nit = "skipped (nm_max_evaluations = 0)", 0
    if options.nm_max_evaluations > 0:
        mu = options.penalty

        def penalized(u):
            return evals(u)[0].penalized(mu)

        u0 = box.unit(ga_best.values)
        sol = minimize(penalized, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * box.n,
                       options=dict(maxfev=options.nm_max_evaluations, xatol=options.nm_xatol,
                                    fatol=options.nm_fatol, initial_simplex=_simplex(u0, options.nm_initial_step)))
        nm_message, nm_nit = str(sol.message), int(sol.nit)
        b = evals.best
        say(f"{case} ga-nm: Nelder-Mead {nm_nit} iterations, {evals.n - n_ga} evaluations ({nm_message}); "
            f"best PL = {b.PL:.5g}, L = {b.L:.4g}, feasible = {b.feasible}")

    best = evals.best
    res = reported_result(problem, evals, METHOD, case, amplitude_bound, tic,
                          starts=f"ga {options.population}x{options.generations} (seed {options.seed}) + nm")
    res.message = (f"{evals.n} evaluations ({n_ga} GA, {evals.n - n_ga} Nelder-Mead, {evals.n_failed} failed); "
                   f"Nelder-Mead: {nm_message}")
    res.extra = GANelderMeadDetails(ga_best=evaluation_dict(ga_best, problem), best=evaluation_dict(best, problem),
                                    n_ga_evaluations=n_ga, n_nm_evaluations=evals.n - n_ga, n_failed=evals.n_failed,
                                    nm_message=nm_message, nm_iterations=nm_nit, options=options.as_dict(),
                                    amplitude_bound=amplitude_bound)
    return verify_reported(res, problem.full_params(best.values), objective, options, tic)


def reported_result(problem: StiffnessProblem, evals: "Evaluations", method: str, case: str,
                    amplitude_bound: float, tic: float, starts: str) -> OptimumResult:
    """The row of a black-box search's reported point: its best evaluation by the feasibility rule.

    PL, L and the amplitudes are the evaluation's (``PL_transient``/``L_transient`` too, until
    :func:`verify_reported`), the status from the feasibility of that point, ``solve_s`` [s]
    the wall time since ``tic`` (a ``time.perf_counter()`` value).
    """
    best = evals.best
    full = problem.full_params(best.values)
    return OptimumResult(case=case, category=problem.category, C_in=float(problem.C_in), method=method,
                         status=_status(best, problem, amplitude_bound), k_s=full["k_s"], k_r=full["k_r"],
                         k_d=full["k_d"], PL=best.PL, L=best.L,
                         stroke_amp_deg=math.degrees(best.amplitudes["stroke_amp"]),
                         rotation_amp_deg=math.degrees(best.amplitudes["rotation_amp"]),
                         deviation_amp_deg=math.degrees(best.amplitudes["deviation_amp"]),
                         PL_transient=best.PL, L_transient=best.L, starts=starts,
                         solve_s=time.perf_counter() - tic, n_evaluations=evals.n, history=list(evals.history))


def verify_reported(res: OptimumResult, full: dict, objective, options, tic: float) -> OptimumResult:
    """Verify a black-box search's reported point ``full`` (k_s, k_r, k_d, C_in) by
    :func:`check_orbit` (``objective``'s CVODES
    transient), hold "ok" to its numbers and split its time into ``extra["optimize_s"]`` (until
    now) and ``extra["check_s"]`` [s], as :mod:`ocp.optimize.compare` does for collocation.

    ``options`` carries ``orbit_check`` and ``verification`` (a VerificationOptions). Where the
    orbit was assessed, ``PL_transient`` / ``L_transient`` are the verification's CVODES transient
    (for the GA + Nelder-Mead baseline the same run as its evaluation's). Returns ``res``.
    """
    optimize_s = time.perf_counter() - tic
    _judge_orbit(res, full, objective, options)
    orbit = res.extra["orbit"]
    if orbit.get("accepted") is not None and math.isfinite(orbit.get("PL_transient", math.nan)):
        res.PL_transient, res.L_transient = float(orbit["PL_transient"]), float(orbit["L_transient"])
    res.confirm_ok()  # the orbit's multipliers are reported now
    res.solve_s = time.perf_counter() - tic
    res.extra.update(optimize_s=optimize_s, check_s=res.solve_s - optimize_s)
    return res


def check_orbit(params: dict, simulator, verification: VerificationOptions | None = None, solver=None) -> dict:
    """The periodic orbit at ``params``, found from the transient's last wingbeat, and its verdict.

    Parameters
    ----------
    params : dict
        k_s, k_r, k_d, C_in [-] (fixed: the orbit is found, not optimized).
    simulator : ocp.simulate.shooting.Simulator
        The transient from rest of the check (its model is the orbit's); run once here.
    verification : VerificationOptions, optional
        Accepted only when max |mu| <= 1 - ``stability_margin`` and the transient's L and PL
        are within ``transient_rtol`` (relative) of the orbit's; default ``VerificationOptions()``.
        Its ``transient`` is not read: ``simulator`` is the transient.
    solver : PeriodicSolver, optional
        A fixed-coefficient shooting NLP (default ``ocp.periodic.problem.shooting_solver(model)``).

    Returns
    -------
    dict
        ``accepted`` (bool), ``verdict`` ("accepted", "rejected: why" or "not found: why"),
        ``stable`` (max |mu| < 1, or None), ``max_floquet_modulus``, the orbit's ``L``,
        ``PL`` [s/m] and ``periodicity_residual`` [rad, rad/wb], ``L_transient``,
        ``PL_transient``, ``status`` and ``iterations`` of the shooting solve, ``mesh``,
        ``check_s`` (wall time [s]) and ``result`` (the PeriodicResult, or None).
    """
    tic = time.perf_counter()
    tr = simulator.run(params["k_s"], params["k_r"], params["k_d"], params["C_in"])
    out = dict(accepted=False, verdict="", stable=None, max_floquet_modulus=math.nan, L=math.nan, PL=math.nan,
               periodicity_residual=math.nan, L_transient=tr.L, PL_transient=tr.PL, status="", iterations=0,
               mesh="", check_s=math.nan, result=None)
    if not tr.success:
        out.update(verdict=f"not found: the transient from rest {tr.status}", check_s=time.perf_counter() - tic)
        return out
    solver = solver or shooting_solver(simulator.model, analysis=simulator.options.analysis)
    try:
        orbit = solver.solve(**{n: params[n] for n in PARAM_NAMES}, guess=tr.last_cycles(1))
    except (RuntimeError, ValueError) as err:
        last = str(err).strip().splitlines()
        out.update(verdict=f"not found: single shooting raised: {last[-1] if last else type(err).__name__}",
                   check_s=time.perf_counter() - tic)
        return out
    out.update(status=orbit.status, iterations=orbit.iterations, mesh=describe_transcription(orbit.transcription),
               result=orbit, L=orbit.L, PL=orbit.PL, periodicity_residual=orbit.periodicity_residual)
    if not orbit.success:
        # its checks, when they ran, describe the last iterate, not an orbit: no multipliers reported
        out.update(verdict=f"not found: single shooting from the transient's last wingbeat {orbit.status}",
                   check_s=time.perf_counter() - tic)
        return out
    out.update(stable=orbit.stable, max_floquet_modulus=orbit.max_floquet_modulus)
    v = (verification or VerificationOptions()).judge(orbit.L, orbit.PL, orbit.periodicity_residual, orbit.floquet, tr)
    out.update(accepted=v.accepted, verdict=v.verdict, check_s=time.perf_counter() - tic)
    return out


def _judge_orbit(res: OptimumResult, full: dict, objective, options: GANelderMeadOptions):
    """Fill ``res.stable``, ``max_floquet_modulus`` and ``extra["orbit"]``; a feasible optimum whose
    orbit fails :func:`check_orbit` gets status "failed: optimum's orbit ..."."""
    if res.status != "ok":
        why = "not assessed: the optimum is not feasible"
    elif not options.orbit_check:
        why = "not assessed: orbit_check=False"
    elif not isinstance(objective, TransientObjective):
        why = "not assessed: a custom objective has no model to find the orbit with"
    else:
        why = ""
    if why:
        res.extra["orbit"] = dict(accepted=None, verdict=why)
        return
    simulator, given = objective.simulator, options.verification.transient
    if given is not None and given != simulator.options:  # a check transient of its own
        simulator = Simulator(simulator.model, given)
    chk = check_orbit(full, simulator, options.verification)
    res.extra["orbit_result"] = chk.pop("result")
    res.extra["orbit"] = chk
    res.stable = chk["stable"]
    res.max_floquet_modulus = float(chk["max_floquet_modulus"])
    res.message += (f"; orbit ({chk['mesh'] or 'single shooting'} from the last wingbeat, residual "
                    f"{chk['periodicity_residual']:.2g}, max |mu| = {chk['max_floquet_modulus']:.4g}, L "
                    f"{chk['L']:.5g}, PL {chk['PL']:.5g}): {chk['verdict']}")
    if not chk["accepted"]:  # e.g. "failed: optimum's orbit rejected: unstable (max |mu| = 1.3 > 0.98)"
        res.status = "failed: optimum's orbit " + chk["verdict"]


def _run_ga(pm, options: GANelderMeadOptions, box: UnitBox, evals: Evaluations, say) -> Evaluation:
    """pymoo GA by ask/tell; returns its best individual (feasibility rule)."""
    pproblem = pm["Problem"](n_var=box.n, n_obj=1, n_ieq_constr=1 + len(AMPLITUDES), xl=0.0, xu=1.0)
    algorithm = pm["GA"](pop_size=options.population,
                         crossover=pm["SBX"](prob=options.crossover_prob, eta=options.crossover_eta),
                         mutation=pm["PM"](eta=options.mutation_eta), eliminate_duplicates=True)
    algorithm.setup(pproblem, termination=("n_gen", options.generations), seed=int(options.seed), verbose=False)
    ga_best = None
    while algorithm.has_next():
        pop = algorithm.ask()
        batch = evals(pop.get("X"))
        # a failed point's PL is meaningless: its huge violation decides every comparison
        F = np.array([[-ev.PL if ev.status == "ok" else 0.0] for ev in batch])
        G = np.array([[ev.constraints["lift"], *(ev.constraints[a] for a in AMPLITUDES)] for ev in batch])
        pm["Evaluator"]().eval(pm["StaticProblem"](pproblem, F=F, G=G), pop)
        algorithm.tell(infills=pop)
        for ev in batch:
            if ev.better_than(ga_best):
                ga_best = ev
        say(f"ga generation {algorithm.n_gen - 1}/{options.generations}: {evals.n} evaluations, "
            f"best PL = {ga_best.PL:.5g}, L = {ga_best.L:.4g}, feasible = {ga_best.feasible}")
    return ga_best


def _simplex(u0: np.ndarray, step: float) -> np.ndarray:
    """Initial simplex: u0 and one step along each axis, turned inward at the box's faces."""
    simplex = [u0]
    for i in range(len(u0)):
        v = u0.copy()
        v[i] = u0[i] + step if u0[i] + step <= 1.0 else u0[i] - step
        simplex.append(v)
    return np.array(simplex)


def evaluation_dict(ev: Evaluation, problem: StiffnessProblem) -> dict:
    """An evaluation as the results' ``extra`` keep it: k_s, k_r, k_d, C_in, PL, L, feasible,
    violation, status and the amplitudes [rad]."""
    return dict(**problem.full_params(ev.values), PL=ev.PL, L=ev.L, feasible=ev.feasible,
                violation=ev.violation, status=ev.status, **ev.amplitudes)
