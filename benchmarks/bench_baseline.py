"""Benchmark: the paper's GA + Nelder-Mead baseline on C_in = 21, categories A and B.

    python benchmarks/bench_baseline.py [--c-in 21] [--min-lift 1] [--population 20]
        [--generations 5] [--nm-evals 100] [--workers 0] [--seed 0] [--quick]

Prints, per category: best PL, its L, the amplitudes, the number of model evaluations, the wall
time and the status (an infeasible best is reported as such, never as an optimum).
``benchmarks/bench_head_to_head.py`` runs the collocation optimizer and CMA-ES against it on the
same problems.
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Callable

from ocp.optimize.baseline import GANelderMeadOptions, optimize_ga_nm
from ocp.optimize.problem import OptimumResult, StiffnessProblem
from ocp.simulate.shooting import ShootingOptions
from studies import paper

COLUMNS = ("case", "method", "status", "k_s", "k_r", "k_d", "PL", "L", "stroke_amp_deg", "rotation_amp_deg",
           "n_evaluations", "solve_s")


def print_rows(results: list[OptimumResult]) -> None:
    """One line per result, the columns of COLUMNS."""
    print("  ".join(f"{c:>14}" for c in COLUMNS))
    for r in results:
        row = r.row()
        cells = []
        for c in COLUMNS:
            v = row[c]
            cells.append(f"{v:>14.6g}" if isinstance(v, float) else f"{str(v):>14}")
        print("  ".join(cells))
        if not r.success:
            print(f"    -> {r.case} {r.method}: {r.status} (numbers above are the least-violating point, not an optimum)")


def run_baseline(problems: list[StiffnessProblem], options: GANelderMeadOptions,
                 progress: Callable[[str], None] | None = print) -> list[OptimumResult]:
    """The baseline's result on each problem, in order; prints them (:func:`print_rows`)."""
    results = [optimize_ga_nm(prob, options, progress=progress, case=paper.case_name(prob.category, prob.C_in))
               for prob in problems]
    print_rows(results)
    return results


def add_baseline_arguments(ap: argparse.ArgumentParser) -> None:
    """The GA + Nelder-Mead budget options shared by the baseline benchmarks."""
    ap.add_argument("--c-in", type=float, default=21.0, help="input torque coefficient (default 21)")
    ap.add_argument("--categories", nargs="+", default=["A", "B"], choices=["A", "B"])
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--generations", type=int, default=5)
    ap.add_argument("--nm-evals", type=int, default=100, help="Nelder-Mead evaluation budget")
    ap.add_argument("--workers", type=int, default=0, help="processes for the GA population (0: every core)")
    ap.add_argument("--seed", type=int, default=0)


def baseline_options(args) -> GANelderMeadOptions:
    """The budget from ``add_baseline_arguments``; ``args.quick``: a smoke-run budget."""
    if args.quick:
        return GANelderMeadOptions(population=6, generations=2, nm_max_evaluations=10, workers=args.workers,
                                   seed=args.seed, shooting=ShootingOptions(n_wingbeats=6, n_average=2))
    return GANelderMeadOptions(population=args.population, generations=args.generations,
                               nm_max_evaluations=args.nm_evals, workers=args.workers, seed=args.seed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_baseline_arguments(ap)
    ap.add_argument("--min-lift", type=float, default=1.0, help="lower bound on L (paper: 1)")
    ap.add_argument("--quick", action="store_true", help="6 wingbeats, population 6, 2 generations, 10 NM evaluations")
    args = ap.parse_args(argv)
    opts = baseline_options(args)
    problems = [paper.stiffness_problem(c, args.c_in, min_lift=args.min_lift) for c in args.categories]
    sh = opts.shooting
    print(f"GA + Nelder-Mead baseline: C_in = {args.c_in:g}, L >= {args.min_lift:g}, population {opts.population}, "
          f"{opts.generations} generations, NM <= {opts.nm_max_evaluations} evaluations, {opts.n_workers} worker(s), "
          f"{sh.n_wingbeats} wingbeats (last {sh.n_average} averaged), seed {opts.seed}")
    tic = time.perf_counter()
    results = run_baseline(problems, opts)
    print(f"\ntotal wall time {time.perf_counter() - tic:.1f} s")
    for base in results:
        print(f"  {base.case}: {base.message}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
