"""The reproduction report: every number of the paper beside ours, under each named reading of the paper.

``python -m studies.reproduce [--out DIR] [--quick] [--sweep-csv FILE] [--min-lift-extra V] [--workers N]
[--reading NAME] [--set NAME=VALUE ...]`` writes into DIR (``--insect`` other than the fruit fly
is refused: the report compares with the paper's fruit fly):

- ``reproduction.md``: the report (header says what --quick reduced);
- ``readings_table_ii.csv``, ``readings_section_iv.csv``, ``readings_claims.csv``: Table II,
  the Section IV summary and every claim's verdict (and evidence) side by side, one column
  per reading of the paper;
- ``beside.csv``: every scalar the paper publishes beside ours (difference = ours - paper);
- ``table_ii.csv`` (from rest and periodic cycles), ``kinematics.csv``, ``figure4_regions.csv``
  (plus ``sweep.csv``, the map, unless ``--sweep-csv`` names an existing one),
  ``categories.csv`` (per C_in under L >= 1, thresholds, the relaxed optima where needed),
  ``table_iv.csv`` (row by row), ``claims.csv``, ``sensitivity.csv``, ``survival.csv``,
  ``scale_fit.csv`` and ``scale_table_ii.csv`` (the DIAGNOSIS), ``run.json``;
- ``sweep_<reading>.csv``: the Figure 4 map of each further reading.

The model is the reading that ``--reading``/``--set`` choose, by default the paper-implied
reading ``dynamics.Conventions()`` with ``ocp.analysis.Analysis()`` (tau_0 = C_in I_xx f omega,
Table IV's phases in the cosine basis; the power audit of ``studies.audit`` says why). That *primary*
model carries every section as before; the other named reading(s) of ``ocp.analysis.READINGS`` (for the
default: the literal one, tau_0 = C_in I_xx f^2 and the sine basis as printed) are measured
the same way, with the same plan, and shown beside it in the side-by-side section (Table II,
the Section IV summary, the claims). The sensitivity study and the scale diagnosis are of the
primary model only; no scale of the diagnosis is applied anywhere else.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from dynamics import Conventions, Model, build_model, insects
from ocp.analysis import Analysis, with_analysis
from ocp.fourier import TABLE_IV_ROWS, wrap_deg
from ocp.interrupt import deferred_interrupt
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
from ocp.parallel.grid import KEY_COLUMNS, RESULT_COLUMNS
from ocp.parallel.store import model_record, recorded_model, same_model
from ocp.parallel.sweep import run_sweep
from ocp.periodic.collocation import Collocation
from ocp.simulate.rk4 import SweepOptions
from ocp.simulate.shooting import ShootingOptions, Simulator
from studies.audit import format_cell, markdown_table

from . import claims, paper
from .atomic import atomic_write_text, write_csv
from .cases import kinematics_vs_paper, run_cases, shooting_options, table_ii
from .category import QUICK_C_IN, stiffness_options
from .cli import analysis_from_args, check_positive, check_workers, conventions_from_args, make_parser, run_main
from .measurements import CycleMeasures, MapStatistics, Measurements, TableIIMeasures, as_float
from .records import prepare_out, write_run_record
from .reproduction import (SCALE_VARIANTS, MeasureOptions, SensitivityRow, beside, beside_readings,
                           fit_log_scale, is_verified, lift_one_decides, map_statistics, measure_conventions,
                           one_at_a_time, readings_beside, rms_log_error, run_sensitivity, scaled_table_ii,
                           section_iv_measures, section_iv_rows, table_ii_max_change, table_ii_rows, table_ii_shift,
                           transient_measures)

STUDY = "reproduce"
PAPER_GRID = {"k_r": paper.FIGURE4_K_R, "k_d": paper.FIGURE4_K_D}
"""Section III's map (studies.sweep's default)."""
QUICK_GRID = {"k_r": (2, 20, 6), "k_d": (30, 2010, 220)}
SMOKE_GRID = {"k_r": (2, 14, 12), "k_d": (70, 1410, 1340)}
MIN_LIFT_EXTRA = 0.08
"""Lift bound of the clearly labelled extra optimizations [-], run for a reading whose L >= 1
has no verified optimum in some category (the literal one): feasible for A and B at every
C_in 17..27 of the literal model (category A's max L at C_in 17 is 0.086)."""
SCALE_BOUNDS = (0.25, 64.0)
BLADE_ELEMENTS = 40
"""Span elements of the ``span_integration="blade_element"`` flip: a quadrature of the same
integral the default computes exactly (the angle of attack does not depend on span); 200
elements cost ~70 s per 40-wingbeat transient, so the flip gets 40 and no map, cycle or
optimization (an NLP over 40 elements did not build and solve within 5 minutes)."""
QUOTED_KINEMATICS = {("R3", "stroke_amp_deg"): ("=", paper.R3_KINEMATICS["stroke_amp_deg"]),
                     ("R3", "rotation_amp_deg"): ("=", paper.R3_KINEMATICS["rotation_amp_deg"]),
                     ("R3", "deviation_max_deg"): ("=", paper.R3_KINEMATICS["deviation_max_deg"]),
                     ("R1", "rotation_amp_deg"): (">", paper.R1_KINEMATICS["rotation_amp_deg_above"]),
                     ("R1", "deviation_min_deg"): ("=", paper.R1_KINEMATICS["deviation_min_deg"]),
                     ("R1", "deviation_max_deg"): ("=", paper.R1_KINEMATICS["deviation_max_deg"])}
"""The amplitudes Section III quotes beside Table II: (case, quantity) -> (relation, value [deg])."""


@dataclass(frozen=True)
class Plan:
    """Sizes of one run of the study (the same for every reading).

    Attributes
    ----------
    label : str
        "full", "quick" or "smoke" (the test's tiny run: no optimizations, no cycles).
    shooting : ShootingOptions
        Transients from rest of Table II and of the scale fit.
    cycle_mesh : Collocation or None
        Periodic cycles of R1-R4 (None: skipped).
    grid : dict
        k_r, k_d START STOP STEP of the Figure 4 map.
    sweep : SweepOptions
    stiffness : StiffnessOptions or None
        Category optimizations (None: skipped).
    c_in : tuple of float
        C_in of the Section IV optimizations (both categories, every reading).
    threshold : bool
        Search the smallest C_in at which L = 1 is attainable.
    measure : MeasureOptions
        The sensitivity run of each choice.
    scale_scan, scale_maxiter : int
        Log-spaced scan points and bounded-search iterations of each scale fit.
    """

    label: str
    shooting: ShootingOptions
    cycle_mesh: Collocation | None
    grid: dict
    sweep: SweepOptions
    stiffness: StiffnessOptions | None
    c_in: tuple
    threshold: bool
    measure: MeasureOptions
    scale_scan: int = 9
    scale_maxiter: int = 25
    reductions: tuple = field(default=())


def make_plan(mode: str, min_lift: float) -> Plan:
    """The full study, ``quick`` (fewer wingbeats, coarser meshes, 2 C_in) or ``smoke``."""
    if mode == "full":
        shoot = shooting_options(False)
        return Plan("full", shoot, Collocation(n_intervals=40, degree=4), PAPER_GRID,
                    SweepOptions(shooting=ShootingOptions()), paper.r3_start(StiffnessOptions()), paper.TABLE_IV_C_IN,
                    True,
                    MeasureOptions(shooting=ShootingOptions(n_wingbeats=40, n_average=10),
                                   stiffness=paper.r3_start(StiffnessOptions()), c_in_B=(17.0, 21.0, 25.0), c_in_A=(21.0,),
                                   min_lift=min_lift))
    quick = shooting_options(True)
    if mode == "quick":
        return Plan("quick", quick, Collocation(n_intervals=10, degree=3), QUICK_GRID,
                    SweepOptions(shooting=ShootingOptions(n_wingbeats=6, n_average=2)), stiffness_options(quick=True),
                    QUICK_C_IN, True,
                    MeasureOptions(shooting=quick, cycle_mesh=Collocation(n_intervals=10, degree=3),
                                   map_k_r=(2.0, 14.0), map_k_d=(70.0, 1410.0), stiffness=stiffness_options(quick=True),
                                   c_in_B=(21.0,), c_in_A=(21.0,), min_lift=min_lift),
                    scale_scan=5, scale_maxiter=6,
                    reductions=("transients of 6 wingbeats, the last 2 averaged (paper: 40 and 10)",
                                "periodic cycles on a 10 x 3 Radau mesh (full: 40 x 4)",
                                f"Figure 4 map on a coarse grid k_r {QUICK_GRID['k_r']}, k_d {QUICK_GRID['k_d']}",
                                "optimizations with studies.category's quick options (10 x 3 mesh, 2-point scan, "
                                f"10-wingbeat checks), C_in {', '.join(f'{c:g}' for c in QUICK_C_IN)} only: the "
                                "k_s line goes through 2 points (no R^2)",
                                "sensitivity: 2 x 2 map, category B and A at C_in 21 only",
                                "scale fits: 5 scan points, 6 refinement steps"))
    if mode == "smoke":
        tiny = ShootingOptions(n_wingbeats=3, n_average=1, samples_per_wingbeat=40)
        return Plan("smoke", tiny, None, SMOKE_GRID, SweepOptions(scheme="cvodes", shooting=tiny), None,
                    (21.0,), False,
                    MeasureOptions(shooting=tiny, cycle_mesh=None, map_k_r=(), map_k_d=(), stiffness=None,
                                   min_lift=min_lift),
                    scale_scan=3, scale_maxiter=2,
                    reductions=("SMOKE TEST: 3 wingbeats, no periodic cycles, no optimizations, 2 x 2 map",))
    raise ValueError(f"mode must be full, quick or smoke, got {mode!r}")


# ------------------------------------------------------------------------------ pieces

def measure_plan(plan: Plan, conv: Conventions) -> MeasureOptions:
    """The sensitivity measurements of one choice: blade-element quadrature gets Table II only."""
    if conv.span_integration == "blade_element":
        return replace(plan.measure, cycle_mesh=None, map_k_r=(), map_k_d=(), stiffness=None)
    return plan.measure


def figure4_map(plan: Plan, out: Path, sweep_csv: Path | None, workers: int, model=None,
                stem: str = "sweep") -> tuple[list[dict], str]:
    """Rows of the Section III map (computed with ``model`` into out/<stem>.csv, or read from ``sweep_csv``)."""
    if sweep_csv is not None:
        df = pd.read_csv(sweep_csv)
        df = df[np.isclose(df["k_s"], paper.FIGURE4_K_S) & np.isclose(df["C_in"], paper.FIGURE4_C_IN)]
        if df.empty:
            raise ValueError(f"--sweep-csv {sweep_csv} has no rows at k_s = 33.92, C_in = 21")
        return df.to_dict("records"), f"read from {sweep_csv} ({len(df)} cases; not recomputed)"
    grid = paper.figure4_grid(plan.grid["k_r"], plan.grid["k_d"])
    path = out / f"{stem}.csv"
    if path.exists():
        path.unlink()  # a stale map of another plan must not be resumed into this one
    rep = run_sweep(grid, path, plan.sweep, workers=workers, progress=False, model=model)
    rows = pd.read_csv(path).to_dict("records")
    return rows, (f"computed into {path.name}: {len(grid)} cases (k_r {plan.grid['k_r']}, k_d {plan.grid['k_d']}), "
                  f"{plan.sweep.shooting.n_wingbeats} wingbeats, {rep.n_failed} failed, {rep.wall_time:.0f} s")


def run_category(cat: str, model, plan: Plan, min_lift: float, threshold: bool, say):
    """Optima over plan.c_in (checked) and, if asked, the C_in threshold of L = min_lift."""
    with StiffnessOptimizer(cat, model, plan.stiffness, min_lift=min_lift, **paper.problem_args(cat)) as opt:
        results = optimize_category(opt, plan.c_in, progress=say, check=True, cases=paper.case_names(cat, plan.c_in))
        thr = None
        if threshold:
            thr = opt.lift_threshold(max(plan.c_in), start=results[-1], progress=say)
    return results, thr


@dataclass
class ReadingRun:
    """Everything measured under one model (one reading of the paper), at one plan.

    Attributes
    ----------
    label : str
        The reading's name ("paper-implied", "literal"; "custom" for other conventions).
    conventions : Conventions
    analysis : ocp.analysis.Analysis
    model : dynamics.Model
    table_ii : DataFrame
        ``studies.cases.table_ii`` from rest, with the periodic cycle's columns when solved.
    kinematics : DataFrame
        ``studies.cases.kinematics_vs_paper``.
    cycles : DataFrame or None
        The periodic cycles of R1-R4, indexed by case.
    map_source : str
    map_stats : MapStatistics
        ``studies.reproduction.map_statistics`` of the Figure 4 map.
    results_l1, results_relaxed : dict
        Category -> OptimumResult list under L >= 1, and under the relaxed min_lift (empty
        when L >= 1 has a verified optimum in both categories).
    thresholds : dict
        Category -> ThresholdResult (smallest C_in with max L >= 1), or None.
    measurements : Measurements
        What the claims read (``studies.measurements``).
    """

    label: str
    conventions: Conventions
    analysis: Analysis
    model: Model
    table_ii: pd.DataFrame
    kinematics: pd.DataFrame
    cycles: pd.DataFrame | None
    map_source: str
    map_stats: MapStatistics
    results_l1: dict
    results_relaxed: dict
    thresholds: dict
    measurements: Measurements

    @property
    def relaxed(self) -> bool:
        """Section IV decided on the relaxed optima (no verified optimum under L >= 1 somewhere)."""
        return bool(self.results_relaxed)


def measure_reading(label: str, conventions: Conventions, analysis: Analysis, plan: Plan, out: Path, say,
                    min_lift_extra: float, sweep_csv: Path | None = None, workers: int = 1,
                    map_stem: str = "sweep") -> ReadingRun:
    """Table II from rest (and its cycles), the Figure 4 map, Section IV and the claims'
    measurements of one model, all at ``plan`` measured with ``analysis``.

    The relaxed optimizations (``min_lift_extra``) run only when the paper's L >= 1 leaves a
    category without a verified optimum; Section IV's claims are then decided on them, capped.
    """
    def tell(line):
        say(f"[{label}] {line}")

    plan = with_analysis(plan, analysis)
    model = build_model(conventions)
    ref = paper.table_ii()
    sim = Simulator(model, plan.shooting)
    runs = run_cases(sim, ref)
    t2 = table_ii(runs, ref)
    table = {run.name: TableIIMeasures(run.result.L, run.result.PL) if run.success else TableIIMeasures()
             for run in runs}
    transients = {run.name: transient_measures(sim, run.result) for run in runs  # the claims' wingbeats
                  if run.name in ("R1", "R2", "R3") and run.result is not None}
    cycles, cyc = {}, None
    if plan.cycle_mesh is not None:
        from .limit_cycles import find_cycles
        rows, _, _ = find_cycles(ref, plan.cycle_mesh, model, n_wingbeats=plan.shooting.n_wingbeats,
                                 analysis=analysis)
        cyc = pd.DataFrame(rows).set_index("case")
        t2["L_cycle"] = t2["case"].map(cyc["L"])
        t2["PL_cycle"] = t2["case"].map(cyc["PL"])
        t2["cycle_stable"] = t2["case"].map(cyc["stable"])
        t2["cycle_status"] = t2["case"].map(cyc["status"])
        t2["L_cycle_diff"] = t2["L_cycle"] - t2["L_paper"]
        t2["PL_cycle_diff"] = t2["PL_cycle"] - t2["PL_paper"]
        if "R3" in cyc.index:
            cycles["R3"] = CycleMeasures(success=cyc.loc["R3", "status"] == "ok",
                                         stable=cyc.loc["R3", "stable"],
                                         max_floquet=as_float(cyc.loc["R3", "max_floquet_modulus"]),
                                         status=cyc.loc["R3", "status"])
    tell("Table II:\n" + t2[["case", "L", "L_paper", "PL", "PL_paper"]].to_string(index=False))
    map_rows, map_source = figure4_map(plan, out, sweep_csv, workers, model, stem=map_stem)
    stats = map_statistics(map_rows)
    tell(f"Figure 4 map: {map_source}; largest region {_region(stats)}")
    res_l1, res_x, thresholds, s4 = {}, {}, {}, Measurements()
    if plan.stiffness is not None:
        for cat in ("A", "B"):
            res_l1[cat], thresholds[cat] = run_category(cat, model, plan, 1.0, plan.threshold, tell)
        if not lift_one_decides(res_l1):
            tell(f"L >= 1 leaves a category without a verified optimum: the relaxed min_lift = {min_lift_extra:g}")
            for cat in ("A", "B"):
                res_x[cat], _ = run_category(cat, model, plan, min_lift_extra, False, tell)
        s4 = section_iv_measures(res_l1, res_x, analysis, plan.stiffness.n_harmonics, min_lift_extra,
                                 thresholds.get("B"), plan.threshold)
    m = Measurements(table_ii=table, transients=transients, cycles=cycles, map=stats, categories=s4.categories,
                     resonant_k_s=model.morphology.resonant_k_s, min_lift=s4.min_lift,
                     B_threshold_C_in=s4.B_threshold_C_in, B_threshold_status=s4.B_threshold_status)
    return ReadingRun(label, model.conventions, analysis, model, t2, kinematics_vs_paper(t2), cyc, map_source, stats,
                      res_l1, res_x, thresholds, m)


def _region(stats: MapStatistics):
    """The largest region as the report prints it (nan when no case of the map is ok)."""
    return math.nan if stats.largest_region is None else stats.largest_region


def _match(results: list, C_in: float):
    return next((r for r in results if math.isclose(r.C_in, C_in)), None)


def category_frame(results_l1: dict, results_x: dict, thresholds: dict, min_lift: float) -> pd.DataFrame:
    """Per category and C_in: the L >= 1 result (optimum or max-L point), the threshold, and the
    relaxed optimum where it was run (blank otherwise)."""
    rows = []
    for cat in ("A", "B"):
        for r1 in results_l1.get(cat, []):
            rx = _match(results_x.get(cat, []), r1.C_in)
            thr = thresholds.get(cat)
            row = dict(category=cat, case=r1.case, C_in=r1.C_in, status_L1=r1.status, verified_L1=is_verified(r1),
                       max_L=r1.extra.get("max_L", math.nan), PL_L1=r1.PL if r1.success else math.nan,
                       L_L1=r1.L if r1.success else math.nan, k_s_L1=r1.k_s, k_r_L1=r1.k_r, k_d_L1=r1.k_d,
                       lift_active_L1=r1.extra.get("lift_active") if r1.success else None,
                       max_floquet_L1=r1.max_floquet_modulus,
                       C_in_threshold_L1=thr.C_in if thr else math.nan, paper_mean_PL=paper.MEAN_PL[cat])
            if rx is not None:
                row.update(min_lift_extra=min_lift, status_extra=rx.status, k_s=rx.k_s, k_r=rx.k_r, k_d=rx.k_d,
                           PL_extra=rx.PL if rx.success else math.nan, L_extra=rx.L if rx.success else math.nan,
                           lift_active_extra=rx.extra.get("lift_active"), stable_extra=rx.stable,
                           PL_transient_extra=rx.PL_transient)
            rows.append(row)
    return pd.DataFrame(rows)


def table_iv_frame(results_l1: dict, results_x: dict) -> pd.DataFrame:
    """Table IV row by row: paper, ours at L >= 1 (the optimum, or the max-L point where status
    is not ok), ours at the relaxed min_lift where it was run."""
    ref = paper.table("table_iv_fourier").set_index("row")
    rows = []
    for cat in ("A", "B"):
        for r1 in results_l1.get(cat, []):
            rx = _match(results_x.get(cat, []), r1.C_in)
            f1 = r1.extra.get("fourier") or {}
            fx = (rx.extra.get("fourier") or {}) if rx is not None else {}
            for row in TABLE_IV_ROWS:
                p = float(ref.loc[row, r1.case]) if r1.case in ref.columns else math.nan
                o1, ox = float(f1.get(row, math.nan)), float(fx.get(row, math.nan))
                d1, dx = o1 - p, ox - p
                if row.startswith(("gamma_", "delta_")):  # phases: the difference wrapped to (-180, 180]
                    d1, dx = wrap_deg(d1), wrap_deg(dx)
                rows.append(dict(row=row, case=r1.case, C_in=r1.C_in, paper=p, ours_L1=o1, diff_L1=d1,
                                 status_L1=r1.status, ours_extra=ox, diff_extra=dx,
                                 status_extra=rx.status if rx is not None else "not run"))
    return pd.DataFrame(rows)


def scale_diagnosis(plan: Plan, cases: dict, say, model=None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Fit each scale of studies.reproduction.SCALE_VARIANTS to Table II (``model``: default ``build_model()``)."""
    names = list(cases)
    ref = paper.table_ii()
    ref_pairs = [(float(ref.loc[n, "L"]), float(ref.loc[n, "PL"])) for n in names]
    model = model or build_model()
    sim = Simulator(model, plan.shooting)
    scale = dict(conventions=model.conventions, morphology=model.morphology, simulator=sim)

    def misfit(variant):
        def f(s):
            t = scaled_table_ii(cases, variant, s, plan.shooting, **scale)
            return rms_log_error([t[n] for n in names], ref_pairs)
        return f

    unscaled = misfit("C_in")(1.0)
    fits, tables = [], []
    for variant in SCALE_VARIANTS:
        fit = fit_log_scale(misfit(variant), SCALE_BOUNDS, n_scan=plan.scale_scan, maxiter=plan.scale_maxiter)
        say(f"scale fit {variant}: s = {fit.scale:.4g}, rms log error {fit.error:.4g} ({fit.status}, "
            f"{fit.n_evaluations} evaluations)")
        fits.append(dict(variant=variant, scale=fit.scale, rms_log_error=fit.error, rms_log_error_unscaled=unscaled,
                         typical_factor=math.exp(fit.error), status=fit.status, n_evaluations=fit.n_evaluations,
                         bounds=str(SCALE_BOUNDS),
                         scan=" ".join(f"{s:.3g}:{e:.3g}" for s, e in fit.history[:plan.scale_scan])))
        t = scaled_table_ii(cases, variant, fit.scale, plan.shooting, **scale)
        for n, (L_p, PL_p) in zip(names, ref_pairs):
            tables.append(dict(variant=variant, scale=fit.scale, case=n, L=t[n][0], L_paper=L_p, L_diff=t[n][0] - L_p,
                               PL=t[n][1], PL_paper=PL_p, PL_diff=t[n][1] - PL_p))
    return pd.DataFrame(fits), pd.DataFrame(tables)


# ---------------------------------------------------------------------------- report

SENSITIVITY_COLUMNS = ("choice", "status", "L_R1", "PL_R1", "L_R2", "PL_R2", "L_R3", "PL_R3", "L_R4", "PL_R4",
                       "table_ii_shift", "table_ii_max_change",
                       "table_ii_max_change_at", "table_ii_rms_log_error_vs_paper", "B21_max_L", "B21_status", "B21_PL",
                       "B21_k_s", "B21_k_r", "B21_k_d", "A21_PL", "opt_status")


def sensitivity_frame(rows: list[SensitivityRow]) -> pd.DataFrame:
    """The sensitivity table: each row's :meth:`SensitivityRow.flat` (mappings left out) with how
    far it moves Table II from the default and from the paper, :data:`SENSITIVITY_COLUMNS` first."""
    default = next(r for r in rows if r.choice.label == "default").measured
    ref = paper.table_ii()
    out = []
    for row in rows:
        r, m = row.flat(), row.measured or Measurements()
        r["table_ii_shift"] = table_ii_shift(m, default)
        r["table_ii_max_change"], r["table_ii_max_change_at"] = table_ii_max_change(m, default)
        r["table_ii_rms_log_error_vs_paper"] = rms_log_error(
            [(m.case(c).L, m.case(c).PL) for c in ref.index], [(ref.loc[c, "L"], ref.loc[c, "PL"]) for c in ref.index])
        out.append({k: v for k, v in r.items() if not isinstance(v, dict)})
    df = pd.DataFrame(out)
    for c in SENSITIVITY_COLUMNS:
        if c not in df:
            df[c] = math.nan
    return df[list(SENSITIVITY_COLUMNS) + [c for c in df.columns if c not in SENSITIVITY_COLUMNS]]


def power_audit_section() -> list[str]:
    """Markdown lines of the "Power audit" section (``studies.audit``: the paper's numbers and Table I only).

    Independent of the run and of its conventions: both readings of the drive are audited.
    """
    from studies import audit

    df = audit.audit_frame()
    r3 = df.set_index("case").loc["R3"]
    ph = audit.phase_frame()
    iv = df[df["amplitude"] == "first_harmonic"]
    lines = ["## Power audit: can the drive deliver the paper's power?", "",
             "A sinusoidal torque tau_0 sin(w t) delivers a cycle-mean power of tau_0 w A_1 cos(lag) / 2 to a stroke "
             "whose first harmonic has amplitude A_1 (the higher harmonics of the stroke velocity do not correlate "
             "with sin(w t)), so at most P_max = tau_0 Phi w / 2, whatever the aerodynamics, springs or waveform. "
             "The paper's L and PL imply a mean input power per wing P_paper = (L m_body g / 2) / PL. "
             "`studies.audit` compares the two with no model run, under both readings of the drive: literal "
             "tau_0 = C_in I_xx f^2 and paper-implied tau_0 = C_in I_xx f w (2 pi stronger; "
             "`Conventions.drive_reference`). Phi is Table IV's first-harmonic A_phi1 (exact) and, for R3, the "
             "72.2 deg stroke amplitude of Section III read as half the peak-to-peak (a proxy); R1, R2 and R4 "
             "have no published amplitude, so their rows give the amplitude the drive would need. "
             f"R3 needs {r3['P_paper_W']:.3g} W per wing: the literal drive delivers at most "
             f"{r3['P_max_W_literal']:.3g} W (it needs {r3['ratio_literal']:.2f} x that, and still "
             f"{r3['ratio_floor_literal']:.2f} x for a square-wave stroke of the same half peak-to-peak), the "
             "paper-implied one "
             f"{r3['P_max_W_paper_implied']:.3g} W (ratio {r3['ratio_paper_implied']:.3f}). Table IV's optima "
             f"need {iv['ratio_literal'].min():.1f}-{iv['ratio_literal'].max():.1f} x the literal bound and "
             f"{iv['ratio_paper_implied'].min():.2f}-{iv['ratio_paper_implied'].max():.2f} x the paper-implied one.",
             "", audit.audit_markdown(), ""]
    if len(ph):
        lines += ["With the Table IV phase gamma_phi the delivered power is known, not only bounded: "
                  "-tau_0 w A_1 sin(gamma_phi) / 2 if the phases belong to the sine basis as printed, "
                  "-tau_0 w A_1 cos(gamma_phi) / 2 for the cosine basis (drive sin(w t) either way). The paper's own "
                  "power is met (ratio 1) only by the paper-implied drive with the cosine reading "
                  f"({ph['ratio_paper_implied_cos'].min():.3f}-{ph['ratio_paper_implied_cos'].max():.3f}; sine "
                  f"{ph['ratio_paper_implied_sin'].min():.2f}-{ph['ratio_paper_implied_sin'].max():.2f}, literal "
                  f"cosine {ph['ratio_literal_cos'].min():.2f}-{ph['ratio_literal_cos'].max():.2f}), with L = 1 and "
                  "the category mean PL standing in for each case's.", ""]
    return lines


def default_reading_section(primary: str) -> list[str]:
    """Markdown lines of "Which reading is the default, and why" (the power audit's numbers)."""
    from studies import audit

    df = audit.audit_frame()
    r3 = df.set_index("case").loc["R3"]
    iv = df[df["amplitude"] == "first_harmonic"]
    ph = audit.phase_frame()
    text = ("The default model, `dynamics.Conventions()` measured with `ocp.analysis.Analysis()`, is the "
            "**paper-implied** reading (`ocp.analysis.reading(\"paper-implied\")`): the drive tau_0 = C_in I_xx f w "
            "with w = 2 pi f, and Table IV's phases in the cosine basis. The **literal** reading "
            "(`ocp.analysis.reading(\"literal\")`: tau_0 = "
            "C_in I_xx f^2 as the lost equation reads, Table IV's sine basis as printed) is kept and measured beside "
            "it. Why the default is not the literal one: the paper's own numbers rule the literal drive out before "
            "any model runs (section \"Power audit\" below). A sinusoidal torque of amplitude tau_0 delivers at most "
            "tau_0 Phi w / 2 to a stroke of first-harmonic amplitude Phi, whatever the aerodynamics; R3's published "
            f"L and PL need {r3['ratio_literal']:.2f} x that bound under the literal drive and "
            f"{r3['ratio_paper_implied']:.3f} x under the paper-implied one, and Table IV's optima "
            f"{iv['ratio_literal'].min():.1f}-{iv['ratio_literal'].max():.1f} x the literal bound "
            f"({iv['ratio_paper_implied'].min():.2f}-{iv['ratio_paper_implied'].max():.2f} x the paper-implied one).")
    if len(ph):
        text += (" With Table IV's stroke phase the delivered power is known, not only bounded, and it equals the "
                 "paper's power only with the paper-implied drive and the cosine basis (ratio "
                 f"{ph['ratio_paper_implied_cos'].min():.2f}-{ph['ratio_paper_implied_cos'].max():.2f} over A1-B6; "
                 f"sine basis {ph['ratio_paper_implied_sin'].min():.2f}-{ph['ratio_paper_implied_sin'].max():.2f}).")
    text += (f" This run's primary model is **{primary}**: every section after the side-by-side one is computed "
             "with it.")
    return ["## Which reading is the default, and why", "", text, ""]


def readings_section(runs: list, plan: Plan, t2_side: pd.DataFrame, iv_side: pd.DataFrame | None,
                     claims_side: pd.DataFrame, min_lift: float) -> list[str]:
    """Markdown lines of "The readings side by side": Table II, Section IV's summary, the claims."""
    labels = [r.label for r in runs]
    head = " | ".join(f"**{lab}**{' (primary)' if i == 0 else ''}" for i, lab in enumerate(labels))
    L = ["## The readings side by side", "",
         f"Columns: {head}; each model is measured the same way ({plan.label} plan), and a column per reading holds "
         "ours. `paper` is the paper's number (blank where it quotes none; `relation` > means the paper gives a lower "
         "bound).", "", "### Table II: L, PL and the amplitudes of R1-R4 (from rest)", "",
         f"{plan.shooting.n_wingbeats} wingbeats from rest, the last {plan.shooting.n_average} averaged; amplitudes "
         "are half peak-to-peak [deg], deviation its min and max.", "",
         markdown_table(t2_side, ["case", "quantity", "unit", "relation", "paper"] + labels), ""]
    L += ["### Section IV: the optima under L >= 1", ""]
    if iv_side is None:
        L += ["Optimizations skipped in this run.", ""]
    else:
        L += [f"Category A and B at C_in {', '.join(f'{c:g}' for c in plan.c_in)} under the paper's L >= 1. An "
              "optimum counts when verified (status ok: stable by its Floquet multipliers, reached by the transient "
              "from rest, refined by shooting); means, the k_s line and the Table IV means are over the verified "
              "optima only (blank: none). Table IV means of the paper are over the same C_in; phase means are on "
              "the paper's branch (differences wrapped to +-180 deg). `A_phi1 (text)`: the text's \"about 55 deg\".",
              "", markdown_table(iv_side, ["category", "quantity", "unit", "paper"] + labels), ""]
        relaxed = [r.label for r in runs if r.relaxed]
        if relaxed:
            L += [f"Section IV's claims of {', '.join(relaxed)} are decided on the relaxed optima at min_lift = "
                  f"{min_lift:g} (the EXTRA rows: no verified optimum under L >= 1 in some category), capped at "
                  "partly.", ""]
    vcols = [f"verdict {lab}" for lab in labels]
    L += ["### Claims of the paper under each reading", "",
          f"Rules (studies/claims.py): a number is reproduced within {100 * claims.RTOL:g} %, partly within a factor "
          f"{claims.FACTOR:g}; a Section IV claim measured only at the relaxed min_lift is at most partly. Evidence "
          "per reading: readings_claims.csv (and the claims section below for the primary).", "",
          markdown_table(claims_side.rename(columns={v: lab for v, lab in zip(vcols, labels)}), ["id", "claim"] + labels), ""]
    counts = {lab: claims.verdict_counts(claims_side.to_dict("records"), lab) for lab in labels}
    L += ["Verdicts: " + "; ".join(f"**{lab}** " + ", ".join(f"{k} {v}" for k, v in c.items()) for lab, c in counts.items()),
          ""]
    return L


def write_report(out: Path, plan: Plan, runs: list, parts: dict) -> Path:
    p = parts
    primary = runs[0]
    others = ", ".join(r.label for r in runs[1:]) or "none"
    L = [f"# Reproduction report ({plan.label} run)", ""]
    if plan.reductions:
        L += [f"**{plan.label.upper()} RUN** - reduced, not the paper's settings:"] + [f"- {r}" for r in plan.reductions] + [""]
    L += [f"Model: the **{primary.label}** reading (primary; the default `dynamics.Conventions()` is the paper-implied "
          f"reading, tau_0 = C_in I_xx f w, Table IV's phases in the cosine basis), with the other named reading(s) "
          f"({others}) beside it in the side-by-side section. Every difference is ours - paper. The paper's equations "
          "are lost; MODEL.md lists the open choices.",
          f"Figure 4 map ({primary.label}): {primary.map_source}.", ""]
    L += default_reading_section(primary.label)
    L += readings_section(runs, plan, p["readings_table_ii"], p["readings_section_iv"], p["readings_claims"],
                          p["min_lift"])
    t2 = primary.table_ii
    L += [f"## Table II: L and PL of R1-R4 ({primary.label})", "",
          f"From rest: {plan.shooting.n_wingbeats} wingbeats, the last {plan.shooting.n_average} averaged (paper: 40 "
          "and 10). Periodic: the collocation cycle (`cycle_stable` by its Floquet multipliers).", "",
          markdown_table(t2, [c for c in ("case", "L_paper", "L", "L_diff", "L_cycle", "L_cycle_diff", "PL_paper",
                                    "PL", "PL_diff", "PL_cycle", "PL_cycle_diff", "cycle_stable") if c in t2]), ""]
    L += [f"## Kinematics quoted in Section III [deg] ({primary.label})", "", markdown_table(primary.kinematics), ""]
    L += power_audit_section()
    fig4, stats = p["figure4"], primary.map_stats
    L += [f"## Figure 4: region shares ({primary.label})", "",
          "The paper gives no shares, only that region 3 (best lift and PL, insect-like) is the largest. "
          "Regions by `studies.regions.classify_regions` (scored against the map's own range).", "",
          markdown_table(fig4), "",
          f"Largest region: {_region(stats)}; Pearson corr(L, PL) over the map "
          f"{format_cell(stats.L_PL_corr, 3)}; L max at (k_r, k_d) = ({format_cell(stats.L_max_k_r)}, "
          f"{format_cell(stats.L_max_k_d)}), PL max at ({format_cell(stats.PL_max_k_r)}, "
          f"{format_cell(stats.PL_max_k_d)}).", ""]
    L += [f"## Section IV: optimal PL of both categories ({primary.label})", ""]
    cat = p.get("categories")
    if cat is not None and len(cat):
        n_att, n_ver = int((cat["max_L"] >= 1).sum()), int(cat["verified_L1"].sum())
        head = (f"**the {primary.label} model has no feasible point at any C_in {', '.join(format_cell(c) for c in plan.c_in)}: "
                "the largest attainable L is below 1 everywhere**" if n_att == 0 else
                f"attainable at {n_att} and a verified optimum at {n_ver} of {len(cat)} (category, C_in) pairs")
        L += [f"Under the paper's L >= 1: {head}. `max_L`: the largest attainable L per C_in (phase 1 of the optimizer, "
              "a local maximum from several starts); the rest: the optimum where the status is ok.", "",
              markdown_table(cat, ["category", "case", "C_in", "status_L1", "verified_L1", "max_L", "PL_L1", "L_L1", "k_s_L1",
                             "k_r_L1", "k_d_L1", "lift_active_L1", "max_floquet_L1"]), ""]
        for c, thr in primary.thresholds.items():
            if thr is not None:
                L.append(f"- smallest C_in with max L >= 1, category {c}: {format_cell(thr.C_in)} (bracket "
                         f"{format_cell(thr.bracket[0])}..{format_cell(thr.bracket[1])}, {thr.status}); paper (category B): "
                         f"{claims.C_IN_L1_B}")
        m = primary.measurements
        L += ["", f"Mean optimal PL (paper A {paper.MEAN_PL['A']}, B {paper.MEAN_PL['B']} s/m, B vs A "
              f"{100 * (paper.MEAN_PL['B'] / paper.MEAN_PL['A'] - 1):+.1f} %): under L >= 1 ours are A "
              f"{format_cell(m.A.mean_PL_L1) or 'none'} and B "
              f"{format_cell(m.B.mean_PL_L1) or 'none'} (none: no verified optimum at any C_in).", ""]
        if primary.relaxed:
            L += [f"### EXTRA (not the paper's problem): the trade-off at min_lift = {p['min_lift']:g}", "",
                  markdown_table(cat, ["category", "case", "C_in", "status_extra", "k_s", "k_r", "k_d", "PL_extra", "L_extra",
                                 "lift_active_extra", "stable_extra"]), "",
                  f"Mean PL at min_lift = {p['min_lift']:g}: A {format_cell(m.A.mean_PL)}, B "
                  f"{format_cell(m.B.mean_PL)} s/m; B vs A {format_cell(p.get('change_extra'), 3)} % "
                  f"(paper, at L >= 1: {100 * (paper.MEAN_PL['B'] / paper.MEAN_PL['A'] - 1):+.1f} %).", ""]
        else:
            L += ["No relaxed (min_lift < 1) optimization: both categories have a verified optimum under L >= 1, so "
                  "Section IV's claims are decided on those, uncapped.", ""]
        L += ["## Table IV row by row", "",
              "`ours_L1`: the optimum under L >= 1 where `status_L1` is ok, else the kinematics of the max-L point "
              "(NOT an optimum)"
              + (f"; `ours_extra`: the optimum at min_lift = {p['min_lift']:g}" if primary.relaxed else "")
              + ". Angles in degrees; phase differences wrapped to +-180.", "",
              markdown_table(p["table_iv"], ["row", "case", "paper", "ours_L1", "diff_L1", "status_L1"]
                       + (["ours_extra", "diff_extra"] if primary.relaxed else [])), ""]
    else:
        L += ["Optimizations skipped in this run.", ""]
    L += [f"## Claims of the paper ({primary.label}, with evidence)", "",
          f"Rules (studies/claims.py): a number is reproduced within {100 * claims.RTOL:g} %, partly within a factor "
          f"{claims.FACTOR:g}; a Section IV claim measured only at the relaxed min_lift is at most partly.", "",
          markdown_table(p["claims"], ["id", "claim", "verdict", "evidence"]), ""]
    counts = claims.verdict_counts(p["claims"].to_dict("records"))
    L += ["Verdicts: " + ", ".join(f"{k} {v}" for k, v in counts.items()), ""]
    sens = p["sensitivity"]
    L += [f"## Sensitivity: each open choice flipped alone from {primary.label}", "",
          "`table_ii_shift`: rms of ln(choice / default) over L and PL of R1-R4 (undefined when a sign flips); "
          "`table_ii_max_change`: the largest |choice / default - 1| of those 8 numbers, at `table_ii_max_change_at`; "
          "`table_ii_rms_log_error_vs_paper`: rms of ln(ours / paper). Category B at C_in = 21: `B21_max_L` is the "
          f"largest attainable L; `B21_PL`, k's: the optimum at min_lift = {p['min_lift']:g} (EXTRA, unchecked); "
          "`A21_PL` the same for category A.", "",
          markdown_table(sens, [c for c in SENSITIVITY_COLUMNS if c in sens]), ""]
    moved = sens[sens["choice"] != "default"].sort_values("table_ii_shift", ascending=False)
    bad = sens.loc[sens["table_ii_shift"].isna() & (sens["choice"] != "default"), "choice"]
    if len(bad):
        L += ["Choices with a non-positive or missing L or PL (no log change): " + ", ".join(bad) + ". "
              "(`chord_side=1` turns the lift downwards; `power_loading=mean_of_ratios` averages the instantaneous "
              "lift / power, singular where the input power crosses zero, so its PL is dominated by those samples.)", ""]
    if len(moved) and moved["table_ii_shift"].notna().any():
        top = moved.dropna(subset=["table_ii_shift"]).head(3)
        L += ["Largest moves of Table II: " + "; ".join(
                  f"**{r['choice']}** (rms log change {format_cell(r['table_ii_shift'], 3)}, a typical factor "
                  f"{format_cell(math.exp(r['table_ii_shift']), 3)})" for _, r in top.iterrows())
              + ". Choices that only change the analysis (fourier_basis, deviation_phase, amplitude_definition) "
              "leave L and PL unchanged by construction. Largest single change (sign flips included): "
              + "; ".join(f"**{r['choice']}** {format_cell(100 * r['table_ii_max_change'], 3)} % at {r['table_ii_max_change_at']}"
                          for _, r in moved.dropna(subset=["table_ii_max_change"])
                          .sort_values("table_ii_max_change", ascending=False).head(3).iterrows())
              + ". Best agreement with the paper: "
              f"{sens.loc[sens['table_ii_rms_log_error_vs_paper'].idxmin(), 'choice']} (rms log error "
              f"{format_cell(sens['table_ii_rms_log_error_vs_paper'].min(), 3)}, default "
              f"{format_cell(sens.loc[sens['choice'] == 'default', 'table_ii_rms_log_error_vs_paper'].iloc[0], 3)}).", ""]
    surv = p["survival"]
    L += ["## Qualitative claims under every choice", "",
          "A claim survives when it holds (reproduced, or partly for the capped Section IV claims) under every choice "
          "where it could be measured.", "", markdown_table(surv, ["id", "claim", "default", "n_holds", "n_measured",
                                                            "survives", "broken_by", "not_measured"]), "",
          "Survive: " + (", ".join(surv.loc[surv["survives"], "id"]) or "none") + ".",
          "Do not: " + (", ".join(surv.loc[~surv["survives"], "id"]) or "none") + ".", ""]
    fits = p["scale_fit"]
    L += ["## DIAGNOSIS: does one physical scale bring all of Table II close?", "",
          f"NOT a model change: the model stays the {primary.label} reading. Each variant multiplies one thing by s and fits "
          f"ln s (scan of {plan.scale_scan} log-spaced points over {SCALE_BOUNDS}, then bounded Brent) to the rms of "
          "ln(ours / paper) over L and PL of R1-R4. `C_in`: the input-torque coefficient alone; `inertia`: all four "
          "coefficients (the reference inertia I_ref = s I_xx of the nondimensionalization); `aero`: the air density "
          "(every aerodynamic force, a measure of how far the aerodynamic model is off).", "",
          markdown_table(fits, ["variant", "scale", "rms_log_error", "typical_factor", "rms_log_error_unscaled", "status",
                          "n_evaluations"]), "",
          "Table II at each fitted scale:", "",
          markdown_table(p["scale_table"], ["variant", "scale", "case", "L", "L_paper", "L_diff", "PL", "PL_paper",
                                      "PL_diff"]), ""]
    best = fits.loc[fits["rms_log_error"].idxmin()]
    verdict = "brings Table II close" if best["rms_log_error"] < math.log(1 + claims.RTOL) else "does NOT bring Table II close"
    L += [f"Best: {best['variant']} x {format_cell(best['scale'])}, rms log error {format_cell(best['rms_log_error'], 3)} (a typical "
          f"factor {format_cell(math.exp(best['rms_log_error']), 3)} off), unscaled {format_cell(best['rms_log_error_unscaled'], 3)}: "
          f"one scale {verdict} (close = within {100 * claims.RTOL:g} %).", ""]
    return atomic_write_text(out / "reproduction.md", "\n".join(L) + "\n")


# ----------------------------------------------------------------------------- main

def parse(argv=None):
    parser = make_parser(STUDY, __doc__.splitlines()[0],
                         insect_help="only fruit_fly (the default): the report compares the model with the paper's "
                                     "fruit fly, Table I; run the other studies for other insects")
    parser.add_argument("--sweep-csv", type=Path, default=None,
                        help="reuse this sweep.csv (Section III map) as the primary model's map instead of "
                             "computing it (the other reading's map is computed)")
    parser.add_argument("--min-lift-extra", type=float, default=MIN_LIFT_EXTRA,
                        help=f"lift bound of the labelled extra optimizations (default {MIN_LIFT_EXTRA})")
    parser.add_argument("--workers", type=int, default=1,
                        help="processes of the map sweep (default 1; at most the machine's cores unless "
                             "--force-workers)")
    parser.add_argument("--force-workers", action="store_true", help="allow --workers above the machine's cores")
    parser.add_argument("--smoke", action="store_true", help=argparse_suppress())
    args = parser.parse_args(argv)
    if args.sweep_csv is not None and not args.sweep_csv.is_file():
        parser.error(f"--sweep-csv {args.sweep_csv} is not a file; give a sweep.csv of studies.sweep")
    check_positive(parser, args.min_lift_extra, "--min-lift-extra")
    check_workers(parser, args.workers, args.force_workers)
    if args.insect != insects.DEFAULT:
        parser.error(f"--insect {args.insect}: the reproduction compares with the paper's fruit fly (Table I); "
                     "run studies.sweep, cases, limit_cycles, category_a or category_b for another insect")
    args.conventions = conventions_from_args(parser, args)
    args.analysis = analysis_from_args(parser, args)
    stored = recorded_model(args.sweep_csv) if args.sweep_csv is not None else None
    if stored is not None and not same_model(stored, model_record(args.conventions)):
        parser.error(f"--sweep-csv {args.sweep_csv} was computed with another model (see its .model.json); "
                     "give the same --reading/--set or leave --sweep-csv out")
    if args.sweep_csv is not None:
        # read now: a map that cannot serve would otherwise fail after the hours before it
        try:
            df = pd.read_csv(args.sweep_csv)
        except (OSError, ValueError, UnicodeDecodeError, pd.errors.ParserError) as err:
            parser.error(f"--sweep-csv {args.sweep_csv} is not a readable CSV ({str(err).splitlines()[0]})")
        # the region rule reads every result column of an ok row; the region itself is recomputed
        missing = [c for c in (*KEY_COLUMNS, *RESULT_COLUMNS, "status") if c not in df.columns]
        if missing:
            parser.error(f"--sweep-csv {args.sweep_csv} lacks the column(s) {', '.join(missing)}; "
                         "give a sweep.csv written by studies.sweep")
        at = np.isclose(pd.to_numeric(df["k_s"], errors="coerce"), paper.FIGURE4_K_S) & \
            np.isclose(pd.to_numeric(df["C_in"], errors="coerce"), paper.FIGURE4_C_IN)
        if not at.any():
            parser.error(f"--sweep-csv {args.sweep_csv} has no rows at k_s = 33.92, C_in = 21 (the Section III map)")
    args.plan_label = "smoke" if args.smoke else "quick" if args.quick else "full"
    prepare_out(parser, args, STUDY, args.conventions, dict(
        plan=args.plan_label, min_lift_extra=args.min_lift_extra,
        sweep_csv=str(args.sweep_csv.resolve()) if args.sweep_csv is not None else None), args.analysis)
    return args


def argparse_suppress():
    import argparse
    return argparse.SUPPRESS


def main(argv=None) -> int:
    started = time.perf_counter()
    args = parse(argv)
    plan = make_plan(args.plan_label, args.min_lift_extra)
    out = args.out

    def say(line):
        print(line, flush=True)

    ref = paper.table_ii()
    cases = {n: {k: float(r[k]) for k in ("k_s", "k_r", "k_d", "C_in")} for n, r in ref.iterrows()}

    # every reading measured the same way; the primary (the chosen one) alone may reuse a map
    runs, tic = [], {}
    for i, (label, conv, analysis) in enumerate(readings_beside(args.conventions, args.analysis)):
        t0 = time.perf_counter()
        runs.append(measure_reading(label, conv, analysis, plan, out, say, args.min_lift_extra,
                                    sweep_csv=args.sweep_csv if i == 0 else None, workers=args.workers,
                                    map_stem="sweep" if i == 0 else f"sweep_{label}"))
        tic[label] = time.perf_counter() - t0
    primary = runs[0]
    model = primary.model
    t2, kin, stats, m = primary.table_ii, primary.kinematics, primary.map_stats, primary.measurements
    fig4 = pd.DataFrame([dict(region=r, share=stats.share[r], paper="largest" if r == 3 else "")
                         for r in (1, 2, 3, 4, "none")])
    res_l1, res_x = primary.results_l1, primary.results_relaxed
    cat_df = category_frame(res_l1, res_x, primary.thresholds, args.min_lift_extra) if res_l1 else None
    iv_df = table_iv_frame(res_l1, res_x) if res_l1 else None
    a, b = as_float(m.A.mean_PL), as_float(m.B.mean_PL)
    change_extra = 100 * (b / a - 1) if primary.relaxed and np.isfinite(a) and np.isfinite(b) else math.nan

    # side by side: a column per reading
    t2_side = beside_readings({r.label: table_ii_rows(r.table_ii, QUOTED_KINEMATICS) for r in runs}, ("case", "quantity"))
    iv_side = None
    if plan.stiffness is not None:
        paper_iv = paper.table("table_iv_fourier").set_index("row")
        iv_side = beside_readings({r.label: section_iv_rows(r.results_l1, r.thresholds, paper_iv, paper.MEAN_PL,
                                                            {"B": claims.C_IN_L1_B}, paper.A_PHI1_DEG,
                                                            r.results_relaxed, args.min_lift_extra) for r in runs},
                                  ("category", "quantity"))
    claims_side = pd.DataFrame(claims.decide_readings(claims.CLAIMS, {r.label: r.measurements for r in runs}))
    claims_df = pd.DataFrame(claims.decide(claims.CLAIMS, primary.measurements))

    # sensitivity of the primary model: rebuilt once per choice
    choices = one_at_a_time(model.conventions.with_(n_blade_elements=BLADE_ELEMENTS), analysis=primary.analysis)
    sens_rows = run_sensitivity(choices, lambda conv, analysis: measure_conventions(
        conv, cases, measure_plan(plan, conv), analysis=analysis), say)
    sens = sensitivity_frame(sens_rows)
    per_choice = {r.choice.label: replace(r.measured or Measurements(), min_lift=args.min_lift_extra) for r in sens_rows}
    qual = [c for c in claims.CLAIMS if c.qualitative]
    surv = pd.DataFrame(claims.survival(qual, per_choice))

    # the diagnosis
    fits, scale_table = scale_diagnosis(with_analysis(plan, primary.analysis), cases, say, model)

    # everything the paper publishes, beside ours (primary)
    rows = []
    for _, r in t2.iterrows():
        rows += [dict(section="Table II (from rest)", quantity=f"L {r.case}", paper=r.L_paper, ours=r.L),
                 dict(section="Table II (from rest)", quantity=f"PL {r.case}", paper=r.PL_paper, ours=r.PL, unit="s/m")]
        if "L_cycle" in t2:
            rows += [dict(section="Table II (periodic cycle)", quantity=f"L {r.case}", paper=r.L_paper, ours=r.L_cycle),
                     dict(section="Table II (periodic cycle)", quantity=f"PL {r.case}", paper=r.PL_paper,
                          ours=r.PL_cycle, unit="s/m")]
    for _, r in kin.iterrows():
        rows.append(dict(section="Section III kinematics", quantity=f"{r.case} {r.quantity} ({r.relation})",
                         paper=r.paper, ours=r.ours, unit="deg", note=f"holds: {r.claim_holds}" if r.claim_holds else ""))
    rows.append(dict(section="Section III", quantity="resonant k_s", paper=paper.RESONANT_K_S, ours=model.morphology.resonant_k_s))
    rows.append(dict(section="Figure 4", quantity="share of region 3 (paper: the largest)", paper=math.nan,
                     ours=stats.share[3], note=f"largest region ours: {_region(stats)}"))
    if res_l1:
        for cat in ("A", "B"):
            l1 = as_float(m.category(cat).mean_PL_L1)
            rows.append(dict(section="Section IV (L >= 1)", quantity=f"mean PL {cat}", paper=paper.MEAN_PL[cat],
                             ours=l1, unit="s/m", note="no verified optimum" if not np.isfinite(l1) else ""))
        rows.append(dict(section="Section IV (L >= 1)", quantity="smallest C_in with L >= 1 (B)", paper=claims.C_IN_L1_B,
                         ours=m.B_threshold_C_in))
        if primary.relaxed:
            for cat in ("A", "B"):
                rows.append(dict(section=f"EXTRA (min_lift {args.min_lift_extra:g})", quantity=f"mean PL {cat}",
                                 paper=paper.MEAN_PL[cat], ours=as_float(m.category(cat).mean_PL), unit="s/m",
                                 note="not the paper's constraint"))
            rows.append(dict(section=f"EXTRA (min_lift {args.min_lift_extra:g})", quantity="B vs A mean PL change",
                             paper=100 * (paper.MEAN_PL["B"] / paper.MEAN_PL["A"] - 1), ours=change_extra, unit="%",
                             note="not the paper's constraint"))
    bes = beside(rows)

    # every file below or (a Ctrl-C before this block) none: a Ctrl-C between two writes would
    # leave this run's tables beside the last run's reproduction.md and run.json
    with deferred_interrupt():
        write_csv(t2, out / "table_ii.csv", index=False)
        write_csv(kin, out / "kinematics.csv", index=False)
        write_csv(fig4, out / "figure4_regions.csv", index=False)
        write_csv(bes, out / "beside.csv", index=False)
        write_csv(t2_side, out / "readings_table_ii.csv", index=False)
        write_csv(claims_side, out / "readings_claims.csv", index=False)
        if iv_side is not None:
            write_csv(iv_side, out / "readings_section_iv.csv", index=False)
        if cat_df is not None:
            write_csv(cat_df, out / "categories.csv", index=False)
            write_csv(iv_df, out / "table_iv.csv", index=False)
        write_csv(claims_df, out / "claims.csv", index=False)
        write_csv(sens, out / "sensitivity.csv", index=False)
        write_csv(surv, out / "survival.csv", index=False)
        write_csv(fits, out / "scale_fit.csv", index=False)
        write_csv(scale_table, out / "scale_table_ii.csv", index=False)
        write_report(out, plan, runs, dict(figure4=fig4, categories=cat_df, min_lift=args.min_lift_extra,
                                           change_extra=change_extra, table_iv=iv_df, claims=claims_df,
                                           sensitivity=sens, survival=surv, scale_fit=fits, scale_table=scale_table,
                                           readings_table_ii=t2_side, readings_section_iv=iv_side,
                                           readings_claims=claims_side))
        labels = [r.label for r in runs]
        written = write_run_record(out, STUDY, conventions=model.conventions, analysis=primary.analysis, solver_options=dict(
            plan=plan.label, shooting=plan.shooting.as_dict(), stiffness=plan.stiffness.as_dict() if plan.stiffness else None,
            cycle_mesh=plan.cycle_mesh.describe() if plan.cycle_mesh else None, c_in=list(plan.c_in)),
            started=started, extra=dict(paper_source=paper.SOURCE, map_source=primary.map_source,
                                        min_lift_extra=args.min_lift_extra, reductions=list(plan.reductions),
                                        readings={r.label: dict(conventions=r.conventions.as_dict(),
                                                                analysis=r.analysis.as_dict()) for r in runs},
                                        reading_wall_s=tic,
                                        claims={r["id"]: r["verdict"] for r in claims_df.to_dict("records")},
                                        claims_by_reading={lab: {r["id"]: r[f"verdict {lab}"]
                                                                 for r in claims_side.to_dict("records")}
                                                           for lab in labels},
                                        verdict_counts={lab: claims.verdict_counts(claims_side.to_dict("records"), lab)
                                                        for lab in labels},
                                        scale_fit=fits.to_dict("records")))
    say("\nTable II, every reading:\n" + t2_side[["case", "quantity", "paper"] + labels].to_string(index=False))
    if iv_side is not None:
        say("\nSection IV, every reading:\n" + iv_side[["category", "quantity", "paper"] + labels].to_string(index=False))
    say("\nClaims:\n" + claims_side[["id"] + [f"verdict {lab}" for lab in labels]].to_string(index=False))
    for lab in labels:
        say(f"verdicts {lab}: " + ", ".join(f"{k} {v}" for k, v in
                                            claims.verdict_counts(claims_side.to_dict("records"), lab).items()))
    say("\nScale fits:\n" + fits[["variant", "scale", "rms_log_error", "status"]].to_string(index=False))
    say(f"\nwrote {out / 'reproduction.md'} and {', '.join(n for n in written if n != 'reproduction.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
