"""Benchmark: where the stiffness optimizer's time goes, per C_in.

    python benchmarks/bench_time_split.py [--reading paper-implied] [--category B]
        [--c-in 17 19 ... 27] [--quick] [--workers 1] [--amplitude-constraints when_active|always]

Runs ``optimize_category`` as the category studies do (warm NLP cache) and splits each C_in's
wall time: the Ipopt solves whose result was kept (``Attempt.result``), those that were not
(``Attempt.discarded``: the relaxed NLP of ``amplitude_constraints="when_active"`` that broke
the bound or failed, and a failed warm constrained solve), the checks (``extra["check_s"]``:
Floquet, transients, the shooting refinement) and the rest (scan, guesses, bookkeeping). The
closing lines give the shares of the whole run, measured in this run: what a faster optimizer
would have to remove (the six-C_in target is 15 s).
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import pandas as pd

from dynamics import Conventions, build_model
from dynamics.conventions import READINGS
from ocp.optimize.options import AMPLITUDE_CONSTRAINTS
from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
from studies import paper
from studies.category import QUICK_C_IN, stiffness_options


def split(results) -> pd.DataFrame:
    """One row per result: its wall time split by where it went (each attempt counted once)."""
    seen, rows = set(), []
    for r in results:
        mine = [a for a in r.extra.get("attempts", ()) if id(a) not in seen]
        seen.update(id(a) for a in mine)
        relaxed_failed = [a.discarded[0] for a in mine if a.discarded and not a.discarded[0].success]
        kept_s = sum(a.result.solve_s for a in mine)
        discarded_s = sum(d.solve_s for a in mine for d in a.discarded)
        check_s = r.extra.get("check_s", 0.0)
        rows.append(dict(case=r.case, C_in=r.C_in, status=r.status[:40], PL=r.PL, wall_s=r.solve_s,
                         solves=len(mine) + sum(len(a.discarded) for a in mine), kept_ipopt_s=kept_s,
                         discarded_ipopt_s=discarded_s, relaxed_failed=len(relaxed_failed),
                         relaxed_failed_iterations=sum(d.iterations for d in relaxed_failed),
                         check_s=check_s, other_s=r.solve_s - kept_s - discarded_s - check_s))
    return pd.DataFrame(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reading", default="paper-implied", choices=list(READINGS))
    ap.add_argument("--category", default="B", choices=["A", "B"])
    ap.add_argument("--c-in", type=float, nargs="+", default=None)
    ap.add_argument("--min-lift", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="the studies' quick options at C_in 19, 21")
    ap.add_argument("--amplitude-constraints", default=None, choices=AMPLITUDE_CONSTRAINTS,
                    help="StiffnessOptions.amplitude_constraints (default: the studies')")
    args = ap.parse_args(argv)
    c_ins = tuple(args.c_in or (QUICK_C_IN if args.quick else paper.TABLE_IV_C_IN))
    model = build_model(Conventions.reading(args.reading))
    tic = time.perf_counter()
    options = stiffness_options(args.quick, args.workers, "")
    if args.amplitude_constraints:
        options = replace(options, amplitude_constraints=args.amplitude_constraints)
    opt = StiffnessOptimizer(args.category, model, options, min_lift=args.min_lift, **paper.problem_args(args.category))
    build = time.perf_counter() - tic
    try:
        tic = time.perf_counter()
        results = optimize_category(opt, c_ins, cases=paper.case_names(args.category, c_ins))
        wall = time.perf_counter() - tic
    finally:
        opt.close()
    df = split(results)
    pd.set_option("display.width", 200)
    print(f"{args.reading}, category {args.category}, C_in {' '.join(f'{c:g}' for c in c_ins)}, "
          f"min_lift {args.min_lift:g}, amplitude_constraints {options.amplitude_constraints}, "
          f"{opt.n_workers + 1} process(es)")
    print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    total = df[["kept_ipopt_s", "discarded_ipopt_s", "check_s", "other_s"]].sum()
    per_c = df["wall_s"].sum()
    print(f"\nNLP build (warm cache) {build:.2f} s; optimize_category {wall:.1f} s (per-C_in rows sum to {per_c:.1f} s; "
          "the backward pass and the refinement are shared out among them)")
    for k, v in total.items():
        print(f"  {k:18s} {v:7.1f} s  {100 * v / per_c:5.1f} %")
    n_fail, it_fail = int(df["relaxed_failed"].sum()), int(df["relaxed_failed_iterations"].sum())
    print(f"  relaxed NLP solves that failed: {n_fail} ({it_fail} Ipopt iterations)")
    print(f"  the six-C_in target is 15 s: {wall / 15.0:.1f}x that")
    return 0


if __name__ == "__main__":
    sys.exit(main())
