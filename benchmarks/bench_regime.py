"""Benchmark: the stiffness optimizer across the regime, both readings, both categories.

    python benchmarks/bench_regime.py [--readings paper-implied literal] [--categories A B]
        [--c-in 13 15 ... 35] [--min-lift 1] [--workers 1] [--quick] [--out FILE.csv]

For every (reading, category) the optimizer is built once and runs ``optimize_category`` over
the C_in (paper units; default 13, 15, ..., 35) at L >= min_lift, as the studies do: forward
continuation, backward pass, shooting refinement. One row per C_in: status, PL, L, max |mu|,
the reported orbit's periodicity residual, the mesh, the starts tried and the candidates the
checks rejected. The closing lines count what should be zero: failures (no verified
optimum and no verified max-L point proving infeasibility), reported optima whose orbit is
unstable beyond the margin or whose transient from rest misses them, and rows whose residual
exceeds ``StiffnessOptions.verification.refine_tol``.

A row counts as verified when its status is "ok" (an optimum) or "infeasible: ..." (its
max-L point passed the same checks, so L >= min_lift is out of reach from these starts).
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import pandas as pd

from dynamics import Conventions, build_model
from dynamics.conventions import READINGS
from ocp.optimize.stiffness import StiffnessOptimizer, optimize_category
from studies import paper
from studies.category import stiffness_options

C_IN_REGIME = tuple(float(c) for c in range(13, 36, 2))
QUICK_C_IN = (17.0, 21.0)


def rows_of(results, reading: str, category: str, margin: float, rtol: float, tol: float) -> list[dict]:
    """Table rows of ``optimize_category`` results, with the verdicts the closing counts use."""
    out = []
    for r in results:
        e = r.extra
        res = e.get("periodicity_residual", math.nan)
        verified = r.status == "ok" or r.status.startswith("infeasible")
        reached = all(math.isfinite(v) for v in (r.L_transient, r.PL_transient)) and \
            abs(r.L_transient - r.L) <= rtol * abs(r.L) and abs(r.PL_transient - r.PL) <= rtol * abs(r.PL)
        out.append(dict(reading=reading, category=category, C_in=r.C_in, case=r.case, status=r.status[:60],
                        PL=r.PL, L=r.L, max_mu=r.max_floquet_modulus, residual=res, mesh=e.get("mesh", ""),
                        starts=len(e.get("attempts", ())), rejected=len(e.get("rejected", ())),
                        wall_s=r.solve_s, verified=verified,
                        unstable=verified and not (r.max_floquet_modulus <= 1 - margin),
                        missed=verified and not reached,
                        residual_high=verified and not (res <= tol)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--readings", nargs="+", default=list(READINGS), choices=list(READINGS))
    ap.add_argument("--categories", nargs="+", default=["A", "B"], choices=["A", "B"])
    ap.add_argument("--c-in", type=float, nargs="+", default=None,
                    help=f"default {' '.join(f'{c:g}' for c in C_IN_REGIME)} (quick: 17 21)")
    ap.add_argument("--min-lift", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=1, help="processes of the optimizer (0: every core)")
    ap.add_argument("--quick", action="store_true", help="two C_in, the quick study's options")
    ap.add_argument("--out", default=None, help="also write the table to this CSV")
    args = ap.parse_args(argv)
    c_ins = tuple(args.c_in) if args.c_in else (QUICK_C_IN if args.quick else C_IN_REGIME)
    rows = []
    tic_all = time.perf_counter()
    for reading in args.readings:
        model = build_model(Conventions.reading(reading))
        for cat in args.categories:
            options = stiffness_options(args.quick, args.workers)
            tic = time.perf_counter()
            opt = StiffnessOptimizer(cat, model, options, min_lift=args.min_lift, **paper.problem_args(cat))
            try:
                print(f"{reading} {cat}: built in {opt.build_s:.1f} s; C_in {' '.join(f'{c:g}' for c in c_ins)}",
                      flush=True)
                res = optimize_category(opt, c_ins, progress=lambda line: print("  " + line[:200], flush=True),
                                        cases=paper.case_names(cat, c_ins))
            finally:
                opt.close()
            vo = options.verification
            rows += rows_of(res, reading, cat, vo.stability_margin, vo.transient_rtol, vo.refine_tol)
            print(f"{reading} {cat}: {time.perf_counter() - tic:.1f} s", flush=True)
    df = pd.DataFrame(rows)
    with pd.option_context("display.width", 250, "display.max_columns", 30, "display.max_colwidth", 60):
        print(df.drop(columns=["verified", "unstable", "missed", "residual_high"]).to_string(
            index=False, float_format=lambda v: f"{v:.4g}"))
    n = len(df)
    print(f"\n{n} problems in {time.perf_counter() - tic_all:.0f} s: "
          f"{int(df['verified'].sum())} verified (optimum or proven infeasible), "
          f"{int((~df['verified']).sum())} failed; "
          f"{int(df['unstable'].sum())} reported orbits unstable beyond the margin, "
          f"{int(df['missed'].sum())} whose transient from rest misses them, "
          f"{int(df['residual_high'].sum())} with a periodicity residual above the target")
    if args.out:
        df.to_csv(args.out, index=False)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
