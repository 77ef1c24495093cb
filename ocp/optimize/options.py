"""The settings of the collocation stiffness optimizer (:class:`StiffnessOptions`), and the check
of a first start that it and CMA-ES share (:func:`check_first_start`)."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ocp.analysis import Analysis, coerce
from ocp.periodic.collocation import Collocation
from ocp.simulate.shooting import ShootingOptions
from ocp.verification import VerificationOptions

SCAN_SCHEMES = ("auto", "rk4", "cvodes")
AMPLITUDE_CONSTRAINTS = ("when_active", "always")
REFINE_METHODS = ("shooting", "none")
CANDIDATE_TRANSIENTS = ("rk4", "cvodes")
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
    relaxed_max_iter : int
        Ipopt iterations of the NLP without the amplitude constraints of
        ``amplitude_constraints="when_active"`` (``max_iter`` if smaller). That NLP is a shortcut:
        when it does not converge the constrained NLP is solved from the same start anyway, so
        its iterations past convergence are pure loss. Default 300: over the six C_in of Table
        IV under the paper-implied reading (``benchmarks/bench_time_split.py``) its 84 converged
        solves took at most 158 iterations (category A; 121 in B), while 12 relaxed solves of
        category B ran to the limit of 500 without converging and took 51 of its 127 s; on the
        studies' quick mesh (10 x 3, literal reading, B at C_in = 21) one converged in 265, and a
        cap of 200 changed that row (its constrained re-solve found the same optimum, but an
        optimum of the constrained NLP is refined at fixed stiffnesses only). A solve stopped
        by the cap still reaches the constrained NLP.
    scan : dict
        Coarse shooting scan: stiffness name -> values [-]; only free ones are used.
    first_start : dict, optional
        Stiffness name -> value [-] of the first Ipopt start of each C_in (and of the cold
        start of :meth:`~ocp.optimize.stiffness.StiffnessOptimizer.lift_threshold`); only the free
        ones are read (each must be given). Default None: the geometric middle of the bounds
        (``StiffnessProblem.middle``). The studies start from the paper's case R3 of Table II.
    first_start_name : str
        Its name in the records (``starts``, ``best_start``); default "middle" (the studies: "R3").
    scan_wingbeats, scan_average : int
        Wingbeats of each scan transient from rest, and how many are averaged.
    scan_scheme : {"auto", "rk4", "cvodes"}
        Integrator of the scan transients (and of the first start's guess). "rk4": the fixed-step
        RK4 of :class:`ocp.simulate.rk4.SweepSimulator` (~20x faster than CVODES; compiled C when a
        compiler is found, else CasADi's VM); "cvodes": ``ocp.simulate.shooting.Simulator`` at its
        tolerances; "auto" (default): "rk4" when it compiles, else "cvodes". The scan only
        ranks starting points and seeds Ipopt's guess, so it needs no error control; the
        checks of the reported optimum (Floquet, ``verification.transient``) always use CVODES (see
        ``candidate_transient`` for the candidates').
    scan_rk4_steps_per_wingbeat : int
        RK4 steps per wingbeat of the scan (a multiple of its 50 output samples per wingbeat;
        default 100, the step ``ocp.simulate.rk4`` is checked against CVODES with).
    agree_tol : float
        Relative difference of PL and of every free stiffness under which a start agrees
        with the best one.
    lift_active_tol : float
        ``L - min_lift`` below which the lift constraint counts as active [-].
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
        max/min) cost Ipopt 2-3x the iterations and 1.5x the time per iteration. Under the
        paper-implied drive the stroke bound is often active: there a relaxed solve that breaks
        it, or runs to ``max_iter``, is discarded (40 % of the 128 s of category B's six C_in,
        ``benchmarks/bench_time_split.py``), and "always" takes 54 s, but it loses the
        deviation branch at C_in = 17-21 (PL 0.294 instead of 0.457-0.410) and fails at 17.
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
    verification : ocp.verification.VerificationOptions
        How a candidate is verified: it counts only when every Floquet multiplier of its CVODES
        orbit is within ``1 - verification.stability_margin`` and the check transient from rest
        (``verification.transient``, default ``ShootingOptions()``: the paper's 40 wingbeats, the
        last 10 averaged; measured by ``analysis``) gives L and PL within
        ``verification.transient_rtol`` of the orbit's; the reported orbit is refined to the
        periodicity residual ``verification.refine_tol``.
    candidate_transient : {"rk4", "cvodes"}
        How the transient from rest of a candidate is run while the candidates are sorted out.
        "rk4" (default): first by the compiled fixed-step RK4 of :mod:`ocp.simulate.rk4` at
        ``scan_rk4_steps_per_wingbeat`` (then :data:`ocp.optimize.starts.FINER_RK4` times finer,
        then CVODES, where the coarser one does not succeed), the integrator the scan and the
        Figure 4 map are checked against CVODES with. A candidate it rejects stays rejected; a max-PL candidate it
        accepts is run again by the CVODES check transient before it is accepted, and so is a
        max-L point when it becomes the reported point (an infeasible row): whatever is reported
        has the CVODES transient from rest, which runs once on it. "cvodes": every candidate's
        transient by CVODES (the behaviour before this option).
    recovery_starts : int
        When no converged start of a phase passes both tests, up to this many new starts are
        made from the stable orbit the transient from rest reached at each rejected candidate's
        stiffnesses (it lies on the stable branch), plus, in category B, a deviation-suppressed
        start (the first start's k_s, k_r with k_d at its upper bound).
    polish_starts : int
        How many of the max-PL candidates the checks rejected, of higher PL than the accepted
        optimum (or all, when none was accepted), seed a polish (default 2; 0: none): a local
        search for the best wingbeat reached from rest beside each (``ocp.optimize.checks.Checks.polish``,
        :mod:`ocp.optimize.polish`), distinct candidates only (``agree_tol``). A verified polish
        of higher PL than the accepted optimum is reported instead, its orbit the exact CVODES
        one (not refined further: it is not a KKT point of the NLP, whose optimum beside it is
        the rejected candidate). Why: the NLP has no stability constraint, and where several
        orbits coexist its best candidates are unstable ones while the wing started from rest
        settles on a stable orbit of the same stiffnesses, with less lift: the best wingbeat
        reached from rest lies beside the candidate, where the recovery starts (NLP solves, so
        drawn back to the unstable orbit) do not stop.
    polish_max_evaluations : int
        COBYLA's evaluations per polish at most (default 300).
    polish_step : float
        COBYLA's initial step in the logarithms of the free stiffnesses (default 0.05: 5 %).
    polish_rk4_refinement : int
        The polish's RK4 transient has this many times the screening transient's steps
        (``scan_rk4_steps_per_wingbeat``), so that its L is close enough to CVODES's for a
        constraint on it (default 4; RK4's error falls as the 4th power of the step); the exact orbit is then
        CVODES's, and where it falls short of min_lift the next best point of the search is tried.
    refine : {"shooting", "none"}
        Accuracy of the reported orbit. "shooting" (default): the accepted collocation optimum
        is re-solved (same objective, constraints and free stiffnesses) by CVODES shooting
        (``ocp.periodic.multiple_shooting.MultipleShooting``, rtol 1e-10), warm-started from it, so the
        reported cycle is periodic to the integrator's tolerance (or, where that re-solve would not
        move the optimum, the exact orbit at the collocation stiffnesses: ``refine_gain_rtol``);
        it is kept only if it passes the same stability and transient tests, else the
        collocation optimum is reported
        with its residual and the reason. Why not a finer collocation mesh: the quasi-steady
        lift jumps at every sign change of the chord-normal velocity and the rotational
        damping has a kink at every pitch-rate reversal; on the paper-implied orbits there are
        up to four of the first, of which only two carry mesh nodes, and collocation then
        converges at first order (20x4 -> 80x4 Radau: periodicity residual 1.8e-2 -> 5.6e-3
        on R3; Gauss-Legendre 1.7e-3 -> 7.9e-5), far from 1e-6. Where the optimum needed its
        amplitude constraints and the plain shooting gives no accepted orbit, the re-solve is
        shooting with its nodes on the two stroke reversals (``MultipleShooting(events=("reversal",
        "reversal"))``), which carries the stroke's amplitude bound exactly (paper-implied B at
        C_in = 15: residual 1.2e-2 -> 9.1e-8). "none": report the collocation optimum.
    refine_gain_rtol : float
        When the trust-region re-solve of ``refine`` is skipped (``ocp.optimize.checks.Checks.refine``).
        At a max-PL optimum on its lift constraint (L - min_lift <= ``lift_active_tol``) whose
        default trust regions would be tried (no amplitude bound active), the exact orbit at
        the collocation stiffnesses is computed first (Newton's method on the CVODES wingbeat
        map, from the last state of the candidate's transient from rest). It is reported
        instead of a re-solve when it passes every check of a reported orbit (residual <=
        ``verification.refine_tol``, L >= min_lift, amplitudes within bound, stable with the margin, the
        same transient from rest within ``transient_rtol``) and the first-order estimate of
        the PL a re-solve would gain is below ``refine_gain_rtol`` x its PL. The estimate is
        ``lambda x (L - min_lift)`` at the exact orbit, ``lambda`` the collocation NLP's
        multiplier of L >= min_lift (-dPL*/d min_lift, the sensitivity of the optimal PL to
        the bound): the discretization leaves the exact orbit that much lift above the bound,
        which a re-solve would trade for PL; what remains is second order in the stiffnesses'
        shift. Where the discretization leaves it below the bound instead, the exact orbit tried
        is the one at the collocation optimum with the bound raised by that deficit (one more
        warm-started collocation solve). Default 1e-5: a tenth of the 1e-4 within which the
        benchmarks count two PL as the same optimum (``benchmarks/bench_head_to_head.py``,
        ``REACH_RTOL``). Anywhere else (max-L rows, a lift constraint not active, an amplitude
        bound active, a failed check, a larger estimate) the trust-region loop runs as before.
        0: the re-solve always runs (the behaviour before this option).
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
        ``ocp.optimize.checks.Checks.refine``): default +-5 %, +-0.5 %, +-0.2 %, +-0.05 %, then fixed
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
        reference); the check transient (``verification.transient``) is given the same.
    """

    collocation: Collocation = Collocation(n_intervals=20, degree=4)
    tol: float = 1e-8
    max_iter: int = 500
    relaxed_max_iter: int = 300
    scan: dict = field(default_factory=lambda: {"k_s": (25.0, 50.0, 100.0), "k_r": (4.0, 12.0),
                                                "k_d": (50.0, 300.0, 3000.0)})
    first_start: dict | None = None
    first_start_name: str = "middle"
    scan_wingbeats: int = 15
    scan_average: int = 3
    scan_scheme: str = "auto"
    scan_rk4_steps_per_wingbeat: int = 100
    agree_tol: float = 1e-3
    lift_active_tol: float = 1e-5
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
    verification: VerificationOptions = field(default_factory=VerificationOptions)
    candidate_transient: str = "rk4"
    recovery_starts: int = 4
    polish_starts: int = 2
    polish_max_evaluations: int = 300
    polish_step: float = 0.05
    polish_rk4_refinement: int = 4
    refine: str = "shooting"
    refine_gain_rtol: float = 1e-5
    refine_intervals: int = 1
    refine_max_iter: int = 50
    refine_trust: tuple = (0.05, 0.005, 0.002, 0.0005, 0.0)
    nlp_cache: str | None = None
    jit: bool = False
    amplitude_bound: float = math.pi / 2
    analysis: Analysis = field(default_factory=Analysis)

    def __post_init__(self):
        object.__setattr__(self, "analysis", coerce(self.analysis, "StiffnessOptions"))
        if not (0 < self.amplitude_bound <= math.pi):
            raise ValueError(f"StiffnessOptions.amplitude_bound must lie in (0, pi] [rad], got {self.amplitude_bound!r}")
        if not isinstance(self.verification, VerificationOptions):
            raise ValueError("StiffnessOptions.verification must be an ocp.verification.VerificationOptions")
        # the check transient measures what the optimizer measures
        object.__setattr__(self, "verification", self.verification.measured_by(self.analysis, ShootingOptions()))
        if not isinstance(self.collocation, Collocation):
            raise ValueError("StiffnessOptions.collocation must be an ocp.periodic.collocation.Collocation")
        for name in ("tol", "agree_tol", "lift_active_tol", "threshold_rtol", "mu_init"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"StiffnessOptions.{name} must be a positive number, got {v!r}")
        for name in ("max_iter", "relaxed_max_iter", "scan_wingbeats", "scan_average", "n_harmonics", "n_fourier_samples"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"StiffnessOptions.{name} must be a positive integer, got {v!r}")
        check_first_start(self.first_start, "StiffnessOptions")
        if not (isinstance(self.first_start_name, str) and self.first_start_name):
            raise ValueError(f"StiffnessOptions.first_start_name must be a non-empty string, "
                             f"got {self.first_start_name!r}")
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
        if not (math.isfinite(self.refine_gain_rtol) and self.refine_gain_rtol >= 0):
            raise ValueError(f"StiffnessOptions.refine_gain_rtol must be a number >= 0 (0: always re-solve), "
                             f"got {self.refine_gain_rtol!r}")
        if self.candidate_transient not in CANDIDATE_TRANSIENTS:
            raise ValueError(f"StiffnessOptions.candidate_transient must be one of {CANDIDATE_TRANSIENTS}, "
                             f"got {self.candidate_transient!r}")
        if self.refine not in REFINE_METHODS:
            raise ValueError(f"StiffnessOptions.refine must be one of {REFINE_METHODS}, got {self.refine!r}")
        for name in ("refine_intervals", "refine_max_iter"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"StiffnessOptions.{name} must be a positive integer, got {v!r}")
        if not (len(self.refine_trust) >= 1 and all(v >= 0 for v in self.refine_trust)):
            raise ValueError(f"StiffnessOptions.refine_trust must be a non-empty tuple of numbers >= 0, "
                             f"got {self.refine_trust!r}")
        for name in ("polish_starts", "polish_max_evaluations", "polish_rk4_refinement"):
            v, least = getattr(self, name), 0 if name == "polish_starts" else 1
            if not (isinstance(v, (int, np.integer)) and v >= least):
                raise ValueError(f"StiffnessOptions.{name} must be an integer >= {least}, got {v!r}")
        if not (isinstance(self.polish_step, (int, float)) and math.isfinite(self.polish_step) and self.polish_step > 0):
            raise ValueError(f"StiffnessOptions.polish_step must be a number > 0, got {self.polish_step!r}")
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



def check_first_start(first_start, owner: str, free=None):
    """``first_start`` (stiffness name -> value [-], or None) checked for the options ``owner``.

    Parameters
    ----------
    first_start : mapping or None
        None passes (the method's default start).
    owner : str
        The options class it belongs to, named in the error.
    free : sequence of str, optional
        The free stiffnesses of a problem: each must be given (the optimizers check this once they
        know the problem; the options alone do not).

    Returns
    -------
    dict or None
        A copy of ``first_start`` with float values.

    Raises
    ------
    ValueError
        Not a mapping of names to finite numbers >= 0, or a name of ``free`` missing.
    """
    if first_start is None:
        return None
    try:
        values = {k: float(v) for k, v in dict(first_start).items()}
    except (TypeError, ValueError):
        values = None
    if values is None or not all(math.isfinite(v) and v >= 0 for v in values.values()):
        raise ValueError(f"{owner}.first_start must map stiffness names to finite numbers >= 0, got {first_start!r}")
    missing = [n for n in (free or ()) if n not in values]
    if missing:
        raise ValueError(f"{owner}.first_start must give every free stiffness ({', '.join(free)}), missing "
                         f"{', '.join(missing)}; got {first_start!r}")
    return values
