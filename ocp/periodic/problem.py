"""Periodic wingbeats as an NLP: one wingbeat with x(0) = x(1), solved by Ipopt.

API in five lines::

    from ocp.periodic.problem import PeriodicProblem
    from ocp.periodic.collocation import Collocation
    solver = PeriodicProblem(model).transcribe(Collocation(n_intervals=40, degree=4))  # built once
    res = solver.solve(k_s=33.92, k_r=8, k_d=1410, C_in=21)          # guess="shooting" by default
    res2 = solver.solve(k_s=33.92, k_r=8.2, k_d=1410, C_in=21, guess=res)   # warm start
    res.success, res.status, res.L, res.PL, res.periodicity_residual, res.floquet.stable

Collocation converges at first order on the paper-implied strokes (CVODES residual ~1e-3..1e-2);
``refine_by_shooting(model, res)`` re-solves the same orbit by CVODES single shooting, warm-started
from it, to a residual <= 1e-6 and says in a note whether it kept the shooting cycle and why.

The drive fixes the period (one wingbeat), so no phase condition is needed. By default the
collocation mesh starts at a stroke reversal (``res.t0``, a mesh node; see
:mod:`ocp.periodic.collocation`), the trajectory ``res.x`` is reported on a uniform grid over [0, 1],
and every check (periodicity residual, Floquet) integrates from that node with CVODES. The problem
(:class:`PeriodicProblem`) says what is free, constrained and optimized; the transcription
(:class:`ocp.periodic.collocation.Collocation`, :class:`ocp.periodic.multiple_shooting.MultipleShooting`) says
how the ODE is discretized, like rockit's ``ocp.method(...)``. ``transcribe`` builds the NLP
solver ONCE: every coefficient that is not ``free`` is an NLP parameter, so sweeps and
warm starts reuse it.

For the stiffness optimizer::

    problem = PeriodicProblem(model, free=("k_s", "k_r"), bounds={"k_s": (20, 200), "k_r": (2, 50)},
                              objective="max_PL", min_L=1.0,
                              amplitude_bounds={"phi": pi/2, "psi": pi/2, "theta": pi/2},
                              amplitude_mode="half_peak_to_peak")   # or "pointwise": |angle| <= b
    solver = problem.transcribe(Collocation(40, 4))
    res = solver.solve(k_s=33.92, k_r=8, k_d=50000, C_in=21)   # free values = initial guesses
    res.params["k_s"]                                          # optimal value

Lifted variables inside the NLP (``solver.w`` names): ``mean_lift`` (cycle mean of the
simulated wing's lift in units of the body weight) and ``mean_power`` (mean input power
in units of weight x 1 m/s), tied to the collocation quadratures, so that
``L = lift_wings * mean_lift`` and ``PL = mean_lift / mean_power`` [s/m] are sparse. With
``amplitude_mode="half_peak_to_peak"`` there are also ``max_<angle>`` / ``min_<angle>``.
``objective`` is "feasibility" (0), "max_PL", "max_L", or a callable ``f(sym) -> SX``;
``constraints`` is a sequence of callables ``c(sym) -> (expr, lb, ub)`` where ``sym`` is a
dict of symbols: ``L, PL, mean_lift, mean_power, k_s, k_r, k_d, C_in, x0, points`` (6 x M
states at every transcription point) and the max/min variables when present.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from dynamics import Model, build_model
from dynamics.equations import PARAM_NAMES, STATE_NAMES

from ocp.analysis import Analysis
from ocp.interrupt import interruptible, reraise_interrupt
from ocp.threads import one_thread
from ocp.periodic.floquet import FloquetResult, OnePeriod
from ocp.verification import REFINE_TOL
from ocp.packing import NamedVector
from ocp.simulate.shooting import (ShootingOptions, Simulator, check_params, motion_outcome, outside_range,
                                   undefined_pl_reason)

ANGLES = {"phi": 0, "theta": 1, "psi": 2}
"""Angle name -> state row."""
OBJECTIVES = ("feasibility", "max_PL", "max_L")
AMPLITUDE_MODES = ("pointwise", "half_peak_to_peak")
GUESSES = ("shooting", "harmonic")
POWER_VELOCITY = 1.0
"""m/s: mean power is scaled by weight x this velocity, so that PL = mean_lift/mean_power in s/m."""


@dataclass(frozen=True)
class SolverOptions:
    """Ipopt and check settings of a periodic solver.

    Attributes
    ----------
    hessian : {"exact", "limited-memory"}
        Ipopt's ``hessian_approximation``.
    tol : float
        Ipopt ``tol`` and ``constr_viol_tol`` (the collocation equations are in rad per
        wingbeat, so this is the defect of the discrete ODE).
    max_iter : int
    print_level : int
        Ipopt print level (0: silent).
    warm_start_multipliers : bool
        Ipopt ``warm_start_init_point``: reuse the multipliers of a previous result given as
        ``guess`` (useful with an objective; a feasibility solve has none).
    check_rtol : float
        CVODES tolerance of the periodicity check and the monodromy matrix.
    n_grid : int
        Intervals of the uniform output grid over the wingbeat.
    guess_wingbeats : int
        Wingbeats of the transient from rest used by ``guess="shooting"``.
    mumps_pivot_order : int
        Ipopt's ``mumps_pivot_order``, the fill-reducing ordering of the KKT factorization:
        5 = METIS (default), 0 = AMD, 7 = MUMPS's automatic choice (Ipopt's default). Only the
        speed changes, not the iterates: on the stiffness NLPs (650 variables) METIS took the
        same iterations and ~20 % less time than 7 in category A (one optimization at C_in = 17,
        21, 27: 0.58-0.70 s against 0.78-0.86 s), and the same time in category B.
    ipopt : dict
        Any further Ipopt options (name -> value).
    cache_dir : str, optional
        Keep the built Ipopt solver in this folder and load it from there next time
        (:class:`ocp.cache.NLPCache`: keyed by the NLP's graph and options, never stale);
        ``""`` for the default folder (``$WINGBEAT_CACHE`` or ``~/.cache/wingbeat/nlp``);
        None (default) builds every time.
    jit : bool
        Generate C for the NLP's functions (objective, constraints, their derivatives) and
        compile them with the system compiler (CasADi ``jit``, compiler "shell") instead of
        evaluating them in CasADi's virtual machine. Default False, measured by
        ``benchmarks/bench_jit.py`` (category B at C_in = 21, 2 shared cores, gcc -O1): the
        same optimum to the last digit, Ipopt 2.98 s against the VM's 2.32 s (0.78x, no gain:
        the exact-Hessian SX graph evaluates as fast in the VM), and ~5 min of compiling
        against a 7.5 s build. The compile is paid at every build (a jitted solver is not kept
        by ``cache_dir``, which then must be None).
    jit_flags : tuple of str
        Compiler flags of ``jit``.
    """

    hessian: str = "exact"
    tol: float = 1e-10
    max_iter: int = 300
    print_level: int = 0
    warm_start_multipliers: bool = False
    check_rtol: float = 1e-10
    n_grid: int = 100
    guess_wingbeats: int = 40
    mumps_pivot_order: int = 5
    ipopt: dict = field(default_factory=dict)
    cache_dir: str | None = None
    jit: bool = False
    jit_flags: tuple = ("-O1",)

    def __post_init__(self):
        if self.jit and self.cache_dir is not None:
            raise ValueError("SolverOptions: jit=True compiles the solver at every build and cannot be kept by "
                             "cache_dir; set cache_dir=None (or jit=False)")
        if self.hessian not in ("exact", "limited-memory"):
            raise ValueError(f"SolverOptions.hessian must be 'exact' or 'limited-memory', got {self.hessian!r}")
        for name in ("tol", "check_rtol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SolverOptions.{name} must be positive, got {v!r}")
        for name in ("max_iter", "n_grid", "guess_wingbeats"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"SolverOptions.{name} must be a positive integer, got {v!r}")
        if self.mumps_pivot_order not in range(8):
            raise ValueError(f"SolverOptions.mumps_pivot_order must be an integer 0..7, got {self.mumps_pivot_order!r}")

    def ipopt_options(self) -> dict:
        opts = {"ipopt.print_level": int(self.print_level), "print_time": False,
                "ipopt.tol": self.tol, "ipopt.constr_viol_tol": self.tol,
                "ipopt.max_iter": int(self.max_iter), "ipopt.hessian_approximation": self.hessian,
                "ipopt.sb": "yes", "ipopt.mumps_pivot_order": int(self.mumps_pivot_order)}
        if self.print_level == 0:
            # a failed evaluation (e.g. CVODES giving up on a wild iterate) is Ipopt's to handle:
            # it backtracks; the result's status says whether the solve recovered
            opts["show_eval_warnings"] = False
        if self.jit:
            opts.update({"jit": True, "compiler": "shell",
                         "jit_options": {"flags": list(self.jit_flags), "verbose": False}})
        if self.warm_start_multipliers:
            opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
                         "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9})
        opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v for k, v in self.ipopt.items()})
        return opts

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class PeriodicResult:
    """A periodic wingbeat found by the NLP. Check ``success`` before using the numbers.

    Attributes
    ----------
    status : str
        The project's one status vocabulary (as ``SimulationResult`` and ``OptimumResult``):
        "ok" when ``success``, else "failed: <why>" (Ipopt's return status, a check that
        failed, or the error the solver raised).
    solver_status : str
        Ipopt's own ``return_status`` ("Solve_Succeeded", "Maximum_Iterations_Exceeded", ...),
        or "" when the solver raised.
    success : bool
        Ipopt succeeded, the CVODES check integrated (when checked), the orbit stays inside
        ``ocp.simulate.shooting.MOTION_RANGE`` and every number below is finite.
    in_range : bool
        The orbit is a flapping wing (Ipopt succeeded, finite, checked when asked, inside
        MOTION_RANGE) even where a number derived from it is undefined: PL at C_in = 0 (the
        status then says "failed: PL is not finite (no input power at C_in = 0)"), whose
        motion a prescribed joint may drive (``ocp.prescribed``).
    iterations : int
    solve_s : float
        Wall time of the Ipopt call [s] (the guess and the checks excluded).
    params : dict
        k_s, k_r, k_d, C_in (free ones at their optimum).
    guess : str
        "shooting", "harmonic", "warm" (a previous result) or "given".
    L, PL : float
        Lift-to-weight ratio (Analysis.lift_wings wings) and mean lift / mean input power [s/m].
    mean_lift, mean_power, mean_aero_power : float
        Cycle means [N, W, W] by the transcription's quadrature.
    t : ndarray (N,)
        Uniform grid over one wingbeat [wingbeats], 0..1.
    x : ndarray (6, N)
        The transcription's state on the grid (collocation polynomials / shooting nodes).
    amplitudes : dict
        Half peak-to-peak of phi, theta, psi on the grid [rad].
    extremes : dict
        (min, max) of each angle on the grid [rad].
    periodicity_residual : float
        ``max |x_cvodes(1) - x(0)|`` integrating the found x(0) over one wingbeat [rad, rad/wb].
    trajectory_error : float
        ``max |x_cvodes(t) - x(t)|`` over the grid.
    t0 : float
        Start of the transcription's cycle [wingbeats] (a mesh node; 0 unless the mesh is
        aligned on events). The checks integrate from there.
    x_check : ndarray (6, N)
        The CVODES trajectory on ``t0 + t``.
    floquet : FloquetResult or None
        Multipliers, max modulus and stability of the CVODES orbit through x(0).
    variables : dict
        The decision vector unpacked by name.
    w, lam_g, lam_x : ndarray
        Raw primal and dual solution (for warm starts).
    transcription : dict
        What discretized it.
    """

    status: str
    success: bool = False
    message: str = ""
    iterations: int = 0
    solve_s: float = math.nan
    params: dict = field(default_factory=dict)
    guess: str = ""
    L: float = math.nan
    PL: float = math.nan
    mean_lift: float = math.nan
    mean_power: float = math.nan
    mean_aero_power: float = math.nan
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x: np.ndarray = field(default_factory=lambda: np.zeros((6, 0)))
    amplitudes: dict = field(default_factory=dict)
    extremes: dict = field(default_factory=dict)
    periodicity_residual: float = math.nan
    trajectory_error: float = math.nan
    t0: float = 0.0
    x_check: np.ndarray = field(default_factory=lambda: np.zeros((6, 0)))
    floquet: FloquetResult | None = None
    variables: dict = field(default_factory=dict)
    objective: float = math.nan
    w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lam_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    transcription: dict = field(default_factory=dict)
    ipopt_success: bool = False
    solver_status: str = ""
    in_range: bool = False

    @property
    def x0(self) -> np.ndarray:
        """State at t = 0 (phi, theta, psi [rad], rates [rad per wingbeat])."""
        return self.x[:, 0]

    @property
    def stable(self) -> bool | None:
        return None if self.floquet is None else self.floquet.stable

    @property
    def max_floquet_modulus(self) -> float:
        return math.nan if self.floquet is None else self.floquet.max_modulus

    def summary(self) -> dict:
        """Flat dict of scalars for tables (angles in degrees)."""
        d = dict(self.params)
        d.update(L=self.L, PL=self.PL, mean_lift=self.mean_lift, mean_power=self.mean_power,
                 **{f"{a}_amp_deg": math.degrees(v) for a, v in self.amplitudes.items()},
                 periodicity_residual=self.periodicity_residual, max_floquet_modulus=self.max_floquet_modulus,
                 stable=self.stable, iterations=self.iterations, solve_s=self.solve_s, guess=self.guess,
                 status=self.status, success=self.success)
        return d


class PeriodicProblem:
    """One periodic wingbeat of the model: what is free, constrained and optimized.

    Parameters
    ----------
    model : dynamics.Model, optional
        Defaults to ``build_model()``.
    free : sequence of str
        Coefficients among k_s, k_r, k_d that are decision variables; the others and C_in
        are NLP parameters.
    bounds : dict, optional
        ``name -> (lo, hi)`` for free coefficients (default (0, inf)).
    objective : {"feasibility", "max_PL", "max_L"}, a tuple of them, or callable
        "feasibility": find the orbit (zero objective). A callable gets the symbol dict
        and returns the expression to MINIMIZE. A tuple: one NLP (one build, one cached
        solver) that holds each of them, chosen per solve (``solve(objective=...)``, or
        :meth:`PeriodicSolver.view`) through NLP parameters that weight them; ``min_L`` then
        binds every objective but "max_L" (the best attainable L is what says whether
        ``min_L`` can be met).
    min_L : float, optional
        Constraint L >= min_L.
    amplitude_bounds : dict, optional
        ``angle -> bound [rad]`` for angles among phi, theta, psi.
    amplitude_mode : {"pointwise", "half_peak_to_peak"}
        "pointwise": |angle| <= bound at every transcription point (simple bounds).
        "half_peak_to_peak": (max - min)/2 <= bound with max/min variables bounding the
        angle at every point.
    constraints : sequence of callables
        ``c(sym) -> (expr, lb, ub)``, extra constraints on the symbols.
    options : SolverOptions, optional
    analysis : ocp.analysis.Analysis, optional
        Its ``lift_wings`` counts the wings in L (default ``Analysis()``, two). PL is always
        the ratio of the cycle means here (the NLP's objective).
    """

    def __init__(self, model: Model | None = None, *, free=(), bounds=None, objective="feasibility",
                 min_L=None, amplitude_bounds=None, amplitude_mode="pointwise", constraints=(),
                 options: SolverOptions | None = None, analysis: Analysis | None = None):
        self.model = model or build_model()
        self.analysis = analysis or Analysis()
        free = tuple(free)
        bad = [n for n in free if n not in PARAM_NAMES[:3]]
        if bad:
            raise ValueError(f"free must name stiffnesses among k_s, k_r, k_d, got {bad}")
        if len(set(free)) != len(free):
            raise ValueError(f"free names a coefficient twice: {free}")
        self.free = free
        self.fixed = tuple(n for n in PARAM_NAMES if n not in free)
        self.bounds = {n: (0.0, math.inf) for n in free}
        for n, b in (bounds or {}).items():
            if n not in free:
                raise ValueError(f"bounds given for {n!r}, which is not free (free: {free})")
            lo, hi = float(b[0]), float(b[1])
            if not lo <= hi:
                raise ValueError(f"bounds for {n} must have lo <= hi, got {b}")
            self.bounds[n] = (lo, hi)
        if isinstance(objective, (tuple, list)):
            objective = tuple(objective)
            if not objective or any(o not in OBJECTIVES for o in objective) or len(set(objective)) != len(objective):
                raise ValueError(f"objective as a tuple must name distinct objectives among {OBJECTIVES}, got {objective!r}")
        elif not (callable(objective) or objective in OBJECTIVES):
            raise ValueError(f"objective must be one of {OBJECTIVES}, a tuple of them or a callable, got {objective!r}")
        self.objective = objective
        self.min_L = None if min_L is None else float(min_L)
        self.amplitude_bounds = dict(amplitude_bounds or {})
        for a, b in self.amplitude_bounds.items():
            if a not in ANGLES:
                raise ValueError(f"amplitude_bounds keys must be among {tuple(ANGLES)}, got {a!r}")
            if not (float(b) > 0):
                raise ValueError(f"amplitude bound of {a} must be positive [rad], got {b!r}")
        if amplitude_mode not in AMPLITUDE_MODES:
            raise ValueError(f"amplitude_mode must be one of {AMPLITUDE_MODES}, got {amplitude_mode!r}")
        self.amplitude_mode = amplitude_mode
        self.constraints = tuple(constraints)
        self.options = options or SolverOptions()
        morph = self.model.morphology
        self.lift_scale = morph.weight  # N
        self.power_scale = morph.weight * POWER_VELOCITY  # W
        self.lift_wings = self.analysis.lift_wings

    def transcribe(self, transcription) -> "PeriodicSolver":
        """Build the NLP solver once for this transcription."""
        return PeriodicSolver(self, transcription)


class PeriodicSolver:
    """The NLP of a :class:`PeriodicProblem` under one transcription, built once.

    Attributes
    ----------
    w : NamedVector
        Decision vector layout (``w.names``; transcription blocks, lifted means, free
        stiffnesses, max/min variables).
    par : NamedVector
        NLP parameters (the fixed coefficients).
    constraint_names : list of str
        One name per constraint block, in order.
    build_s : float
        Wall time of the build [s].
    """

    def __init__(self, problem: PeriodicProblem, transcription):
        tic = time.perf_counter()
        self.problem = problem
        self.transcription = transcription
        model = problem.model
        sym_type = getattr(transcription, "sym_type", ca.SX)
        n_x = len(STATE_NAMES)
        w = NamedVector("w")
        transcription.declare(w, n_x)
        w.add("mean_lift")
        w.add("mean_power")
        for n in problem.free:
            w.add(n)
        bounded = list(problem.amplitude_bounds)
        if problem.amplitude_mode == "half_peak_to_peak":
            for a in bounded:
                w.add(f"max_{a}")
                w.add(f"min_{a}")
        par = NamedVector("par")
        for n in problem.fixed:
            par.add(n)
        # a tuple of objectives: one NLP, each weighted by a parameter (one-hot per solve)
        self.objectives = problem.objective if isinstance(problem.objective, tuple) else ()
        if self.objectives:
            par.add("objective_weights", len(self.objectives))
        W = w.symbols(sym_type)
        P = par.symbols(sym_type)
        coef = {n: (W[n] if n in W else P[n]) for n in PARAM_NAMES}
        p = ca.vertcat(*[coef[n] for n in PARAM_NAMES])
        disc = transcription.discretize(model, W, p)
        self.w, self.par, self.disc = w, par, disc

        cons = list(disc.constraints)
        cons.append(("mean_lift", W["mean_lift"] - disc.integrals[0] / problem.lift_scale, 0.0, 0.0))
        cons.append(("mean_power", W["mean_power"] - disc.integrals[1] / problem.power_scale, 0.0, 0.0))
        L = problem.lift_wings * W["mean_lift"]
        PL = W["mean_lift"] / W["mean_power"]
        sym = dict(coef, L=L, PL=PL, mean_lift=W["mean_lift"], mean_power=W["mean_power"],
                   x0=disc.x0, points=disc.points)
        if problem.amplitude_mode == "half_peak_to_peak":
            for a in bounded:
                row = disc.points[ANGLES[a], :].T
                mx, mn = W[f"max_{a}"], W[f"min_{a}"]
                sym[f"max_{a}"], sym[f"min_{a}"] = mx, mn
                cons.append((f"max_{a}", row - mx, -math.inf, 0.0))
                cons.append((f"min_{a}", row - mn, 0.0, math.inf))
                cons.append((f"amplitude_{a}", 0.5 * (mx - mn), 0.0, float(problem.amplitude_bounds[a])))
        if problem.min_L is not None:
            cons.append(("min_L", L, problem.min_L, math.inf))
        for i, c in enumerate(problem.constraints):
            expr, lb, ub = c(sym)
            cons.append((f"extra[{i}]", expr, lb, ub))
        self.symbols = sym

        minimized = {"max_PL": -PL, "max_L": -L, "feasibility": 0}
        if callable(problem.objective):
            f = problem.objective(sym)
        elif self.objectives:
            f = sum(P["objective_weights"][i] * minimized[o] for i, o in enumerate(self.objectives))
        else:
            f = minimized[problem.objective]
        g_parts, lbg, ubg, self._g_slices = [], [], [], {}
        k = 0
        for name, expr, lb, ub in cons:
            expr = ca.vec(expr)
            n = expr.numel()
            g_parts.append(expr)
            lbg.append(np.broadcast_to(np.asarray(lb, float), (n,)))
            ubg.append(np.broadcast_to(np.asarray(ub, float), (n,)))
            self._g_slices[name] = slice(k, k + n)
            k += n
        self.constraint_names = [c[0] for c in cons]
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self.lbx, self.ubx = np.full(w.size, -math.inf), np.full(w.size, math.inf)
        for n in problem.free:
            self.lbx[w.indices(n)], self.ubx[w.indices(n)] = problem.bounds[n]
        for n, v in disc.lbx.items():
            self.lbx[w.indices(n).ravel(order="F")] = v
        for n, v in disc.ubx.items():
            self.ubx[w.indices(n).ravel(order="F")] = v
        if problem.amplitude_mode == "pointwise":
            for a in bounded:
                b = float(problem.amplitude_bounds[a])
                for blk in disc.state_blocks:
                    idx = w.indices(blk)[ANGLES[a], :]
                    self.lbx[idx], self.ubx[idx] = -b, b
        g_all = ca.vertcat(*g_parts)
        nlp = {"x": w.flat, "p": par.flat, "f": f, "g": g_all}
        self._g = ca.Function("g", [w.flat, par.flat], [g_all], ["w", "p"], ["g"])
        self._nlp_shape = (w.size, k)
        ipopt = problem.options.ipopt_options()
        if getattr(transcription, "hessian", None):  # e.g. shooting: CVODES second order is slow
            ipopt["ipopt.hessian_approximation"] = transcription.hessian
        cache_dir = problem.options.cache_dir
        if cache_dir is None:
            self.solver = ca.nlpsol("periodic", "ipopt", nlp, ipopt)
            self.cache_hit = None
        else:
            from ocp.cache import NLPCache
            cache = NLPCache(cache_dir or None)
            self.solver = cache.nlpsol("periodic", nlp, ipopt)
            self.cache_hit = cache.hits == 1
        self._means = ca.Function("means", [w.flat, par.flat], [disc.integrals], ["w", "p"], ["integrals"])
        self._points = ca.Function("points", [w.flat, par.flat], [disc.points], ["w", "p"], ["points"])
        self._checker = None
        self._simulator = None
        self.build_s = time.perf_counter() - tic

    # --- helpers ------------------------------------------------------------------------
    @property
    def n_variables(self) -> int:
        return self._nlp_shape[0]

    @property
    def n_constraints(self) -> int:
        return self._nlp_shape[1]

    def constraint_values(self, result: PeriodicResult, name: str) -> np.ndarray:
        """The values of one named constraint block at a result."""
        if name not in self._g_slices:
            raise KeyError(f"no constraint {name!r}; constraints: {', '.join(self.constraint_names)}")
        g = np.array(self._g(result.w, self._par_values(result.params))).ravel()
        return g[self._g_slices[name]]

    def constraint_multipliers(self, result: PeriodicResult, name: str) -> np.ndarray:
        """Ipopt's multipliers of one named constraint block at a result (CasADi's sign: for a
        maximization, <= 0 on a binding lower bound); empty when the result holds none (a guess,
        a result of another NLP)."""
        if name not in self._g_slices:
            raise KeyError(f"no constraint {name!r}; constraints: {', '.join(self.constraint_names)}")
        lam = np.asarray(result.lam_g, dtype=float).ravel()
        return lam[self._g_slices[name]] if lam.size == self.n_constraints else np.zeros(0)

    def point_extremes(self, result: PeriodicResult) -> dict:
        """(min, max) of each angle over the collocation points of a result [rad].

        These are the points the amplitude constraints and bounds act on (the result's
        ``extremes`` and ``amplitudes`` are taken on its uniform output grid instead).
        """
        pts = np.array(self._points(result.w, self._par_values(result.params)))
        return {a: (float(pts[i].min()), float(pts[i].max())) for a, i in ANGLES.items()}

    def start_state(self, result: PeriodicResult) -> np.ndarray:
        """The state at the result's mesh start ``result.t0`` (a node: where CVODES checks start)."""
        # shooting transcriptions integrate from their nodes, with the coefficients as "_p"
        vals = dict(result.variables, _p=np.array([result.params[n] for n in PARAM_NAMES]))
        return self.disc.trajectory(vals, [result.t0])[:, 0]

    def guess_from_result(self, result: PeriodicResult) -> np.ndarray:
        """Decision vector of this NLP from a result of this or another NLP of the same transcription.

        Entries are matched by name; the max/min variables of half peak-to-peak amplitude
        bounds that ``result`` lacks start at its trajectory's extremes.
        """
        vals = {}
        for n in self.w.names:
            if n in result.variables:
                vals[n] = result.variables[n]
            elif n in result.params:  # a coefficient free here, fixed there
                vals[n] = result.params[n]
            elif n[:4] in ("max_", "min_") and n[4:] in result.extremes:
                vals[n] = result.extremes[n[4:]][1 if n.startswith("max_") else 0]
            else:
                raise ValueError(f"guess is a PeriodicResult of another NLP (it has no {n!r}); pass (guess.t, guess.x)")
        if any(np.size(vals[n]) != self.w.indices(n).size for n in vals):
            raise ValueError("guess is a PeriodicResult of another NLP (block sizes differ); pass (guess.t, guess.x)")
        return self.w.pack(vals)

    @property
    def checker(self) -> OnePeriod:
        """CVODES over one wingbeat (periodicity check, Floquet), built on first use."""
        if self._checker is None:
            o = self.problem.options
            self._checker = OnePeriod(self.problem.model.ode, 1.0, n_grid=o.n_grid,
                                      rtol=o.check_rtol, atol=o.check_rtol)
        return self._checker

    @property
    def simulator(self) -> Simulator:
        """The shooting simulator behind ``guess="shooting"``, built on first use."""
        if self._simulator is None:
            o = self.problem.options
            self._simulator = Simulator(self.problem.model, ShootingOptions(
                n_wingbeats=o.guess_wingbeats, n_average=1, samples_per_wingbeat=max(50, o.n_grid),
                analysis=self.problem.analysis))
        return self._simulator

    def _par_values(self, params: dict, objective: str | None = None) -> np.ndarray:
        """NLP parameters: the fixed coefficients (and the weights that choose ``objective``)."""
        vals = {n: params[n] for n in self.problem.fixed}
        if self.objectives:
            vals["objective_weights"] = [1.0 if o == objective else 0.0 for o in self.objectives]
        return self.par.pack(vals)

    def view(self, objective: str) -> "ObjectiveView":
        """This NLP with one of its objectives chosen (``problem.objective`` a tuple)."""
        return ObjectiveView(self, objective)

    def guess_from_trajectory(self, t, x, params: dict) -> np.ndarray:
        """Initial decision vector from one wingbeat ``x`` (6, N) sampled on ``t`` (N,).

        ``t`` is taken mod 1 (a last wingbeat of a transient is fine).
        """
        t = np.mod(np.asarray(t, dtype=float) - np.floor(np.min(t) + 1e-12), 1.0)
        x = np.asarray(x, dtype=float)
        order = np.argsort(t, kind="stable")
        ts, xs = t[order], x[:, order]

        def x_of_t(tq):
            tq = np.mod(np.asarray(tq, float), 1.0)
            return np.vstack([np.interp(tq, ts, xs[i], period=1.0) for i in range(xs.shape[0])])

        return self._complete_guess(params, x_of_t)

    def _complete_guess(self, params: dict, x_of_t) -> np.ndarray:
        vals = self.disc.guess(x_of_t, np.array([params[n] for n in PARAM_NAMES]))
        # the lifted means and max/min variables start consistent with the guessed states
        w0 = self.w.pack(vals)
        for n in self.problem.free:
            w0[self.w.indices(n)] = params[n]
        q = np.array(self._means(w0, self._par_values(params))).ravel()
        w0[self.w.indices("mean_lift")] = q[0] / self.problem.lift_scale
        w0[self.w.indices("mean_power")] = q[1] / self.problem.power_scale
        if self.problem.amplitude_mode == "half_peak_to_peak":
            xs = x_of_t(np.linspace(0, 1, 201))
            for a in self.problem.amplitude_bounds:
                w0[self.w.indices(f"max_{a}")] = xs[ANGLES[a]].max()
                w0[self.w.indices(f"min_{a}")] = xs[ANGLES[a]].min()
        return w0

    def harmonic_guess(self, params: dict, stroke=0.5, rotation=0.5) -> np.ndarray:
        """First-harmonic guess: stroke lagging the drive by 90 deg, rotation in phase with it [rad]."""
        w = 2 * math.pi

        def x_of_t(tq):
            tq = np.asarray(tq, float)
            phi = stroke * np.sin(w * tq - math.pi / 2)
            psi = rotation * np.sin(w * tq)
            z = np.zeros_like(tq)
            return np.vstack([phi, z, psi, stroke * w * np.cos(w * tq - math.pi / 2), z, rotation * w * np.cos(w * tq)])

        return self._complete_guess(params, x_of_t)

    # --- solve --------------------------------------------------------------------------
    @interruptible  # Ctrl-C in any of its CasADi calls (guess, solve, check) stops the run
    def solve(self, k_s, k_r, k_d, C_in, *, guess="shooting", check=True, bounds=None,
              objective: str | None = None, min_L: float | None = None) -> PeriodicResult:
        """Find the periodic wingbeat for these coefficients (free ones: initial values).

        Parameters
        ----------
        guess : {"shooting", "harmonic"}, PeriodicResult, (t, x) tuple or ndarray
            "shooting": the last wingbeat of a transient from rest; "harmonic": a first
            harmonic; a previous result (same solver): warm start from its solution
            (and multipliers with ``warm_start_multipliers``); ``(t, x)``: one sampled
            wingbeat; an array: a full decision vector.
        check : bool
            Integrate the found x(0) over one wingbeat with CVODES (periodicity residual,
            trajectory error) and compute its Floquet multipliers.
        bounds : dict, optional
            ``name -> (lo, hi)`` for free coefficients, tighter bounds for this solve only
            (intersected with the problem's; ``lo == hi`` fixes one), e.g. a trust region.
        objective : str, optional
            Which of the problem's objectives (when ``problem.objective`` is a tuple; required then).
        min_L : float, optional
            The lift bound L >= min_L for this solve only [-], in place of ``problem.min_L``
            (the NLP must have one; ``max_L`` frees it all the same).

        Raises
        ------
        KeyboardInterrupt
            When Ctrl-C came during the solve, even where CasADi reported it as a failure
            (:mod:`ocp.interrupt`): an interrupted solve is never returned as a failed result.
        """
        if self.objectives:
            if objective not in self.objectives:
                raise ValueError(f"this NLP holds the objectives {self.objectives}; pass objective= one of them "
                                 f"(got {objective!r})")
        elif objective is not None and objective != self.problem.objective:
            raise ValueError(f"this NLP's objective is {self.problem.objective!r}, got objective={objective!r}")
        pv = check_params(k_s, k_r, k_d, C_in)
        params = dict(zip(PARAM_NAMES, pv.tolist()))
        lbx, ubx = self.lbx, self.ubx
        if bounds:
            lbx, ubx = lbx.copy(), ubx.copy()
            for n, (lo, hi) in bounds.items():
                if n not in self.problem.free:
                    raise ValueError(f"bounds given for {n!r}, which is not free (free: {self.problem.free})")
                i = self.w.indices(n)
                lbx[i], ubx[i] = np.maximum(lbx[i], lo), np.minimum(ubx[i], hi)
                if np.any(lbx[i] > ubx[i]):
                    raise ValueError(f"bounds for {n} {(lo, hi)} do not meet the problem's {self.problem.bounds[n]}")
        lbg = self.lbg
        if min_L is not None:
            if "min_L" not in self._g_slices:
                raise ValueError("min_L given for an NLP without the lift bound "
                                 "(build it with PeriodicProblem(min_L=...))")
            if not math.isfinite(min_L):
                raise ValueError(f"min_L must be a finite number, got {min_L!r}")
            lbg = lbg.copy()
            lbg[self._g_slices["min_L"]] = float(min_L)
        if objective == "max_L" and "min_L" in self._g_slices:  # min_L binds the other objectives only
            lbg = lbg.copy()
            lbg[self._g_slices["min_L"]] = -math.inf
        args = dict(p=self._par_values(params, objective), lbx=lbx, ubx=ubx, lbg=lbg, ubg=self.ubg)
        if isinstance(guess, str):
            if guess == "shooting":
                sim = self.simulator.run(*pv)
                if not sim.success:
                    return PeriodicResult(status=f"failed: shooting guess: {sim.status}", params=params,
                                          guess="shooting", transcription=self.transcription.describe())
                args["x0"] = self.guess_from_trajectory(*sim.last_cycles(1), params)
            elif guess == "harmonic":
                args["x0"] = self.harmonic_guess(params)
            else:
                raise ValueError(f"guess must be one of {GUESSES}, a PeriodicResult, (t, x) or an array; got {guess!r}")
            source = guess
        elif isinstance(guess, PeriodicResult):
            args["x0"] = self.guess_from_result(guess)  # free coefficients start at the previous optimum
            if self.problem.options.warm_start_multipliers and guess.lam_g.size == self.n_constraints \
                    and guess.lam_x.size == self.n_variables:
                args["lam_g0"], args["lam_x0"] = guess.lam_g, guess.lam_x
            source = "warm"
        elif isinstance(guess, tuple) and len(guess) == 2:
            args["x0"] = self.guess_from_trajectory(guess[0], guess[1], params)
            source = "given"
        else:
            w0 = np.asarray(guess, dtype=float).ravel()
            if w0.size != self.w.size:
                raise ValueError(f"guess vector must have {self.w.size} entries, got {w0.size}")
            args["x0"] = w0
            source = "given"
        args["x0"] = np.clip(args["x0"], lbx, ubx)
        tic = time.perf_counter()
        try:
            with reraise_interrupt(), one_thread():  # Ctrl-C during the solve: not a failed solve
                sol = self.solver(**args)
            err = ""
        except RuntimeError as e:
            sol, err = None, str(e)
        solve_s = time.perf_counter() - tic
        stats = self.solver.stats()
        raw = stats.get("return_status", "unknown") if sol is not None else ""
        why = raw if sol is not None else (err.strip().splitlines()[-1] if err.strip() else "error")
        res = PeriodicResult(status=f"failed: {why}", message=err, iterations=int(stats.get("iter_count", 0)),
                             solve_s=solve_s, guess=source, transcription=self.transcription.describe(),
                             ipopt_success=bool(stats.get("success", False)) and sol is not None, solver_status=raw)
        if sol is None:
            res.params = params
            return res
        self._fill(res, sol, params, check)
        if res.success:
            self._judge_numbers(res, check)
        elif res.ipopt_success and res.status == f"failed: {why}":
            res.status = "failed: non-finite trajectory"
        return res

    @staticmethod
    def _judge_numbers(res: PeriodicResult, check: bool):
        """Status of a converged, finite orbit: out of the model's range, a reported number that
        is not finite, or ok (ocp.simulate.shooting.motion_outcome)."""
        left = outside_range(res.t, res.x)
        res.in_range = not left
        numbers = {n: getattr(res, n) for n in ("L", "PL", "mean_lift", "mean_power", "mean_aero_power")}
        if check:
            numbers["periodicity residual"] = res.periodicity_residual
        outcome = motion_outcome(left, numbers, undefined_pl_reason(res.PL, res.mean_power, res.params.get("C_in")))
        res.status, res.success = str(outcome), outcome.ok

    def _fill(self, res: PeriodicResult, sol, params, check):
        wv = np.array(sol["x"]).ravel()
        res.w, res.lam_g, res.lam_x = wv, np.array(sol["lam_g"]).ravel(), np.array(sol["lam_x"]).ravel()
        res.objective = float(sol["f"])
        vals = self.w.unpack(wv)
        res.variables = dict(vals)
        params = dict(params)
        for n in self.problem.free:
            params[n] = vals[n]
        res.params = params
        pv = np.array([params[n] for n in PARAM_NAMES])
        vals["_p"] = pv  # shooting transcriptions integrate to draw their trajectory
        q = np.array(self._means(wv, self._par_values(params))).ravel()
        res.mean_lift, res.mean_power, res.mean_aero_power = (float(v) for v in q[:3])
        res.L = self.problem.lift_wings * res.mean_lift / self.problem.lift_scale
        res.PL = res.mean_lift / res.mean_power if res.mean_power != 0 else math.nan
        n = self.problem.options.n_grid
        res.t = np.linspace(0.0, 1.0, n + 1)
        res.x = self.disc.trajectory(vals, res.t)
        res.t0 = self.disc.start(vals)
        for a, i in ANGLES.items():
            lo, hi = float(res.x[i].min()), float(res.x[i].max())
            res.extremes[a] = (lo, hi)
            res.amplitudes[a] = 0.5 * (hi - lo)
        res.success = res.ipopt_success and bool(np.all(np.isfinite(res.x)))
        if check:
            x_start = self.start_state(res)
            chk = self.checker.check(x_start, pv, res.t0)
            if chk.status != "ok":
                res.status = f"failed: {res.solver_status}; check {chk.status}"
                res.success = False
                return
            res.x_check = chk.x
            res.periodicity_residual = chk.residual
            res.trajectory_error = float(np.max(np.abs(chk.x - self.disc.trajectory(vals, chk.t))))
            try:
                with reraise_interrupt():
                    res.floquet = self.checker.floquet(x_start, pv, res.t0)
            except RuntimeError as e:
                res.message = f"Floquet failed: {e}"


class ObjectiveView:
    """A :class:`PeriodicSolver` that holds several objectives, with one of them chosen.

    :meth:`solve` passes ``objective``; everything else (``checker``, ``point_extremes``,
    ``disc``, ...) is the solver's own.
    """

    def __init__(self, solver: PeriodicSolver, objective: str):
        if objective not in solver.objectives:
            raise ValueError(f"the NLP holds the objectives {solver.objectives}, not {objective!r}")
        self.solver, self.objective = solver, objective

    def solve(self, *args, **kwargs) -> PeriodicResult:
        return self.solver.solve(*args, objective=self.objective, **kwargs)

    def __getattr__(self, name):
        return getattr(self.solver, name)


def mesh_refinement(model: Model, params: dict, meshes, reference: PeriodicResult | None = None,
                    guess="harmonic") -> list[dict]:
    """L and PL on a list of collocation meshes, against a CVODES single-shooting reference.

    Parameters
    ----------
    meshes : sequence of ``Collocation``
    reference : PeriodicResult, optional
        Defaults to single shooting (CVODES, rtol 1e-10) of the same orbit.

    Returns
    -------
    list of dict
        One row per mesh: n_intervals, degree, scheme, L, PL, L_error, PL_error (relative),
        order (log2 of the error ratio to the previous row with the same degree when the
        intervals doubled, or NaN), status.
    """
    from ocp.periodic.multiple_shooting import MultipleShooting

    if reference is None:
        reference = PeriodicProblem(model).transcribe(MultipleShooting(n_intervals=1)).solve(**params, guess=guess)
    if not reference.success:
        raise RuntimeError(f"mesh_refinement: reference solve failed ({reference.status})")
    rows = []
    for mesh in meshes:
        res = PeriodicProblem(model).transcribe(mesh).solve(**params, guess=guess, check=False)
        e = max(abs(res.L / reference.L - 1), abs(res.PL / reference.PL - 1)) if res.success else math.nan
        row = dict(n_intervals=mesh.n_intervals, degree=mesh.degree, scheme=mesh.scheme, L=res.L, PL=res.PL,
                   L_ref=reference.L, PL_ref=reference.PL, L_error=abs(res.L / reference.L - 1),
                   PL_error=abs(res.PL / reference.PL - 1), error=e, order=math.nan, status=res.status)
        for prev in rows[::-1]:
            if prev["degree"] == mesh.degree and prev["scheme"] == mesh.scheme \
                    and mesh.n_intervals == 2 * prev["n_intervals"] and prev["error"] > 0 and e > 0:
                row["order"] = math.log2(prev["error"] / e)
                break
        rows.append(row)
    return rows


def describe_transcription(transcription: dict) -> str:
    """One line naming a result's transcription, for a table's ``mesh`` column.

    Parameters
    ----------
    transcription : dict
        ``PeriodicResult.transcription`` (a transcription's ``describe()``).

    Returns
    -------
    str
        e.g. ``"radau 40x4 (omega_z+omega_z)"`` or
        ``"single_shooting 1 interval(s) (CVODES rtol 1e-10)"`` (with ``", nodes on
        reversal+reversal"`` for nodes on events); "" when empty.
    """
    t = dict(transcription or {})
    if t.get("method") == "collocation":
        return f"{t.get('scheme')} {t.get('n_intervals')}x{t.get('degree')} ({t.get('events')})"
    if t:
        nodes = f", nodes on {t['events']}" if t.get("events") else ""
        return f"{t.get('method')} {t.get('n_intervals')} interval(s) (CVODES rtol {t.get('rtol', math.nan):g}{nodes})"
    return ""


def shooting_solver(model: Model, *, rtol: float = 1e-10, tol: float = 1e-8, max_iter: int = 100,
                    analysis: Analysis | None = None) -> "PeriodicSolver":
    """Single-shooting NLP of the periodic wingbeat at fixed coefficients (feasibility objective).

    What :func:`refine_by_shooting` re-solves a cycle with; build it once and pass it as
    ``solver`` to refine several cycles (its build is instantaneous, CasADi builds the
    CVODES integrator on first use).

    Parameters
    ----------
    model : dynamics.Model
    rtol : float
        CVODES relative and absolute tolerance of the shooting interval and of the checks
        (periodicity residual, monodromy matrix) [-].
    tol : float
        Ipopt tolerance on x(1) - x(0) [rad, rad/wb]. Looser than collocation's default: the
        Hessian is limited-memory, and the residual that counts is the CVODES one the
        result is checked with.
    max_iter : int
        Ipopt iterations (warm-started from a collocation cycle of R1-R4: 1-8).
    analysis : ocp.analysis.Analysis, optional
        How L is measured (default ``Analysis()``).

    Returns
    -------
    PeriodicSolver
    """
    from ocp.periodic.multiple_shooting import MultipleShooting

    options = SolverOptions(hessian="limited-memory", tol=tol, max_iter=max_iter, check_rtol=rtol)
    return PeriodicProblem(model, options=options, analysis=analysis).transcribe(
        MultipleShooting(n_intervals=1, rtol=rtol, atol=rtol))


def refine_by_shooting(model: Model, result: PeriodicResult, tol: float = REFINE_TOL, *,
                       solver: "PeriodicSolver | None" = None, max_change: float = 0.01) -> tuple[PeriodicResult, str]:
    """Re-solve a cycle by CVODES single shooting, warm-started from it, until it is periodic to ``tol``.

    Collocation converges at first order on the paper-implied strokes (the quasi-steady lift
    jumps at every sign change of the chord-normal velocity, and only two of them carry mesh
    nodes), so its CVODES residual stays ~1e-3..1e-2; single shooting of the same orbit at the
    same coefficients reaches ~1e-8.

    Parameters
    ----------
    model : dynamics.Model
        The result's model (used when ``solver`` is None).
    result : PeriodicResult
        A cycle of any transcription; its ``params`` are kept fixed and ``(result.t,
        result.x)`` is the guess. A failed result is tried too (its last iterate as the
        guess), and the note says that the orbit found is not a refinement of a cycle.
    tol : float
        CVODES periodicity residual to meet [rad, rad/wb]; a result already within it is
        returned unchanged.
    solver : PeriodicSolver, optional
        A fixed-coefficient feasibility shooting NLP (default ``shooting_solver(model)``).
    max_change : float
        Largest relative change of L and of PL from a converged ``result`` for the shooting
        cycle to count as the same orbit [-]; measured changes are ~1e-4 (R2-R4 under the
        paper-implied drive), a larger one means shooting fell onto another orbit.

    Returns
    -------
    (PeriodicResult, str)
        The shooting result (its Floquet multipliers computed on it) when it succeeded,
        meets ``tol`` and is the same orbit, else ``result``; and a note saying which and why.
    """
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"refine_by_shooting: tol must be a positive residual [rad, rad/wb], got {tol!r}")
    if not (math.isfinite(max_change) and max_change > 0):
        raise ValueError(f"refine_by_shooting: max_change must be a positive relative change, got {max_change!r}")
    if solver is None:
        solver = shooting_solver(model)
    elif solver.problem.free or solver.problem.objective != "feasibility":
        raise ValueError("refine_by_shooting needs a fixed-coefficient feasibility NLP (no free stiffnesses, "
                         "objective='feasibility'); pass solver=shooting_solver(model) or none")
    before = result.periodicity_residual
    if result.success and before <= tol:
        return result, f"not needed: residual {before:.2g} <= {tol:g}"
    x = np.asarray(result.x, dtype=float)
    if x.size == 0 or not np.all(np.isfinite(x)) or not all(n in result.params for n in PARAM_NAMES):
        return result, f"not refined: {result.status} left no finite trajectory to start shooting from"
    origin = "from the cycle" if result.success else f"from the last iterate of a failed solve ({result.status})"
    try:
        shot = solver.solve(**{n: result.params[n] for n in PARAM_NAMES}, guess=(result.t, x), check=True)
    except (RuntimeError, ValueError) as err:
        last = str(err).strip().splitlines()
        return result, f"kept: single shooting {origin} raised: {last[-1] if last else type(err).__name__}"
    after = shot.periodicity_residual
    if not shot.success:
        return result, f"kept: single shooting {origin} {shot.status}"
    if not after <= tol:
        return result, f"kept: single shooting {origin} reached residual {after:.2g} > {tol:g}"
    if shot.floquet is None:
        return result, f"kept: single shooting {origin} converged but {shot.message or 'has no Floquet multipliers'}"
    if not result.success:
        return shot, (f"single shooting {origin}: residual {after:.2g}; an orbit at these coefficients, "
                      "not compared with a collocation cycle")
    change = max(abs(shot.L - result.L) / max(abs(result.L), 1e-12),
                 abs(shot.PL - result.PL) / max(abs(result.PL), 1e-12))
    if not change <= max_change:
        return result, (f"kept: single shooting {origin} converged on another orbit (L {shot.L:.4g} vs {result.L:.4g}, "
                        f"PL {shot.PL:.4g} vs {result.PL:.4g}: {100 * change:.2g} % > {100 * max_change:g} %)")
    return shot, f"single shooting {origin}: residual {before:.2g} -> {after:.2g}, L and PL moved {100 * change:.2g} %"
