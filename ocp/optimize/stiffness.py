"""Optimal spring stiffnesses over periodic wingbeats by direct collocation (Section IV).

API in a few lines::

    from ocp.optimize.problem import StiffnessProblem
    from ocp.optimize.stiffness import StiffnessOptimizer, StiffnessOptions
    opt = StiffnessOptimizer("B", min_lift=1.0)             # two NLPs built ONCE (C_in a parameter)
    res = opt.optimize(StiffnessProblem("B", 21.0))         # OptimumResult, method "collocation"
    res2 = opt.optimize(StiffnessProblem("B", 23.0), previous=res)   # continuation start
    res.status            # "ok", "infeasible: max L = 0.115 < 1", or "failed: ..."
    res.extra["fourier"]  # Table IV column of the optimal kinematics
    thr = opt.lift_threshold(21.0)                          # smallest C_in with max L >= min_lift

The NLP (:class:`ocp.periodic.problem.PeriodicProblem`) has the collocation states of one periodic
wingbeat and the free stiffnesses as decision variables, the cycle means of lift and power as
lifted variables tied to their quadratures (so ``PL = mean_lift / mean_power`` stays sparse),
L >= min_lift, the Table III bounds, and ``(max - min)/2 <= StiffnessOptions.amplitude_bound`` of
every angle over every collocation point. Two solvers share that layout: ``max_PL`` (with
the lift constraint) and ``max_L`` (without it). ``max_L`` runs first: if the best attainable L
over the starts is below ``min_lift`` the problem is reported infeasible with the max-L point's
numbers, instead of trusting an Ipopt run to prove infeasibility of a nonconvex problem.

Starts: the paper's R3 stiffnesses, the best point of a coarse shooting scan over the free
stiffnesses (by default by the compiled fixed-step RK4 of ``ocp.simulate.rk4``: it only ranks starts,
see ``StiffnessOptions.scan_scheme``), the previous C_in's optimum (continuation), and for ``max_PL`` the max-L point.
The best converged start is kept and ``starts`` says how many agree with it. With
``StiffnessOptions.workers > 1`` the starts of each phase run side by side in spawned worker
processes that hold their own copy of the NLPs (``ocp.parallel.workers.SideBySide``; the model reaches
them as its ``dynamics.ModelSpec`` and is rebuilt there), and so do the Floquet and transient
checks; the result is the same, bit for bit.

Only verified candidates count (``check=True``, the default): the converged starts of a
phase are verified best first, by the Floquet multipliers of the CVODES orbit through the
NLP's x(0) (every ``|mu| <= 1 - StiffnessOptions.stability_margin``) and by a transient from
rest with the same stiffnesses (L and PL within ``transient_rtol``); the first that passes is
kept, every rejected one is recorded in ``extra["rejected"]`` with why, and when none passes
new starts are made from the stable orbits the transients reached. The accepted optimum is
then re-solved by CVODES shooting in shrinking trust regions (``StiffnessOptions.refine``),
so its periodicity residual meets ``refine_tol``; ``extra["mesh"]`` says which orbit is
reported. The max-L solves of :meth:`StiffnessOptimizer.lift_threshold` are not verified.

Timing: ``solve_s`` is the whole wall time of a result (finding it and checking it, plus the
backward-continuation passes of :func:`optimize_category` and the refinement);
``extra["optimize_s"]`` is the part spent finding the optimum (scan, start guesses, every
Ipopt start) and ``extra["check_s"]`` the part spent verifying candidates (Floquet,
transient), analysing the winner (Fourier) and refining it by shooting (``refine_s``);
``optimize_s + check_s <= solve_s`` (the rest is bookkeeping).
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from dynamics import Model, ModelSpec, build_model
from dynamics.equations import PARAM_NAMES

from ocp.analysis import Analysis
from ocp.periodic.collocation import Collocation
from ocp.fourier import ANGLE_ROWS, fourier_table
from ocp.periodic.multiple_shooting import MultipleShooting
from ocp.optimize.problem import StiffnessProblem, OptimumResult, TABLE_III_BOUNDS, K_D_CATEGORY_A, C_IN_DEFAULT
from ocp.parallel.workers import SideBySide, resolve_workers
from ocp.periodic.problem import PeriodicProblem, PeriodicResult, PeriodicSolver, SolverOptions, describe_transcription
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.simulate.rk4 import SweepOptions, SweepSimulator
from ocp.verification import Verification, judge, relative_gap

METHOD = "collocation"
R3_STIFFNESS = {"k_s": 33.92, "k_r": 8.0, "k_d": 1410.0}
"""Case R3 of Table II (Section III's insect-like motion): the first start [-]."""
SCAN_SCHEMES = ("auto", "rk4", "cvodes")
AMPLITUDE_CONSTRAINTS = ("when_active", "always")
REFINE_METHODS = ("shooting", "none")
SCAN_SAMPLES_PER_WINGBEAT = 50
"""Output samples per wingbeat of the scan transients (the NLP guesses are taken from them)."""


@dataclass(frozen=True)
class StiffnessOptions:
    """Settings of the collocation stiffness optimizer.

    Attributes
    ----------
    collocation : Collocation
        Transcription of the wingbeat (intervals, degree, event alignment).
    tol : float
        Ipopt tolerance (collocation defects in rad per wingbeat).
    max_iter : int
        Ipopt iterations per start.
    scan : dict
        Coarse shooting scan: stiffness name -> values [-]; only free ones are used.
    scan_wingbeats, scan_average : int
        Wingbeats of each scan transient from rest, and how many are averaged.
    scan_scheme : {"auto", "rk4", "cvodes"}
        Integrator of the scan transients (and of the R3 start's guess). "rk4": the fixed-step
        RK4 of :class:`ocp.simulate.rk4.SweepSimulator` (~20x faster than CVODES; compiled C when a
        compiler is found, else CasADi's VM); "cvodes": ``ocp.simulate.shooting.Simulator`` at its
        tolerances; "auto" (default): "rk4" when it compiles, else "cvodes". The scan only
        ranks starting points and seeds Ipopt's guess, so it needs no error control; the
        checks of the optimum (Floquet, the ``transient``) always use CVODES.
    scan_rk4_steps_per_wingbeat : int
        RK4 steps per wingbeat of the scan (a multiple of its 50 output samples per wingbeat;
        default 100, the step ``ocp.simulate.rk4`` is checked against CVODES with).
    agree_tol : float
        Relative difference of PL and of every free stiffness under which a start agrees
        with the best one.
    lift_active_tol : float
        ``L - min_lift`` below which the lift constraint counts as active [-].
    transient : ShootingOptions
        The check transient from rest (paper: 40 wingbeats, the last 10 averaged).
    n_harmonics : int
        Harmonics of the Fourier analysis of the optimal kinematics.
    n_fourier_samples : int
        Uniform samples of the optimal wingbeat fitted by the Fourier analysis.
    threshold_growth : float
        Factor between C_in steps of the max-L continuation of :meth:`lift_threshold`.
    threshold_rtol : float
        Relative width of the final C_in bracket of :meth:`lift_threshold`.
    threshold_c_max, threshold_c_min : float
        Largest and smallest C_in tried by :meth:`lift_threshold` [-].
    amplitude_constraints : {"when_active", "always"}
        How the amplitude bounds enter each Ipopt start. "when_active" (default): first solve
        the NLP without them, its angles only boxed by |angle| <= 2 x bound (simple variable
        bounds that keep the iterates from wandering off; the amplitude bound allows any offset,
        so it does not imply the box); keep its optimum when every half peak-to-peak over the
        collocation points is within the bound and the box is inactive (it is then a KKT
        point of the constrained NLP, the amplitude constraints
        inactive with zero multipliers); otherwise solve the constrained NLP from the same start
        (built on first need). "always": the constrained NLP only. Same optima on all 24 Table IV
        problems (L >= 1 and >= 0.08, to 5e-8), since the bound (pi/2) is far from active at
        these C_in; but its 600 inactive inequalities (each angle at each point against a lifted
        max/min) cost Ipopt 2-3x the iterations and 1.5x the time per iteration.
    workers : int
        Processes that run the Ipopt starts of a phase side by side, and the two checks of an
        optimum (Floquet here, the transient in a worker): 1 (default) runs everything in this
        process, 0 uses every core, n > 1 spawns n - 1 workers, each building its own copy
        of the NLPs when the optimizer is built (so ``build_s`` includes them). Results do
        not depend on it: every start is the same deterministic Ipopt run wherever it runs.
    ipopt : dict
        Further Ipopt options of both NLPs (name -> value), e.g. ``{"mumps_pivot_order": 7}``.
    mu_init : float
        Ipopt's initial barrier parameter. Default 1e-5, not Ipopt's 0.1: the best category-B
        optima sit on the lower bounds of k_s and k_d (k_s = 20, k_d = 30), and a large initial
        barrier pushes every start off those bounds into a worse basin (at C_in = 21,
        min_lift = 0.08: PL 0.4927 with 0.1, against 0.5039 with 1e-5, confirmed by transients).
    stability_margin : float
        A candidate counts only when every Floquet multiplier of its CVODES orbit has
        ``|mu| <= 1 - stability_margin``. Default 0.02: a multiplier of 0.98 still halves a
        perturbation in ~34 wingbeats, about the 30 wingbeats the paper's transient runs before
        it averages; closer to 1 the wing would not settle on the orbit within the transient
        (the transient test below then rejects it anyway).
    transient_rtol : float
        A candidate counts only when the check ``transient`` from rest gives L and PL within
        this relative difference of the orbit's (default 1 %): the paper's results are
        transients from rest, so an orbit the wing does not reach from rest is no answer.
    recovery_starts : int
        When no converged start of a phase passes both tests, up to this many new starts are
        made from the stable orbit the transient from rest reached at each rejected candidate's
        stiffnesses (it lies on the stable branch), plus, in category B, a deviation-suppressed
        start (R3's k_s, k_r with k_d at its upper bound).
    refine : {"shooting", "none"}
        Accuracy of the reported orbit. "shooting" (default): the accepted collocation optimum
        is re-solved (same objective, constraints and free stiffnesses) by CVODES shooting
        (``ocp.periodic.multiple_shooting.MultipleShooting``, rtol 1e-10), warm-started from it, so the
        reported cycle is periodic to the integrator's tolerance; it is kept only if it passes
        the same stability and transient tests, else the collocation optimum is reported
        with its residual and the reason. Why not a finer collocation mesh: the quasi-steady
        lift jumps at every sign change of the chord-normal velocity and the rotational
        damping has a kink at every pitch-rate reversal; on the paper-implied orbits there are
        up to four of the first, of which only two carry mesh nodes, and collocation then
        converges at first order (20x4 -> 80x4 Radau: periodicity residual 1.8e-2 -> 5.6e-3
        on R3; Gauss-Legendre 1.7e-3 -> 7.9e-5), far from 1e-6. "none": report the
        collocation optimum.
    refine_tol : float
        The CVODES-re-integrated periodicity residual [rad, rad per wingbeat] a reported orbit
        must meet; a row whose residual is larger says so in its message.
    refine_intervals, refine_max_iter : int
        Shooting intervals and Ipopt iterations of the refinement (limited-memory Hessian).
    nlp_cache : str, optional
        Folder of built collocation solvers (``ocp.cache.NLPCache``, ``SolverOptions.cache_dir``):
        ``""`` the default folder, None (default) builds every time. A 20 x 4 NLP builds in
        ~3-5 s and loads in ~1 s; each takes ~50 MB on disk. The studies turn it on.
    jit : bool
        Compile the collocation NLPs' functions to C (``SolverOptions.jit``) instead of
        CasADi's virtual machine; needs ``nlp_cache=None``. Default False: the same optima,
        no faster in Ipopt (0.78x) and minutes of compiling (``benchmarks/bench_jit.py``).
    refine_trust : tuple of float
        Relative trust regions of the free stiffnesses tried in turn by the refinement (see
        ``StartSolvers.refine``): default +-5 %, +-0.5 %, +-0.2 %, +-0.05 %, then fixed
        stiffnesses (the exact orbit at the collocation optimum); ``inf`` means the full
        bounds. The small regions matter near a fold: at paper-implied B3 (C_in = 21) the
        +-0.5 % optimum has L = 1 and max |mu| = 1.01 (rejected), the +-0.2 % one L = 1.0004
        and 0.979 (accepted, on the stability margin), the fixed one L = 1.0019 and 0.968.
        Why not the full bounds first: the collocation optimum is within 0.4 % in PL of the shooting one on
        every Table IV problem measured, while an unrestricted limited-memory re-solve can
        wander far (k_s to 199.8 at quick category B, CVODES failing on the way) before it
        returns. A shooting optimum with a stiffness on a trust-region edge (not a Table III
        bound) is reported as such: it is the best within that region, not a KKT point.
    amplitude_bound : float
        (MODEL.md 7) Table III bound on the stroke, rotation and deviation amplitudes [rad],
        ``(max - min)/2 <= amplitude_bound``; the glyph was lost, pi/2 is the reading.
    analysis : ocp.analysis.Analysis
        How the optima are measured (L's wings, Table IV's Fourier basis and phase
        reference); the check transient (``transient``) is given the same.
    """

    collocation: Collocation = Collocation(n_intervals=20, degree=4)
    tol: float = 1e-8
    max_iter: int = 500
    scan: dict = field(default_factory=lambda: {"k_s": (25.0, 50.0, 100.0), "k_r": (4.0, 12.0),
                                                "k_d": (50.0, 300.0, 3000.0)})
    scan_wingbeats: int = 15
    scan_average: int = 3
    scan_scheme: str = "auto"
    scan_rk4_steps_per_wingbeat: int = 100
    agree_tol: float = 1e-3
    lift_active_tol: float = 1e-5
    transient: ShootingOptions = field(default_factory=lambda: ShootingOptions(n_wingbeats=40, n_average=10))
    n_harmonics: int = 5
    n_fourier_samples: int = 200
    threshold_growth: float = 1.15
    threshold_rtol: float = 2e-3
    threshold_c_max: float = 1000.0
    threshold_c_min: float = 1.0
    amplitude_constraints: str = "when_active"
    workers: int = 1
    ipopt: dict = field(default_factory=dict)
    mu_init: float = 1e-5
    stability_margin: float = 0.02
    transient_rtol: float = 0.01
    recovery_starts: int = 4
    refine: str = "shooting"
    refine_tol: float = 1e-6
    refine_intervals: int = 1
    refine_max_iter: int = 50
    refine_trust: tuple = (0.05, 0.005, 0.002, 0.0005, 0.0)
    nlp_cache: str | None = None
    jit: bool = False
    amplitude_bound: float = math.pi / 2
    analysis: Analysis = field(default_factory=Analysis)

    def __post_init__(self):
        if isinstance(self.analysis, dict):  # as written by as_dict (a run record, a round trip)
            object.__setattr__(self, "analysis", Analysis(**self.analysis))
        if not isinstance(self.analysis, Analysis):
            raise TypeError(f"StiffnessOptions.analysis must be an ocp.analysis.Analysis, "
                            f"got {type(self.analysis).__name__}")
        if not (0 < self.amplitude_bound <= math.pi):
            raise ValueError(f"StiffnessOptions.amplitude_bound must lie in (0, pi] [rad], got {self.amplitude_bound!r}")
        # the check transient measures what the optimizer measures
        object.__setattr__(self, "transient", replace(self.transient, analysis=self.analysis))
        if not isinstance(self.collocation, Collocation):
            raise ValueError("StiffnessOptions.collocation must be an ocp.periodic.collocation.Collocation")
        for name in ("tol", "agree_tol", "lift_active_tol", "threshold_rtol", "mu_init"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"StiffnessOptions.{name} must be a positive number, got {v!r}")
        for name in ("max_iter", "scan_wingbeats", "scan_average", "n_harmonics", "n_fourier_samples"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"StiffnessOptions.{name} must be a positive integer, got {v!r}")
        if self.scan_scheme not in SCAN_SCHEMES:
            raise ValueError(f"StiffnessOptions.scan_scheme must be one of {SCAN_SCHEMES}, got {self.scan_scheme!r}")
        v = self.scan_rk4_steps_per_wingbeat
        if not (isinstance(v, (int, np.integer)) and v >= 1 and v % SCAN_SAMPLES_PER_WINGBEAT == 0):
            raise ValueError("StiffnessOptions.scan_rk4_steps_per_wingbeat must be a positive multiple of "
                             f"{SCAN_SAMPLES_PER_WINGBEAT}, got {v!r}")
        if self.amplitude_constraints not in AMPLITUDE_CONSTRAINTS:
            raise ValueError(f"StiffnessOptions.amplitude_constraints must be one of {AMPLITUDE_CONSTRAINTS}, "
                             f"got {self.amplitude_constraints!r}")
        if not (isinstance(self.workers, (int, np.integer)) and self.workers >= 0):
            raise ValueError(f"StiffnessOptions.workers must be an integer >= 0 (0: every core), got {self.workers!r}")
        if self.scan_average > self.scan_wingbeats:
            raise ValueError("StiffnessOptions.scan_average must not exceed scan_wingbeats")
        if not (0 <= self.stability_margin < 1):
            raise ValueError(f"StiffnessOptions.stability_margin must lie in [0, 1), got {self.stability_margin!r}")
        for name in ("transient_rtol", "refine_tol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"StiffnessOptions.{name} must be a positive number, got {v!r}")
        if self.refine not in REFINE_METHODS:
            raise ValueError(f"StiffnessOptions.refine must be one of {REFINE_METHODS}, got {self.refine!r}")
        for name in ("refine_intervals", "refine_max_iter"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"StiffnessOptions.{name} must be a positive integer, got {v!r}")
        if not (len(self.refine_trust) >= 1 and all(v >= 0 for v in self.refine_trust)):
            raise ValueError(f"StiffnessOptions.refine_trust must be a non-empty tuple of numbers >= 0, "
                             f"got {self.refine_trust!r}")
        if not (isinstance(self.recovery_starts, (int, np.integer)) and self.recovery_starts >= 0):
            raise ValueError(f"StiffnessOptions.recovery_starts must be an integer >= 0, got {self.recovery_starts!r}")
        if not self.threshold_growth > 1:
            raise ValueError(f"StiffnessOptions.threshold_growth must be > 1, got {self.threshold_growth!r}")
        if self.jit and self.nlp_cache is not None:
            raise ValueError("StiffnessOptions: jit=True compiles the NLPs at every build and cannot be kept by "
                             "nlp_cache; set nlp_cache=None (or jit=False)")

    def as_dict(self) -> dict:
        d = asdict(self)
        d["collocation"] = self.collocation.describe()
        return d


@dataclass
class Attempt:
    """One start of one NLP: where it came from and what Ipopt returned.

    ``amplitude_constraints``: "inactive" (the optimum of the NLP without them satisfies
    them) or "enforced" (solved with them; why, in parentheses, when the other NLP was tried first).
    """

    start: str
    objective: str
    result: PeriodicResult
    amplitude_constraints: str = "enforced"
    verification: "Verification | None" = None

    @property
    def success(self) -> bool:
        return self.result.success

    @property
    def verdict(self) -> str:
        """"accepted", "rejected: why", or "" when it was not verified."""
        return "" if self.verification is None else self.verification.verdict


@dataclass(frozen=True)
class ThresholdResult:
    """Smallest C_in at which the best attainable L reaches ``target``.

    Attributes
    ----------
    C_in : float
        Upper end of the final bracket [-] (max L >= target there); nan if not found.
    bracket : (float, float)
        C_in below (max L < target) and above.
    target : float
        The lift-to-weight ratio sought.
    path : tuple of (C_in, max L, status)
        Every max-L solve of the continuation, in order.
    status : str
        "ok", or why no threshold was found.
    k_s, k_r, k_d : float
        Stiffnesses of the max-L point at ``C_in``.
    """

    C_in: float
    bracket: tuple
    target: float
    path: tuple
    status: str
    k_s: float = math.nan
    k_r: float = math.nan
    k_d: float = math.nan


class StartSolvers:
    """The NLPs and the check transient of an optimizer: what this process and each worker hold.

    Per objective ("max_L", "max_PL") one NLP without the amplitude constraints (angles boxed)
    and one with them, each built on first use (see ``StiffnessOptions.amplitude_constraints``).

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
        self._common = dict(free=free, bounds={n: template.bounds[n] for n in free}, options=sopt,
                            analysis=o.analysis)
        self._nlps: dict = {}
        for objective in ("max_L", "max_PL"):
            self.nlp(objective, o.amplitude_constraints == "always")
        self.transient = Simulator(model, o.transient)

    def nlp(self, objective: str, amplitude_bounds: bool) -> PeriodicSolver:
        """The ``objective`` NLP with or without the amplitude constraints (built on first use)."""
        key = (objective, amplitude_bounds)
        if key not in self._nlps:
            if amplitude_bounds:
                amp = dict(amplitude_bounds=self.amplitude_bounds, amplitude_mode="half_peak_to_peak")
            else:  # only a box |angle| <= 2 x bound on the states (simple bounds: cheap for Ipopt)
                amp = dict(amplitude_bounds=self.box, amplitude_mode="pointwise")
            min_L = dict(min_L=float(self.template.min_lift)) if objective == "max_PL" else {}
            self._nlps[key] = PeriodicProblem(self.model, objective=objective, **min_L, **amp,
                                              **self._common).transcribe(self.options.collocation)
        return self._nlps[key]

    def solver(self, objective: str) -> PeriodicSolver:
        """An NLP of ``objective`` that is already built (for the checks: both share one transcription)."""
        return self._nlps.get((objective, False)) or self.nlp(objective, True)

    def within_bounds(self, solver: PeriodicSolver, res: PeriodicResult) -> bool:
        """Whether every angle's half peak-to-peak over the collocation points is within its bound,
        and the box of the NLP without them is inactive (so its optimum is one of the constrained NLP)."""
        ext = solver.point_extremes(res)
        return all(0.5 * (ext[a][1] - ext[a][0]) <= b for a, b in self.amplitude_bounds.items()) and \
            all(max(-ext[a][0], ext[a][1]) < (1.0 - 1e-6) * b for a, b in self.box.items())

    def attempt(self, objective: str, params: dict, guess, start: str) -> Attempt:
        """One Ipopt start of the ``objective`` NLP (a failure is an Attempt, never raised).

        With ``amplitude_constraints="when_active"`` the NLP without the amplitude constraints
        (angles boxed by 2 x bound) is solved first; its optimum is kept when it satisfies them at
        every collocation point with the box inactive (it is then a KKT point of the constrained
        NLP too, the constraints inactive with zero multipliers); otherwise, or if it failed,
        the constrained NLP is solved from the same guess.
        """
        tried = ""
        if self.options.amplitude_constraints == "when_active":
            relaxed = self.nlp(objective, False)
            res = self._solve(relaxed, params, guess)
            if res.success and self.within_bounds(relaxed, res):
                return Attempt(start, objective, res, "inactive")
            if res.success:
                # the relaxed optimum is a periodic orbit beyond the bound: a consistent start
                # for the constrained NLP (the bound then active), tried before the raw guess,
                # whose amplitudes may break the bound badly (paper-implied R3: 113 deg stroke)
                warm = self._solve(self.nlp(objective, True), res.params, res)
                if warm.success:
                    return Attempt(start, objective, warm, "enforced (violated; from the relaxed optimum)")
            tried = "violated" if res.success else f"relaxed NLP {res.status}"
        res = self._solve(self.nlp(objective, True), params, guess)
        return Attempt(start, objective, res, "enforced" + (f" ({tried})" if tried else ""))

    @staticmethod
    def _solve(solver: PeriodicSolver, params: dict, guess) -> PeriodicResult:
        try:
            return solver.solve(**params, guess=guess, check=False)
        except (RuntimeError, ValueError) as err:
            return PeriodicResult(status=f"failed: {err}", params=params)

    def run_transient(self, params: dict):
        """The check transient from rest (a SimulationResult; failures in its status)."""
        return self.transient.run(**{n: params[n] for n in PARAM_NAMES})

    def floquet(self, objective: str, x_start, pv, t0):
        """(FloquetResult, "") of the CVODES orbit through ``x_start``, or (None, why) if CVODES failed."""
        try:
            return self.solver(objective).checker.floquet(x_start, pv, t0), ""
        except RuntimeError as err:
            return None, str(err).strip().splitlines()[-1] if str(err).strip() else "error"

    # --- the tests a candidate must pass ------------------------------------------------
    def judge(self, L: float, PL: float, residual: float, floquet, transient) -> Verification:
        """:func:`judge` with this optimizer's ``stability_margin`` and ``transient_rtol``."""
        return judge(L, PL, residual, floquet, transient, self.options.stability_margin, self.options.transient_rtol)

    def verify(self, objective: str, result: PeriodicResult) -> Verification:
        """CVODES periodicity check, Floquet multipliers and the transient from rest of a collocation orbit."""
        solver = self.solver(objective)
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
        key = ("refine", objective)
        if key not in self._nlps:
            o = self.options
            sopt = SolverOptions(tol=o.tol, max_iter=o.refine_max_iter, hessian="limited-memory",
                                 ipopt={"mu_init": o.mu_init, **o.ipopt})
            min_L = dict(min_L=float(self.template.min_lift)) if objective == "max_PL" else {}
            common = dict(self._common, options=sopt)
            if objective == "feasibility":  # the exact orbit at fixed coefficients: nothing free
                common = dict(options=sopt, analysis=o.analysis)
            self._nlps[key] = PeriodicProblem(self.model, objective=objective, **min_L, **common).transcribe(
                MultipleShooting(n_intervals=o.refine_intervals))
        return self._nlps[key]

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

        Returns ``(PeriodicResult or None, Verification or None, why)``, ``why`` listing every
        trust region's outcome.
        """
        o = self.options
        notes = []
        for delta in (o.refine_trust if trust is None else trust):
            tag = "fixed stiffnesses" if delta == 0 else ("full bounds" if math.isinf(delta) else f"+-{100 * delta:g} %")
            bounds = None
            if math.isfinite(delta):
                bounds = {n: (result.params[n] * (1 - delta), result.params[n] * (1 + delta)) for n in self.template.free}
            try:
                # fixed stiffnesses: the orbit alone (a lift bound the exact orbit misses by the
                # discretization error would make that NLP infeasible; L is checked below)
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
            over = [a for a, b in self.amplitude_bounds.items() if r.amplitudes.get(a, 0.0) > b * (1 + slack)]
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
                return r, v, "; ".join(notes)
            notes.append(f"{tag}: {v.verdict}")
        return None, None, "; ".join(notes)


def solvers_from_spec(spec: ModelSpec, options: StiffnessOptions, template: StiffnessProblem) -> StartSolvers:
    """A worker's :class:`StartSolvers`, its model rebuilt from ``spec`` (deterministic: the caller's model)."""
    return StartSolvers(spec.build(), options, template)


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
    bounds : dict, optional
        Stiffness bounds (Table III by default).
    k_d_fixed : float
        k_d of category A [-].
    """

    def __init__(self, category: str, model: Model | None = None, options: StiffnessOptions | None = None,
                 min_lift: float = 1.0, bounds: dict | None = None, k_d_fixed: float = K_D_CATEGORY_A):
        tic = time.perf_counter()
        self.template = StiffnessProblem(category, C_IN_DEFAULT[0], bounds=dict(bounds or TABLE_III_BOUNDS),
                                         min_lift=float(min_lift), k_d_fixed=float(k_d_fixed))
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
            self.scanner, self.scan_scheme = self._build_scanner()
            self._scan_fallback = None
            self._verify_s = 0.0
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

    def _build_scanner(self):
        """The scan's simulator and the scheme it runs ("rk4", "rk4 (CasADi VM)" or "cvodes")."""
        o = self.options
        sh = ShootingOptions(n_wingbeats=o.scan_wingbeats, n_average=o.scan_average,
                             samples_per_wingbeat=SCAN_SAMPLES_PER_WINGBEAT, analysis=o.analysis)
        if o.scan_scheme in ("auto", "rk4"):
            steps = o.scan_rk4_steps_per_wingbeat // SCAN_SAMPLES_PER_WINGBEAT
            try:
                sim = SweepSimulator(self.model, SweepOptions(scheme="rk4", steps_per_sample=steps, shooting=sh,
                                                              compile="always" if o.scan_scheme == "auto" else "auto"))
                return sim, "rk4" if sim.compiled else "rk4 (CasADi VM)"
            except RuntimeError:
                if o.scan_scheme == "rk4":
                    raise
        return Simulator(self.model, sh), "cvodes"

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

    # --- starts -------------------------------------------------------------------------
    def scan(self, C_in: float) -> list[dict]:
        """Coarse shooting scan over the free stiffnesses at ``C_in``: one dict per point."""
        free = self.template.free
        axes = [self.options.scan[n] for n in free]
        rows = []
        for vals in itertools.product(*axes):
            params = self.template.full_params(dict(zip(free, vals)))
            params["C_in"] = float(C_in)
            res = self.scan_run(params)
            rows.append(dict(params=params, result=res, L=res.L if res.success else -math.inf,
                             PL=res.PL if res.success else -math.inf,
                             amp_ok=res.success and max(res.stroke_amp, res.rotation_amp, res.deviation_amp)
                             <= self.options.amplitude_bound))
        return rows

    def scan_run(self, params: dict):
        """One scan transient; where fixed-step RK4 fails (e.g. blows up on category A's stiff
        k_d = 5e4 at paper-implied amplitudes) it is rerun by CVODES, whose steps adapt."""
        res = self.scanner.run(**params)
        if res.success or self.scan_scheme == "cvodes":
            return res
        if self._scan_fallback is None:
            o = self.options
            self._scan_fallback = Simulator(self.model, ShootingOptions(
                n_wingbeats=o.scan_wingbeats, n_average=o.scan_average, samples_per_wingbeat=SCAN_SAMPLES_PER_WINGBEAT,
                analysis=o.analysis))
        return self._scan_fallback.run(**params)

    def _start_params(self, values: dict, C_in: float) -> dict:
        p = self.template.full_params({n: values[n] for n in self.template.free})
        p["C_in"] = float(C_in)
        return p

    def _attempts(self, starts: list[tuple]) -> list[Attempt]:
        """Run ``(objective, params, guess, start name)`` starts side by side (``options.workers``)."""
        return self._side.run([("attempt", s) for s in starts])

    # --- the optimization ---------------------------------------------------------------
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
            Row name (default A1..B6 for the paper's C_in, else e.g. ``B@C_in=40``).
        check : bool
            Verify candidates (stable with ``stability_margin``, reached from rest within
            ``transient_rtol``) and keep the best that passes, with recovery starts when none
            does; then the Fourier analysis. False: the best converged start, unverified
            (its message says so).
        fresh : bool
            Run the R3 and coarse-scan starts (False: only continuation and ``prior``).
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
        self._verify_s = 0.0  # this call's verification time, counted as checking, not optimizing
        guesses = []
        if fresh:
            r3 = self._start_params(R3_STIFFNESS, C)
            scan = self.scan(C)
            best_l = max(scan, key=lambda r: r["L"] if r["amp_ok"] else -math.inf)
            feas = [r for r in scan if r["amp_ok"] and r["L"] >= self.min_lift]
            best_pl = max(feas, key=lambda r: r["PL"]) if feas else best_l
            sim_r3 = self.scan_run(r3)
            if sim_r3.success:
                guesses.append(("R3", r3, sim_r3))
            if best_l["result"].success:
                guesses.append(("scan", best_l["params"], best_l["result"]))

        # phase 1: the best attainable L under the same bounds
        attempts = [a for a in prior if a.objective == "max_L"]
        starts = [("max_L", params, sim.last_cycles(1), name) for name, params, sim in guesses]
        for prev in previous:
            prev_l = prev.extra.get("max_L_result")
            if isinstance(prev_l, PeriodicResult) and prev_l.success:
                starts.append(("max_L", {**prev_l.params, "C_in": C}, prev_l, f"continuation({prev.C_in:g})"))
        attempts += self._attempts(starts)
        if not any(a.success for a in attempts):
            return self._failed(problem, case, "failed: no max-L start converged: "
                                + "; ".join(f"{a.start}: {a.result.status}" for a in attempts), attempts, tic)
        best_lift, attempts = self._best("max_L", attempts, C, check)
        if best_lift is None:
            return self._failed(problem, case, "failed: no max-L orbit passed the checks: "
                                + self._verdicts(attempts, "max_L"), attempts, tic)
        max_L = best_lift.result.L

        if max_L < self.min_lift:
            res = self._result(problem, case, best_lift, attempts, "max_L", tic, check)
            verified = " verified" if check else ""
            res.status = f"infeasible: max L = {max_L:.4g} < {self.min_lift:g}"
            res.message = (f"best attainable L over the{verified} max-L orbits is {max_L:.6g} (stiffnesses and "
                           f"kinematics of that point reported); L >= {self.min_lift:g} needs a larger C_in; "
                           + res.message)
            res.extra["max_L_result"] = best_lift.result
            res.extra["max_L"] = max_L
            if refine:
                self.refine([res])
            return res

        # phase 2: max PL subject to L >= min_lift, from every start and from the max-L point
        pl_attempts = [a for a in prior if a.objective == "max_PL"]
        starts = []
        if fresh:
            if sim_r3.success:
                starts.append(("max_PL", r3, sim_r3.last_cycles(1), "R3"))
            if best_pl["result"].success:
                pp = best_pl["params"]
                starts.append(("max_PL", pp, best_pl["result"].last_cycles(1), "scan"))
        lr = best_lift.result
        if not any(a is best_lift for a in prior):
            starts.append(("max_PL", lr.params, (lr.t[:-1], lr.x[:, :-1]), "max-L point"))
        for prev in previous:
            prev_pl = prev.extra.get("periodic")
            if isinstance(prev_pl, PeriodicResult) and prev_pl.success and prev.status == "ok":
                starts.append(("max_PL", {**prev_pl.params, "C_in": C}, prev_pl, f"continuation({prev.C_in:g})"))
        attempts += pl_attempts + self._attempts(starts)
        best, attempts = self._best("max_PL", attempts, C, check)
        if best is None:
            res = self._result(problem, case, best_lift, attempts, "max_L", tic, check)
            pl = [a for a in attempts if a.objective == "max_PL"]
            if not any(a.success and a.result.L >= self.min_lift - 1e-6 for a in pl):
                why = "no max-PL start converged"
            else:
                why = "no max-PL orbit passed the checks"
            res.status = f"failed: {why} although max L = {max_L:.4g} >= {self.min_lift:g}: " + \
                self._verdicts(attempts, "max_PL")
            res.extra["max_L_result"], res.extra["max_L"] = lr, max_L
            return res
        res = self._result(problem, case, best, attempts, "max_PL", tic, check)
        res.extra["max_L_result"], res.extra["max_L"] = lr, max_L
        if refine:
            self.refine([res])
        return res

    def _feasible(self, objective: str, a: Attempt) -> bool:
        return a.success and (objective == "max_L" or a.result.L >= self.min_lift - 1e-6)

    def _best(self, objective: str, attempts: list[Attempt], C: float, check: bool):
        """The best converged ``objective`` attempt that passes the checks, and the attempts.

        Candidates are verified best first (``_pick``); when none passes, up to
        ``recovery_starts`` new starts are run (``_recovery``) and verified in turn. Without
        ``check`` the best converged one, unverified.
        """
        key = "PL" if objective == "max_PL" else "L"

        def ranked():
            c = [a for a in attempts if a.objective == objective and self._feasible(objective, a)]
            return sorted(c, key=lambda a: -getattr(a.result, key))

        if not check:
            r = ranked()
            return (r[0] if r else None), attempts
        best = self._pick(objective, ranked())
        if best is None and self.options.recovery_starts:
            starts = self._recovery(objective, ranked(), C)
            if starts:
                attempts = attempts + self._attempts(starts)
                best = self._pick(objective, ranked())
        return best, attempts

    def _same(self, a: Attempt, b: Attempt, key: str) -> bool:
        gaps = [relative_gap(getattr(a.result, key), getattr(b.result, key))]
        gaps += [relative_gap(a.result.params[n], b.result.params[n]) for n in self.template.free]
        return max(gaps) <= self.options.agree_tol

    def _pick(self, objective: str, ranked: list[Attempt]) -> Attempt | None:
        """The first of ``ranked`` that passes the checks; each is verified once (twins share a
        verdict), up to one per process side by side."""
        key = "PL" if objective == "max_PL" else "L"
        batch_size = max(1, self.n_workers + 1)
        for i, a in enumerate(ranked):
            if a.verification is None:
                twin = next((b for b in ranked[:i] if b.verification is not None and self._same(a, b, key)), None)
                if twin is not None:
                    a.verification = twin.verification
                else:
                    batch = [b for b in ranked[i:] if b.verification is None][:batch_size]
                    t_verify = time.perf_counter()
                    for b, v in zip(batch, self._side.run([("verify", (objective, b.result)) for b in batch])):
                        b.verification = v
                    self._verify_s += time.perf_counter() - t_verify
            if a.verification.accepted:
                return a
        return None

    def _recovery(self, objective: str, rejected: list[Attempt], C: float) -> list[tuple]:
        """New starts when no candidate passed: the stable orbits the transients reached at the
        rejected candidates' stiffnesses, and (k_d free) a deviation-suppressed start."""
        starts, seen = [], []
        for a in rejected:
            tr = a.verification.transient if a.verification is not None else None
            if tr is None or not tr.success or any(self._same(a, b, "L") for b in seen):
                continue
            seen.append(a)
            starts.append((objective, dict(a.result.params), tr.last_cycles(1), f"stable-branch({a.start})"))
            if len(starts) >= self.options.recovery_starts:
                break
        if "k_d" in self.template.free:
            p = self._start_params({**R3_STIFFNESS, "k_d": self.template.bounds["k_d"][1]}, C)
            sim = self.scan_run(p)
            if sim.success:
                starts.append((objective, p, sim.last_cycles(1), "stiff-deviation"))
        return starts

    @staticmethod
    def _verdicts(attempts: list[Attempt], objective: str) -> str:
        return "; ".join(f"{a.start}: {a.verdict or a.result.status}" for a in attempts if a.objective == objective)

    def _agreement(self, best: PeriodicResult, attempts: list[Attempt], objective: str) -> str:
        key = "PL" if objective == "max_PL" else "L"
        same = [a for a in attempts if a.objective == objective]
        agree = 0
        for a in same:
            if not a.success:
                continue
            r = a.result
            gaps = [relative_gap(getattr(r, key), getattr(best, key))]
            gaps += [relative_gap(r.params[n], best.params[n]) for n in self.template.free]
            agree += max(gaps) <= self.options.agree_tol
        names = ",".join(a.start + ("" if a.success else "(failed)") for a in same)
        return f"{agree}/{len(same)} agree to {self.options.agree_tol:g} ({objective}: {names})"

    def _failed(self, problem, case, status, attempts, tic) -> OptimumResult:
        wall = time.perf_counter() - tic
        return OptimumResult(case=case, category=problem.category, C_in=float(problem.C_in), method=METHOD,
                             status=status, starts=f"0/{len(attempts)}", solve_s=wall,
                             n_evaluations=len(attempts), message=status,
                             extra=dict(attempts=attempts, optimize_s=wall, check_s=0.0,
                                        scan_scheme=self.scan_scheme, rejected=_rejected(attempts)))

    def _result(self, problem, case, winner: Attempt, attempts, objective, tic, check) -> OptimumResult:
        best = winner.result
        p = best.params
        res = OptimumResult(case=case, category=problem.category, C_in=float(problem.C_in), method=METHOD,
                            status="ok", k_s=p["k_s"], k_r=p["k_r"], k_d=p["k_d"], PL=best.PL, L=best.L,
                            stroke_amp_deg=math.degrees(best.amplitudes["phi"]),
                            rotation_amp_deg=math.degrees(best.amplitudes["psi"]),
                            deviation_amp_deg=math.degrees(best.amplitudes["theta"]),
                            starts=self._agreement(best, attempts, objective), n_evaluations=len(attempts),
                            history=[(a.start, a.objective, a.result.status, a.result.L, a.result.PL, a.verdict)
                                     for a in attempts])
        lift_active = objective == "max_PL" and best.L - self.min_lift <= self.options.lift_active_tol
        res.extra = dict(periodic=best, attempts=attempts, objective=objective, lift_active=lift_active,
                         ipopt_status=best.solver_status, iterations=best.iterations, best_start=winner.start,
                         amplitude_constraints=winner.amplitude_constraints, rejected=_rejected(attempts),
                         mesh=describe_transcription(best.transcription), refined=False)
        res.message = (f"{objective}: best from start '{winner.start}', Ipopt {best.solver_status} in {best.iterations} "
                       f"iterations; amplitude constraints {winner.amplitude_constraints}")
        n_rej = len(res.extra["rejected"])
        if n_rej:
            res.message += f"; {n_rej} better candidate(s) rejected by the checks"
        res.extra["scan_scheme"] = self.scan_scheme
        t_check = time.perf_counter()
        verify_s = self._verify_s if check else 0.0
        # verifying candidates happens while selecting, but it is checking work, not optimizing
        res.extra["optimize_s"] = t_check - tic - verify_s
        res.extra["check_s"] = verify_s
        if check:
            self._fill_checks(res, winner, objective)
            res.extra["check_s"] = verify_s + time.perf_counter() - t_check
        else:
            res.message += "; NOT verified (check=False)"
        res.solve_s = time.perf_counter() - tic
        return res

    def check_result(self, res: OptimumResult) -> OptimumResult:
        """Verify (stability, transient) and analyse a result made with ``check=False``.

        A result that fails the checks gets status "failed: ..." with the verdict.
        """
        best = res.extra.get("periodic")
        if best is None:
            return res
        tic = time.perf_counter()
        objective = res.extra.get("objective")
        winner = next((a for a in res.extra.get("attempts", ()) if a.result is best), None) \
            or Attempt("given", objective, best)
        if winner.verification is None:
            winner.verification = self.solvers.verify(objective, best)
        self._fill_checks(res, winner, objective)
        if not winner.verification.accepted and res.status == "ok":
            res.status = f"failed: the optimum did not pass the checks ({winner.verdict})"
        dt = time.perf_counter() - tic
        res.solve_s += dt
        res.extra["check_s"] = res.extra.get("check_s", 0.0) + dt
        return res

    def _fill_checks(self, res: OptimumResult, winner: Attempt, objective: str):
        """The winner's verification (Floquet, transient, residual) and its Fourier analysis, into ``res``."""
        v = winner.verification
        best = winner.result
        if v is None:
            v = winner.verification = self.solvers.verify(objective, best)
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

    # --- accuracy: the reported orbit re-solved by shooting ---------------------------
    def refine(self, results) -> list[OptimumResult]:
        """Re-solve verified optima (and max-L points of infeasible rows) by CVODES shooting.

        Each result whose shooting optimum passes the same checks (stable, reached from rest,
        periodicity residual <= ``refine_tol``) takes its numbers, orbit and Fourier column;
        otherwise it keeps the collocation numbers and its message says why. Side by side
        over ``workers``. ``extra["refined"]``, ``extra["mesh"]`` and
        ``extra["periodicity_residual"]`` say which orbit is reported.
        """
        results = list(results)
        todo = [r for r in results if isinstance(r.extra.get("periodic"), PeriodicResult)
                and r.extra.get("verification") is not None and r.extra["verification"].accepted
                and not r.extra.get("refined")]
        if not todo:
            return results
        tic = time.perf_counter()
        # shooting nodes cannot carry the amplitude bounds: where the accepted optimum needed
        # them, only its exact orbit at fixed stiffnesses is computed
        outs = self._side.run([("refine", (r.extra["objective"], r.extra["periodic"],
                                           (0.0,) if str(r.extra.get("amplitude_constraints", "")).startswith("enforced")
                                           else None, r.extra["verification"].transient)) for r in todo])
        share = (time.perf_counter() - tic) / len(todo)
        o = self.options
        for res, (pr, v, why) in zip(todo, outs):
            res.solve_s += share
            res.extra["refine_s"] = share
            res.extra["check_s"] = res.extra.get("check_s", 0.0) + share  # accuracy work, not optimizing
            if pr is None or v is None or not v.accepted:
                res.message += (f"; shooting refinement not used ({why}): collocation orbit reported, periodicity "
                                f"residual {res.extra.get('periodicity_residual', math.nan):.2g}"
                                f"{'' if res.extra.get('periodicity_residual', math.inf) <= o.refine_tol else f' > {o.refine_tol:g}'}")
                continue
            old = res.extra["periodic"]
            res.extra["collocation"] = dict(PL=res.PL, L=res.L, k_s=res.k_s, k_r=res.k_r, k_d=res.k_d,
                                            residual=res.extra.get("periodicity_residual"), result=old)
            p = pr.params
            res.k_s, res.k_r, res.k_d, res.PL, res.L = p["k_s"], p["k_r"], p["k_d"], pr.PL, pr.L
            res.stroke_amp_deg = math.degrees(pr.amplitudes["phi"])
            res.rotation_amp_deg = math.degrees(pr.amplitudes["psi"])
            res.deviation_amp_deg = math.degrees(pr.amplitudes["theta"])
            res.stable, res.max_floquet_modulus = bool(v.floquet.stable), float(v.floquet.max_modulus)
            res.L_transient, res.PL_transient = v.transient.L, v.transient.PL
            # "periodic" stays the collocation orbit: continuation starts warm-start from it
            res.extra.update(refined_periodic=pr, verification=v, floquet=v.floquet, transient=v.transient,
                             periodicity_residual=v.residual, refined=True, mesh=describe_transcription(pr.transcription),
                             lift_active=res.extra.get("objective") == "max_PL"
                             and pr.L - self.min_lift <= o.lift_active_tol)
            if res.extra.get("objective") == "max_L" and "max_L" in res.extra:
                res.extra["max_L"] = pr.L
            res.extra["fourier"] = fourier_table(pr.t[:-1], pr.x[:, :-1], o.analysis.fourier_basis,
                                                 o.analysis.deviation_phase, o.n_harmonics)
            gap = relative_gap(pr.PL, res.extra["collocation"]["PL"])
            res.extra["refine_trust"] = pr.message
            res.message += (f"; refined by shooting ({pr.message}, {pr.iterations} iterations): PL changed by "
                            f"{100 * gap:.2g} %, periodicity residual {v.residual:.2g}")
        return results

    # --- where L = min_lift becomes attainable ------------------------------------------
    def lift_threshold(self, C_start: float, target: float | None = None, start: OptimumResult | None = None,
                       progress=None) -> ThresholdResult:
        """Smallest C_in with max L >= ``target`` (default min_lift), by max-L continuation.

        C_in grows by ``threshold_growth`` from ``C_start`` (each max-L solve warm-started
        from the previous one) until max L >= target (or shrinks until max L < target when
        it is reached at ``C_start``), then the bracket is bisected down to
        ``threshold_rtol``; every solve continues from the bracket's ends (and from a cold R3
        start when max L would fall below a smaller C_in's). Max L is a local optimum from
        these starts: the threshold is an upper bound on the true one.
        """
        o = self.options
        target = self.min_lift if target is None else float(target)
        say = progress or (lambda line: None)
        path = []
        prev = start.extra.get("max_L_result") if start is not None else None

        def solve(C, *warms):
            # continue from every neighbour; max L should not fall as C_in grows, so a drop
            # below a smaller C_in's max L means a lost basin: then also try a cold R3 start
            warms = [w for w in warms if isinstance(w, PeriodicResult) and w.success]
            tries = [a.result for a in self._attempts([("max_L", {**w.params, "C_in": C}, w, "continuation")
                                                        for w in warms])]
            ok = [r for r in tries if r.success]
            floor = max((w.L for w in warms if w.params["C_in"] < C), default=-math.inf)
            if not ok or max(r.L for r in ok) < floor:
                tries += [a.result for a in self._attempts([("max_L", self._start_params(R3_STIFFNESS, C), "shooting",
                                                             "R3")])]
                ok = [r for r in tries if r.success]
            return max(ok, key=lambda r: r.L) if ok else tries[-1]

        C = float(C_start)
        if isinstance(prev, PeriodicResult) and prev.success and math.isclose(prev.params["C_in"], C):
            r = prev  # the optimizer's own max-L point at this C_in (re-solving may change basin)
        else:
            r = solve(C, prev)
        path.append((C, r.L, r.status))
        say(f"threshold: C_in = {C:.5g}: max L = {r.L:.4g} ({r.status})")
        if not r.success:
            return ThresholdResult(math.nan, (math.nan, math.nan), target, tuple(path), f"failed at C_in = {C:g}")
        lo, lo_r, hi, hi_r = None, None, None, None
        if r.L >= target:
            hi, hi_r = C, r
        else:
            lo, lo_r = C, r
            while hi is None:
                C = C * o.threshold_growth
                if C > o.threshold_c_max:
                    return ThresholdResult(math.nan, (lo, math.nan), target, tuple(path),
                                           f"max L < {target:g} up to C_in = {o.threshold_c_max:g}")
                r = solve(C, lo_r)
                path.append((C, r.L, r.status))
                say(f"threshold: C_in = {C:.5g}: max L = {r.L:.4g} ({r.status})")
                if not r.success:
                    return ThresholdResult(math.nan, (lo, math.nan), target, tuple(path), f"failed at C_in = {C:g}")
                if r.L >= target:
                    hi, hi_r = C, r
                else:
                    lo, lo_r = C, r
        while lo is None:
            # feasible at the start: walk down instead
            C = C / o.threshold_growth
            if C < o.threshold_c_min:
                return ThresholdResult(hi, (math.nan, hi), target, tuple(path),
                                       f"max L >= {target:g} down to C_in = {hi:g}",
                                       hi_r.params["k_s"], hi_r.params["k_r"], hi_r.params["k_d"])
            r = solve(C, hi_r)
            path.append((C, r.L, r.status))
            say(f"threshold: C_in = {C:.5g}: max L = {r.L:.4g} ({r.status})")
            if not r.success:
                return ThresholdResult(math.nan, (math.nan, hi), target, tuple(path), f"failed at C_in = {C:g}")
            if r.L >= target:
                hi, hi_r = C, r
            else:
                lo, lo_r = C, r
        while (hi - lo) > o.threshold_rtol * hi:
            C = 0.5 * (lo + hi)
            r = solve(C, lo_r, hi_r)
            path.append((C, r.L, r.status))
            if not r.success:
                break
            if r.L >= target:
                hi, hi_r = C, r
            else:
                lo, lo_r = C, r
        say(f"threshold: max L = {target:g} between C_in = {lo:.5g} and {hi:.5g}")
        return ThresholdResult(hi, (lo, hi), target, tuple(path), "ok",
                               hi_r.params["k_s"], hi_r.params["k_r"], hi_r.params["k_d"])


def optimize_category(optimizer: StiffnessOptimizer, c_ins, progress=None, check: bool = True) -> list[OptimumResult]:
    """Optimize every C_in in order, each continued from the previous one; failures are kept.

    Then a backward pass (a basin found at a larger C_in may be better at a smaller one), and
    finally the shooting refinement of every verified row (``StiffnessOptions.refine``),
    side by side. ``progress(line)`` is called after each C_in and each improvement.
    """
    say = progress or (lambda line: None)
    out, prev = [], None
    c_ins = [float(c) for c in c_ins]

    def line(res):
        n_rej = len(res.extra.get("rejected", ()))
        return (f"{res.case} C_in = {res.C_in:g}: {res.status}; k_s = {res.k_s:.4g}, k_r = {res.k_r:.4g}, "
                f"k_d = {res.k_d:.4g}, PL = {res.PL:.4g}, L = {res.L:.4g} (transient L = {res.L_transient:.4g}, "
                f"PL = {res.PL_transient:.4g}), max |mu| = {res.max_floquet_modulus:.3g}, "
                f"{n_rej} candidate(s) rejected, starts {res.starts}, {res.solve_s:.1f} s")

    for C in c_ins:
        try:
            res = optimizer.optimize(optimizer.problem(C), previous=prev, check=check, refine=False)
        except (RuntimeError, ValueError) as err:
            p = optimizer.problem(C)
            res = OptimumResult(case=p.default_case, category=p.category, C_in=float(C), method=METHOD,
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
        if better(cand, cur):
            cand.solve_s += cur.solve_s
            _add_times(cand, cur)
            out[i] = cand
            say("improved by backward continuation: " + line(cand))
        else:
            cur.solve_s += cand.solve_s
            _add_times(cur, cand)
            kept = {id(a) for a in cur.extra["attempts"]}
            # the rejected pass's Ipopt work, so the iteration count matches the wall time
            cur.extra["backward_iterations"] = sum(a.result.iterations for a in cand.extra.get("attempts", ())
                                                   if id(a) not in kept)
            if cand.status == cur.status:
                cur.starts = cand.starts  # the same best, with the backward start counted
    if check and optimizer.options.refine != "none":
        say(f"refining {sum(r.extra.get('periodic') is not None for r in out)} orbit(s) by CVODES shooting ...")
        optimizer.refine(out)
        for r in out:
            if r.extra.get("refined"):
                say(f"{r.case}: refined: PL = {r.PL:.6g}, L = {r.L:.6g}, periodicity residual "
                    f"{r.extra['periodicity_residual']:.2g}, max |mu| = {r.max_floquet_modulus:.3g}")
            elif r.extra.get("periodic") is not None:
                say(f"{r.case}: not refined ({r.message.rsplit('; ', 1)[-1]})")
    return out


def _rejected(attempts) -> list[dict]:
    """Every candidate that was verified and rejected: start, objective, L, PL and why."""
    return [dict(start=a.start, objective=a.objective, L=a.result.L, PL=a.result.PL,
                 params={n: a.result.params.get(n) for n in PARAM_NAMES[:3]}, why=a.verdict)
            for a in attempts if a.verification is not None and not a.verification.accepted]


def _add_times(into: OptimumResult, other: OptimumResult):
    """Add ``other``'s optimize_s and check_s to ``into``'s (their solve_s is added by the caller)."""
    for k in ("optimize_s", "check_s"):
        into.extra[k] = into.extra.get(k, 0.0) + other.extra.get(k, 0.0)


def better(new: OptimumResult, old: OptimumResult, rtol: float = 1e-9) -> bool:
    """Whether ``new`` beats ``old``: feasible over not, then higher PL; both infeasible: higher max L."""
    if new.status == "ok":
        return old.status != "ok" or new.PL > old.PL * (1 + rtol)
    if new.status.startswith("infeasible") and old.status.startswith("infeasible"):
        return new.extra.get("max_L", -math.inf) > old.extra.get("max_L", -math.inf) * (1 + rtol)
    return False
