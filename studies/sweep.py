"""Figure 4: lift-to-weight ratio and power loading over (k_d, k_r), and its four regions.

``python -m studies.sweep [--out DIR] [--k-r START STOP STEP] [--k-d START STOP STEP]
[--k-s V] [--c-in V] [--workers N] [--executor local|dask] [--scheduler ADDRESS] [--quick]
[--progress | --no-progress] [--reading NAME] [--set NAME=VALUE ...] [--insect NAME]``

Writes ``DIR/sweep.csv`` (one row per case, appended as cases finish: a killed run
restarted with the same arguments computes only the missing cases; a row that is not a
finished case, e.g. cut by a kill, is computed again), ``regions.csv``
(share of the map in each region, studies.regions.REGION_RULE), ``representative.csv`` (R1-R4,
ours beside Table II), ``figure4.png`` (``studies.plots.sweep``) and ``run.json``. Every case, in every worker, runs the
model of ``--reading``/``--set``/``--insect`` (default the paper-implied reading and the fruit
fly); a ``sweep.csv`` computed with another model is not resumed (use another ``--out``). The
grid, k_s, C_in and Table II's cases are the paper's fruit-fly numbers whatever the insect.
A tqdm progress bar with the
time left goes to stderr when it is a terminal (``--progress`` forces it, e.g. into a log).
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
import pandas as pd

from dynamics import Model
from ocp.analysis import Analysis, reading_name
from ocp.interrupt import deferred_interrupt
from ocp.simulate.shooting import ShootingOptions
from ocp.parallel.grid import axis_values, check_grid_size, COLUMNS, SweepGrid
from ocp.parallel.store import model_record_path
from ocp.parallel.sweep import case_row, run_sweep
from ocp.parallel.workers import default_workers
from ocp.simulate.rk4 import SCHEMES, SweepOptions, SweepSimulator
from studies.regions import map_regions, REGION_RULE, region_shares, write_regions

from . import paper
from .atomic import write_csv
from .cli import analysis_from_args, check_c_in, check_workers, make_parser, run_main, spec_from_args
from .plots.sweep import figure
from .records import prepare_out, write_run_record

STUDY = "sweep"
PAPER_GRID = {"k_r": paper.FIGURE4_K_R, "k_d": paper.FIGURE4_K_D}
QUICK_GRID = {"k_r": (2, 14, 6), "k_d": (70, 1410, 670)}
QUICK_SHOOTING = {"n_wingbeats": 6, "n_average": 2}
REGION_WORDS = {1: "lift with a large, non-planar deviation", 2: "almost no lift",
                3: "best lift and power loading, near-planar (insect-like)", 4: "some lift, low lift or power loading"}
PAPER_REGION = {"R1": 1, "R2": 2, "R3": 3, "R4": 4}
"""Table II's representative case of each region."""


def build_parser():
    p = make_parser(STUDY, __doc__.splitlines()[0])
    p.add_argument("--k-r", nargs=3, type=float, metavar=("START", "STOP", "STEP"),
                   help="rotation stiffness grid (default 2 20 2; --quick 2 14 6)")
    p.add_argument("--k-d", nargs=3, type=float, metavar=("START", "STOP", "STEP"),
                   help="deviation stiffness grid (default 30 2010 20; --quick 70 1410 670)")
    p.add_argument("--k-s", type=float, default=paper.FIGURE4_K_S,
                   help=f"stroke stiffness (default {paper.FIGURE4_K_S:g})")
    p.add_argument("--c-in", type=float, default=paper.FIGURE4_C_IN,
                   help=f"input torque coefficient (default {paper.FIGURE4_C_IN:g})")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: usable cores; at most the machine's cores unless "
                        "--force-workers)")
    p.add_argument("--force-workers", action="store_true", help="allow --workers above the machine's cores")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address, e.g. tcp://host:8786")
    p.add_argument("--scheme", choices=SCHEMES, default="rk4",
                   help="integrator: fixed-step compiled RK4 (default) or CVODES/IDAS with error control")
    p.add_argument("--max-cases", type=int, default=None,
                   help="compute at most this many missing cases, then stop (resume later)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: only when stderr is a terminal)")
    return p


def parse(argv=None):
    """``(args, grid)``; ``args.spec`` is the model's ``dynamics.ModelSpec`` (``args.conventions`` its conventions)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.spec = spec_from_args(parser, args)
    args.conventions = args.spec.conventions
    args.analysis = analysis_from_args(parser, args)
    check_workers(parser, args.workers, args.force_workers)
    if args.max_cases is not None and args.max_cases < 0:
        parser.error(f"--max-cases must be >= 0, got {args.max_cases}")
    if args.executor == "dask" and not args.scheduler:
        parser.error("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    if args.scheduler and args.executor != "dask":
        parser.error("--scheduler is only used with --executor dask")
    if not (math.isfinite(args.k_s) and args.k_s >= 0):
        parser.error(f"--k-s must be a finite number >= 0, got {args.k_s:g}")
    check_c_in(parser, args.c_in)
    base = QUICK_GRID if args.quick else PAPER_GRID
    try:
        k_r = axis_values(*(args.k_r or base["k_r"]), name="--k-r")
        k_d = axis_values(*(args.k_d or base["k_d"]), name="--k-d")
        check_grid_size(k_r, k_d, names="--k-r x --k-d")
    except ValueError as err:
        parser.error(str(err))
    if args.executor == "dask":
        # checked here, not when the executor starts: prepare_out below claims --out first
        try:
            import distributed  # noqa: F401
        except ImportError:
            parser.error("--executor dask needs dask.distributed: pip install 'wingbeat[dask]'")
    args.options = sweep_options(args.quick, args.scheme, args.analysis)
    prepare_out(parser, args, STUDY, args.spec, fingerprint_options(args.options), args.analysis)
    return args, SweepGrid(k_r, k_d, (args.k_s,), (args.c_in,))


def sweep_options(quick: bool, scheme: str, analysis: Analysis | None = None) -> SweepOptions:
    """The integration of every case: the paper's 40 wingbeats, or ``QUICK_SHOOTING``."""
    analysis = analysis or Analysis()
    shooting = ShootingOptions(**QUICK_SHOOTING, analysis=analysis) if quick else ShootingOptions(analysis=analysis)
    return SweepOptions(scheme=scheme, shooting=shooting)


def fingerprint_options(options: SweepOptions) -> dict:
    """What changes a case's numbers, for the folder's fingerprint.

    The grid, k_s and C_in are left out: rows are keyed by them, so a run on a larger grid
    resumes the cases a smaller one computed. The compiled-code cache and compile mode
    change only speed.
    """
    d = options.as_dict()
    for speed_only in ("cache_dir", "compile"):
        d.pop(speed_only, None)
    return d


def paper_kinematics(case: str, row: dict) -> dict:
    """Section III's angles of R1 and R3 [deg] beside ours (NaN where the paper gives none)."""
    known = {"R3": {"stroke_amp_deg": paper.R3_KINEMATICS["stroke_amp_deg"],
                    "rotation_amp_deg": paper.R3_KINEMATICS["rotation_amp_deg"],
                    "deviation_max_deg": paper.R3_KINEMATICS["deviation_max_deg"]},
             "R1": {"deviation_min_deg": paper.R1_KINEMATICS["deviation_min_deg"],
                    "deviation_max_deg": paper.R1_KINEMATICS["deviation_max_deg"]}}.get(case, {})
    out = {}
    for col in ("stroke_amp_deg", "rotation_amp_deg", "deviation_min_deg", "deviation_max_deg"):
        ref = known.get(col, math.nan)
        out[f"{col}_paper"] = ref
        out[f"{col}_diff"] = row[col] - ref
    return out


def representative(options: SweepOptions, rows: list[dict], k_s: float, C_in: float,
                   model: Model | None = None) -> pd.DataFrame:
    """R1-R4 (Table II's stiffnesses at this run's k_s, C_in): ours beside the paper's.

    Cases off the grid (the paper's R4, k_d = 1800, is not on its own 20-step grid) are
    simulated here with ``model`` (default ``build_model()``; the map's model) and take the
    region of the nearest grid case in (k_d / 2000, k_r / 20).
    """
    sim = SweepSimulator(model, options=options)
    by_key = {(r["k_r"], r["k_d"]): r for r in rows}
    pts = np.array([[r["k_d"] / 2000, r["k_r"] / 20] for r in rows]) if rows else np.zeros((0, 2))
    out = []
    for case, ref in paper.table_ii().iterrows():
        k_r, k_d = float(ref["k_r"]), float(ref["k_d"])
        row = by_key.get((k_r, k_d)) or case_row(sim, (k_r, k_d, k_s, C_in))
        on_grid = (k_r, k_d) in by_key
        region, source = (row["region"], "its own row") if on_grid else ("", "")
        if not on_grid and len(pts):
            i = int(np.argmin(np.hypot(*(pts - [k_d / 2000, k_r / 20]).T)))
            region = rows[i]["region"]
            source = f"nearest grid case (k_r={rows[i]['k_r']:g}, k_d={rows[i]['k_d']:g})"
        out.append({
            "case": case, "k_r": k_r, "k_d": k_d, "k_s": k_s, "C_in": C_in, "on_grid": on_grid,
            "status": row["status"],
            "L": row["L"], "L_paper": ref["L"], "L_diff": row["L"] - ref["L"],
            "PL": row["PL"], "PL_paper": ref["PL"], "PL_diff": row["PL"] - ref["PL"],
            "stroke_amp_deg": row["stroke_amp_deg"], "rotation_amp_deg": row["rotation_amp_deg"],
            "deviation_min_deg": row["deviation_min_deg"], "deviation_max_deg": row["deviation_max_deg"],
            **paper_kinematics(case, row),
            "region": region, "region_source": source, "region_paper": PAPER_REGION[case],
            "paper_at_these_params": bool(k_s == ref["k_s"] and C_in == ref["C_in"]),
        })
    return pd.DataFrame(out)


def main(argv=None) -> int:
    started = time.perf_counter()
    args, grid = parse(argv)
    model = args.spec.build()
    options = args.options
    shooting = options.shooting
    out = args.out
    if args.replaced:
        # --force over other settings: their rows must not be resumed into this map
        for stale in (out / "sweep.csv", model_record_path(out / "sweep.csv")):
            if stale.exists():
                stale.unlink()
                print(f"sweep: --force: removed {stale} (computed with other settings)", file=sys.stderr)
    workers = args.workers or default_workers()
    print(f"sweep: {len(grid)} cases ({grid.shape[0]} k_r x {grid.shape[1]} k_d), k_s = {args.k_s:g}, "
          f"C_in = {args.c_in:g}, {shooting.n_wingbeats} wingbeats from rest, last {shooting.n_average} "
          f"averaged, scheme {options.scheme}, executor {args.executor}, reading "
          f"{reading_name(model.conventions, args.analysis)}, insect {args.spec.insect}", file=sys.stderr)
    report = run_sweep(grid, out / "sweep.csv", options, workers=workers, executor=args.executor,
                       scheduler=args.scheduler, max_cases=args.max_cases, model=model, spec=args.spec,
                       progress=args.progress)
    if not report.complete:
        print(f"stopped after {report.n_computed} new cases (--max-cases): {report.n_resumed + report.n_computed}"
              f" of {report.n_cases} done; run again with the same arguments to resume")
        return 0
    rows = map_regions(out / "sweep.csv", grid.cases())
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    shares = pd.DataFrame(region_shares(df.region.tolist()))
    stats = []
    for reg in shares.region:
        sub = df[df.region == reg] if reg != "none" else df[df.status != "ok"]
        stats.append({"L_mean": sub.L.mean(), "PL_mean": sub.PL.mean(),
                      "description": REGION_WORDS.get(reg, "failed integrations")})
    shares = pd.concat([shares, pd.DataFrame(stats)], axis=1)
    reps = representative(options, rows, args.k_s, args.c_in, model)

    ok = df[df.status == "ok"]
    print(f"{report.n_cases} cases: {report.n_resumed} resumed, {report.n_computed} computed in "
          f"{report.wall_time:.1f} s ({report.workers} {args.executor} workers, compiled={report.compiled}); "
          f"{report.n_failed} failed")
    if len(ok):
        print(f"L in [{ok.L.min():.4g}, {ok.L.max():.4g}], PL in [{ok.PL.min():.4g}, {ok.PL.max():.4g}] s/m")
        r = float(np.corrcoef(ok.L, ok.PL)[0, 1]) if len(ok) > 2 else math.nan
        best_L, best_PL = ok.loc[ok.L.idxmax()], ok.loc[ok.PL.idxmax()]
        print(f"L and PL over the map: Pearson r = {r:.2f} (the paper: high L and high PL coincide); "
              f"max L at (k_r, k_d) = ({best_L.k_r:g}, {best_L.k_d:g}), max PL at ({best_PL.k_r:g}, {best_PL.k_d:g})")
        if ok.L.max() < 1:
            print("L = 1 contour absent: no case lifts the weight (the paper's Figure 4 has L up to ~1.6)")
    print("regions (" + REGION_RULE + "):")
    print(shares.to_string(index=False, float_format=lambda v: f"{v:.4g}", na_rep="-"))
    print("representative cases, ours vs Table II (paper region i = case Ri; '-': no number, e.g. a failed case):")
    cols = ["case", "k_r", "k_d", "on_grid", "L", "L_paper", "L_diff", "PL", "PL_paper", "PL_diff",
            "region", "region_paper"]
    print(reps[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}", na_rep="-"))
    angles = ["case"] + [f"{c}{s}" for c in ("stroke_amp_deg", "rotation_amp_deg", "deviation_max_deg")
                         for s in ("", "_paper")]
    print("angles [deg], ours vs Section III (R1: rotation beyond 120 deg, deviation 17.3 to 49 deg):")
    print(reps[angles].to_string(index=False, float_format=lambda v: f"{v:.3g}", na_rep="-"))
    extra = {"grid": {k: list(getattr(grid, k)) for k in ("k_r", "k_d", "k_s", "C_in")},
             "sweep": report.as_dict(), "region_rule": REGION_RULE,
             "region_shares": shares[["region", "n_cases", "share"]].to_dict("records"),
             "L_range": [float(ok.L.min()), float(ok.L.max())] if len(ok) else None,
             "PL_range": [float(ok.PL.min()), float(ok.PL.max())] if len(ok) else None,
             "L_PL_correlation": float(np.corrcoef(ok.L, ok.PL)[0, 1]) if len(ok) > 2 else None,
             "L_equals_1_contour": bool(len(ok) and ok.L.min() <= 1 <= ok.L.max())}

    # the region column, regions.csv, representative.csv, figure4.png and run.json together, or
    # (a Ctrl-C before this block) none of them: a Ctrl-C between two would mix two runs' files
    with deferred_interrupt():
        write_regions(out / "sweep.csv", rows)
        write_csv(shares, out / "regions.csv", index=False)
        write_csv(reps, out / "representative.csv", index=False)
        figure(df, reps, shares, out / "figure4.png")
        written = write_run_record(out, STUDY, spec=args.spec, analysis=options.shooting.analysis,
                                   solver_options=options.as_dict(), started=started, extra=extra)
    # what this run wrote (fingerprint.json, the folder's settings, aside)
    print(f"wrote {out}/{', '.join(written + ['run.json'])}")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
