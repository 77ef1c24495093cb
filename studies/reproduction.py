"""The paper-specific analysis: how faithful is the model to the paper, and which open choice decides it.

Measurements of one model are typed (``studies.measurements``: :class:`Measurements` and its
parts), read by the claims of ``studies.claims``; the sensitivity table is their
:func:`studies.measurements.flatten`. Pieces, each usable alone:

- :func:`one_at_a_time`: the default :class:`dynamics.Conventions` and
  :class:`ocp.analysis.Analysis`, and every open choice of either flipped alone from them
  (each discrete field to each alternative value, plus smoothing 0);
  :func:`run_sensitivity` rebuilds the model once per choice and measures it with
  :func:`measure_conventions` (Table II from rest, R3's periodic cycle, a coarse k_r x k_d map,
  the category optima at a few C_in) into one :class:`SensitivityRow` each.
- Wingbeat measurements as pure numpy functions of one sampled wingbeat:
  :func:`half_strokes` (mean lift, lift peak position, early and late lift of each half
  stroke), :func:`force_effectiveness`; :func:`transient_measures` of one transient,
  :func:`map_statistics` of a map and :func:`optima_measures` of a category's optima, typed.
- :func:`fit_log_scale`: a 1-D fit of a positive scale by bounded minimization over log s,
  started from a log-spaced scan; :func:`rms_log_error` is the misfit of (L, PL) against
  the paper's; :func:`scaled_table_ii` evaluates Table II with the coefficients (or the air
  density) scaled. A DIAGNOSIS only: no scale is ever a default.
- :func:`beside`: a table of the paper's numbers beside ours with ``difference = ours - paper``.
- Several models side by side (the paper's readings, :func:`readings_beside`): one model's
  Table II (:func:`table_ii_rows`) and Section IV summary (:func:`section_iv_rows`: verified
  optima, mean PL, the k_s line, Table IV means with wrapped phases) as rows, merged by
  :func:`beside_readings` into a column per model; :func:`section_iv_measures` gives the
  claims' Section IV numbers, decided under L >= 1 when :func:`lift_one_decides`.

It lives in ``studies`` because it is about the paper: the solver package keeps what solves the model.

Quantities: L lift-to-weight ratio [-], PL power loading [s/m], angles in degrees.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from dynamics import Conventions, build_model
from dynamics.morphology import Morphology

from ocp.periodic.collocation import Collocation
from ocp.verification import REFINE_TOL
from ocp.analysis import Analysis, with_analysis
from ocp.fourier import fourier_table, wrap_deg
from ocp.simulate.shooting import ShootingOptions, SimulationResult, Simulator
from studies.regions import classify_regions, region_shares

from . import paper
from .measurements import (CategoryMeasures, CycleMeasures, MapStatistics, Measurements, OptimumMeasures,
                           TableIIMeasures, TransientMeasures, flatten)

if TYPE_CHECKING:  # the optimizer is imported only where an optimization runs
    from ocp.optimize.options import StiffnessOptions

EXTRA_FLIPS = (("smoothing", 0.0),)
"""Numerical devices flipped beside the discrete choices: smoothing 0 is the exact non-smooth model."""
SCALE_VARIANTS = ("C_in", "inertia", "aero")
"""What a diagnostic scale s multiplies: ``C_in`` the input-torque coefficient alone;
``inertia`` all four coefficients (k_s, k_r, k_d, C_in), i.e. a reference inertia
I_ref = s I_xx in the nondimensionalization; ``aero`` the air density (every aerodynamic force
and moment, lift included)."""
PARAMS = ("k_s", "k_r", "k_d", "C_in")
EARLY_FRACTION = 0.5
"""Part of each half stroke counted as "early" (its first half) by :func:`half_strokes`."""
LATE_FRACTION = 0.25
"""Part of each half stroke counted as "near its end" (its last quarter)."""


# --------------------------------------------------------------------------- choices

@dataclass(frozen=True)
class Choice:
    """One model and analysis of a sensitivity study: the default or one field flipped.

    Attributes
    ----------
    name : str
        The flipped field of ``conventions`` or ``analysis`` ("default" for none).
    value : str, int, float or None
        Its value (None for the default).
    conventions : Conventions
    analysis : ocp.analysis.Analysis
    """

    name: str
    value: str | int | float | None
    conventions: Conventions
    analysis: Analysis = field(default_factory=Analysis)

    @property
    def label(self) -> str:
        return "default" if self.name == "default" else f"{self.name}={self.value}"


def one_at_a_time(base: Conventions | None = None, extra: Sequence = EXTRA_FLIPS,
                  analysis: Analysis | None = None) -> list[Choice]:
    """The base, then every discrete choice of the physics and of the analysis flipped alone to
    each other allowed value.

    Parameters
    ----------
    base : Conventions, optional
        Default ``Conventions()``.
    extra : sequence of (field, value)
        Further single-field flips of Conventions (default: smoothing 0); one equal to the base is skipped.
    analysis : ocp.analysis.Analysis, optional
        The base analysis (default ``Analysis()``).

    Returns
    -------
    list of Choice
        ``[default, Conventions flips ..., Analysis flips ..., extra flips ...]``; each flip
        differs from the base in exactly one field.
    """
    base, analysis = base or Conventions(), analysis or Analysis()
    out = [Choice("default", None, base, analysis)]
    for name, allowed in Conventions.choices().items():
        for value in allowed:
            if value != getattr(base, name):
                out.append(Choice(name, value, base.with_(**{name: value}), analysis))
    for name, allowed in Analysis.choices().items():
        for value in allowed:
            if value != getattr(analysis, name):
                out.append(Choice(name, value, base, analysis.with_(**{name: value})))
    for name, value in extra:
        if getattr(base, name) != value:
            out.append(Choice(name, value, base.with_(**{name: value}), analysis))
    return out


@dataclass(frozen=True)
class SensitivityRow:
    """What one choice of a sensitivity study measured.

    Attributes
    ----------
    choice : Choice
    status : str
        "ok", or "refused: why" when the measurement refused the choice.
    wall_s : float
        Wall time of the measurement [s].
    measured : Measurements or None
        None when refused.
    """

    choice: Choice
    status: str
    wall_s: float
    measured: Measurements | None = None

    def flat(self) -> dict:
        """The sensitivity table's row: ``choice`` (label), ``field``, ``value``, then
        :func:`studies.measurements.flatten` of :attr:`measured`, ``status``, ``wall_s``."""
        return {"choice": self.choice.label, "field": self.choice.name, "value": self.choice.value,
                **(flatten(self.measured) if self.measured is not None else {}), "status": self.status,
                "wall_s": self.wall_s}


def run_sensitivity(choices: Sequence[Choice], measure: Callable[[Conventions, Analysis], Measurements],
                    progress: Callable[[str], None] | None = None) -> list[SensitivityRow]:
    """One :class:`SensitivityRow` per choice, of what ``measure(conventions, analysis)`` returns.

    A choice that ``measure`` refuses (ValueError, RuntimeError) gets ``status = "refused: ..."``
    and no measurements; the others go on.
    """
    say = progress or (lambda line: None)
    rows = []
    for ch in choices:
        tic = time.perf_counter()
        try:
            measured, status = measure(ch.conventions, ch.analysis), "ok"
        except (ValueError, RuntimeError) as err:
            measured, status = None, f"refused: {str(err).strip().splitlines()[0]}"
        wall = time.perf_counter() - tic
        say(f"sensitivity {ch.label}: {status} ({wall:.1f} s)")
        rows.append(SensitivityRow(ch, status, wall, measured))
    return rows


# --------------------------------------------------------------------- measurements

def _rolled_to_reversal(dphi: np.ndarray) -> int:
    """Index of the first sample where the stroke rate turns from < 0 to >= 0 (0 if none)."""
    s = np.sign(dphi)
    s[s == 0] = 1
    turns = np.flatnonzero((np.roll(s, 1) < 0) & (s > 0))
    return int(turns[0]) if turns.size else 0


def half_strokes(dphi, lift) -> dict:
    """Lift over the two half strokes of one uniformly sampled periodic wingbeat.

    The wingbeat is rolled to start at a stroke reversal (dphi turning positive); half 1 is
    the stroke with dphi >= 0, half 2 the one with dphi < 0 (each one contiguous arc).

    Parameters
    ----------
    dphi : array (N,)
        Stroke rate over one wingbeat, end point excluded [any unit].
    lift : array (N,)
        Instantaneous lift on the same samples [any unit; results are in it].

    Returns
    -------
    dict
        For k = 1, 2: ``mean_k`` mean lift; ``peak_pos_k`` position of the lift maximum within
        the half stroke (0 start, 1 end); ``early_k`` mean lift over its first
        :data:`EARLY_FRACTION`; ``late_min_k`` minimum lift over its last :data:`LATE_FRACTION`;
        ``fraction_k`` the half's share of the wingbeat. NaN when the stroke does not reverse.
    """
    dphi, lift = np.asarray(dphi, float), np.asarray(lift, float)
    if dphi.shape != lift.shape or dphi.ndim != 1 or dphi.size < 4:
        raise ValueError(f"dphi and lift must be 1-D of the same length >= 4, got {dphi.shape}, {lift.shape}")
    nan = {f"{k}_{i}": math.nan for k in ("mean", "peak_pos", "early", "late_min", "fraction") for i in (1, 2)}
    if not ((dphi > 0).any() and (dphi < 0).any()):
        return nan
    i0 = _rolled_to_reversal(dphi)
    d, f = np.roll(dphi, -i0), np.roll(lift, -i0)
    neg = np.flatnonzero(d < 0)
    split = int(neg[0])
    out = {}
    for k, seg in ((1, f[:split]), (2, f[split:])):
        n = seg.size
        early = seg[:max(1, int(round(EARLY_FRACTION * n)))]
        late = seg[n - max(1, int(round(LATE_FRACTION * n))):]
        out.update({f"mean_{k}": float(seg.mean()), f"peak_pos_{k}": float(np.argmax(seg) / max(n - 1, 1)),
                    f"early_{k}": float(early.mean()), f"late_min_{k}": float(late.min()),
                    f"fraction_{k}": n / d.size})
    return out


def asymmetry(a: float, b: float) -> float:
    """|a - b| / (|a| + |b|): 0 for equal half strokes, 1 when one carries everything."""
    den = abs(a) + abs(b)
    return abs(a - b) / den if den > 0 else 0.0


def force_effectiveness(F_body) -> float:
    """Mean vertical force over the mean magnitude of the aerodynamic force, (3, N) -> [-].

    1: all the force lifts; near 0: the force mostly points in non-effective directions.
    """
    F = np.asarray(F_body, float)
    mag = np.linalg.norm(F, axis=0).mean()
    return float(F[2].mean() / mag) if mag > 0 else math.nan


def map_statistics(rows: Sequence[dict]) -> MapStatistics:
    """Correlation of L and PL over a map's ok cases and its region shares (studies.regions rule).

    Parameters
    ----------
    rows : sequence of dict
        The map's cases: k_r, k_d, L, PL, status and the columns ``studies.regions.classify_regions`` reads.

    Returns
    -------
    MapStatistics
        Shares of regions 1..4 and "none", the largest region, the ok cases, the Pearson
        correlation of L and PL and the (k_r, k_d) of the L and PL maxima (from 3 ok cases).
    """
    rows = [dict(r) for r in rows]
    regions = classify_regions(rows) if rows else []
    shares = region_shares(regions)
    ok = [r for r, g in zip(rows, regions) if g != ""]
    counts = {s["region"]: s["n_cases"] for s in shares if s["region"] != "none"}
    out = dict(share={s["region"]: s["share"] for s in shares},
               largest_region=max(counts, key=counts.get) if ok else None, n_ok=len(ok), L_PL_corr=math.nan)
    if len(ok) >= 3:
        L, PL = np.array([r["L"] for r in ok]), np.array([r["PL"] for r in ok])
        out["L_PL_corr"] = float(np.corrcoef(L, PL)[0, 1]) if L.std() > 0 and PL.std() > 0 else math.nan
        iL, iP = int(np.argmax(L)), int(np.argmax(PL))
        out.update(L_max_k_r=ok[iL]["k_r"], L_max_k_d=ok[iL]["k_d"], PL_max_k_r=ok[iP]["k_r"],
                   PL_max_k_d=ok[iP]["k_d"])
    return MapStatistics(**out)


def transient_measures(sim: Simulator, res: SimulationResult) -> TransientMeasures:
    """Half-stroke lift (in units of L), force effectiveness and angles of one transient's last wingbeat.

    A failed transient gives its status alone (every number NaN).
    """
    if not res.success:
        return TransientMeasures(status=res.status)
    dense = sim.dense_outputs(res)
    mask = res.t >= res.t[-1] - 1 + 0.5 / sim.options.samples_per_wingbeat  # one wingbeat, end point once
    to_L = sim.options.analysis.lift_wings / sim.model.morphology.weight
    hs = half_strokes(res.x[3, mask], to_L * dense["lift"][mask])
    return TransientMeasures(**hs, asymmetry=asymmetry(hs["mean_1"], hs["mean_2"]),
                             effectiveness=force_effectiveness(dense["F_body"][:, mask]), L=res.L, PL=res.PL,
                             stroke_amp_deg=math.degrees(res.stroke_amp),
                             rotation_amp_deg=math.degrees(res.rotation_amp),
                             deviation_min_deg=math.degrees(res.deviation_min),
                             deviation_max_deg=math.degrees(res.deviation_max), status=res.status)


# --------------------------------------------------------------------------- scales

def rms_log_error(ours: Sequence[tuple], paper: Sequence[tuple], floor: float = 1e-6) -> float:
    """Root mean square of ln(ours / paper) over every (L, PL) pair, both quantities.

    A non-finite or non-positive value of ours counts as ``floor`` (a large error, so that a
    fit never prefers a failed or lift-less point).
    """
    ours, paper = np.asarray(ours, float), np.asarray(paper, float)
    if ours.shape != paper.shape:
        raise ValueError(f"ours and paper must have the same shape, got {ours.shape} and {paper.shape}")
    o = np.where(np.isfinite(ours) & (ours > 0), ours, floor)
    return float(np.sqrt(np.mean(np.log(o / paper) ** 2)))


@dataclass(frozen=True)
class ScaleFit:
    """A fitted positive scale.

    Attributes
    ----------
    scale : float
        Best s found [-].
    error : float
        Objective at ``scale``.
    status : str
        "ok", or "at bound" when the minimum sits on an end of the search interval.
    n_evaluations : int
    history : tuple of (s, error)
        Every evaluation, scan first.
    """

    scale: float
    error: float
    status: str
    n_evaluations: int
    history: tuple = field(repr=False, default=())


def fit_log_scale(objective: Callable[[float], float], bounds=(0.25, 64.0), n_scan: int = 9,
                  xatol: float = 1e-3, maxiter: int = 40) -> ScaleFit:
    """Minimize ``objective(s)`` over s in ``bounds`` (s > 0) in ln s.

    A scan at ``n_scan`` log-spaced points finds the best basin; scipy's bounded
    ``minimize_scalar`` then refines it between the scan's neighbours of the best point
    (``xatol`` in ln s).
    """
    from scipy.optimize import minimize_scalar

    lo, hi = float(bounds[0]), float(bounds[1])
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"bounds must satisfy 0 < lo < hi < inf, got {bounds}")
    if n_scan < 3:
        raise ValueError(f"n_scan must be >= 3, got {n_scan}")
    history = []

    def f(u):
        s = math.exp(u)
        e = float(objective(s))
        history.append((s, e))
        return e if math.isfinite(e) else math.inf

    grid = np.linspace(math.log(lo), math.log(hi), n_scan)
    vals = [f(u) for u in grid]
    i = int(np.argmin(vals))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, n_scan - 1)]
    res = minimize_scalar(f, bounds=(a, b), method="bounded", options=dict(xatol=xatol, maxiter=maxiter))
    best_s, best_e = min(history, key=lambda h: h[1])
    at_bound = math.isclose(best_s, lo, rel_tol=10 * xatol) or math.isclose(best_s, hi, rel_tol=10 * xatol)
    status = "at bound" if at_bound else ("ok" if res.success else f"not converged: {res.message}")
    return ScaleFit(best_s, best_e, status, len(history), tuple(history))


def scaled_params(params: dict, variant: str, s: float) -> dict:
    """k_s, k_r, k_d, C_in with the coefficient scale of ``variant`` (``aero`` leaves them alone)."""
    if variant not in SCALE_VARIANTS:
        raise ValueError(f"variant must be one of {SCALE_VARIANTS}, got {variant!r}")
    p = {k: float(params[k]) for k in PARAMS}
    if variant == "C_in":
        p["C_in"] *= s
    elif variant == "inertia":
        p = {k: v * s for k, v in p.items()}
    return p


def scaled_table_ii(cases: dict, variant: str, s: float, options: ShootingOptions,
                    conventions: Conventions | None = None, morphology: Morphology | None = None,
                    simulator: Simulator | None = None) -> dict:
    """(L, PL) of every case from rest with scale ``s`` applied as ``variant``.

    ``cases`` maps a name to its k_s, k_r, k_d, C_in. ``simulator`` (of the unscaled model)
    is reused for the coefficient variants; ``aero`` builds a model with rho_air * s.
    Failed cases give (nan, nan).
    """
    if variant == "aero":
        morph = morphology or Morphology.fruit_fly()
        sim = Simulator(build_model(conventions, morph.with_(rho_air=morph.rho_air * s)), options)
    else:
        sim = simulator or Simulator(build_model(conventions, morphology), options)
    out = {}
    for name, p in cases.items():
        try:
            r = sim.run(**scaled_params(p, variant, s))
            out[name] = (r.L, r.PL) if r.success else (math.nan, math.nan)
        except (ValueError, RuntimeError):
            out[name] = (math.nan, math.nan)
    return out


# --------------------------------------------------------------------------- tables

BESIDE_COLUMNS = ("section", "quantity", "paper", "ours", "difference", "ratio", "unit", "note")


def beside(rows: Sequence[dict]):
    """DataFrame of :data:`BESIDE_COLUMNS`: ``difference = ours - paper``, ``ratio = ours / paper``.

    Each row needs section, quantity, paper, ours; unit and note are optional.
    """
    import pandas as pd

    out = []
    for r in rows:
        p, o = float(r["paper"]), float(r["ours"])
        out.append(dict(section=r["section"], quantity=r["quantity"], paper=p, ours=o, difference=o - p,
                        ratio=o / p if p != 0 else math.nan, unit=r.get("unit", ""), note=r.get("note", "")))
    return pd.DataFrame(out, columns=list(BESIDE_COLUMNS))


# ----------------------------------------------------------------- one conventions set

@dataclass(frozen=True)
class MeasureOptions:
    """What :func:`measure_conventions` computes for one set of conventions.

    Attributes
    ----------
    shooting : ShootingOptions
        Transients from rest (paper: 40 wingbeats, last 10 averaged).
    cycle_mesh : Collocation or None
        Mesh of R3's periodic cycle (None: skipped).
    map_k_r, map_k_d : tuple of float
        Coarse k_r x k_d map at k_s = 33.92, C_in = 21 (empty: skipped).
    stiffness : StiffnessOptions or None
        Collocation optimizer settings (None: optimizations skipped).
    c_in_B : tuple of float
        C_in of the category B optima (must include 21 for the sensitivity table).
    c_in_A : tuple of float
        C_in of the category A optima (compared with B at the same C_in).
    min_lift : float
        Lift bound of the optimizations [-]; the paper's is 1, below which our model stays
        (max L at L >= 1 is reported as the phase-1 result either way).
    """

    shooting: ShootingOptions = field(default_factory=lambda: ShootingOptions(n_wingbeats=40, n_average=10))
    cycle_mesh: Collocation | None = Collocation(n_intervals=20, degree=4)
    map_k_r: tuple = (2.0, 8.0, 14.0, 20.0)
    map_k_d: tuple = (30.0, 230.0, 630.0, 1410.0, 2010.0)
    stiffness: StiffnessOptions | None = None
    c_in_B: tuple = (17.0, 21.0, 25.0)
    c_in_A: tuple = (21.0,)
    min_lift: float = 0.08


def measure_conventions(conventions: Conventions, cases: dict, options: MeasureOptions,
                        progress: Callable[[str], None] | None = None,
                        analysis: Analysis | None = None) -> Measurements:
    """Every quantity the sensitivity table and the claim checks need, for one model.

    Builds the model once. ``cases`` maps R1..R4 to their k_s, k_r, k_d, C_in. ``analysis``
    (default ``Analysis()``) replaces the one of every option in ``options``.

    Returns
    -------
    Measurements
        Table II from rest of every case, the transients of R1-R3
        (:func:`transient_measures`), R3's collocation orbit and Floquet verdict (with
        ``options.cycle_mesh``), the coarse map's statistics (:func:`map_statistics`), and with
        optimizations category B's and A's optima (:func:`optima_measures`) with
        ``opt_status`` "ok" or the optimizer's refusal. ``min_lift`` is left unset: the
        optimizations here are a sensitivity probe, not Section IV's problem.
    """
    say = progress or (lambda line: None)
    analysis = analysis or Analysis()
    options = with_analysis(options, analysis)
    model = build_model(conventions)
    sim = Simulator(model, options.shooting)
    table, transients, cycles, stats, categories, opt_status = {}, {}, {}, None, {}, None
    for name, p in cases.items():
        r = sim.run(**{k: float(p[k]) for k in PARAMS})
        table[name] = TableIIMeasures(r.L, r.PL) if r.success else TableIIMeasures()
        if name in ("R1", "R2", "R3"):
            transients[name] = transient_measures(sim, r)
    if options.cycle_mesh is not None and "R3" in cases:
        cycles["R3"] = _r3_cycle(model, cases["R3"], options.cycle_mesh, analysis)
    if options.map_k_r and options.map_k_d:
        r3 = cases.get("R3", {"k_s": 33.92, "C_in": 21.0})
        rows = []
        for k_r in options.map_k_r:
            for k_d in options.map_k_d:
                res = sim.run(float(r3["k_s"]), k_r, k_d, float(r3["C_in"]))
                rows.append(dict(k_r=k_r, k_d=k_d, L=res.L, PL=res.PL, status=res.status,
                                 stroke_amp_deg=math.degrees(res.stroke_amp),
                                 rotation_amp_deg=math.degrees(res.rotation_amp),
                                 deviation_min_deg=math.degrees(res.deviation_min),
                                 deviation_max_deg=math.degrees(res.deviation_max)))
        stats = map_statistics(rows)
    if options.stiffness is not None:
        try:
            categories, opt_status = category_measures(model, options), "ok"  # options carry the analysis
        except (ValueError, RuntimeError) as err:
            opt_status = f"refused: {str(err).strip().splitlines()[0]}"
    say(f"measured {conventions}, {analysis}")
    return Measurements(table_ii=table, transients=transients, cycles=cycles, map=stats, categories=categories,
                        opt_status=opt_status)


def _r3_cycle(model, p: dict, mesh: Collocation, analysis: Analysis) -> CycleMeasures:
    from ocp.periodic.problem import PeriodicProblem

    solver = PeriodicProblem(model, analysis=analysis).transcribe(mesh)
    params = {k: float(p[k]) for k in PARAMS}
    res = solver.solve(**params, guess="shooting")
    if not res.success:
        alt = solver.solve(**params, guess="harmonic")
        res = alt if alt.success else res
    return CycleMeasures(status=res.status, success=bool(res.success), L=res.L, PL=res.PL, stable=res.stable,
                         max_floquet=res.max_floquet_modulus, residual=res.periodicity_residual)


def category_measures(model, options: MeasureOptions) -> dict:
    """Category B over ``options.c_in_B`` and A over ``options.c_in_A`` at ``options.min_lift``.

    Returns ``{"B": CategoryMeasures, "A": ...}`` (a category without C_in is left out).
    Raises ValueError when the optimizer refuses the conventions (e.g. first-harmonic
    amplitudes). Without checks (no Floquet or transient): the Fourier rows come from the
    NLP's own orbit.
    """
    from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category

    out = {}
    for cat, c_ins in (("B", options.c_in_B), ("A", options.c_in_A)):
        if not c_ins:
            continue
        opt = StiffnessOptimizer(cat, model, options.stiffness, min_lift=options.min_lift, **paper.problem_args(cat))
        out[cat] = optima_measures(optimize_category(opt, c_ins, check=False, cases=paper.case_names(cat, c_ins)),
                                   opt.options.analysis,
                                   opt.options.n_harmonics)
    return out


def optima_measures(results, analysis: Analysis, n_harmonics: int = 5,
                    mean_PL_L1: float | None = None) -> CategoryMeasures:
    """Measurements of one category's optima (``ocp.optimize.problem.OptimumResult`` list).

    Per C_in an :class:`OptimumMeasures`: status, max_L (phase 1: the best attainable L), PL,
    L, k_s, k_r, k_d, lift_active and, for a feasible optimum with an orbit, the Table IV
    Fourier rows of its orbit (the optimizer's own column when it has one) and
    deviation_amp_deg. With 3 or more feasible optima the line k_s(C_in) (slope 0 and r2 NaN
    when k_s is constant, e.g. on a bound); gamma_phi [deg] by C_in; the mean PL of the
    feasible optima (NaN if none). ``mean_PL_L1`` is passed through.
    """
    optima, gamma = {}, {}
    for res in results:
        o = dict(status=res.status, max_L=res.extra.get("max_L", math.nan), PL=res.PL if res.success else math.nan,
                 L=res.L if res.success else math.nan, k_s=res.k_s, k_r=res.k_r, k_d=res.k_d,
                 lift_active=res.extra.get("lift_active") if res.success else None)
        per = res.extra.get("refined_periodic") or res.extra.get("periodic")
        if res.success and per is not None and per.success:
            # the optimizer's own Table IV column (of the refined orbit when it was refined)
            ft = res.extra.get("fourier") or fourier_table(per.t[:-1], per.x[:, :-1], analysis.fourier_basis,
                                                           analysis.deviation_phase, n_harmonics)
            o.update(fourier=dict(ft), deviation_amp_deg=res.deviation_amp_deg)
            gamma[float(res.C_in)] = ft["gamma_phi_deg"]
        optima[float(res.C_in)] = OptimumMeasures(**o)
    ok = [r for r in results if r.success]
    line = {}
    if len(ok) >= 3:
        fit = line_fit([r.C_in for r in ok], [r.k_s for r in ok], min_points=3)
        line = dict(k_s_slope=fit["slope"], k_s_r2=fit["r2"])
    return CategoryMeasures(optima=optima, mean_PL=float(np.mean([r.PL for r in ok])) if ok else math.nan,
                            gamma_phi_by_C_in=gamma, mean_PL_L1=mean_PL_L1, **line)


def _table_ii_pairs(m: Measurements | None, reference: Measurements | None, cases: Sequence[str]):
    """((label, ours, reference)) of L and PL of every case, e.g. ("L_R1", 1.2, 1.35); None is all NaN."""
    m, reference = m or Measurements(), reference or Measurements()
    return [(f"{q}_{c}", getattr(m.case(c), q), getattr(reference.case(c), q)) for c in cases for q in ("L", "PL")]


def table_ii_shift(m: Measurements | None, reference: Measurements | None,
                   cases: Sequence[str] = ("R1", "R2", "R3", "R4")) -> float:
    """RMS of ln(m / reference) over Table II's L and PL of ``cases``: how far a choice moves Table II.

    NaN when any value is missing or not positive in either (a log change is then undefined);
    ``None`` (a refused choice) has every value missing.
    """
    vals = []
    for _, a, b in _table_ii_pairs(m, reference, cases):
        if not (a > 0 and b > 0):
            return math.nan
        vals.append(math.log(a / b))
    return float(np.sqrt(np.mean(np.square(vals))))


def table_ii_max_change(m: Measurements | None, reference: Measurements | None,
                        cases: Sequence[str] = ("R1", "R2", "R3", "R4")) -> tuple:
    """Largest |m / reference - 1| over Table II's L and PL and where it is, e.g. (2.01, "L_R1").

    Defined for sign changes too (where :func:`table_ii_shift` is not); (nan, "") if a value is missing.
    """
    best, where = -1.0, ""
    for k, a, b in _table_ii_pairs(m, reference, cases):
        if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
            return math.nan, ""
        d = abs(a / b - 1)
        if d > best:
            best, where = d, k
    return best, where


# ----------------------------------------------------------- readings side by side

def readings_beside(primary: Conventions, analysis: Analysis | None = None) -> list[tuple[str, Conventions, Analysis]]:
    """``(primary, analysis)`` first, then every named reading of the paper (``ocp.analysis.reading``)
    that differs from it, each as (label, conventions, analysis); the label is the reading's
    name (``ocp.analysis.reading_name``: "custom" for a pair that is no named reading)."""
    from ocp.analysis import READINGS, reading, reading_name

    analysis = analysis or Analysis()
    out = [(reading_name(primary, analysis), primary, analysis)]
    out += [(name, *pair) for name in READINGS if (pair := reading(name)) != (primary, analysis)]
    return out


TABLE_II_QUANTITIES = (("L", "-"), ("PL", "s/m"), ("stroke_amp_deg", "deg"), ("rotation_amp_deg", "deg"),
                       ("deviation_min_deg", "deg"), ("deviation_max_deg", "deg"))
"""Quantities of Table II side by side: the paper's L and PL, the amplitudes its Section III quotes."""


def table_ii_rows(table, quoted: dict | None = None) -> list[dict]:
    """One model's Table II as rows ``{case, quantity, unit, relation, paper, ours}``.

    Parameters
    ----------
    table : DataFrame
        ``studies.cases.table_ii``: case, L, PL, L_paper, PL_paper and the amplitude columns
        of :data:`TABLE_II_QUANTITIES` [deg].
    quoted : dict, optional
        (case, quantity) -> (relation, value): what the paper's text quotes beside Table II
        (e.g. ``("R1", "rotation_amp_deg"): (">", 120.0)``); a quantity it does not quote
        gets paper NaN and relation "".
    """
    quoted = quoted or {}
    rows = []
    for _, r in table.iterrows():
        for q, unit in TABLE_II_QUANTITIES:
            if q in ("L", "PL"):
                rel, p = "=", float(r[f"{q}_paper"])
            else:
                rel, p = quoted.get((r["case"], q), ("", math.nan))
            rows.append(dict(case=r["case"], quantity=q, unit=unit, relation=rel, paper=float(p), ours=float(r[q])))
    return rows


def beside_readings(rows_by_label: dict, keys: Sequence[str]):
    """Rows of several models merged on ``keys``, ours of each model in a column of its label.

    Parameters
    ----------
    rows_by_label : dict
        Label -> rows (dicts with ``keys``, ``ours`` and any descriptors such as unit,
        relation, paper), in column order.
    keys : sequence of str
        The columns that identify a row (e.g. case and quantity).

    Returns
    -------
    DataFrame
        ``keys``, the descriptors (from the first model that has the row), then one column
        per label; a row one model lacks is blank (NaN) in its column. Row order: the first
        model's, then rows only later models have.
    """
    import pandas as pd

    order, desc, ours = [], {}, {lab: {} for lab in rows_by_label}
    for lab, rows in rows_by_label.items():
        for r in rows:
            k = tuple(r[c] for c in keys)
            if k not in desc:
                order.append(k)
                desc[k] = {c: v for c, v in r.items() if c != "ours"}
            ours[lab][k] = r["ours"]
    out = [{**desc[k], **{lab: ours[lab].get(k, math.nan) for lab in rows_by_label}} for k in order]
    return pd.DataFrame(out)


def is_verified(res, refine_tol: float = REFINE_TOL) -> bool:
    """An optimum that counts: status "ok", stable (its Floquet multipliers) and not measured
    off periodicity (a reported orbit whose residual exceeds ``refine_tol``: its refinement
    failed), as ``studies.category.summarize`` counts them (the optimizer reports only optima
    that the transient from rest also reaches)."""
    extra = getattr(res, "extra", None)
    res_p = extra.get("periodicity_residual", math.nan) if hasattr(extra, "get") else math.nan
    try:
        periodic = not (math.isfinite(float(res_p)) and float(res_p) > refine_tol)
    except (TypeError, ValueError):  # None: not measured
        periodic = True
    return bool(res.success and res.stable is not None and bool(res.stable) and periodic)


def line_fit(x, y, min_points: int = 2) -> dict:
    """The line y = a + b x through the finite points: least squares with R^2 from 3 points,
    the exact line through 2 (R^2 NaN), NaN below ``min_points``; a constant y (e.g. k_s pinned
    at its bound: a line through noise would fake an R^2) gives slope 0, R^2 NaN and
    ``constant=True``.

    Returns ``slope``, ``intercept``, ``r2``, ``n`` (and ``constant`` for a constant y).
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y)
    x, y = x[m], y[m]
    n = int(x.size)
    if n < max(2, min_points) or np.ptp(x) == 0:
        return dict(slope=math.nan, intercept=math.nan, r2=math.nan, n=n)
    if np.ptp(y) <= 1e-6 * max(float(np.max(np.abs(y))), 1.0):
        return dict(slope=0.0, intercept=float(y.mean()), r2=math.nan, n=n, constant=True)
    b, a = np.polyfit(x, y, 1)
    r2 = math.nan
    if n >= 3:
        r2 = 1.0 - float(np.sum((y - (a + b * x)) ** 2)) / float(np.sum((y - y.mean()) ** 2))
    return dict(slope=float(b), intercept=float(a), r2=r2, n=n)


SECTION_IV_KINEMATICS = ("A_phi1_deg", "gamma_phi_deg", "delta_psi_deg", "delta_theta_deg")
"""Table IV rows of the Section IV summary: the stroke amplitude (the text's "about 55 deg")
and the phases."""


def table_iv_means(optima, paper_iv, row: str) -> dict:
    """Our mean of Table IV ``row`` over ``optima`` beside the paper's over the same cases.

    Parameters
    ----------
    optima : sequence of OptimumResult
        Their ``extra["fourier"]`` columns are read (cases named as Table IV's, e.g. B3).
    paper_iv : DataFrame
        The paper's Table IV indexed by row, one column per case.
    row : str

    Returns
    -------
    dict
        ``ours``, ``paper`` (means over the cases both have), ``diff`` (mean of ours - paper,
        phases wrapped to (-180, 180] case by case, so that -179 vs 179 is 2 deg apart),
        ``n``. Phases (``gamma_*``, ``delta_*``): ``ours`` is ``paper + diff``, the mean
        on the paper's branch.
    """
    o, p = [], []
    for r in optima:
        f = r.extra.get("fourier") or {}
        if r.case in paper_iv.columns and row in paper_iv.index:
            a, b = float(f.get(row, math.nan)), float(paper_iv.loc[row, r.case])
            if math.isfinite(a) and math.isfinite(b):
                o.append(a)
                p.append(b)
    if not o:
        return dict(ours=math.nan, paper=math.nan, diff=math.nan, n=0)
    o, p = np.array(o), np.array(p)
    phase = row.startswith(("gamma_", "delta_"))
    d = wrap_deg(o - p) if phase else o - p
    ours = float(p.mean() + d.mean()) if phase else float(o.mean())
    return dict(ours=ours, paper=float(p.mean()), diff=float(d.mean()), n=int(o.size))


def _paper_mean(paper_iv, row: str, cases) -> float:
    cols = [c for c in cases if c in paper_iv.columns]
    if row not in paper_iv.index or not cols:
        return math.nan
    v = np.array([float(paper_iv.loc[row, c]) for c in cols], float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def section_iv_rows(results: dict, thresholds: dict, paper_iv, paper_mean_pl: dict, paper_threshold: dict,
                    paper_a_phi1: float, relaxed: dict | None = None, relaxed_min_lift: float = math.nan) -> list[dict]:
    """One model's Section IV summary as rows ``{category, quantity, unit, paper, ours}``.

    Per category: verified optima (:func:`is_verified`) out of the C_in optimized, their mean
    PL, how many sit on the lift bound, the k_s(C_in) line (:func:`line_fit`), the means of
    :data:`SECTION_IV_KINEMATICS` over the verified optima beside the paper's Table IV over
    the same cases (:func:`table_iv_means`; the text's "about 55 deg" of A_phi1 as a row of
    its own), the smallest C_in with max L >= 1; then the A -> B change of mean PL.

    Parameters
    ----------
    results : dict
        Category -> list of OptimumResult under L >= 1 (``ocp.optimize.stiffness.optimize_category``).
    thresholds : dict
        Category -> ThresholdResult or None (not searched).
    paper_iv : DataFrame
        The paper's Table IV indexed by row, one column per case.
    paper_mean_pl, paper_threshold : dict
        Category -> the paper's mean PL [s/m], smallest C_in with L >= 1 (NaN: not given).
    paper_a_phi1 : float
        The text's A_phi1 [deg].
    relaxed : dict, optional
        Category -> OptimumResult list under ``relaxed_min_lift`` (run when L >= 1 left a
        category without an optimum): their verified count, mean PL and A -> B change are
        added as "EXTRA at min_lift ..." rows, not the paper's problem (paper blank).
    """
    rows, mean = [], {}
    for cat in sorted(results):
        res = list(results[cat])
        ok = [r for r in res if is_verified(r)]
        cases = [r.case for r in res]

        def add(quantity, unit, paper, ours):
            rows.append(dict(category=cat, quantity=quantity, unit=unit, paper=paper, ours=ours))

        mean[cat] = float(np.mean([r.PL for r in ok])) if ok else math.nan
        # Table IV has an optimum at every C_in of both categories
        add("verified optima / C_in", "", f"{len(res)}/{len(res)}", f"{len(ok)}/{len(res)}")
        add("mean PL", "s/m", float(paper_mean_pl.get(cat, math.nan)), mean[cat])
        add("lift bound active", "", "all", f"{sum(bool(r.extra.get('lift_active')) for r in ok)}/{len(ok)}")
        fit = line_fit([r.C_in for r in ok], [r.k_s for r in ok])
        add("k_s vs C_in: slope", "1/C_in", "> 0 (linear)", fit["slope"])
        add("k_s vs C_in: intercept", "-", math.nan, fit["intercept"])
        add("k_s vs C_in: R^2", "-", "linear", fit["r2"])
        a_phi1 = [float((r.extra.get("fourier") or {}).get("A_phi1_deg", math.nan)) for r in ok]
        a_phi1 = [v for v in a_phi1 if math.isfinite(v)]
        add("A_phi1 (text)", "deg", float(paper_a_phi1), float(np.mean(a_phi1)) if a_phi1 else math.nan)
        for row in SECTION_IV_KINEMATICS:
            if row == "delta_theta_deg" and cat == "A":
                continue  # no deviation in category A: Table IV has no deviation phase there
            add(f"{row} (Table IV mean)", "deg", _paper_mean(paper_iv, row, cases),
                table_iv_means(ok, paper_iv, row)["ours"])
        thr = thresholds.get(cat)
        add("smallest C_in with max L >= 1", "-", float(paper_threshold.get(cat, math.nan)),
            thr.C_in if thr is not None else math.nan)
    if "A" in mean and "B" in mean:
        pa, pb = paper_mean_pl.get("A", math.nan), paper_mean_pl.get("B", math.nan)
        a, b = mean["A"], mean["B"]
        rows.append(dict(category="A -> B", quantity="mean PL change (deviation gain)", unit="%",
                         paper=100 * (pb / pa - 1), ours=100 * (b / a - 1) if math.isfinite(a) and math.isfinite(b)
                         else math.nan))
    extra = f"EXTRA at min_lift {relaxed_min_lift:g}"
    means = {}
    for cat in sorted(relaxed or {}):
        res = list(relaxed[cat])
        ok = [r for r in res if is_verified(r)]
        means[cat] = float(np.mean([r.PL for r in ok])) if ok else math.nan
        rows.append(dict(category=cat, quantity=f"{extra}: verified optima / C_in", unit="", paper=math.nan,
                         ours=f"{len(ok)}/{len(res)}"))
        rows.append(dict(category=cat, quantity=f"{extra}: mean PL", unit="s/m", paper=math.nan, ours=means[cat]))
    if "A" in means and "B" in means:
        a, b = means["A"], means["B"]
        rows.append(dict(category="A -> B", quantity=f"{extra}: mean PL change", unit="%", paper=math.nan,
                         ours=100 * (b / a - 1) if math.isfinite(a) and math.isfinite(b) else math.nan))
    return rows


def lift_one_decides(results_l1: dict) -> bool:
    """Whether the optima under the paper's L >= 1 can decide Section IV's claims: every
    category optimized has at least one verified optimum (else the relaxed problem is needed)."""
    return bool(results_l1) and all(any(is_verified(r) for r in res) for res in results_l1.values())


def section_iv_measures(results_l1: dict, results_relaxed: dict, analysis: Analysis, n_harmonics: int,
                        relaxed_min_lift: float, threshold_B=None, searched_threshold: bool = False) -> Measurements:
    """The Section IV part of one model's :class:`Measurements` for ``studies.claims`` (empty: not optimized).

    Parameters
    ----------
    results_l1 : dict
        Category -> OptimumResult list under L >= 1.
    results_relaxed : dict
        Category -> OptimumResult list under ``relaxed_min_lift`` (may be empty when
        :func:`lift_one_decides`).
    analysis : ocp.analysis.Analysis
        Of the optima (its Fourier basis names the phases when an orbit has no Table IV column).
    n_harmonics : int
    relaxed_min_lift : float
    threshold_B : ThresholdResult, optional
        Category B's smallest C_in with max L >= 1.
    searched_threshold : bool
        Whether that threshold was searched (a missing one is then "searched: ..." not "not searched").

    Returns
    -------
    Measurements
        Only its Section IV fields: ``categories`` of the optima that decide
        (:func:`optima_measures`; each with ``mean_PL_L1``, the mean PL of its verified optima
        under L >= 1), ``min_lift`` their lift bound (1 when :func:`lift_one_decides`, else the
        relaxed one), and ``B_threshold_C_in`` with its status.
    """
    if not results_l1:
        return Measurements()
    deciding, min_lift = (results_l1, 1.0) if lift_one_decides(results_l1) else (results_relaxed, relaxed_min_lift)
    mean_l1 = {}
    for cat, res in results_l1.items():
        ok = [r.PL for r in res if is_verified(r)]
        mean_l1[cat] = float(np.mean(ok)) if ok else math.nan
    categories = {cat: optima_measures(res, analysis, n_harmonics, mean_l1.get(cat))
                  for cat, res in deciding.items()}
    categories.update({cat: CategoryMeasures(mean_PL_L1=v) for cat, v in mean_l1.items() if cat not in categories})
    threshold = {}
    if threshold_B is not None:
        threshold = dict(B_threshold_C_in=threshold_B.C_in,
                         B_threshold_status="ok" if threshold_B.status == "ok" else f"searched: {threshold_B.status}")
    elif searched_threshold:
        threshold = dict(B_threshold_C_in=math.nan, B_threshold_status="searched: failed")
    return Measurements(categories=categories, min_lift=float(min_lift), **threshold)
