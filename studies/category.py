"""Shared driver of the stiffness-optimization studies (Section IV, Table IV, Figures 8 and 9).

``python -m studies.category_a`` / ``python -m studies.category_b`` with
``[--out DIR] [--c-in 17 19 ...] [--quick] [--method {collocation,ga-nm,both}] [--min-lift V]
[--other DIR] [--no-threshold] [--workers N] [--insect NAME] [--strategy S]`` (and for category A
``--deviation {spring,held}``) optimize every C_in (collocation: ``ocp.optimize.stiffness``; ga-nm:
``ocp.optimize.baseline``) and write into DIR:

- ``optima.csv``: ``ocp.optimize.problem.OPTIMA_COLUMNS`` then method, Floquet modulus, message,
  lift_active, max_L, L_diff, PL_diff (transient minus NLP), periodicity_residual;
- ``table_iv.csv``: the paper's Table IV rows (and our extra Fourier rows), one column per
  case; ``table_iv_paper_vs_ours.md``: paper beside ours with the difference;
- ``kinematics.csv``: the optimal wingbeat of each case (t [wingbeats], phi_rad, theta_rad, psi_rad);
- ``fig8_optima.png``: optimal k_s, k_r, k_d and PL against C_in, with the other category
  when its results are in ``--other`` (default the sibling folder ``category_a``/``_b``);
- ``fig9_wing.png``: wing-tip path and chord snapshots of A3 and B3 (whichever are present);
- ``summary.json`` and ``run.json``; the summary is also printed;
- with ``--method both``: ``table_iv_ga_nm.csv`` (the baseline's kinematics), ``methods.csv``
  (``ocp.optimize.compare.METHODS_COLUMNS``: per C_in both methods' PL, L, status, NLP iterations or
  model evaluations, wall time, the wall-time ratio ga-nm / collocation and the differences
  collocation - ga-nm) and ``pl_vs_wall_time.png`` (the baseline's best-so-far PL and L
  against wall time, the collocation optima as points at their solve time); a one-paragraph
  comparison is printed last.

``--strategy continuation`` (collocation only): the first C_in by the multi-start, the rest followed
by warm-started solves (``ocp.continuation.optima.follow_category``, :data:`CONTINUATION_OPTIONS`;
a branch that ends before the last C_in gets a multi-start at the first C_in it did not reach,
and a seed in another basin is followed back down past the others' range; ``--follow-rejected``
also follows a branch past the checks, as unverified points); the same files, plus
``branches.csv`` (every followed point: stiffnesses, PL, L, active set and its changes, max |mu|,
verified, Ipopt solves, how each side ended) and, for category B, ``branches_pl.png`` (PL against
C_in of every branch, crossings and losses of verification marked); ``summary.json`` gains
``continuation`` (the branches, their crossings, the Ipopt solves). The default ``multistart``
is ``optimize_category``'s multi-start at every C_in with its backward pass.

``--deviation held`` (category A) holds theta = 0 by a prescription (``dynamics.prescribed``)
instead of the paper's stiff spring: the spring's infinitely stiff limit, with no deviation mode
left to flutter. The rows then still report Table III's k_d, which acts on nothing.

``--workers N`` sets the processes of both methods (0: every core; default 1): the
collocation optimizer's side-by-side Ipopt starts and checks, and the baseline's population.

A C_in that fails or is infeasible is reported in its row and the study goes on. The figures are
drawn by ``studies.plots.category``.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from dynamics.prescribed import Prescription
from ocp.analysis import Analysis, reading_name
from ocp.continuation.optima import CollocationStepper, OptimaOptions, follow_category
from ocp.fourier import EXTRA_FOURIER_ROWS, TABLE_IV_ROWS, fourier_table
from ocp.interrupt import deferred_interrupt
from ocp.optimize import compare
from ocp.optimize.options import StiffnessOptions
from ocp.optimize.problem import OPTIMA_COLUMNS, OptimumResult
from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
from ocp.periodic.collocation import Collocation
from ocp.simulate.shooting import ShootingOptions, Simulator
from ocp.verification import VerificationOptions

from . import paper
from .atomic import atomic_write_text, strict_json, write_csv
from .cli import analysis_from_args, check_c_in, check_positive, check_workers, make_parser, spec_from_args
from .plots.category import figure_optima, figure_pl_vs_wall_time, figure_wing
from .plots.optima import figure_branches
from .records import prepare_out, same_model, write_run_record
from .reproduction import line_fit

METHODS = ("collocation", "ga-nm", "both")
DEVIATION_MODES = ("spring", "held")
"""Category A's ``--deviation``: the paper's stiff spring, or theta held at 0 by a prescription."""
PAPER_C_IN_THRESHOLD = 16.8
"""Section IV: C_in >= 16.8 gives L >= 1 in category B."""
EXTRA_COLUMNS = ("lift_active", "max_L", "L_diff", "PL_diff", "periodicity_residual", "residual_ok", "mesh",
                 "refined", "n_rejected", "rejected")
FIGURES = ("fig8_optima.png", "fig9_wing.png")
COMPARISON_FILES = ("methods.csv", "pl_vs_wall_time.png")
STRATEGIES = ("multistart", "continuation")
"""``--strategy``: the multi-start at every C_in (``optimize_category``) or the continuation of optima
(``ocp.continuation.optima.follow_category``)."""
CONTINUATION_FILES = ("branches.csv", "branches_pl.png")
"""What ``--strategy continuation`` writes besides the multi-start's files (the figure: category B only)."""
CONTINUATION_OPTIONS = OptimaOptions()
"""The study's step control: ``OptimaOptions``'s defaults; ``--follow-rejected`` sets its
``follow_rejected`` (branches followed past the checks as unverified points, never a row, so that
a branch that loses stability is still followed past its rival's range)."""
QUICK_C_IN = (19.0, 21.0)
PL_RTOL = 0.005
"""Head-to-head target (the project's, not the paper's; ``ocp.optimize.compare`` judges it): collocation's
PL, or best L when both are infeasible, at most this much below the baseline's [-] (0.5 %)."""
MIN_SPEEDUP = 50.0
"""Head-to-head target: the wall-time ratio ga-nm / collocation it needs [-]."""


def stiffness_options(quick: bool, workers: int = 1, nlp_cache: str | None = None,
                      analysis: Analysis | None = None,
                      amplitude_bound: float = StiffnessOptions.amplitude_bound) -> StiffnessOptions:
    """Full: 20 x 4 Radau mesh, 40-wingbeat check transient. Quick: coarse mesh, short transients.

    ``workers``: processes running the starts side by side (``StiffnessOptions.workers``);
    ``nlp_cache``: folder of built solvers (``StiffnessOptions.nlp_cache``; "" the default one);
    ``analysis`` (default ``Analysis()``) and ``amplitude_bound`` [rad] as in StiffnessOptions.
    Every C_in starts from the paper's R3 (``studies.paper.r3_start``).
    """
    common = dict(workers=workers, nlp_cache=nlp_cache, analysis=analysis or Analysis(),
                  amplitude_bound=amplitude_bound)
    if not quick:
        return paper.r3_start(StiffnessOptions(**common))
    return paper.r3_start(StiffnessOptions(collocation=Collocation(n_intervals=10, degree=3), tol=1e-7, **common,
                                           scan={"k_s": (30.0, 60.0), "k_r": (6.0,), "k_d": (1000.0,)},
                                           scan_wingbeats=8, scan_average=2,
                                           verification=VerificationOptions(transient=ShootingOptions(
                                               n_wingbeats=10, n_average=3, samples_per_wingbeat=50)),
                                           threshold_growth=1.6, threshold_rtol=5e-2))


def ga_nm_options(quick: bool, workers: int = 1, analysis: Analysis | None = None,
                  amplitude_bound: float = StiffnessOptions.amplitude_bound):
    """The baseline's budget (imported lazily: ocp.optimize.baseline needs pymoo); ``workers`` processes;
    ``analysis`` of its transients and ``amplitude_bound`` [rad] as the collocation optimizer's."""
    from ocp.optimize.baseline import GANelderMeadOptions
    analysis = analysis or Analysis()
    if quick:
        return GANelderMeadOptions(population=6, generations=2, nm_max_evaluations=10, workers=workers,
                                   shooting=ShootingOptions(n_wingbeats=10, n_average=3, samples_per_wingbeat=50,
                                                            analysis=analysis),
                                   amplitude_bound=amplitude_bound)
    return GANelderMeadOptions(workers=workers, shooting=ShootingOptions(analysis=analysis),
                               amplitude_bound=amplitude_bound)


def _ga_nm_failed(problem, case: str, err: Exception) -> OptimumResult:
    """The baseline's row of a C_in it could not optimize, the error as its message: status
    ``failed: ga-nm not available (...)`` when it is not installed (ImportError), else ``failed: <err>``."""
    why = f"ga-nm not available ({err})" if isinstance(err, ImportError) else str(err)
    return OptimumResult(case=case, category=problem.category, C_in=float(problem.C_in), method="ga-nm",
                         status=f"failed: {why}", message=str(err))


def run_ga_nm(optimizer: StiffnessOptimizer, c_ins, quick: bool, say, workers: int = 1) -> list[OptimumResult]:
    """The GA + Nelder-Mead baseline at every C_in (a clear failed row if it is not installed)."""
    problems = [optimizer.problem(C) for C in c_ins]
    cases = [paper.case_name(p.category, p.C_in) for p in problems]
    try:
        from ocp.optimize.baseline import optimize_ga_nm
        options = ga_nm_options(quick, workers, optimizer.options.analysis, optimizer.options.amplitude_bound)
    except ImportError as err:
        return [_ga_nm_failed(p, case, err) for p, case in zip(problems, cases)]
    out = []
    for C, problem, case in zip(c_ins, problems, cases):
        try:
            res = optimize_ga_nm(problem, options, optimizer.model, case=case)
        except (ImportError, RuntimeError, ValueError) as err:
            res = _ga_nm_failed(problem, case, err)
        say(f"{res.case} C_in = {C:g} ga-nm: {res.status}; k_s = {res.k_s:.4g}, k_r = {res.k_r:.4g}, "
            f"k_d = {res.k_d:.4g}, PL = {res.PL:.4g}, L = {res.L:.4g}, {res.n_evaluations} evaluations, "
            f"{res.solve_s:.1f} s")
        out.append(res)
    return out


def kinematics(res: OptimumResult, simulator: Simulator):
    """(t, x) of one wingbeat of a result: the NLP's orbit, or the last wingbeat of a transient."""
    per = res.extra.get("refined_periodic") or res.extra.get("periodic")
    if per is not None:
        return per.t[:-1], per.x[:, :-1]
    if not math.isfinite(res.k_s):
        return None
    tr = simulator.run(res.k_s, res.k_r, res.k_d, res.C_in)
    if not tr.success:
        return None
    t, x = tr.last_cycles(1)
    return t[1:] - math.floor(t[0] + 0.5), x[:, 1:]


def optima_frame(results: list[OptimumResult], refine_tol: float = 1e-6) -> pd.DataFrame:
    """optima.csv: one row per result; ``periodicity_residual`` is the CVODES-re-integrated
    residual of the reported orbit, ``mesh`` what discretized it, ``rejected`` every candidate
    the checks turned down (start: why)."""
    rows = []
    for r in results:
        row = r.row()
        e = r.extra
        res = e.get("periodicity_residual", math.nan)
        rej = e.get("rejected", ())
        row.update(lift_active=e.get("lift_active"), max_L=e.get("max_L", math.nan),
                   L_diff=r.L_transient - r.L, PL_diff=r.PL_transient - r.PL,
                   periodicity_residual=res, residual_ok=bool(res <= refine_tol) if math.isfinite(res) else None,
                   mesh=e.get("mesh", ""), refined=e.get("refined"), n_rejected=len(rej),
                   rejected=" | ".join(f"{d['objective']} {d['start']} (L {d['L']:.4g}, PL {d['PL']:.4g}): {d['why']}"
                                       for d in rej))
        rows.append(row)
    cols = list(OPTIMA_COLUMNS) + ["method", "max_floquet_modulus", "n_evaluations", "message"] + list(EXTRA_COLUMNS)
    return pd.DataFrame(rows, columns=cols)


KINEMATICS_ANGLES = ("phi_rad", "theta_rad", "psi_rad")
"""The angle columns of kinematics.csv: stroke, deviation, rotation [rad] (the unit in the name)."""
KINEMATICS_COLUMNS = ("case", "method", "status", "t") + KINEMATICS_ANGLES
"""Columns of kinematics.csv; ``t`` in wingbeats."""


def fourier_columns(results, simulator, analysis: Analysis, n_harmonics) -> tuple[pd.DataFrame, list]:
    """Table IV (rows) x cases (columns), and the kinematics rows for kinematics.csv."""
    cols, kin = {}, []
    for r in results:
        tx = kinematics(r, simulator)
        if tx is None:
            continue
        t, x = tx
        f = r.extra.get("fourier") or fourier_table(t, x, analysis.fourier_basis, analysis.deviation_phase,
                                                    n_harmonics)
        cols[r.case] = {**f, "L": r.L, "PL": r.PL}
        kin += [dict(case=r.case, method=r.method, status=r.status, t=ti, **dict(zip(KINEMATICS_ANGLES, xi[:3])))
                for ti, xi in zip(t, x.T)]
    index = list(TABLE_IV_ROWS) + list(EXTRA_FOURIER_ROWS) + ["L", "PL"]
    table = pd.DataFrame(cols, index=index)
    table.index.name = "row"
    return table, kin


def paper_vs_ours(table: pd.DataFrame, results: list[OptimumResult], category: str) -> str:
    """Markdown: for every Table IV row and case, the paper's value, ours and ours - paper."""
    ref = paper.table("table_iv_fourier").set_index("row")
    status = {r.case: r.status for r in results}
    lines = [f"# Table IV, category {category}: paper vs ours", "",
             "Angles in degrees. A blank paper value: the paper prints none (no deviation in category A).",
             "A case whose status is not `ok` shows the kinematics of its best attainable point, NOT an optimum "
             "under L >= min_lift.", "", "| case | status |", "|---|---|"]
    lines += [f"| {c} | {status.get(c, 'missing')} |" for c in table.columns]
    lines += ["", "| row | case | paper | ours | ours - paper |", "|---|---|---|---|---|"]
    for row in TABLE_IV_ROWS:
        for c in table.columns:
            p = ref.loc[row, c] if c in ref.columns else math.nan
            o = table.loc[row, c]
            d = o - p if np.isfinite(p) and np.isfinite(o) else math.nan
            fmt = (lambda v: "" if not np.isfinite(v) else f"{v:.4g}")
            lines.append(f"| {row} | {c} | {fmt(p)} | {fmt(o)} | {fmt(d)} |")
    return "\n".join(lines) + "\n"


def final_rows_console(frame: pd.DataFrame) -> str:
    """The rows of optima.csv as printed last (the per-C_in progress lines come before the
    backward pass and the refinement, which may change a row): the same numbers as the file."""
    cols = [c for c in ("case", "method", "status", "k_s", "k_r", "k_d", "PL", "L", "max_floquet_modulus",
                        "L_transient", "PL_transient", "periodicity_residual", "n_rejected", "starts")
            if c in frame.columns]
    shown = frame[cols].copy()
    shown["status"] = shown["status"].astype(str).str.slice(0, 40)
    with pd.option_context("display.width", 250, "display.max_columns", 30, "display.max_colwidth", 60):
        return "Results (as written to optima.csv):\n" + shown.to_string(index=False, float_format=lambda v: f"{v:.5g}")


def table_iv_console(table: pd.DataFrame, results: list[OptimumResult], category: str) -> str:
    """Table IV for the console: one line per row, each case as ``ours (paper)``; degrees."""
    ref = paper.table("table_iv_fourier").set_index("row")
    status = {r.case: r.status for r in results}
    cases = list(table.columns)
    width = 18
    lines = [f"Table IV, category {category}: ours (paper) [deg]; status: "
             + ", ".join(f"{c} {status.get(c, '?').split(':')[0]}" for c in cases),
             f"{'row':<16}" + "".join(f"{c:>{width}}" for c in cases)]
    for row in TABLE_IV_ROWS:
        cells = []
        for c in cases:
            o = table.loc[row, c] if row in table.index else math.nan
            p = ref.loc[row, c] if (row in ref.index and c in ref.columns) else math.nan
            o_txt = "" if not np.isfinite(o) else f"{o:.2f}"
            p_txt = "" if not np.isfinite(p) else f" ({p:.4g})"
            cells.append(f"{o_txt + p_txt:>{width}}")
        lines.append(f"{row:<16}" + "".join(cells))
    for q in ("L", "PL"):
        if q in table.index:
            lines.append(f"{q:<16}" + "".join(f"{table.loc[q, c]:>{width}.4g}" for c in cases))
    return "\n".join(lines)


def methods_comparison(collocation: list[OptimumResult], baseline: list[OptimumResult]) -> tuple[pd.DataFrame, str]:
    """methods.csv's frame (``ocp.optimize.compare.METHODS_COLUMNS``) and the comparison paragraph."""
    rows = compare.comparison_rows(collocation, baseline, PL_RTOL, MIN_SPEEDUP)
    frame = pd.DataFrame(rows, columns=list(compare.METHODS_COLUMNS))
    return frame, compare.summary_text(rows, PL_RTOL, MIN_SPEEDUP)


def _sibling(out: Path, category: str, other: Path | None) -> Path:
    o = "b" if category == "A" else "a"
    return other if other is not None else out.parent / f"category_{o}"


def _load_optima(folder: Path) -> pd.DataFrame | None:
    path = folder / "optima.csv"
    return pd.read_csv(path) if path.is_file() else None


def _load_kinematics(folder: Path, case: str):
    """``(t, x, status, info)`` of ``case`` from ``folder``'s kinematics.csv, or None.

    ``x`` holds (phi, theta, psi) [rad] of one wingbeat in time order (columns
    :data:`KINEMATICS_ANGLES`); ``info`` is the case's
    optima.csv row of the same method (empty when that file is absent).
    """
    path = folder / "kinematics.csv"
    if not path.is_file():
        return None
    df = pd.read_csv(path)
    df = df[df["case"] == case]
    if df.empty:
        return None
    method = df["method"].iloc[0]
    df = df[df["method"] == method].sort_values("t")
    x = np.vstack([df[c] for c in KINEMATICS_ANGLES]).astype(float)
    info = {"method": str(method)}
    opt = _load_optima(folder)
    if opt is not None and "case" in opt:
        rows = opt[(opt["case"] == case) & (opt["method"] == method if "method" in opt else True)]
        if len(rows):
            info.update({k: float(rows[k].iloc[0]) for k in ("C_in", "k_s", "k_r", "k_d", "L", "PL") if k in rows})
    return df["t"].to_numpy(float), x, str(df["status"].iloc[0]), info


def linear_fit(x, y) -> dict:
    """Least-squares line y = a + b x and its R^2 from 3 points (nan below; a constant y:
    slope 0, ``constant=True``): :func:`studies.reproduction.line_fit` with ``min_points=3``."""
    return line_fit(x, y, min_points=3)


KINEMATIC_ROWS = ("A_phi1_deg", "A_psi1_deg", "theta_0_deg", "A_theta_deg", "gamma_phi_deg", "delta_psi_deg",
                  "delta_theta_deg")
"""Table IV rows compared case by case in the summary (ours - paper)."""


def _flag(df: pd.DataFrame, column: str) -> pd.Series:
    """A boolean column of a CSV read back (True, "True", 1, "1.0" ...; absent: no rows true)."""
    if column not in df:
        return pd.Series(False, index=df.index)
    return df[column].astype(str).str.lower().isin(("true", "1", "1.0"))


def _verified(df: pd.DataFrame, periodic: bool = True) -> pd.Series:
    """Rows that are optima (status ok) AND stable with the transient landing on them AND,
    with ``periodic``, not measured off periodicity (``residual_ok`` not False: an orbit whose
    refinement failed and whose residual exceeds the tolerance is no verified wingbeat), when
    those columns exist (an older optima.csv without them: status only)."""
    ok = df["status"] == "ok"
    if "stable" in df:
        ok &= _flag(df, "stable")
    if periodic and "residual_ok" in df:
        ok &= df["residual_ok"].map(lambda v: v is not False and str(v) != "False")
    return ok


def kinematics_vs_paper(table: pd.DataFrame | None, category: str) -> dict:
    """Per Table IV row of ``KINEMATIC_ROWS``: our mean over the cases, the paper's, and the
    mean and largest |ours - paper| over the cases both have (angles in degrees)."""
    if table is None or table.empty:
        return {}
    ref = paper.table("table_iv_fourier").set_index("row")
    out = {}
    for row in KINEMATIC_ROWS:
        if row not in table.index or row not in ref.index:
            continue
        cases = [c for c in table.columns if c.startswith(category) and c in ref.columns]
        ours = np.array([float(table.loc[row, c]) for c in cases], float)
        theirs = np.array([float(ref.loc[row, c]) for c in cases], float)
        m = np.isfinite(ours) & np.isfinite(theirs)
        if not m.any():
            continue
        d = ours[m] - theirs[m]
        out[row] = dict(ours_mean=float(ours[m].mean()), paper_mean=float(theirs[m].mean()),
                        mean_diff=float(d.mean()), max_abs_diff=float(np.abs(d).max()), n=int(m.sum()))
    return out


def summarize(frames: dict, thresholds: dict, min_lift: float, tables: dict | None = None) -> dict:
    """Per category: optima (ok, stable, reached from rest) out of the C_in, mean PL against
    the paper's, lift activity, the k_s(C_in) line, Table IV kinematics against the paper's
    (``tables``: category -> table_iv frame); A -> B change of mean PL (paper +7 %)."""
    tables = tables or {}
    out = {"min_lift": min_lift, "paper_mean_PL": dict(paper.MEAN_PL),
           "paper_C_in_threshold_B": PAPER_C_IN_THRESHOLD, "categories": {}}
    for cat, df in sorted(frames.items()):
        df = df[df["method"] == ("collocation" if (df["method"] == "collocation").any() else df["method"].iloc[0])]
        ok = df[_verified(df)]
        stable = df[_verified(df, periodic=False)]
        act, res_ok = _flag(ok, "lift_active"), _flag(stable, "residual_ok")
        out["categories"][cat] = dict(
            method=str(df["method"].iloc[0]), n=len(df), n_feasible=len(ok),
            n_status_ok=int((df["status"] == "ok").sum()),
            n_residual_ok=f"{int(res_ok.sum())}/{len(stable)}",
            not_periodic=[str(c) for c in stable.loc[~_verified(stable), "case"]] if "case" in stable else [],
            max_floquet_modulus=float(ok["max_floquet_modulus"].max()) if len(ok) and "max_floquet_modulus" in ok
            else math.nan,
            mean_PL=float(ok["PL"].mean()) if len(ok) else math.nan,
            mean_PL_all_points=float(df["PL"].mean()), max_L=[float(v) for v in df.get("max_L", df["L"])],
            lift_active=f"{int(act.sum())}/{len(ok)}", k_s_fit=linear_fit(ok["C_in"], ok["k_s"]),
            k_s_fit_all_points=linear_fit(df["C_in"], df["k_s"]),
            kinematics=kinematics_vs_paper(tables.get(cat), cat),
            C_in_threshold=thresholds.get(cat, {}).get("C_in", math.nan) if isinstance(thresholds.get(cat), dict)
            else math.nan, threshold=thresholds.get(cat))
    cats = out["categories"]
    if "A" in cats and "B" in cats:
        a, b = cats["A"]["mean_PL"], cats["B"]["mean_PL"]
        out["change_A_to_B_percent"] = 100 * (b / a - 1) if np.isfinite(a) and np.isfinite(b) else math.nan
        a, b = cats["A"]["mean_PL_all_points"], cats["B"]["mean_PL_all_points"]
        out["change_A_to_B_percent_all_points"] = 100 * (b / a - 1) if np.isfinite(a) and np.isfinite(b) else math.nan
    out["paper_change_A_to_B_percent"] = 100 * (paper.MEAN_PL["B"] / paper.MEAN_PL["A"] - 1)
    return out


def summary_text(s: dict) -> str:
    f = (lambda v, p=4: "n/a" if v is None or not np.isfinite(v) else f"{v:.{p}g}")
    lines = [f"Summary (min_lift = {s['min_lift']:g}; paper: L >= 1)"]
    for cat, c in s["categories"].items():
        lines.append(f"  category {cat} ({c['method']}): {c['n_feasible']}/{c['n']} C_in with a verified optimum "
                     f"(status ok, stable, transient from rest within tolerance, periodic to the refinement "
                     f"tolerance; {c.get('n_status_ok', 'n/a')} ok"
                     + (f"; not periodic, so not counted: {', '.join(c['not_periodic'])}" if c.get("not_periodic") else "")
                     + "); "
                     f"mean PL of optima = {f(c['mean_PL'])} s/m (paper {paper.MEAN_PL[cat]:.4f}"
                     + (f", ours - paper {100 * (c['mean_PL'] / paper.MEAN_PL[cat] - 1):+.1f} %"
                        if np.isfinite(c['mean_PL']) else "") + ")"
                     + ("" if c["n_feasible"] else f"; mean PL of the max-L points = {f(c['mean_PL_all_points'])}"))
        lines.append("    best attainable L per C_in: " + ", ".join(f(v, 3) for v in c["max_L"]))
        lines.append(f"    L = min_lift active at the optimum: {c['lift_active']} (paper: active); periodicity "
                     f"residual <= 1e-6: {c.get('n_residual_ok', 'n/a')}; largest max |mu| {f(c.get('max_floquet_modulus'), 3)}")
        fit = c["k_s_fit"] if c["n_feasible"] >= 3 else c["k_s_fit_all_points"]
        which = "optima" if c["n_feasible"] >= 3 else "all reported points"
        if fit.get("constant"):
            lines.append(f"    k_s vs C_in ({which}): constant k_s = {f(fit['intercept'])} (at its bound "
                         f"{'yes' if fit['intercept'] <= paper.table_iii_bounds()['k_s'][0] + 1e-3 else 'no'}; paper: grows linearly)")
        else:
            lines.append(f"    k_s vs C_in ({which}): k_s = {f(fit['intercept'])} + {f(fit['slope'])} C_in, "
                         f"R^2 = {f(fit['r2'])} (paper: linear)")
        for row, k in c.get("kinematics", {}).items():
            lines.append(f"    {row}: ours {k['ours_mean']:.3g} (mean of {k['n']}), paper {k['paper_mean']:.3g}; "
                         f"ours - paper {k['mean_diff']:+.3g} on average, at most {k['max_abs_diff']:.3g}"
                         + (f" (paper: about {paper.A_PHI1_DEG:g})" if row == "A_phi1_deg" else ""))
        thr = c.get("threshold")
        if isinstance(thr, dict):
            lines.append(f"    smallest C_in with max L >= {thr['target']:g}: {f(thr['C_in'])} "
                         f"(bracket {f(thr['bracket'][0])}..{f(thr['bracket'][1])}, {thr['status']}; "
                         f"paper: {PAPER_C_IN_THRESHOLD} for category B)")
    if "change_A_to_B_percent" in s:
        lines.append(f"  mean PL change A -> B (the deviation gain): {f(s['change_A_to_B_percent'], 3)} % "
                     f"(paper {s['paper_change_A_to_B_percent']:+.1f} %: {paper.MEAN_PL['A']} -> {paper.MEAN_PL['B']}); "
                     f"over all reported points (max-L points where infeasible): "
                     f"{f(s['change_A_to_B_percent_all_points'], 3)} %")
    return "\n".join(lines)


BRANCH_COLUMNS = ("branch", "point", "C_in", "k_s", "k_r", "k_d", "PL", "L", "lift_active", "active_bounds",
                  "active_set", "changes", "max_floquet_modulus", "verified", "verdict", "found", "ipopt_solves", "step",
                  "seed", "target", "selected", "end")
"""Columns of branches.csv (``--strategy continuation``), in order."""


def branches_frame(cont) -> pd.DataFrame:
    """branches.csv: one row per followed point of every branch (``CategoryContinuation.rows``)."""
    return pd.DataFrame(cont.rows(), columns=list(BRANCH_COLUMNS))


def continuation_summary(cont) -> dict:
    """summary.json's ``continuation``: Ipopt solves, wall time, the branches and their crossings."""
    branches = [dict(name=b.name, seed_C_in=b.seed_C_in, C_in_range=list(b.c_range), n_points=len(b.points),
                     n_verified=sum(p.verified for p in b.points), ipopt_solves=b.ipopt_solves,
                     ends=[str(e) for e in b.ends],
                     verification_changes=[list(v) for v in b.verification_changes],
                     active_set_changes=[str(c) for c in b.changes])
                for b in cont.branches]
    crossings = [dict(C_in=x.C_in, PL=x.PL, first=x.first, second=x.second, bracket=list(x.bracket),
                      above=x.above, verified=x.verified) for x in cont.crossings]
    return dict(ipopt_solves=cont.ipopt_solves, wall_s=cont.wall_s, branches=branches, crossings=crossings,
                failed_seeds=[f"C_in = {c.C_in:g}: {c.outcome}" for c in cont.failed_seeds])


def continuation_text(cont) -> str:
    """The console lines of ``--strategy continuation``: each branch, its ends, crossings, solves."""
    lines = [f"Continuation: {len(cont.branches)} branch(es), {cont.ipopt_solves} Ipopt solves (seeds and steps, "
             f"the refinement not counted), {cont.wall_s:.1f} s"]
    for b in cont.branches:
        lo, hi = b.c_range
        lines.append(f"  branch {b.name}: C_in {lo:.6g}..{hi:.6g}, {len(b.points)} points "
                     f"({sum(p.verified for p in b.points)} verified), {b.ipopt_solves} Ipopt solves; "
                     + "; ".join(str(e) for e in b.ends))
        for c0, c1, ok in b.verification_changes:
            lines.append(f"    {'verified again' if ok else 'turned down by the checks'} between C_in = {c0:.6g} "
                         f"and {c1:.6g}")
        for c in b.changes:
            lines.append(f"    active set: {c}")
    for x in cont.crossings:
        lines.append(f"  crossing: {x}")
    if len(cont.branches) > 1 and not cont.crossings:
        lines.append("  the branches' PL do not cross where both were followed")
    for C, name, r in zip(cont.c_ins, cont.chosen, cont.results):
        lines.append(f"  row C_in = {C:g}: {r.case} from branch {name or '(failed multi-start)'}")
    return "\n".join(lines)


OTHER_FILES = ("optima.csv", "run.json")
"""What a ``--other`` folder must hold: the other category's optima and the run record that says
which model made them (without it they are not used, :func:`studies.records.same_model`)."""


def check_other(parser, other: Path) -> None:
    """Refuse a ``--other`` that is not a folder holding :data:`OTHER_FILES`, before any computing.

    A given ``--other`` is read only after the optimizations; without this check a missing
    folder, a file or a folder of something else would be noticed (or silently skipped)
    hours later.
    """
    if not other.exists():
        parser.error(f"--other {other} does not exist; give the results folder of the other category "
                     "(studies.category_a/_b --out)")
    if not other.is_dir():
        parser.error(f"--other {other} is not a folder; give the results folder of the other category")
    missing = [name for name in OTHER_FILES if not (other / name).is_file()]
    if missing:
        parser.error(f"--other {other} holds no {' or '.join(missing)}; give a folder written by "
                     "studies.category_a or category_b")


def parse(category: str, argv):
    study = f"category_{category.lower()}"
    parser = make_parser(study, f"Optimal stiffnesses of category {category} (Section IV, Table IV, Figures 8, 9).")
    parser.add_argument("--c-in", type=float, nargs="+", default=None,
                        help=f"input torque coefficients (default Table IV's {' '.join(f'{c:g}' for c in paper.TABLE_IV_C_IN)}; "
                             f"quick: {' '.join(f'{c:g}' for c in QUICK_C_IN)})")
    parser.add_argument("--method", choices=METHODS, default="collocation",
                        help="collocation (ocp.optimize.stiffness), ga-nm (ocp.optimize.baseline) or both")
    parser.add_argument("--strategy", choices=STRATEGIES, default="multistart",
                        help="collocation: the multi-start at every C_in (default), or 'continuation': the first "
                             "C_in by the multi-start, the rest followed by warm starts (ocp.continuation.optima; "
                             "also writes branches.csv and, for B, branches_pl.png)")
    parser.add_argument("--follow-rejected", action="store_true",
                        help="--strategy continuation: follow a branch past the checks (its KKT point, unstable "
                             "or not reached from rest, recorded unverified in branches.csv; never a row)")
    parser.add_argument("--min-lift", type=float, default=1.0, help="lower bound on L (paper: 1)")
    parser.add_argument("--amplitude-bound", type=float, default=math.degrees(StiffnessOptions.amplitude_bound),
                        metavar="DEG", help="Table III bound on the stroke, rotation and deviation amplitudes "
                                            "[deg] (default 90: the lost glyph read as pi/2)")
    parser.add_argument("--other", type=Path, default=None,
                        help="results folder of the other category for Figures 8/9 and the summary "
                             "(default: the sibling category_a / category_b folder)")
    parser.add_argument("--workers", type=int, default=1,
                        help="processes of each method: collocation starts side by side, the ga-nm "
                             "population (0: every core; default 1; at most the machine's cores "
                             "unless --force-workers)")
    parser.add_argument("--force-workers", action="store_true",
                        help="allow --workers above the machine's cores")
    parser.add_argument("--no-nlp-cache", action="store_true",
                        help="build the NLP solvers instead of loading them from $WINGBEAT_CACHE "
                             "(default ~/.cache/wingbeat/nlp; safe to delete)")
    parser.add_argument("--no-threshold", action="store_true",
                        help="skip the search of the smallest C_in at which L >= min_lift is attainable")
    if category == "A":
        parser.add_argument("--deviation", choices=DEVIATION_MODES, default="spring",
                            help="how category A suppresses deviation: 'spring' (default, the paper's: a stiff "
                                 "spring, k_d fixed by Table III) or 'held' (theta = 0 at all times, a constraint: "
                                 "the stiff spring's limit; k_d then acts on nothing)")
    args = parser.parse_args(argv)
    if args.c_in is not None:
        check_c_in(parser, args.c_in)
    check_positive(parser, args.min_lift, "--min-lift")
    if args.strategy == "continuation" and args.method == "ga-nm":
        parser.error("--strategy continuation follows collocation optima; use it with --method collocation or both")
    if args.follow_rejected and args.strategy != "continuation":
        parser.error("--follow-rejected is an option of --strategy continuation")
    check_workers(parser, args.workers, args.force_workers, zero_means_all=True)
    if not (math.isfinite(args.amplitude_bound) and 0 < args.amplitude_bound <= 180):
        parser.error(f"--amplitude-bound must lie in (0, 180] deg, got {args.amplitude_bound:g}")
    if args.other is not None:
        check_other(parser, args.other)
    args.spec = spec_from_args(parser, args)  # Table III's bounds and C_in are the fruit fly's, whatever the insect
    if getattr(args, "deviation", "spring") == "held":
        args.spec = args.spec.with_(prescription=Prescription.held("theta", source="category A: deviation held at 0"))
    args.conventions = args.spec.conventions
    args.analysis = analysis_from_args(parser, args)
    args.amplitude_bound_rad = math.radians(args.amplitude_bound)
    args.c_ins = tuple(args.c_in) if args.c_in else (QUICK_C_IN if args.quick else paper.TABLE_IV_C_IN)
    stiffness = stiffness_options(args.quick, analysis=args.analysis, amplitude_bound=args.amplitude_bound_rad).as_dict()
    stiffness.pop("workers", None)  # how fast, not what comes out
    stiffness.pop("nlp_cache", None)
    numbers = dict(c_in=list(args.c_ins), method=args.method, min_lift=args.min_lift,
                   threshold=not args.no_threshold, stiffness=stiffness)
    if args.strategy != "multistart":  # the default's settings (and folders) stay as they were
        numbers["strategy"] = args.strategy
        numbers["follow_rejected"] = args.follow_rejected
    if args.method != "collocation":
        try:
            numbers["ga_nm"] = {k: v for k, v in ga_nm_options(args.quick, 1, args.analysis, args.amplitude_bound_rad)
                                .as_dict().items() if k != "workers"}
        except ImportError:
            numbers["ga_nm"] = None  # its rows will say so
    prepare_out(parser, args, study, args.spec, numbers, args.analysis)
    return study, args


def main_for(category: str, argv=None) -> int:
    """Run the study of one category (the body of ``studies.category_a/b``)."""
    started = time.perf_counter()
    study, args = parse(category, argv)
    c_ins = args.c_ins
    out = args.out
    if args.other is None and out.name == f"{study}-quick":
        # the quick default folder's sibling is the other category's quick folder, not its full results
        args.other = out.parent / f"category_{'b' if category == 'A' else 'a'}-quick"

    def say(line):
        print(line, flush=True)

    model = args.spec.build()
    options = stiffness_options(args.quick, args.workers, None if args.no_nlp_cache else "", args.analysis,
                                args.amplitude_bound_rad)
    if model.prescription is not None:
        say(f"deviation held at 0 by a prescription (--deviation held): k_d = {paper.problem_args(category)['k_d_fixed']:g} "
            f"in the rows acts on nothing")
    say(f"category {category}, reading {reading_name(model.conventions, args.analysis)}: building the collocation NLPs "
        f"({options.collocation.describe()}) ...")
    optimizer = StiffnessOptimizer(category, model, options, min_lift=args.min_lift, **paper.problem_args(category))
    say(f"built in {optimizer.build_s:.1f} s ({optimizer.n_workers} worker process(es) beside this one); "
        f"C_in = {', '.join(f'{c:g}' for c in c_ins)}, method {args.method}")
    results, thresholds, coll, base = [], {}, [], []
    cont = None
    if args.method in ("collocation", "both"):
        if args.strategy == "continuation":
            cont = follow_category(CollocationStepper(optimizer), c_ins, cases=paper.case_names(category, c_ins),
                                   options=replace(CONTINUATION_OPTIONS, follow_rejected=args.follow_rejected),
                                   progress=say)
            coll = list(cont.results)
            say(continuation_text(cont))
        else:
            coll = optimize_category(optimizer, c_ins, progress=say, cases=paper.case_names(category, c_ins))
        results += coll
        if not args.no_threshold:
            # from the largest C_in: continuation carries the best basin found upwards
            last = next((r for r in reversed(coll) if r.extra.get("max_L_result") is not None), None)
            c0 = last.C_in if last is not None else max(c_ins)
            thr = optimizer.lift_threshold(c0, start=last, progress=say)
            thresholds[category] = dict(C_in=thr.C_in, bracket=list(thr.bracket), target=thr.target,
                                        status=thr.status, k_s=thr.k_s, k_r=thr.k_r, k_d=thr.k_d,
                                        path=[list(p) for p in thr.path])
    if args.method in ("ga-nm", "both"):
        base = run_ga_nm(optimizer, c_ins, args.quick, say, args.workers)
        results += base
    optimizer.close()

    frame = optima_frame(results, options.verification.refine_tol)
    primary = [r for r in results if r.method == ("collocation" if args.method != "ga-nm" else "ga-nm")]
    table, kin = fourier_columns(primary, optimizer.transient, options.analysis, options.n_harmonics)
    if args.method == "both":
        gtab, _ = fourier_columns([r for r in results if r.method == "ga-nm"], optimizer.transient,
                                  options.analysis, options.n_harmonics)
    # the other category's results, read before the final writes
    sib = _sibling(out, category, args.other)
    frames = {category: frame}
    other_cat = "B" if category == "A" else "A"
    try:
        sib_record = json.loads((sib / "run.json").read_text())
    except (OSError, ValueError):
        sib_record = None
    # the other category's results of another model beside ours would fake a comparison
    sib_same = same_model(sib_record, args.spec)
    if not sib_same and (sib / "optima.csv").is_file():
        say(f"not using {sib}: its run.json records another model (conventions or insect, or none); run category "
            f"{other_cat} with the same --reading/--set/--insect, or name its folder with --other")
    other = _load_optima(sib) if sib_same else None
    if other is not None and len(other):
        frames[other_cat] = other
    other_kin3 = _load_kinematics(sib, f"{other_cat}3") if sib_same else None
    if other is not None:
        try:
            prev = json.loads((sib / "summary.json").read_text())
            if other_cat in prev.get("thresholds", {}):
                thresholds[other_cat] = prev["thresholds"][other_cat]
        except (OSError, ValueError):
            pass
    tables = {category: table}
    if other is not None and (sib / "table_iv.csv").is_file():
        tables[other_cat] = pd.read_csv(sib / "table_iv.csv", index_col="row")
    summ = summarize(frames, thresholds, args.min_lift, tables)
    summ["thresholds"] = thresholds
    if cont is not None:
        summ["continuation"] = continuation_summary(cont)
    say(final_rows_console(frame))
    say(table_iv_console(table, primary, category))
    say(summary_text(summ))
    comparison = None
    if args.method == "both":
        cframe, comparison = methods_comparison(coll, base)
        say(f"\nMethods (methods.csv; wall_ratio = ga-nm / collocation wall time, optimize_ratio = the same "
            f"with collocation's optimizing time only (its checks left out), diff = collocation - ga-nm"
            f"{'' if args.min_lift == 1 else f'; min_lift = {args.min_lift:g} is NOT the paper constraint L >= 1'}):")
        say(cframe[["case", "method", "status", "PL", "L", "n_evaluations", "evaluation_unit", "wall_s",
                    "nlp_s", "optimize_s", "check_s", "wall_ratio", "optimize_ratio", "PL_diff_percent",
                    "L_diff_percent", "target_met", "target_met_optimize"]].to_string(index=False))
        comparison += (f" The collocation NLPs were built once in {optimizer.build_s:.1f} s, not included in the "
                       f"per-C_in wall times.")
        say("\n" + comparison)

    # every result file of this run, or (a Ctrl-C before this block) none: a Ctrl-C between
    # two writes would leave the new optima.csv beside the last run's summary.json
    with deferred_interrupt():
        write_csv(frame, out / "optima.csv", index=False)
        write_csv(table, out / "table_iv.csv")
        write_csv(pd.DataFrame(kin, columns=list(KINEMATICS_COLUMNS)),
                  out / "kinematics.csv", index=False)
        if args.method == "both":
            write_csv(gtab, out / "table_iv_ga_nm.csv")
        atomic_write_text(out / "table_iv_paper_vs_ours.md", paper_vs_ours(table, primary, category))
        figure_optima(frames, out / FIGURES[0], args.min_lift)
        # this category's A3/B3 as kinematics.csv (just written) holds it
        kin3 = {f"{cat}3": k for cat, k in ((category, _load_kinematics(out, f"{category}3")),
                                            (other_cat, other_kin3)) if k is not None}
        figure_wing(kin3, model, out / FIGURES[1])
        atomic_write_text(out / "summary.json", strict_json(summ) + "\n")
        if args.method == "both":
            write_csv(cframe, out / COMPARISON_FILES[0], index=False)
            figure_pl_vs_wall_time(coll, base, out / COMPARISON_FILES[1], args.min_lift)
        if cont is not None:
            branches = branches_frame(cont)
            write_csv(branches, out / CONTINUATION_FILES[0], index=False)
            if category == "B":
                figure_branches(branches, cont.crossings, out / CONTINUATION_FILES[1], args.min_lift,
                                title=f"category {category}: optima followed in C_in")
        written = write_run_record(out, study, spec=args.spec, analysis=options.analysis,
                                   solver_options=options.as_dict(), started=started,
                                   extra=dict(c_in=list(c_ins), method=args.method, min_lift=args.min_lift,
                                              build_s=optimizer.build_s, summary=summ,
                                              per_c_in_s={r.case + " " + r.method: r.solve_s for r in results},
                                              ga_nm_workers=args.workers, comparison=comparison,
                                              **({} if cont is None else dict(strategy=args.strategy))))
    written = sorted(written + ["run.json"])  # fingerprint.json, the folder's settings, aside
    say(f"wrote {len(written)} files to {out.resolve()}: {', '.join(written)}")
    return 0
